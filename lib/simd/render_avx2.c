/*
 * render_avx2.c -- the AVX2 tile renderer: 8 rays per packet, floats and
 * indices in ymm, lane masks as vectors.  Compiled with -mavx2 -mfma;
 * nothing here runs before dispatch.c checked cpuid and xgetbv.  The
 * algorithm is the shared kernel (render_kernel.h).
 */
#include "simd.h"

#ifdef SC_HAVE_X86_SIMD
#include <immintrin.h>

#define SC_W 8
#define SC_FN(name) name##_avx2

typedef __m256 vf;
typedef __m256i vi;
typedef __m256 vm;   /* all-ones lanes */

/* --- floats -------------------------------------------------------------- */
static inline vf vf_set1(float x) { return _mm256_set1_ps(x); }
static inline vf vf_zero(void) { return _mm256_setzero_ps(); }
static inline vf vf_load(const float *p) { return _mm256_loadu_ps(p); }
static inline void vf_store(float *p, vf a) { _mm256_storeu_ps(p, a); }
static inline vf vf_add(vf a, vf b) { return _mm256_add_ps(a, b); }
static inline vf vf_sub(vf a, vf b) { return _mm256_sub_ps(a, b); }
static inline vf vf_mul(vf a, vf b) { return _mm256_mul_ps(a, b); }
static inline vf vf_div(vf a, vf b) { return _mm256_div_ps(a, b); }
static inline vf vf_madd(vf a, vf b, vf c) { return _mm256_fmadd_ps(a, b, c); } /* a b + c */
/* min and max return the second operand when either is NaN (x86), which is
 * what the clamps need: max(NaN, 0) = 0. */
static inline vf vf_min(vf a, vf b) { return _mm256_min_ps(a, b); }
static inline vf vf_max(vf a, vf b) { return _mm256_max_ps(a, b); }
static inline vf vf_floor(vf a) { return _mm256_floor_ps(a); }
static inline vf vf_sqrt(vf a) { return _mm256_sqrt_ps(a); }
static inline vf vf_abs(vf a)
{
    return _mm256_castsi256_ps(
        _mm256_and_si256(_mm256_castps_si256(a), _mm256_set1_epi32(0x7fffffff)));
}
static inline vf vf_blend(vm m, vf a, vf b) { return _mm256_blendv_ps(b, a, m); } /* m ? a : b */
static inline vm vf_lt(vf a, vf b) { return _mm256_cmp_ps(a, b, _CMP_LT_OQ); }
static inline vm vf_le(vf a, vf b) { return _mm256_cmp_ps(a, b, _CMP_LE_OQ); }
static inline vm vf_gt(vf a, vf b) { return _mm256_cmp_ps(a, b, _CMP_GT_OQ); }
static inline vm vf_ge(vf a, vf b) { return _mm256_cmp_ps(a, b, _CMP_GE_OQ); }
static inline vm vf_isnan(vf a) { return _mm256_cmp_ps(a, a, _CMP_UNORD_Q); }
static inline vf vi_to_vf(vi a) { return _mm256_cvtepi32_ps(a); }
static inline vi vf_to_vi(vf a) { return _mm256_cvttps_epi32(a); }

/* --- 32-bit integers ----------------------------------------------------- */
static inline vi vi_set1(int32_t x) { return _mm256_set1_epi32(x); }
static inline vi vi_add(vi a, vi b) { return _mm256_add_epi32(a, b); }
static inline vi vi_mullo(vi a, vi b) { return _mm256_mullo_epi32(a, b); }
static inline vi vi_srl(vi a, int n) { return _mm256_srl_epi32(a, _mm_cvtsi32_si128(n)); }
static inline vi vi_sll(vi a, int n) { return _mm256_sll_epi32(a, _mm_cvtsi32_si128(n)); }
static inline vf vi_as_vf(vi a) { return _mm256_castsi256_ps(a); } /* the bits */
static inline void vi_store(int32_t *p, vi a) { _mm256_storeu_si256((__m256i *)p, a); }
static inline vi vi_and(vi a, vi b) { return _mm256_and_si256(a, b); }
/* The 32-bit word pairs (base[off], base[off + 1]) (lanes_shade.h's
 * gradient table), for the lanes in `need` (the others get anything).  As
 * for table_pairs, a 64-bit load per lane and a transpose cost less than
 * gathers: shaded TRC of ch2-anterior (1 thread, alternating runs, minima
 * of 9) took 979 ms with masked gathers of 64-bit pairs, 877 ms so; 8
 * gathers of words were slower still. */
