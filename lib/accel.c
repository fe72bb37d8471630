/*
 * accel.c -- empty-space skipping: a min/max brick grid of the volume
 * (built once per volume), and per volume, TF and step the bricks whose
 * values the table maps to zero opacity (cached in the context), walked
 * along a ray.  Both are timed into stats.setup_ms, not the frame.
 *
 * Bricks are made of cells, not voxels: a sample at index coordinate x lies
 * in cell floor(x) (clamped to n - 2, exactly as sample.c's axis_cell) and
 * reads the 8 voxels at the cell's corners.  So a brick of B cells per side
 * covers B + 1 voxels per side, sharing its face voxels with its
 * neighbours, and its min/max bound every trilinear sample in it.
 *
 * Exactness.  The walk computes lattice positions with the very expression
 * the samplers use, pos = origin + (k dt) dir in double, and assigns a
 * point to a brick with the very clamp and floor of the sampler.  Each of
 * those steps is a monotone function of k on each axis (rounding is
 * monotone), so the lattice points of one brick are one contiguous range
 * of k (and so are those of a box of bricks): the walk jumps by an
 * estimate of where the ray leaves a box, then checks the end of the range
 * on the actual points, never on the estimate.
 *
 * Speed.  Each brick also stores its Chebyshev distance (in bricks) to the
 * nearest brick of the other kind, so the walk crosses the whole box of
 * bricks closer than that in one step instead of brick by brick; and, per
 * axis direction, the run of bricks of its kind along that axis, so that a
 * ray close to the other kind but running along an axis (the views along
 * the volume's axes) crosses the whole run in one step where the cube
 * would take a brick or two.
 */
#include "internal.h"

#include <math.h>
#include <string.h>

/* Cells per brick side: 8 makes about 16 samples per brick at the default
 * step 0.5, small enough to follow the head's outline, large enough that
 * the walk costs little next to the samples it saves. */
#define SC_BRICK_LOG2 3
#define SC_BRICK ((size_t)1 << SC_BRICK_LOG2)

/* The per-volume part: built once, shared by every context. */
struct sc_accel {
    size_t bricks[3];   /* per axis: ceil((n - 1) / B) */
    size_t count;
    float *range;       /* 2 per brick: min, max of its non-NaN voxels;
                           +inf, -inf when it has none */
};

/* The per-render part, cached in the context: which bricks are empty for
 * one table (volume, TF and step).  job->accel points here. */
struct sc_accel_cache {
    uint64_t volume_id, tf_id;
    double dt_over_unit;
    size_t bricks[3];
    double last[3];     /* n - 1 per axis, as the sampler clamps */
    size_t empty_count;
    uint8_t *empty;     /* 1 per brick: every sample in it has alpha 0 */
    uint8_t *reach;     /* 1 per brick: its Chebyshev distance (in bricks,
                           at most 255) to the nearest brick of the other
                           kind, so every brick closer than that is of its
                           own kind and a walk may cross them at once */
    uint8_t *run;       /* 6 per brick, [6 b + 2 axis + (down the axis)]:
                           the bricks of its kind in a row from it along
                           that axis direction, itself included (at most
                           255) */
};

void sc_accel_free(struct sc_accel *accel)
{
    if (!accel) return;
    sc_free(accel->range);
    sc_free(accel);
}

void sc_accel_cache_free(struct sc_accel_cache *cache)
{
    if (!cache) return;
    sc_free(cache->empty);
    sc_free(cache->reach);
    sc_free(cache->run);
    sc_free(cache);
}

/* --- The grid (once per volume) ------------------------------------------ */

/* Min and max of the non-NaN voxels of the box [lo, hi] (inclusive) of one
 * voxel type; NaN fails both comparisons and so is ignored. */
#define SC_BOX_RANGE(T)                                                        \
    do {                                                                       \
        const T *d_ = (const T *)v->data;                                      \
        for (size_t k_ = lo[2]; k_ <= hi[2]; k_++)                             \
            for (size_t j_ = lo[1]; j_ <= hi[1]; j_++) {                       \
                const T *row_ = d_ + nx * (j_ + ny * k_);                      \
                for (size_t i_ = lo[0]; i_ <= hi[0]; i_++) {                   \
                    float x_ = (float)row_[i_];                                \
                    if (x_ < mn) mn = x_;                                      \
                    if (x_ > mx) mx = x_;                                      \
                }                                                              \
            }                                                                  \
    } while (0)

