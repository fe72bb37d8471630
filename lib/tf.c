/*
 * tf.c -- transfer functions: from a table, from piecewise-linear control
 * points (as vtkPiecewiseFunction / vtkColorTransferFunction), from a
 * named preset (presets.c); reference counting and queries.
 */
#include "internal.h"
#include "presets.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

/* The domain and unit checks shared by both constructors.  Besides lo < hi
 * finite, the table lookup works in float32 (compose.h), so lo must be a
 * finite float and (K - 1) / (hi - lo) a finite, positive float. */
static segcast_status check_domain(segcast_context *ctx, const char *fn,
                                   size_t entries, double lo, double hi, double unit)
{
    if (entries < 2)
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                       "%s: entries %zu: must be >= 2", fn, entries);
    if (entries > SEGCAST_MAX_TF_ENTRIES)
        return sc_fail(ctx, SEGCAST_ERROR_LIMIT, "%s: entries %zu: must be at most %u",
                       fn, entries, SEGCAST_MAX_TF_ENTRIES);
    if (!isfinite(lo) || !isfinite(hi) || !(lo < hi))
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                       "%s: domain lo %g, hi %g: must be finite with lo < hi", fn, lo, hi);
    float lo_f = (float)lo, hi_f = (float)hi;
    float scale = (float)((double)(entries - 1) / (hi - lo));
    if (!isfinite(lo_f) || !isfinite(hi_f) || !isfinite(scale) || !(scale > 0.0f))
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                       "%s: domain lo %g, hi %g: must be representable in float32 "
                       "(|lo|, |hi| < 3.4e38, (entries - 1) / (hi - lo) finite)",
                       fn, lo, hi);
    if (!isfinite(unit) || !(unit > 0.0))
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                       "%s: unit %g: must be finite and > 0", fn, unit);
    return SEGCAST_OK;
}

/* Allocates a TF of `entries` entries with refs 1 and a fresh id; the
 * table is left for the caller to fill. */
static segcast_status tf_alloc(segcast_context *ctx, const char *fn, size_t entries,
                               double lo, double hi, double unit, segcast_tf **out)
{
    segcast_tf *tf = sc_calloc(1, sizeof *tf);
    float *rgba = sc_malloc_array(entries, 4 * sizeof *rgba);
    if (!tf || !rgba) {
        sc_free(tf);
        sc_free(rgba);
        return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY,
                       "%s: table of %zu entries: out of memory", fn, entries);
    }
    tf->refs = 1;
    tf->id = sc_next_id();
    tf->entries = entries;
    tf->rgba = rgba;
    tf->lo = lo;
    tf->hi = hi;
    tf->unit = unit;
    *out = tf;
    return SEGCAST_OK;
}

segcast_status segcast_tf_create_table(segcast_context *ctx, const float *rgba,
    size_t entries, double lo, double hi, double unit, segcast_tf **out)
{
    static const char fn[] = "segcast_tf_create_table";
    if (!out) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: out: is NULL", fn);
    *out = NULL;
    if (!rgba) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: rgba: is NULL", fn);
    segcast_status st = check_domain(ctx, fn, entries, lo, hi, unit);
    if (st != SEGCAST_OK) return st;
    for (size_t i = 0; i < 4 * entries; i++) {
        if (!(rgba[i] >= 0.0f) || !(rgba[i] <= 1.0f)) /* also rejects NaN */
            return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                           "%s: rgba[%zu] (entry %zu, %c) %g: must be in [0, 1]",
                           fn, i, i / 4, "rgba"[i % 4], (double)rgba[i]);
    }
    segcast_tf *tf;
    st = tf_alloc(ctx, fn, entries, lo, hi, unit, &tf);
    if (st != SEGCAST_OK) return st;
    memcpy(tf->rgba, rgba, 4 * entries * sizeof *rgba);
    sc_clear(ctx);
    *out = tf;
    return SEGCAST_OK;
}

/* Checks control points: `points` >= 1 records of `stride` doubles, a
 * value followed by stride - 1 components in [0, 1]; values finite and
 * strictly increasing. */
static segcast_status check_points(segcast_context *ctx, const char *fn, const char *what,
                                   const double *p, size_t points, size_t stride)
{
    if (!p) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: %s: is NULL", fn, what);
    if (points == 0)
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                       "%s: %s_points 0: at least one point is needed", fn, what);
    if (points > SIZE_MAX / (stride * sizeof *p))
        return sc_fail(ctx, SEGCAST_ERROR_LIMIT, "%s: %s_points %zu: too many "
                       "(the array size overflows size_t)", fn, what, points);
    for (size_t i = 0; i < points; i++) {
        const double *r = p + stride * i;
        if (!isfinite(r[0]))
            return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                           "%s: %s point %zu: value %g: must be finite", fn, what, i, r[0]);
        if (i > 0 && !(r[0] > r[-(ptrdiff_t)stride]))
            return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                           "%s: %s point %zu: value %g: must be greater than the "
                           "previous point's %g (values strictly increasing)",
                           fn, what, i, r[0], r[-(ptrdiff_t)stride]);
        for (size_t c = 1; c < stride; c++) {
            if (!(r[c] >= 0.0) || !(r[c] <= 1.0))
                return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                               "%s: %s point %zu: component %zu %g: must be in [0, 1]",
                               fn, what, i, c, r[c]);
        }
    }
    return SEGCAST_OK;
}

