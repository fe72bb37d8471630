/*
 * compose.h -- the scalar composer: classification, eq. 2 (TRC) and eq. 7-9
 * (SRC), one sample at a time.
 *
 * Both segcast_composite (samples given) and the scalar renderer (samples
 * taken from the volume) feed samples through these functions, so the two
 * give the same bits on the same sample values.  The SIMD and OpenCL paths
 * are tested against this code.
 */
#ifndef SEGCAST_COMPOSE_H
#define SEGCAST_COMPOSE_H

#include "internal.h"
#include "kernel/blend.h"

#include <math.h>

/* The geometry a shaded ray needs to take a gradient (render_scalar.c);
 * NULL in sc_ray.lit when nothing is shaded. */
struct sc_lit_ray;
/* Shades a sample of opacity alpha > 0 at lattice point `at` of the ray
 * (shade.h) and counts its gradient; returns the opacity. */
float sc_lit_sample(const struct sc_lit_ray *lit, int64_t at, float rgb[3], float alpha,
                    sc_counters *k);

/* One ray being composited front to back. */
typedef struct sc_ray {
    double c[3];        /* accumulated premultiplied colour C' */
    double a;           /* accumulated opacity A' */
    int done;           /* stopped by early ray termination */
    /* The open adaptive segment (len == 0: none). */
    uint32_t len;
    float first;        /* V, the value that opened it */
    float first_gradient;
    float last;
    double sum;         /* of its values, for the mean representative */
    /* Shading (segcast.h, "Shading"): the lattice point of the sample being
     * pushed (set by the renderer), and of the open segment's first and
     * last samples, whose normal the segment takes. */
    const struct sc_lit_ray *lit;
    int64_t at, at_first, at_last;
    sc_reduce reduce;   /* blend modes other than COMPOSITE */
    sc_btf btf;         /* back to front */
} sc_ray;

static inline void sc_ray_start(sc_ray *ray)
{
    ray->c[0] = ray->c[1] = ray->c[2] = 0.0;
    ray->a = 0.0;
    ray->done = 0;
    ray->len = 0;
    ray->first = ray->first_gradient = ray->last = 0.0f;
    ray->sum = 0.0;
    ray->lit = NULL;
    ray->at = ray->at_first = ray->at_last = 0;
    sc_reduce_start(&ray->reduce);
    sc_btf_start(&ray->btf);
}

/* Linear interpolation in the corrected table; returns the per-sample
 * opacity alpha and writes the non-premultiplied colour.  NaN is
 * transparent. */
static inline float sc_classify(const sc_table *t, float v, float rgb[3])
{
    if (v != v) {
        rgb[0] = rgb[1] = rgb[2] = 0.0f;
        return 0.0f;
    }
    float f = (v - t->lo) * t->scale;
    if (f < 0.0f) f = 0.0f;
    if (f > t->last) f = t->last;
    uint32_t i = (uint32_t)f;
    if (i > t->entries - 2) i = t->entries - 2;
    float w = f - (float)i;
    const float *e = t->rgba + 4 * (size_t)i;
    rgb[0] = e[0] + w * (e[4] - e[0]);
    rgb[1] = e[1] + w * (e[5] - e[1]);
    rgb[2] = e[2] + w * (e[6] - e[2]);
    return e[3] + w * (e[7] - e[3]);
}

/* 1 - (1 - alpha)^n = alpha * W(alpha, n) (eq. 7).  For the short segments
 * of adaptive SRC (n <= 16) W is summed by Horner's rule in double, which
 * keeps W -> n as alpha -> 0 and gives W = 1 at alpha = 1 and exactly
 * alpha at n = 1 (so SRC with M = 1 is TRC bit for bit); longer segments
 * use the stable closed form. */
static inline double sc_segment_alpha(float alpha, uint32_t n)
{
    if (n <= 16) {
        double q = 1.0 - (double)alpha, w = 1.0;
        for (uint32_t i = 1; i < n; i++) w = 1.0 + q * w;
        return (double)alpha * w;
    }
    return segcast_segment_opacity((double)alpha, (double)n);
}

/* Eq. 2 and eq. 9: C' += (1 - A') SA rgb, A' += (1 - A') SA.  Returns 1 once
 * the ray has stopped (A' >= early_stop).  Back to front, the contribution
 * (SA rgb, SA) goes to the eq. 3 / eq. 10 accumulator instead, and the ray
 * never stops early. */
static inline int sc_over(sc_ray *ray, const sc_compose_params *p, const float rgb[3],
                          double sa, sc_counters *k)
{
    const double early_stop = p->early_stop;
    if (p->back_to_front) {
        sc_btf_push(&ray->btf, sa * (double)rgb[0], sa * (double)rgb[1],
                    sa * (double)rgb[2], sa);
        k->composites++;
        return 0;
    }
    double w = (1.0 - ray->a) * sa;
    ray->c[0] += w * (double)rgb[0];
    ray->c[1] += w * (double)rgb[1];
    ray->c[2] += w * (double)rgb[2];
    ray->a += w;
    k->composites++;
    if (ray->a >= early_stop) {
        ray->done = 1;
        k->terminated_rays++;
    }
    return ray->done;
}