static void brick_range(const segcast_volume *v, const size_t lo[3],
                        const size_t hi[3], float out[2])
{
    const size_t nx = v->dims[0], ny = v->dims[1];
    float mn = INFINITY, mx = -INFINITY;
    switch (v->type) {
    case SEGCAST_UINT8: SC_BOX_RANGE(uint8_t); break;
    case SEGCAST_UINT16: SC_BOX_RANGE(uint16_t); break;
    case SEGCAST_INT16: SC_BOX_RANGE(int16_t); break;
    case SEGCAST_FLOAT32: SC_BOX_RANGE(float); break;
    }
    out[0] = mn;
    out[1] = mx;
}

static segcast_status grid_build(segcast_context *ctx, const segcast_volume *v,
                                 struct sc_accel **out)
{
    struct sc_accel *g = sc_calloc(1, sizeof *g);
    if (!g)
        return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY,
                       "segcast_render: empty-space grid: out of memory");
    g->count = 1;
    for (int a = 0; a < 3; a++) {
        g->bricks[a] = (v->dims[a] - 1 + SC_BRICK - 1) >> SC_BRICK_LOG2;
        g->count *= g->bricks[a]; /* <= 2^34 / B^3 bricks: no overflow */
    }
    g->range = sc_malloc_array(g->count, 2 * sizeof *g->range);
    if (!g->range) {
        size_t count = g->count;
        sc_free(g);
        return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY, "segcast_render: empty-space "
                       "grid of %zu bricks: out of memory", count);
    }
    /* x fastest: the B + 1 rows and planes of one row of bricks stay in
     * cache while the bricks of that row are scanned. */
    size_t b[3], lo[3], hi[3];
    float *r = g->range;
    for (b[2] = 0; b[2] < g->bricks[2]; b[2]++)
        for (b[1] = 0; b[1] < g->bricks[1]; b[1]++)
            for (b[0] = 0; b[0] < g->bricks[0]; b[0]++) {
                for (int a = 0; a < 3; a++) {
                    lo[a] = b[a] << SC_BRICK_LOG2;
                    hi[a] = lo[a] + SC_BRICK;
                    if (hi[a] > v->dims[a] - 1) hi[a] = v->dims[a] - 1;
                }
                brick_range(v, lo, hi, r);
                r += 2;
            }
    *out = g;
    return SEGCAST_OK;
}

/* --- Which bricks are empty (once per volume, TF and step) ----------------- */

/* Fills cache->empty from the grid and the table.  A brick is empty when
 * every table entry that a value in its [min, max] can read has alpha 0:
 * sc_classify at position f reads entries floor(f) and floor(f) + 1 with
 * weight f - floor(f), so the entries floor(f_min) .. ceil(f_max) decide
 * (an entry read with weight 0 adds 0 * finite = 0).  The bounds of a
 * brick of more than one value are widened by 2^-20 of their magnitude
 * first: a trilinear sample is three rounded lerps and may exceed the
 * voxels' max by an ulp or two. */
