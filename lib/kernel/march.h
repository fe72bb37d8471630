/*
 * kernel/march.h -- the three methods along one ray's span, and a whole
 * pixel: TRC (eq. 2), fixed SRC and adaptive SRC (eq. 4, 7-9), with
 * empty-space skipping, written once for the scalar renderer and the
 * OpenCL kernels.
 *
 * The includer defines, before including this header, the type sc_march
 * with at least the members
 *   const sc_kjob *job;  const sc_compose_params *params;  int skipping;
 *   const sc_shade *shade;  const sc_clip *clip;  struct sc_lit_ray *lit;
 * (the lighting and clipping planes of the job, and the pixel's lit-ray
 * state, written by sc_march_pixel) and these functions of it:
 *   float sc_march_sample(const sc_march *m, const sc_real p[3])
 *   float sc_march_gradient(const sc_march *m, const sc_real p[3])
 *   void sc_march_gradient_vector(const sc_march *m, const sc_real p[3],
 *                                 float g[3])
 *       the trilinear sample, gradient magnitude and gradient at index
 *       position p;
 *   int64_t sc_march_next(const sc_march *m, const sc_ray_span *s, int64_t k)
 *       the first lattice index >= k whose sample may be visible, k1 + 1
 *       when none is (every point in [k, result) lies in a brick whose
 *       values all classify to alpha = 0);
 *   int64_t sc_march_run_end(const sc_march *m, const sc_ray_span *s, int64_t k)
 *       the first lattice index >= k in such a brick, k1 + 1 when none.
 * The host answers the last two with lib/accel.c's walk (sc_accel_next,
 * sc_accel_run_end), OpenCL by testing each point's brick: the same
 * answers, so images and counters (skipped samples too) agree.
 *
 * Shading: kernel/compose.h calls the includer's SC_LIT_SAMPLE for each
 * visible sample of a lit ray; both includers define it as
 * sc_march_lit_sample below.  One optional hook (a macro; without it
 * nothing changes), which the host alone defines (segcast.h, "Backends"):
 *   SC_MARCH_PROJECTION(m, span, ray, c)  before TRC: marches a MIP or
 *       MinIP with its own skipping and returns 1, or returns 0.
 *
 * Skipping, as internal.h states it: TRC jumps to the next visible point
 * (exact: the skipped samples composite nothing); fixed SRC to the first
 * segment start at or after it (its skipped segments have transparent
 * samples); adaptive SRC closes its open segment first (a skipped run ends
 * a segment, as a change of value would).
 */
#ifndef SC_KERNEL_MARCH_H
#define SC_KERNEL_MARCH_H

#include "kernel/clip.h"
#include "kernel/compose.h"
#include "kernel/fixed_lattice.h"
#include "kernel/ray.h"
#include "kernel/shade.h"

/* What a lit ray needs to take a sample's gradient. */
struct sc_lit_ray {
    const sc_march *m;
    const sc_ray_span *span;
    sc_shade_ray vectors;
};

/* A visible sample of opacity alpha at lattice point `at`: its gradient
 * (6 samples) and Blinn-Phong (kernel/shade.h); returns the opacity. */
SC_KINLINE float sc_march_lit_sample(const struct sc_lit_ray *lit, int64_t at, float rgb[3],
                                    float alpha, sc_counters *c)
{
    sc_real p[3];
    float g[3];
    sc_lattice_position(lit->m->job, lit->span, at, p);
    sc_march_gradient_vector(lit->m, p, g);
    c->gradient_samples += 6;
    return sc_shade_sample(lit->m->shade, &lit->vectors, g, rgb, alpha);
}

/* On a lit job, the ray's view vectors: its unit direction in the
 * volume's frame is the span's (index) direction times the spacing. */
