/*
 * settings.c -- render settings: defaults, the sized reading of a caller's
 * struct, validation, translation into composer parameters, and the work
 * counters with their sized writing.
 */
#include "internal.h"

#include <math.h>
#include <string.h>

/* The sizes of the structs in the first header that had a size field
 * (0.2): the end of their last 0.2 field, which stays where it is when
 * later versions append fields.  (segcast.h, "How the two public structs
 * grow".) */
#define SC_STATS_SIZE_0_2 (offsetof(segcast_stats, device) + 128)

void segcast_settings_default(segcast_settings *settings)
{
    if (!settings) return;
    memset(settings, 0, sizeof *settings);
    settings->size = sizeof *settings;
    settings->method = SEGCAST_SRC;
    settings->step = 0.5;
    /* S = 3 and M = 3: the paper's recommendation for quality (8-bit data). */
    settings->similarity = 3.0;
    settings->max_length = 3;
    settings->gradient_similarity = -1.0;
    /* n = 3: the paper's GPU variant. */
    settings->fixed_length = 3;
    settings->representative = SEGCAST_REP_LAST;
    /* The error argument of segcast.h, "Early ray termination". */
    settings->early_stop = SEGCAST_DEFAULT_EARLY_STOP;
    settings->threads = 0;
    settings->tile_size = 0;
    settings->backend = SEGCAST_BACKEND_CPU;
    settings->isa = SEGCAST_ISA_AUTO;
    settings->empty_space_skipping = 1;
    settings->opencl_device = NULL;
    settings->use_region = 0;
    settings->progress = NULL;
    settings->progress_user = NULL;
    /* vtkVolumeProperty's defaults: shading off, ambient 0.1, diffuse 0.7,
     * specular 0.2, specular power 10; the headlight. */
    settings->shade = 0;
    settings->ambient = 0.1;
    settings->diffuse = 0.7;
    settings->specular = 0.2;
    settings->specular_power = 10.0;
    settings->light_directional = 0;
    settings->light[0] = 0.0;
    settings->light[1] = 0.0;
    settings->light[2] = -1.0;
    settings->gradient_opacity = 0;
    settings->blend = SEGCAST_BLEND_COMPOSITE;
    settings->back_to_front = 0;
    settings->clip_plane_count = 0;
    settings->tolerance = -1.0; /* off: the knobs as given */
}

/* Whether bytes [from, size) of p are all zero. */
static int zero_tail(const void *p, size_t from, size_t size)
{
    const unsigned char *b = p;
    for (size_t i = from; i < size; i++)
        if (b[i]) return 0;
    return 1;
}

segcast_status sc_settings_read(segcast_context *ctx, const char *caller,
                                const segcast_settings *given, segcast_settings *out)
{
    if (!caller) caller = "segcast";
    if (!given)
        return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: settings: is NULL", caller);
    segcast_settings_default(out);
    size_t size = given->size;
    /* A larger struct comes from a newer header: fine as long as it sets
     * none of the fields this library does not know (the rule of Linux's
     * copy_struct_from_user), so a program that uses no new setting runs. */
    if (size < SC_SETTINGS_SIZE_0_2 || size > 4 * sizeof *out ||
        (size > sizeof *out && !zero_tail(given, sizeof *out, size)))
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT, "%s: settings->size %zu: "
                       "must be sizeof(segcast_settings) (%zu here), as "
                       "segcast_settings_default sets it%s", caller, size, sizeof *out,
                       size > sizeof *out ? "; a newer header's settings may only be "
                       "used with their new fields at their defaults" : "");
    /* Fields past the caller's size keep their defaults. */
    memcpy(out, given, size < sizeof *out ? size : sizeof *out);
    out->size = sizeof *out;
    return sc_settings_check(ctx, caller, out);
}