static segcast_status empty_build(segcast_context *ctx, const struct sc_accel *g,
                                  const sc_table *t, struct sc_accel_cache *cache)
{
    const uint32_t entries = t->entries;
    /* opaque_before[e]: the count of entries < e with alpha != 0. */
    uint32_t *opaque_before = sc_malloc_array((size_t)entries + 1, sizeof *opaque_before);
    if (!opaque_before)
        return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY, "segcast_render: empty-space "
                       "table of %u entries: out of memory", (unsigned)entries);
    opaque_before[0] = 0;
    for (uint32_t e = 0; e < entries; e++)
        opaque_before[e + 1] = opaque_before[e] + (t->rgba[4 * (size_t)e + 3] != 0.0f);

    size_t empty_count = 0;
    for (size_t b = 0; b < g->count; b++) {
        float mn = g->range[2 * b], mx = g->range[2 * b + 1];
        int empty;
        if (mn > mx) {
            empty = 1; /* only NaN voxels: every sample is NaN, transparent */
        } else {
            /* A brick of one value has only that value: a + w (a - a) = a. */
            float mag = fmaxf(fabsf(mn), fabsf(mx));
            float pad = mn < mx ? mag * 0x1p-20f + 0x1p-126f : 0.0f;
            float f_lo = sc_table_position(t, mn - pad, 0.0f);
            float f_hi = sc_table_position(t, mx + pad, t->last);
            uint32_t e_lo = (uint32_t)floorf(f_lo), e_hi = (uint32_t)ceilf(f_hi);
            if (e_lo > entries - 2) e_lo = entries - 2; /* the lookup's clamp */
            if (e_hi > entries - 1) e_hi = entries - 1;
            if (e_hi < e_lo) e_hi = e_lo;
            empty = opaque_before[e_hi + 1] == opaque_before[e_lo];
        }
        cache->empty[b] = (uint8_t)empty;
        empty_count += (size_t)empty;
    }
    sc_free(opaque_before);
    cache->empty_count = empty_count;
    return SEGCAST_OK;
}

/* One raster pass of the chessboard distance transform: each brick takes
 * the minimum over its 13 neighbours already visited (dir = +1: those
 * before it in x-fastest order; -1: those after it) plus one. */
static void reach_pass(const size_t n[3], uint8_t *d, int dir)
{
    const ptrdiff_t sy = (ptrdiff_t)n[0], sz = (ptrdiff_t)(n[0] * n[1]);
    for (size_t step = 0; step < n[0] * n[1] * n[2]; step++) {
        size_t b = dir > 0 ? step : n[0] * n[1] * n[2] - 1 - step;
        ptrdiff_t p[3] = {(ptrdiff_t)(b % n[0]), (ptrdiff_t)(b / n[0] % n[1]),
                          (ptrdiff_t)(b / n[0] / n[1])};
        unsigned best = d[b];
        for (int dz = -1; dz <= 1; dz++)
            for (int dy = -1; dy <= 1; dy++)
                for (int dx = -1; dx <= 1; dx++) {
                    /* The neighbours on the visited side of b. */
                    int order = dz != 0 ? dz : dy != 0 ? dy : dx;
                    if (order != -dir) continue;
                    ptrdiff_t q[3] = {p[0] + dx, p[1] + dy, p[2] + dz};
                    if (q[0] < 0 || q[1] < 0 || q[2] < 0 || q[0] >= (ptrdiff_t)n[0] ||
                        q[1] >= (ptrdiff_t)n[1] || q[2] >= (ptrdiff_t)n[2])
                        continue;
                    unsigned via = d[q[0] + sy * q[1] + sz * q[2]] + 1u;
                    if (via < best) best = via;
                }
        d[b] = (uint8_t)(best > 255 ? 255 : best);
    }
}

/* reach_pass for the tolerance mode's plan (tolerance.c): the same
 * transform on its own seeds. */
void sc_chessboard_pass(const size_t n[3], uint8_t *d, int dir) { reach_pass(n, d, dir); }

/* cache->reach from cache->empty: the forward and backward passes give
 * the exact chessboard distance to the nearest brick of the other kind
 * (0 for none is never stored: a brick is its own kind). */
static void reach_build(struct sc_accel_cache *c, size_t count)
{
    /* Distance 1 where a face, edge or corner neighbour differs; the
     * transform on "differs from a neighbour" seeds gives the rest. */
    for (size_t b = 0; b < count; b++) c->reach[b] = 255;
    const size_t *n = c->bricks;
    for (size_t b = 0; b < count; b++) {
        ptrdiff_t p[3] = {(ptrdiff_t)(b % n[0]), (ptrdiff_t)(b / n[0] % n[1]),
                          (ptrdiff_t)(b / n[0] / n[1])};
        for (int dz = -1; dz <= 1 && c->reach[b] == 255; dz++)
            for (int dy = -1; dy <= 1; dy++)
                for (int dx = -1; dx <= 1; dx++) {
                    ptrdiff_t q[3] = {p[0] + dx, p[1] + dy, p[2] + dz};
                    if (q[0] < 0 || q[1] < 0 || q[2] < 0 || q[0] >= (ptrdiff_t)n[0] ||
                        q[1] >= (ptrdiff_t)n[1] || q[2] >= (ptrdiff_t)n[2])
                        continue;
                    if (c->empty[q[0] + (ptrdiff_t)n[0] * (q[1] + (ptrdiff_t)n[1] * q[2])] !=
                        c->empty[b])
                        c->reach[b] = 1;
                }
    }
    reach_pass(n, c->reach, +1);
    reach_pass(n, c->reach, -1);
}

