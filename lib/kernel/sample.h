/*
 * kernel/sample.h -- trilinear reconstruction and the gradient magnitude,
 * in voxel index coordinates (segcast.h, "Numerics").
 *
 * Voxels are read in their stored type, so the sampler is generated per
 * type: SC_DEFINE_SAMPLER(name, T) defines
 *   float sc_trilinear_NAME(SC_GLOBAL const T *data, const uint32_t dims[3],
 *                           sc_real x, sc_real y, sc_real z)
 *   float sc_gradient_NAME(the same arguments)
 * lib/sample.c defines one per segcast_dtype, cl/render.cl the one of its
 * build's voxel type.  The SIMD renderers (lib/simd) are tested against
 * these.
 */
#ifndef SC_KERNEL_SAMPLE_H
#define SC_KERNEL_SAMPLE_H

#include "kernel/types.h"

/* The cell of coordinate x on an axis of n voxels: the lower voxel i0, the
 * offset (in elements) to the upper one and the weight of the upper one.
 * x is clamped into [0, n - 1] (NaN goes to 0); i0 = floor(x) clamped to
 * [0, n - 2] so that x = n - 1 interpolates the last cell with weight 1; a
 * dimension of 1 uses index 0 with no neighbour.  floor is a truncation
 * (x >= 0 here): the same value, and on PoCL one instruction instead of a
 * software routine. */
SC_KINLINE void sc_axis_cell(sc_real x, uint32_t n, uint64_t stride, uint64_t *i0,
                            uint64_t *next, float *w)
{
    if (n == 1) {
        *i0 = 0;
        *next = 0;
        *w = 0.0f;
        return;
    }
    sc_real last = (sc_real)(n - 1);
    if (!(x >= 0.0)) x = 0.0;
    if (x > last) x = last;
    /* Through a 32-bit integer: the same value for x in [0, n - 1], one
     * instruction on x86-64 (the conversion to an unsigned 64-bit integer
     * is a compare and two paths), and in vectors of floats (PoCL's packet
     * kernels) a vector instruction rather than one per lane. */
    uint32_t i = (uint32_t)x;
    sc_real f = (sc_real)i;
    if (f > last - 1.0) {
        f = last - 1.0;
        i = n - 2;
    }
    *i0 = i;
    *next = stride;
    *w = (float)(x - f);
}

/* Trilinear interpolation of the eight voxels c[i + 2 j + 4 k] (i, j, k
 * the upper neighbour along x, y, z): along x, then y, then z, each as
 * a + w (b - a), in float32. */
SC_KINLINE float sc_trilerp(const float c[8], float wx, float wy, float wz)
{
    float c00 = c[0] + wx * (c[1] - c[0]);
    float c10 = c[2] + wx * (c[3] - c[2]);
    float c01 = c[4] + wx * (c[5] - c[4]);
    float c11 = c[6] + wx * (c[7] - c[6]);
    float c0 = c00 + wy * (c10 - c00);
    float c1 = c01 + wy * (c11 - c01);
    return c0 + wz * (c1 - c0);
}

/* Central differences one voxel apart along each axis (the sampler clamps
 * the points into the box, and the difference is still divided by 2
 * there), in data units per voxel: the vector (shading, kernel/shade.h)
 * and its magnitude (the G criterion). */
#define SC_DEFINE_SAMPLER(name, T)                                                  \
    SC_KINLINE float sc_trilinear_##name(SC_GLOBAL const T *data, const uint32_t dims[3], \
                                        sc_real x, sc_real y, sc_real z)            \
    {                                                                               \
        const uint64_t nx = dims[0], ny = dims[1];                                  \
        uint64_t i, j, k, ox, oy, oz;                                               \
        float wx, wy, wz;                                                           \
        sc_axis_cell(x, dims[0], 1, &i, &ox, &wx);                                  \
        sc_axis_cell(y, dims[1], nx, &j, &oy, &wy);                                 \
        sc_axis_cell(z, dims[2], nx * ny, &k, &oz, &wz);                            \
        SC_GLOBAL const T *p = data + (i + nx * (j + ny * k));                      \
        float c[8];                                                                 \
        c[0] = (float)p[0];                                                         \
        c[1] = (float)p[ox];                                                        \
        c[2] = (float)p[oy];                                                        \
        c[3] = (float)p[ox + oy];                                                   \
        c[4] = (float)p[oz];                                                        \
        c[5] = (float)p[ox + oz];                                                   \
        c[6] = (float)p[oy + oz];                                                   \
        c[7] = (float)p[ox + oy + oz];                                              \
        return sc_trilerp(c, wx, wy, wz);                                           \
    }                                                                               \
    SC_KINLINE void sc_gradient_vector_##name(SC_GLOBAL const T *data,               \
                                             const uint32_t dims[3], sc_real x,     \
                                             sc_real y, sc_real z, float g[3])      \
    {                                                                               \
        g[0] = 0.5f * (sc_trilinear_##name(data, dims, x + 1.0, y, z) -             \
                       sc_trilinear_##name(data, dims, x - 1.0, y, z));             \
        g[1] = 0.5f * (sc_trilinear_##name(data, dims, x, y + 1.0, z) -             \
                       sc_trilinear_##name(data, dims, x, y - 1.0, z));             \
        g[2] = 0.5f * (sc_trilinear_##name(data, dims, x, y, z + 1.0) -             \
                       sc_trilinear_##name(data, dims, x, y, z - 1.0));             \
    }                                                                               \
    SC_KINLINE float sc_gradient_##name(SC_GLOBAL const T *data, const uint32_t dims[3],  \
                                       sc_real x, sc_real y, sc_real z)             \
    {                                                                               \
        float g[3];                                                                 \
        sc_gradient_vector_##name(data, dims, x, y, z, g);                          \
        return sc_sqrtf(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);                   \
    }

#endif /* SC_KERNEL_SAMPLE_H */
