/*
 * render_kernel.h -- the SIMD ray caster, written once for every ISA.
 *
 * Included at the end of lib/simd/render_ISA.c after that file defined SC_W
 * (lanes), SC_FN (the name suffix of the exported functions), the vector
 * types vf (SC_W floats), vi (SC_W int32) and vm (a lane mask), and the
 * primitives used below (vf_madd, pairs_u8, ...).  Each ISA file is its own
 * translation unit, so everything here is static.
 *
 * Float lanes.  Every quantity of the inner loops is a float32 (or int32)
 * lane, so a packet is as wide as the ISA's float vector: 16 rays on
 * AVX-512, 8 on AVX2, 4 on SSE2.  The scalar renderer (double positions
 * and accumulators) stays the reference; this path agrees with it within
 * the bounds segcast.h states ("Numerics"), and is bit-identical with
 * itself across threads, tiles and runs: each ray's operations do not
 * depend on which lanes, packets or tiles its neighbours fell into.
 *
 * Positions relative to an anchor.  A float has 24 bits, so the absolute
 * position origin + (k dt) dir of a ray whose eye is 10^5 voxels away
 * would be off by 10^-2 voxel.  Instead each lane holds an anchor, a
 * lattice index k_a whose exact position p_a = origin + (k_a dt) dir is
 * computed in double (the scalar expression) and split into an integer
 * cell A = floor(p_a) and a fraction f = p_a - A in [0, 1).  The sample j
 * steps later lies at A + s with s = f + j (dt dir) in float, its cell is
 * A + floor(s) and its weight s - floor(s) (exact: Sterbenz).  The error of
 * s, per axis, is at most 2^-24 (3 + 4 |j dt dir_a|) voxel: the roundings
 * of f, of dt dir, of the product and of the sum.  The anchors of a ray
 * sit at the fixed indices k0 + m R, R lattice steps apart with
 * R |dt dir_a| <= SC_ANCHOR_REACH = 256 voxels, and a lane passes to the
 * next one by an event (in scalar code, a few ns).  So the error of every
 * position is below 2^-24 * 1027 = 6.2e-5 voxel whatever the volume, the
 * camera or the ray's length (tests/c/test_simd.c checks it on the longest
 * ray of a 1024-voxel axis seen from 10^5 voxels away), and the position
 * of lattice point k does not depend on how the lane got there: skipping
 * empty space leaves TRC and fixed SRC images bit for bit as they are
 * without it, as on the scalar path.
 *
 * Packets of rays.  A packet holds SC_W rays, one per lane, each at its own
 * lattice step j: lanes gather their voxels independently, so they need
 * not advance in lockstep.  The inner loop runs while no lane has an event
 * (the ray ends, terminates early, reaches its anchor's reach, or its next
 * sample lies in an empty brick); then, in scalar code, the lanes with an
 * event are continued (re-anchored, or empty space crossed by
 * sc_accel_next) or finished, and a finished lane takes the tile's next
 * pixel at once.  So lanes stay busy until the tile runs out of rays.
 * Rays cost little before their first sample: they are set up SC_SETUP
 * (32) at a time in vectorised double loops (ray_setup.h: sc_job_ray's
 * spans bit for bit, then each lane's direction, reach and first anchor,
 * queue_start_lanes), pixels that take no sample get the background at
 * once, and a finished ray's output comes from its lane's floats.
 * Empty bricks are found in accel.c's brick table, read only when a lane's
 * cell leaves the box of visible bricks around the last one it looked up
 * (brick_box; on ch2-anterior at step 0.5, 17 % of the steps).  At fine steps a lane whose next point lies in one leaves the
 * loop and sc_accel_next crosses the run, whole boxes of bricks per
 * lookup; at steps of a brick or more (uses_brick_mask) it stays: the
 * point composites nothing and counts as skipped.  The float brick test
 * and accel.c's double walk may disagree on a sample within rounding of a
 * brick face: such a sample is skipped (its value is within the position
 * bound of the empty brick's range, so its opacity is 0 to within that
 * bound), so stats.samples and stats.skipped_samples can differ from the
 * scalar renderer's by such samples; their sum does not (without early
 * termination).
 *
 * Clipping planes cut each ray's span after the batched setup
 * (queue_clip, with kernel/clip.h's sc_clip_span as the scalar path calls
 * it), so the lanes take exactly the scalar renderer's lattice points.
 *
 * Adaptive SRC runs in packets with the sampling, the segment scan and the
 * composition decoupled (render_src_blocks): in packets that composite as
 * they scan, a classification and composition step would run whenever any
 * lane closes a segment -- on ch2-anterior (S = 3, M = 3: 1.77 samples per
 * segment) in nearly every step, masked.  Blocks composite the closed
 * segments slot by slot, on nearly full vectors.  The gain is bounded by
 * Amdahl's law: SRC keeps all of TRC's samples and 56 % of its
 * classifications on ch2-anterior.
 */
#include "compose.h"
#include "fixed_lattice.h"

#include <math.h>
#include <string.h>

#include "ray_setup.h"

/* The per-sample functions must be inlined into the loops, whatever the
 * compiler thinks of their size (and their little loops are unrolled,
 * SC_UNROLL in simd.h). */
#define SC_INLINE static inline __attribute__((always_inline))

/* The largest |j dt dir_a| (voxels) of a lane before it re-anchors: the
 * position bound above. */
#define SC_ANCHOR_REACH 256.0

/* --- Volume access -------------------------------------------------------- */

typedef struct vol_access {
    const void *data;
    segcast_dtype type;
    vf cell_max[3];  /* n - 2: the highest cell */
    vi row, plane;   /* nx, nx ny: 32-bit element offsets */
} vol_access;

/* The gathers take 32-bit element offsets; larger volumes (more than 2^31
 * voxels), and those with nothing to sample, are left to the scalar
 * renderer (sc_simd_takes_volume, which segcast_render asks too). */
static int volume_fits(const segcast_volume *v)
{
    return sc_simd_takes_volume(v->dims);
}

static void vol_access_init(vol_access *va, const segcast_volume *v)
{
    va->data = v->data;
    va->type = v->type;
    for (int a = 0; a < 3; a++) va->cell_max[a] = vf_set1((float)(v->dims[a] - 2));
    va->row = vi_set1((int32_t)v->dims[0]);
    va->plane = vi_set1((int32_t)(v->dims[0] * v->dims[1]));
}

/* sample.c's axis_cell on x = anchor + s: the cell anchor + floor(s)
 * (exact: integers below 2^24) and the weight s - floor(s) (exact); below
 * the volume cell 0 with weight 0, at or past the last voxel the last cell
 * with weight 1, as the scalar clamp of x into [0, n - 1] gives. */
