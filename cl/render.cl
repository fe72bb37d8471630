/*
 * render.cl -- TRC, adaptive SRC and fixed SRC, one work-item per pixel.
 *
 * Every function here mirrors, operation for operation, its scalar CPU
 * counterpart, so that on a device with IEEE double (cl_khr_fp64) the image
 * and the work counters are those of the scalar path:
 *   ray geometry        lib/render.c      sc_job_ray, lattice_inside
 *   lattice positions   lib/render_scalar.c  lattice_position
 *   trilinear, gradient lib/sample.c      axis_cell, SC_TRILINEAR
 *   classify, compose   lib/compose.h     sc_classify ... sc_ray_output
 *   W(A, n), n > 16     lib/segment_weight.c  segcast_segment_opacity
 * Change them together.  Floating-point contraction is off (the host
 * compiles -std=c99, which does not contract either), and the gradient's
 * float square root goes through double, which OpenCL rounds correctly (in
 * float it allows 3 ulp).
 *
 * Empty-space skipping tests each lattice point's brick in lib/accel.c's
 * table (sc_accel_get_bricks: the brick of the sampler's cell), which is
 * what sc_accel_next answers point by point, and skips as internal.h says:
 * TRC passes the point, fixed SRC the segment that starts there, adaptive
 * SRC first closes its open segment.  So images and counters, skipped
 * samples included, stay the CPU's with skipping on.
 *
 * Build options (lib/opencl.c): SC_VOXEL, the OpenCL type of a voxel;
 * SC_VOXEL_PAIR, the integer type of two (render_packet.cl); SC_FP64, 1
 * when the device has cl_khr_fp64.  Without it positions and accumulators
 * are float: close to the CPU image (above 100 dB in the tests), not
 * bit-identical.
 */
#pragma OPENCL FP_CONTRACT OFF

#if SC_FP64
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
typedef double real;
typedef double4 real4;
#else
typedef float real;
typedef float4 real4;
#endif

typedef SC_VOXEL voxel;

/* segcast.h's enums, as the host passes them. */
#define SC_REP_LAST 0
#define SC_REP_FIRST 1
#define SC_REP_MEAN 2

/* lib/render.c */
#define SC_MAX_LATTICE 4503599627370496.0
#define SC_END_FIX_STEPS 8
/* The per-ray counters in the counters buffer (lib/opencl.c RAY_COUNTERS):
 * samples, gradient_samples, tf_lookups, composites, terminated, skipped. */
#define RAY_COUNTERS_CL 6
/* lib/segment_weight.c */
#define SC_SERIES_LIMIT 5e-6

/* What a render passes, gathered once per work-item. */
typedef struct sc_job {
    __global const voxel *volume;
    uint nx, ny, nz;
    __global const float4 *table;
    uint entries;
    float table_lo, table_scale, table_last;
    real4 eye, right, up, dir, spacing, box_lo, box_hi;
    int4 hi_closed;
    int perspective;
    real view_width, view_height, dt;
    uint width, height;
    float similarity, gradient_similarity;
    uint max_length, fixed_length;
    int use_gradient, representative;
    real early_stop;
    float4 background;
    /* accel.c's empty bricks; skipping == 0: none (empty is a dummy). */
    __global const uchar *empty;
    uint bricks_x, bricks_y, brick_log2;
    int skipping;
} sc_job;

/* The per-ray work counters (sc_counters less rays and skipped_samples). */
typedef struct sc_count {
    ulong samples, gradient_samples, tf_lookups, composites, terminated, skipped;
} sc_count;

/* compose.h's sc_ray. */
typedef struct sc_ray {
    real c0, c1, c2, a;
    int done;
    uint len;
    float first, first_gradient, last;
    real sum;
} sc_ray;

typedef struct sc_span {
    real o[3], d[3];
    long k0, k1;
} sc_span;

/* A float square root correctly rounded as in C: through double, whose 53
 * bits make the double rounding innocuous. */
#if SC_FP64
static inline float sqrt_f(float a) { return (float)sqrt((double)a); }
#else
static inline float sqrt_f(float a) { return sqrt(a); }
#endif

/* --- Geometry (render.c) --------------------------------------------------- */

