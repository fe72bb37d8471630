/*
 * render_sse2.c -- the SSE2 tile renderer: 4 rays per packet in xmm.  SSE2
 * has no gather, no floor and no 32-bit multiply, so the voxel pairs and
 * the table entries are loaded lane by lane (the table rows as 4-float
 * loads and a transpose) and the other two are composed of what SSE2 has;
 * the arithmetic is vector.  Compiled with -msse2 (the x86-64 baseline).
 * The algorithm is the shared kernel (render_kernel.h).
 */
#include "simd.h"

#ifdef SC_HAVE_X86_SIMD
#include <emmintrin.h>

#define SC_W 4
#define SC_FN(name) name##_sse2

typedef __m128 vf;
typedef __m128i vi;
typedef __m128 vm;   /* all-ones lanes */

/* --- floats -------------------------------------------------------------- */
static inline vf vf_set1(float x) { return _mm_set1_ps(x); }
static inline vf vf_zero(void) { return _mm_setzero_ps(); }
static inline vf vf_load(const float *p) { return _mm_loadu_ps(p); }
static inline void vf_store(float *p, vf a) { _mm_storeu_ps(p, a); }
static inline vf vf_add(vf a, vf b) { return _mm_add_ps(a, b); }
static inline vf vf_sub(vf a, vf b) { return _mm_sub_ps(a, b); }
static inline vf vf_mul(vf a, vf b) { return _mm_mul_ps(a, b); }
static inline vf vf_div(vf a, vf b) { return _mm_div_ps(a, b); }
/* a b + c, rounded twice: SSE2 has no FMA. */
static inline vf vf_madd(vf a, vf b, vf c) { return _mm_add_ps(_mm_mul_ps(a, b), c); }
/* x86 min and max return the second operand when either is NaN. */
static inline vf vf_min(vf a, vf b) { return _mm_min_ps(a, b); }
static inline vf vf_max(vf a, vf b) { return _mm_max_ps(a, b); }
static inline vf vf_sqrt(vf a) { return _mm_sqrt_ps(a); }
static inline vf vf_abs(vf a)
{
    return _mm_castsi128_ps(_mm_and_si128(_mm_castps_si128(a), _mm_set1_epi32(0x7fffffff)));
}
static inline vf vf_blend(vm m, vf a, vf b) /* m ? a : b */
{
    return _mm_or_ps(_mm_and_ps(m, a), _mm_andnot_ps(m, b));
}
static inline vm vf_lt(vf a, vf b) { return _mm_cmplt_ps(a, b); }
static inline vm vf_le(vf a, vf b) { return _mm_cmple_ps(a, b); }
static inline vm vf_gt(vf a, vf b) { return _mm_cmpgt_ps(a, b); }
static inline vm vf_ge(vf a, vf b) { return _mm_cmpge_ps(a, b); }
static inline vm vf_isnan(vf a) { return _mm_cmpunord_ps(a, a); }
static inline vf vi_to_vf(vi a) { return _mm_cvtepi32_ps(a); }
static inline vi vf_to_vi(vf a) { return _mm_cvttps_epi32(a); }
/* floor(a) for |a| < 2^31: truncate, then one less where that rounded up
 * (negative non-integers). */
static inline vf vf_floor(vf a)
{
    vf t = _mm_cvtepi32_ps(_mm_cvttps_epi32(a));
    return _mm_sub_ps(t, _mm_and_ps(_mm_cmpgt_ps(t, a), _mm_set1_ps(1.0f)));
}

/* --- 32-bit integers ----------------------------------------------------- */
static inline vi vi_set1(int32_t x) { return _mm_set1_epi32(x); }
static inline vi vi_add(vi a, vi b) { return _mm_add_epi32(a, b); }
/* The low 32 bits of the products, from the two 32 x 32 -> 64 multiplies
 * of the even and the odd lanes. */
static inline vi vi_mullo(vi a, vi b)
{
    __m128i even = _mm_mul_epu32(a, b);
    __m128i odd = _mm_mul_epu32(_mm_srli_epi64(a, 32), _mm_srli_epi64(b, 32));
    return _mm_unpacklo_epi32(_mm_shuffle_epi32(even, _MM_SHUFFLE(0, 0, 2, 0)),
                              _mm_shuffle_epi32(odd, _MM_SHUFFLE(0, 0, 2, 0)));
}
static inline vi vi_srl(vi a, int n) { return _mm_srl_epi32(a, _mm_cvtsi32_si128(n)); }
static inline vi vi_sll(vi a, int n) { return _mm_sll_epi32(a, _mm_cvtsi32_si128(n)); }
static inline vf vi_as_vf(vi a) { return _mm_castsi128_ps(a); } /* the bits */
static inline void vi_store(int32_t *p, vi a) { _mm_storeu_si128((__m128i *)p, a); }
static inline vi vi_and(vi a, vi b) { return _mm_and_si128(a, b); }
/* The 32-bit word pairs (base[off], base[off + 1]) (lanes_shade.h's
 * gradient table), lane by lane. */
static inline void pairs_u32(const uint32_t *base, vi off, vm need, vi *lo, vi *hi)
{
    (void)need;
    int32_t at[4];
    _mm_storeu_si128((__m128i *)at, off);
    *lo = _mm_setr_epi32((int)base[at[0]], (int)base[at[1]], (int)base[at[2]], (int)base[at[3]]);
    *hi = _mm_setr_epi32((int)base[at[0] + 1], (int)base[at[1] + 1], (int)base[at[2] + 1],
                         (int)base[at[3] + 1]);
}
/* Bit l: lane l is not zero. */
static inline unsigned vi_nonzero_bits(vi a)
{
    __m128i zero = _mm_cmpeq_epi32(a, _mm_setzero_si128());
    return (unsigned)_mm_movemask_ps(_mm_castsi128_ps(zero)) ^ 0xfu;
}
/* Bit l: lane l is negative. */
static inline unsigned vi_signs(vi a) { return (unsigned)_mm_movemask_ps(_mm_castsi128_ps(a)); }

/* --- masks --------------------------------------------------------------- */
static inline unsigned m_bits(vm m) { return (unsigned)_mm_movemask_ps(m); }
static inline vm m_and(vm a, vm b) { return _mm_and_ps(a, b); }
static inline vm m_or(vm a, vm b) { return _mm_or_ps(a, b); }
static inline vm m_andnot(vm a, vm b) { return _mm_andnot_ps(a, b); } /* !a & b */
static inline vm m_not(vm a) { return _mm_xor_ps(a, _mm_castsi128_ps(_mm_set1_epi32(-1))); }
static inline vm m_from_bits(unsigned bits)
{
    const __m128i lane_bits = _mm_setr_epi32(1, 2, 4, 8);
    __m128i b = _mm_and_si128(_mm_set1_epi32((int)bits), lane_bits);
    return _mm_castsi128_ps(_mm_cmpeq_epi32(b, lane_bits));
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
