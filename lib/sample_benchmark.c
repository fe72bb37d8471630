/*
 * sample_benchmark.c -- segcast_sample_benchmark (segcast.h, experimental):
 * the machine's bound for the renderer's sampling stage.
 *
 * It is segcast_render itself, TRC without skipping, with one difference
 * made by the context: ctx->sampling_only makes the CPU dispatch hand out
 * the ISA's sampling function (sc_sample_tile_*, beside each tile renderer)
 * instead of its renderer.  So the rays, the lattice t_k = k dt of eq. 1,
 * the tiles, the threads (settings.threads), the fallback to the scalar
 * code for volumes the SIMD code does not take, and the statistics are
 * the render's own, and nothing of the job is built a second time here.
 */
#define SEGCAST_EXPERIMENTAL
#include "internal.h"

#include <string.h>

segcast_status segcast_sample_benchmark(segcast_context *ctx,
    const segcast_volume *volume, const segcast_camera *camera,
    const segcast_settings *settings, uint32_t width, uint32_t height,
    float *rgba, size_t rgba_floats, segcast_stats *stats)
{
    static const char fn[] = "segcast_sample_benchmark";
    if (!ctx) {
        /* As segcast_render: a scratch context for this call only. */
        segcast_context scratch;
        memset(&scratch, 0, sizeof scratch);
        segcast_status st = segcast_sample_benchmark(&scratch, volume, camera, settings,
                                                     width, height, rgba, rgba_floats, stats);
        sc_context_release(&scratch);
        return st;
    }
    if (!settings)
        return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: settings: is NULL", fn);
    segcast_settings trc;
    segcast_status st = sc_settings_read(ctx, fn, settings, &trc);
    if (st != SEGCAST_OK) return st;
    if (trc.backend != SEGCAST_BACKEND_CPU)
        return sc_fail(ctx, SEGCAST_ERROR_UNSUPPORTED, "%s: settings->backend %d: the "
                       "sampling benchmark runs on the CPU backend only", fn,
                       (int)trc.backend);
    /* TRC's lattice, every point of it: no empty space is skipped and no
     * ray terminates (the samplers composite nothing, so neither could). */
    trc.method = SEGCAST_TRC;
    trc.empty_space_skipping = 0;
    trc.early_stop = 1.0;
    /* segcast_render classifies through a table it builds from a TF; the
     * samplers never read it, so any valid TF will do. */
    static const float clear[8] = {0.0f};
    segcast_tf *tf = NULL;
    st = segcast_tf_create_table(ctx, clear, 2, 0.0, 1.0, 1.0, &tf);
    if (st != SEGCAST_OK) return st;
    ctx->sampling_only = 1;
    st = segcast_render(ctx, volume, tf, camera, &trc, width, height, rgba, rgba_floats,
                        stats);
    ctx->sampling_only = 0;
    segcast_tf_release(tf);
    return st;
}