static inline real axis_of(real4 v, int a)
{
    return a == 0 ? v.x : (a == 1 ? v.y : v.z);
}

static inline int closed_of(int4 v, int a)
{
    return a == 0 ? v.x : (a == 1 ? v.y : v.z);
}

static int lattice_inside(const sc_job *j, const sc_span *s, long k)
{
    real t = (real)k * j->dt;
    for (int a = 0; a < 3; a++) {
        real p = s->o[a] + t * s->d[a];
        real lo = axis_of(j->box_lo, a), hi = axis_of(j->box_hi, a);
        if (p < lo) return 0;
        if (closed_of(j->hi_closed, a) ? p > hi : p >= hi) return 0;
    }
    return 1;
}

static int job_ray(const sc_job *j, uint x, uint y, sc_span *s)
{
    real px = (((real)x + 0.5) / (real)j->width - 0.5) * j->view_width;
    real py = (0.5 - ((real)y + 0.5) / (real)j->height) * j->view_height;
    real o[3], d[3];
    for (int a = 0; a < 3; a++) {
        real e = axis_of(j->eye, a), r = axis_of(j->right, a), u = axis_of(j->up, a);
        real dir = axis_of(j->dir, a);
        if (!j->perspective) {
            o[a] = e + px * r + py * u;
            d[a] = dir;
        } else {
            o[a] = e;
            d[a] = dir + px * r + py * u;
        }
    }
    if (j->perspective) {
        real len = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        for (int a = 0; a < 3; a++) d[a] /= len;
    }
    for (int a = 0; a < 3; a++) {
        real sp = axis_of(j->spacing, a);
        s->o[a] = o[a] / sp;
        s->d[a] = d[a] / sp;
    }
    s->k0 = 0;
    s->k1 = -1;

    real t_enter = 0.0, t_exit = INFINITY;
    for (int a = 0; a < 3; a++) {
        real lo = axis_of(j->box_lo, a), hi = axis_of(j->box_hi, a);
        if (!(hi > lo)) return 0;
        real o_a = s->o[a], d_a = s->d[a];
        if (d_a == 0.0) {
            if (o_a < lo || o_a > hi) return 0;
            continue;
        }
        real t1 = (lo - o_a) / d_a, t2 = (hi - o_a) / d_a;
        if (t1 > t2) {
            real swap = t1;
            t1 = t2;
            t2 = swap;
        }
        if (t1 > t_enter) t_enter = t1;
        if (t2 < t_exit) t_exit = t2;
    }
    if (t_enter - t_exit > j->dt) return 0;
    real k_enter = ceil(t_enter / j->dt), k_exit = floor(t_exit / j->dt);
    if (!(k_exit < SC_MAX_LATTICE)) return 0;
    long k0 = (long)k_enter, k1 = (long)k_exit;
    for (int i = 0; i < SC_END_FIX_STEPS && k0 > 0 && lattice_inside(j, s, k0 - 1); i++) k0--;
    for (int i = 0; i < SC_END_FIX_STEPS && lattice_inside(j, s, k1 + 1); i++) k1++;
    for (int i = 0; i < SC_END_FIX_STEPS && k0 <= k1 && !lattice_inside(j, s, k0); i++) k0++;
    for (int i = 0; i < SC_END_FIX_STEPS && k1 >= k0 && !lattice_inside(j, s, k1); i++) k1--;
    s->k0 = k0;
    s->k1 = k1;
    return k1 >= k0;
}

/* render_scalar.c's lattice_position: from k directly, no drift. */
static inline void lattice_position(const sc_job *j, const sc_span *s, long k, real p[3])
{
    real t = (real)k * j->dt;
    p[0] = s->o[0] + t * s->d[0];
    p[1] = s->o[1] + t * s->d[1];
    p[2] = s->o[2] + t * s->d[2];
}

/* --- Sampling (sample.c) --------------------------------------------------- */

static inline void axis_cell(real x, uint n, ulong stride, ulong *i0, ulong *next, float *w)
{
    if (n == 1) {
        *i0 = 0;
        *next = 0;
        *w = 0.0f;
        return;
    }
    real last = (real)(n - 1);
    if (!(x >= 0.0)) x = 0.0;
    if (x > last) x = last;
    /* floor(x) for x >= 0, by truncation: PoCL's floor is a slow
     * software routine, the conversion one instruction. */
    ulong i = (ulong)x;
    real f = (real)i;
    if (f > last - 1.0) {
        f = last - 1.0;
        i = n - 2;
    }
    *i0 = i;
    *next = stride;
    *w = (float)(x - f);
}