/* cache->run from cache->empty: along each axis direction, a brick's run
 * is one more than its neighbour's in that direction when that one is of
 * its kind, so each line is scanned against the direction. */
static void run_build(struct sc_accel_cache *c)
{
    const size_t *n = c->bricks;
    const size_t stride[3] = {1, n[0], n[0] * n[1]};
    for (int a = 0; a < 3; a++) {
        const int u = (a + 1) % 3, v = (a + 2) % 3;
        for (size_t iv = 0; iv < n[v]; iv++)
            for (size_t iu = 0; iu < n[u]; iu++) {
                const size_t base = iu * stride[u] + iv * stride[v];
                for (int down = 0; down < 2; down++)
                    for (size_t step = 0; step < n[a]; step++) {
                        /* Up the axis: from the last brick back; down:
                         * from the first. */
                        size_t i = down ? step : n[a] - 1 - step;
                        size_t b = base + i * stride[a];
                        unsigned len = 1;
                        if (step > 0) {
                            size_t prev = down ? b - stride[a] : b + stride[a];
                            if (c->empty[prev] == c->empty[b]) {
                                len = c->run[6 * prev + 2 * a + down] + 1u;
                                if (len > 255) len = 255;
                            }
                        }
                        c->run[6 * b + 2 * a + down] = (uint8_t)len;
                    }
            }
    }
}

/* The volume's grid, built by the first render that needs it.  The grid
 * belongs to the volume, which contexts share: the lock makes the first
 * builder the only one.  The volume is const to renderers but this lazily
 * built member is the documented exception. */
static segcast_status grid_get(segcast_context *ctx, const segcast_volume *v,
                               const struct sc_accel **out)
{
    segcast_volume *shared = (segcast_volume *)v;
    segcast_status st = SEGCAST_OK;
    if (pthread_mutex_lock(&shared->accel_lock) != 0)
        return sc_fail(ctx, SEGCAST_ERROR_THREAD,
                       "segcast_render: the volume's empty-space lock: cannot be taken");
    if (!shared->accel) st = grid_build(ctx, v, &shared->accel);
    *out = shared->accel;
    pthread_mutex_unlock(&shared->accel_lock);
    return st;
}

