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
 * The includer defines what kernel/march.h asks, its sc_march with three
 * more members: `const sc_tol_params *tol`, `SC_GLOBAL const
 * sc_tol_brick *tol_bricks` (the plan) and `const sc_table *tol_tables`
 * (the tables of the length classes, tol->class_count of them).
 */
#ifndef SC_KERNEL_MARCH_TOLERANCE_H
#define SC_KERNEL_MARCH_TOLERANCE_H

#include "kernel/march.h"
#include "kernel/tolerance.h"

/* 1 - (1 - alpha)^n = alpha W(alpha, n) (eq. 7) for the long segments of
 * this mode, by binary powering: log2 n products instead of
 * sc_segment_alpha's n - 1 (n <= 16) or expm1 and log1p.  In double the
 * power is exact to 1e-15, so SA is within 1e-15 absolute, far inside the
 * tolerance (sc_segment_alpha's digits matter for faint samples in the
 * exact methods, not here). */
SC_KINLINE sc_real sc_tol_segment_alpha(float alpha, int64_t n)
{
    sc_real base = 1.0 - (sc_real)alpha, power = 1.0;
    for (; n > 0; n >>= 1) {
        if (n & 1) power *= base;
        base *= base;
    }
    return 1.0 - power;
}

/* Segment value v of n lattice points: classified and composited with
 * SA = 1 - (1 - alpha)^n, as sc_segment_push does for one point. */
SC_KINLINE int sc_tol_push(sc_ray *ray, const sc_compose_params *p, float v, int64_t n,
                           sc_counters *c)
{
    float rgb[3];
    float alpha = sc_classify(p->table, v, rgb);
    c->tf_lookups++;
    return sc_over(ray, p, rgb, n == 1 ? (sc_real)alpha : sc_tol_segment_alpha(alpha, n), c);
}

/* A sample at the real lattice position k (the middle of an even
 * segment lies between two lattice points). */
SC_KINLINE float sc_march_tol_sample(const sc_march *m, const sc_ray_span *span, sc_real k)
{
    sc_real p[3];
    for (int a = 0; a < 3; a++) p[a] = span->origin[a] + (k * m->job->dt) * span->dir[a];
    return sc_march_sample(m, p);
}

/* The walk through the brick grid: a 3-D DDA (Amanatides and Woo 1987)
 * in lattice units.  Brick b of an axis holds the cells [b B, (b + 1) B)
 * of lib/accel.c's grid (B = 2^log2); a lattice point at x lies in cell
 * floor(x) clamped to [0, n - 2], as the sampler reads it.  The DDA
 * computes where the ray crosses each next face from the span's origin and
 * direction, so a point within rounding of a face may be given to the
 * brick beside its own: both read the face's voxels, so its value lies
 * within rounding of both bricks' ranges. */
typedef struct sc_tol_walk {
    int32_t b[3], step[3], count[3];
    sc_real next[3];   /* lattice index (real) of the next face per axis */
    sc_real delta[3];  /* lattice steps per brick per axis */
} sc_tol_walk;

SC_KINLINE void sc_tol_walk_start(const sc_tol_params *tp, const sc_kjob *job,
                                  const sc_ray_span *span, int64_t k, sc_tol_walk *w)
{
    const sc_real size = (sc_real)((int32_t)1 << tp->brick_log2);
    for (int a = 0; a < 3; a++) {
        const sc_real last = (sc_real)job->dims[a] - 1.0;
        sc_real x = sc_lattice_coord(job, span, a, k);
        if (!(x >= 0.0)) x = 0.0;
        if (x > last) x = last;
        int32_t cell = (int32_t)x, cell_max = (int32_t)job->dims[a] - 2;
        w->b[a] = (cell < cell_max ? cell : cell_max) >> tp->brick_log2;
        w->count[a] = (int32_t)tp->bricks[a];
        const sc_real d = span->dir[a] * job->dt; /* index units per step */
        w->step[a] = d > 0.0 ? 1 : -1;
        w->delta[a] = d != 0.0 ? size / (d > 0.0 ? d : -d) : INFINITY;
        if (d > 0.0 && w->b[a] + 1 < w->count[a])
            w->next[a] = ((sc_real)(w->b[a] + 1) * size - span->origin[a]) / d;
        else if (d < 0.0 && w->b[a] > 0)
            w->next[a] = ((sc_real)w->b[a] * size - span->origin[a]) / d;
        else
            w->next[a] = INFINITY;
    }
}

