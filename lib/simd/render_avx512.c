/*
 * render_avx512.c -- the AVX-512 (F, BW, DQ, VL) tile renderer: 16 rays per
 * packet, floats and indices in zmm, lane masks in k registers.  Compiled
 * with -mavx512f -mavx512bw -mavx512dq -mavx512vl -mfma; nothing here runs
 * before dispatch.c checked cpuid and xgetbv.
 *
 * This file only defines the vector primitives; the algorithm is the
 * shared kernel (render_kernel.h), the same for every ISA.
 */
#include "simd.h"

#ifdef SC_HAVE_X86_SIMD
#include <immintrin.h>

#define SC_W 16
#define SC_FN(name) name##_avx512

typedef __m512 vf;
typedef __m512i vi;
typedef __mmask16 vm;

/* --- floats -------------------------------------------------------------- */
static inline vf vf_set1(float x) { return _mm512_set1_ps(x); }
static inline vf vf_zero(void) { return _mm512_setzero_ps(); }
static inline vf vf_load(const float *p) { return _mm512_loadu_ps(p); }
static inline void vf_store(float *p, vf a) { _mm512_storeu_ps(p, a); }
static inline vf vf_add(vf a, vf b) { return _mm512_add_ps(a, b); }
static inline vf vf_sub(vf a, vf b) { return _mm512_sub_ps(a, b); }
static inline vf vf_mul(vf a, vf b) { return _mm512_mul_ps(a, b); }
static inline vf vf_div(vf a, vf b) { return _mm512_div_ps(a, b); }
static inline vf vf_madd(vf a, vf b, vf c) { return _mm512_fmadd_ps(a, b, c); } /* a b + c */
/* min and max return the second operand when either is NaN (x86), which is
 * what the clamps need: max(NaN, 0) = 0. */
static inline vf vf_min(vf a, vf b) { return _mm512_min_ps(a, b); }
static inline vf vf_max(vf a, vf b) { return _mm512_max_ps(a, b); }
static inline vf vf_floor(vf a)
{
    return _mm512_roundscale_ps(a, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC);
}
static inline vf vf_sqrt(vf a) { return _mm512_sqrt_ps(a); }
static inline vf vf_abs(vf a)
{
    return _mm512_castsi512_ps(
        _mm512_and_si512(_mm512_castps_si512(a), _mm512_set1_epi32(0x7fffffff)));
}
static inline vf vf_blend(vm m, vf a, vf b) { return _mm512_mask_blend_ps(m, b, a); } /* m ? a : b */
static inline vm vf_lt(vf a, vf b) { return _mm512_cmp_ps_mask(a, b, _CMP_LT_OQ); }
static inline vm vf_le(vf a, vf b) { return _mm512_cmp_ps_mask(a, b, _CMP_LE_OQ); }
static inline vm vf_gt(vf a, vf b) { return _mm512_cmp_ps_mask(a, b, _CMP_GT_OQ); }
static inline vm vf_ge(vf a, vf b) { return _mm512_cmp_ps_mask(a, b, _CMP_GE_OQ); }
static inline vm vf_isnan(vf a) { return _mm512_cmp_ps_mask(a, a, _CMP_UNORD_Q); }
static inline vf vi_to_vf(vi a) { return _mm512_cvtepi32_ps(a); }
static inline vi vf_to_vi(vf a) { return _mm512_cvttps_epi32(a); }

/* --- 32-bit integers ----------------------------------------------------- */
static inline vi vi_set1(int32_t x) { return _mm512_set1_epi32(x); }
static inline vi vi_add(vi a, vi b) { return _mm512_add_epi32(a, b); }
static inline vi vi_mullo(vi a, vi b) { return _mm512_mullo_epi32(a, b); }
static inline vi vi_srl(vi a, int n) { return _mm512_srl_epi32(a, _mm_cvtsi32_si128(n)); }
static inline vi vi_sll(vi a, int n) { return _mm512_sll_epi32(a, _mm_cvtsi32_si128(n)); }
static inline vf vi_as_vf(vi a) { return _mm512_castsi512_ps(a); } /* the bits */
static inline void vi_store(int32_t *p, vi a) { _mm512_storeu_si512((void *)p, a); }
static inline vi vi_and(vi a, vi b) { return _mm512_and_si512(a, b); }
/* The 32-bit word pairs (base[off], base[off + 1]) (lanes_shade.h's
 * gradient table). */
