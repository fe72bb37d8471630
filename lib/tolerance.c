/*
 * tolerance.c -- the planner of the tolerance mode (segcast.h, "Tolerance
 * mode"): from the tolerance, the transfer function and lib/accel.c's
 * min/max brick grid to the lattice step, the early termination and, per
 * brick, what the march (kernel/march_tolerance.h) does there: skip it,
 * composite its passage as one segment (eq. 7), or sample it at a step
 * that its bound on the classified colour's rate of change allows.
 *
 * The split of the tolerance e: a twentieth to early termination (rays
 * stop once their transmittance T cannot move a channel by more than
 * e / 20: T <= e / (20 max(brightest colour, background)), guaranteed
 * against the same march without termination); the rest, 19 e / 20, to
 * the segments: a brick segment is taken only where T n d <= 19 e / 20 (n
 * lattice points whose samples are all within d of its colour: a bound
 * against the same lattice), other segments are as long as the estimate
 * T d^2 / kappa (SC_TOL_CALIBRATION) stays within 19 e / 20.
 */
#include "internal.h"

#include <math.h>
#include <string.h>

/* The camera-fixed lattice of the mode, in voxels: the reference's step
 * (docs/scenes.md), so that the lattice itself adds no error where
 * segments of one point are needed (sharp edges, narrow TF peaks: at 1/8
 * the error of Shepp-Logan's edges stalled at 0.024), while coarse
 * segments cost one sample each whatever their length. */
#define SC_TOL_STEP 0.0625
/* The shares of the tolerance.  Termination gets a small one: a ray cut
 * at transmittance T errs by up to T b in every pixel it crosses, which
 * costs PSNR everywhere, while the segments' step already grows as T
 * falls (on ch2-anterior a quarter gave 50.3 dB at e = 1/32, a twentieth
 * 60.0 dB, for the same samples). */
#define SC_TOL_TERMINATION_SHARE 0.05
#define SC_TOL_SEGMENT_SHARE 0.95
/* kappa of the segments' error estimate T d^2 / kappa (segcast.h,
 * "Tolerance mode"), d the bound on how far a segment's samples are from
 * its middle one in per-sample colour at SC_TOL_STEP: measured on
 * ch2-anterior (256 x 256, tolerances 1/16 .. 1/1024) as the value that
 * keeps the largest channel error near the tolerance (0.0133 at a lattice
 * of 1/8 voxel; d scales with the lattice step, kappa with its square). */
#define SC_TOL_CALIBRATION 0.0033f
/* The TF's entries are scanned in blocks of this many for the bricks
 * whose value range covers many entries. */
#define SC_TOL_BLOCK 64u

/* Maximum and minimum that ignore a NaN second argument, inlined (libm's
 * fmaxf is a call). */
static inline float sc_tol_max(float a, float b) { return b > a ? b : a; }
static inline float sc_tol_min(float a, float b) { return b < a ? b : a; }

/* The per-volume part: the largest neighbour difference per brick,
 * cached in the context like accel.c's table. */
struct sc_tol_cache {
    uint64_t volume_id;
    size_t count;
    float *slope;      /* per brick: max |v(x + e_a) - v(x)| in the brick */
};

void sc_tolerance_cache_free(struct sc_tol_cache *cache)
{
    if (!cache) return;
    sc_free(cache->slope);
    sc_free(cache);
}

void sc_tolerance_plan_free(sc_tol_plan *plan)
{
    if (!plan) return;
    sc_free(plan->bricks);
    plan->bricks = NULL;
    sc_free(plan->log_rgba);
    plan->log_rgba = NULL;
    for (uint32_t c = 1; c < plan->params.class_count; c++) sc_table_free(&plan->tables[c]);
    plan->params.class_count = 0;
}

/* The length classes' tables (sc_tol_params.class_len): small TFs only,
 * whose tables fit in cache together; others power every segment. */
