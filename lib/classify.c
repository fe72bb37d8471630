/*
 * classify.c -- the per-render classification table: the TF's entries
 * opacity-corrected for the sample distance (see compose.h for the lookup).
 */
#include "internal.h"

#include <math.h>

/* The opacity of a path of r units through a medium of opacity a per unit:
 * 1 - (1 - a)^r, as -expm1(r log1p(-a)) so that faint entries keep their
 * digits (1 - pow(1 - a, r) loses them all for a below float epsilon).
 * This is eq. 7's A*W with real n = r. */
static double corrected_opacity(double a, double r)
{
    if (a <= 0.0) return 0.0;
    if (a >= 1.0) return 1.0;
    double alpha = -expm1(r * log1p(-a));
    return alpha < 0.0 ? 0.0 : (alpha > 1.0 ? 1.0 : alpha);
}

segcast_status sc_table_build(segcast_context *ctx, const segcast_tf *tf,
                              double dt_over_unit, sc_table *out)
{
    if (!out) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "sc_table_build: out: is NULL");
    out->entries = 0;
    out->rgba = NULL;
    if (!tf) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "sc_table_build: tf: is NULL");
    if (!isfinite(dt_over_unit) || !(dt_over_unit > 0.0))
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                       "sc_table_build: step / tf unit %g: must be finite and > 0",
                       dt_over_unit);
    if (tf->entries < 2 || tf->entries > SEGCAST_MAX_TF_ENTRIES)
        return sc_fail(ctx, SEGCAST_ERROR_LIMIT, "sc_table_build: tf entries %zu: "
                       "must be in 2..%u", tf->entries, SEGCAST_MAX_TF_ENTRIES);
    float lo = (float)tf->lo;
    float scale = (float)((double)(tf->entries - 1) / (tf->hi - tf->lo));
    /* tf.c guarantees this; checked again because the lookup's clamping
     * relies on a finite position. */
    if (!isfinite(lo) || !isfinite(scale) || !(scale > 0.0f))
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT, "sc_table_build: tf domain "
                       "[%g, %g]: not representable in float32", tf->lo, tf->hi);

    float *rgba = sc_malloc_array(tf->entries, 4 * sizeof *rgba);
    if (!rgba)
        return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY,
                       "sc_table_build: table of %zu entries: out of memory", tf->entries);
    for (size_t k = 0; k < tf->entries; k++) {
        const float *e = tf->rgba + 4 * k;
        rgba[4 * k + 0] = e[0];
        rgba[4 * k + 1] = e[1];
        rgba[4 * k + 2] = e[2];
        rgba[4 * k + 3] = (float)corrected_opacity((double)e[3], dt_over_unit);
    }
    out->entries = (uint32_t)tf->entries;
    out->lo = lo;
    out->scale = scale;
    out->last = (float)(tf->entries - 1);
    out->rgba = rgba;
    out->dt_over_unit = dt_over_unit;
    return SEGCAST_OK;
}

void sc_table_free(sc_table *table)
{
    if (!table) return;
    sc_free((void *)table->rgba);
    table->rgba = NULL;
    table->entries = 0;
}

float sc_table_position(const sc_table *t, float v, float nan_to)
{
    float f = (v - t->lo) * t->scale;
    if (f != f) return nan_to;
    if (f < 0.0f) f = 0.0f;
    if (f > t->last) f = t->last;
    return f;
}