/* Evaluates a piecewise-linear function of `points` records (value,
 * components...) at x, writing stride - 1 components: constant beyond the
 * first and last point, linear between neighbours.  *seg is the segment
 * search's start, advanced monotonically because x only grows. */
static void eval_points(const double *p, size_t points, size_t stride, double x,
                        size_t *seg, float *outv)
{
    size_t n = stride - 1;
    const double *first = p, *last = p + stride * (points - 1);
    if (x <= first[0]) {
        for (size_t c = 0; c < n; c++) outv[c] = (float)first[1 + c];
        return;
    }
    if (x >= last[0]) {
        for (size_t c = 0; c < n; c++) outv[c] = (float)last[1 + c];
        return;
    }
    /* Here points >= 2 and first[0] < x < last[0]. */
    size_t i = *seg;
    while (i + 2 < points && p[stride * (i + 1)] <= x) i++;
    *seg = i;
    const double *a = p + stride * i, *b = a + stride;
    double w = (x - a[0]) / (b[0] - a[0]);
    for (size_t c = 0; c < n; c++) outv[c] = (float)(a[1 + c] + w * (b[1 + c] - a[1 + c]));
}

segcast_status segcast_tf_create_points(segcast_context *ctx,
    const double *opacity, size_t opacity_points,
    const double *color, size_t color_points,
    double lo, double hi, size_t entries, double unit, segcast_tf **out)
{
    static const char fn[] = "segcast_tf_create_points";
    if (!out) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: out: is NULL", fn);
    *out = NULL;
    segcast_status st = check_points(ctx, fn, "opacity", opacity, opacity_points, 2);
    if (st != SEGCAST_OK) return st;
    st = check_points(ctx, fn, "color", color, color_points, 4);
    if (st != SEGCAST_OK) return st;
    st = check_domain(ctx, fn, entries, lo, hi, unit);
    if (st != SEGCAST_OK) return st;
    segcast_tf *tf;
    st = tf_alloc(ctx, fn, entries, lo, hi, unit, &tf);
    if (st != SEGCAST_OK) return st;
    size_t opacity_seg = 0, color_seg = 0;
    for (size_t k = 0; k < entries; k++) {
        /* lo + k (hi - lo) / (K - 1), multiplied before dividing so that
         * integer positions (e.g. 0..255 over [0, 255]) come out exact; the
         * last one is hi itself. */
        double x = k + 1 == entries ? hi : lo + (hi - lo) * (double)k / (double)(entries - 1);
        eval_points(color, color_points, 4, x, &color_seg, tf->rgba + 4 * k);
        eval_points(opacity, opacity_points, 2, x, &opacity_seg, tf->rgba + 4 * k + 3);
    }
    sc_clear(ctx);
    *out = tf;
    return SEGCAST_OK;
}

segcast_status segcast_tf_create_preset(segcast_context *ctx, const char *name,
                                        segcast_tf **out)
{
    static const char fn[] = "segcast_tf_create_preset";
    if (!out) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: out: is NULL", fn);
    *out = NULL;
    if (!name) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: name: is NULL", fn);
    for (size_t i = 0; sc_tf_preset_at(i); i++) {
        const sc_tf_preset *p = sc_tf_preset_at(i);
        if (strcmp(p->name, name) == 0)
            return segcast_tf_create_points(ctx, p->opacity, p->opacity_points,
                                            p->color, p->color_points, p->lo, p->hi,
                                            p->entries, p->unit, out);
    }
    return sc_fail(ctx, SEGCAST_ERROR_NOT_FOUND, "%s: name \"%.64s\": no such preset "
                   "(mri-soft, shepp-logan, marschner-lobb, noise)", fn, name);
}

const char *segcast_tf_preset_name(size_t index)
{
    const sc_tf_preset *p = sc_tf_preset_at(index);
    return p ? p->name : NULL;
}

void segcast_tf_retain(segcast_tf *tf)
{
    if (tf) sc_ref_inc(&tf->refs);
}

void segcast_tf_release(segcast_tf *tf)
{
    if (!tf) return;
    if (sc_ref_dec(&tf->refs) == 0) {
        sc_free(tf->rgba);
        sc_free(tf);
    }
}

segcast_status segcast_tf_info(const segcast_tf *tf, const float **rgba,
    size_t *entries, double *lo, double *hi, double *unit)
{
    if (!tf) return SEGCAST_ERROR_NULL_ARGUMENT;
    if (rgba) *rgba = tf->rgba;
    if (entries) *entries = tf->entries;
    if (lo) *lo = tf->lo;
    if (hi) *hi = tf->hi;
    if (unit) *unit = tf->unit;
    return SEGCAST_OK;
}