/* The last lattice point (<= k1, >= k) of the current brick; then steps
 * into the next one.  Moving up an axis a point on the face belongs to
 * the brick above (ceil - 1), moving down to the brick it leaves (floor). */
SC_KINLINE int64_t sc_tol_walk_last(sc_tol_walk *w, int64_t k, int64_t k1)
{
    int64_t last = k1;
    int axis = -1;
    for (int a = 0; a < 3; a++) {
        if (!(w->next[a] <= (sc_real)k1)) continue;
        int64_t l = w->step[a] > 0 ? (int64_t)ceil(w->next[a]) - 1 : (int64_t)floor(w->next[a]);
        if (l < last) {
            last = l;
            axis = a;
        }
    }
    if (last < k) last = k;
    if (axis >= 0) {
        /* Every axis whose face the ray crosses after `last`. */
        for (int a = 0; a < 3; a++) {
            if (!(w->next[a] <= (sc_real)k1)) continue;
            int64_t l = w->step[a] > 0 ? (int64_t)ceil(w->next[a]) - 1
                                       : (int64_t)floor(w->next[a]);
            if (l > last) continue;
            w->b[a] += w->step[a];
            int more = w->step[a] > 0 ? w->b[a] + 1 < w->count[a] : w->b[a] > 0;
            w->next[a] = more ? w->next[a] + w->delta[a] : INFINITY;
        }
    }
    return last;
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
    sc_tol_walk walk;
    sc_tol_walk_start(tp, m->job, span, span->k0, &walk);
    for (int64_t i = span->k0; i <= span->k1;) {
        SC_GLOBAL const sc_tol_brick *b =
            m->tol_bricks + walk.b[0] + tp->bricks[0] * (walk.b[1] + tp->bricks[1] * walk.b[2]);
        const int64_t last = sc_tol_walk_last(&walk, i, span->k1);
        const int64_t pass = last - i + 1;
        if (b->log2_t > 0.0f) { /* empty */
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
            if (sc_over(ray, m->params, rgb, sc_tol_segment_alpha(b->alpha, pass), c))
                break;
            continue;
        }
        /* Segments of len points: their samples differ from the middle one
         * by at most rate * w * (len - 1) / 2. */
        const float per_point = b->rate * (float)w;
        int64_t len = pass;
        if (per_point * (float)(pass - 1) > 2.0f * allowed)
            len = 1 + (int64_t)(2.0f * allowed / per_point);
        /* The longest length class within it: its table is corrected for
         * that many lattice steps, so a full segment classifies as TRC
         * does at that step; the shorter last one of the brick takes the
         * power. */
        uint32_t cls = 0;
        while (cls + 1 < tp->class_count && (int64_t)tp->class_len[cls + 1] <= len) cls++;
        if (tp->class_count) len = tp->class_len[cls];
        const sc_table *table = m->tol_tables + cls;
        int stopped = 0;
        for (int64_t j = i; j <= last; j += len) {
            const int64_t n = last - j + 1 < len ? last - j + 1 : len;
            /* One point is the lattice itself: no deviation. */
            float dev = per_point * (float)(n - 1) * 0.5f;
            if (dev > b->variation) dev = b->variation;
            const float tj = (float)(1.0 - ray->a);
            if (tj * dev * dev > worst) worst = tj * dev * dev;
            float v = sc_march_tol_sample(m, span, (sc_real)j + (sc_real)(n - 1) * 0.5);
            c->samples++;
            if (n > 1) c->coarse_segments++;
            ray->at = j;
            int done;
            if (n == len && tp->class_count) {
                float rgb[3];
                float alpha = sc_classify(table, v, rgb);
                c->tf_lookups++;
                done = sc_over(ray, m->params, rgb, (sc_real)alpha, c);
            } else {
                done = sc_tol_push(ray, m->params, v, n, c);
            }
            if (done) {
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
