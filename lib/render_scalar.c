/*
 * render_scalar.c -- the scalar CPU tile renderer, the reference of every
 * other backend: per pixel, kernel/march.h takes the ray's lattice samples
 * (kernel/ray.h) by trilinear interpolation (lib/sample.c) and feeds them
 * through the composer of kernel/compose.h, exactly as segcast_composite
 * feeds given samples.  cl/render.cl runs the same code on OpenCL devices.
 */
#include "compose.h"
#include "fixed_lattice.h"

/* What kernel/march.h asks of its includer: here, the volume in any voxel
 * type and lib/accel.c's walk for skipping. */
typedef struct sc_march {
    const sc_kjob *job;
    const sc_compose_params *params;
    int skipping;
    const sc_shade *shade;
    const sc_clip *clip;
    struct sc_lit_ray *lit;  /* the pixel's lit-ray state (shading) */
    const sc_render_job *render;
    const sc_tol_params *tol;  /* the tolerance mode's, NULL: off */
    const sc_tol_brick *tol_bricks;
    const sc_table *tol_tables;
} sc_march;

static inline float sc_march_sample(const sc_march *m, const double p[3])
{
    return sc_sample_trilinear(m->render->volume, p[0], p[1], p[2]);
}

static inline float sc_march_gradient(const sc_march *m, const double p[3])
{
    return sc_gradient_magnitude(m->render->volume, p[0], p[1], p[2]);
}

static inline void sc_march_gradient_vector(const sc_march *m, const double p[3], float g[3])
{
    sc_gradient(m->render->volume, p[0], p[1], p[2], g);
}

static inline int64_t sc_march_next(const sc_march *m, const sc_ray_span *s, int64_t k)
{
    return sc_accel_next(m->render, s, k);
}

static inline int64_t sc_march_run_end(const sc_march *m, const sc_ray_span *s, int64_t k)
{
    return sc_accel_run_end(m->render, s, k);
}

/* The skipping of MIP and MinIP, which the scalar renderer alone
 * implements (segcast.h, "Backends"), through kernel/march.h's hook. */

/* A TRC projection (MIP, MinIP) with skipping: a brick whose value range
 * cannot pass the ray's running maximum (minimum) is skipped whole, which
 * changes nothing (kernel/blend.h); every other point is taken. */
static int scalar_projection(const sc_march *m, const sc_ray_span *span, sc_ray *ray,
                             sc_counters *k)
{
    const sc_render_job *job = m->render;
    if (!job->range_grid) return 0;
    const int blend = (int)job->params.blend;
    for (int64_t i = span->k0; i <= span->k1;) {
        float range[2];
        int64_t last = sc_accel_brick_last(job, span, i, range);
        if (!sc_reduce_can_change(&ray->reduce, blend, range[0], range[1])) {
            k->skipped_samples += (uint64_t)(last - i + 1);
            i = last + 1;
            continue;
        }
        for (; i <= last; i++) {
            double p[3];
            sc_lattice_position(m->job, span, i, p);
            k->samples++;
            ray->at = i;
            sc_trc_push(ray, m->params, sc_march_sample(m, p), k);
        }
    }
    return 1;
}

#define SC_MARCH_PROJECTION(m, span, ray, c) scalar_projection(m, span, ray, c)
#include "kernel/march.h"

#include "kernel/march_tolerance.h"

/* kernel/compose.h's shading hook (internal.h). */
float sc_lit_sample(const struct sc_lit_ray *lit, int64_t at, float rgb[3], float alpha,
                    sc_counters *k)
{
    return sc_march_lit_sample(lit, at, rgb, alpha, k);
}

/* The host entry points of fixed_lattice.h. */
int64_t sc_volume_entry(const sc_render_job *job, const sc_ray_span *span)
{
    sc_kjob kernel;
    return sc_volume_entry_k(sc_job_kernel(job, &kernel), span);
}

/* The host entry points below run one step of a ray that is not marched
 * here (lib/simd's lanes): the ray is lit for that step only (ray->lit
 * points into this frame). */
#define SC_HOST_MARCH(job, m)                                                          \
    sc_kjob kernel;                                                                    \
    struct sc_lit_ray lit;                                                             \
    const sc_march m = {sc_job_kernel(job, &kernel), &(job)->params, (job)->accel != NULL, \
                        &(job)->shade, &(job)->clip, &lit, job, NULL, NULL, NULL}

int64_t sc_fixed_first_segment(const sc_render_job *job, const sc_ray_span *span,
                               sc_ray *ray, sc_counters *k)
{
    SC_HOST_MARCH(job, m);
    sc_march_light(&m, span, ray);
    int64_t next = sc_march_fixed_first(&m, span, ray, k);
    ray->lit = 0;
    return next;
}

/* sc_src_close (finish 0) or sc_ray_finish (finish 1) on a lit ray. */
static int host_close(const sc_render_job *job, const sc_ray_span *span, sc_ray *ray,
                      int finish, sc_counters *k)
{
    SC_HOST_MARCH(job, m);
    sc_march_light(&m, span, ray);
    int done = 0;
    if (finish) sc_ray_finish(ray, &job->params, k);
    else done = sc_src_close(ray, &job->params, k);
    ray->lit = 0;
    return done;
}

int sc_src_close_job(const sc_render_job *job, const sc_ray_span *span, sc_ray *ray,
                     sc_counters *k)
{
    return host_close(job, span, ray, 0, k);
}

void sc_ray_finish_job(const sc_render_job *job, const sc_ray_span *span, sc_ray *ray,
                       sc_counters *k)
{
    host_close(job, span, ray, 1, k);
}

void sc_render_tile_scalar(const sc_render_job *job, uint32_t x0, uint32_t y0,
                           uint32_t x1, uint32_t y1, sc_counters *k)
{
    sc_kjob kernel;
    const sc_kjob *kj = sc_job_kernel(job, &kernel);
    struct sc_lit_ray lit;
    const sc_march m = {kj, &job->params, job->accel != NULL, &job->shade, &job->clip, &lit,
                        job, job->tol ? &job->tol->params : NULL,
                        job->tol ? job->tol->bricks : NULL,
                        job->tol ? job->tol->tables : NULL};
    for (uint32_t y = y0; y < y1; y++)
        for (uint32_t x = x0; x < x1; x++) {
            /* Row 0 is the top row (segcast.h, "Output"). */
            float *out = job->rgba + 4 * ((size_t)y * job->width + x);
            if (m.tol) sc_march_tolerance_pixel(&m, x, y, out, k);
            else sc_march_pixel(&m, x, y, out, k);
        }
}

void sc_sample_tile_scalar(const sc_render_job *job, uint32_t x0, uint32_t y0,
                           uint32_t x1, uint32_t y1, sc_counters *k)
{
    sc_kjob kernel;
    const sc_kjob *kj = sc_job_kernel(job, &kernel);
    for (uint32_t y = y0; y < y1; y++) {
        for (uint32_t x = x0; x < x1; x++) {
            sc_ray_span span;
            float sum = 0.0f;
            k->rays++;
            if (sc_kjob_ray(kj, x, y, &span)) {
                for (int64_t i = span.k0; i <= span.k1; i++) {
                    double p[3];
                    sc_lattice_position(kj, &span, i, p);
                    sum += sc_sample_trilinear(job->volume, p[0], p[1], p[2]);
                }
                k->samples += (uint64_t)(span.k1 - span.k0 + 1);
            }
            float *out = job->rgba + 4 * ((size_t)y * job->width + x);
            out[0] = sum;
            out[1] = out[2] = out[3] = 0.0f;
        }
    }
}
