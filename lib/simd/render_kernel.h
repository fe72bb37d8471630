/*
 * render_kernel.h -- the SIMD ray caster, written once for every ISA.
 *
 * Included at the end of lib/simd/render_ISA.c after that file defined SC_W
 * (lanes), SC_FN (the name suffix of the exported functions), the vector
 * types vd (SC_W doubles), vf (SC_W floats), vi (SC_W int32), the lane masks
 * vmd and vmf, and the primitives used below (vd_add, pairs_u8, ...).  Each
 * ISA file is its own translation unit, so everything here is static.
 *
 * Bit for bit the scalar path.  Every lane performs exactly the operations
 * of sample.c and compose.h on its ray, in the same order and precision
 * (no FMA: the scalar code is compiled in ISO C mode, which does not
 * contract either): positions origin + (k dt) dir in double, the clamp and
 * floor of axis_cell, float lerps x then y then z, sc_classify's lookup,
 * the Horner sum of sc_segment_alpha and eq. 2 / eq. 9 in double.  So the
 * images and every counter equal the scalar renderer's, which the tests
 * check with a tolerance of 0 where they can.
 *
 * Packets of rays.  A packet holds SC_W rays, one per lane, each at its own
 * lattice index k: lanes gather their voxels independently, so they need
 * not advance in lockstep.  The inner loop runs while no lane has an event
 * (the ray ends, terminates early, or its next sample lies in an empty
 * brick); then, in scalar code, the lanes with an event are continued
 * (empty space crossed by sc_accel_next) or finished, and a finished lane
 * takes the tile's next pixel at once.  So lanes stay busy until the tile
 * runs out of rays.  Empty bricks are found with one gather per step from
 * accel.c's brick table, which costs less than walking the visible runs
 * brick by brick (sc_accel_run_end): on ch2-anterior skipping saves 23 %
 * of the AVX-512 time this way against 9 % with the walk.
 *
 * Adaptive SRC: packets, or vectors along one ray?  Segments end at
 * different samples in different rays, so in packets that composite as
 * they scan, a classification and composition step runs whenever any lane
 * closes a segment -- on ch2-anterior (S = 3, M = 3: 1.77 samples per
 * segment, so 4.5 of 8 lanes close one per step) in nearly every step,
 * masked, which made SRC slower than TRC.  Along one ray the vector is
 * always full of that ray's samples, but the scan, the classification and
 * the double accumulation are scalar and serial (1.8-2.1x slower than
 * packets).  So adaptive SRC runs in packets with the sampling, the
 * segment scan and the composition decoupled (render_src_blocks): the
 * closed segments of a block of samples are composited slot by slot, on
 * nearly full vectors.  What that can gain is bounded by Amdahl's law:
 * SRC keeps all of TRC's samples and 56 % of its classifications on
 * ch2-anterior, and the sampling part (trilinear gathers, brick tests,
 * empty-space events) is about 60 % of TRC's time on AVX-512, so SRC
 * cannot be much more than ~1.2x faster than TRC there.
 * -DSRC_ALONG_RAY=1 builds the along-the-ray variant for measurement.
 */
#include "compose.h"

#include <math.h>
#include <string.h>

/* The per-sample functions must be inlined into the loops, whatever the
 * compiler thinks of their size (and their little loops are unrolled,
 * SC_UNROLL in simd.h). */
#define SC_INLINE static inline __attribute__((always_inline))

/* --- Volume access -------------------------------------------------------- */

typedef struct vol_access {
    const void *data;
    segcast_dtype type;
    vd last[3];      /* n - 1: the clamp of positions */
    vd cell_max[3];  /* n - 2: the highest cell */
    vd stride_y, stride_z; /* nx, nx ny: exact in double */
    vi row, plane;   /* the same as 32-bit element offsets */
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
    for (int a = 0; a < 3; a++) {
        va->last[a] = vd_set1((double)(v->dims[a] - 1));
        va->cell_max[a] = vd_set1((double)(v->dims[a] - 2));
    }
    va->stride_y = vd_set1((double)v->dims[0]);
    va->stride_z = vd_set1((double)(v->dims[0] * v->dims[1]));
    va->row = vi_set1((int32_t)v->dims[0]);
    va->plane = vi_set1((int32_t)(v->dims[0] * v->dims[1]));
}

