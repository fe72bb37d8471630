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
    const sc_render_job *render;
} sc_march;

static inline float sc_march_sample(const sc_march *m, const double p[3])
{
    return sc_sample_trilinear(m->render->volume, p[0], p[1], p[2]);
}

static inline float sc_march_gradient(const sc_march *m, const double p[3])
{
    return sc_gradient_magnitude(m->render->volume, p[0], p[1], p[2]);
}

static inline int64_t sc_march_next(const sc_march *m, const sc_ray_span *s, int64_t k)
{
    return sc_accel_next(m->render, s, k);
}

static inline int64_t sc_march_run_end(const sc_march *m, const sc_ray_span *s, int64_t k)
{
    return sc_accel_run_end(m->render, s, k);
}

#include "kernel/march.h"

/* The host entry points of fixed_lattice.h. */
int64_t sc_volume_entry(const sc_render_job *job, const sc_ray_span *span)
{
    sc_kjob kernel;
    return sc_volume_entry_k(sc_job_kernel(job, &kernel), span);
}

int64_t sc_fixed_first_segment(const sc_render_job *job, const sc_ray_span *span,
                               sc_ray *ray, sc_counters *k)
{
    sc_kjob kernel;
    const sc_march m = {sc_job_kernel(job, &kernel), &job->params, job->accel != NULL, job};
    return sc_march_fixed_first(&m, span, ray, k);
}

void sc_render_tile_scalar(const sc_render_job *job, uint32_t x0, uint32_t y0,
                           uint32_t x1, uint32_t y1, sc_counters *k)
{
    sc_kjob kernel;
    const sc_kjob *kj = sc_job_kernel(job, &kernel);
    const sc_march m = {kj, &job->params, job->accel != NULL, job};
    for (uint32_t y = y0; y < y1; y++)
        for (uint32_t x = x0; x < x1; x++)
            /* Row 0 is the top row (segcast.h, "Output"). */
            sc_march_pixel(&m, x, y, job->rgba + 4 * ((size_t)y * job->width + x), k);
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