static inline void pairs_u32(const uint32_t *base, vi off, vm need, vi *lo, vi *hi)
{
    (void)need;
    *lo = _mm512_i32gather_epi32(off, (const void *)base, 4);
    *hi = _mm512_i32gather_epi32(off, (const void *)(base + 1), 4);
}
/* Bit l: lane l is not zero. */
static inline unsigned vi_nonzero_bits(vi a) { return (unsigned)_mm512_test_epi32_mask(a, a); }
/* Bit l: lane l is negative. */
static inline unsigned vi_signs(vi a) { return (unsigned)_mm512_movepi32_mask(a); }

/* --- masks --------------------------------------------------------------- */
static inline unsigned m_bits(vm m) { return (unsigned)m; }
static inline vm m_and(vm a, vm b) { return (vm)(a & b); }
static inline vm m_or(vm a, vm b) { return (vm)(a | b); }
static inline vm m_andnot(vm a, vm b) { return (vm)(~a & b); } /* !a & b */
static inline vm m_not(vm a) { return (vm)~a; }
static inline vm m_from_bits(unsigned bits) { return (vm)bits; }

/* --- gathers ------------------------------------------------------------- */

/* The voxel pairs (v[off], v[off + 1]) of one row, as floats; 8-bit pairs
 * as in render_avx2.c: a 32-bit load that ends at off + 1, never past the
 * volume. */
static inline void pairs_u8(const void *data, vi off, vf *lo, vf *hi)
{
    vi start = _mm512_max_epi32(_mm512_sub_epi32(off, _mm512_set1_epi32(2)),
                                _mm512_setzero_si512());
    vi shift = _mm512_slli_epi32(_mm512_sub_epi32(off, start), 3);
    vi g = _mm512_srlv_epi32(_mm512_i32gather_epi32(start, data, 1), shift);
    vi byte = _mm512_set1_epi32(0xff);
    *lo = _mm512_cvtepi32_ps(_mm512_and_si512(g, byte));
    *hi = _mm512_cvtepi32_ps(_mm512_and_si512(_mm512_srli_epi32(g, 8), byte));
}
/* The same for off >= 2 (given as off - 2). */
static inline void pairs_u8_from2(const void *data, vi off_minus_2, vf *lo, vf *hi)
{
    vi g = _mm512_srli_epi32(_mm512_i32gather_epi32(off_minus_2, data, 1), 16);
    *lo = _mm512_cvtepi32_ps(_mm512_and_si512(g, _mm512_set1_epi32(0xff)));
    *hi = _mm512_cvtepi32_ps(_mm512_srli_epi32(g, 8));
}
static inline void pairs_u16(const void *data, vi off, vf *lo, vf *hi)
{
    vi g = _mm512_i32gather_epi32(off, data, 2);
    *lo = _mm512_cvtepi32_ps(_mm512_and_si512(g, _mm512_set1_epi32(0xffff)));
    *hi = _mm512_cvtepi32_ps(_mm512_srli_epi32(g, 16));
}
static inline void pairs_i16(const void *data, vi off, vf *lo, vf *hi)
{
    vi g = _mm512_i32gather_epi32(off, data, 2);
    *lo = _mm512_cvtepi32_ps(_mm512_srai_epi32(_mm512_slli_epi32(g, 16), 16));
    *hi = _mm512_cvtepi32_ps(_mm512_srai_epi32(g, 16));
}
static inline void pairs_f32(const void *data, vi off, vf *lo, vf *hi)
{
    const float *f = (const float *)data;
    *lo = _mm512_i32gather_ps(off, f, 4);
    *hi = _mm512_i32gather_ps(off, f + 1, 4);
}

/* Bytes at base[index] (32-bit loads: base has 3 readable bytes past the
 * last index), zero-extended. */
static inline vi gather_bytes(const uint8_t *base, vi index)
{
    return _mm512_and_si512(_mm512_i32gather_epi32(index, (const void *)base, 1),
                            _mm512_set1_epi32(0xff));
}

/* Table entries i and i + 1 (r g b a r g b a) of each lane. */
static inline void table_pairs(const float *rgba, vi i, vf e[8])
{
    vi at = _mm512_slli_epi32(i, 2);
    SC_UNROLL
    for (int c = 0; c < 8; c++) e[c] = _mm512_i32gather_ps(at, rgba + c, 4);
}

/* --- scatters ------------------------------------------------------------ */

/* base[index[l]] = v[l] for the lanes l in bits (render_kernel.h's
 * scatter_f, which without this stores every lane). */
#define SC_HAVE_SCATTER 1
static inline void scatter_f(float *base, vi index, vf v, unsigned bits)
{
    _mm512_mask_i32scatter_ps(base, (__mmask16)bits, index, v, 4);
}

#include "render_kernel.h"

#endif /* SC_HAVE_X86_SIMD */