segcast_status sc_accel_prepare(segcast_context *ctx, sc_render_job *job,
                                double *setup_ms)
{
    double t0 = sc_now_ms();
    job->accel = NULL;
    const segcast_volume *v = job->volume;
    const sc_table *t = &job->table;
    /* Skipping off, no context to own the table, or a flat volume (no
     * samples at all): nothing to prepare. */
    if (!job->settings->empty_space_skipping || !ctx) return SEGCAST_OK;
    for (int a = 0; a < 3; a++)
        if (v->dims[a] < 2) return SEGCAST_OK;
    /* A table without a transparent entry can skip nothing: do not even
     * build the grid. */
    int any_transparent = 0;
    for (uint32_t e = 0; e < t->entries && !any_transparent; e++)
        any_transparent = t->rgba[4 * (size_t)e + 3] == 0.0f;
    if (!any_transparent) return SEGCAST_OK;

    struct sc_accel_cache *cache = ctx->accel_cache;
    if (cache && cache->volume_id == v->id && cache->tf_id == job->tf->id &&
        cache->dt_over_unit == t->dt_over_unit) {
        job->accel = cache->empty_count ? cache : NULL;
        if (setup_ms) *setup_ms += sc_now_ms() - t0;
        return SEGCAST_OK;
    }

    const struct sc_accel *g;
    segcast_status st = grid_get(ctx, v, &g);
    if (st != SEGCAST_OK) return st;

    /* A new table: reuse the cache's allocation when the brick count
     * matches, else replace it. */
    if (!cache || cache->bricks[0] * cache->bricks[1] * cache->bricks[2] != g->count) {
        struct sc_accel_cache *fresh = sc_calloc(1, sizeof *fresh);
        /* 3 bytes more, zero: vector renderers read 32 bits per brick. */
        uint8_t *empty = fresh ? sc_calloc(g->count + 3, 1) : NULL;
        uint8_t *reach = empty ? sc_calloc(g->count + 3, 1) : NULL;
        /* 3 bytes more here too. */
        uint8_t *run = reach ? sc_calloc(6 * g->count + 3, 1) : NULL;
        if (!run) {
            sc_free(reach);
            sc_free(empty);
            sc_free(fresh);
            return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY, "segcast_render: "
                           "empty-space table of %zu bricks: out of memory", g->count);
        }
        fresh->empty = empty;
        fresh->reach = reach;
        fresh->run = run;
        sc_accel_cache_free(cache);
        ctx->accel_cache = cache = fresh;
    }
    /* Invalid until filled, so that a failure below leaves no stale key. */
    cache->volume_id = 0;
    for (int a = 0; a < 3; a++) {
        cache->bricks[a] = g->bricks[a];
        cache->last[a] = (double)(v->dims[a] - 1);
    }
    st = empty_build(ctx, g, t, cache);
    if (st != SEGCAST_OK) return st;
    reach_build(cache, g->count);
    run_build(cache);
    cache->volume_id = v->id;
    cache->tf_id = job->tf->id;
    cache->dt_over_unit = t->dt_over_unit;
    job->accel = cache->empty_count ? cache : NULL;
    if (setup_ms) *setup_ms += sc_now_ms() - t0;
    return SEGCAST_OK;
}

/* --- The walk along a ray ------------------------------------------------- */

/* The brick coordinate along one axis of index coordinate x: sample.c's
 * axis_cell (clamp to [0, n - 1], NaN to 0, floor, at most n - 2), then
 * / B.  After the clamp x >= 0, so the conversion is the floor. */
static inline size_t axis_brick(double x, double last)
{
    if (!(x >= 0.0)) x = 0.0;
    if (x > last) x = last;
    /* Signed conversions: one instruction each, where size_t needs a
     * branch for values above 2^63; indices are below 2^16. */
    int64_t cell = (int64_t)x, cell_max = (int64_t)last - 1;
    return (size_t)(cell < cell_max ? cell : cell_max) >> SC_BRICK_LOG2;
}

/* The brick coordinates of lattice point k, from the samplers' position
 * expression. */
static inline void point_brick(const struct sc_accel_cache *c, const sc_render_job *job,
                               const sc_ray_span *span, int64_t k, size_t b[3])
{
    double t = (double)k * job->dt;
    for (int a = 0; a < 3; a++)
        b[a] = axis_brick(span->origin[a] + t * span->dir[a], c->last[a]);
}

/* Whether brick coordinates b lie in the box of bricks [lo, hi]. */
static inline int in_box(const size_t b[3], const size_t lo[3], const size_t hi[3])
{
    return b[0] >= lo[0] && b[0] <= hi[0] && b[1] >= lo[1] && b[1] <= hi[1] &&
           b[2] >= lo[2] && b[2] <= hi[2];
}

/* The last lattice index >= k (and <= k1) inside the box of bricks [lo,
 * hi], which holds point k; *b_after gets the bricks of the point after it
 * when that is <= k1.  The points of a box form one range of k (see the
 * top), so "inside" is true up to the answer and false after it: the
 * estimate from the ray's exit through the box's faces is checked on the
 * points themselves, and a bisection repairs it if rounding fooled it. */
