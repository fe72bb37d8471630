/*
 * render_scalar.c -- the scalar CPU tile renderer, the reference of every
 * other backend: per pixel, the ray's lattice samples (sc_job_ray) are
 * taken by trilinear interpolation and fed through the composer of
 * compose.h, exactly as segcast_composite feeds given samples.
 */
#include "compose.h"
#include "fixed_lattice.h"

/* The sample at lattice index k, computed from k directly (no incremental
 * position, so no drift along long rays) and exactly as the face tests
 * of sc_job_ray (render.c) compute it, so that the points a ray takes are
 * the points inside its box. */
static inline void lattice_position(const sc_render_job *job, const sc_ray_span *span,
                                    int64_t k, double pos[3])
{
    double t = (double)k * job->dt;
    pos[0] = span->origin[0] + t * span->dir[0];
    pos[1] = span->origin[1] + t * span->dir[1];
    pos[2] = span->origin[2] + t * span->dir[2];
}

static inline float sample_at(const sc_render_job *job, const sc_ray_span *span, int64_t k)
{
    double p[3];
    lattice_position(job, span, k, p);
    return sc_sample_trilinear(job->volume, p[0], p[1], p[2]);
}

/* Empty-space skipping along a span.  sc_accel_next gives the first
 * lattice point at or after k that may be visible; sc_accel_run_end the
 * end of the visible run that starts there.  Inside a run every point is
 * taken without asking again, which is the same as asking at each point
 * (sc_accel_next would answer the point itself) and much cheaper.  Returns
 * the point to take (> span->k1 when the rest of the span is empty), sets
 * *run_end, and counts the skipped points. */
static inline int64_t skip_empty(const sc_render_job *job, const sc_ray_span *span,
                                 int64_t k, int64_t *run_end, sc_counters *counters)
{
    int64_t next = sc_accel_next(job, span, k);
    if (next > k) counters->skipped_samples += (uint64_t)(next - k);
    *run_end = next <= span->k1 ? sc_accel_run_end(job, span, next) : next;
    return next;
}

/* TRC (eq. 2): every lattice sample is classified and composited; skipped
 * samples are transparent and would composite nothing. */
static void ray_trc(const sc_render_job *job, const sc_ray_span *span, sc_ray *ray,
                    sc_counters *k)
{
    int64_t run_end = job->accel ? span->k0 : span->k1 + 1;
    for (int64_t i = span->k0; i <= span->k1; i++) {
        if (i >= run_end) {
            i = skip_empty(job, span, i, &run_end, k);
            if (i > span->k1) break;
        }
        float v = sample_at(job, span, i);
        k->samples++;
        if (sc_trc_push(ray, &job->params, v, k)) break;
    }
}

/* Fixed SRC on the lattice of segments (fixed_lattice.h): the first
 * segment, then one sample (the start j n) for each segment of n, the last
 * one cut at k1 (eq. 7-9 with W(alpha, len)). */
static void ray_fixed(const sc_render_job *job, const sc_ray_span *span, sc_ray *ray,
                      sc_counters *k)
{
    const int64_t n = job->params.fixed_length;
    int64_t start = sc_fixed_first_segment(job, span, ray, k);
    int64_t run_end = job->accel ? start : span->k1 + 1;
    while (start <= span->k1) {
        if (start >= run_end) {
            int64_t next = sc_accel_next(job, span, start);
            if (next > start) {
                /* The segments starting before `next` have transparent
                 * representatives. */
                int64_t jump = sc_fixed_start_at_or_after(next, n);
                int64_t end = jump <= span->k1 ? jump : span->k1 + 1;
                k->skipped_samples += (uint64_t)(end - start);
                start = jump;
                continue; /* the new start may be empty too */
            }
            run_end = sc_accel_run_end(job, span, start);
        }
        int64_t left = span->k1 - start + 1;
        uint32_t len = left < n ? (uint32_t)left : (uint32_t)n;
        float v = sample_at(job, span, start);
        k->samples++;
        if (sc_fixed_push(ray, &job->params, v, len, k)) break;
        start += n;
    }
}

/* Adaptive SRC (eq. 4, 7-9): the composer merges similar samples; a run of
 * skipped empty space ends the open segment like a change of value. */
static void ray_src(const sc_render_job *job, const sc_ray_span *span, sc_ray *ray,
                    sc_counters *k)
{
    const int use_gradient = job->params.use_gradient;
    int64_t run_end = job->accel ? span->k0 : span->k1 + 1;
    for (int64_t i = span->k0; i <= span->k1; i++) {
        if (i >= run_end) {
            int64_t next = skip_empty(job, span, i, &run_end, k);
            if (next > i) {
                /* A skipped run ends the open segment (internal.h). */
                if (ray->len > 0 && sc_src_close(ray, &job->params, k)) return;
                i = next;
                if (i > span->k1) break;
            }
        }
        double p[3];
        lattice_position(job, span, i, p);
        float v = sc_sample_trilinear(job->volume, p[0], p[1], p[2]);
        k->samples++;
        float g = 0.0f;
        if (use_gradient) {
            g = sc_gradient_magnitude(job->volume, p[0], p[1], p[2]);
            k->gradient_samples += 6;
        }
        if (sc_src_push(ray, &job->params, v, g, k)) return;
    }
}

void sc_render_tile_scalar(const sc_render_job *job, uint32_t x0, uint32_t y0,
                           uint32_t x1, uint32_t y1, sc_counters *k)
{
    for (uint32_t y = y0; y < y1; y++) {
        for (uint32_t x = x0; x < x1; x++) {
            sc_ray ray;
            sc_ray_start(&ray);
            sc_ray_span span;
            k->rays++;
            if (sc_job_ray(job, x, y, &span)) {
                switch (job->params.method) {
                case SEGCAST_TRC: ray_trc(job, &span, &ray, k); break;
                case SEGCAST_SRC_FIXED: ray_fixed(job, &span, &ray, k); break;
                case SEGCAST_SRC: ray_src(job, &span, &ray, k); break;
                }
                sc_ray_finish(&ray, &job->params, k);
            }
            /* Row 0 is the top row (segcast.h, "Output"). */
            float *out = job->rgba + 4 * ((size_t)y * job->width + x);
            sc_ray_output(&ray, &job->params, out);
        }
    }
}

void sc_sample_tile_scalar(const sc_render_job *job, uint32_t x0, uint32_t y0,
                           uint32_t x1, uint32_t y1, sc_counters *k)
{
    for (uint32_t y = y0; y < y1; y++) {
        for (uint32_t x = x0; x < x1; x++) {
            sc_ray_span span;
            float sum = 0.0f;
            k->rays++;
            if (sc_job_ray(job, x, y, &span)) {
                for (int64_t i = span.k0; i <= span.k1; i++) sum += sample_at(job, &span, i);
                k->samples += (uint64_t)(span.k1 - span.k0 + 1);
            }
            float *out = job->rgba + 4 * ((size_t)y * job->width + x);
            out[0] = sum;
            out[1] = out[2] = out[3] = 0.0f;
        }
    }
}
