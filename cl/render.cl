/*
 * render.cl -- TRC, adaptive SRC and fixed SRC, one work-item per pixel.
 *
 * The per-pixel work is the scalar renderer's own code: lib/kernel/ray.h
 * (the span and its exact lattice ends), sample.h (trilinear, gradient),
 * classify.h, compose.h (eq. 2, eq. 7-9), segment_weight.h and march.h
 * (the three methods with skipping), included here and inlined into the
 * embedded source by tools/embed_cl.c.  This file adds only what is
 * OpenCL's: the voxel type of the build, the empty-brick test of a
 * lattice point, and the kernels' arguments.  With cl_khr_fp64 and
 * -DSC_FP64=1 sc_real is double and the image and work counters are the
 * scalar path's, bit for bit; without, the same operations run in float.
 *
 * Build options (lib/opencl.c): SC_VOXEL, the OpenCL type of a voxel;
 * SC_FP64; SC_KJOB_SIZE, the size of the sc_kjob the host packed, checked
 * against this compiler's layout below.
 */
/* kernel/compose.h's shading hook: kernel/march.h's sc_march_lit_sample
 * (through lit_sample below). */
struct sc_lit_ray;
struct sc_counters;
float lit_sample(const struct sc_lit_ray *lit, long at, float rgb[3], float alpha,
                 struct sc_counters *k);
#define SC_LIT_SAMPLE(lit, at, rgb, alpha, k) lit_sample(lit, at, rgb, alpha, k)

#include "kernel/clip.h"
#include "kernel/compose.h"
#include "kernel/job.h"
#include "kernel/ray.h"
#include "kernel/sample.h"
#include "kernel/shade.h"

typedef SC_VOXEL voxel;
SC_DEFINE_SAMPLER(voxel, voxel)

/* The host's struct and this one agree (both are packed: job.h). */
SC_STATIC_CHECK(sc_kjob_size_is_the_hosts, sizeof(sc_kjob) == SC_KJOB_SIZE);

/* What kernel/march.h asks of its includer. */
typedef struct sc_march {
    const sc_kjob *job;
    const sc_compose_params *params;
    int skipping;
    const sc_shade *shade;
    const sc_clip *clip;
    struct sc_lit_ray *lit;
    __global const voxel *volume;
    __global const uchar *empty; /* lib/accel.c's bricks (skipping only) */
} sc_march;

SC_KINLINE float sc_march_sample(const sc_march *m, const sc_real p[3])
{
    return sc_trilinear_voxel(m->volume, m->job->dims, p[0], p[1], p[2]);
}

SC_KINLINE float sc_march_gradient(const sc_march *m, const sc_real p[3])
{
    return sc_gradient_voxel(m->volume, m->job->dims, p[0], p[1], p[2]);
}

SC_KINLINE void sc_march_gradient_vector(const sc_march *m, const sc_real p[3], float g[3])
{
    sc_gradient_vector_voxel(m->volume, m->job->dims, p[0], p[1], p[2], g);
}

/* The brick of lattice point k: the brick of the cell the sampler reads
 * there (sc_accel_get_bricks), and its index in the empty-brick table. */
SC_KINLINE uint point_brick(const sc_march *m, const sc_ray_span *s, long k, uint brick[3])
{
    const sc_kjob *j = m->job;
    sc_real p[3];
    sc_lattice_position(j, s, k, p);
    ulong c, unused;
    float w;
    for (int a = 0; a < 3; a++) {
        sc_axis_cell(p[a], j->dims[a], 1, &c, &unused, &w);
        brick[a] = (uint)c >> j->brick_log2;
    }
    return brick[0] + j->bricks[0] * (brick[1] + j->bricks[1] * brick[2]);
}

/* The last lattice point of the span (at least k) in the brick of point k,
 * or k itself where that is not shown.  The points of one brick are one
 * range of k (each axis's cell is monotone in k: lib/accel.c), so when a
 * later point lies in the brick too, so does every point between: the
 * guess from the ray's exit through the brick's faces is checked on its
 * own cells, never trusted.  The faces on the volume's first and last
 * cells are no exits (the sampler clamps there). */
SC_KINLINE long brick_last(const sc_march *m, const sc_ray_span *s, long k,
                           const uint brick[3], uint index)
{
    const sc_kjob *j = m->job;
    sc_real t = INFINITY;
    for (int a = 0; a < 3; a++) {
        uint lo = brick[a] << j->brick_log2, hi = lo + (1u << j->brick_log2);
        sc_real d = s->dir[a];
        if (d > 0 && hi + 1 < j->dims[a]) t = fmin(t, ((sc_real)hi - s->origin[a]) / d);
        if (d < 0 && lo > 0) t = fmin(t, ((sc_real)lo - s->origin[a]) / d);
    }
    /* One point before the face, less one for the rounding of t. */
    sc_real k_exit = t / j->dt;
    long guess = k_exit < (sc_real)s->k1 ? (long)floor(k_exit) - 1 : s->k1;
    if (guess <= k) return k;
    uint at_guess[3];
    return point_brick(m, s, guess, at_guess) == index ? guess : k;
}