/* sample.c's axis_cell: clamp into [0, n - 1] (NaN to 0: max returns its
 * second operand), floor, at most n - 2; the upper weight in float. */
SC_INLINE vd axis_cell(vd x, vd last, vd cell_max, vf *w)
{
    x = vd_min(vd_max(x, vd_set1(0.0)), last);
    vd f = vd_min(vd_floor_nonneg(x), cell_max);
    *w = vd_to_vf(vd_sub(x, f));
    return f;
}

SC_INLINE vf lerp(vf a, vf b, vf w) { return vf_add(a, vf_mul(w, vf_sub(b, a))); }

/* SC_TRILINEAR's lerps: along x, then y, then z. */
SC_INLINE vf trilinear(vf c000, vf c100, vf c010, vf c110, vf c001, vf c101, vf c011,
                       vf c111, vf wx, vf wy, vf wz)
{
    vf c00 = lerp(c000, c100, wx), c10 = lerp(c010, c110, wx);
    vf c01 = lerp(c001, c101, wx), c11 = lerp(c011, c111, wx);
    vf c0 = lerp(c00, c10, wy), c1 = lerp(c01, c11, wy);
    return lerp(c0, c1, wz);
}

/* The cells (lower voxels, as doubles) of SC_W points and their weights. */
typedef struct cells {
    vd f[3];
    vf w[3];
} cells;

SC_INLINE void cells_at(const vol_access *va, vd x, vd y, vd z, cells *c)
{
    c->f[0] = axis_cell(x, va->last[0], va->cell_max[0], &c->w[0]);
    c->f[1] = axis_cell(y, va->last[1], va->cell_max[1], &c->w[1]);
    c->f[2] = axis_cell(z, va->last[2], va->cell_max[2], &c->w[2]);
}

/* sc_sample_trilinear of the points of c. */
SC_INLINE vf sample_cells(const vol_access *va, const cells *c)
{
    const vf wx = c->w[0], wy = c->w[1], wz = c->w[2];
    vi o00 = vd_to_vi(vd_add(c->f[0], vd_add(vd_mul(c->f[1], va->stride_y),
                                             vd_mul(c->f[2], va->stride_z))));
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

/* sc_sample_trilinear at SC_W points. */
SC_INLINE vf sample(const vol_access *va, vd x, vd y, vd z)
{
    cells c;
    cells_at(va, x, y, z, &c);
    return sample_cells(va, &c);
}

/* --- Empty bricks ---------------------------------------------------------- */

/* accel.c's brick table (sc_accel_get_bricks), tested per sample: a lane
 * whose sample lies in an empty brick leaves the inner loop before it is
 * taken, and settle() skips the run with sc_accel_next. */
typedef struct brick_access {
    const uint8_t *empty;
    vd scale;        /* 2^-log2_size: exact, so floor(cell * scale) is the brick */
    vd stride_y, stride_z;
} brick_access;

/* NULL when the job skips nothing. */
static const brick_access *brick_access_init(brick_access *ba, const sc_render_job *job)
{
    if (!job->accel) return NULL;
    sc_accel_bricks b;
    sc_accel_get_bricks(job, &b);
    ba->empty = b.empty;
    ba->scale = vd_set1(1.0 / (double)(1u << b.log2_size));
    ba->stride_y = vd_set1((double)b.bricks[0]);
    ba->stride_z = vd_set1((double)(b.bricks[0] * b.bricks[1]));
    return ba;
}

/* Bit l: lane l's point lies in an empty brick. */
SC_INLINE unsigned empty_bits(const brick_access *ba, const cells *c)
{
    vd b[3];
    SC_UNROLL
    for (int a = 0; a < 3; a++) b[a] = vd_floor_nonneg(vd_mul(c->f[a], ba->scale));
    vi index = vd_to_vi(vd_add(b[0], vd_add(vd_mul(b[1], ba->stride_y),
                                            vd_mul(b[2], ba->stride_z))));
    return vi_nonzero_bits(gather_bytes(ba->empty, index));
}

/* sc_gradient_magnitude: central differences one voxel apart. */
SC_INLINE vf gradient(const vol_access *va, vd x, vd y, vd z)
{
    const vd one = vd_set1(1.0);
    const vf half = vf_set1(0.5f);
    vf gx = vf_mul(half, vf_sub(sample(va, vd_add(x, one), y, z),
                                sample(va, vd_sub(x, one), y, z)));
    vf gy = vf_mul(half, vf_sub(sample(va, x, vd_add(y, one), z),
                                sample(va, x, vd_sub(y, one), z)));
    vf gz = vf_mul(half, vf_sub(sample(va, x, y, vd_add(z, one)),
                                sample(va, x, y, vd_sub(z, one))));
    return vf_sqrt(vf_add(vf_add(vf_mul(gx, gx), vf_mul(gy, gy)), vf_mul(gz, gz)));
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
        vmf nan = vf_isnan(v);
        const vf zero = vf_zero();
        SC_UNROLL
        for (int c = 0; c < 3; c++) rgb[c] = vf_blend(nan, zero, rgb[c]);
        alpha = vf_blend(nan, zero, alpha);
    }
    return alpha;
}

