/*
 * composite.c -- segcast_composite: the composer of compose.h on sample
 * values given by the caller, one ray after another (scalar, one thread).
 *
 * The renderer feeds the samples it takes through the same inline
 * functions, so both give the same bits on the same values.
 */
#include "compose.h"

#include <stdint.h>
#include <string.h>

/* One ray of n values through the composer; its work goes to *k. */
static void composite_ray(const sc_compose_params *p, const float *v, const float *g,
                          size_t n, sc_counters *k, float out[4])
{
    sc_ray ray;
    sc_ray_start(&ray);
    k->rays++;
    switch (p->method) {
    case SEGCAST_TRC:
        for (size_t i = 0; i < n; i++) {
            k->samples++;
            if (sc_trc_push(&ray, p, v[i], k)) break;
        }
        break;
    case SEGCAST_SRC:
        for (size_t i = 0; i < n; i++) {
            k->samples++;
            if (sc_src_push(&ray, p, v[i], g ? g[i] : 0.0f, k)) break;
        }
        break;
    case SEGCAST_SRC_FIXED: {
        /* Segment s covers samples [s n_f, s n_f + len) and reads only
         * its first sample (the paper's GPU variant): fixed_lattice.h's
         * lattice with the ray's entry at sample 0 (k0 = kv = 0), since
         * given samples have no lattice index of their own. */
        size_t len_max = p->fixed_length;
        size_t segments = n / len_max + (n % len_max != 0);
        for (size_t s = 0; s < segments; s++) {
            size_t start = s * len_max; /* <= n: cannot wrap */
            size_t len = n - start < len_max ? n - start : len_max;
            k->samples++;
            if (sc_fixed_push(&ray, p, v[start], (uint32_t)len, k)) break;
        }
        break;
    }
    }
    sc_ray_finish(&ray, p, k);
    sc_ray_output(&ray, p, out);
}

segcast_status segcast_composite(segcast_context *ctx,
    const segcast_tf *tf, const segcast_settings *given,
    const float *samples, const float *gradients, size_t rays,
    size_t samples_per_ray, float *rgba, size_t rgba_floats,
    segcast_stats *stats)
{
    static const char fn[] = "segcast_composite";
    double t0 = sc_now_ms();
    if (!tf) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: tf: is NULL", fn);
    segcast_settings full;
    const segcast_settings *settings = &full;
    segcast_status st = sc_settings_read(ctx, fn, given, &full);
    if (st != SEGCAST_OK) return st;
    st = sc_stats_check(ctx, fn, stats);
    if (st != SEGCAST_OK) return st;
    if (!samples) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: samples: is NULL", fn);
    if (settings->gradient_similarity >= 0.0 && !gradients)
        return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: gradients: is NULL, but "
                       "settings->gradient_similarity %g >= 0 needs them", fn,
                       settings->gradient_similarity);
    if (!rgba) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: rgba: is NULL", fn);
    if (samples_per_ray != 0 && rays > SIZE_MAX / samples_per_ray)
        return sc_fail(ctx, SEGCAST_ERROR_LIMIT, "%s: rays %zu x samples_per_ray %zu: "
                       "overflows size_t", fn, rays, samples_per_ray);
    if (rays > SIZE_MAX / 4)
        return sc_fail(ctx, SEGCAST_ERROR_LIMIT, "%s: rays %zu: 4 * rays overflows size_t",
                       fn, rays);
    if (rgba_floats < 4 * rays)
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT, "%s: rgba_floats %zu: must be "
                       ">= 4 * rays = %zu", fn, rgba_floats, 4 * rays);

    /* The sample distance is step * tf unit, so dt / unit = step. */
    sc_table table;
    st = sc_table_build(ctx, tf, settings->step, &table);
    if (st != SEGCAST_OK) return st;
    sc_compose_params params;
    sc_compose_params_init(&params, settings, &table);
    /* The G criterion only exists in adaptive SRC; elsewhere gradients are
     * not read even when given. */
    const float *g_all = params.method == SEGCAST_SRC && params.use_gradient ? gradients : NULL;
    double t1 = sc_now_ms();

    sc_counters k;
    memset(&k, 0, sizeof k);
    for (size_t r = 0; r < rays; r++) {
        size_t off = r * samples_per_ray;
        composite_ray(&params, samples + off, g_all ? g_all + off : NULL,
                      samples_per_ray, &k, rgba + 4 * r);
    }
    double t2 = sc_now_ms();
    sc_table_free(&table);

    if (stats) {
        segcast_stats result;
        memset(&result, 0, sizeof result);
        sc_counters_to_stats(&k, &result);
        result.render_ms = t2 - t1;
        result.setup_ms = t1 - t0;
        result.backend = SEGCAST_BACKEND_CPU;
        result.isa = SEGCAST_ISA_SCALAR;
        result.threads = 1;
        strcpy(result.device, "cpu");
        sc_stats_write(stats, &result);
    }
    sc_clear(ctx);
    return SEGCAST_OK;
}
