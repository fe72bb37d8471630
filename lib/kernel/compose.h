/*
 * kernel/compose.h -- the composer: classification, eq. 2 (TRC) and
 * eq. 7-9 (SRC), one sample at a time, front to back.
 *
 * segcast_composite (samples given), the scalar renderer and the OpenCL
 * kernels (samples taken from the volume) feed samples through these
 * functions, so all give the same bits on the same sample values (OpenCL
 * in double; in float the same operations in float).  The SIMD paths are
 * tested against this code.
 */
#ifndef SC_KERNEL_COMPOSE_H
#define SC_KERNEL_COMPOSE_H

#include "kernel/blend.h"
#include "kernel/classify.h"
#include "kernel/job.h"
#include "kernel/segment_weight.h"

/* Work counters of one ray, tile or call, summed in a fixed order so that
 * statistics are deterministic. */
typedef struct sc_counters {
    uint64_t rays, samples, gradient_samples, skipped_samples;
    uint64_t tf_lookups, composites, terminated_rays;
    /* The tolerance mode (kernel/march_tolerance.h): its segments, and the
     * largest error estimate of a ray (a maximum, not a sum). */
    uint64_t brick_segments, coarse_segments;
    float estimated_error;
} sc_counters;

/* What composition needs of the settings (lib/settings.c
 * sc_compose_params_init, or from a job: sc_compose_params_from_kjob). */
typedef struct sc_compose_params {
    int32_t method;            /* SC_METHOD_* = segcast_method */
    float similarity;          /* S */
    uint32_t max_length;       /* M */
    int32_t use_gradient;      /* G >= 0 given */
    float gradient_similarity; /* G */
    uint32_t fixed_length;     /* n */
    int32_t representative;    /* SC_REP_* = segcast_representative */
    sc_real early_stop;
    float background[4];
    const sc_table *table;
    int32_t blend;             /* SC_BLEND_*: COMPOSITE, or a reduction */
    int32_t back_to_front;     /* eq. 3 / eq. 10, no early termination */
} sc_compose_params;

/* One ray being composited front to back. */
typedef struct sc_ray {
    sc_real c[3];       /* accumulated premultiplied colour C' */
    sc_real a;          /* accumulated opacity A' */
    int done;           /* stopped by early ray termination */
    /* The open adaptive segment (len == 0: none). */
    uint32_t len;
    float first;        /* V, the value that opened it */
    float first_gradient;
    float last;
    sc_real sum;        /* of its values, for the mean representative */
    /* Shading (segcast.h, "Shading"): the includer's lit-ray state (NULL:
     * nothing is shaded), the lattice point of the sample being pushed
     * (set by the marcher), and the open segment's first and last points,
     * whose normal the segment takes. */
    const struct sc_lit_ray *lit;
    int64_t at, at_first, at_last;
    sc_reduce reduce;   /* blend modes other than COMPOSITE */
    sc_btf btf;         /* back to front */
} sc_ray;

SC_KINLINE void sc_ray_start(sc_ray *ray)
{
    ray->c[0] = ray->c[1] = ray->c[2] = 0.0;
    ray->a = 0.0;
    ray->done = 0;
    ray->len = 0;
    ray->first = ray->first_gradient = ray->last = 0.0f;
    ray->sum = 0.0;
    ray->lit = 0;
    ray->at = ray->at_first = ray->at_last = 0;
    sc_reduce_start(&ray->reduce);
    sc_btf_start(&ray->btf);
}

/* 1 - (1 - alpha)^n = alpha * W(alpha, n) (eq. 7).  For the short segments
 * of adaptive SRC (n <= 16) W is summed by Horner's rule, which keeps
 * W -> n as alpha -> 0 and gives W = 1 at alpha = 1 and exactly alpha at
 * n = 1 (so SRC with M = 1 is TRC bit for bit); longer segments use the
 * stable closed form. */
SC_KINLINE sc_real sc_segment_alpha(float alpha, uint32_t n)
{
    if (n <= 16) {
        sc_real q = 1.0 - (sc_real)alpha, w = 1.0;
        for (uint32_t i = 1; i < n; i++) w = 1.0 + q * w;
        return (sc_real)alpha * w;
    }
    return sc_segment_opacity((sc_real)alpha, (sc_real)n);
}

/* Eq. 2 and eq. 9: C' += (1 - A') SA rgb, A' += (1 - A') SA.  Returns 1 once
 * the ray has stopped (A' >= early_stop).  Back to front, the contribution
 * (SA rgb, SA) goes to the eq. 3 / eq. 10 accumulator instead, and the ray
 * never stops early. */
SC_KINLINE int sc_over(sc_ray *ray, const sc_compose_params *p, const float rgb[3],
                      sc_real sa, sc_counters *k)
{
    const sc_real early_stop = p->early_stop;
    if (p->back_to_front) {
        sc_btf_push(&ray->btf, sa * (sc_real)rgb[0], sa * (sc_real)rgb[1],
                    sa * (sc_real)rgb[2], sa);
        k->composites++;
        return 0;
    }
    sc_real w = (1.0 - ray->a) * sa;
    ray->c[0] += w * (sc_real)rgb[0];
    ray->c[1] += w * (sc_real)rgb[1];
    ray->c[2] += w * (sc_real)rgb[2];
    ray->a += w;
    k->composites++;
    if (ray->a >= early_stop) {
        ray->done = 1;
        k->terminated_rays++;
    }
    return ray->done;
}

