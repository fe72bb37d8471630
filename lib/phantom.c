/*
 * phantom.c -- the built-in test volumes: the 3D Shepp-Logan head phantom,
 * the Marschner-Lobb test signal and smooth value noise, all uint8 on a
 * cube of `size` voxels whose centres span [-1, 1]^3 (voxel i at
 * -1 + 2 i / (size - 1) on each axis, x fastest).
 */
#include "internal.h"

#include <math.h>
#include <string.h>

#define SC_PI 3.14159265358979323846

static const char *const phantom_names[] = {"shepp-logan", "marschner-lobb", "noise"};
#define PHANTOM_COUNT (sizeof phantom_names / sizeof phantom_names[0])

const char *segcast_phantom_name(size_t index)
{
    return index < PHANTOM_COUNT ? phantom_names[index] : NULL;
}

static double coordinate(size_t i, size_t size)
{
    return -1.0 + 2.0 * (double)i / (double)(size - 1);
}

/* --- Shepp-Logan ---------------------------------------------------------
 *
 * The ellipsoids of Kak & Slaney, "Principles of Computerized Tomographic
 * Imaging" (1988), p. 102: semi-axes (a, b, c) along x, y, z, centre, and a
 * rotation phi about the z axis.  The original densities (2.0 skull, 1.02
 * brain, differences of 0.01-0.02 inside) would leave the brain structures
 * one or two uint8 levels apart, so the densities are those of the modified
 * ("Toft" / Yu-Ye-Wang) contrast: skull 1.0, brain 0.2, ventricles 0.0,
 * the small features 0.3 or 0.4 (0.6 where two overlap).  Scaling: value =
 * round(255 * clamp(density, 0, 1)), i.e. 255, 51, 0, 77, 102 (153).
 * The densities are kept in tenths so that these sums are exact.  The
 * "shepp-logan" TF preset (presets.c) is made for exactly these values.
 * Voxels are point samples at their centres, piecewise constant like a CT. */
typedef struct sc_ellipsoid {
    double a, b, c, x0, y0, z0, phi_degrees;
    int density_tenths; /* the density in units of 0.1: sums stay exact */
} sc_ellipsoid;

static const sc_ellipsoid shepp_logan_table[] = {
    {0.6900, 0.920, 0.900, 0.000, 0.000, 0.000, 0.0, 10},
    {0.6624, 0.874, 0.880, 0.000, 0.000, 0.000, 0.0, -8},
    {0.4100, 0.160, 0.210, -0.220, 0.000, -0.250, 108.0, -2},
    {0.3100, 0.110, 0.220, 0.220, 0.000, -0.250, 72.0, -2},
    {0.2100, 0.250, 0.500, 0.000, 0.350, -0.250, 0.0, 2},
    {0.0460, 0.046, 0.046, 0.000, 0.100, -0.250, 0.0, 2},
    {0.0460, 0.023, 0.020, -0.080, -0.650, -0.250, 0.0, 1},
    {0.0460, 0.023, 0.020, 0.060, -0.650, -0.250, 90.0, 1},
    {0.0560, 0.040, 0.100, 0.060, -0.105, 0.625, 90.0, 2},
    {0.0560, 0.056, 0.100, 0.000, 0.100, 0.625, 0.0, -2},
};
#define ELLIPSOID_COUNT (sizeof shepp_logan_table / sizeof shepp_logan_table[0])

static uint8_t to_uint8(double unit_value)
{
    if (!(unit_value > 0.0)) return 0;
    if (unit_value >= 1.0) return 255;
    return (uint8_t)floor(255.0 * unit_value + 0.5);
}

static void shepp_logan(size_t n, uint8_t *out)
{
    double cos_phi[ELLIPSOID_COUNT], sin_phi[ELLIPSOID_COUNT];
    for (size_t e = 0; e < ELLIPSOID_COUNT; e++) {
        double phi = shepp_logan_table[e].phi_degrees * (SC_PI / 180.0);
        cos_phi[e] = cos(phi);
        sin_phi[e] = sin(phi);
    }
    for (size_t k = 0; k < n; k++) {
        double z = coordinate(k, n);
        for (size_t j = 0; j < n; j++) {
            double y = coordinate(j, n);
            for (size_t i = 0; i < n; i++) {
                double x = coordinate(i, n);
                int tenths = 0;
                for (size_t e = 0; e < ELLIPSOID_COUNT; e++) {
                    const sc_ellipsoid *el = &shepp_logan_table[e];
                    double dx = x - el->x0, dy = y - el->y0, dz = z - el->z0;
                    /* Into the ellipsoid's frame: rotate by -phi about z. */
                    double u = (dx * cos_phi[e] + dy * sin_phi[e]) / el->a;
                    double v = (-dx * sin_phi[e] + dy * cos_phi[e]) / el->b;
                    double w = dz / el->c;
                    if (u * u + v * v + w * w <= 1.0) tenths += el->density_tenths;
                }
                /* round(255 * clamp(density, 0, 1)), half up, in integers. */
                if (tenths < 0) tenths = 0;
                if (tenths > 10) tenths = 10;
                out[i + n * (j + n * k)] = (uint8_t)((255 * tenths + 5) / 10);
            }
        }
    }
}