/* sc_segment_alpha for per-lane lengths n (1 <= n <= max_n): the Horner
 * sum W = 1 + q (1 + q (...)), q = 1 - alpha, in double (eq. 7); lanes
 * with n > 16 take the closed form, as the scalar code does. */
SC_INLINE vd segment_alpha(vf alpha_f, vd n, uint32_t max_n)
{
    vd alpha = vf_to_vd(alpha_f);
    vd q = vd_sub(vd_set1(1.0), alpha), w = vd_set1(1.0);
    /* A constant bound, so that the loop unrolls and i becomes an
     * immediate; max_n stops it early. */
    SC_UNROLL
    for (uint32_t i = 1; i < 16; i++) {
        if (i >= max_n) break;
        w = vd_blend(vd_gt(n, vd_set1((double)i)), vd_add(vd_set1(1.0), vd_mul(q, w)), w);
    }
    vd sa = vd_mul(alpha, w);
    if (max_n > 16) {
        double a_l[SC_W], n_l[SC_W], sa_l[SC_W];
        vd_store(a_l, alpha);
        vd_store(n_l, n);
        vd_store(sa_l, sa);
        for (int l = 0; l < SC_W; l++)
            if (n_l[l] > 16.0) sa_l[l] = segcast_segment_opacity(a_l[l], n_l[l]);
        sa = vd_load(sa_l);
    }
    return sa;
}

/* --- Rays in lanes ---------------------------------------------------------- */

/* The state of SC_W rays between inner loops (the vectors live in
 * registers inside them).  Lanes without a ray sit at the origin with a
 * zero direction, so their (ignored) samples read voxel 0. */
typedef struct lanes {
    double o[3][SC_W], d[3][SC_W];
    double k[SC_W], kstop[SC_W], k1p1[SC_W];
    double c[3][SC_W], a[SC_W];
    double len[SC_W], sum[SC_W];          /* adaptive SRC's open segment */
    float first[SC_W], last[SC_W], first_g[SC_W];
    int done[SC_W];
    sc_ray_span span[SC_W];
    uint32_t px[SC_W], py[SC_W];
    unsigned live;                        /* bit l: lane l has a ray */
    int sums_only;                        /* the sampling benchmark */
} lanes;

/* The pixels of a tile, row by row. */
typedef struct pixel_queue {
    uint32_t x0, x1, y1, x, y;
} pixel_queue;

static void lane_to_ray(const lanes *L, int l, sc_ray *ray)
{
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
    for (int c = 0; c < 3; c++) L->c[c][l] = ray->c[c];
    L->a[l] = ray->a;
    L->done[l] = ray->done;
    L->len[l] = (double)ray->len;
    L->first[l] = ray->first;
    L->first_g[l] = ray->first_gradient;
    L->last[l] = ray->last;
    L->sum[l] = ray->sum;
}

/* Brings a ray at lattice index *k to a point it samples, the way the
 * scalar loops of render_scalar.c treat empty space (sc_accel_next's
 * contract per method, the same counting), and sets *kstop to k1 or, with
 * want_run_end, to the last index before the next empty brick.  Returns 0
 * when the ray has ended (past k1, or terminated by closing its
 * segment). */
