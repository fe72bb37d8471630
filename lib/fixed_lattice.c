/*
 * fixed_lattice.c -- the first segment of fixed SRC's lattice and the ray's
 * entry into the volume's box (fixed_lattice.h).
 */
#include "fixed_lattice.h"

/* Whether lattice point k of the span lies in the volume's closed box:
 * render.c's face_passed on the box [0, dims - 1], the same position
 * expression, so that the answer is sc_job_ray's for a render without a
 * region. */
static int in_volume(const sc_render_job *job, const sc_ray_span *span, int64_t k)
{
    for (int a = 0; a < 3; a++) {
        double p = span->origin[a] + ((double)k * job->dt) * span->dir[a];
        if (!(p >= 0.0 && p <= (double)(job->volume->dims[a] - 1))) return 0;
    }
    return 1;
}

int64_t sc_volume_entry(const sc_render_job *job, const sc_ray_span *span)
{
    /* The points inside the box form one range of k (each face test flips
     * once along the ray) that holds k0: gallop down from k0 until a point
     * is outside, then bisect.  One test when kv == k0. */
    int64_t in = span->k0, out = -1;
    for (int64_t step = 1; in > 0; step *= 2) {
        int64_t probe = in > step ? in - step : 0;
        if (!in_volume(job, span, probe)) {
            out = probe;
            break;
        }
        in = probe;
    }
    while (in - out > 1) {
        int64_t mid = out + (in - out) / 2;
        if (in_volume(job, span, mid)) in = mid;
        else out = mid;
    }
    return in;
}

int64_t sc_fixed_first_segment(const sc_render_job *job, const sc_ray_span *span,
                               sc_ray *ray, sc_counters *k)
{
    const int64_t n = job->params.fixed_length;
    const int64_t start = span->k0 / n * n, next = start + n; /* k0 >= 0 */
    const int64_t last = next - 1 < span->k1 ? next - 1 : span->k1;
    const uint32_t len = (uint32_t)(last - span->k0 + 1);
    const int64_t kv = start < span->k0 ? sc_volume_entry(job, span) : span->k0;
    const int64_t rep = start > kv ? start : kv;
    /* A transparent representative composites nothing (internal.h). */
    if (job->accel && sc_accel_next(job, span, rep) > rep) {
        k->skipped_samples += len;
        return next;
    }
    double t = (double)rep * job->dt;
    float v = sc_sample_trilinear(job->volume, span->origin[0] + t * span->dir[0],
                                  span->origin[1] + t * span->dir[1],
                                  span->origin[2] + t * span->dir[2]);
    k->samples++;
    if (sc_fixed_push(ray, &job->params, v, len, k)) return span->k1 + 1;
    return next;
}