static int64_t box_last(const struct sc_accel_cache *c, const sc_render_job *job,
                        const sc_ray_span *span, const double inv_dir[3], int64_t k,
                        const size_t lo[3], const size_t hi[3], size_t b_after[3])
{
    const int64_t k1 = span->k1;
    double t_exit = INFINITY;
    for (int a = 0; a < 3; a++) {
        double d = span->dir[a], face;
        if (d > 0.0 && (double)(int64_t)((hi[a] + 1) << SC_BRICK_LOG2) < c->last[a])
            face = (double)(int64_t)((hi[a] + 1) << SC_BRICK_LOG2);
        else if (d < 0.0 && lo[a] > 0)
            face = (double)(int64_t)(lo[a] << SC_BRICK_LOG2);
        else
            continue; /* never leaves the box on this axis */
        double t = (face - span->origin[a]) * inv_dir[a];
        if (t < t_exit) t_exit = t;
    }
    /* The last point before the face: ceil(k_exit) - 1. */
    double k_exit = t_exit / job->dt;
    int64_t guess = k1;
    if (k_exit < (double)k1) { /* false for infinity */
        guess = k_exit > (double)k ? (int64_t)k_exit : k;
        if ((double)guess == k_exit) guess--;
        if (guess < k) guess = k;
    }

    /* The guess is off by at most a point unless rounding was wild; then
     * bisection on [in, out): inside at in, not at out (out may be k1 + 1,
     * past the span). */
    size_t b[3];
    int64_t in = k, out = k1 + 1;
    point_brick(c, job, span, guess, b);
    if (in_box(b, lo, hi)) {
        if (guess == k1) return guess;
        point_brick(c, job, span, guess + 1, b_after);
        if (!in_box(b_after, lo, hi)) return guess;
        in = guess + 1;
    } else {
        point_brick(c, job, span, guess - 1, b);
        if (in_box(b, lo, hi)) { /* guess > k here: point k is inside */
            point_brick(c, job, span, guess, b_after);
            return guess - 1;
        }
        out = guess - 1;
    }
    while (out - in > 1) {
        int64_t mid = in + (out - in) / 2;
        point_brick(c, job, span, mid, b);
        if (in_box(b, lo, hi)) in = mid;
        else out = mid;
    }
    if (in < k1) point_brick(c, job, span, in + 1, b_after);
    return in;
}

/* The first lattice index >= k whose brick is empty (want_empty) or not,
 * k1 + 1 when none is.  From a brick at reach r every brick less than r
 * away is of its kind, so the walk crosses the box of those at once. */
static int64_t walk(const sc_render_job *job, const sc_ray_span *span, int64_t k,
                    int want_empty)
{
    const struct sc_accel_cache *c = job->accel;
    if (k > span->k1) return k; /* never move backwards */
    /* The lattice step in cells along the ray's fastest axis. */
    double step_cells = 0.0;
    for (int a = 0; a < 3; a++) {
        double d = fabs(span->dir[a]) * job->dt;
        if (d > step_cells) step_cells = d;
    }
    size_t b[3], lo[3], hi[3];
    if (step_cells >= (double)SC_BRICK) {
        /* Coarse steps: each point lies in another brick than the last, so
         * boxes of bricks save nothing; the points' own bricks, one lookup
         * each, are the definition of the answer. */
        for (;; k++) {
            point_brick(c, job, span, k, b);
            size_t brick = b[0] + c->bricks[0] * (b[1] + c->bricks[1] * b[2]);
            if (c->empty[brick] == (uint8_t)want_empty) return k;
            if (k == span->k1) return k + 1;
        }
    }
    /* The ray's main axis m, its direction there, and its largest
     * component across (0 along an axis): per brick along m it drifts
     * across / along_m bricks, so it follows a column of bricks along m
     * for half of along_m / across bricks on average. */
    int m = 0;
    for (int a = 1; a < 3; a++)
        if (fabs(span->dir[a]) > fabs(span->dir[m])) m = a;
    const int down = span->dir[m] < 0.0;
    const double along_m = fabs(span->dir[m]);
    double across = 0.0;
    for (int a = 0; a < 3; a++)
        if (a != m && fabs(span->dir[a]) > across) across = fabs(span->dir[a]);
    point_brick(c, job, span, k, b);
    for (;;) {
        size_t brick = b[0] + c->bricks[0] * (b[1] + c->bricks[1] * b[2]);
        if (c->empty[brick] == (uint8_t)want_empty) return k;
        size_t r = (size_t)c->reach[brick] - 1;
        /* The run ahead along m (a box of one column of bricks), when
         * the ray follows it farther than the cube of the reach reaches. */
        size_t ahead = (size_t)c->run[6 * brick + 2 * m + down] - 1;
        if (ahead > r && 0.5 * along_m > (double)r * across) {
            for (int a = 0; a < 3; a++) lo[a] = hi[a] = b[a];
            if (down) lo[m] = b[m] - ahead;
            else hi[m] = b[m] + ahead;
        } else {
            for (int a = 0; a < 3; a++) {
                lo[a] = b[a] > r ? b[a] - r : 0;
                hi[a] = b[a] + r < c->bricks[a] - 1 ? b[a] + r : c->bricks[a] - 1;
            }
        }
        k = box_last(c, job, span, span->inv_dir, k, lo, hi, b) + 1;
        if (k > span->k1) return span->k1 + 1;
    }
}

