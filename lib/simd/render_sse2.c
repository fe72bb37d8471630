/*
 * render_sse2.c -- the SSE2 tile renderer: 4 rays per packet, doubles in
 * two xmm, floats in one.  SSE2 has no gather, so the voxel pairs and the
 * table entries are loaded lane by lane (the table rows as 4-float loads
 * and a transpose); the arithmetic is vector.  Compiled with -msse2 (the
 * x86-64 baseline).  The algorithm is the shared kernel (render_kernel.h).
 */
#include "simd.h"

#ifdef SC_HAVE_X86_SIMD
#include <emmintrin.h>

#define SC_W 4
#define SC_FN(name) name##_sse2

typedef struct vd { __m128d lo, hi; } vd;   /* lanes 0-1, 2-3 */
typedef __m128 vf;
typedef __m128i vi;
typedef struct vmd { __m128d lo, hi; } vmd; /* all-ones lanes */
typedef __m128 vmf;

/* --- doubles ------------------------------------------------------------- */
static inline vd vd_make(__m128d lo, __m128d hi) { vd r; r.lo = lo; r.hi = hi; return r; }
static inline vd vd_set1(double x) { return vd_make(_mm_set1_pd(x), _mm_set1_pd(x)); }
static inline vd vd_load(const double *p) { return vd_make(_mm_loadu_pd(p), _mm_loadu_pd(p + 2)); }
static inline void vd_store(double *p, vd a)
{
    _mm_storeu_pd(p, a.lo);
    _mm_storeu_pd(p + 2, a.hi);
}
#define SC_VD_OP(name, intr) \
    static inline vd name(vd a, vd b) { return vd_make(intr(a.lo, b.lo), intr(a.hi, b.hi)); }
SC_VD_OP(vd_add, _mm_add_pd)
SC_VD_OP(vd_sub, _mm_sub_pd)
SC_VD_OP(vd_mul, _mm_mul_pd)
SC_VD_OP(vd_div, _mm_div_pd)
/* x86 min and max return the second operand when either is NaN. */
SC_VD_OP(vd_min, _mm_min_pd)
SC_VD_OP(vd_max, _mm_max_pd)
/* floor(a) for 0 <= a < 2^31 (the clamped positions): truncation, which
 * SSE2 has for int32. */
static inline vd vd_floor_nonneg(vd a)
{
    return vd_make(_mm_cvtepi32_pd(_mm_cvttpd_epi32(a.lo)),
                   _mm_cvtepi32_pd(_mm_cvttpd_epi32(a.hi)));
}
static inline vd vd_blend(vmd m, vd a, vd b)
{
    return vd_make(_mm_or_pd(_mm_and_pd(m.lo, a.lo), _mm_andnot_pd(m.lo, b.lo)),
                   _mm_or_pd(_mm_and_pd(m.hi, a.hi), _mm_andnot_pd(m.hi, b.hi)));
}
static inline vmd vd_gt(vd a, vd b)
{
    vmd m;
    m.lo = _mm_cmpgt_pd(a.lo, b.lo);
    m.hi = _mm_cmpgt_pd(a.hi, b.hi);
    return m;
}
static inline vmd vd_ge(vd a, vd b)
{
    vmd m;
    m.lo = _mm_cmpge_pd(a.lo, b.lo);
    m.hi = _mm_cmpge_pd(a.hi, b.hi);
    return m;
}
static inline vf vd_to_vf(vd a) { return _mm_movelh_ps(_mm_cvtpd_ps(a.lo), _mm_cvtpd_ps(a.hi)); }
static inline vi vd_to_vi(vd a)
{
    return _mm_unpacklo_epi64(_mm_cvttpd_epi32(a.lo), _mm_cvttpd_epi32(a.hi));
}
static inline vd vf_to_vd(vf a) { return vd_make(_mm_cvtps_pd(a), _mm_cvtps_pd(_mm_movehl_ps(a, a))); }

/* --- floats -------------------------------------------------------------- */
static inline vf vf_set1(float x) { return _mm_set1_ps(x); }
static inline vf vf_zero(void) { return _mm_setzero_ps(); }
static inline vf vf_load(const float *p) { return _mm_loadu_ps(p); }
static inline void vf_store(float *p, vf a) { _mm_storeu_ps(p, a); }
static inline vf vf_add(vf a, vf b) { return _mm_add_ps(a, b); }
static inline vf vf_sub(vf a, vf b) { return _mm_sub_ps(a, b); }
static inline vf vf_mul(vf a, vf b) { return _mm_mul_ps(a, b); }
static inline vf vf_min(vf a, vf b) { return _mm_min_ps(a, b); }
static inline vf vf_max(vf a, vf b) { return _mm_max_ps(a, b); }
static inline vf vf_sqrt(vf a) { return _mm_sqrt_ps(a); }
static inline vf vf_abs(vf a)
{
    return _mm_castsi128_ps(_mm_and_si128(_mm_castps_si128(a), _mm_set1_epi32(0x7fffffff)));
}
static inline vf vf_blend(vmf m, vf a, vf b)
{
    return _mm_or_ps(_mm_and_ps(m, a), _mm_andnot_ps(m, b));
}
static inline vmf vf_le(vf a, vf b) { return _mm_cmple_ps(a, b); }
static inline vmf vf_isnan(vf a) { return _mm_cmpunord_ps(a, a); }
static inline vf vi_to_vf(vi a) { return _mm_cvtepi32_ps(a); }
static inline vi vf_to_vi(vf a) { return _mm_cvttps_epi32(a); }

