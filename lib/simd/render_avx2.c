/*
 * render_avx2.c -- the AVX2 tile renderer: 8 rays per packet, doubles in
 * two ymm, floats and indices in one ymm, lane masks as vectors.  Compiled
 * with -mavx2 -mfma; nothing here runs before dispatch.c checked cpuid and
 * xgetbv.  The algorithm is the shared kernel (render_kernel.h).
 */
#include "simd.h"

#ifdef SC_HAVE_X86_SIMD
#include <immintrin.h>

#define SC_W 8
#define SC_FN(name) name##_avx2

typedef struct vd { __m256d lo, hi; } vd;   /* lanes 0-3, 4-7 */
typedef __m256 vf;
typedef __m256i vi;
typedef struct vmd { __m256d lo, hi; } vmd; /* all-ones lanes */
typedef __m256 vmf;

/* --- doubles ------------------------------------------------------------- */
static inline vd vd_make(__m256d lo, __m256d hi) { vd r; r.lo = lo; r.hi = hi; return r; }
static inline vd vd_set1(double x) { return vd_make(_mm256_set1_pd(x), _mm256_set1_pd(x)); }
static inline vd vd_load(const double *p) { return vd_make(_mm256_loadu_pd(p), _mm256_loadu_pd(p + 4)); }
static inline void vd_store(double *p, vd a)
{
    _mm256_storeu_pd(p, a.lo);
    _mm256_storeu_pd(p + 4, a.hi);
}
#define SC_VD_OP(name, intr) \
    static inline vd name(vd a, vd b) { return vd_make(intr(a.lo, b.lo), intr(a.hi, b.hi)); }
SC_VD_OP(vd_add, _mm256_add_pd)
SC_VD_OP(vd_sub, _mm256_sub_pd)
SC_VD_OP(vd_mul, _mm256_mul_pd)
SC_VD_OP(vd_div, _mm256_div_pd)
/* x86 min and max return the second operand when either is NaN. */
SC_VD_OP(vd_min, _mm256_min_pd)
SC_VD_OP(vd_max, _mm256_max_pd)
/* floor(a) for 0 <= a < 2^31 (the clamped positions). */
static inline vd vd_floor_nonneg(vd a)
{
    return vd_make(_mm256_round_pd(a.lo, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC),
                   _mm256_round_pd(a.hi, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC));
}
static inline vd vd_blend(vmd m, vd a, vd b)
{
    return vd_make(_mm256_blendv_pd(b.lo, a.lo, m.lo), _mm256_blendv_pd(b.hi, a.hi, m.hi));
}
static inline vmd vd_gt(vd a, vd b)
{
    vmd m;
    m.lo = _mm256_cmp_pd(a.lo, b.lo, _CMP_GT_OQ);
    m.hi = _mm256_cmp_pd(a.hi, b.hi, _CMP_GT_OQ);
    return m;
}
static inline vmd vd_ge(vd a, vd b)
{
    vmd m;
    m.lo = _mm256_cmp_pd(a.lo, b.lo, _CMP_GE_OQ);
    m.hi = _mm256_cmp_pd(a.hi, b.hi, _CMP_GE_OQ);
    return m;
}
static inline vf vd_to_vf(vd a)
{
    return _mm256_set_m128(_mm256_cvtpd_ps(a.hi), _mm256_cvtpd_ps(a.lo));
}
static inline vi vd_to_vi(vd a)
{
    return _mm256_set_m128i(_mm256_cvttpd_epi32(a.hi), _mm256_cvttpd_epi32(a.lo));
}
static inline vd vf_to_vd(vf a)
{
    return vd_make(_mm256_cvtps_pd(_mm256_castps256_ps128(a)),
                   _mm256_cvtps_pd(_mm256_extractf128_ps(a, 1)));
}

/* --- floats -------------------------------------------------------------- */
/* vf_set1 ... vf_abs, vi_to_vf ... vi_store and the integer-voxel gathers:
 * shared with the other 8-lane file. */
#include "avx256.h"
static inline vf vf_blend(vmf m, vf a, vf b) { return _mm256_blendv_ps(b, a, m); }
static inline vmf vf_le(vf a, vf b) { return _mm256_cmp_ps(a, b, _CMP_LE_OQ); }
static inline vmf vf_isnan(vf a) { return _mm256_cmp_ps(a, a, _CMP_UNORD_Q); }

