/*
 * dispatch.c -- which CPU tile renderer runs: ISA detection (cpuid and
 * xgetbv), $SEGCAST_ISA, and the table of built tile functions.
 *
 * Adding a SIMD renderer is one entry in `built` below; nothing else here
 * changes.  An ISA is used only when it is both built and supported by the
 * CPU and the OS.
 */
#include "internal.h"
#include "simd/simd.h"

#include <stdlib.h>
#include <string.h>

#if defined(__x86_64__) || defined(__i386__)
#include <cpuid.h>
#define SC_X86 1
#endif

/* The tile functions built into this library, one entry per ISA. */
typedef struct sc_isa_entry {
    segcast_isa isa;
    sc_tile_fn tile;
    sc_tile_fn sample;  /* the sampling microbenchmark's (ctx->sampling_only) */
} sc_isa_entry;

static const sc_isa_entry built[] = {
    {SEGCAST_ISA_SCALAR, sc_render_tile_scalar, sc_sample_tile_scalar},
#ifdef SC_HAVE_X86_SIMD
    {SEGCAST_ISA_SSE2, sc_render_tile_sse2, sc_sample_tile_sse2},
    {SEGCAST_ISA_AVX2, sc_render_tile_avx2, sc_sample_tile_avx2},
    {SEGCAST_ISA_AVX512, sc_render_tile_avx512, sc_sample_tile_avx512},
#endif
};

#define BUILT_COUNT (sizeof built / sizeof built[0])

static const sc_isa_entry *find_built(segcast_isa isa)
{
    for (size_t i = 0; i < BUILT_COUNT; i++)
        if (built[i].isa == isa) return &built[i];
    return NULL;
}

#ifdef SC_X86
/* XCR0, the register in which the OS says which vector state it saves on
 * a context switch.  Only valid when cpuid reports OSXSAVE. */
static uint64_t read_xcr0(void)
{
    uint32_t lo, hi;
    __asm__ volatile("xgetbv" : "=a"(lo), "=d"(hi) : "c"(0));
    return ((uint64_t)hi << 32) | lo;
}
#endif

int segcast_isa_supported(segcast_isa isa)
{
    if (isa == SEGCAST_ISA_AUTO || isa == SEGCAST_ISA_SCALAR) return 1;
#ifdef SC_X86
    unsigned a, b, c, d;
    if (!__get_cpuid(1, &a, &b, &c, &d)) return 0;
    if (isa == SEGCAST_ISA_SSE2) return (d & bit_SSE2) != 0;
    if (isa != SEGCAST_ISA_AVX2 && isa != SEGCAST_ISA_AVX512) return 0;
    /* AVX2 and AVX-512 code is built with -mfma too (Makefile). */
    const unsigned need1 = bit_OSXSAVE | bit_AVX | bit_FMA;
    if ((c & need1) != need1) return 0;
    uint64_t xcr0 = read_xcr0();
    unsigned a7, b7, c7, d7;
    if (!__get_cpuid_count(7, 0, &a7, &b7, &c7, &d7)) return 0;
    /* XCR0 bits 1, 2: SSE and AVX (YMM) state. */
    if ((xcr0 & 0x6) != 0x6) return 0;
    if (isa == SEGCAST_ISA_AVX2) return (b7 & bit_AVX2) != 0;
    /* Bits 5, 6, 7: opmask, ZMM0-15 upper halves, ZMM16-31. */
    if ((xcr0 & 0xe6) != 0xe6) return 0;
    const unsigned need7 = bit_AVX2 | bit_AVX512F | bit_AVX512DQ | bit_AVX512BW |
                           bit_AVX512VL;
    return (b7 & need7) == need7;
#else
    return 0;
#endif
}

const char *segcast_isa_name(segcast_isa isa)
{
    switch (isa) {
    case SEGCAST_ISA_AUTO: return "auto";
    case SEGCAST_ISA_SCALAR: return "scalar";
    case SEGCAST_ISA_SSE2: return "sse2";
    case SEGCAST_ISA_AVX2: return "avx2";
    case SEGCAST_ISA_AVX512: return "avx512";
    }
    return NULL;
}