/* Value v standing for n samples (a TRC sample: n = 1), taken at lattice
 * point `at`: classified, shaded where it is visible and the ray is lit
 * (the includer's SC_LIT_SAMPLE hook, kernel/shade.h), and composited with
 * SA = alpha W(alpha, n) (exactly alpha at n = 1); with another blend mode,
 * counted n times by the reduction instead. */
SC_KINLINE int sc_segment_push(sc_ray *ray, const sc_compose_params *p, float v, uint32_t n,
                              int64_t at, sc_counters *k)
{
    if (p->blend != SC_BLEND_COMPOSITE) {
        sc_reduce_push(&ray->reduce, p->blend, v, n);
        k->composites++;
        return 0;
    }
    float rgb[3];
    float alpha = sc_classify(p->table, v, rgb);
    k->tf_lookups++;
#ifdef SC_LIT_SAMPLE
    if (ray->lit && alpha > 0.0f) alpha = SC_LIT_SAMPLE(ray->lit, at, rgb, alpha, k);
#else
    (void)at;
#endif
    return sc_over(ray, p, rgb, sc_segment_alpha(alpha, n), k);
}

/* TRC: classify and composite one sample (at ray->at). */
SC_KINLINE int sc_trc_push(sc_ray *ray, const sc_compose_params *p, float v, sc_counters *k)
{
    return sc_segment_push(ray, p, v, 1, ray->at, k);
}

/* Fixed SRC: one sample v (at ray->at) stands for a segment of len samples. */
SC_KINLINE int sc_fixed_push(sc_ray *ray, const sc_compose_params *p, float v, uint32_t len,
                            sc_counters *k)
{
    return sc_segment_push(ray, p, v, len, ray->at, k);
}

/* Adaptive SRC: composite the open segment with its representative. */
SC_KINLINE int sc_src_close(sc_ray *ray, const sc_compose_params *p, sc_counters *k)
{
    float rep;
    if (p->representative == SC_REP_FIRST) rep = ray->first;
    else if (p->representative == SC_REP_MEAN) rep = (float)(ray->sum / (sc_real)ray->len);
    else rep = ray->last;
    uint32_t n = ray->len;
    ray->len = 0;
    /* The segment is shaded with its representative's normal; a mean has
     * no position of its own and takes the last sample's (segcast.h). */
    int64_t at = p->representative == SC_REP_FIRST ? ray->at_first : ray->at_last;
    return sc_segment_push(ray, p, rep, n, at, k);
}

/* Adaptive SRC: feed the next sample v (with gradient magnitude g, used only
 * with the G criterion).  A segment opened at V takes v while |v - V| <= S
 * (and |g - g_V| <= G) and its length stays <= M; a full segment (length M)
 * is composited at once so that termination is seen without a further
 * sample.  Returns 1 once the ray has stopped. */
SC_KINLINE int sc_src_push(sc_ray *ray, const sc_compose_params *p, float v, float g,
                          sc_counters *k)
{
    if (ray->len > 0) {
        int similar = sc_fabsf(v - ray->first) <= p->similarity &&
            (!p->use_gradient ||
             sc_fabsf(g - ray->first_gradient) <= p->gradient_similarity);
        if (similar) {
            ray->len++;
            ray->last = v;
            ray->at_last = ray->at;
            ray->sum += (sc_real)v;
            if (ray->len >= p->max_length) return sc_src_close(ray, p, k);
            return 0;
        }
        if (sc_src_close(ray, p, k)) return 1;
    }
    ray->len = 1;
    ray->first = ray->last = v;
    ray->at_first = ray->at_last = ray->at;
    ray->first_gradient = g;
    ray->sum = (sc_real)v;
    if (p->max_length <= 1) return sc_src_close(ray, p, k);
    return 0;
}

/* End of the ray: composite a still open segment; then back to front the
 * accumulated composite, and for a reduction the classification of the
 * reduced value (with the TF's own opacity: the table of the host's
 * sc_table_exponent), become the ray's C' and A'. */
SC_KINLINE void sc_ray_finish(sc_ray *ray, const sc_compose_params *p, sc_counters *k)
{
    if (!ray->done && ray->len > 0) sc_src_close(ray, p, k);
    if (p->blend != SC_BLEND_COMPOSITE) {
        float v, rgb[3];
        if (!sc_reduce_result(&ray->reduce, p->blend, &v)) return;
        float alpha = sc_classify(p->table, v, rgb);
        k->tf_lookups++;
        for (int c = 0; c < 3; c++) ray->c[c] = (sc_real)rgb[c] * (sc_real)alpha;
        ray->a = (sc_real)alpha;
    } else if (p->back_to_front) {
        sc_real out[4];
        sc_btf_result(&ray->btf, out);
        for (int c = 0; c < 3; c++) ray->c[c] = out[c];
        ray->a = out[3];
    }
}

/* Premultiplied RGBA over the background. */
SC_KINLINE void sc_ray_output(const sc_ray *ray, const sc_compose_params *p, float out[4])
{
    sc_real t = 1.0 - ray->a;
    const float *bg = p->background;
    out[0] = (float)(ray->c[0] + t * (sc_real)bg[0]);
    out[1] = (float)(ray->c[1] + t * (sc_real)bg[1]);
    out[2] = (float)(ray->c[2] + t * (sc_real)bg[2]);
    out[3] = (float)(ray->a + t * (sc_real)bg[3]);
}

#endif /* SC_KERNEL_COMPOSE_H */