static int settle(const sc_render_job *job, const sc_ray_span *span, sc_ray *ray,
                  int64_t *k, int64_t *kstop, int want_run_end, sc_counters *cnt)
{
    int64_t at = *k;
    *kstop = span->k1;
    if (at > span->k1) return 0;
    if (!job->accel) return 1;
    int64_t next = sc_accel_next(job, span, at);
    if (job->params.method == SEGCAST_SRC_FIXED) {
        /* Jump to the first segment start at or after next, which may be
         * empty too. */
        const int64_t n = job->params.fixed_length;
        while (next > at) {
            int64_t jump = span->k0 + (next - span->k0 + n - 1) / n * n;
            int64_t end = jump <= span->k1 ? jump : span->k1 + 1;
            cnt->skipped_samples += (uint64_t)(end - at);
            at = jump;
            if (at > span->k1) break;
            next = sc_accel_next(job, span, at);
        }
    } else if (next > at) {
        cnt->skipped_samples += (uint64_t)(next - at);
        /* A skipped run ends the open segment of adaptive SRC. */
        if (job->params.method == SEGCAST_SRC && ray->len > 0 &&
            sc_src_close(ray, &job->params, cnt)) {
            *k = next;
            return 0;
        }
        at = next;
    }
    *k = at;
    if (at > span->k1) return 0;
    if (want_run_end) *kstop = sc_accel_run_end(job, span, at) - 1;
    return 1;
}

/* settle() on lane l. */
static int lane_settle(const sc_render_job *job, lanes *L, int l, sc_counters *cnt)
{
    sc_ray ray;
    lane_to_ray(L, l, &ray);
    int64_t k = (int64_t)L->k[l], kstop = k;
    /* The packets test bricks per sample: no run end needed. */
    int on = settle(job, &L->span[l], &ray, &k, &kstop, 0, cnt);
    ray_to_lane(&ray, L, l);
    L->k[l] = (double)k;
    L->kstop[l] = (double)kstop;
    return on;
}

/* Writes lane l's pixel (closing an open segment first). */
static void lane_output(const sc_render_job *job, lanes *L, int l, sc_counters *cnt)
{
    if (L->sums_only) { /* a ray without samples sums to 0 */
        float *out = job->rgba + 4 * ((size_t)L->py[l] * job->width + L->px[l]);
        out[0] = out[1] = out[2] = out[3] = 0.0f;
        return;
    }
    sc_ray ray;
    lane_to_ray(L, l, &ray);
    sc_ray_finish(&ray, &job->params, cnt);
    sc_ray_output(&ray, &job->params, job->rgba + 4 * ((size_t)L->py[l] * job->width + L->px[l]));
}

static void lane_idle(lanes *L, int l)
{
    for (int a = 0; a < 3; a++) L->o[a][l] = L->d[a][l] = 0.0;
    L->k[l] = 0.0;
    L->kstop[l] = L->k1p1[l] = 0.0;
    L->live &= ~(1u << l);
}

/* Gives lane l the tile's next ray that has a sample to take; pixels
 * without one are written on the way.  Leaves the lane idle at the end. */
static void lane_refill(const sc_render_job *job, lanes *L, int l, pixel_queue *q,
                        sc_counters *cnt)
{
    while (q->y < q->y1) {
        uint32_t x = q->x, y = q->y;
        if (++q->x == q->x1) {
            q->x = q->x0;
            q->y++;
        }
        cnt->rays++;
        sc_ray_span *span = &L->span[l];
        sc_ray ray;
        sc_ray_start(&ray);
        ray_to_lane(&ray, L, l);
        L->px[l] = x;
        L->py[l] = y;
        if (sc_job_ray(job, x, y, span)) {
            for (int a = 0; a < 3; a++) {
                L->o[a][l] = span->origin[a];
                L->d[a][l] = span->dir[a];
            }
            L->k[l] = (double)span->k0;
            L->k1p1[l] = (double)span->k1 + 1.0;
            if (lane_settle(job, L, l, cnt)) {
                L->live |= 1u << l;
                return;
            }
        }
        lane_output(job, L, l, cnt);
    }
    lane_idle(L, l);
}