static inline void pairs_u32(const uint32_t *base, vi off, vm need, vi *lo, vi *hi)
{
    int32_t at[8];
    (void)need;
    _mm256_storeu_si256((__m256i *)at, off);
    __m128i q[8];
    SC_UNROLL
    for (int l = 0; l < 8; l++) q[l] = _mm_loadl_epi64((const __m128i *)(const void *)(base + at[l]));
    /* a = lanes 0 1 | 4 5, b = lanes 2 3 | 6 7, each as (lo, hi) pairs. */
    __m256 a = _mm256_castsi256_ps(_mm256_inserti128_si256(
        _mm256_castsi128_si256(_mm_unpacklo_epi64(q[0], q[1])), _mm_unpacklo_epi64(q[4], q[5]), 1));
    __m256 b = _mm256_castsi256_ps(_mm256_inserti128_si256(
        _mm256_castsi128_si256(_mm_unpacklo_epi64(q[2], q[3])), _mm_unpacklo_epi64(q[6], q[7]), 1));
    /* Per 128-bit half: lanes 0 1 2 3 | 4 5 6 7. */
    *lo = _mm256_castps_si256(_mm256_shuffle_ps(a, b, _MM_SHUFFLE(2, 0, 2, 0)));
    *hi = _mm256_castps_si256(_mm256_shuffle_ps(a, b, _MM_SHUFFLE(3, 1, 3, 1)));
}
/* The word pairs of a cell's 4 x rows, (base[off + r], base[off + r + 1])
 * for r = 0, row, plane, row + plane, into lo[k], hi[k] (k = y + 2 z): the
 * lanes' offsets are read back once and each lane's 4 loads share its
 * address (pairs_u32 four times reads them back 4 times). */
#define SC_HAS_CELL_WORDS_U32 1
static inline void cell_words_u32(const uint32_t *base, vi off, ptrdiff_t row, ptrdiff_t plane,
                                  vi lo[4], vi hi[4])
{
    int32_t at[8];
    _mm256_storeu_si256((__m256i *)at, off);
    const uint32_t *p[8];
    SC_UNROLL
    for (int l = 0; l < 8; l++) p[l] = base + at[l];
    const ptrdiff_t r[4] = {0, row, plane, row + plane};
    SC_UNROLL
    for (int k = 0; k < 4; k++) {
        __m128i q[8];
        SC_UNROLL
        for (int l = 0; l < 8; l++) q[l] = _mm_loadl_epi64((const __m128i *)(const void *)(p[l] + r[k]));
        __m256 a = _mm256_castsi256_ps(_mm256_inserti128_si256(
            _mm256_castsi128_si256(_mm_unpacklo_epi64(q[0], q[1])), _mm_unpacklo_epi64(q[4], q[5]), 1));
        __m256 b = _mm256_castsi256_ps(_mm256_inserti128_si256(
            _mm256_castsi128_si256(_mm_unpacklo_epi64(q[2], q[3])), _mm_unpacklo_epi64(q[6], q[7]), 1));
        lo[k] = _mm256_castps_si256(_mm256_shuffle_ps(a, b, _MM_SHUFFLE(2, 0, 2, 0)));
        hi[k] = _mm256_castps_si256(_mm256_shuffle_ps(a, b, _MM_SHUFFLE(3, 1, 3, 1)));
    }
}
/* Bit l: lane l is not zero. */
static inline unsigned vi_nonzero_bits(vi a)
{
    vi zero = _mm256_cmpeq_epi32(a, _mm256_setzero_si256());
    return (unsigned)_mm256_movemask_ps(_mm256_castsi256_ps(zero)) ^ 0xffu;
}
/* Bit l: lane l is negative. */
static inline unsigned vi_signs(vi a) { return (unsigned)_mm256_movemask_ps(_mm256_castsi256_ps(a)); }

/* --- masks --------------------------------------------------------------- */
static inline unsigned m_bits(vm m) { return (unsigned)_mm256_movemask_ps(m); }
static inline vm m_and(vm a, vm b) { return _mm256_and_ps(a, b); }
static inline vm m_or(vm a, vm b) { return _mm256_or_ps(a, b); }
static inline vm m_andnot(vm a, vm b) { return _mm256_andnot_ps(a, b); } /* !a & b */
static inline vm m_not(vm a) { return _mm256_xor_ps(a, _mm256_castsi256_ps(_mm256_set1_epi32(-1))); }
static inline vm m_from_bits(unsigned bits)
{
    const __m256i lane_bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
    __m256i b = _mm256_and_si256(_mm256_set1_epi32((int)bits), lane_bits);
    return _mm256_castsi256_ps(_mm256_cmpeq_epi32(b, lane_bits));
}