#define SC_TOL_CLASS_ENTRIES 4096u
static segcast_status classes_build(segcast_context *ctx, const sc_render_job *job,
                                    sc_tol_plan *plan)
{
    sc_tol_params *p = &plan->params;
    p->class_count = 0;
    if (job->table.entries > SC_TOL_CLASS_ENTRIES) return SEGCAST_OK;
    plan->tables[0] = job->table;
    p->class_len[0] = 1;
    p->class_count = 1;
    double len = 1.0;
    while (p->class_count < SC_TOL_CLASSES) {
        len *= 1.41421356237;
        uint32_t n = (uint32_t)floor(len + 0.5);
        if (n <= p->class_len[p->class_count - 1]) continue;
        segcast_status st = sc_table_build(ctx, job->tf, job->table.dt_over_unit * n,
                                           &plan->tables[p->class_count]);
        if (st != SEGCAST_OK) return st;
        p->class_len[p->class_count++] = n;
    }
    return SEGCAST_OK;
}

/* The largest colour channel the TF gives a visible value, or the
 * background's: what the rest of a ray can add to, or hide of, a channel
 * per unit of transmittance. */
static double brightest(const segcast_tf *tf, const segcast_settings *s)
{
    double b = 0.0;
    for (size_t e = 0; e < tf->entries; e++)
        if (tf->rgba[4 * e + 3] > 0.0f)
            for (int c = 0; c < 3; c++) b = fmax(b, (double)tf->rgba[4 * e + c]);
    for (int c = 0; c < 3; c++) b = fmax(b, (double)s->background[c]);
    return b > 0.0 ? b : 1.0;
}

void sc_tolerance_settings(const segcast_tf *tf, segcast_settings *s)
{
    if (s->tolerance == 0.0) {
        /* Exact TRC at the given step. */
        s->method = SEGCAST_TRC;
        s->early_stop = 1.0;
        return;
    }
    if (!(s->tolerance > 0.0)) return;
    s->method = SEGCAST_TRC; /* what the stats and the tile loop see */
    s->step = SC_TOL_STEP;
    double t = SC_TOL_TERMINATION_SHARE * s->tolerance / brightest(tf, s);
    /* A huge tolerance stops every ray at its first visible sample, which
     * is still an image. */
    s->early_stop = t < 1.0 ? 1.0 - t : 0x1p-20;
}

/* --- Neighbour differences per brick (once per volume) -------------------- */

#define SC_TOL_DIFFS(T)                                                          \
    do {                                                                         \
        const T *d_ = (const T *)v->data;                                        \
        for (size_t k_ = lo[2]; k_ <= hi[2]; k_++)                               \
            for (size_t j_ = lo[1]; j_ <= hi[1]; j_++)                           \
                for (size_t i_ = lo[0]; i_ <= hi[0]; i_++) {                     \
                    size_t at_ = i_ + nx * (j_ + ny * k_);                       \
                    float x_ = (float)d_[at_];                                   \
                    if (i_ < hi[0]) m = sc_tol_max(m, fabsf((float)d_[at_ + 1] - x_)); \
                    if (j_ < hi[1]) m = sc_tol_max(m, fabsf((float)d_[at_ + nx] - x_)); \
                    if (k_ < hi[2])                                              \
                        m = sc_tol_max(m, fabsf((float)d_[at_ + nx * ny] - x_));      \
                }                                                                \
    } while (0)

/* The largest difference of two voxels one apart along an axis inside the
 * brick's voxels [lo, hi]: along each axis the trilinear field's slope in a
 * cell is a convex combination of such differences, so this bounds how
 * fast a sample can change per index unit inside the brick.  fmaxf ignores
 * NaN; an infinite voxel gives infinity (the brick is then sampled at the
 * lattice step). */
static float brick_slope(const segcast_volume *v, const size_t lo[3], const size_t hi[3])
{
    const size_t nx = v->dims[0], ny = v->dims[1];
    float m = 0.0f;
    switch (v->type) {
    case SEGCAST_UINT8: SC_TOL_DIFFS(uint8_t); break;
    case SEGCAST_UINT16: SC_TOL_DIFFS(uint16_t); break;
    case SEGCAST_INT16: SC_TOL_DIFFS(int16_t); break;
    case SEGCAST_FLOAT32: SC_TOL_DIFFS(float); break;
    }
    return m;
}