/* --- Marschner-Lobb ------------------------------------------------------
 *
 * Marschner & Lobb, "An evaluation of reconstruction filters for volume
 * rendering" (1994):
 *   rho(x, y, z) = (1 - sin(pi z / 2) + alpha (1 + rho_r(sqrt(x^2 + y^2))))
 *                  / (2 (1 + alpha)),   rho_r(r) = cos(2 pi f_M cos(pi r / 2)),
 * alpha = 0.25, f_M = 6, in [0, 1]; stored as round(255 rho).  The radial
 * term depends on (x, y) only and the other on z only, so each is computed
 * once per row or slice. */
static segcast_status marschner_lobb(segcast_context *ctx, size_t n, uint8_t *out)
{
    const double alpha = 0.25, f_m = 6.0;
    double *radial = sc_malloc_array(n * n, sizeof *radial);
    if (!radial)
        return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY,
                       "segcast_phantom: marschner-lobb: %zu x %zu table: out of memory", n, n);
    for (size_t j = 0; j < n; j++) {
        double y = coordinate(j, n);
        for (size_t i = 0; i < n; i++) {
            double x = coordinate(i, n);
            double r = sqrt(x * x + y * y);
            radial[i + n * j] = alpha * (1.0 + cos(2.0 * SC_PI * f_m * cos(SC_PI * r / 2.0)));
        }
    }
    for (size_t k = 0; k < n; k++) {
        double axial = 1.0 - sin(SC_PI * coordinate(k, n) / 2.0);
        uint8_t *slice = out + n * n * k;
        for (size_t p = 0; p < n * n; p++)
            slice[p] = to_uint8((axial + radial[p]) / (2.0 * (1.0 + alpha)));
    }
    sc_free(radial);
    return SEGCAST_OK;
}

/* --- Value noise ---------------------------------------------------------
 *
 * Random values 0..255 on a lattice of period NOISE_PERIOD voxels, from an
 * integer hash of the lattice point and a fixed seed, interpolated
 * trilinearly between lattice points: smooth (continuous, piecewise
 * linear) yet correlated over only a few voxels, the worst case for
 * SRC's similarity test.  Integer arithmetic only, so every machine and
 * compiler produces the same bytes. */
#define NOISE_PERIOD 4u
#define NOISE_SEED 0x5eca57u

static uint32_t hash3(uint32_t a, uint32_t b, uint32_t c)
{
    /* Combine, then the finaliser of MurmurHash3 to mix all bits. */
    uint32_t h = NOISE_SEED ^ (a * 0x8da6b343u) ^ (b * 0xd8163841u) ^ (c * 0xcb1ab31fu);
    h ^= h >> 16;
    h *= 0x85ebca6bu;
    h ^= h >> 13;
    h *= 0xc2b2ae35u;
    h ^= h >> 16;
    return h;
}

static uint32_t lattice_value(uint32_t a, uint32_t b, uint32_t c)
{
    return hash3(a, b, c) >> 24; /* 0..255 */
}

static void value_noise(size_t n, uint8_t *out)
{
    const uint32_t p = NOISE_PERIOD, p3 = p * p * p;
    for (size_t k = 0; k < n; k++) {
        uint32_t lk = (uint32_t)(k / p), wk = (uint32_t)(k % p);
        for (size_t j = 0; j < n; j++) {
            uint32_t lj = (uint32_t)(j / p), wj = (uint32_t)(j % p);
            for (size_t i = 0; i < n; i++) {
                uint32_t li = (uint32_t)(i / p), wi = (uint32_t)(i % p);
                /* Weights in 1/p steps: the sum is exact, then rounded. */
                uint32_t sum = 0;
                for (uint32_t c = 0; c < 8; c++) {
                    uint32_t di = c & 1, dj = (c >> 1) & 1, dk = c >> 2;
                    uint32_t w = (di ? wi : p - wi) * (dj ? wj : p - wj) * (dk ? wk : p - wk);
                    if (w) sum += w * lattice_value(li + di, lj + dj, lk + dk);
                }
                out[i + n * (j + n * k)] = (uint8_t)((sum + p3 / 2) / p3);
            }
        }
    }
}

segcast_status segcast_phantom(segcast_context *ctx, const char *name, size_t size,
                               uint8_t *out, size_t out_bytes)
{
    static const char fn[] = "segcast_phantom";
    if (!name) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: name: is NULL", fn);
    if (!out) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: out: is NULL", fn);
    size_t which = PHANTOM_COUNT;
    for (size_t i = 0; i < PHANTOM_COUNT; i++)
        if (strcmp(name, phantom_names[i]) == 0) which = i;
    if (which == PHANTOM_COUNT)
        return sc_fail(ctx, SEGCAST_ERROR_NOT_FOUND, "%s: name \"%.64s\": not a phantom "
                       "(shepp-logan, marschner-lobb, noise)", fn, name);
    if (size < 2)
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT, "%s: size %zu: must be in "
                       "2..%u", fn, size, SEGCAST_MAX_PHANTOM_SIZE);
    if (size > SEGCAST_MAX_PHANTOM_SIZE)
        return sc_fail(ctx, SEGCAST_ERROR_LIMIT, "%s: size %zu: must be in 2..%u", fn,
                       size, SEGCAST_MAX_PHANTOM_SIZE);
    size_t need = size * size * size; /* at most 2^30 */
    if (out_bytes < need)
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT, "%s: out_bytes %zu: must be >= "
                       "size^3 = %zu", fn, out_bytes, need);
    switch (which) {
    case 0: shepp_logan(size, out); break;
    case 1: {
        segcast_status st = marschner_lobb(ctx, size, out);
        if (st != SEGCAST_OK) return st;
        break;
    }
    default: value_noise(size, out); break;
    }
    sc_clear(ctx);
    return SEGCAST_OK;
}
