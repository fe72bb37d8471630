/*
 * kernel/classify.h -- the per-render classification table and its
 * lookup.  lib/classify.c builds the table: the TF's entries
 * opacity-corrected for the sample distance, alpha_k = 1 - (1 - a_k)^(dt /
 * unit) (eq. 7's A W with real n); colour left non-premultiplied.
 */
#ifndef SC_KERNEL_CLASSIFY_H
#define SC_KERNEL_CLASSIFY_H

#include "kernel/types.h"

typedef struct sc_table {
    uint32_t entries;   /* K >= 2 */
    float lo;           /* domain start */
    float scale;        /* (K - 1) / (hi - lo): position = (v - lo) * scale */
    float last;         /* K - 1, as float */
    SC_GLOBAL const float *rgba; /* K * 4: r, g, b, alpha (corrected) */
    sc_real dt_over_unit;        /* what it was corrected for (host) */
} sc_table;

/* Channel c (r, g, b, alpha) of entry i.  The host's table interleaves
 * the channels; an includer may store them apart (SC_TABLE_PLANAR: all
 * reds, then all greens ...), as cl/render.cl's packet kernels do: there
 * the four reads of an entry are not adjacent, so the compiler does not
 * pack them into a vector, which would keep it from vectorising across
 * rays.  The same values either way. */
#if defined(SC_TABLE_PLANAR) && SC_TABLE_PLANAR
#define SC_TABLE_AT(t, i, c) ((t)->rgba[(uint64_t)(c) * (t)->entries + (i)])
#else
#define SC_TABLE_AT(t, i, c) ((t)->rgba[4 * (uint64_t)(i) + (c)])
#endif

/* Linear interpolation in the corrected table; returns the per-sample
 * opacity alpha and writes the non-premultiplied colour.  NaN is
 * transparent. */
SC_KINLINE float sc_classify(const sc_table *t, float v, float rgb[3])
{
    if (v != v) {
        rgb[0] = rgb[1] = rgb[2] = 0.0f;
        return 0.0f;
    }
    float f = (v - t->lo) * t->scale;
    if (f < 0.0f) f = 0.0f;
    if (f > t->last) f = t->last;
    uint32_t i = (uint32_t)f;
    if (i > t->entries - 2) i = t->entries - 2;
    float w = f - (float)i;
    SC_UNROLL_LOOP
    for (int c = 0; c < 3; c++)
        rgb[c] = SC_TABLE_AT(t, i, c) + w * (SC_TABLE_AT(t, i + 1, c) - SC_TABLE_AT(t, i, c));
    return SC_TABLE_AT(t, i, 3) + w * (SC_TABLE_AT(t, i + 1, 3) - SC_TABLE_AT(t, i, 3));
}

#endif /* SC_KERNEL_CLASSIFY_H */