static segcast_status slopes_get(segcast_context *ctx, const sc_render_job *job,
                                 const sc_accel_ranges *g, const float **out)
{
    const segcast_volume *v = job->volume;
    struct sc_tol_cache *c = ctx->tol_cache;
    if (c && c->volume_id == v->id && c->count == g->count) {
        *out = c->slope;
        return SEGCAST_OK;
    }
    float *slope = sc_malloc_array(g->count, sizeof *slope);
    struct sc_tol_cache *fresh = slope ? sc_calloc(1, sizeof *fresh) : NULL;
    if (!fresh) {
        sc_free(slope);
        return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY, "segcast_render: tolerance plan "
                       "of %zu bricks: out of memory", g->count);
    }
    /* The bricks of accel.c's grid_build: B cells, B + 1 voxels a side. */
    size_t b[3], lo[3], hi[3], i = 0;
    for (b[2] = 0; b[2] < g->bricks[2]; b[2]++)
        for (b[1] = 0; b[1] < g->bricks[1]; b[1]++)
            for (b[0] = 0; b[0] < g->bricks[0]; b[0]++) {
                for (int a = 0; a < 3; a++) {
                    lo[a] = b[a] << g->log2_size;
                    hi[a] = lo[a] + ((size_t)1 << g->log2_size);
                    if (hi[a] > v->dims[a] - 1) hi[a] = v->dims[a] - 1;
                }
                slope[i++] = brick_slope(v, lo, hi);
            }
    fresh->volume_id = v->id;
    fresh->count = g->count;
    fresh->slope = slope;
    sc_tolerance_cache_free(ctx->tol_cache);
    ctx->tol_cache = fresh;
    *out = slope;
    return SEGCAST_OK;
}

/* --- The transfer function over a value range ----------------------------- */

/* What the plan needs of the table entries lo..hi: the extremes of opacity
 * and colour, and the largest change of premultiplied colour (plus the
 * opacity times the brightest colour, for what the opacity hides behind)
 * from one entry to the next. */
typedef struct tf_extent {
    float a_min, a_max, rgb_min[3], rgb_max[3], step_max;
} tf_extent;

static void extent_empty(tf_extent *x)
{
    x->a_min = INFINITY;
    x->a_max = -INFINITY;
    for (int c = 0; c < 3; c++) {
        x->rgb_min[c] = INFINITY;
        x->rgb_max[c] = -INFINITY;
    }
    x->step_max = 0.0f;
}

static void extent_merge(tf_extent *x, const tf_extent *y)
{
    x->a_min = sc_tol_min(x->a_min, y->a_min);
    x->a_max = sc_tol_max(x->a_max, y->a_max);
    for (int c = 0; c < 3; c++) {
        x->rgb_min[c] = sc_tol_min(x->rgb_min[c], y->rgb_min[c]);
        x->rgb_max[c] = sc_tol_max(x->rgb_max[c], y->rgb_max[c]);
    }
    x->step_max = sc_tol_max(x->step_max, y->step_max);
}

/* Entry e, and the step from e to e + 1 when e + 1 <= hi. */
static void extent_entry(const sc_table *t, float bright, uint32_t e, uint32_t hi,
                         tf_extent *x)
{
    const float *p = t->rgba + 4 * (size_t)e;
    tf_extent one;
    one.a_min = one.a_max = p[3];
    for (int c = 0; c < 3; c++) one.rgb_min[c] = one.rgb_max[c] = p[c];
    one.step_max = 0.0f;
    if (e < hi) {
        const float *q = p + 4;
        float da = fabsf(q[3] - p[3]), a = sc_tol_max(p[3], q[3]);
        for (int c = 0; c < 3; c++) {
            /* d(alpha rgb) <= |d alpha| rgb + alpha |d rgb|. */
            float d = da * sc_tol_max(p[c], q[c]) + a * fabsf(q[c] - p[c]);
            one.step_max = sc_tol_max(one.step_max, d + da * bright);
        }
    }
    extent_merge(x, &one);
}

