/*
 * timing.c -- the timing protocol of docs/scenes.md (timing.h).
 */
#include "timing.h"

#include <stdlib.h>

static int compare_doubles(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Sorts v. */
static double median_of(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, compare_doubles);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

segcast_status timing_frame(timing_frame_fn frame, void *user, segcast_stats *stats,
                            double *render_ms, double *call_ms, double *setup_ms)
{
    double t0 = scene_clock_ms();
    segcast_status st = frame(user, stats);
    double t1 = scene_clock_ms();
    if (st != SEGCAST_OK) return st;
    /* A backend that leaves render_ms 0 is timed by the call. */
    *render_ms = stats->render_ms > 0.0 ? stats->render_ms : t1 - t0;
    *call_ms = t1 - t0;
    *setup_ms = stats->setup_ms;
    return SEGCAST_OK;
}

void timing_summarise(double *render_ms, double *call_ms, double *setup_ms, int repeat,
                      frame_times *times)
{
    times->repeat = repeat;
    times->median_ms = median_of(render_ms, repeat);
    times->min_ms = render_ms[0];
    times->max_ms = render_ms[repeat - 1];
    times->call_median_ms = median_of(call_ms, repeat);
    times->setup_ms = median_of(setup_ms, repeat);
}

segcast_status timing_run(timing_frame_fn frame, void *user, int repeat,
                          frame_times *times, segcast_stats *stats)
{
    double render_ms[TIMING_MAX_REPEAT], call_ms[TIMING_MAX_REPEAT];
    double setup_ms[TIMING_MAX_REPEAT];
    if (repeat < 1) repeat = 1;
    if (repeat > TIMING_MAX_REPEAT) repeat = TIMING_MAX_REPEAT;
    for (int r = -1; r < repeat; r++) {
        /* r = -1: the warm-up, whose times are dropped. */
        int at = r < 0 ? 0 : r;
        segcast_status st = timing_frame(frame, user, stats, &render_ms[at], &call_ms[at],
                                         &setup_ms[at]);
        if (st != SEGCAST_OK) return st;
    }
    timing_summarise(render_ms, call_ms, setup_ms, repeat, times);
    return SEGCAST_OK;
}

static segcast_status one_render(void *user, segcast_stats *stats)
{
    const scene_frame *f = user;
    const scene *sc = f->sc;
    return segcast_render(f->ctx, sc->volume, sc->tf, sc->camera, f->set, sc->width,
                          sc->height, f->rgba, (size_t)4 * sc->width * sc->height, stats);
}

segcast_status timing_render(segcast_context *ctx, const scene *sc,
                             const segcast_settings *set, int repeat, float *rgba,
                             frame_times *times, segcast_stats *stats)
{
    scene_frame f = {ctx, sc, set, rgba};
    return timing_run(one_render, &f, repeat, times, stats);
}
