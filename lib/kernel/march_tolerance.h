/*
 * kernel/march_tolerance.h -- the tolerance mode along one ray's span
 * (segcast.h, "Tolerance mode"): brick by brick over the camera-fixed
 * lattice t_k = k dt of the planner's fine step, each brick's passage
 * either skipped (zero opacity), composited as ONE segment in closed form
 * (a brick whose values classify to nearly one colour and opacity: eq. 7
 * with n the passage's lattice points, no sample taken), or cut into
 * segments of m lattice points that stand on one sample at their middle
 * (eq. 7-9 with W(alpha, m), fixed SRC on the brick), m chosen at the
 * brick's entry from the ray's transmittance there and the brick's bound
 * on how fast the classified colour can change along the ray.  Early
 * termination is sc_over's, at the planner's early_stop.
 *
 * The includer defines, besides what kernel/march.h asks (sc_march with a
 * member `const sc_tol_params *tol`, sc_march_sample):
 *   SC_GLOBAL const sc_tol_brick *sc_march_tol_brick(const sc_march *m,
 *       const sc_ray_span *s, int64_t k, int64_t *last)
 *       the plan of the brick of lattice point k, and in *last the last
 *       lattice point (<= k1) in that brick.
 */
#ifndef SC_KERNEL_MARCH_TOLERANCE_H
#define SC_KERNEL_MARCH_TOLERANCE_H

#include "kernel/march.h"
#include "kernel/tolerance.h"

/* A sample at the real lattice position k (the middle of an even
 * segment lies between two lattice points). */
SC_KINLINE float sc_march_tol_sample(const sc_march *m, const sc_ray_span *span, sc_real k)
{
    sc_real p[3];
    for (int a = 0; a < 3; a++) p[a] = span->origin[a] + (k * m->job->dt) * span->dir[a];
    return sc_march_sample(m, p);
}

/* The ray through the plan.  The estimate of the ray's error is the
 * largest of its segments' (T d^2 / kappa, or T n d for a brick segment),
 * plus the termination's share when it stopped early (segcast.h). */
SC_KINLINE void sc_march_tolerance(const sc_march *m, const sc_ray_span *span, sc_ray *ray,
                                   sc_counters *c)
{
    const sc_tol_params *tp = m->tol;
    /* Index units travelled per lattice step. */
    const sc_real w = (sc_fabsf((float)span->dir[0]) + sc_fabsf((float)span->dir[1]) +
                       sc_fabsf((float)span->dir[2])) * m->job->dt;
    float worst = 0.0f, bound = 0.0f; /* the largest T d^2 and T n d */
    for (int64_t i = span->k0; i <= span->k1;) {
        int64_t last;
        SC_GLOBAL const sc_tol_brick *b = sc_march_tol_brick(m, span, i, &last);
        const int64_t pass = last - i + 1;
        if (b->kind == SC_TOL_EMPTY) {
            c->skipped_samples += (uint64_t)pass;
            i = last + 1;
            continue;
        }
        const float t = (float)(1.0 - ray->a);
        /* The deviation d this brick's segments may reach, T d^2 / kappa
         * <= share: it grows as the ray's transmittance falls, since what
         * lies behind shows T times weaker. */
        const float allowed = sc_sqrtf(tp->calibration * tp->share / t);
        const float whole = t * b->variation * (float)pass;
        if (whole <= tp->share) {
            /* A brick segment: every sample of the passage is within
             * `variation` of the representative, so the passage is `pass`
             * copies of it, SA = 1 - (1 - alpha)^pass (eq. 7), and differs
             * from the lattice's samples by at most T pass variation: a
             * bound, not an estimate (no middle sample balances it). */
            float rgb[3] = {b->rgb[0], b->rgb[1], b->rgb[2]};
            c->brick_segments++;
            if (whole > bound) bound = whole;
            i = last + 1;
            if (sc_over(ray, m->params, rgb, sc_segment_alpha(b->alpha, (uint32_t)pass), c))
                break;
            continue;
        }
        /* Segments of len points: their samples differ from the middle one
         * by at most rate * w * (len - 1) / 2. */
        const float per_point = b->rate * (float)w;
        int64_t len = pass;
        if (per_point * (float)(pass - 1) > 2.0f * allowed)
            len = 1 + (int64_t)(2.0f * allowed / per_point);
        int stopped = 0;
        for (int64_t j = i; j <= last; j += len) {
            const int64_t n = last - j + 1 < len ? last - j + 1 : len;
            float dev = per_point * (float)(n > 1 ? n - 1 : 1) * 0.5f;
            if (dev > b->variation) dev = b->variation;
            const float tj = (float)(1.0 - ray->a);
            if (tj * dev * dev > worst) worst = tj * dev * dev;
            float v = sc_march_tol_sample(m, span, (sc_real)j + (sc_real)(n - 1) * 0.5);
            c->samples++;
            if (n > 1) c->coarse_segments++;
            ray->at = j;
            if (sc_segment_push(ray, m->params, v, (uint32_t)n, j, c)) {
                stopped = 1;
                break;
            }
        }
        if (stopped) break;
        i = last + 1;
    }
    float estimate = worst / tp->calibration;
    if (bound > estimate) estimate = bound;
    if (ray->done) estimate += tp->termination * tp->brightest;
    if (estimate > c->estimated_error) c->estimated_error = estimate;
}

/* Pixel (x, y) in the tolerance mode, as sc_march_pixel in the others. */
SC_KINLINE void sc_march_tolerance_pixel(const sc_march *m, uint32_t x, uint32_t y,
                                         float out[4], sc_counters *c)
{
    sc_ray ray;
    sc_ray_start(&ray);
    sc_ray_span span;
    c->rays++;
    if (sc_kjob_ray(m->job, x, y, &span) && sc_march_begin(m, &span, &ray)) {
        sc_march_tolerance(m, &span, &ray, c);
        sc_ray_finish(&ray, m->params, c);
    }
    sc_ray_output(&ray, m->params, out);
}

#endif /* SC_KERNEL_MARCH_TOLERANCE_H */