/* The blocks' extents (steps inside each block only), so that a brick of
 * a wide value range costs a block per SC_TOL_BLOCK entries. */
static tf_extent *blocks_build(const sc_table *t, float bright)
{
    uint32_t n = (t->entries + SC_TOL_BLOCK - 1) / SC_TOL_BLOCK;
    tf_extent *blocks = sc_malloc_array(n, sizeof *blocks);
    if (!blocks) return NULL;
    for (uint32_t k = 0; k < n; k++) {
        uint32_t lo = k * SC_TOL_BLOCK, hi = lo + SC_TOL_BLOCK - 1;
        if (hi > t->entries - 1) hi = t->entries - 1;
        extent_empty(&blocks[k]);
        for (uint32_t e = lo; e <= hi; e++) extent_entry(t, bright, e, hi, &blocks[k]);
    }
    return blocks;
}

/* The extent of entries lo..hi. */
static void extent_of(const sc_table *t, const tf_extent *blocks, float bright, uint32_t lo,
                      uint32_t hi, tf_extent *x)
{
    extent_empty(x);
    uint32_t e = lo;
    while (e <= hi) {
        if (e % SC_TOL_BLOCK == 0 && e + SC_TOL_BLOCK - 1 <= hi) {
            extent_merge(x, &blocks[e / SC_TOL_BLOCK]);
            e += SC_TOL_BLOCK;
            /* The step from the block's last entry into the next. */
            if (e <= hi) extent_entry(t, bright, e - 1, hi, x);
        } else {
            extent_entry(t, bright, e, hi, x);
            e++;
        }
    }
}


/* log2(1 - alpha), in double, at least -126 (a float's normal range:
 * 2^-126 of transmittance is none). */
static float log2_transmittance(float alpha)
{
    double t = 1.0 - (double)alpha;
    return t > 0x1p-126 ? (float)log2(t) : -126.0f;
}

/* The SIMD lanes' table (sc_tol_plan.log_rgba). */
static segcast_status log_table_build(segcast_context *ctx, const sc_table *t, sc_tol_plan *plan)
{
    float *lt = sc_malloc_array(t->entries, 4 * sizeof *lt);
    if (!lt)
        return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY, "segcast_render: tolerance plan: "
                       "table of %u entries: out of memory", (unsigned)t->entries);
    for (size_t e = 0; e < t->entries; e++) {
        for (int c = 0; c < 3; c++) lt[4 * e + c] = t->rgba[4 * e + c];
        lt[4 * e + 3] = log2_transmittance(t->rgba[4 * e + 3]);
    }
    plan->log_rgba = lt;
    return SEGCAST_OK;
}

/* One brick's plan from its value range [mn, mx] and neighbour slope. */
static void plan_brick(const sc_table *t, const tf_extent *blocks, float bright, float mn,
                       float mx, float slope, sc_tol_brick *out)
{
    memset(out, 0, sizeof *out);
    out->log2_t = 1.0f; /* empty */
    if (mn > mx) return; /* NaN voxels only: every sample is transparent */
    /* Widened as accel.c's empty_build: a trilinear sample may pass the
     * voxels' bounds by an ulp or two. */
    float mag = sc_tol_max(fabsf(mn), fabsf(mx));
    float pad = mn < mx ? mag * 0x1p-20f + 0x1p-126f : 0.0f;
    float f_lo = sc_table_position(t, mn - pad, 0.0f);
    float f_hi = sc_table_position(t, mx + pad, t->last);
    uint32_t e_lo = (uint32_t)floorf(f_lo), e_hi = (uint32_t)ceilf(f_hi);
    if (e_lo > t->entries - 2) e_lo = t->entries - 2;
    if (e_hi > t->entries - 1) e_hi = t->entries - 1;
    if (e_hi < e_lo) e_hi = e_lo;
    tf_extent x;
    extent_of(t, blocks, bright, e_lo, e_hi, &x);
    if (!(x.a_max > 0.0f)) return;
    out->alpha = sc_classify(t, 0.5f * mn + 0.5f * mx, out->rgb);
    out->log2_t = log2_transmittance(out->alpha);
    float var = 0.0f;
    for (int c = 0; c < 3; c++)
        var = sc_tol_max(var, x.a_max * x.rgb_max[c] - x.a_min * x.rgb_min[c]);
    out->variation = var + (x.a_max - x.a_min) * bright;
    /* Per value unit: the step between entries times entries per value;
     * a brick of one value cannot change. */
    float rate = mn < mx ? x.step_max * t->scale : 0.0f;
    out->rate = rate > 0.0f && slope > 0.0f ? rate * slope : 0.0f;
    if (out->rate != out->rate) out->rate = INFINITY;
    out->inv_rate = out->rate > 0.0f ? 1.0f / out->rate : INFINITY;
}

