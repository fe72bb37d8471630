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
    struct sc_lit_ray *lit;  /* the pixel's lit-ray state (shading) */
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

/* What the scalar renderer alone implements yet (segcast.h, "Backends"),
 * through kernel/march.h's hooks: clipping planes, shading, and the
 * skipping of MIP and MinIP. */

/* What a lit ray needs to take a sample's gradient (kernel/compose.h's
 * SC_LIT_SAMPLE). */
struct sc_lit_ray {
    const sc_render_job *job;
    const sc_kjob *kjob;
    const sc_ray_span *span;
    sc_shade_ray vectors;
};

float sc_lit_sample(const struct sc_lit_ray *lit, int64_t at, float rgb[3], float alpha,
                    sc_counters *k)
{
    double p[3];
    float g[3];
    sc_lattice_position(lit->kjob, lit->span, at, p);
    sc_gradient(lit->job->volume, p[0], p[1], p[2], g);
    k->gradient_samples += 6;
    return sc_shade_sample(&lit->job->shade, &lit->vectors, g, rgb, alpha);
}

/* The span cut to the clipping planes (kernel/clip.h) and, on a lit job,
 * the ray's view vectors (kernel/shade.h): its unit direction in the
 * volume's frame is the span's (index) direction times the spacing.  The
 * lit-ray state lives in the caller's frame (scalar_pixel). */
static int scalar_span(const sc_march *m, sc_ray_span *span, sc_ray *ray)
{
    const sc_render_job *job = m->render;
    if (!sc_clip_span(&job->clip, span->origin, span->dir, job->dt, &span->k0, &span->k1))
        return 0;
    if (job->lit) {
        struct sc_lit_ray *lit = m->lit;
        double d[3], len2 = 0.0;
        for (int a = 0; a < 3; a++) {
            d[a] = span->dir[a] * job->volume->spacing[a];
            len2 += d[a] * d[a];
        }
        for (int a = 0; a < 3; a++) d[a] /= sqrt(len2);
        lit->job = job;
        lit->kjob = m->job;
        lit->span = span;
        sc_shade_ray_setup(&job->shade, d, &lit->vectors);
        ray->lit = lit;
    }
    return 1;
}

/* Fixed SRC's first representative: the first kept point at or after kv. */
static int64_t scalar_clip_entry(const sc_march *m, const sc_ray_span *span, int64_t kv)
{
    const sc_render_job *job = m->render;
    int64_t k1 = span->k1;
    sc_clip_span(&job->clip, span->origin, span->dir, job->dt, &kv, &k1);
    return kv;
}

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

#define SC_MARCH_SPAN(m, span, ray) scalar_span(m, span, ray)
#define SC_MARCH_CLIP_ENTRY(m, span, kv) scalar_clip_entry(m, span, kv)
#define SC_MARCH_PROJECTION(m, span, ray, c) scalar_projection(m, span, ray, c)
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
    const sc_march m = {sc_job_kernel(job, &kernel), &job->params, job->accel != NULL, job,
                        NULL};
    return sc_march_fixed_first(&m, span, ray, k);
}

void sc_render_tile_scalar(const sc_render_job *job, uint32_t x0, uint32_t y0,
                           uint32_t x1, uint32_t y1, sc_counters *k)
{
    sc_kjob kernel;
    const sc_kjob *kj = sc_job_kernel(job, &kernel);
    struct sc_lit_ray lit;
    const sc_march m = {kj, &job->params, job->accel != NULL, job, &lit};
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