/* --- 32-bit integers (the rest: avx256.h) -------------------------------- */
/* Bit l: lane l is not zero. */
static inline unsigned vi_nonzero_bits(vi a)
{
    vi zero = _mm256_cmpeq_epi32(a, _mm256_setzero_si256());
    return (unsigned)_mm256_movemask_ps(_mm256_castsi256_ps(zero)) ^ 0xffu;
}
/* Bit l: lane l is negative. */
static inline unsigned vi_signs(vi a) { return (unsigned)_mm256_movemask_ps(_mm256_castsi256_ps(a)); }

/* --- masks --------------------------------------------------------------- */
static inline unsigned md_bits(vmd m)
{
    return (unsigned)(_mm256_movemask_pd(m.lo) | (_mm256_movemask_pd(m.hi) << 4));
}
static inline unsigned mf_bits(vmf m) { return (unsigned)_mm256_movemask_ps(m); }
static inline vmd md_and(vmd a, vmd b)
{
    vmd m;
    m.lo = _mm256_and_pd(a.lo, b.lo);
    m.hi = _mm256_and_pd(a.hi, b.hi);
    return m;
}
static inline vmd md_or(vmd a, vmd b)
{
    vmd m;
    m.lo = _mm256_or_pd(a.lo, b.lo);
    m.hi = _mm256_or_pd(a.hi, b.hi);
    return m;
}
static inline vmd md_andnot(vmd a, vmd b) /* !a & b */
{
    vmd m;
    m.lo = _mm256_andnot_pd(a.lo, b.lo);
    m.hi = _mm256_andnot_pd(a.hi, b.hi);
    return m;
}
static inline vmd md_not(vmd a)
{
    __m256d ones = _mm256_castsi256_pd(_mm256_set1_epi32(-1));
    vmd m;
    m.lo = _mm256_xor_pd(a.lo, ones);
    m.hi = _mm256_xor_pd(a.hi, ones);
    return m;
}
static inline vmd md_from_bits(unsigned bits)
{
    const __m256i lo_bits = _mm256_setr_epi64x(1, 2, 4, 8);
    const __m256i hi_bits = _mm256_setr_epi64x(16, 32, 64, 128);
    __m256i b = _mm256_set1_epi64x((long long)bits);
    vmd m;
    m.lo = _mm256_castsi256_pd(_mm256_cmpeq_epi64(_mm256_and_si256(b, lo_bits), lo_bits));
    m.hi = _mm256_castsi256_pd(_mm256_cmpeq_epi64(_mm256_and_si256(b, hi_bits), hi_bits));
    return m;
}
static inline vmd mf_to_md(vmf m)
{
    __m256i i = _mm256_castps_si256(m);
    vmd r;
    r.lo = _mm256_castsi256_pd(_mm256_cvtepi32_epi64(_mm256_castsi256_si128(i)));
    r.hi = _mm256_castsi256_pd(_mm256_cvtepi32_epi64(_mm256_extracti128_si256(i, 1)));
    return r;
}
static inline vmf md_to_mf(vmd m)
{
    /* Each 64-bit lane is all ones or all zeros: keep its low half. */
    const __m256i even = _mm256_setr_epi32(0, 2, 4, 6, 0, 2, 4, 6);
    __m256i lo = _mm256_permutevar8x32_epi32(_mm256_castpd_si256(m.lo), even);
    __m256i hi = _mm256_permutevar8x32_epi32(_mm256_castpd_si256(m.hi), even);
    return _mm256_castsi256_ps(_mm256_permute2x128_si256(lo, hi, 0x20));
}

/* --- gathers ------------------------------------------------------------- */

/* Voxel pairs of float32 (the integer types: avx256.h). */
static inline void pairs_f32(const void *data, vi off, vf *lo, vf *hi)
{
    const float *f = (const float *)data;
    *lo = _mm256_i32gather_ps(f, off, 4);
    *hi = _mm256_i32gather_ps(f + 1, off, 4);
}

/* Bytes at base[index] (32-bit loads: base has 3 readable bytes past the
 * last index), zero-extended. */
static inline vi gather_bytes(const uint8_t *base, vi index)
{
    return _mm256_and_si256(_mm256_i32gather_epi32((const int *)base, index, 1),
                            _mm256_set1_epi32(0xff));
}

/* Table entries i and i + 1 (r g b a r g b a) of each lane. */
static inline void table_pairs(const float *rgba, vi i, vf e[8])
{
    vi at = _mm256_slli_epi32(i, 2);
    SC_UNROLL
    for (int c = 0; c < 8; c++) e[c] = _mm256_i32gather_ps(rgba + c, at, 4);
}

#include "render_kernel.h"

#endif /* SC_HAVE_X86_SIMD */
