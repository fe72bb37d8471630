/*
 * clip.h -- clipping planes on the sample lattice (segcast.h, "Clipping
 * planes"): a ray's span [k0, k1] of lattice indices is cut to the kept
 * half-spaces, deciding each lattice point on the very position that the
 * sampler reads, pos = origin + (k dt) dir (index coordinates).
 *
 * C99 that OpenCL C also compiles (kernel/types.h).
 */
#ifndef SC_KERNEL_CLIP_H
#define SC_KERNEL_CLIP_H

#include "kernel/job.h"

#define SC_CLIP_MAX 6

/* The planes of one render in index coordinates (host: lib/clipping.c): a
 * point of index coordinates x is kept by plane i when
 * normal[i] . x >= offset[i]; a world plane (p, n) of a volume with
 * spacing s becomes normal = s * n' and offset = n' . p', with n', p' the
 * plane in the volume's local frame. */
typedef struct sc_clip {
    uint32_t count;
    sc_real normal[SC_CLIP_MAX][3];
    sc_real offset[SC_CLIP_MAX];
} sc_clip;

/* The planes of a job as the kernels get them (kernel/job.h). */
SC_KINLINE void sc_clip_from_kjob(const sc_kjob *job, sc_clip *clip)
{
    clip->count = job->clip_count;
    for (uint32_t i = 0; i < SC_CLIP_MAX; i++) {
        for (int a = 0; a < 3; a++) clip->normal[i][a] = job->clip_normal[3 * i + a];
        clip->offset[i] = job->clip_offset[i];
    }
}

/* Whether plane i keeps lattice point k of the ray (origin, dir, dt): the
 * position is computed per axis exactly as the renderers compute it. */
SC_KINLINE int sc_clip_keeps(const sc_clip *clip, uint32_t i, const sc_real origin[3],
                                const sc_real dir[3], sc_real dt, int64_t k)
{
    sc_real t = (sc_real)k * dt, f = 0;
    for (int a = 0; a < 3; a++) f += clip->normal[i][a] * (origin[a] + t * dir[a]);
    return f >= clip->offset[i];
}

/* Cuts [*k0, *k1] to the lattice points every plane keeps; returns 0 when
 * none is left.  Along a ray a plane's test changes once (its value is
 * linear in t), so each plane keeps a half-line of k: found by bisection
 * on the actual test, never on an estimate, so the ends are exactly the
 * first and last kept points. */
SC_KINLINE int sc_clip_span(const sc_clip *clip, const sc_real origin[3],
                               const sc_real dir[3], sc_real dt, int64_t *k0, int64_t *k1)
{
    for (uint32_t i = 0; i < clip->count && *k0 <= *k1; i++) {
        sc_real slope = 0;
        for (int a = 0; a < 3; a++) slope += clip->normal[i][a] * dir[a];
        if (slope > 0) {
            /* Kept from some k on: the first kept point in [k0, k1 + 1). */
            if (sc_clip_keeps(clip, i, origin, dir, dt, *k0)) continue;
            int64_t lo = *k0, hi = *k1 + 1; /* lo dropped, hi kept (or past) */
            while (hi - lo > 1) {
                int64_t mid = lo + (hi - lo) / 2;
                if (sc_clip_keeps(clip, i, origin, dir, dt, mid)) hi = mid;
                else lo = mid;
            }
            *k0 = hi;
        } else if (slope < 0) {
            /* Kept up to some k: the last kept point in (k0 - 1, k1]. */
            if (sc_clip_keeps(clip, i, origin, dir, dt, *k1)) continue;
            int64_t lo = *k0 - 1, hi = *k1; /* lo kept (or before), hi dropped */
            while (hi - lo > 1) {
                int64_t mid = lo + (hi - lo) / 2;
                if (sc_clip_keeps(clip, i, origin, dir, dt, mid)) lo = mid;
                else hi = mid;
            }
            *k1 = lo;
        } else if (!sc_clip_keeps(clip, i, origin, dir, dt, *k0)) {
            /* Parallel to the plane: all or nothing. */
            *k1 = *k0 - 1;
        }
    }
    return *k0 <= *k1;
}

#endif /* SC_KERNEL_CLIP_H */
