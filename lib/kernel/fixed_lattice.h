/*
 * kernel/fixed_lattice.h -- fixed SRC's segments on the camera-fixed
 * lattice (CONTRACTS.md, issue 17).
 *
 * Segment j of a ray holds the lattice points k with floor(k / n) == j
 * (t_k = k dt), intersected with the ray's span [k0, k1]; its one sample,
 * the representative, is lattice point max(j n, kv), kv the ray's first
 * point inside the VOLUME's box (not the region's), and the segment's m
 * points in the span composite W(alpha, m) (eq. 7-9).  So a region renders
 * exactly its part of each segment, with the representative of the whole
 * render: regions that share faces composite (segcast_composite_over) to
 * the whole image up to float rounding, as TRC does.  Only the span's first
 * segment can start before k0 or have kv as representative (later ones
 * start at j n > k0 >= kv); kernel/march.h composites it first and then
 * steps the lattice j n, (j + 1) n, ...; the SIMD renderers do the same
 * through lib/fixed_lattice.h.
 */
#ifndef SC_KERNEL_FIXED_LATTICE_H
#define SC_KERNEL_FIXED_LATTICE_H

#include "kernel/ray.h"

/* Whether lattice point k of the span lies in the volume's closed box
 * [0, dims - 1]: the position of the face tests (sc_lattice_coord), so that
 * the answer is sc_kjob_ray's for a render without a region. */
SC_KINLINE int sc_volume_inside(const sc_kjob *job, const sc_ray_span *span, int64_t k)
{
    for (int a = 0; a < 3; a++) {
        sc_real p = sc_lattice_coord(job, span, a, k);
        if (!(p >= 0.0 && p <= (sc_real)(job->dims[a] - 1))) return 0;
    }
    return 1;
}

/* kv: the first lattice point k >= 0 of the span's ray inside the volume's
 * box (<= k0, since the region lies inside it), so kv == k0 bit for bit
 * when no region is set.  The points inside form one range of k (each face
 * test flips once along the ray) that holds k0: gallop down from k0 until
 * a point is outside, then bisect.  One test when kv == k0. */
SC_KINLINE int64_t sc_volume_entry_k(const sc_kjob *job, const sc_ray_span *span)
{
    int64_t in = span->k0, out = -1;
    for (int64_t step = 1; in > 0; step *= 2) {
        int64_t probe = in > step ? in - step : 0;
        if (!sc_volume_inside(job, span, probe)) {
            out = probe;
            break;
        }
        in = probe;
    }
    while (in - out > 1) {
        int64_t mid = out + (in - out) / 2;
        if (sc_volume_inside(job, span, mid)) in = mid;
        else out = mid;
    }
    return in;
}

/* The first lattice segment start at or after k: where a ray goes on after
 * empty space that reaches k (the segments starting before k have
 * transparent representatives). */
SC_KINLINE int64_t sc_fixed_start_at_or_after(int64_t k, int64_t n)
{
    return (k + n - 1) / n * n;
}

#endif /* SC_KERNEL_FIXED_LATTICE_H */
