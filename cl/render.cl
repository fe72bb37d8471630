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

/* The table is uploaded channel by channel (lib/opencl_upload.c). */
#define SC_TABLE_PLANAR 1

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
    SC_UNROLL_LOOP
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
    SC_UNROLL_LOOP
    for (int a = 0; a < 3; a++) {
        uint lo = brick[a] << j->brick_log2, hi = lo + (1u << j->brick_log2);
        sc_real d = s->dir[a];
        /* (no fmin: a call, which the packet kernels' loops cannot hold) */
        sc_real at_hi = ((sc_real)hi - s->origin[a]) / d, at_lo = ((sc_real)lo - s->origin[a]) / d;
        if (d > 0 && hi + 1 < j->dims[a] && at_hi < t) t = at_hi;
        if (d < 0 && lo > 0 && at_lo < t) t = at_lo;
    }
    /* One point before the face, less one for the rounding of t. */
    sc_real k_exit = t / j->dt;
    long guess = k_exit < (sc_real)s->k1 ? (long)k_exit - 1 : s->k1;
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

/* --- Packets of rays (CPU devices) ------------------------------------------
 *
 * A CPU driver (PoCL) runs the work-items of a group as a loop, and it runs
 * one work-item per SIMD lane only where it can vectorise that loop, which
 * it cannot when every item runs a loop of its own length: render_pixel's
 * rays are scalar code there.  Here one work-item casts SC_PACKET rays of a
 * row in lockstep: each step is a loop over the packet's lanes whose body
 * is one lattice point of one ray (kernel/march.h's sc_march_trc_take), and
 * the compiler vectorises that loop, one ray per lane.  The rays' states
 * are arrays over the lanes (a lane's value is one vector element); the
 * structs of kernel/ are rebuilt from them in each step and folded away.
 * Every lane samples in every step (positions clamp into the volume, so
 * each read is in bounds) and keeps the new state only where it is active:
 * no branch around a read, which the vectoriser would have to make a masked
 * or scalar read.  What keeps the loop vectorisable: no call in it (PoCL's
 * builtins are calls when the program is built), no loop in it (SC_UNROLL_LOOP
 * on the axes), no vector-typed code (the table channel by channel,
 * SC_TABLE_PLANAR), no choice of address between two arrays (the copies
 * before_*).
 *
 * TRC with the composite blend, front to back, unlit (the host chooses this
 * kernel only then: lib/opencl_launch.c).  Skipping, brick by brick as
 * above, in a loop of its own that runs only in the steps where some lane
 * has left the visible brick it knew: a lane on a point of an empty brick
 * moves past the brick (and takes no sample in that step), one in a
 * visible brick samples to its end. */

#ifndef SC_PACKET
#error "SC_PACKET: the rays of a packet (lib/opencl_program.c passes SC_CL_PACKET)"
#endif

/* A ray's composition state: X(type, array, sc_ray member), and its
 * counters: X(array, sc_counters member). */
#define SC_PACKET_RAY(X)                                                        \
    X(sc_real, c0, c[0]) X(sc_real, c1, c[1]) X(sc_real, c2, c[2])              \
    X(sc_real, a, a) X(int, done, done)
#define SC_PACKET_COUNTERS(X)                                                   \
    X(n_samples, samples) X(n_skipped, skipped_samples) X(n_lookups, tf_lookups) \
    X(n_composites, composites) X(n_terminated, terminated_rays)

#define SC_PACKET_ARRAY(type, array, member) type array[SC_PACKET];
#define SC_PACKET_COUNTER(array, member) ulong array[SC_PACKET];
#define SC_PACKET_SAVE(type, array, member) array[l] = ray.member;
#define SC_PACKET_ZERO(array, member) array[l] = 0;
#define SC_PACKET_LOAD(type, array, member) ray.member = array[l];
#define SC_PACKET_LOAD_COUNTER(array, member) c.member = array[l];
#define SC_PACKET_BEFORE(type, array, member) const type before_##array = array[l];
#define SC_PACKET_BEFORE_COUNTER(array, member) const ulong before_##array = array[l];
#define SC_PACKET_KEEP(type, array, member) array[l] = on ? ray.member : before_##array;
#define SC_PACKET_KEEP_COUNTER(array, member) array[l] = on ? c.member : before_##array;

/* Lane l at the top of a step: its span, ray and counters, and the values
 * it keeps unless it moves on (`on`, SC_PACKET_END). */
#define SC_PACKET_BEGIN                                                          \
    const long i = k[l];                                                         \
    sc_ray_span span = {{o0[l], o1[l], o2[l]}, {d0[l], d1[l], d2[l]}, {0, 0, 0}, \
                        i, k1[l]};                                               \
    sc_ray ray;                                                                  \
    sc_ray_start(&ray);                                                          \
    SC_PACKET_RAY(SC_PACKET_LOAD)                                                \
    sc_counters c = {1, 0, 0, 0, 0, 0, 0};                                       \
    SC_PACKET_COUNTERS(SC_PACKET_LOAD_COUNTER)                                   \
    SC_PACKET_RAY(SC_PACKET_BEFORE)                                              \
    SC_PACKET_COUNTERS(SC_PACKET_BEFORE_COUNTER)
#define SC_PACKET_END                                                            \
    SC_PACKET_RAY(SC_PACKET_KEEP)                                                \
    SC_PACKET_COUNTERS(SC_PACKET_KEEP_COUNTER)

