/*
 * simd.h -- the SIMD tile renderers and samplers, one pair per ISA, for
 * dispatch.c.  Each lives in lib/simd/render_ISA.c, compiled with that
 * ISA's flags only (Makefile), so none of them may be called before
 * segcast_isa_supported() said yes: dispatch.c is the only caller.
 */
#ifndef SEGCAST_SIMD_H
#define SEGCAST_SIMD_H

#include "internal.h"

/* Unrolls the next small loop over axes, channels or table halves, so
 * that the arrays of vectors it fills stay in registers (-O2 does not
 * unroll). */
#if defined(__GNUC__)
#define SC_UNROLL _Pragma("GCC unroll 8")
#else
#define SC_UNROLL
#endif

#if defined(__x86_64__) || defined(__i386__)
#define SC_HAVE_X86_SIMD 1
void sc_render_tile_sse2(const sc_render_job *job, uint32_t x0, uint32_t y0,
                         uint32_t x1, uint32_t y1, sc_counters *k);
void sc_sample_tile_sse2(const sc_render_job *job, uint32_t x0, uint32_t y0,
                         uint32_t x1, uint32_t y1, sc_counters *k);
void sc_render_tile_avx2(const sc_render_job *job, uint32_t x0, uint32_t y0,
                         uint32_t x1, uint32_t y1, sc_counters *k);
void sc_sample_tile_avx2(const sc_render_job *job, uint32_t x0, uint32_t y0,
                         uint32_t x1, uint32_t y1, sc_counters *k);
void sc_render_tile_avx512(const sc_render_job *job, uint32_t x0, uint32_t y0,
                           uint32_t x1, uint32_t y1, sc_counters *k);
void sc_sample_tile_avx512(const sc_render_job *job, uint32_t x0, uint32_t y0,
                           uint32_t x1, uint32_t y1, sc_counters *k);

/* rays_setup (lib/simd/ray_setup.h) of each ISA, for the test that holds
 * it to sc_job_ray: the spans of SC_SETUP pixels (32) at once. */
#define SC_SETUP_RAYS 32
void sc_rays_setup_sse2(const sc_render_job *job, const uint32_t x[SC_SETUP_RAYS],
                        const uint32_t y[SC_SETUP_RAYS], sc_ray_span span[SC_SETUP_RAYS],
                        int hit[SC_SETUP_RAYS]);
void sc_rays_setup_avx2(const sc_render_job *job, const uint32_t x[SC_SETUP_RAYS],
                        const uint32_t y[SC_SETUP_RAYS], sc_ray_span span[SC_SETUP_RAYS],
                        int hit[SC_SETUP_RAYS]);
void sc_rays_setup_avx512(const sc_render_job *job, const uint32_t x[SC_SETUP_RAYS],
                          const uint32_t y[SC_SETUP_RAYS], sc_ray_span span[SC_SETUP_RAYS],
                          int hit[SC_SETUP_RAYS]);
#endif

#endif /* SEGCAST_SIMD_H */