segcast_status sc_stats_check(segcast_context *ctx, const char *caller,
                              const segcast_stats *stats)
{
    if (stats && stats->size < SC_STATS_SIZE_0_2)
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT, "%s: stats->size %zu: must be "
                       "sizeof(segcast_stats) (%zu here); initialise stats with "
                       "SEGCAST_STATS_INIT", caller, stats->size, sizeof *stats);
    return SEGCAST_OK;
}

void sc_stats_write(segcast_stats *dst, const segcast_stats *full)
{
    size_t size = dst->size;
    memcpy(dst, full, size < sizeof *full ? size : sizeof *full);
    dst->size = size;
}

/* Whether the three values are finite and not all zero (a direction). */
static int is_direction(const double v[3])
{
    return isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]) &&
           (v[0] != 0.0 || v[1] != 0.0 || v[2] != 0.0);
}

/* The settings of 0.3 (segcast.h, "Shading" and after). */
static segcast_status shade_clip_check(segcast_context *ctx, const char *caller,
                                       const segcast_settings *s)
{
    const segcast_status bad = SEGCAST_ERROR_INVALID_ARGUMENT;
    const struct { const char *name; double value; } k[] = {
        {"ambient", s->ambient}, {"diffuse", s->diffuse}, {"specular", s->specular},
        {"specular_power", s->specular_power}};
    for (size_t i = 0; i < sizeof k / sizeof k[0]; i++)
        if (!isfinite(k[i].value) || k[i].value < 0.0)
            return sc_fail(ctx, bad, "%s: settings->%s %g: must be finite and >= 0",
                           caller, k[i].name, k[i].value);
    if (s->light_directional && !is_direction(s->light))
        return sc_fail(ctx, bad, "%s: settings->light (%g, %g, %g): a directional light "
                       "needs a finite, non-zero direction", caller, s->light[0],
                       s->light[1], s->light[2]);
    if ((unsigned)s->blend > (unsigned)SEGCAST_BLEND_AVERAGE)
        return sc_fail(ctx, bad, "%s: settings->blend %d: must be SEGCAST_BLEND_COMPOSITE, "
                       "_MIP, _MINIP or _AVERAGE", caller, (int)s->blend);
    if (s->blend != SEGCAST_BLEND_COMPOSITE) {
        const char *what = s->shade ? "shade" : s->gradient_opacity ? "gradient_opacity"
                           : s->back_to_front ? "back_to_front" : NULL;
        if (what)
            return sc_fail(ctx, bad, "%s: settings->%s: applies to "
                           "SEGCAST_BLEND_COMPOSITE only, not to a projection (blend %d)",
                           caller, what, (int)s->blend);
    }
    if (s->clip_plane_count > SEGCAST_MAX_CLIP_PLANES)
        return sc_fail(ctx, SEGCAST_ERROR_LIMIT, "%s: settings->clip_plane_count %u: must "
                       "be at most %u", caller, (unsigned)s->clip_plane_count,
                       SEGCAST_MAX_CLIP_PLANES);
    for (uint32_t i = 0; i < s->clip_plane_count; i++) {
        const double *p = s->clip_planes[i];
        if (!isfinite(p[0]) || !isfinite(p[1]) || !isfinite(p[2]) || !is_direction(p + 3))
            return sc_fail(ctx, bad, "%s: settings->clip_planes[%u] (%g, %g, %g, %g, %g, "
                           "%g): the point must be finite and the normal finite and "
                           "non-zero", caller, (unsigned)i, p[0], p[1], p[2], p[3], p[4],
                           p[5]);
    }
    return SEGCAST_OK;
}

double sc_table_exponent(const segcast_settings *s, double dt_over_unit)
{
    return s->blend == SEGCAST_BLEND_COMPOSITE ? dt_over_unit : 1.0;
}

/* The tolerance (segcast.h, "Tolerance mode"): -1 off, 0 exact TRC, > 0
 * the mode, which composites front to back without lighting on the CPU. */
