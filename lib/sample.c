/*
 * sample.c -- trilinear reconstruction and the gradient magnitude, in voxel
 * index coordinates.  This is the scalar reference every other sampler
 * (SIMD, OpenCL) is tested against, so it is written for clarity: one
 * switch on the type, then the same eight-voxel interpolation per type.
 */
#include "internal.h"

#include <math.h>

/* The cell of coordinate x on an axis of n voxels: the lower voxel i0, the
 * offset (in elements) to the upper one and the weight of the upper one.
 * x is clamped into [0, n - 1] (NaN goes to 0); i0 = floor(x) clamped to
 * [0, n - 2] so that x = n - 1 interpolates the last cell with weight 1; a
 * dimension of 1 uses index 0 with no neighbour. */
static inline void axis_cell(double x, size_t n, size_t stride, size_t *i0,
                             size_t *next, float *w)
{
    if (n == 1) {
        *i0 = 0;
        *next = 0;
        *w = 0.0f;
        return;
    }
    double last = (double)(n - 1);
    if (!(x >= 0.0)) x = 0.0;
    if (x > last) x = last;
    double f = floor(x);
    if (f > last - 1.0) f = last - 1.0;
    *i0 = (size_t)f;
    *next = stride;
    *w = (float)(x - f);
}

/* Trilinear interpolation of one voxel type: along x, then y, then z, each
 * as a + w (b - a), in float32 (segcast.h, "Numerics"). */
#define SC_TRILINEAR(T, data, base, ox, oy, oz, wx, wy, wz)                    \
    do {                                                                       \
        const T *p_ = (const T *)(data) + (base);                              \
        float c000 = (float)p_[0], c100 = (float)p_[ox];                       \
        float c010 = (float)p_[oy], c110 = (float)p_[(ox) + (oy)];             \
        float c001 = (float)p_[oz], c101 = (float)p_[(ox) + (oz)];             \
        float c011 = (float)p_[(oy) + (oz)];                                   \
        float c111 = (float)p_[(ox) + (oy) + (oz)];                            \
        float c00 = c000 + (wx) * (c100 - c000);                               \
        float c10 = c010 + (wx) * (c110 - c010);                               \
        float c01 = c001 + (wx) * (c101 - c001);                               \
        float c11 = c011 + (wx) * (c111 - c011);                               \
        float c0 = c00 + (wy) * (c10 - c00);                                   \
        float c1 = c01 + (wy) * (c11 - c01);                                   \
        return c0 + (wz) * (c1 - c0);                                          \
    } while (0)

float sc_sample_trilinear(const segcast_volume *v, double x, double y, double z)
{
    const size_t nx = v->dims[0], ny = v->dims[1], nz = v->dims[2];
    size_t i, j, k, ox, oy, oz;
    float wx, wy, wz;
    axis_cell(x, nx, 1, &i, &ox, &wx);
    axis_cell(y, ny, nx, &j, &oy, &wy);
    axis_cell(z, nz, nx * ny, &k, &oz, &wz);
    size_t base = i + nx * (j + ny * k);
    switch (v->type) {
    case SEGCAST_UINT8: SC_TRILINEAR(uint8_t, v->data, base, ox, oy, oz, wx, wy, wz);
    case SEGCAST_UINT16: SC_TRILINEAR(uint16_t, v->data, base, ox, oy, oz, wx, wy, wz);
    case SEGCAST_INT16: SC_TRILINEAR(int16_t, v->data, base, ox, oy, oz, wx, wy, wz);
    case SEGCAST_FLOAT32: SC_TRILINEAR(float, v->data, base, ox, oy, oz, wx, wy, wz);
    }
    return 0.0f; /* unreachable: segcast_volume_create admits only these types */
}

void sc_gradient(const segcast_volume *v, double x, double y, double z, float g[3])
{
    /* Central differences one voxel apart; the sampler clamps the points
     * into the box, and the difference is still divided by 2 there. */
    g[0] = 0.5f * (sc_sample_trilinear(v, x + 1.0, y, z) -
                   sc_sample_trilinear(v, x - 1.0, y, z));
    g[1] = 0.5f * (sc_sample_trilinear(v, x, y + 1.0, z) -
                   sc_sample_trilinear(v, x, y - 1.0, z));
    g[2] = 0.5f * (sc_sample_trilinear(v, x, y, z + 1.0) -
                   sc_sample_trilinear(v, x, y, z - 1.0));
}

float sc_gradient_magnitude(const segcast_volume *v, double x, double y, double z)
{
    float g[3];
    sc_gradient(v, x, y, z, g);
    return sqrtf(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
}
