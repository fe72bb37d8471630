/*
 * blend.h -- the two accumulators that are not front-to-back composition
 * (segcast.h, "Back to front" and "Blend modes"):
 *
 *   sc_btf    back-to-front composition of the contributions of one ray,
 *             given front first: eq. 3 for samples, eq. 10 for segments;
 *   sc_reduce the maximum, minimum or mean of a ray's sample values (MIP,
 *             MinIP, average intensity), a segment counting n times.
 *
 * C99 that OpenCL C also compiles (kernel/types.h).
 */
#ifndef SC_KERNEL_BLEND_H
#define SC_KERNEL_BLEND_H

#include "kernel/types.h"

/* --- Back to front ------------------------------------------------------- */

/* Eq. 3 needs the ray's last contribution first, but samples (and adaptive
 * segments, whose ends only a front-to-back scan finds) come front first.
 * Rather than keep all of them, the recurrence runs over groups: level 0
 * holds up to SC_BTF_GROUP consecutive contributions; a full group is
 * composited back to front into one contribution of level 1, and so on.
 * `over` is associative, so the result is eq. 3's in exact arithmetic.  16
 * per group and 7 levels hold 2^28 contributions, more than the
 * SEGCAST_MAX_RAY_SAMPLES a render takes; past that (segcast_composite's
 * unbounded rays) the top level folds into its own first entry, which
 * keeps the order.  Each entry: premultiplied r, g, b and opacity. */
#define SC_BTF_GROUP 16
#define SC_BTF_LEVELS 7

typedef struct sc_btf {
    sc_real entry[SC_BTF_LEVELS][SC_BTF_GROUP][4];
    uint32_t count[SC_BTF_LEVELS];
} sc_btf;

SC_KINLINE void sc_btf_start(sc_btf *b)
{
    for (int l = 0; l < SC_BTF_LEVELS; l++) b->count[l] = 0;
}

/* C' = C_i + (1 - A_i) C'_{i+1} (eq. 3 / eq. 10) over entries n-1 .. 0 of
 * one level, starting from `behind` (what lies behind them). */
SC_KINLINE void sc_btf_fold(sc_real entry[][4], uint32_t n, const sc_real behind[4],
                               sc_real out[4])
{
    sc_real acc[4];
    for (int c = 0; c < 4; c++) acc[c] = behind[c];
    for (uint32_t i = n; i-- > 0;) {
        sc_real t = 1 - entry[i][3];
        for (int c = 0; c < 4; c++) acc[c] = entry[i][c] + t * acc[c];
    }
    for (int c = 0; c < 4; c++) out[c] = acc[c];
}

/* Appends the next contribution (premultiplied colour c, opacity a). */
SC_KINLINE void sc_btf_push(sc_btf *b, sc_real r, sc_real g, sc_real bl, sc_real a)
{
    const sc_real none[4] = {0, 0, 0, 0};
    sc_real v[4] = {r, g, bl, a};
    for (int l = 0; l < SC_BTF_LEVELS; l++) {
        uint32_t n = b->count[l];
        for (int c = 0; c < 4; c++) b->entry[l][n][c] = v[c];
        b->count[l] = ++n;
        if (n < SC_BTF_GROUP) return;
        /* A full group becomes one entry of the level above; the top level
         * folds into its own first entry. */
        sc_btf_fold(b->entry[l], n, none, v);
        b->count[l] = 0;
        if (l == SC_BTF_LEVELS - 1) {
            for (int c = 0; c < 4; c++) b->entry[l][0][c] = v[c];
            b->count[l] = 1;
        }
    }
}

/* The ray's composite: each level lies in front of the levels below it. */
SC_KINLINE void sc_btf_result(sc_btf *b, sc_real out[4])
{
    sc_real acc[4] = {0, 0, 0, 0};
    for (int l = 0; l < SC_BTF_LEVELS; l++) sc_btf_fold(b->entry[l], b->count[l], acc, acc);
    for (int c = 0; c < 4; c++) out[c] = acc[c];
}

/* --- MIP, MinIP, average -------------------------------------------------- */

/* The blend mode numbers of segcast_blend. */
#define SC_BLEND_COMPOSITE 0
#define SC_BLEND_MIP 1
#define SC_BLEND_MINIP 2
#define SC_BLEND_AVERAGE 3

typedef struct sc_reduce {
    sc_real value;   /* running maximum, minimum, or sum */
    sc_real weight;  /* samples counted (a segment of n: n) */
} sc_reduce;

SC_KINLINE void sc_reduce_start(sc_reduce *r)
{
    r->value = 0;
    r->weight = 0;
}

/* Counts value v n times; NaN is ignored (it has no order). */
SC_KINLINE void sc_reduce_push(sc_reduce *r, int blend, float v, uint32_t n)
{
    if (v != v || n == 0) return;
    sc_real x = (sc_real)v;
    if (blend == SC_BLEND_AVERAGE) r->value += (sc_real)n * x;
    else if (r->weight == 0 || (blend == SC_BLEND_MIP ? x > r->value : x < r->value))
        r->value = x;
    r->weight += (sc_real)n;
}

/* Whether values in [lo, hi] (a brick's bounds; lo > hi: no value but
 * NaN) can change a maximum (MIP) or minimum (MinIP) so far: the rule that
 * lets a projection skip bricks (segcast.h, "Blend modes"). */
SC_KINLINE int sc_reduce_can_change(const sc_reduce *r, int blend, float lo, float hi)
{
    if (!(lo <= hi)) return 0;
    if (r->weight == 0) return 1;
    return blend == SC_BLEND_MIP ? (sc_real)hi > r->value : (sc_real)lo < r->value;
}

/* The reduced value; 0 when the ray had no (non-NaN) sample. */
SC_KINLINE int sc_reduce_result(const sc_reduce *r, int blend, float *v)
{
    if (r->weight == 0) return 0;
    *v = (float)(blend == SC_BLEND_AVERAGE ? r->value / r->weight : r->value);
    return 1;
}

#endif /* SC_KERNEL_BLEND_H */