/* --- 32-bit integers ----------------------------------------------------- */
static inline vi vi_set1(int32_t x) { return _mm_set1_epi32(x); }
static inline vi vi_add(vi a, vi b) { return _mm_add_epi32(a, b); }
static inline void vi_store(int32_t *p, vi a) { _mm_storeu_si128((__m128i *)p, a); }
/* Bit l: lane l is not zero. */
static inline unsigned vi_nonzero_bits(vi a)
{
    __m128i zero = _mm_cmpeq_epi32(a, _mm_setzero_si128());
    return (unsigned)_mm_movemask_ps(_mm_castsi128_ps(zero)) ^ 0xfu;
}
/* Bit l: lane l is negative. */
static inline unsigned vi_signs(vi a) { return (unsigned)_mm_movemask_ps(_mm_castsi128_ps(a)); }

/* --- masks --------------------------------------------------------------- */
static inline unsigned md_bits(vmd m)
{
    return (unsigned)(_mm_movemask_pd(m.lo) | (_mm_movemask_pd(m.hi) << 2));
}
static inline unsigned mf_bits(vmf m) { return (unsigned)_mm_movemask_ps(m); }
static inline vmd md_and(vmd a, vmd b)
{
    vmd m;
    m.lo = _mm_and_pd(a.lo, b.lo);
    m.hi = _mm_and_pd(a.hi, b.hi);
    return m;
}
static inline vmd md_or(vmd a, vmd b)
{
    vmd m;
    m.lo = _mm_or_pd(a.lo, b.lo);
    m.hi = _mm_or_pd(a.hi, b.hi);
    return m;
}
static inline vmd md_andnot(vmd a, vmd b) /* !a & b */
{
    vmd m;
    m.lo = _mm_andnot_pd(a.lo, b.lo);
    m.hi = _mm_andnot_pd(a.hi, b.hi);
    return m;
}
static inline vmd md_not(vmd a)
{
    __m128d ones = _mm_castsi128_pd(_mm_set1_epi32(-1));
    vmd m;
    m.lo = _mm_xor_pd(a.lo, ones);
    m.hi = _mm_xor_pd(a.hi, ones);
    return m;
}
static inline vmd md_from_bits(unsigned bits)
{
    vmd m;
    m.lo = _mm_castsi128_pd(_mm_set_epi32(-(int)((bits >> 1) & 1), -(int)((bits >> 1) & 1),
                                          -(int)(bits & 1), -(int)(bits & 1)));
    m.hi = _mm_castsi128_pd(_mm_set_epi32(-(int)((bits >> 3) & 1), -(int)((bits >> 3) & 1),
                                          -(int)((bits >> 2) & 1), -(int)((bits >> 2) & 1)));
    return m;
}
static inline vmd mf_to_md(vmf m)
{
    vmd r;
    r.lo = _mm_castps_pd(_mm_unpacklo_ps(m, m));
    r.hi = _mm_castps_pd(_mm_unpackhi_ps(m, m));
    return r;
}
static inline vmf md_to_mf(vmd m)
{
    return _mm_shuffle_ps(_mm_castpd_ps(m.lo), _mm_castpd_ps(m.hi), _MM_SHUFFLE(2, 0, 2, 0));
}

/* --- loads lane by lane ----------------------------------------------------- */

/* The voxel pairs (v[off], v[off + 1]) of one row, as floats. */
#define SC_PAIRS(name, T)                                                      \
    static inline void name(const void *data, vi off, vf *lo, vf *hi)          \
    {                                                                          \
        int32_t at[4];                                                         \
        _mm_storeu_si128((__m128i *)at, off);                                  \
        const T *p = (const T *)data;                                          \
        *lo = _mm_setr_ps((float)p[at[0]], (float)p[at[1]], (float)p[at[2]],   \
                          (float)p[at[3]]);                                    \
        *hi = _mm_setr_ps((float)p[at[0] + 1], (float)p[at[1] + 1],            \
                          (float)p[at[2] + 1], (float)p[at[3] + 1]);           \
    }
SC_PAIRS(pairs_u8, uint8_t)
/* Lane by lane there is no reason to read from off - 2. */
static inline void pairs_u8_from2(const void *data, vi off_minus_2, vf *lo, vf *hi)
{
    pairs_u8(data, _mm_add_epi32(off_minus_2, _mm_set1_epi32(2)), lo, hi);
}
SC_PAIRS(pairs_u16, uint16_t)
SC_PAIRS(pairs_i16, int16_t)
SC_PAIRS(pairs_f32, float)

/* Bytes at base[index], zero-extended. */
static inline vi gather_bytes(const uint8_t *base, vi index)
{
    int32_t at[4];
    _mm_storeu_si128((__m128i *)at, index);
    return _mm_setr_epi32(base[at[0]], base[at[1]], base[at[2]], base[at[3]]);
}

/* Table entries i and i + 1 of each lane: two 4-float rows per lane,
 * transposed into r g b a vectors. */
static inline void table_pairs(const float *rgba, vi i, vf e[8])
{
    int32_t at[4];
    _mm_storeu_si128((__m128i *)at, i);
    SC_UNROLL
    for (int h = 0; h < 2; h++) {
        __m128 r0 = _mm_loadu_ps(rgba + 4 * (size_t)at[0] + 4 * h);
        __m128 r1 = _mm_loadu_ps(rgba + 4 * (size_t)at[1] + 4 * h);
        __m128 r2 = _mm_loadu_ps(rgba + 4 * (size_t)at[2] + 4 * h);
        __m128 r3 = _mm_loadu_ps(rgba + 4 * (size_t)at[3] + 4 * h);
        _MM_TRANSPOSE4_PS(r0, r1, r2, r3);
        e[4 * h + 0] = r0;
        e[4 * h + 1] = r1;
        e[4 * h + 2] = r2;
        e[4 * h + 3] = r3;
    }
}

#include "render_kernel.h"

#endif /* SC_HAVE_X86_SIMD */