SC_INLINE void axis_cell(vf anchor, vf s, vf cell_max, vf *cf, vi *c, vf *w)
{
    const vf zero = vf_zero();
    vf fl = vf_floor(s);
    vf cell = vf_add(anchor, fl);
    vf frac = vf_sub(s, fl);
    frac = vf_blend(vf_gt(cell, cell_max), vf_set1(1.0f), frac);
    frac = vf_blend(vf_lt(cell, zero), zero, frac);
    *cf = vf_min(vf_max(cell, zero), cell_max);
    *c = vf_to_vi(*cf);
    *w = frac;
}

SC_INLINE vf lerp(vf a, vf b, vf w) { return vf_madd(w, vf_sub(b, a), a); }

/* SC_TRILINEAR's lerps: along x, then y, then z. */
SC_INLINE vf trilinear(vf c000, vf c100, vf c010, vf c110, vf c001, vf c101, vf c011,
                       vf c111, vf wx, vf wy, vf wz)
{
    vf c00 = lerp(c000, c100, wx), c10 = lerp(c010, c110, wx);
    vf c01 = lerp(c001, c101, wx), c11 = lerp(c011, c111, wx);
    vf c0 = lerp(c00, c10, wy), c1 = lerp(c01, c11, wy);
    return lerp(c0, c1, wz);
}

/* The cells (lower voxels) of SC_W points and their weights. */
typedef struct cells {
    vf cf[3];  /* the cells as floats (exact) */
    vi c[3];
    vf w[3];
} cells;

SC_INLINE void cells_at(const vol_access *va, const vf anchor[3], const vf s[3], cells *c)
{
    SC_UNROLL
    for (int a = 0; a < 3; a++) axis_cell(anchor[a], s[a], va->cell_max[a], &c->cf[a], &c->c[a], &c->w[a]);
}

/* sc_sample_trilinear of the points of c. */
SC_INLINE vf sample_cells(const vol_access *va, const cells *c)
{
    const vf wx = c->w[0], wy = c->w[1], wz = c->w[2];
    vi o00 = vi_add(c->c[0], vi_add(vi_mullo(c->c[1], va->row), vi_mullo(c->c[2], va->plane)));
    vf c000, c100, c010, c110, c001, c101, c011, c111;
    if (va->type == SEGCAST_UINT8) {
        /* 8-bit pairs are read as the upper half of the 32 bits that end
         * at off + 1 (never past the volume), which needs off >= 2: true
         * for every row but the first two voxels (rows y and z above 0
         * start at off >= nx >= 2). */
        vi m00 = vi_add(o00, vi_set1(-2));
        vi m10 = vi_add(m00, va->row), m01 = vi_add(m00, va->plane);
        vi m11 = vi_add(m10, va->plane);
        if (vi_signs(m00)) pairs_u8(va->data, o00, &c000, &c100);
        else pairs_u8_from2(va->data, m00, &c000, &c100);
        pairs_u8_from2(va->data, m10, &c010, &c110);
        pairs_u8_from2(va->data, m01, &c001, &c101);
        pairs_u8_from2(va->data, m11, &c011, &c111);
        return trilinear(c000, c100, c010, c110, c001, c101, c011, c111, wx, wy, wz);
    }
    vi o10 = vi_add(o00, va->row), o01 = vi_add(o00, va->plane);
    vi o11 = vi_add(o10, va->plane);
    switch (va->type) {
    case SEGCAST_UINT16:
        pairs_u16(va->data, o00, &c000, &c100);
        pairs_u16(va->data, o10, &c010, &c110);
        pairs_u16(va->data, o01, &c001, &c101);
        pairs_u16(va->data, o11, &c011, &c111);
        break;
    case SEGCAST_INT16:
        pairs_i16(va->data, o00, &c000, &c100);
        pairs_i16(va->data, o10, &c010, &c110);
        pairs_i16(va->data, o01, &c001, &c101);
        pairs_i16(va->data, o11, &c011, &c111);
        break;
    default: /* SEGCAST_FLOAT32: volume.c admits no other type */
        pairs_f32(va->data, o00, &c000, &c100);
        pairs_f32(va->data, o10, &c010, &c110);
        pairs_f32(va->data, o01, &c001, &c101);
        pairs_f32(va->data, o11, &c011, &c111);
        break;
    }
    return trilinear(c000, c100, c010, c110, c001, c101, c011, c111, wx, wy, wz);
}

/* sc_sample_trilinear at SC_W points anchor + s. */
SC_INLINE vf sample(const vol_access *va, const vf anchor[3], const vf s[3])
{
    cells c;
    cells_at(va, anchor, s, &c);
    return sample_cells(va, &c);
}

/* --- Empty bricks ---------------------------------------------------------- */

/* accel.c's brick table (sc_accel_get_bricks), tested per sample: a lane
 * whose sample lies in an empty brick leaves the inner loop before it is
 * taken, and settle() skips the run with sc_accel_next. */
typedef struct brick_access {
    const uint8_t *empty, *reach;
    int shift;       /* log2 of the brick size in cells */
    vi stride_y, stride_z;
    vf size, inv_size; /* the brick size in cells, and its inverse (exact) */
} brick_access;

/* NULL when the job skips nothing. */
static const brick_access *brick_access_init(brick_access *ba, const sc_render_job *job)
{
    if (!job->accel) return NULL;
    sc_accel_bricks b;
    sc_accel_get_bricks(job, &b);
    ba->empty = b.empty;
    ba->reach = b.reach;
    ba->shift = (int)b.log2_size;
    ba->stride_y = vi_set1((int32_t)b.bricks[0]);
    ba->stride_z = vi_set1((int32_t)(b.bricks[0] * b.bricks[1]));
    ba->size = vf_set1((float)(1u << b.log2_size));
    ba->inv_size = vf_set1(1.0f / (float)(1u << b.log2_size));
    return ba;
}

/* Per lane a box of cells [lo, hi) per axis around the visible brick it
 * last looked up: the bricks closer than that brick's reach (accel.c's
 * chessboard distance to the nearest empty brick), all visible.  While no
 * lane's cell leaves its box the brick table need not be read.  The cells
 * are exact float integers and the box's faces brick faces, so the test
 * decides exactly as the table lookup per step would: images and
 * statistics do not change, only the number of gathers.  A box holds only
 * visible bricks whatever ray the lane carries, so it stays valid across
 * events; lanes start with lo = hi = 0, a box no cell lies in. */
typedef struct brick_box {
    vf lo[3], hi[3];
} brick_box;

/* Bit l: lane l's cell lies outside its box. */
SC_INLINE unsigned brick_box_left(const brick_box *b, const cells *c)
{
    vm out = m_or(vf_lt(c->cf[0], b->lo[0]), vf_ge(c->cf[0], b->hi[0]));
    SC_UNROLL
    for (int a = 1; a < 3; a++)
        out = m_or(out, m_or(vf_lt(c->cf[a], b->lo[a]), vf_ge(c->cf[a], b->hi[a])));
    return m_bits(out);
}

/* Every lane's box becomes the one around the (visible) brick its cell
 * lies in, whose table index is `index`. */