/* Value v standing for n samples (a TRC sample: n = 1), taken at lattice
 * point `at`: classified, shaded where it is visible and the ray is lit,
 * and composited with SA = alpha W(alpha, n) (exactly alpha at n = 1); with
 * another blend mode, counted n times by the reduction instead. */
static inline int sc_segment_push(sc_ray *ray, const sc_compose_params *p, float v,
                                  uint32_t n, int64_t at, sc_counters *k)
{
    if (p->blend != SEGCAST_BLEND_COMPOSITE) {
        sc_reduce_push(&ray->reduce, (int)p->blend, v, n);
        k->composites++;
        return 0;
    }
    float rgb[3];
    float alpha = sc_classify(p->table, v, rgb);
    k->tf_lookups++;
    if (ray->lit && alpha > 0.0f) alpha = sc_lit_sample(ray->lit, at, rgb, alpha, k);
    return sc_over(ray, p, rgb, sc_segment_alpha(alpha, n), k);
}

/* TRC: classify and composite one sample (at ray->at). */
static inline int sc_trc_push(sc_ray *ray, const sc_compose_params *p, float v,
                              sc_counters *k)
{
    return sc_segment_push(ray, p, v, 1, ray->at, k);
}

/* Fixed SRC: one sample v (at ray->at) stands for a segment of len samples. */
static inline int sc_fixed_push(sc_ray *ray, const sc_compose_params *p, float v,
                                uint32_t len, sc_counters *k)
{
    return sc_segment_push(ray, p, v, len, ray->at, k);
}

/* Adaptive SRC: composite the open segment with its representative. */
static inline int sc_src_close(sc_ray *ray, const sc_compose_params *p,
                               sc_counters *k)
{
    float rep;
    switch (p->representative) {
    case SEGCAST_REP_FIRST: rep = ray->first; break;
    case SEGCAST_REP_MEAN: rep = (float)(ray->sum / (double)ray->len); break;
    default: rep = ray->last; break;
    }
    uint32_t n = ray->len;
    ray->len = 0;
    /* The segment is shaded with its representative's normal; a mean has
     * no position of its own and takes the last sample's (segcast.h). */
    int64_t at = p->representative == SEGCAST_REP_FIRST ? ray->at_first : ray->at_last;
    return sc_segment_push(ray, p, rep, n, at, k);
}

/* Adaptive SRC: feed the next sample v (with gradient magnitude g, used only
 * with the G criterion).  A segment opened at V takes v while |v - V| <= S
 * (and |g - g_V| <= G) and its length stays <= M; a full segment (length M)
 * is composited at once so that termination is seen without a further
 * sample.  Returns 1 once the ray has stopped. */
static inline int sc_src_push(sc_ray *ray, const sc_compose_params *p, float v,
                              float g, sc_counters *k)
{
    if (ray->len > 0) {
        int similar = fabsf(v - ray->first) <= p->similarity &&
            (!p->use_gradient ||
             fabsf(g - ray->first_gradient) <= p->gradient_similarity);
        if (similar) {
            ray->len++;
            ray->last = v;
            ray->at_last = ray->at;
            ray->sum += (double)v;
            if (ray->len >= p->max_length) return sc_src_close(ray, p, k);
            return 0;
        }
        if (sc_src_close(ray, p, k)) return 1;
    }
    ray->len = 1;
    ray->first = ray->last = v;
    ray->at_first = ray->at_last = ray->at;
    ray->first_gradient = g;
    ray->sum = (double)v;
    if (p->max_length <= 1) return sc_src_close(ray, p, k);
    return 0;
}

/* End of the ray: composite a still open segment; then back to front the
 * accumulated composite, and for a reduction the classification of the
 * reduced value (with the TF's own opacity: the table of sc_table_exponent),
 * become the ray's C' and A'. */
static inline void sc_ray_finish(sc_ray *ray, const sc_compose_params *p,
                                 sc_counters *k)
{
    if (!ray->done && ray->len > 0) sc_src_close(ray, p, k);
    if (p->blend != SEGCAST_BLEND_COMPOSITE) {
        float v, rgb[3];
        if (!sc_reduce_result(&ray->reduce, (int)p->blend, &v)) return;
        float alpha = sc_classify(p->table, v, rgb);
        k->tf_lookups++;
        for (int c = 0; c < 3; c++) ray->c[c] = (double)rgb[c] * (double)alpha;
        ray->a = (double)alpha;
    } else if (p->back_to_front) {
        double out[4];
        sc_btf_result(&ray->btf, out);
        for (int c = 0; c < 3; c++) ray->c[c] = out[c];
        ray->a = out[3];
    }
}

/* Premultiplied RGBA over the background. */
static inline void sc_ray_output(const sc_ray *ray, const sc_compose_params *p,
                                 float out[4])
{
    double t = 1.0 - ray->a;
    const float *bg = p->background;
    out[0] = (float)(ray->c[0] + t * (double)bg[0]);
    out[1] = (float)(ray->c[1] + t * (double)bg[1]);
    out[2] = (float)(ray->c[2] + t * (double)bg[2]);
    out[3] = (float)(ray->a + t * (double)bg[3]);
}

#endif /* SEGCAST_COMPOSE_H */
