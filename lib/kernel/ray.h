/*
 * kernel/ray.h -- the geometry of one ray: the pixel's ray in index
 * coordinates and the exact ends [k0, k1] of its lattice inside the box.
 *
 * The sample of lattice index k is at origin + (k dt) dir
 * (sc_lattice_position), computed from k directly, so no drift along long
 * rays, and the face tests that decide k0 and k1 compute the very same
 * position: the decision and the sample agree bit for bit, and two boxes
 * that share a face (segcast.h, settings->region) never both take, or
 * both miss, a point on it.  That holds in either precision of sc_real.
 */
#ifndef SC_KERNEL_RAY_H
#define SC_KERNEL_RAY_H

#include "kernel/job.h"

/* Lattice indices beyond 2^52 are not exact in a double; rays that would
 * need them (an eye absurdly far away at a tiny step) take no sample. */
#define SC_MAX_LATTICE 4503599627370496.0
#define SC_MAX_K ((int64_t)1 << 52)

/* One ray in voxel index coordinates (local frame / spacing): samples at
 * k0 <= k <= k1 (none when k1 < k0).  dir is the unit direction divided by
 * the spacing, so that t stays in world units. */
typedef struct sc_ray_span {
    sc_real origin[3];
    sc_real dir[3];
    sc_real inv_dir[3];  /* 1 / dir, 0 where dir is 0: estimates only */
    int64_t k0, k1;
} sc_ray_span;

SC_KINLINE sc_real sc_lattice_coord(const sc_kjob *job, const sc_ray_span *span, int a,
                                   int64_t k)
{
    return span->origin[a] + ((sc_real)k * job->dt) * span->dir[a];
}

SC_KINLINE void sc_lattice_position(const sc_kjob *job, const sc_ray_span *span, int64_t k,
                                   sc_real pos[3])
{
    SC_UNROLL_LOOP
    for (int a = 0; a < 3; a++) pos[a] = sc_lattice_coord(job, span, a, k);
}

/* Whether lattice point k passes one face of the box on axis a: lo <= p
 * (the lower face, always closed), or p <= hi on a closed upper face,
 * p < hi on a half-open one (a face shared with a neighbour box, which
 * takes the points on it). */
SC_KINLINE int sc_face_passed(const sc_kjob *job, const sc_ray_span *span, int a, int upper,
                             int64_t k)
{
    sc_real p = sc_lattice_coord(job, span, a, k);
    if (!upper) return p >= job->box_lo[a];
    return job->hi_closed[a] ? p <= job->box_hi[a] : p < job->box_hi[a];
}

/* The first k in [-1, SC_MAX_K] at which sc_face_passed(...) == want, for
 * a face whose test flips once along the ray (positions are monotonic in
 * k, since every rounding step is), starting from the analytic guess:
 * gallop away from it until the test flips, then bisect.  Exact whatever
 * the rounding of the guess, in a few evaluations when the guess is
 * good. */
SC_KINLINE int64_t sc_first_k(const sc_kjob *job, const sc_ray_span *span, int a, int upper,
                             int want, sc_real guess)
{
    if (!(guess > -1.0)) guess = -1.0; /* also NaN */
    if (guess > (sc_real)SC_MAX_K) guess = (sc_real)SC_MAX_K;
    int64_t g = (int64_t)floor(guess);
    int64_t lo, hi; /* passed(lo) != want, passed(hi) == want */
    if (sc_face_passed(job, span, a, upper, g) == want) {
        hi = g;
        lo = g;
        for (int64_t step = 1; lo > -1; step *= 2) {
            lo = hi - step < -1 ? -1 : hi - step;
            if (sc_face_passed(job, span, a, upper, lo) != want) break;
            hi = lo;
        }
        if (lo == hi) return hi; /* true from -1 on */
    } else {
        lo = g;
        hi = g;
        for (int64_t step = 1; hi < SC_MAX_K; step *= 2) {
            hi = lo + step > SC_MAX_K ? SC_MAX_K : lo + step;
            if (sc_face_passed(job, span, a, upper, hi) == want) break;
            lo = hi;
        }
        if (lo == hi) return SC_MAX_K + 1; /* never within range */
    }
    while (hi - lo > 1) {
        int64_t mid = lo + (hi - lo) / 2;
        if (sc_face_passed(job, span, a, upper, mid) == want) hi = mid;
        else lo = mid;
    }
    return hi;
}

/* The span of pixel (x, y): the camera ray (segcast.h, "Rays"), clipped
 * to the box with t >= 0 and the half-open shared faces.  Returns 1 when
 * it has at least one sample. */