SC_INLINE void brick_box_set(brick_box *b, const brick_access *ba, const cells *c, vi index)
{
    const vf reach = vi_to_vf(gather_bytes(ba->reach, index));
    const vf below = vf_sub(reach, vf_set1(1.0f));
    SC_UNROLL
    for (int a = 0; a < 3; a++) {
        vf brick = vf_floor(vf_mul(c->cf[a], ba->inv_size));
        b->lo[a] = vf_mul(vf_sub(brick, below), ba->size);
        b->hi[a] = vf_mul(vf_add(brick, reach), ba->size);
    }
}

/* The table index of each lane's brick. */
SC_INLINE vi brick_index(const brick_access *ba, const cells *c)
{
    vi bx = vi_srl(c->c[0], ba->shift), by = vi_srl(c->c[1], ba->shift);
    vi bz = vi_srl(c->c[2], ba->shift);
    return vi_add(bx, vi_add(vi_mullo(by, ba->stride_y), vi_mullo(bz, ba->stride_z)));
}

/* Bit l: lane l's point lies in an empty brick. */
SC_INLINE unsigned empty_bits(const brick_access *ba, const cells *c)
{
    return vi_nonzero_bits(gather_bytes(ba->empty, brick_index(ba, c)));
}

/* sc_gradient_magnitude: central differences one voxel apart. */
SC_INLINE vf gradient(const vol_access *va, const vf anchor[3], const vf s[3])
{
    const vf one = vf_set1(1.0f), half = vf_set1(0.5f);
    vf sq = vf_zero();
    SC_UNROLL
    for (int a = 0; a < 3; a++) {
        vf up[3] = {s[0], s[1], s[2]}, down[3] = {s[0], s[1], s[2]};
        up[a] = vf_add(s[a], one);
        down[a] = vf_sub(s[a], one);
        vf g = vf_mul(half, vf_sub(sample(va, anchor, up), sample(va, anchor, down)));
        sq = vf_madd(g, g, sq);
    }
    return vf_sqrt(sq);
}

/* --- Classification and composition -------------------------------------- */

typedef struct classifier {
    const float *rgba;
    vf lo, scale, last, last_cell; /* last_cell: K - 2 */
    int may_be_nan;  /* float32 volumes; integer samples are never NaN */
} classifier;

static void classifier_init(classifier *cl, const sc_table *t, const segcast_volume *v)
{
    cl->rgba = t->rgba;
    cl->may_be_nan = v->type == SEGCAST_FLOAT32;
    cl->lo = vf_set1(t->lo);
    cl->scale = vf_set1(t->scale);
    cl->last = vf_set1(t->last);
    cl->last_cell = vf_set1((float)(t->entries - 2));
}

/* sc_classify: alpha, and the colour (not premultiplied) in rgb.  Lanes
 * whose value is NaN get 0, 0, 0, 0 when the volume can hold NaN (a
 * masked-out lane's NaN elsewhere is harmless: max(NaN, 0) = 0 keeps the
 * lookup in the table). */
SC_INLINE vf classify(const classifier *cl, vf v, vf rgb[3])
{
    vf f = vf_min(vf_max(vf_mul(vf_sub(v, cl->lo), cl->scale), vf_zero()), cl->last);
    vf fi = vf_min(vi_to_vf(vf_to_vi(f)), cl->last_cell);
    vf w = vf_sub(f, fi);
    vf e[8];
    table_pairs(cl->rgba, vf_to_vi(fi), e);
    SC_UNROLL
    for (int c = 0; c < 3; c++) rgb[c] = lerp(e[c], e[4 + c], w);
    vf alpha = lerp(e[3], e[7], w);
    if (cl->may_be_nan) {
        vm nan = vf_isnan(v);
        const vf zero = vf_zero();
        SC_UNROLL
        for (int c = 0; c < 3; c++) rgb[c] = vf_blend(nan, zero, rgb[c]);
        alpha = vf_blend(nan, zero, alpha);
    }
    return alpha;
}

/* sc_segment_alpha for per-lane lengths n (1 <= n <= max_n): the Horner
 * sum W = 1 + q (1 + q (...)), q = 1 - alpha (eq. 7); lanes with n > 16
 * take the closed form, as the scalar code does. */
SC_INLINE vf segment_alpha(vf alpha, vf n, uint32_t max_n)
{
    const vf one = vf_set1(1.0f);
    vf q = vf_sub(one, alpha), w = one;
    /* A constant bound, so that the loop unrolls and i becomes an
     * immediate; max_n stops it early. */
    SC_UNROLL
    for (uint32_t i = 1; i < 16; i++) {
        if (i >= max_n) break;
        w = vf_blend(vf_gt(n, vf_set1((float)i)), vf_madd(q, w, one), w);
    }
    vf sa = vf_mul(alpha, w);
    if (max_n > 16) {
        float a_l[SC_W], n_l[SC_W], sa_l[SC_W];
        vf_store(a_l, alpha);
        vf_store(n_l, n);
        vf_store(sa_l, sa);
        for (int l = 0; l < SC_W; l++)
            if (n_l[l] > 16.0f) sa_l[l] = segcast_segment_opacityf(a_l[l], n_l[l]);
        sa = vf_load(sa_l);
    }
    return sa;
}

/* --- Rays in lanes ---------------------------------------------------------- */

/* The state of SC_W rays between inner loops (the vectors live in
 * registers inside them).  Lanes without a ray sit at the origin with a
 * zero direction, so their (ignored) samples read voxel 0. */
typedef struct lanes {
    float anchor[3][SC_W], f[3][SC_W], d[3][SC_W]; /* A, f, dt dir */
    float j[SC_W];       /* lattice steps since the anchor */
    float jstop[SC_W];   /* the last step before an event: k1 or the reach */
    float jend[SC_W];    /* k1 + 1 - k_a (at most 2^24): fixed SRC's lengths */
    float c[3][SC_W], a[SC_W];
    float len[SC_W], sum[SC_W];           /* adaptive SRC's open segment */
    float first[SC_W], last[SC_W], first_g[SC_W];
    float box_lo[3][SC_W], box_hi[3][SC_W]; /* brick_box */
    int64_t k_anchor[SC_W];
    int64_t reach[SC_W];  /* R: lattice steps from one anchor to the next */
    int done[SC_W];
    sc_ray_span span[SC_W];
    uint32_t px[SC_W], py[SC_W];
    unsigned live;                        /* bit l: lane l has a ray */
    int sums_only;                        /* the sampling benchmark */
    /* Coarse steps (uses_brick_mask): a point in an empty brick stays in
     * the vector loop, masked, and rays start at k0 unsettled. */
    int mask_empty;
    float early_stop;
} lanes;

/* The pixels of a tile, row by row, and the spans of the next SC_SETUP of
 * them (rays_setup), handed out in order. */