SC_KINLINE void sc_march_light(const sc_march *m, const sc_ray_span *span, sc_ray *ray)
{
    if (m->job->lit) {
        sc_real d[3], len2 = 0;
        for (int a = 0; a < 3; a++) {
            d[a] = span->dir[a] * m->job->spacing[a];
            len2 += d[a] * d[a];
        }
        for (int a = 0; a < 3; a++) d[a] /= sqrt(len2);
        m->lit->m = m;
        m->lit->span = span;
        sc_shade_ray_setup(m->shade, d, &m->lit->vectors);
        ray->lit = m->lit;
    }
}

/* After the span is found: cut to the clipping planes (kernel/clip.h), and
 * the lighting (sc_march_light).  0 when nothing is left of the span. */
SC_KINLINE int sc_march_begin(const sc_march *m, sc_ray_span *span, sc_ray *ray)
{
    if (!sc_clip_span(m->clip, span->origin, span->dir, m->job->dt, &span->k0, &span->k1))
        return 0;
    sc_march_light(m, span, ray);
    return 1;
}

SC_KINLINE float sc_march_sample_at(const sc_march *m, const sc_ray_span *span, int64_t k)
{
    sc_real p[3];
    sc_lattice_position(m->job, span, k, p);
    return sc_march_sample(m, p);
}

/* Inside a visible run every point is taken without asking again, which
 * is the same as asking at each point (sc_march_next would answer the
 * point itself) and much cheaper.  Returns the point to take (> k1 when
 * the rest of the span is empty), sets *run_end, and counts the skipped
 * points. */
SC_KINLINE int64_t sc_march_skip(const sc_march *m, const sc_ray_span *span, int64_t k,
                                int64_t *run_end, sc_counters *c)
{
    int64_t next = sc_march_next(m, span, k);
    if (next > k) c->skipped_samples += (uint64_t)(next - k);
    *run_end = next <= span->k1 ? sc_march_run_end(m, span, next) : next;
    return next;
}

/* The visible lattice point i of a TRC ray (eq. 2), of sample value v:
 * counted and pushed; 1 once the ray has stopped.  sc_march_trc takes its
 * points through it, and so does cl/render.cl's packet kernel, which steps
 * several rays in lockstep and samples every lane. */
SC_KINLINE int sc_march_trc_take(const sc_march *m, sc_ray *ray, int64_t i, float v,
                                 sc_counters *c)
{
    c->samples++;
    ray->at = i;
    return sc_trc_push(ray, m->params, v, c);
}

/* TRC (eq. 2): every lattice sample is classified and composited. */
SC_KINLINE void sc_march_trc(const sc_march *m, const sc_ray_span *span, sc_ray *ray,
                            sc_counters *c)
{
#ifdef SC_MARCH_PROJECTION
    if (SC_MARCH_PROJECTION(m, span, ray, c)) return;
#endif
    int64_t run_end = m->skipping ? span->k0 : span->k1 + 1;
    for (int64_t i = span->k0; i <= span->k1; i++) {
        if (i >= run_end) {
            i = sc_march_skip(m, span, i, &run_end, c);
            if (i > span->k1) break;
        }
        if (sc_march_trc_take(m, ray, i, sc_march_sample_at(m, span, i), c)) break;
    }
}

/* Fixed SRC's first segment on the lattice (kernel/fixed_lattice.h):
 * composited with its representative max(j n, kv), or skipped (its points
 * counted) when that lies in empty space.  Returns the start of the next
 * segment, or k1 + 1 once the ray has ended. */
SC_KINLINE int64_t sc_march_fixed_first(const sc_march *m, const sc_ray_span *span,
                                        sc_ray *ray, sc_counters *c)
{
    const int64_t n = m->params->fixed_length;
    const int64_t start = span->k0 / n * n, next = start + n; /* k0 >= 0 */
    const int64_t last = next - 1 < span->k1 ? next - 1 : span->k1;
    const uint32_t len = (uint32_t)(last - span->k0 + 1);
    int64_t kv = start < span->k0 ? sc_volume_entry_k(m->job, span) : span->k0;
    if (kv < span->k0 && m->clip->count) {
        /* Clipping planes cut the entry too, so that the representative is
         * a point they keep (segcast.h, "Clipping planes"): the first kept
         * point at or after kv, which is at most k0. */
        int64_t k1 = span->k1;
        sc_clip_span(m->clip, span->origin, span->dir, m->job->dt, &kv, &k1);
    }
    const int64_t rep = start > kv ? start : kv;
    /* A transparent representative composites nothing (internal.h). */
    if (m->skipping && sc_march_next(m, span, rep) > rep) {
        c->skipped_samples += len;
        return next;
    }
    float v = sc_march_sample_at(m, span, rep);
    c->samples++;
    ray->at = rep;
    if (sc_fixed_push(ray, m->params, v, len, c)) return span->k1 + 1;
    return next;
}