static segcast_status tolerance_check(segcast_context *ctx, const char *caller,
                                      const segcast_settings *s)
{
    const segcast_status bad = SEGCAST_ERROR_INVALID_ARGUMENT;
    if (!isfinite(s->tolerance) || (s->tolerance < 0.0 && s->tolerance != -1.0))
        return sc_fail(ctx, bad, "%s: settings->tolerance %g: must be -1 (off), 0 (exact "
                       "TRC at settings->step) or > 0 (finite)", caller, s->tolerance);
    if (!(s->tolerance > 0.0)) return SEGCAST_OK;
    const char *what = s->shade ? "shade" : s->gradient_opacity ? "gradient_opacity"
                       : s->back_to_front ? "back_to_front"
                       : s->blend != SEGCAST_BLEND_COMPOSITE ? "blend" : NULL;
    if (what)
        return sc_fail(ctx, bad, "%s: settings->tolerance %g: the tolerance mode "
                       "composites unlit front to back; settings->%s is not supported "
                       "with it", caller, s->tolerance, what);
    if (s->backend != SEGCAST_BACKEND_CPU)
        return sc_fail(ctx, SEGCAST_ERROR_UNSUPPORTED, "%s: settings->tolerance %g: the "
                       "tolerance mode runs on the CPU backend only", caller, s->tolerance);
    return SEGCAST_OK;
}

segcast_status sc_settings_check(segcast_context *ctx, const char *caller,
                                 const segcast_settings *s)
{
    const segcast_status bad = SEGCAST_ERROR_INVALID_ARGUMENT;
    if (!caller) caller = "segcast";
    if (!s) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: settings: is NULL", caller);
    /* The enums are compared as unsigned ints so that a negative value
     * stored through a cast is caught as well. */
    if ((unsigned)s->method > (unsigned)SEGCAST_SRC_FIXED)
        return sc_fail(ctx, bad, "%s: settings->method %d: must be SEGCAST_TRC, "
                       "SEGCAST_SRC or SEGCAST_SRC_FIXED", caller, (int)s->method);
    if (!isfinite(s->step) || s->step < SEGCAST_MIN_STEP)
        return sc_fail(ctx, bad, "%s: settings->step %g: must be finite and >= %g",
                       caller, s->step, SEGCAST_MIN_STEP);
    if (!isfinite(s->similarity) || s->similarity < 0.0)
        return sc_fail(ctx, bad, "%s: settings->similarity %g: must be finite and >= 0",
                       caller, s->similarity);
    if (s->max_length < 1)
        return sc_fail(ctx, bad, "%s: settings->max_length 0: must be >= 1", caller);
    if (!isfinite(s->gradient_similarity))
        return sc_fail(ctx, bad, "%s: settings->gradient_similarity %g: must be finite "
                       "(< 0 disables the gradient criterion)", caller,
                       s->gradient_similarity);
    if (s->fixed_length < 1)
        return sc_fail(ctx, bad, "%s: settings->fixed_length 0: must be >= 1", caller);
    if ((unsigned)s->representative > (unsigned)SEGCAST_REP_MEAN)
        return sc_fail(ctx, bad, "%s: settings->representative %d: must be "
                       "SEGCAST_REP_LAST, SEGCAST_REP_FIRST or SEGCAST_REP_MEAN",
                       caller, (int)s->representative);
    /* Fixed SRC takes only the first sample of each segment (segcast.h,
     * "SRC composition"), so a mean it would ignore is refused; LAST, the
     * default of every method, stands for "the method's own". */
    if (s->method == SEGCAST_SRC_FIXED && s->representative == SEGCAST_REP_MEAN)
        return sc_fail(ctx, bad, "%s: settings->representative SEGCAST_REP_MEAN: fixed "
                       "SRC takes only the first sample of each segment (SEGCAST_REP_FIRST, "
                       "or the default)", caller);
    /* !(x > 0) also rejects NaN. */
    if (!(s->early_stop > 0.0) || !(s->early_stop <= 1.0))
        return sc_fail(ctx, bad, "%s: settings->early_stop %g: must be in (0, 1]",
                       caller, s->early_stop);
    for (int c = 0; c < 4; c++) {
        float b = s->background[c];
        if (!(b >= 0.0f) || !(b <= 1.0f))
            return sc_fail(ctx, bad, "%s: settings->background[%d] %g: must be in [0, 1]",
                           caller, c, (double)b);
    }
    if (s->threads > SEGCAST_MAX_THREADS)
        return sc_fail(ctx, SEGCAST_ERROR_LIMIT, "%s: settings->threads %u: must be "
                       "at most %u (0 = all online cores)", caller,
                       (unsigned)s->threads, SEGCAST_MAX_THREADS);
    if (s->tile_size > SEGCAST_MAX_IMAGE_DIM)
        return sc_fail(ctx, SEGCAST_ERROR_LIMIT, "%s: settings->tile_size %u: must be "
                       "at most %u (0 = default)", caller, (unsigned)s->tile_size,
                       SEGCAST_MAX_IMAGE_DIM);
    if ((unsigned)s->backend > (unsigned)SEGCAST_BACKEND_OPENCL)
        return sc_fail(ctx, bad, "%s: settings->backend %d: must be "
                       "SEGCAST_BACKEND_CPU or SEGCAST_BACKEND_OPENCL", caller,
                       (int)s->backend);
    if ((unsigned)s->isa > (unsigned)SEGCAST_ISA_AVX512)
        return sc_fail(ctx, bad, "%s: settings->isa %d: must be one of "
                       "SEGCAST_ISA_AUTO .. SEGCAST_ISA_AVX512", caller, (int)s->isa);
    /* The region is checked by the renderer, which knows the volume. */
    segcast_status st = shade_clip_check(ctx, caller, s);
    if (st != SEGCAST_OK) return st;
    return tolerance_check(ctx, caller, s);
}