static float sample_trilinear(const sc_job *j, real x, real y, real z)
{
    ulong nx = j->nx, ny = j->ny;
    ulong i, jj, k, ox, oy, oz;
    float wx, wy, wz;
    axis_cell(x, j->nx, 1, &i, &ox, &wx);
    axis_cell(y, j->ny, nx, &jj, &oy, &wy);
    axis_cell(z, j->nz, nx * ny, &k, &oz, &wz);
    __global const voxel *p = j->volume + (i + nx * (jj + ny * k));
    float c000 = (float)p[0], c100 = (float)p[ox];
    float c010 = (float)p[oy], c110 = (float)p[ox + oy];
    float c001 = (float)p[oz], c101 = (float)p[ox + oz];
    float c011 = (float)p[oy + oz];
    float c111 = (float)p[ox + oy + oz];
    float c00 = c000 + wx * (c100 - c000);
    float c10 = c010 + wx * (c110 - c010);
    float c01 = c001 + wx * (c101 - c001);
    float c11 = c011 + wx * (c111 - c011);
    float c0 = c00 + wy * (c10 - c00);
    float c1 = c01 + wy * (c11 - c01);
    return c0 + wz * (c1 - c0);
}

static float gradient_magnitude(const sc_job *j, real x, real y, real z)
{
    float gx = 0.5f * (sample_trilinear(j, x + 1.0, y, z) - sample_trilinear(j, x - 1.0, y, z));
    float gy = 0.5f * (sample_trilinear(j, x, y + 1.0, z) - sample_trilinear(j, x, y - 1.0, z));
    float gz = 0.5f * (sample_trilinear(j, x, y, z + 1.0) - sample_trilinear(j, x, y, z - 1.0));
    return sqrt_f(gx * gx + gy * gy + gz * gz);
}

/* Whether the sample at (x, y, z) lies in an empty brick: the brick of the
 * cell that sample_trilinear reads (sc_accel_get_bricks). */
static inline int point_empty(const sc_job *j, real x, real y, real z)
{
    ulong i, jj, k, unused;
    float w;
    axis_cell(x, j->nx, 1, &i, &unused, &w);
    axis_cell(y, j->ny, 1, &jj, &unused, &w);
    axis_cell(z, j->nz, 1, &k, &unused, &w);
    const uint b = j->brick_log2;
    return j->empty[(i >> b) + j->bricks_x * ((jj >> b) + (ulong)j->bricks_y * (k >> b))] != 0;
}

/* --- Classification and composition (compose.h) ---------------------------- */

static inline float classify(const sc_job *j, float v, float rgb[3])
{
    if (v != v) {
        rgb[0] = rgb[1] = rgb[2] = 0.0f;
        return 0.0f;
    }
    float f = (v - j->table_lo) * j->table_scale;
    if (f < 0.0f) f = 0.0f;
    if (f > j->table_last) f = j->table_last;
    uint i = (uint)f;
    if (i > j->entries - 2) i = j->entries - 2;
    float w = f - (float)i;
    float4 e0 = j->table[i], e1 = j->table[i + 1];
    rgb[0] = e0.x + w * (e1.x - e0.x);
    rgb[1] = e0.y + w * (e1.y - e0.y);
    rgb[2] = e0.z + w * (e1.z - e0.z);
    return e0.w + w * (e1.w - e0.w);
}

/* segment_weight.c: 1 - (1 - A)^n for long segments (n > 16).  expm1 and
 * log1p are the device's, so the last bits may differ from glibc's. */