/* For the SIMD lanes: each empty brick's log2_t becomes r >= 1, its
 * chessboard distance to the nearest sampled brick (at most 255), so that
 * a lane entering it crosses the cube of the bricks closer than r, all
 * empty, in one passage (loop_tolerance.h). */
static segcast_status empty_reach(segcast_context *ctx, const sc_accel_ranges *g,
                                  sc_tol_brick *bricks)
{
    uint8_t *d = sc_malloc_array(g->count, 1);
    if (!d)
        return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY, "segcast_render: tolerance plan "
                       "of %zu bricks: out of memory", g->count);
    for (size_t b = 0; b < g->count; b++) d[b] = bricks[b].log2_t > 0.0f ? 255 : 0;
    sc_chessboard_pass(g->bricks, d, +1);
    sc_chessboard_pass(g->bricks, d, -1);
    for (size_t b = 0; b < g->count; b++)
        if (bricks[b].log2_t > 0.0f) bricks[b].log2_t = (float)d[b];
    sc_free(d);
    return SEGCAST_OK;
}

segcast_status sc_tolerance_plan(segcast_context *ctx, sc_render_job *job, int simd,
                                 sc_tol_plan *plan, double *setup_ms)
{
    double t0 = sc_now_ms();
    memset(plan, 0, sizeof *plan);
    const segcast_settings *s = job->settings;
    sc_tol_params *p = &plan->params;
    p->calibration = SC_TOL_CALIBRATION;
    p->share = (float)(SC_TOL_SEGMENT_SHARE * s->tolerance);
    p->termination = (float)(1.0 - s->early_stop);
    p->brightest = (float)brightest(job->tf, s);


    if (!job->range_grid) return SEGCAST_OK; /* a flat volume: no ray has samples */
    sc_accel_ranges g;
    sc_accel_range_grid(job, &g);
    const float *slope = NULL;
    segcast_status st = slopes_get(ctx, job, &g, &slope);
    if (st != SEGCAST_OK) return st;
    const sc_table *t = &job->table;
    tf_extent *blocks = blocks_build(t, p->brightest);
    sc_tol_brick *bricks = blocks ? sc_malloc_array(g.count, sizeof *bricks) : NULL;
    if (!bricks) {
        sc_free(blocks);
        return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY, "segcast_render: tolerance plan "
                       "of %zu bricks: out of memory", g.count);
    }
    for (size_t b = 0; b < g.count; b++)
        plan_brick(t, blocks, p->brightest, g.range[2 * b], g.range[2 * b + 1], slope[b],
                   &bricks[b]);
    sc_free(blocks);
    plan->bricks = bricks;
    if (simd) {
        st = empty_reach(ctx, &g, bricks);
        if (st != SEGCAST_OK) return st;
    }
    plan->count = g.count;
    st = classes_build(ctx, job, plan);
    if (st == SEGCAST_OK && simd) st = log_table_build(ctx, t, plan);
    if (st != SEGCAST_OK) return st;
    for (int a = 0; a < 3; a++) p->bricks[a] = (uint32_t)g.bricks[a];
    p->brick_log2 = g.log2_size;
    if (setup_ms) *setup_ms += sc_now_ms() - t0;
    return SEGCAST_OK;
}