typedef struct pixel_queue {
    uint32_t x0, x1, y1, x, y;
    int count, next;
    int clip; /* clipping planes to cut the spans to (not when sampling) */
    uint32_t px[SC_SETUP], py[SC_SETUP];
    int hit[SC_SETUP];
    sc_ray_span span[SC_SETUP];
    /* What lane_direction and lane_anchor give each ray at k0. */
    float anchor[3][SC_SETUP], f[3][SC_SETUP], d[3][SC_SETUP], jstop[SC_SETUP],
        jend[SC_SETUP];
    double reach[SC_SETUP];
} pixel_queue;

/* lane_direction and lane_anchor at k0 for the rays of a batch, in loops
 * that vectorise: the same expressions (see those) with the integers as
 * doubles (exact, below 2^53). */
static void queue_start_lanes(const sc_render_job *job, const ray_batch *b, pixel_queue *q)
{
    const double dt = job->dt, reach_max = (double)((int64_t)1 << 22);
    float d_max[SC_SETUP];
    for (int l = 0; l < SC_SETUP; l++) d_max[l] = 0.0f;
    for (int a = 0; a < 3; a++)
        for (int l = 0; l < SC_SETUP; l++) {
            float d = (float)(dt * b->dir[a][l]);
            q->d[a][l] = d;
            d = d < 0.0f ? -d : d;
            d_max[l] = d > d_max[l] ? d : d_max[l];
        }
    for (int l = 0; l < SC_SETUP; l++) {
        double r = (double)d_max[l] * reach_max > SC_ANCHOR_REACH
                       ? setup_floor(SC_ANCHOR_REACH / (double)d_max[l]) : reach_max;
        r = r < 1.0 ? 1.0 : r;
        q->reach[l] = r;
        const double k0 = b->k0[l], k1 = b->k1[l];
        const double last = k1 < k0 + r - 1.0 ? k1 : k0 + r - 1.0;
        const double end = k1 + 1.0 - k0 < 0x1p24 ? k1 + 1.0 - k0 : 0x1p24;
        q->jstop[l] = (float)(last - k0);
        q->jend[l] = (float)end;
    }
    for (int a = 0; a < 3; a++)
        for (int l = 0; l < SC_SETUP; l++) {
            const double p = b->origin[a][l] + (b->k0[l] * dt) * b->dir[a][l];
            const double cell = floor(p);
            q->anchor[a][l] = (float)cell;
            q->f[a][l] = (float)(p - cell);
        }
}

/* The clipping planes (segcast.h, "Clipping planes") on the spans of a
 * batch: sc_march_begin's sc_clip_span on each hit ray's span, so that
 * the lanes start on the scalar renderer's lattice points exactly, and
 * their anchors (k0 + m R, see the top) are those of the clipped span. */
static void queue_clip(const sc_render_job *job, pixel_queue *q, ray_batch *batch)
{
    for (int l = 0; l < SC_SETUP; l++) {
        sc_ray_span *s = &q->span[l];
        if (!q->hit[l]) continue;
        q->hit[l] = sc_clip_span(&job->clip, s->origin, s->dir, job->dt, &s->k0, &s->k1);
        batch->k0[l] = (double)s->k0;
        batch->k1[l] = (double)s->k1;
    }
}

/* The spans of the tile's next pixels; 0 when the tile has none left. */
static int queue_fill(const sc_render_job *job, pixel_queue *q)
{
    int n = 0;
    for (; n < SC_SETUP && q->y < q->y1; n++) {
        q->px[n] = q->x;
        q->py[n] = q->y;
        if (++q->x == q->x1) {
            q->x = q->x0;
            q->y++;
        }
    }
    if (n == 0) return 0;
    for (int i = n; i < SC_SETUP; i++) { /* padding: the last pixel again */
        q->px[i] = q->px[n - 1];
        q->py[i] = q->py[n - 1];
    }
    ray_batch batch;
    rays_setup(job, q->px, q->py, q->span, q->hit, &batch);
    if (q->clip) queue_clip(job, q, &batch);
    queue_start_lanes(job, &batch, q);
    q->count = n;
    q->next = 0;
    return 1;
}

static void lane_to_ray(const lanes *L, int l, sc_ray *ray)
{
    sc_ray_start(ray); /* what the lanes do not hold: no shading, no blend */
    for (int c = 0; c < 3; c++) ray->c[c] = L->c[c][l];
    ray->a = L->a[l];
    ray->done = L->done[l];
    ray->len = (uint32_t)L->len[l];
    ray->first = L->first[l];
    ray->first_gradient = L->first_g[l];
    ray->last = L->last[l];
    ray->sum = L->sum[l];
}

static void ray_to_lane(const sc_ray *ray, lanes *L, int l)
{
    for (int c = 0; c < 3; c++) L->c[c][l] = (float)ray->c[c];
    L->a[l] = (float)ray->a;
    L->done[l] = ray->done;
    L->len[l] = (float)ray->len;
    L->first[l] = ray->first;
    L->first_g[l] = ray->first_gradient;
    L->last[l] = ray->last;
    L->sum[l] = (float)ray->sum;
}

/* The lattice index of lane l. */
static int64_t lane_k(const lanes *L, int l) { return L->k_anchor[l] + (int64_t)L->j[l]; }

/* Gives lane l its ray's step dt dir and its anchors' spacing R (in
 * lattice steps), once per ray; the first anchor is set by lane_anchor. */
static void lane_direction(const sc_render_job *job, lanes *L, int l)
{
    const sc_ray_span *span = &L->span[l];
    float d_max = 0.0f;
    for (int a = 0; a < 3; a++) {
        float d = (float)(job->dt * span->dir[a]);
        L->d[a][l] = d;
        d = d < 0.0f ? -d : d;
        d_max = d > d_max ? d : d_max;
    }
    int64_t reach = (int64_t)1 << 22;
    if ((double)d_max * (double)reach > SC_ANCHOR_REACH)
        reach = (int64_t)(SC_ANCHOR_REACH / (double)d_max);
    L->reach[l] = reach < 1 ? 1 : reach;
    L->k_anchor[l] = INT64_MIN; /* no anchor yet */
}

/* Puts lane l at lattice index k of its span, with the anchor of k's
 * block (see the top): the current one while k is in its block. */
static void lane_anchor(const sc_render_job *job, lanes *L, int l, int64_t k)
{
    const sc_ray_span *span = &L->span[l];
    const int64_t reach = L->reach[l];
    int64_t ka = L->k_anchor[l];
    if (ka == INT64_MIN || k < ka || k - ka >= reach) {
        ka = span->k0 + (k - span->k0) / reach * reach;
        double t = (double)ka * job->dt;
        for (int a = 0; a < 3; a++) {
            double p = span->origin[a] + t * span->dir[a], cell = floor(p);
            L->anchor[a][l] = (float)cell;
            L->f[a][l] = (float)(p - cell);
        }
        L->k_anchor[l] = ka;
    }
    int64_t last = span->k1 < ka + reach - 1 ? span->k1 : ka + reach - 1;
    int64_t end = span->k1 + 1 - ka < ((int64_t)1 << 24) ? span->k1 + 1 - ka : (int64_t)1 << 24;
    L->j[l] = (float)(k - ka);
    L->jstop[l] = (float)(last - ka);
    L->jend[l] = (float)end;
}