static real segment_opacity(real alpha, real n)
{
    if (!(alpha >= 0.0 && alpha <= 1.0) || !(n >= 0.0) || isinf(n)) return NAN;
    if (n == 0.0 || alpha == 0.0) return 0.0;
    if (alpha == 1.0) return 1.0;
    if (n == 1.0) return alpha;
    real m = n > 3.0 ? n : 3.0;
    real sa;
    if (m * alpha <= SC_SERIES_LIMIT) {
        real w = n * (1.0 - (n - 1.0) / 2.0 * alpha * (1.0 - (n - 2.0) / 3.0 * alpha));
        real lo = n < 1.0 ? n : 1.0, hi = n < 1.0 ? 1.0 : n;
        w = w < lo ? lo : (w > hi ? hi : w);
        sa = alpha * w;
    } else {
        sa = -expm1(n * log1p(-alpha));
    }
    return sa < 0.0 ? 0.0 : (sa > 1.0 ? 1.0 : sa);
}

/* sc_segment_alpha: Horner for n <= 16 (exactly alpha at n = 1). */
static inline real segment_alpha(float alpha, uint n)
{
    if (n <= 16) {
        real q = 1.0 - (real)alpha, w = 1.0;
        for (uint i = 1; i < n; i++) w = 1.0 + q * w;
        return (real)alpha * w;
    }
    return segment_opacity((real)alpha, (real)n);
}

static inline int over(sc_ray *r, const float rgb[3], real sa, real early_stop, sc_count *k)
{
    real w = (1.0 - r->a) * sa;
    r->c0 += w * (real)rgb[0];
    r->c1 += w * (real)rgb[1];
    r->c2 += w * (real)rgb[2];
    r->a += w;
    k->composites++;
    if (r->a >= early_stop) {
        r->done = 1;
        k->terminated++;
    }
    return r->done;
}

static inline int trc_push(sc_ray *r, const sc_job *j, float v, sc_count *k)
{
    float rgb[3];
    float alpha = classify(j, v, rgb);
    k->tf_lookups++;
    return over(r, rgb, (real)alpha, j->early_stop, k);
}

static inline int fixed_push(sc_ray *r, const sc_job *j, float v, uint len, sc_count *k)
{
    float rgb[3];
    float alpha = classify(j, v, rgb);
    k->tf_lookups++;
    return over(r, rgb, segment_alpha(alpha, len), j->early_stop, k);
}

static inline int src_close(sc_ray *r, const sc_job *j, sc_count *k)
{
    float rep;
    if (j->representative == SC_REP_FIRST) rep = r->first;
    else if (j->representative == SC_REP_MEAN) rep = (float)(r->sum / (real)r->len);
    else rep = r->last;
    uint n = r->len;
    r->len = 0;
    float rgb[3];
    float alpha = classify(j, rep, rgb);
    k->tf_lookups++;
    return over(r, rgb, segment_alpha(alpha, n), j->early_stop, k);
}

static inline int src_push(sc_ray *r, const sc_job *j, float v, float g, sc_count *k)
{
    if (r->len > 0) {
        int similar = fabs(v - r->first) <= j->similarity &&
            (!j->use_gradient || fabs(g - r->first_gradient) <= j->gradient_similarity);
        if (similar) {
            r->len++;
            r->last = v;
            r->sum += (real)v;
            if (r->len >= j->max_length) return src_close(r, j, k);
            return 0;
        }
        if (src_close(r, j, k)) return 1;
    }
    r->len = 1;
    r->first = r->last = v;
    r->first_gradient = g;
    r->sum = (real)v;
    if (j->max_length <= 1) return src_close(r, j, k);
    return 0;
}

/* --- The three methods (render_scalar.c) ------------------------------------ */

static inline float sample_at(const sc_job *j, const sc_span *s, long i)
{
    real p[3];
    lattice_position(j, s, i, p);
    return sample_trilinear(j, p[0], p[1], p[2]);
}

static inline int lattice_empty(const sc_job *j, const sc_span *s, long i)
{
    real p[3];
    lattice_position(j, s, i, p);
    return point_empty(j, p[0], p[1], p[2]);
}

/* TRC: an empty point composites nothing; it is passed. */
static void ray_trc(const sc_job *j, const sc_span *s, sc_ray *r, sc_count *k)
{
    for (long i = s->k0; i <= s->k1; i++) {
        if (j->skipping && lattice_empty(j, s, i)) {
            k->skipped++;
            continue;
        }
        float v = sample_at(j, s, i);
        k->samples++;
        if (trc_push(r, j, v, k)) break;
    }
}

/* fixed_lattice.c's in_volume and sc_volume_entry: kv, the ray's first
 * lattice point inside the volume's closed box, at most k0. */