SC_KINLINE int sc_kjob_ray(const sc_kjob *job, uint32_t x, uint32_t y, sc_ray_span *span)
{
    /* The pixel centre on the image plane. */
    sc_real px = (((sc_real)x + 0.5) / (sc_real)job->width - 0.5) * job->view_width;
    sc_real py = (0.5 - ((sc_real)y + 0.5) / (sc_real)job->height) * job->view_height;
    sc_real o[3], d[3];
    for (int a = 0; a < 3; a++) {
        if (!job->perspective) {
            o[a] = job->eye[a] + px * job->right[a] + py * job->up[a];
            d[a] = job->dir[a];
        } else {
            o[a] = job->eye[a];
            d[a] = job->dir[a] + px * job->right[a] + py * job->up[a];
        }
    }
    if (job->perspective) {
        sc_real len = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        for (int a = 0; a < 3; a++) d[a] /= len;
    }
    /* Index coordinates: dividing the direction by the spacing too keeps
     * t in world units. */
    for (int a = 0; a < 3; a++) {
        span->origin[a] = o[a] / job->spacing[a];
        span->dir[a] = d[a] / job->spacing[a];
    }
    span->k0 = 0;
    span->k1 = -1;

    /* Slab method on the box, clipped to t >= 0: a quick answer for the
     * rays that clearly miss, and the guesses for the exact ends below.
     * An axis of zero extent (a dimension of 1) has no positive path
     * length: no sample.  Reciprocals, so that the slabs and the guesses
     * multiply: they are estimates (the exact ends come from the face
     * tests), and divisions were a good part of a ray's setup. */
    const sc_real dt = job->dt;
    sc_real t_enter = 0.0, t_exit = INFINITY;
    for (int a = 0; a < 3; a++) {
        sc_real lo = job->box_lo[a], hi = job->box_hi[a];
        if (!(hi > lo)) return 0;
        sc_real o_a = span->origin[a], d_a = span->dir[a];
        span->inv_dir[a] = 0.0;
        if (d_a == 0.0) {
            /* Parallel to the faces: p = o_a at every k, on the faces
             * included (with the half-open rule of the face tests). */
            if (!sc_face_passed(job, span, a, 0, 0) || !sc_face_passed(job, span, a, 1, 0))
                return 0;
            continue;
        }
        span->inv_dir[a] = 1.0 / d_a;
        sc_real t1 = (lo - o_a) * span->inv_dir[a], t2 = (hi - o_a) * span->inv_dir[a];
        if (t1 > t2) {
            sc_real swap = t1;
            t1 = t2;
            t2 = swap;
        }
        if (t1 > t_enter) t_enter = t1;
        if (t2 < t_exit) t_exit = t2;
    }
    /* Rays that graze an edge can come out a rounding error short, so
     * only a miss by more than a step is final here. */
    if (t_enter - t_exit > dt) return 0;
    if (!(t_exit / dt < SC_MAX_LATTICE)) return 0;

    /* The samples are exactly the lattice points k >= 0 that pass all six
     * face tests.  Each test flips once along the ray, so the points form
     * the interval between the last "starts passing" and the first "stops
     * passing" of the faces. */
    int64_t k0 = 0, k1 = SC_MAX_K;
    const sc_real inv_dt = 1.0 / dt;
    for (int a = 0; a < 3; a++) {
        sc_real d_a = span->dir[a];
        if (d_a == 0.0) continue;
        sc_real o_a = span->origin[a], scale = span->inv_dir[a] * inv_dt;
        sc_real t_lo = (job->box_lo[a] - o_a) * scale, t_hi = (job->box_hi[a] - o_a) * scale;
        /* Moving up the axis, the lower face starts passing and the upper
         * one stops; moving down, the other way round. */
        int enter_face = d_a > 0 ? 0 : 1, exit_face = 1 - enter_face;
        sc_real enter_guess = d_a > 0 ? t_lo : t_hi, exit_guess = d_a > 0 ? t_hi : t_lo;
        int64_t first_in = sc_first_k(job, span, a, enter_face, 1, enter_guess);
        int64_t first_out = sc_first_k(job, span, a, exit_face, 0, exit_guess);
        if (first_in > k0) k0 = first_in;
        if (first_out - 1 < k1) k1 = first_out - 1;
    }
    if (k1 < k0) return 0;
    span->k0 = k0;
    span->k1 = k1;
    return 1;
}

#endif /* SC_KERNEL_RAY_H */