/* Brings a ray at lattice index *k to a point it samples, the way the
 * scalar loops of render_scalar.c treat empty space (sc_accel_next's
 * contract per method, the same counting).  With `empty`, the vector brick
 * test found point *k in an empty brick: it is skipped even where
 * accel.c's double arithmetic puts it, within rounding, in the visible
 * neighbour brick (see the top).  Returns 0 when the ray has ended (past
 * k1, or terminated by closing its segment). */
static int settle(const sc_render_job *job, const sc_ray_span *span, sc_ray *ray,
                  int64_t *k, int empty, sc_counters *cnt)
{
    int64_t at = *k;
    if (at > span->k1) return 0;
    if (!job->accel) return 1;
    int64_t next = sc_accel_next(job, span, at);
    if (next == at && empty) next = sc_accel_next(job, span, at + 1);
    if (job->params.method == SEGCAST_SRC_FIXED) {
        /* Jump to the first segment start at or after next, which may be
         * empty too (fixed_lattice.h). */
        const int64_t n = job->params.fixed_length;
        while (next > at) {
            int64_t jump = sc_fixed_start_at_or_after(next, n);
            int64_t end = jump <= span->k1 ? jump : span->k1 + 1;
            cnt->skipped_samples += (uint64_t)(end - at);
            at = jump;
            if (at > span->k1) break;
            next = sc_accel_next(job, span, at);
        }
    } else if (next > at) {
        cnt->skipped_samples += (uint64_t)((next <= span->k1 ? next : span->k1 + 1) - at);
        /* A skipped run ends the open segment of adaptive SRC. */
        if (job->params.method == SEGCAST_SRC && ray->len > 0 &&
            sc_src_close(ray, &job->params, cnt)) {
            *k = next;
            return 0;
        }
        at = next;
    }
    *k = at;
    return at <= span->k1;
}

/* settle() on lane l, and a new anchor where the ray goes on. */
static int lane_settle(const sc_render_job *job, lanes *L, int l, int empty,
                       sc_counters *cnt)
{
    sc_ray ray;
    /* Only adaptive SRC's open segment can change in settle(). */
    const int src = job->params.method == SEGCAST_SRC;
    if (src) lane_to_ray(L, l, &ray);
    int64_t k = lane_k(L, l);
    int on = settle(job, &L->span[l], &ray, &k, empty, cnt);
    if (src) ray_to_lane(&ray, L, l);
    if (on) lane_anchor(job, L, l, k);
    return on;
}

/* Writes lane l's pixel (closing an open segment first). */
static void lane_output(const sc_render_job *job, lanes *L, int l, sc_counters *cnt)
{
    float *out = job->rgba + 4 * ((size_t)L->py[l] * job->width + L->px[l]);
    if (L->sums_only) { /* the sampling benchmark: the sum in c[0] */
        out[0] = L->c[0][l];
        out[1] = out[2] = out[3] = 0.0f;
        return;
    }
    if (job->params.method == SEGCAST_SRC && L->len[l] > 0.0f && !L->done[l]) {
        sc_ray ray; /* an open segment to composite first */
        lane_to_ray(L, l, &ray);
        sc_ray_finish(&ray, &job->params, cnt);
        sc_ray_output(&ray, &job->params, out);
        return;
    }
    /* sc_ray_output of the lane's ray (its doubles are the lane's floats). */
    const double a = (double)L->a[l], t = 1.0 - a;
    const float *bg = job->params.background;
    for (int c = 0; c < 3; c++) out[c] = (float)((double)L->c[c][l] + t * (double)bg[c]);
    out[3] = (float)(a + t * (double)bg[3]);
}

static void lane_idle(lanes *L, int l)
{
    for (int a = 0; a < 3; a++) L->anchor[a][l] = L->f[a][l] = L->d[a][l] = 0.0f;
    L->j[l] = L->jstop[l] = L->jend[l] = 0.0f;
    L->live &= ~(1u << l);
}

/* Gives lane l the tile's next ray that has a sample to take; pixels
 * without one are written on the way.  Leaves the lane idle at the end. */
static void lane_refill(const sc_render_job *job, lanes *L, int l, pixel_queue *q,
                        sc_counters *cnt)
{
    while (q->next < q->count || queue_fill(job, q)) {
        const int i = q->next++;
        cnt->rays++;
        L->px[l] = q->px[i];
        L->py[l] = q->py[i];
        if (!q->hit[i]) { /* sc_ray_output of an empty ray */
            float *out = job->rgba + 4 * ((size_t)q->py[i] * job->width + q->px[i]);
            for (int c = 0; c < 4; c++) out[c] = L->sums_only ? 0.0f : job->params.background[c];
            continue;
        }
        sc_ray_span *span = &L->span[l];
        *span = q->span[i];
        int64_t k = span->k0;
        sc_ray ray; /* settle() can close no segment of a fresh ray */
        sc_ray_start(&ray);
        /* Fixed SRC's first segment may start before k0 or take kv
         * (fixed_lattice.h): composited here, in double; the lane then
         * steps the lattice starts j n. */
        if (!L->sums_only && job->params.method == SEGCAST_SRC_FIXED)
            k = sc_fixed_first_segment(job, span, &ray, cnt);
        int on = L->sums_only ||
                 (L->mask_empty ? k <= span->k1 : settle(job, span, &ray, &k, 0, cnt));
        ray_to_lane(&ray, L, l);
        if (on) {
            if (k == span->k0) { /* as computed for the batch */
                for (int a = 0; a < 3; a++) {
                    L->d[a][l] = q->d[a][i];
                    L->anchor[a][l] = q->anchor[a][i];
                    L->f[a][l] = q->f[a][i];
                }
                L->reach[l] = (int64_t)q->reach[i];
                L->k_anchor[l] = k;
                L->j[l] = 0.0f;
                L->jstop[l] = q->jstop[i];
                L->jend[l] = q->jend[i];
            } else {
                lane_direction(job, L, l);
                lane_anchor(job, L, l, k);
            }
            L->live |= 1u << l;
            return;
        }
        lane_output(job, L, l, cnt);
    }
    lane_idle(L, l);
}

/* Whether TRC and fixed SRC keep lanes in empty bricks in the vector loop.
 * At fine steps a lane whose next point lies in an empty brick leaves the
 * loop, and sc_accel_next crosses the empty run, whole boxes of bricks per
 * lookup.  At steps of a brick or more a ray's points lie in different
 * bricks and the walk would look up each point's brick (accel.c), which
 * the loop's gather has already done: there a point in an empty brick is
 * taken, composites nothing (its value lies in the brick's transparent
 * range: alpha is 0 exactly) and is counted as skipped, and no ray leaves
 * the loop for empty space. */