static void lanes_start(const sc_render_job *job, lanes *L, pixel_queue *q,
                        uint32_t x0, uint32_t y0, uint32_t x1, uint32_t y1,
                        int sums_only, sc_counters *cnt)
{
    memset(L, 0, sizeof *L);
    L->sums_only = sums_only;
    q->x0 = x0;
    q->x1 = x1;
    q->y1 = y1;
    q->x = x0;
    q->y = y0;
    for (int l = 0; l < SC_W; l++) lane_refill(job, L, l, q, cnt);
}

/* Lane l had an event in the inner loop: it terminated, passed its stop
 * index (k1), or its next sample lies in an empty brick.  Continue it
 * across empty space, or finish it and give the lane the next ray. */
static void lane_event(const sc_render_job *job, lanes *L, int l, pixel_queue *q,
                       sc_counters *cnt)
{
    if (L->a[l] >= job->params.early_stop) {
        L->done[l] = 1;
        cnt->terminated_rays++;
    } else if (lane_settle(job, L, l, cnt)) {
        return;
    }
    lane_output(job, L, l, cnt);
    lane_refill(job, L, l, q, cnt);
}

static unsigned popcount(unsigned bits) { return (unsigned)__builtin_popcount(bits); }

/* The vectors of a packet that all methods use. */
typedef struct packet {
    vd o[3], d[3], k, kstop, k1p1, c[3], a;
} packet;

static inline void packet_load(packet *p, const lanes *L)
{
    for (int a = 0; a < 3; a++) {
        p->o[a] = vd_load(L->o[a]);
        p->d[a] = vd_load(L->d[a]);
        p->c[a] = vd_load(L->c[a]);
    }
    p->k = vd_load(L->k);
    p->kstop = vd_load(L->kstop);
    p->k1p1 = vd_load(L->k1p1);
    p->a = vd_load(L->a);
}

/* Only what the inner loops change. */
static inline void packet_store(const packet *p, lanes *L)
{
    for (int a = 0; a < 3; a++) vd_store(L->c[a], p->c[a]);
    vd_store(L->k, p->k);
    vd_store(L->a, p->a);
}

/* The lattice positions of the packet's current indices. */
static inline void packet_position(const packet *p, vd dt, vd pos[3])
{
    vd t = vd_mul(p->k, dt);
    SC_UNROLL
    for (int a = 0; a < 3; a++) pos[a] = vd_add(p->o[a], vd_mul(t, p->d[a]));
}

/* Eq. 2 / eq. 9: C += (1 - A) SA rgb, A += (1 - A) SA. */
static inline void packet_over(packet *p, vd sa, const vf rgb[3])
{
    vd w = vd_mul(vd_sub(vd_set1(1.0), p->a), sa);
    SC_UNROLL
    for (int c = 0; c < 3; c++) p->c[c] = vd_add(p->c[c], vd_mul(w, vf_to_vd(rgb[c])));
    p->a = vd_add(p->a, w);
}

/* --- TRC and fixed SRC ------------------------------------------------------ */

/* TRC (eq. 2) and fixed SRC (eq. 7-9 with W(alpha, len), one sample per
 * segment of n, at lattice stride n): the same loop with a stride. */
