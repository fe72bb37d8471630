/* avx256.h -- what the AVX2 and AVX-512 files share: both keep 8 float
 * lanes in 256-bit registers (AVX-512 differs in its masks, k registers,
 * and in a few instructions), so the plain float and integer primitives and
 * the voxel-pair gathers of uint8, uint16 and int16 are the same code.
 * Included by a file that defines vi (__m256i) and vf (__m256), compiled
 * with at least -mavx2.
 *
 * The voxel pairs (v[off], v[off + 1]) of one row, as floats.  The sampler
 * clamps the cell to n - 2, so off + 1 is inside the volume; only 8-bit
 * voxels need care not to read past its ends: a 32-bit load at off - 2 (at
 * 0 for the first two voxels) ends at off + 1 and a per-lane shift brings
 * the pair down (a flat volume of >= 8 voxels holds the first 4 bytes). */
#ifndef SEGCAST_SIMD_AVX256_H
#define SEGCAST_SIMD_AVX256_H

/* --- floats (no masks) ---------------------------------------------------- */
static inline vf vf_set1(float x) { return _mm256_set1_ps(x); }
static inline vf vf_zero(void) { return _mm256_setzero_ps(); }
static inline vf vf_load(const float *p) { return _mm256_loadu_ps(p); }
static inline void vf_store(float *p, vf a) { _mm256_storeu_ps(p, a); }
static inline vf vf_add(vf a, vf b) { return _mm256_add_ps(a, b); }
static inline vf vf_sub(vf a, vf b) { return _mm256_sub_ps(a, b); }
static inline vf vf_mul(vf a, vf b) { return _mm256_mul_ps(a, b); }
static inline vf vf_min(vf a, vf b) { return _mm256_min_ps(a, b); }
static inline vf vf_max(vf a, vf b) { return _mm256_max_ps(a, b); }
static inline vf vf_sqrt(vf a) { return _mm256_sqrt_ps(a); }
static inline vf vf_abs(vf a)
{
    return _mm256_castsi256_ps(
        _mm256_and_si256(_mm256_castps_si256(a), _mm256_set1_epi32(0x7fffffff)));
}
static inline vf vi_to_vf(vi a) { return _mm256_cvtepi32_ps(a); }
static inline vi vf_to_vi(vf a) { return _mm256_cvttps_epi32(a); }

/* --- 32-bit integers ----------------------------------------------------- */
static inline vi vi_set1(int32_t x) { return _mm256_set1_epi32(x); }
static inline vi vi_add(vi a, vi b) { return _mm256_add_epi32(a, b); }
static inline void vi_store(int32_t *p, vi a) { _mm256_storeu_si256((__m256i *)p, a); }

/* --- voxel-pair gathers ------------------------------------------------- */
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

#endif
