/*
 * fixed_lattice.h -- fixed SRC's segments on the camera-fixed lattice.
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
 * start at j n > k0 >= kv): every renderer composites it with
 * sc_fixed_first_segment and then steps the lattice j n, (j + 1) n, ...
 * itself (SIMD and OpenCL included: cl/render.cl mirrors both functions).
 */
#ifndef SEGCAST_FIXED_LATTICE_H
#define SEGCAST_FIXED_LATTICE_H

#include "compose.h"

/* kv: the first lattice point k >= 0 of the span's ray inside the volume's
 * closed box [0, dims - 1] (<= span->k0, since the region lies inside it),
 * by the face tests of sc_job_ray on that box, so kv == k0 bit for bit when
 * no region is set. */
int64_t sc_volume_entry(const sc_render_job *job, const sc_ray_span *span);

/* The first lattice segment start at or after k: where a ray goes on after
 * empty space that reaches k (the segments starting before k have
 * transparent representatives). */
static inline int64_t sc_fixed_start_at_or_after(int64_t k, int64_t n)
{
    return (k + n - 1) / n * n;
}

/* Composites the span's first segment (skipped, with its points counted,
 * when job->accel finds its representative in an empty brick) and returns
 * the start of the next one, or span->k1 + 1 when the ray has ended
 * (stopped by early termination, or no segment left). */
int64_t sc_fixed_first_segment(const sc_render_job *job, const sc_ray_span *span,
                               sc_ray *ray, sc_counters *k);

#endif /* SEGCAST_FIXED_LATTICE_H */