static int volume_inside(const sc_job *j, const sc_span *s, long k)
{
    real t = (real)k * j->dt;
    for (int a = 0; a < 3; a++) {
        real p = s->o[a] + t * s->d[a];
        uint n = a == 0 ? j->nx : (a == 1 ? j->ny : j->nz);
        if (!(p >= 0.0 && p <= (real)(n - 1))) return 0;
    }
    return 1;
}

static long volume_entry(const sc_job *j, const sc_span *s)
{
    long in = s->k0, out = -1;
    for (long step = 1; in > 0; step *= 2) {
        long probe = in > step ? in - step : 0;
        if (!volume_inside(j, s, probe)) {
            out = probe;
            break;
        }
        in = probe;
    }
    while (in - out > 1) {
        long mid = out + (in - out) / 2;
        if (volume_inside(j, s, mid)) in = mid;
        else out = mid;
    }
    return in;
}

/* The representative of the span's first lattice segment, max(j n, kv),
 * and the start of the next one (fixed_lattice.h). */
static long fixed_first_rep(const sc_job *j, const sc_span *s, long *next)
{
    const long n = j->fixed_length, start = s->k0 / n * n;
    *next = start + n;
    if (start == s->k0) return start;
    long kv = volume_entry(j, s);
    return start > kv ? start : kv;
}

/* Fixed SRC on the lattice of segments: segment j holds the points with
 * k / n == j, its sample is its start j n, but the first segment's is
 * fixed_first_rep.  An empty sample: the whole segment is passed (its
 * points count as skipped, as the CPU's jump to the next start). */
static void ray_fixed(const sc_job *j, const sc_span *s, sc_ray *r, sc_count *k)
{
    const long n = j->fixed_length;
    long next;
    long rep = fixed_first_rep(j, s, &next);
    for (long start = s->k0; start <= s->k1; start = next, next += n, rep = start) {
        long end = next <= s->k1 ? next : s->k1 + 1;
        uint len = (uint)(end - start);
        if (j->skipping && lattice_empty(j, s, rep)) {
            k->skipped += len;
            continue;
        }
        float v = sample_at(j, s, rep);
        k->samples++;
        if (fixed_push(r, j, v, len, k)) break;
    }
}

static void ray_src(const sc_job *j, const sc_span *s, sc_ray *r, sc_count *k)
{
    for (long i = s->k0; i <= s->k1; i++) {
        real p[3];
        lattice_position(j, s, i, p);
        if (j->skipping && point_empty(j, p[0], p[1], p[2])) {
            /* A skipped run ends the open segment.  If that stops the ray,
             * the CPU has still counted the whole run as skipped. */
            k->skipped++;
            if (r->len > 0 && src_close(r, j, k)) {
                while (i < s->k1 && lattice_empty(j, s, i + 1)) {
                    k->skipped++;
                    i++;
                }
                return;
            }
            continue;
        }
        float v = sample_trilinear(j, p[0], p[1], p[2]);
        k->samples++;
        float g = 0.0f;
        if (j->use_gradient) {
            g = gradient_magnitude(j, p[0], p[1], p[2]);
            k->gradient_samples += 6;
        }
        if (src_push(r, j, v, g, k)) return;
    }
}

/* --- Kernels ---------------------------------------------------------------- */

#define SC_TRC 0
#define SC_SRC 1
#define SC_SRC_FIXED 2

/* The arguments, in the order lib/opencl.c sets them. */
#define SC_KERNEL_ARGS                                                           \
    __global const voxel *volume, uint nx, uint ny, uint nz,                     \
    __global const float4 *table, uint entries, float table_lo,                  \
    float table_scale, float table_last,                                         \
    real4 eye, real4 right, real4 up, real4 dir, int perspective,                \
    real4 spacing, real view_width, real view_height, uint width, uint height,   \
    real dt, real4 box_lo, real4 box_hi, int4 hi_closed,                         \
    float similarity, uint max_length, int use_gradient,                         \
    float gradient_similarity, uint fixed_length, int representative,            \
    real early_stop, float4 background,                                          \
    __global const uchar *empty, uint bricks_x, uint bricks_y, uint brick_log2,  \
    int skipping,                                                                \
    uint y_offset, __global float4 *image, __global ulong *counters