static int uses_brick_mask(const sc_render_job *job)
{
    if (!job->accel || job->params.method == SEGCAST_SRC) return 0;
    const double *sp = job->volume->spacing;
    const double max_sp = fmax(sp[0], fmax(sp[1], sp[2]));
    sc_accel_bricks b;
    sc_accel_get_bricks(job, &b);
    return job->dt / max_sp >= (double)(1u << b.log2_size);
}

static void lanes_start(const sc_render_job *job, lanes *L, pixel_queue *q,
                        uint32_t x0, uint32_t y0, uint32_t x1, uint32_t y1,
                        int sums_only, sc_counters *cnt)
{
    memset(L, 0, sizeof *L);
    L->sums_only = sums_only;
    L->mask_empty = !sums_only && uses_brick_mask(job);
    L->early_stop = (float)job->params.early_stop;
    q->x0 = x0;
    q->x1 = x1;
    q->y1 = y1;
    q->x = x0;
    q->y = y0;
    q->count = q->next = 0;
    q->clip = !sums_only && job->clip.count > 0;
    for (int l = 0; l < SC_W; l++) lane_refill(job, L, l, q, cnt);
}

/* Lane l had an event in the inner loop: it terminated, passed its stop
 * step (k1, or its anchor's reach), or its next sample lies in an empty
 * brick.  Continue it (a new anchor, or across empty space), or finish it
 * and give the lane the next ray. */
static void lane_event(const sc_render_job *job, lanes *L, int l, pixel_queue *q,
                       sc_counters *cnt)
{
    if (!L->sums_only && L->a[l] >= L->early_stop) {
        L->done[l] = 1;
        cnt->terminated_rays++;
    } else if (L->j[l] > L->jstop[l]) {
        int64_t k = lane_k(L, l);
        if (k <= L->span[l].k1) {
            lane_anchor(job, L, l, k);
            return;
        }
    } else if (lane_settle(job, L, l, 1, cnt)) {
        return;
    }
    lane_output(job, L, l, cnt);
    lane_refill(job, L, l, q, cnt);
}

static unsigned popcount(unsigned bits) { return (unsigned)__builtin_popcount(bits); }

/* The vectors of a packet that all methods use. */
typedef struct packet {
    vf anchor[3], f[3], d[3], j, jstop, jend, c[3], a;
} packet;

static inline void packet_load(packet *p, const lanes *L)
{
    for (int a = 0; a < 3; a++) {
        p->anchor[a] = vf_load(L->anchor[a]);
        p->f[a] = vf_load(L->f[a]);
        p->d[a] = vf_load(L->d[a]);
        p->c[a] = vf_load(L->c[a]);
    }
    p->j = vf_load(L->j);
    p->jstop = vf_load(L->jstop);
    p->jend = vf_load(L->jend);
    p->a = vf_load(L->a);
}

/* Only what the inner loops change. */
static inline void packet_store(const packet *p, lanes *L)
{
    for (int a = 0; a < 3; a++) vf_store(L->c[a], p->c[a]);
    vf_store(L->j, p->j);
    vf_store(L->a, p->a);
}

/* The packet's current points, relative to their anchors. */
SC_INLINE void packet_position(const packet *p, vf s[3])
{
    SC_UNROLL
    for (int a = 0; a < 3; a++) s[a] = vf_madd(p->j, p->d[a], p->f[a]);
}

/* Eq. 2 / eq. 9: C += (1 - A) SA rgb, A += (1 - A) SA.  A (not the
 * transmittance 1 - A) is accumulated: faint rays, whose A stays small,
 * keep their digits (1 - A near 1 would lose them at every step).  The
 * price: A rounds to 1 once 1 - A is below 2^-25, which stops a ray also
 * with early_stop = 1 where nothing behind it could change the image by
 * more than that. */
SC_INLINE void packet_over(packet *p, vf sa, const vf rgb[3])
{
    vf w = vf_mul(vf_sub(vf_set1(1.0f), p->a), sa);
    SC_UNROLL
    for (int c = 0; c < 3; c++) p->c[c] = vf_madd(w, rgb[c], p->c[c]);
    p->a = vf_add(p->a, w);
}

/* --- TRC and fixed SRC ------------------------------------------------------ */

/* The inner loop of render_trc_fixed: steps the packet until a lane has
 * an event; returns the events and adds the work to *cnt.  `mask`
 * (uses_brick_mask, a constant where it is inlined): empty points are
 * masked instead of events. */
SC_INLINE unsigned trc_fixed_steps(packet *p, lanes *L, const vol_access *va,
                                   const classifier *cl, const brick_access *ba,
                                   int fixed, uint32_t n, int mask, sc_counters *cnt)
{
    const vf stride = vf_set1((float)n), one = vf_set1(1.0f);
    const vf early_stop = vf_set1(L->early_stop);
    const unsigned live_bits = L->live;
    const vm live = m_from_bits(live_bits);
    /* Masked points, per lane (exact in float: at most 2^24 per loop), and
     * how many lane-steps they were. */
    vf skipped = vf_zero();
    uint64_t steps = 0, empty_steps = 0;
    unsigned events;
    brick_box box;
    SC_UNROLL
    for (int a = 0; a < 3; a++) {
        box.lo[a] = vf_load(L->box_lo[a]);
        box.hi[a] = vf_load(L->box_hi[a]);
    }
    for (;;) {
        vf s[3];
        packet_position(p, s);
        cells c;
        cells_at(va, p->anchor, s, &c);
        vf len = fixed ? vf_min(stride, vf_sub(p->jend, p->j)) : one;
        if (ba) {
            if (mask) {
                unsigned empty = empty_bits(ba, &c) & live_bits;
                empty_steps += popcount(empty);
                skipped = vf_add(skipped, vf_blend(m_from_bits(empty), len, vf_zero()));
            } else if (fixed || (brick_box_left(&box, &c) & live_bits)) {
                /* Fixed SRC steps n points at a time, out of its box
                 * too often for the box to pay (measured at n = 3):
                 * it reads the table at every step. */
                vi index = brick_index(ba, &c);
                unsigned empty = vi_nonzero_bits(gather_bytes(ba->empty, index)) & live_bits;
                if (empty) {
                    /* Lanes in empty space leave before they sample. */
                    events = empty;
                    break;
                }
                if (!fixed) brick_box_set(&box, ba, &c, index);
            }
        }
        vf v = sample_cells(va, &c);
        vf rgb[3];
        vf alpha = classify(cl, v, rgb);
        vf sa = fixed ? segment_alpha(alpha, len, n) : alpha;
        packet_over(p, sa, rgb);
        p->j = vf_add(p->j, stride);
        steps++;
        events = m_bits(m_and(live, m_or(vf_ge(p->a, early_stop), vf_gt(p->j, p->jstop))));
        if (events) break;
    }
    SC_UNROLL
    for (int a = 0; a < 3; a++) {
        vf_store(L->box_lo[a], box.lo[a]);
        vf_store(L->box_hi[a], box.hi[a]);
    }
    uint64_t work = steps * popcount(live_bits) - empty_steps;
    cnt->samples += work;
    cnt->tf_lookups += work;
    cnt->composites += work;
    if (empty_steps) {
        float sk[SC_W];
        vf_store(sk, skipped);
        for (int l = 0; l < SC_W; l++) cnt->skipped_samples += (uint64_t)sk[l];
    }
    return events;
}