/* $SEGCAST_ISA: 1 and *isa when it names a concrete ISA, 0 when it is
 * unset, empty or "auto", -1 when it is something else. */
static int isa_from_environment(segcast_isa *isa)
{
    const char *env = getenv("SEGCAST_ISA");
    if (!env || !env[0] || strcmp(env, "auto") == 0) return 0;
    for (int i = SEGCAST_ISA_SCALAR; i <= SEGCAST_ISA_AVX512; i++) {
        if (strcmp(env, segcast_isa_name((segcast_isa)i)) == 0) {
            *isa = (segcast_isa)i;
            return 1;
        }
    }
    return -1;
}

/* The best ISA that is both built and supported here. */
static segcast_isa best_built(void)
{
    segcast_isa best = SEGCAST_ISA_SCALAR;
    for (size_t i = 0; i < BUILT_COUNT; i++)
        if (built[i].isa > best && segcast_isa_supported(built[i].isa)) best = built[i].isa;
    return best;
}

segcast_isa segcast_isa_best(void)
{
    segcast_isa isa;
    /* An unknown $SEGCAST_ISA cannot be reported here; AUTO renders fail
     * on it with a message (sc_dispatch_tile_fn). */
    if (isa_from_environment(&isa) == 1) return isa;
    return best_built();
}

/* Resolves AUTO and checks that the ISA can run: the entry of the ISA. */
static segcast_status resolve(segcast_context *ctx, segcast_isa requested,
                              const sc_isa_entry **entry)
{
    static const char fn[] = "segcast_render";
    segcast_isa isa = requested;
    if (requested == SEGCAST_ISA_AUTO) {
        int env = isa_from_environment(&isa);
        if (env < 0)
            return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT, "%s: $SEGCAST_ISA \"%.32s\": "
                           "must be scalar, sse2, avx2, avx512 or auto", fn,
                           getenv("SEGCAST_ISA"));
        if (env == 0) isa = best_built();
    }
    const char *name = segcast_isa_name(isa);
    if (!name || isa == SEGCAST_ISA_AUTO)
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                       "%s: settings->isa %d: not an ISA", fn, (int)isa);
    if (!segcast_isa_supported(isa))
        return sc_fail(ctx, SEGCAST_ERROR_UNSUPPORTED,
                       "%s: isa %s: this CPU or operating system cannot run it", fn, name);
    *entry = find_built(isa);
    if (!*entry)
        return sc_fail(ctx, SEGCAST_ERROR_UNSUPPORTED,
                       "%s: isa %s: not built yet (this library has no %s renderer)", fn,
                       name, name);
    return SEGCAST_OK;
}

int sc_simd_takes_volume(const size_t dims[3])
{
    for (int a = 0; a < 3; a++)
        if (dims[a] < 2) return 0;
    /* Each dim is at most SEGCAST_MAX_DIM = 2^16: the product fits. */
    uint64_t n = (uint64_t)dims[0] * dims[1] * dims[2];
    return n < ((uint64_t)1 << 31) - 8;
}

segcast_status sc_dispatch_tile_fn(segcast_context *ctx, const segcast_settings *settings,
                                   const segcast_volume *volume, sc_tile_fn *fn,
                                   segcast_isa *used)
{
    const sc_isa_entry *entry;
    segcast_status st = resolve(ctx, settings->isa, &entry);
    if (st != SEGCAST_OK) return st;
    /* The SIMD renderers' one precondition: the volume fits their gathers
     * (they implement every setting: methods, blend modes, back to front,
     * shading, clipping and the tolerance mode). */
    if (entry->isa != SEGCAST_ISA_SCALAR && !sc_simd_takes_volume(volume->dims))
        entry = find_built(SEGCAST_ISA_SCALAR);
    *fn = ctx->sampling_only ? entry->sample : entry->tile;
    *used = entry->isa;
    return SEGCAST_OK;
}
