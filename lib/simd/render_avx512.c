/*
 * render_avx512.c -- the AVX-512 (F, BW, DQ, VL) tile renderer: 8 rays per
 * packet, doubles in zmm, floats and indices in ymm, lane masks in k
 * registers.  Compiled with -mavx512f -mavx512bw -mavx512dq -mavx512vl
 * -mfma; nothing here runs before dispatch.c checked cpuid and xgetbv.
 *
 * This file only defines the vector primitives; the algorithm is the
 * shared kernel (render_kernel.h), the same for every ISA.
 */
#include "simd.h"

#ifdef SC_HAVE_X86_SIMD
#include <immintrin.h>

#define SC_W 8
#define SC_FN(name) name##_avx512

typedef __m512d vd;
typedef __m256 vf;
typedef __m256i vi;
typedef __mmask8 vmd;   /* a mask over the double lanes */
typedef __mmask8 vmf;   /* a mask over the float lanes: the same lanes */

/* --- doubles ------------------------------------------------------------- */
static inline vd vd_set1(double x) { return _mm512_set1_pd(x); }
static inline vd vd_load(const double *p) { return _mm512_loadu_pd(p); }
static inline void vd_store(double *p, vd a) { _mm512_storeu_pd(p, a); }
static inline vd vd_add(vd a, vd b) { return _mm512_add_pd(a, b); }
static inline vd vd_sub(vd a, vd b) { return _mm512_sub_pd(a, b); }
static inline vd vd_mul(vd a, vd b) { return _mm512_mul_pd(a, b); }
static inline vd vd_div(vd a, vd b) { return _mm512_div_pd(a, b); }
/* min and max return the second operand when either is NaN (x86), which is
 * what the samplers' clamps need: max(NaN, 0) = 0. */
static inline vd vd_min(vd a, vd b) { return _mm512_min_pd(a, b); }
static inline vd vd_max(vd a, vd b) { return _mm512_max_pd(a, b); }
/* floor(a) for 0 <= a < 2^31 (the clamped positions). */
static inline vd vd_floor_nonneg(vd a)
{
    return _mm512_roundscale_pd(a, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC);
}
static inline vd vd_blend(vmd m, vd a, vd b) { return _mm512_mask_blend_pd(m, b, a); }
static inline vmd vd_gt(vd a, vd b) { return _mm512_cmp_pd_mask(a, b, _CMP_GT_OQ); }
static inline vmd vd_ge(vd a, vd b) { return _mm512_cmp_pd_mask(a, b, _CMP_GE_OQ); }
static inline vf vd_to_vf(vd a) { return _mm512_cvtpd_ps(a); }
static inline vi vd_to_vi(vd a) { return _mm512_cvttpd_epi32(a); }
static inline vd vf_to_vd(vf a) { return _mm512_cvtps_pd(a); }

/* --- floats -------------------------------------------------------------- */
/* vf_set1 ... vf_abs, vi_to_vf ... vi_store and the integer-voxel gathers:
 * shared with the other 8-lane file. */
#include "avx256.h"
static inline vf vf_blend(vmf m, vf a, vf b) { return _mm256_mask_blend_ps(m, b, a); }
static inline vmf vf_le(vf a, vf b) { return _mm256_cmp_ps_mask(a, b, _CMP_LE_OQ); }
static inline vmf vf_isnan(vf a) { return _mm256_cmp_ps_mask(a, a, _CMP_UNORD_Q); }

/* --- 32-bit integers (the rest: avx256.h) -------------------------------- */
/* Bit l: lane l is not zero. */
static inline unsigned vi_nonzero_bits(vi a) { return (unsigned)_mm256_test_epi32_mask(a, a); }
/* Bit l: lane l is negative. */
static inline unsigned vi_signs(vi a) { return (unsigned)_mm256_movemask_ps(_mm256_castsi256_ps(a)); }

/* --- masks --------------------------------------------------------------- */
static inline unsigned md_bits(vmd m) { return (unsigned)m; }
static inline unsigned mf_bits(vmf m) { return (unsigned)m; }
static inline vmd md_and(vmd a, vmd b) { return (vmd)(a & b); }
static inline vmd md_or(vmd a, vmd b) { return (vmd)(a | b); }
static inline vmd md_andnot(vmd a, vmd b) { return (vmd)(~a & b); } /* !a & b */
static inline vmd md_not(vmd a) { return (vmd)~a; }
static inline vmd md_from_bits(unsigned bits) { return (vmd)bits; }
static inline vmd mf_to_md(vmf m) { return m; }
static inline vmf md_to_mf(vmd m) { return m; }

/* --- gathers ------------------------------------------------------------- */

/* Voxel pairs of float32 (the integer types: avx256.h). */
static inline void pairs_f32(const void *data, vi off, vf *lo, vf *hi)
{
    /* One 64-bit gather fetches both floats of a pair. */
    __m512i q = _mm512_i32gather_epi64(off, data, 4);
    *lo = _mm256_castsi256_ps(_mm512_cvtepi64_epi32(q));
    *hi = _mm256_castsi256_ps(_mm512_cvtepi64_epi32(_mm512_srli_epi64(q, 32)));
}

/* Bytes at base[index] (32-bit loads: base has 3 readable bytes past the
 * last index), zero-extended. */
static inline vi gather_bytes(const uint8_t *base, vi index)
{
    return _mm256_and_si256(_mm256_i32gather_epi32((const int *)base, index, 1),
                            _mm256_set1_epi32(0xff));
}

/* Table entries i and i + 1 (8 floats, r g b a r g b a) of each lane, as
 * four 64-bit gathers of float pairs. */
static inline void table_pairs(const float *rgba, vi i, vf e[8])
{
    vi q0 = _mm256_slli_epi32(i, 1); /* entry i = qwords 2i, 2i + 1 */
    SC_UNROLL
    for (int h = 0; h < 4; h++) {
        __m512i q = _mm512_i32gather_epi64(_mm256_add_epi32(q0, _mm256_set1_epi32(h)),
                                           (const void *)rgba, 8);
        e[2 * h] = _mm256_castsi256_ps(_mm512_cvtepi64_epi32(q));
        e[2 * h + 1] = _mm256_castsi256_ps(_mm512_cvtepi64_epi32(_mm512_srli_epi64(q, 32)));
    }
}

/* --- scatters ------------------------------------------------------------ */

/* base[index[l]] = v[l] for the lanes l in bits (render_kernel.h's
 * scatter_f and scatter_d, which without this store every lane). */
#define SC_HAVE_SCATTER 1
static inline void scatter_f(float *base, vi index, vf v, unsigned bits)
{
    _mm256_mask_i32scatter_ps(base, (__mmask8)bits, index, v, 4);
}
static inline void scatter_d(double *base, vi index, vd v, unsigned bits)
{
    _mm512_mask_i32scatter_pd(base, (__mmask8)bits, index, v, 8);
}

#include "render_kernel.h"

#endif /* SC_HAVE_X86_SIMD */