/* TRC (eq. 2) and fixed SRC (eq. 7-9 with W(alpha, len), one sample per
 * segment of n, at the lattice starts j n after the first segment, which
 * lane_refill composites): the same loop with a stride. */
static void render_trc_fixed(const sc_render_job *job, uint32_t x0, uint32_t y0,
                             uint32_t x1, uint32_t y1, sc_counters *cnt)
{
    const int fixed = job->params.method == SEGCAST_SRC_FIXED;
    const uint32_t n = fixed ? job->params.fixed_length : 1;
    vol_access va;
    vol_access_init(&va, job->volume);
    classifier cl;
    classifier_init(&cl, &job->table, job->volume);
    brick_access bricks;
    const brick_access *ba = brick_access_init(&bricks, job);
    lanes L;
    pixel_queue q;
    lanes_start(job, &L, &q, x0, y0, x1, y1, 0, cnt);
    while (L.live) {
        packet p;
        packet_load(&p, &L);
        unsigned events = L.mask_empty
                              ? trc_fixed_steps(&p, &L, &va, &cl, ba, fixed, n, 1, cnt)
                              : trc_fixed_steps(&p, &L, &va, &cl, ba, fixed, n, 0, cnt);
        packet_store(&p, &L);
        for (; events; events &= events - 1)
            lane_event(job, &L, __builtin_ctz(events), &q, cnt);
    }
}

/* --- Adaptive SRC in blocks ------------------------------------------------ */

/* Samples per lane per block: long enough that each lane closes several
 * segments per block (about 9 of 16 on ch2-anterior), so that the
 * classification and composition run on nearly full vectors; short enough
 * that the buffers stay in L1. */
#ifndef SRC_BLOCK
#define SRC_BLOCK 16
#endif

/* The closed segments of a block: slot s of lane l at [s * SC_W + l], in
 * each lane's closing order.  A lane closes at most one segment per
 * sample, so SRC_BLOCK slots suffice; the extra one takes the stores of
 * lanes that close nothing at the last step (scatter_f). */
typedef struct segment_slots {
    float rep[(SRC_BLOCK + 1) * SC_W];   /* the representative value */
    float len[(SRC_BLOCK + 1) * SC_W];   /* its number of samples */
} segment_slots;

#ifndef SC_HAVE_SCATTER
/* Stores v[l] at base[index[l]] for the lanes l in bits.  Without a
 * scatter instruction every lane stores, which is branch-free; the callers
 * point the other lanes at a free slot, where the store does no harm. */
SC_INLINE void scatter_f(float *base, vi index, vf v, unsigned bits)
{
    int32_t at[SC_W];
    float x[SC_W];
    (void)bits;
    vi_store(at, index);
    vf_store(x, v);
    SC_UNROLL
    for (int l = 0; l < SC_W; l++) base[at[l]] = x[l];
}
#endif

/* Adaptive SRC with sampling, segment scan and composition decoupled.
 * The packet's work is split into three passes over a block of up to
 * SRC_BLOCK lattice steps:
 *   1. sample: every lane takes the block's samples (and gradients) into a
 *      buffer; the block ends early where any lane has an event (its next
 *      sample lies in an empty brick, or it passed its stop step), as the
 *      packet loop ends, so every live lane takes exactly the block's
 *      samples;
 *   2. scan: sc_src_push's segment logic across lanes on the buffer; each
 *      closed segment (representative value, length) goes to its lane's
 *      next slot; the open segment carries over to the next block;
 *   3. compose: slot s of every lane at once -- classification, eq. 7's
 *      segment opacity and eq. 9 -- on full vectors but for lanes with
 *      fewer segments; a lane stops at the segment that terminates it.
 * Statistics: a lane that terminates inside a block counts only the
 * samples up to the one that closed its last segment, as sc_src_push would
 * have taken them; the rest of its block (at most SRC_BLOCK - 1 samples)
 * was read but is not counted (segcast.h, stats.samples). */