/* Fixed SRC on the lattice of segments: the first segment, then one sample
 * (the start j n) for each segment of n, the last one cut at k1 (eq. 7-9
 * with W(alpha, len)). */
SC_KINLINE void sc_march_fixed(const sc_march *m, const sc_ray_span *span, sc_ray *ray,
                               sc_counters *c)
{
    const int64_t n = m->params->fixed_length;
    int64_t start = sc_march_fixed_first(m, span, ray, c);
    int64_t run_end = m->skipping ? start : span->k1 + 1;
    while (start <= span->k1) {
        if (start >= run_end) {
            int64_t next = sc_march_next(m, span, start);
            if (next > start) {
                /* The segments starting before `next` have transparent
                 * representatives. */
                int64_t jump = sc_fixed_start_at_or_after(next, n);
                int64_t end = jump <= span->k1 ? jump : span->k1 + 1;
                c->skipped_samples += (uint64_t)(end - start);
                start = jump;
                continue; /* the new start may be empty too */
            }
            run_end = sc_march_run_end(m, span, start);
        }
        int64_t left = span->k1 - start + 1;
        uint32_t len = left < n ? (uint32_t)left : (uint32_t)n;
        float v = sc_march_sample_at(m, span, start);
        c->samples++;
        ray->at = start;
        if (sc_fixed_push(ray, m->params, v, len, c)) break;
        start += n;
    }
}

/* Adaptive SRC (eq. 4, 7-9): the composer merges similar samples. */
SC_KINLINE void sc_march_src(const sc_march *m, const sc_ray_span *span, sc_ray *ray,
                            sc_counters *c)
{
    const int use_gradient = m->params->use_gradient;
    int64_t run_end = m->skipping ? span->k0 : span->k1 + 1;
    for (int64_t i = span->k0; i <= span->k1; i++) {
        if (i >= run_end) {
            int64_t next = sc_march_skip(m, span, i, &run_end, c);
            if (next > i) {
                if (ray->len > 0 && sc_src_close(ray, m->params, c)) return;
                i = next;
                if (i > span->k1) break;
            }
        }
        sc_real p[3];
        sc_lattice_position(m->job, span, i, p);
        float v = sc_march_sample(m, p);
        c->samples++;
        float g = 0.0f;
        if (use_gradient) {
            g = sc_march_gradient(m, p);
            c->gradient_samples += 6;
        }
        ray->at = i;
        if (sc_src_push(ray, m->params, v, g, c)) return;
    }
}

/* Pixel (x, y): its ray through the method, over the background, into
 * out (premultiplied RGBA). */
SC_KINLINE void sc_march_pixel(const sc_march *m, uint32_t x, uint32_t y, float out[4],
                              sc_counters *c)
{
    sc_ray ray;
    sc_ray_start(&ray);
    sc_ray_span span;
    c->rays++;
    if (sc_kjob_ray(m->job, x, y, &span) && sc_march_begin(m, &span, &ray)) {
        if (m->params->method == SC_METHOD_TRC) sc_march_trc(m, &span, &ray, c);
        else if (m->params->method == SC_METHOD_SRC_FIXED) sc_march_fixed(m, &span, &ray, c);
        else sc_march_src(m, &span, &ray, c);
        sc_ray_finish(&ray, m->params, c);
    }
    sc_ray_output(&ray, m->params, out);
}

#endif /* SC_KERNEL_MARCH_H */
