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
    SC_GLOBAL const float *e = t->rgba + 4 * (uint64_t)i;
    rgb[0] = e[0] + w * (e[4] - e[0]);
    rgb[1] = e[1] + w * (e[5] - e[1]);
    rgb[2] = e[2] + w * (e[6] - e[2]);
    return e[3] + w * (e[7] - e[3]);
}

#endif /* SC_KERNEL_CLASSIFY_H */