static void render_trc_fixed(const sc_render_job *job, uint32_t x0, uint32_t y0,
                             uint32_t x1, uint32_t y1, sc_counters *cnt)
{
    const int fixed = job->params.method == SEGCAST_SRC_FIXED;
    const uint32_t n = fixed ? job->params.fixed_length : 1;
    vol_access va;
    vol_access_init(&va, job->volume);
    classifier cl;
    classifier_init(&cl, &job->table, job->volume);
    const vd dt = vd_set1(job->dt), stride = vd_set1((double)n);
    const vd early_stop = vd_set1(job->params.early_stop);
    brick_access bricks;
    const brick_access *ba = brick_access_init(&bricks, job);
    lanes L;
    pixel_queue q;
    lanes_start(job, &L, &q, x0, y0, x1, y1, 0, cnt);
    while (L.live) {
        packet p;
        packet_load(&p, &L);
        const vmd live = md_from_bits(L.live);
        uint64_t steps = 0;
        unsigned events;
        for (;;) {
            vd pos[3];
            packet_position(&p, dt, pos);
            cells c;
            cells_at(&va, pos[0], pos[1], pos[2], &c);
            if (ba) {
                /* Lanes in empty space leave before they sample. */
                events = empty_bits(ba, &c) & L.live;
                if (events) break;
            }
            vf v = sample_cells(&va, &c);
            vf rgb[3];
            vf alpha = classify(&cl, v, rgb);
            vd sa = fixed ? segment_alpha(alpha, vd_min(stride, vd_sub(p.k1p1, p.k)), n)
                          : vf_to_vd(alpha);
            packet_over(&p, sa, rgb);
            p.k = vd_add(p.k, stride);
            steps++;
            events = md_bits(md_and(live, md_or(vd_ge(p.a, early_stop),
                                                vd_gt(p.k, p.kstop))));
            if (events) break;
        }
        packet_store(&p, &L);
        uint64_t work = steps * popcount(L.live);
        cnt->samples += work;
        cnt->tf_lookups += work;
        cnt->composites += work;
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
 * lanes that close nothing at the last step (scatter_segment). */
typedef struct segment_slots {
    float rep[(SRC_BLOCK + 1) * SC_W];   /* the representative value */
    double len[(SRC_BLOCK + 1) * SC_W];  /* its number of samples */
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
SC_INLINE void scatter_d(double *base, vi index, vd v, unsigned bits)
{
    int32_t at[SC_W];
    double x[SC_W];
    (void)bits;
    vi_store(at, index);
    vd_store(x, v);
    SC_UNROLL
    for (int l = 0; l < SC_W; l++) base[at[l]] = x[l];
}
#endif

/* Adaptive SRC with sampling, segment scan and composition decoupled.  In
 * packets, segments end at different samples in different lanes, so a
 * per-step composition would run masked at almost every step (see the
 * top).  Here the packet's work is split into three passes over a block of
 * up to SRC_BLOCK lattice steps:
 *   1. sample: every lane takes the block's samples (and gradients) into a
 *      buffer; the block ends early where any lane has an event (its next
 *      sample lies in an empty brick, or it passed k1), as the packet loop
 *      ends, so every live lane takes exactly the block's samples;
 *   2. scan: sc_src_push's segment logic across lanes on the buffer; each
 *      closed segment (representative value, length) goes to its lane's
 *      next slot; the open segment carries over to the next block;
 *   3. compose: slot s of every lane at once -- classification, eq. 7's
 *      segment opacity and eq. 9 -- on full vectors but for lanes with
 *      fewer segments; a lane stops at the segment that terminates it.
 * Each ray sees the very operations of compose.h in the same order, so the
 * result is the scalar one bit for bit.  Statistics too: a lane that
 * terminates inside a block counts only the samples up to the one that
 * closed its last segment, as sc_src_push would have taken them; the rest
 * of its block (at most SRC_BLOCK - 1 samples) was read but is not counted
 * (segcast.h, stats.samples). */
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
    const vd dt = vd_set1(job->dt), one = vd_set1(1.0), zero = vd_set1(0.0);
    const vd early_stop = vd_set1(pp->early_stop), max_len_d = vd_set1((double)max_len);
    const vf similarity = vf_set1(pp->similarity);
    const vf g_similarity = vf_set1(pp->gradient_similarity);
    const vf one_f = vf_set1(1.0f), lanes_f = vf_set1((float)SC_W);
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
    while (L.live) {
        packet p;
        packet_load(&p, &L);
        vd len = vd_load(L.len), sum = vd_load(L.sum);
        vf first = vf_load(L.first), last = vf_load(L.last), first_g = vf_load(L.first_g);
        const unsigned live_bits = L.live;
        const vmd live = md_from_bits(live_bits);
        unsigned events = 0;
        while (!events) {
            /* Pass 1: sample. */
            int steps = 0;
            while (steps < SRC_BLOCK) {
                vd pos[3];
                packet_position(&p, dt, pos);
                cells c;
                cells_at(&va, pos[0], pos[1], pos[2], &c);
                if (ba) {
                    /* Lanes in empty space leave before they sample. */
                    events = empty_bits(ba, &c) & live_bits;
                    if (events) break;
                }
                vf_store(values[steps], sample_cells(&va, &c));
                if (use_g) vf_store(grads[steps], gradient(&va, pos[0], pos[1], pos[2]));
                p.k = vd_add(p.k, one);
                steps++;
                events = md_bits(md_and(live, vd_gt(p.k, p.kstop)));
                if (events) break;
            }
            /* Pass 2: scan, sc_src_push in every lane: each lane extends,
             * closes or opens its own segment; a closed one goes to the
             * lane's next slot instead of being composited here. */
            vf count = vf_zero(); /* closed segments per lane */
            for (int j = 0; j < steps; j++) {
                vf v = vf_load(values[j]);
                vf g = use_g ? vf_load(grads[j]) : vf_zero();
                vd v_d = need_sum ? vf_to_vd(v) : zero;
                vd len2, sum2;
                vf last2;
                vmd close, start;
                if (max_len <= 1) {
                    len2 = one;
                    last2 = v;
                    sum2 = v_d;
                    first = v;
                    close = live;
                    start = md_from_bits(0);
                } else {
                    vmd open = vd_gt(len, zero);
                    vmf similar_f = vf_le(vf_abs(vf_sub(v, first)), similarity);
                    if (use_g)
                        similar_f = md_to_mf(md_and(mf_to_md(similar_f),
                            mf_to_md(vf_le(vf_abs(vf_sub(g, first_g)), g_similarity))));
                    vmd similar = mf_to_md(similar_f);
                    vmd extend = md_and(open, similar), broken = md_andnot(similar, open);
                    len2 = vd_blend(extend, vd_add(len, one), len);
                    last2 = need_last ? vf_blend(md_to_mf(extend), v, last) : last;
                    sum2 = need_sum ? vd_blend(extend, vd_add(sum, v_d), sum) : sum;
                    close = md_and(live, md_or(broken, md_and(extend, vd_ge(len2, max_len_d))));
                    start = md_or(broken, md_not(open));
                }
                unsigned close_bits = md_bits(close);
                closes[j] = close_bits;
                if (close_bits) {
                    vf rep;
                    switch (pp->representative) {
                    case SEGCAST_REP_FIRST: rep = first; break;
                    case SEGCAST_REP_MEAN: rep = vd_to_vf(vd_div(sum2, len2)); break;
                    default: rep = last2; break;
                    }
                    vi slot = vf_to_vi(vf_add(vf_mul(count, lanes_f), ramp));
                    scatter_f(slots.rep, slot, rep, close_bits);
                    scatter_d(slots.len, slot, len2, close_bits);
                    count = vf_add(count, vf_blend(md_to_mf(close), one_f, vf_zero()));
                }
                len = vd_blend(start, one, vd_blend(close, zero, len2));
                vmf start_f = md_to_mf(start);
                first = vf_blend(start_f, v, first);
                if (need_last) last = vf_blend(start_f, v, last2);
                if (need_sum) sum = vd_blend(start, v_d, sum2);
                if (use_g) first_g = vf_blend(start_f, vf_load(grads[j]), first_g);
            }
            /* Pass 3: compose slot s of every lane that has one. */
            unsigned stopped = 0;   /* lanes terminated in this block */
            uint64_t composed = 0;
            int stop_slot[SC_W];
            for (int s = 0;; s++) {
                unsigned todo = mf_bits(vf_le(vf_set1((float)(s + 1)), count)) & ~stopped;
                if (!todo) break;
                vf rgb[3];
                vf alpha = classify(&cl, vf_load(slots.rep + s * SC_W), rgb);
                vd sa = segment_alpha(alpha, vd_load(slots.len + s * SC_W), max_len);
                packet_over(&p, vd_blend(md_from_bits(todo), sa, zero), rgb);
                composed += popcount(todo);
                unsigned now = todo & md_bits(vd_ge(p.a, early_stop));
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
        vd_store(L.len, len);
        vd_store(L.sum, sum);
        vf_store(L.first, first);
        vf_store(L.last, last);
        vf_store(L.first_g, first_g);
        for (; events; events &= events - 1)
            lane_event(job, &L, __builtin_ctz(events), &q, cnt);
    }
}

/* --- Adaptive SRC along one ray --------------------------------------------- */

/* SC_W consecutive lattice samples of one ray per vector; the scalar
 * composer of compose.h consumes them one by one. */
/* flatten: the composer's functions and settle() inline, so that the ray
 * stays in registers. */
__attribute__((flatten))
static void render_src_along(const sc_render_job *job, uint32_t x0, uint32_t y0,
                             uint32_t x1, uint32_t y1, sc_counters *cnt)
{
    const sc_compose_params *pp = &job->params;
    const int use_g = pp->use_gradient;
    vol_access va;
    vol_access_init(&va, job->volume);
    const vd dt = vd_set1(job->dt);
    double ramp_l[SC_W];
    for (int l = 0; l < SC_W; l++) ramp_l[l] = (double)l;
    const vd ramp = vd_load(ramp_l);
    float v_l[SC_W], g_l[SC_W];
    for (uint32_t y = y0; y < y1; y++) {
        for (uint32_t x = x0; x < x1; x++) {
            sc_ray ray;
            sc_ray_start(&ray);
            sc_ray_span span;
            cnt->rays++;
            int64_t k = 0, kstop = 0;
            int on = sc_job_ray(job, x, y, &span);
            if (on) {
                k = span.k0;
                on = settle(job, &span, &ray, &k, &kstop, 1, cnt);
            }
            vd o[3], d[3];
            for (int a = 0; a < 3; a++) {
                o[a] = vd_set1(span.origin[a]);
                d[a] = vd_set1(span.dir[a]);
            }
            while (on) {
                vd t = vd_mul(vd_add(vd_set1((double)k), ramp), dt);
                vd pos[3];
                SC_UNROLL
                for (int a = 0; a < 3; a++) pos[a] = vd_add(o[a], vd_mul(t, d[a]));
                vf_store(v_l, sample(&va, pos[0], pos[1], pos[2]));
                if (use_g) vf_store(g_l, gradient(&va, pos[0], pos[1], pos[2]));
                int64_t count = kstop - k + 1 < SC_W ? kstop - k + 1 : SC_W;
                for (int64_t i = 0; i < count; i++) {
                    cnt->samples++;
                    if (use_g) cnt->gradient_samples += 6;
                    if (sc_src_push(&ray, pp, v_l[i], use_g ? g_l[i] : 0.0f, cnt)) {
                        on = 0;
                        break;
                    }
                }
                if (!on) break;
                k += count;
                if (k > kstop) on = settle(job, &span, &ray, &k, &kstop, 1, cnt);
            }
            sc_ray_finish(&ray, pp, cnt);
            sc_ray_output(&ray, pp, job->rgba + 4 * ((size_t)y * job->width + x));
        }
    }
}

/* --- Exported -------------------------------------------------------------- */

/* Adaptive SRC: along one ray (1) or in packets (0); see the top. */
#ifndef SRC_ALONG_RAY
#define SRC_ALONG_RAY 0
#endif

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
    case SEGCAST_SRC:
        if (SRC_ALONG_RAY) render_src_along(job, x0, y0, x1, y1, k);
        else render_src_blocks(job, x0, y0, x1, y1, k);
        break;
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
    const vd dt = vd_set1(job->dt), one = vd_set1(1.0);
    lanes L;
    pixel_queue q;
    float sum_l[SC_W] = {0};
    lanes_start(&plain, &L, &q, x0, y0, x1, y1, 1, k);
    while (L.live) {
        packet p;
        packet_load(&p, &L);
        vf sum = vf_load(sum_l);
        const vmd live = md_from_bits(L.live);
        uint64_t steps = 0;
        vmd event;
        for (;;) {
            vd pos[3];
            packet_position(&p, dt, pos);
            sum = vf_add(sum, sample(&va, pos[0], pos[1], pos[2]));
            p.k = vd_add(p.k, one);
            steps++;
            event = md_and(live, vd_gt(p.k, p.kstop));
            if (md_bits(event)) break;
        }
        vf_store(sum_l, sum);
        vd_store(L.k, p.k);
        k->samples += steps * popcount(L.live);
        for (unsigned bits = md_bits(event); bits; bits &= bits - 1) {
            int l = __builtin_ctz(bits);
            float *out = job->rgba + 4 * ((size_t)L.py[l] * job->width + L.px[l]);
            out[0] = sum_l[l];
            out[1] = out[2] = out[3] = 0.0f;
            sum_l[l] = 0.0f;
            lane_refill(&plain, &L, l, &q, k);
        }
    }
}