/* --- gathers ------------------------------------------------------------- */

/* The voxel pairs (v[off], v[off + 1]) of one row, as floats.  The sampler
 * clamps the cell to n - 2, so off + 1 is inside the volume; only 8-bit
 * voxels need care not to read past its ends: a 32-bit load at off - 2 (at
 * 0 for the first two voxels) ends at off + 1 and a per-lane shift brings
 * the pair down (a volume of >= 8 voxels holds the first 4 bytes). */
static inline void pairs_u8(const void *data, vi off, vf *lo, vf *hi)
{
    vi start = _mm256_max_epi32(_mm256_sub_epi32(off, _mm256_set1_epi32(2)),
                                _mm256_setzero_si256());
    vi shift = _mm256_slli_epi32(_mm256_sub_epi32(off, start), 3);
    vi g = _mm256_srlv_epi32(_mm256_i32gather_epi32((const int *)data, start, 1), shift);
    vi byte = _mm256_set1_epi32(0xff);
    *lo = _mm256_cvtepi32_ps(_mm256_and_si256(g, byte));
    *hi = _mm256_cvtepi32_ps(_mm256_and_si256(_mm256_srli_epi32(g, 8), byte));
}
/* The same for off >= 2 (given as off - 2): the 32 bits at off - 2 end
 * at off + 1, whose upper half is the pair. */
static inline void pairs_u8_from2(const void *data, vi off_minus_2, vf *lo, vf *hi)
{
    vi g = _mm256_srli_epi32(_mm256_i32gather_epi32((const int *)data, off_minus_2, 1), 16);
    *lo = _mm256_cvtepi32_ps(_mm256_and_si256(g, _mm256_set1_epi32(0xff)));
    *hi = _mm256_cvtepi32_ps(_mm256_srli_epi32(g, 8));
}
static inline void pairs_u16(const void *data, vi off, vf *lo, vf *hi)
{
    vi g = _mm256_i32gather_epi32((const int *)data, off, 2);
    *lo = _mm256_cvtepi32_ps(_mm256_and_si256(g, _mm256_set1_epi32(0xffff)));
    *hi = _mm256_cvtepi32_ps(_mm256_srli_epi32(g, 16));
}
static inline void pairs_i16(const void *data, vi off, vf *lo, vf *hi)
{
    vi g = _mm256_i32gather_epi32((const int *)data, off, 2);
    *lo = _mm256_cvtepi32_ps(_mm256_srai_epi32(_mm256_slli_epi32(g, 16), 16));
    *hi = _mm256_cvtepi32_ps(_mm256_srai_epi32(g, 16));
}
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

/* Table entries i and i + 1 (r g b a r g b a) of each lane.  Eight
 * gathers of 8 floats cost more than loading each lane's two entries (8
 * contiguous floats) and transposing: entry rows of lanes l and l + 4 share
 * a register, so one in-lane 4 x 4 transpose per entry gives r, g, b, a of
 * all 8 lanes. */
static inline void table_pairs(const float *rgba, vi i, vf e[8])
{
    int32_t at[8];
    vi_store(at, i);
    SC_UNROLL
    for (int h = 0; h < 2; h++) {
        __m256 r[4];
        SC_UNROLL
        for (int l = 0; l < 4; l++)
            r[l] = _mm256_insertf128_ps(
                _mm256_castps128_ps256(_mm_loadu_ps(rgba + 4 * (size_t)at[l] + 4 * h)),
                _mm_loadu_ps(rgba + 4 * (size_t)at[l + 4] + 4 * h), 1);
        __m256 t0 = _mm256_unpacklo_ps(r[0], r[1]), t1 = _mm256_unpackhi_ps(r[0], r[1]);
        __m256 t2 = _mm256_unpacklo_ps(r[2], r[3]), t3 = _mm256_unpackhi_ps(r[2], r[3]);
        e[4 * h + 0] = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(1, 0, 1, 0));
        e[4 * h + 1] = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(3, 2, 3, 2));
        e[4 * h + 2] = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(1, 0, 1, 0));
        e[4 * h + 3] = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(3, 2, 3, 2));
    }
}

#include "render_kernel.h"

#endif /* SC_HAVE_X86_SIMD */