void sc_compose_params_init(sc_compose_params *p, const segcast_settings *s,
                            const sc_table *table)
{
    p->method = s->method;
    p->similarity = (float)s->similarity;
    p->max_length = s->max_length;
    p->use_gradient = s->gradient_similarity >= 0.0;
    p->gradient_similarity = p->use_gradient ? (float)s->gradient_similarity : 0.0f;
    p->fixed_length = s->fixed_length;
    p->representative = s->representative;
    p->early_stop = s->early_stop;
    for (int c = 0; c < 4; c++) p->background[c] = s->background[c];
    p->table = table;
    p->blend = s->blend;
    p->back_to_front = s->back_to_front != 0;
}

void sc_counters_add(sc_counters *into, const sc_counters *add)
{
    into->rays += add->rays;
    into->samples += add->samples;
    into->gradient_samples += add->gradient_samples;
    into->skipped_samples += add->skipped_samples;
    into->tf_lookups += add->tf_lookups;
    into->composites += add->composites;
    into->terminated_rays += add->terminated_rays;
    into->brick_segments += add->brick_segments;
    into->coarse_segments += add->coarse_segments;
    /* The largest estimate of any ray: a maximum, in any order the same. */
    if (add->estimated_error > into->estimated_error)
        into->estimated_error = add->estimated_error;
}

void sc_counters_to_stats(const sc_counters *k, segcast_stats *stats)
{
    stats->rays = k->rays;
    stats->samples = k->samples;
    stats->gradient_samples = k->gradient_samples;
    stats->skipped_samples = k->skipped_samples;
    stats->tf_lookups = k->tf_lookups;
    stats->composites = k->composites;
    stats->terminated_rays = k->terminated_rays;
    stats->brick_segments = k->brick_segments;
    stats->coarse_segments = k->coarse_segments;
    stats->estimated_error = k->estimated_error;
}
