/*
 * gradients.c -- the central differences of a uint8 volume's voxels,
 * packed three to a 32-bit word, for the SIMD renderers' shading
 * (lib/simd/lanes_shade.h): there the gradient of a sample away from the
 * volume's faces is one trilinear interpolation of these words' fields,
 * 8 gathers instead of 16 (or the 24 of 6 samples), at the faces too.  Built once per
 * volume, by the first shaded SIMD render of it, under the volume's lock;
 * 4 bytes a voxel, freed with the volume.  Timed into stats.setup_ms.
 */
#include "internal.h"

#include <pthread.h>
#include <stdlib.h>

/* The difference along one axis at voxel i (coordinate k of n, neighbours
 * `stride` apart): v[i + e_a] - v[i - e_a] inside, and on the faces the
 * one-sided v[i + e_a] - v[i] (k = 0) or v[i] - v[i - e_a] (k = n - 1).
 * Those make the fast form exact in the cells at the faces too: the scalar
 * sampler clamps x - e_a into the box, so in cell 0 along a,
 *   2 g_a = T(x + e_a) - T(x - e_a) = (1 - w) (v1 - v0) + w (v2 - v0),
 * the interpolation of v1 - v0 (voxel 0) and v2 - v0 (voxel 1's central
 * difference), and in cell n - 2 that of v[n-1] - v[n-3] and v[n-1] - v[n-2]. */
static int axis_difference(const uint8_t *d, size_t i, size_t k, size_t n, size_t stride)
{
    size_t lo = k > 0 ? i - stride : i, hi = k + 1 < n ? i + stride : i;
    return d[hi] - d[lo];
}

/* Word of voxel i: its differences (integers in [-255, 255]) as two's
 * complement fields, x in bits 0-9, y in 10-19 and z in 20-31
 * (sign-extended): lanes_shade.h moves each to the top of a lane and
 * clears the bits below it (a shift, a mask or both), with no bias to
 * subtract.  Every voxel has one (axis_difference's faces). */
static void build(const segcast_volume *v, uint32_t *out)
{
    const uint8_t *d = v->data;
    const size_t nx = v->dims[0], ny = v->dims[1], nz = v->dims[2], plane = nx * ny;
    for (size_t z = 0; z < nz; z++)
        for (size_t y = 0; y < ny; y++) {
            const size_t row = nx * (y + ny * z);
            for (size_t x = 0; x < nx; x++) {
                const size_t i = row + x;
                const uint32_t gx = (uint32_t)axis_difference(d, i, x, nx, 1) & 1023u;
                const uint32_t gy = (uint32_t)axis_difference(d, i, y, ny, nx) & 1023u;
                const uint32_t gz = (uint32_t)axis_difference(d, i, z, nz, plane);
                out[i] = gx | gy << 10 | gz << 20;
            }
        }
}

void sc_gradients_prepare(sc_render_job *job, double *setup_ms)
{
    const segcast_volume *v = job->volume;
    job->gradients = NULL;
    if (!job->lit || v->type != SEGCAST_UINT8 || !sc_simd_takes_volume(v->dims)) return;
    for (int a = 0; a < 3; a++)
        if (v->dims[a] < 4) return;
    double t0 = sc_now_ms();
    segcast_volume *shared = (segcast_volume *)v;
    if (pthread_mutex_lock(&shared->accel_lock) != 0) return;
    if (!shared->gradients) {
        uint32_t *g = sc_calloc(v->dims[0] * v->dims[1] * v->dims[2], sizeof *g);
        if (g) build(v, g);
        shared->gradients = g;
    }
    job->gradients = shared->gradients;
    pthread_mutex_unlock(&shared->accel_lock);
    if (setup_ms) *setup_ms += sc_now_ms() - t0;
}