void sc_accel_get_bricks(const sc_render_job *job, sc_accel_bricks *out)
{
    const struct sc_accel_cache *c = job->accel;
    out->empty = c->empty;
    out->reach = c->reach;
    out->run = c->run;
    for (int a = 0; a < 3; a++) out->bricks[a] = c->bricks[a];
    out->log2_size = SC_BRICK_LOG2;
}

int64_t sc_accel_next(const sc_render_job *job, const sc_ray_span *span, int64_t k)
{
    if (!job->accel) return k;
    return walk(job, span, k, 0);
}

int64_t sc_accel_run_end(const sc_render_job *job, const sc_ray_span *span, int64_t k)
{
    if (!job->accel) return span->k1 + 1 > k ? span->k1 + 1 : k;
    return walk(job, span, k, 1);
}

/* --- Projections: bricks that cannot change a maximum or minimum ---------- */

segcast_status sc_accel_range_prepare(segcast_context *ctx, sc_render_job *job,
                                      double *setup_ms)
{
    double t0 = sc_now_ms();
    job->range_grid = NULL;
    for (int a = 0; a < 3; a++)
        if (job->volume->dims[a] < 2) return SEGCAST_OK;
    const struct sc_accel *g;
    segcast_status st = grid_get(ctx, job->volume, &g);
    if (st != SEGCAST_OK) return st;
    job->range_grid = g;
    if (setup_ms) *setup_ms += sc_now_ms() - t0;
    return SEGCAST_OK;
}

/* The last lattice point (<= k1) in k's brick, and in *brick its index. */
static int64_t brick_at(const sc_render_job *job, const sc_ray_span *span, int64_t k,
                        size_t *brick)
{
    const struct sc_accel *g = job->range_grid;
    /* The walk's view of the grid: only the clamps and the brick counts. */
    struct sc_accel_cache view;
    memset(&view, 0, sizeof view);
    for (int a = 0; a < 3; a++) {
        view.bricks[a] = g->bricks[a];
        view.last[a] = (double)(job->volume->dims[a] - 1);
    }
    size_t b[3], after[3];
    point_brick(&view, job, span, k, b);
    *brick = b[0] + g->bricks[0] * (b[1] + g->bricks[1] * b[2]);
    return box_last(&view, job, span, span->inv_dir, k, b, b, after);
}

void sc_accel_range_grid(const sc_render_job *job, sc_accel_ranges *out)
{
    const struct sc_accel *g = job->range_grid;
    for (int a = 0; a < 3; a++) out->bricks[a] = g->bricks[a];
    out->count = g->count;
    out->range = g->range;
    out->log2_size = SC_BRICK_LOG2;
}

int64_t sc_accel_brick_last(const sc_render_job *job, const sc_ray_span *span, int64_t k,
                            float range[2])
{
    size_t brick;
    int64_t last = brick_at(job, span, k, &brick);
    const float *r = job->range_grid->range + 2 * brick;
    /* Widened as in empty_build: a trilinear sample may pass the voxels'
     * bounds by an ulp or two. */
    float mag = fmaxf(fabsf(r[0]), fabsf(r[1]));
    float pad = r[0] < r[1] ? mag * 0x1p-20f + 0x1p-126f : 0.0f;
    range[0] = r[0] - pad;
    range[1] = r[1] + pad;
    return last;
}