/* One pixel of the band of rows that starts at y_offset; image and
 * counters hold that band only.  The host makes every band but the last a
 * whole number of work-groups high, so padding items lie right of the image
 * or below its last row. */
static inline void render_pixel(const sc_job *j, int method, uint y_offset,
                                __global float4 *image, __global ulong *counters)
{
    uint x = (uint)get_global_id(0), band_y = (uint)get_global_id(1);
    uint y = y_offset + band_y;
    if (x >= j->width || y >= j->height) return; /* padding of the global size */
    sc_ray r;
    r.c0 = r.c1 = r.c2 = 0.0;
    r.a = 0.0;
    r.done = 0;
    r.len = 0;
    r.first = r.first_gradient = r.last = 0.0f;
    r.sum = 0.0;
    sc_count k = {0, 0, 0, 0, 0, 0};
    sc_span s;
    if (job_ray(j, x, y, &s)) {
        if (method == SC_TRC) ray_trc(j, &s, &r, &k);
        else if (method == SC_SRC_FIXED) ray_fixed(j, &s, &r, &k);
        else ray_src(j, &s, &r, &k);
        if (!r.done && r.len > 0) src_close(&r, j, &k); /* sc_ray_finish */
    }
    /* sc_ray_output: over the premultiplied background. */
    real t = 1.0 - r.a;
    float4 out;
    out.x = (float)(r.c0 + t * (real)j->background.x);
    out.y = (float)(r.c1 + t * (real)j->background.y);
    out.z = (float)(r.c2 + t * (real)j->background.z);
    out.w = (float)(r.a + t * (real)j->background.w);
    size_t pixel = (size_t)band_y * j->width + x;
    image[pixel] = out;
    __global ulong *c = counters + RAY_COUNTERS_CL * pixel;
    c[0] = k.samples;
    c[1] = k.gradient_samples;
    c[2] = k.tf_lookups;
    c[3] = k.composites;
    c[4] = k.terminated;
    c[5] = k.skipped;
}

/* The arguments gathered into the job `j` (used by cl/render_packet.cl
 * too). */
#define SC_JOB_INIT(j)                                                           \
    sc_job j;                                                                    \
    j.volume = volume;                                                           \
    j.nx = nx;                                                                   \
    j.ny = ny;                                                                   \
    j.nz = nz;                                                                   \
    j.table = table;                                                             \
    j.entries = entries;                                                         \
    j.table_lo = table_lo;                                                       \
    j.table_scale = table_scale;                                                 \
    j.table_last = table_last;                                                   \
    j.eye = eye;                                                                 \
    j.right = right;                                                             \
    j.up = up;                                                                   \
    j.dir = dir;                                                                 \
    j.perspective = perspective;                                                 \
    j.spacing = spacing;                                                         \
    j.view_width = view_width;                                                   \
    j.view_height = view_height;                                                 \
    j.width = width;                                                             \
    j.height = height;                                                           \
    j.dt = dt;                                                                   \
    j.box_lo = box_lo;                                                           \
    j.box_hi = box_hi;                                                           \
    j.hi_closed = hi_closed;                                                     \
    j.similarity = similarity;                                                   \
    j.max_length = max_length;                                                   \
    j.use_gradient = use_gradient;                                               \
    j.gradient_similarity = gradient_similarity;                                 \
    j.fixed_length = fixed_length;                                               \
    j.representative = representative;                                           \
    j.early_stop = early_stop;                                                   \
    j.background = background;                                                   \
    j.empty = empty;                                                             \
    j.bricks_x = bricks_x;                                                       \
    j.bricks_y = bricks_y;                                                       \
    j.brick_log2 = brick_log2;                                                   \
    j.skipping = skipping

#define SC_KERNEL(name, method)                                                  \
    __kernel void name(SC_KERNEL_ARGS)                                           \
    {                                                                            \
        SC_JOB_INIT(j);                                                          \
        render_pixel(&j, method, y_offset, image, counters);                     \
    }

SC_KERNEL(sc_render_trc, SC_TRC)
SC_KERNEL(sc_render_src, SC_SRC)
SC_KERNEL(sc_render_fixed, SC_SRC_FIXED)