/* sc_accel_next and sc_accel_run_end, brick by brick: the first point at
 * or after k whose brick is (next) or is not (run_end) visible. */
SC_KINLINE long march_to(const sc_march *m, const sc_ray_span *s, long k, uchar empty)
{
    while (k <= s->k1) {
        uint brick[3];
        uint index = point_brick(m, s, k, brick);
        if ((m->empty[index] != 0) != empty) break;
        k = brick_last(m, s, k, brick, index) + 1;
    }
    return k;
}

SC_KINLINE long sc_march_next(const sc_march *m, const sc_ray_span *s, long k)
{
    return march_to(m, s, k, 1);
}

SC_KINLINE long sc_march_run_end(const sc_march *m, const sc_ray_span *s, long k)
{
    return march_to(m, s, k, 0);
}

#include "kernel/march.h"

float lit_sample(const struct sc_lit_ray *lit, long at, float rgb[3], float alpha,
                 struct sc_counters *k)
{
    return sc_march_lit_sample(lit, at, rgb, alpha, k);
}

/* The per-ray counters in the counters buffer (lib/opencl.c RAY_COUNTERS):
 * samples, gradient_samples, tf_lookups, composites, terminated, skipped. */
#define RAY_COUNTERS_CL 6

/* One pixel of the band of rows that starts at y_offset; image and
 * counters hold that band only.  The host makes every band but the last a
 * whole number of work-groups high, so padding items lie right of the image
 * or below its last row. */
SC_KINLINE void render_pixel(const sc_kjob *job, int method, __global const voxel *volume,
                             __global const float *table_rgba, __global const uchar *empty,
                             uint y_offset, __global float4 *image,
                             __global ulong *counters)
{
    uint x = (uint)get_global_id(0), band_y = (uint)get_global_id(1);
    uint y = y_offset + band_y;
    if (x >= job->width || y >= job->height) return; /* padding of the global size */
    sc_table table = {job->table_entries, job->table_lo, job->table_scale,
                      job->table_last, table_rgba, 0.0};
    sc_compose_params params;
    params.method = method; /* a constant per kernel: the other methods fold away */
    params.similarity = job->similarity;
    params.max_length = job->max_length;
    params.use_gradient = job->use_gradient;
    params.gradient_similarity = job->gradient_similarity;
    params.fixed_length = job->fixed_length;
    params.representative = job->representative;
    params.early_stop = job->early_stop;
    for (int c = 0; c < 4; c++) params.background[c] = job->background[c];
    params.table = &table;
    params.blend = job->blend;
    params.back_to_front = job->back_to_front;
    sc_shade shade;
    sc_shade_from_kjob(job, &shade);
    sc_clip clip;
    sc_clip_from_kjob(job, &clip);
    struct sc_lit_ray lit;
    const sc_march m = {job, &params, job->skipping, &shade, &clip, &lit, volume, empty};
    sc_counters k = {0, 0, 0, 0, 0, 0, 0};
    float out[4];
    sc_march_pixel(&m, x, y, out, &k);
    size_t pixel = (size_t)band_y * job->width + x;
    image[pixel] = (float4)(out[0], out[1], out[2], out[3]);
    __global ulong *c = counters + RAY_COUNTERS_CL * pixel;
    c[0] = k.samples;
    c[1] = k.gradient_samples;
    c[2] = k.tf_lookups;
    c[3] = k.composites;
    c[4] = k.terminated_rays;
    c[5] = k.skipped_samples;
}

/* The arguments, in the order lib/opencl.c sets them. */
#define SC_KERNEL(name, method)                                                  \
    __kernel void name(sc_kjob job, __global const voxel *volume,                \
                       __global const float *table, __global const uchar *empty, \
                       uint y_offset, __global float4 *image,                    \
                       __global ulong *counters)                                 \
    {                                                                            \
        render_pixel(&job, method, volume, table, empty, y_offset, image,        \
                     counters);                                                  \
    }

SC_KERNEL(sc_render_trc, SC_METHOD_TRC)
SC_KERNEL(sc_render_src, SC_METHOD_SRC)
SC_KERNEL(sc_render_fixed, SC_METHOD_SRC_FIXED)
