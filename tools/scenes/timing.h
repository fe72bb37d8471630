/*
 * timing.h -- the timing protocol of docs/scenes.md, shared by `segcast
 * demo` and segcast-bench: one warm-up frame, then the median and min-max
 * of `repeat` frames.  A frame's time is the render itself
 * (stats.render_ms); the setup (stats.setup_ms) and the whole call are
 * reported beside it.
 */
#ifndef SEGCAST_TIMING_H
#define SEGCAST_TIMING_H

#include "scenes.h"

#define TIMING_MAX_REPEAT 64

typedef struct frame_times {
    double median_ms, min_ms, max_ms;  /* per frame: the render itself */
    double call_median_ms;             /* the whole call */
    double setup_ms;                   /* median classification/setup */
    int repeat;
} frame_times;

/* One frame of whatever is timed (a render, the sampling benchmark). */
typedef segcast_status (*timing_frame_fn)(void *user, segcast_stats *stats);

/* The protocol around `frame` (repeat is clamped to 1..TIMING_MAX_REPEAT);
 * *stats are those of the last frame.  The first failing frame's status
 * ends it. */
segcast_status timing_run(timing_frame_fn frame, void *user, int repeat,
                          frame_times *times, segcast_stats *stats);

/* The protocol's parts, for callers that interleave the frames of several
 * configurations (segcast-bench): one frame and its times (render_ms: the
 * render itself, or the call where the backend leaves stats.render_ms 0),
 * and the figures of `repeat` such frames (the arrays get sorted). */
segcast_status timing_frame(timing_frame_fn frame, void *user, segcast_stats *stats,
                            double *render_ms, double *call_ms, double *setup_ms);
void timing_summarise(double *render_ms, double *call_ms, double *setup_ms, int repeat,
                      frame_times *times);

/* What a frame of a scene needs: for timing_render's frames, and for other
 * timing_frame_fns on a scene (the bench's sampling frames). */
typedef struct scene_frame {
    segcast_context *ctx;
    const scene *sc;
    const segcast_settings *set;
    float *rgba;         /* 4 * the scene's pixels */
} scene_frame;

/* The protocol on segcast_render of the scene into rgba (4 * its pixels). */
segcast_status timing_render(segcast_context *ctx, const scene *sc,
                             const segcast_settings *set, int repeat, float *rgba,
                             frame_times *times, segcast_stats *stats);

#endif /* SEGCAST_TIMING_H */
