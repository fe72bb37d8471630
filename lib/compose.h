/*
 * compose.h -- the scalar composer: classification, eq. 2 (TRC) and eq. 7-9
 * (SRC), one sample at a time.  Its one definition is kernel/compose.h,
 * shared with the OpenCL kernels; this header gives it to the library's
 * files (segcast_composite, the scalar and SIMD renderers) with the
 * library's types around it.
 */
#ifndef SEGCAST_COMPOSE_H
#define SEGCAST_COMPOSE_H

#include "internal.h"
#include "kernel/compose.h"

/* sc_src_close and sc_ray_finish on a ray of the span with the job's
 * lighting (segcast.h, "Shading"), as the scalar renderer runs them: for
 * the SIMD renderers (lib/simd), which finish some of a lane's work in
 * scalar code (render_scalar.c). */
int sc_src_close_job(const sc_render_job *job, const sc_ray_span *span, sc_ray *ray,
                     sc_counters *k);
void sc_ray_finish_job(const sc_render_job *job, const sc_ray_span *span, sc_ray *ray,
                       sc_counters *k);

#endif /* SEGCAST_COMPOSE_H */
