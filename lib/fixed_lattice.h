/*
 * fixed_lattice.h -- fixed SRC's segments on the camera-fixed lattice, for
 * the library's renderers that step the lattice themselves (lib/simd).
 * The definition, shared with the scalar renderer and the OpenCL kernels,
 * is kernel/fixed_lattice.h (the lattice, kv) and kernel/march.h
 * (sc_march_fixed_first, the first segment); these are their host entry
 * points over a render job (defined in render_scalar.c).
 */
#ifndef SEGCAST_FIXED_LATTICE_H
#define SEGCAST_FIXED_LATTICE_H

#include "compose.h"
#include "kernel/fixed_lattice.h"

/* kv: the first lattice point k >= 0 of the span's ray inside the volume's
 * closed box [0, dims - 1] (<= span->k0), sc_volume_entry_k. */
int64_t sc_volume_entry(const sc_render_job *job, const sc_ray_span *span);

/* Composites the span's first segment (skipped, with its points counted,
 * when job->accel finds its representative in an empty brick) and returns
 * the start of the next one, or span->k1 + 1 when the ray has ended
 * (stopped by early termination, or no segment left). */
int64_t sc_fixed_first_segment(const sc_render_job *job, const sc_ray_span *span,
                               sc_ray *ray, sc_counters *k);

#endif /* SEGCAST_FIXED_LATTICE_H */