SC_KINLINE void packet_pixels(const sc_kjob *job, __global const voxel *volume,
                              __global const float *table_rgba,
                              __global const uchar *empty, uint y_offset,
                              __global float4 *image, __global ulong *counters)
{
    const uint x0 = (uint)get_global_id(0) * SC_PACKET, band_y = (uint)get_global_id(1);
    const uint y = y_offset + band_y;
    sc_table table = {job->table_entries, job->table_lo, job->table_scale,
                      job->table_last, table_rgba, 0.0};
    /* The composite, front to back, unlit: constants, so that the other
     * blends fold away (params stays in registers: no loop writes it). */
    sc_compose_params params;
    params.method = SC_METHOD_TRC;
    params.similarity = job->similarity;
    params.max_length = job->max_length;
    params.use_gradient = 0;
    params.gradient_similarity = job->gradient_similarity;
    params.fixed_length = job->fixed_length;
    params.representative = job->representative;
    params.early_stop = job->early_stop;
    SC_UNROLL_LOOP
    for (int ch = 0; ch < 4; ch++) params.background[ch] = job->background[ch];
    params.table = &table;
    params.blend = SC_BLEND_COMPOSITE;
    params.back_to_front = 0;
    sc_clip clip;
    sc_clip_from_kjob(job, &clip);
    const sc_march m = {job, &params, job->skipping, 0, &clip, 0, volume, empty};

    SC_PACKET_RAY(SC_PACKET_ARRAY)
    SC_PACKET_COUNTERS(SC_PACKET_COUNTER)
    sc_real o0[SC_PACKET], o1[SC_PACKET], o2[SC_PACKET];
    sc_real d0[SC_PACKET], d1[SC_PACKET], d2[SC_PACKET];
    long k[SC_PACKET], k1[SC_PACKET], run_end[SC_PACKET];
    int active[SC_PACKET], held[SC_PACKET];

    /* Each lane's span (sc_march_begin's clipping; unlit: nothing else). */
    for (int l = 0; l < SC_PACKET; l++) {
        const uint x = x0 + l;
        sc_ray_span span;
        active[l] = x < job->width && y < job->height && sc_kjob_ray(job, x, y, &span) &&
            sc_clip_span(&clip, span.origin, span.dir, job->dt, &span.k0, &span.k1);
        o0[l] = span.origin[0];
        o1[l] = span.origin[1];
        o2[l] = span.origin[2];
        d0[l] = span.dir[0];
        d1[l] = span.dir[1];
        d2[l] = span.dir[2];
        k[l] = active[l] ? span.k0 : 0;
        k1[l] = active[l] ? span.k1 : -1;
        run_end[l] = job->skipping ? k[l] : k1[l] + 1;
        sc_ray ray;
        sc_ray_start(&ray);
        SC_PACKET_RAY(SC_PACKET_SAVE)
        SC_PACKET_COUNTERS(SC_PACKET_ZERO)
    }

    for (;;) {
        int any = 0, asking = 0;
        for (int l = 0; l < SC_PACKET; l++) {
            any |= active[l];
            asking |= active[l] && k[l] >= run_end[l];
        }
        if (!any) break;
        if (asking) {
            /* Lanes past the visible run they know of look at their point's
             * brick (run_end stays below k1 + 1 only with skipping). */
#pragma clang loop vectorize(enable) unroll(disable)
            for (int l = 0; l < SC_PACKET; l++) {
                SC_PACKET_BEGIN
                uint brick[3];
                const uint index = point_brick(&m, &span, i, brick);
                const long brick_end = brick_last(&m, &span, i, brick, index);
                const int ask = active[l] && i >= run_end[l];
                const int on = ask && empty[index] != 0;
                c.skipped_samples += (ulong)(brick_end + 1 - i);
                SC_PACKET_END
                k[l] = on ? brick_end + 1 : i;
                run_end[l] = ask && !on ? brick_end + 1 : run_end[l];
                active[l] = active[l] && !(on && brick_end + 1 > k1[l]);
                held[l] = on;
            }
        } else {
            for (int l = 0; l < SC_PACKET; l++) held[l] = 0;
        }
        /* Every other active lane takes its point. */
#pragma clang loop vectorize(enable) unroll(disable)
        for (int l = 0; l < SC_PACKET; l++) {
            SC_PACKET_BEGIN
            const float v = sc_march_sample_at(&m, &span, i);
            const int stopped = sc_march_trc_take(&m, &ray, i, v, &c);
            const int on = active[l] && !held[l];
            SC_PACKET_END
            k[l] = on ? i + 1 : i;
            active[l] = active[l] && !(on && (stopped || i + 1 > k1[l]));
        }
    }

    for (int l = 0; l < SC_PACKET; l++) {
        const uint x = x0 + l;
        if (x >= job->width || y >= job->height) continue;
        sc_ray ray;
        sc_ray_start(&ray);
        SC_PACKET_RAY(SC_PACKET_LOAD)
        float out[4];
        sc_ray_output(&ray, &params, out); /* TRC: nothing to finish */
        size_t pixel = (size_t)band_y * job->width + x;
        image[pixel] = (float4)(out[0], out[1], out[2], out[3]);
        __global ulong *n = counters + RAY_COUNTERS_CL * pixel;
        n[0] = n_samples[l];
        n[1] = 0;
        n[2] = n_lookups[l];
        n[3] = n_composites[l];
        n[4] = n_terminated[l];
        n[5] = n_skipped[l];
    }
}

/* The arguments of SC_KERNEL's. */
__kernel void sc_render_trc_packet(sc_kjob job, __global const voxel *volume,
                                   __global const float *table,
                                   __global const uchar *empty, uint y_offset,
                                   __global float4 *image, __global ulong *counters)
{
    packet_pixels(&job, volume, table, empty, y_offset, image, counters);
}