static void render_src_blocks(const sc_render_job *job, uint32_t x0, uint32_t y0,
                              uint32_t x1, uint32_t y1, sc_counters *cnt)
{
    const sc_compose_params *pp = &job->params;
    const int use_g = pp->use_gradient;
    const uint32_t max_len = pp->max_length;
    const int need_sum = pp->representative == SEGCAST_REP_MEAN;
    const int need_last = pp->representative == SEGCAST_REP_LAST;
    vol_access va;
    vol_access_init(&va, job->volume);
    classifier cl;
    classifier_init(&cl, &job->table, job->volume);
    const vf one = vf_set1(1.0f), zero = vf_zero();
    const vf max_len_f = vf_set1((float)max_len);
    const vf similarity = vf_set1(pp->similarity);
    const vf g_similarity = vf_set1(pp->gradient_similarity);
    const vf lanes_f = vf_set1((float)SC_W);
    float ramp_l[SC_W];
    for (int l = 0; l < SC_W; l++) ramp_l[l] = (float)l;
    const vf ramp = vf_load(ramp_l);
    brick_access bricks;
    const brick_access *ba = brick_access_init(&bricks, job);
    float values[SRC_BLOCK][SC_W], grads[SRC_BLOCK][SC_W];
    unsigned closes[SRC_BLOCK];  /* bit l: lane l closed a segment at step j */
    segment_slots slots;
    /* Slots past a lane's count are read (masked out) in pass 3: keep them
     * initialised. */
    memset(&slots, 0, sizeof slots);
    lanes L;
    pixel_queue q;
    lanes_start(job, &L, &q, x0, y0, x1, y1, 0, cnt);
    const vf early_stop = vf_set1(L.early_stop);
    while (L.live) {
        packet p;
        packet_load(&p, &L);
        vf len = vf_load(L.len), sum = vf_load(L.sum);
        vf first = vf_load(L.first), last = vf_load(L.last), first_g = vf_load(L.first_g);
        const unsigned live_bits = L.live;
        const vm live = m_from_bits(live_bits);
        unsigned events = 0;
        while (!events) {
            /* Pass 1: sample. */
            int steps = 0;
            while (steps < SRC_BLOCK) {
                vf s[3];
                packet_position(&p, s);
                cells c;
                cells_at(&va, p.anchor, s, &c);
                if (ba) {
                    /* Lanes in empty space leave before they sample. */
                    events = empty_bits(ba, &c) & live_bits;
                    if (events) break;
                }
                vf_store(values[steps], sample_cells(&va, &c));
                if (use_g) vf_store(grads[steps], gradient(&va, p.anchor, s));
                p.j = vf_add(p.j, one);
                steps++;
                events = m_bits(m_and(live, vf_gt(p.j, p.jstop)));
                if (events) break;
            }
            /* Pass 2: scan, sc_src_push in every lane: each lane extends,
             * closes or opens its own segment; a closed one goes to the
             * lane's next slot instead of being composited here. */
            vf count = zero; /* closed segments per lane */
            for (int j = 0; j < steps; j++) {
                vf v = vf_load(values[j]);
                vf g = use_g ? vf_load(grads[j]) : zero;
                vf len2, sum2, last2;
                vm close, start;
                if (max_len <= 1) {
                    len2 = one;
                    last2 = v;
                    sum2 = v;
                    first = v;
                    close = live;
                    start = m_from_bits(0);
                } else {
                    vm open = vf_gt(len, zero);
                    vm similar = vf_le(vf_abs(vf_sub(v, first)), similarity);
                    if (use_g)
                        similar = m_and(similar, vf_le(vf_abs(vf_sub(g, first_g)), g_similarity));
                    vm extend = m_and(open, similar), broken = m_andnot(similar, open);
                    len2 = vf_blend(extend, vf_add(len, one), len);
                    last2 = need_last ? vf_blend(extend, v, last) : last;
                    sum2 = need_sum ? vf_blend(extend, vf_add(sum, v), sum) : sum;
                    close = m_and(live, m_or(broken, m_and(extend, vf_ge(len2, max_len_f))));
                    start = m_or(broken, m_not(open));
                }
                unsigned close_bits = m_bits(close);
                closes[j] = close_bits;
                if (close_bits) {
                    vf rep;
                    switch (pp->representative) {
                    case SEGCAST_REP_FIRST: rep = first; break;
                    case SEGCAST_REP_MEAN: rep = vf_div(sum2, len2); break;
                    default: rep = last2; break;
                    }
                    vi slot = vf_to_vi(vf_madd(count, lanes_f, ramp));
                    scatter_f(slots.rep, slot, rep, close_bits);
                    scatter_f(slots.len, slot, len2, close_bits);
                    count = vf_add(count, vf_blend(close, one, zero));
                }
                len = vf_blend(start, one, vf_blend(close, zero, len2));
                first = vf_blend(start, v, first);
                if (need_last) last = vf_blend(start, v, last2);
                if (need_sum) sum = vf_blend(start, v, sum2);
                if (use_g) first_g = vf_blend(start, g, first_g);
            }
            /* Pass 3: compose slot s of every lane that has one. */
            unsigned stopped = 0;   /* lanes terminated in this block */
            uint64_t composed = 0;
            int stop_slot[SC_W];
            for (int s = 0;; s++) {
                unsigned todo = m_bits(vf_le(vf_set1((float)(s + 1)), count)) & ~stopped;
                if (!todo) break;
                vf rgb[3];
                vf alpha = classify(&cl, vf_load(slots.rep + s * SC_W), rgb);
                vf sa = segment_alpha(alpha, vf_load(slots.len + s * SC_W), max_len);
                packet_over(&p, vf_blend(m_from_bits(todo), sa, zero), rgb);
                composed += popcount(todo);
                unsigned now = todo & m_bits(vf_ge(p.a, early_stop));
                for (unsigned b = now; b; b &= b - 1) stop_slot[__builtin_ctz(b)] = s;
                stopped |= now;
            }
            uint64_t samples = (uint64_t)steps * popcount(live_bits);
            /* A terminated lane took its samples up to the one that
             * closed its segment stop_slot (the close of that index). */
            for (unsigned b = stopped; b; b &= b - 1) {
                int l = __builtin_ctz(b), seen = 0, j = 0;
                for (; j < steps; j++)
                    if ((closes[j] >> l & 1u) && seen++ == stop_slot[l]) break;
                samples -= (uint64_t)(steps - (j + 1));
            }
            cnt->samples += samples;
            if (use_g) cnt->gradient_samples += 6 * samples;
            cnt->tf_lookups += composed;
            cnt->composites += composed;
            events |= stopped;
        }
        packet_store(&p, &L);
        vf_store(L.len, len);
        vf_store(L.sum, sum);
        vf_store(L.first, first);
        vf_store(L.last, last);
        vf_store(L.first_g, first_g);
        for (; events; events &= events - 1)
            lane_event(job, &L, __builtin_ctz(events), &q, cnt);
    }
}

/* --- Exported -------------------------------------------------------------- */

void SC_FN(sc_rays_setup)(const sc_render_job *job, const uint32_t x[SC_SETUP],
                          const uint32_t y[SC_SETUP], sc_ray_span span[SC_SETUP],
                          int hit[SC_SETUP])
{
    ray_batch batch;
    rays_setup(job, x, y, span, hit, &batch);
}

void SC_FN(sc_render_tile)(const sc_render_job *job, uint32_t x0, uint32_t y0,
                           uint32_t x1, uint32_t y1, sc_counters *k)
{
    if (!volume_fits(job->volume)) {
        sc_render_tile_scalar(job, x0, y0, x1, y1, k);
        return;
    }
    switch (job->params.method) {
    case SEGCAST_TRC:
    case SEGCAST_SRC_FIXED: render_trc_fixed(job, x0, y0, x1, y1, k); break;
    case SEGCAST_SRC: render_src_blocks(job, x0, y0, x1, y1, k); break;
    }
}

/* The samples TRC takes, summed per pixel in lattice order (float), in
 * packets like the renderer: the bound of `make bench`. */
void SC_FN(sc_sample_tile)(const sc_render_job *job, uint32_t x0, uint32_t y0,
                           uint32_t x1, uint32_t y1, sc_counters *k)
{
    if (!volume_fits(job->volume)) {
        sc_sample_tile_scalar(job, x0, y0, x1, y1, k);
        return;
    }
    /* The same lanes without skipping, termination or composition. */
    sc_render_job plain = *job;
    plain.accel = NULL;
    vol_access va;
    vol_access_init(&va, job->volume);
    const vf one = vf_set1(1.0f);
    lanes L;
    pixel_queue q;
    lanes_start(&plain, &L, &q, x0, y0, x1, y1, 1, k);
    while (L.live) {
        packet p;
        packet_load(&p, &L);
        const vm live = m_from_bits(L.live);
        uint64_t steps = 0;
        unsigned events;
        for (;;) {
            vf s[3];
            packet_position(&p, s);
            p.c[0] = vf_add(p.c[0], sample(&va, p.anchor, s));
            p.j = vf_add(p.j, one);
            steps++;
            events = m_bits(m_and(live, vf_gt(p.j, p.jstop)));
            if (events) break;
        }
        packet_store(&p, &L);
        k->samples += steps * popcount(L.live);
        for (; events; events &= events - 1)
            lane_event(&plain, &L, __builtin_ctz(events), &q, k);
    }
}
