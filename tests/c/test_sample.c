/* test_sample.c -- trilinear reconstruction and the gradient magnitude
 * (lib/sample.c) for every voxel type: exact on linear fields, clamped
 * into the box, a dimension of 1 read at index 0. */
#include "check.h"
#include "internal.h"

#include <stdlib.h>
#include <string.h>

enum { NX = 5, NY = 4, NZ = 3 };

/* f(i, j, k) = base + bx i + by j + bz k: trilinear interpolation
 * reproduces it exactly (up to float rounding) inside the box. */
static const double base = 1000, bx = 7, by = -3, bz = 11;

static double field(double i, double j, double k)
{
    return base + bx * i + by * j + bz * k;
}

static segcast_volume *linear_volume(segcast_dtype type, double offset)
{
    static unsigned char data[NX * NY * NZ * 4];
    for (int k = 0; k < NZ; k++)
        for (int j = 0; j < NY; j++)
            for (int i = 0; i < NX; i++) {
                size_t at = (size_t)i + NX * ((size_t)j + NY * (size_t)k);
                double f = field(i, j, k) + offset;
                switch (type) {
                case SEGCAST_UINT8: ((uint8_t *)data)[at] = (uint8_t)(f - 900); break;
                case SEGCAST_UINT16: ((uint16_t *)data)[at] = (uint16_t)f; break;
                case SEGCAST_INT16: ((int16_t *)data)[at] = (int16_t)f; break;
                case SEGCAST_FLOAT32: ((float *)data)[at] = (float)f; break;
                }
            }
    const size_t dims[3] = {NX, NY, NZ};
    const double spacing[3] = {1, 1, 1};
    segcast_volume *v = NULL;
    CHECK_STATUS(segcast_volume_create(NULL, data, type, dims, spacing, SEGCAST_VOLUME_COPY, &v),
                 SEGCAST_OK);
    return v;
}

static void test_trilinear_every_type(void)
{
    const segcast_dtype types[4] = {SEGCAST_UINT8, SEGCAST_UINT16, SEGCAST_INT16,
                                    SEGCAST_FLOAT32};
    /* Offsets that put int16 below zero and uint16 near its top. */
    const double offsets[4] = {0, 64000, -2000, 0.25};
    for (int t = 0; t < 4; t++) {
        segcast_volume *v = linear_volume(types[t], offsets[t]);
        if (!v) continue;
        double shift = offsets[t] - (types[t] == SEGCAST_UINT8 ? 900 : 0);
        const double points[6][3] = {{0, 0, 0}, {4, 3, 2}, {1.25, 2.5, 0.75},
                                     {3.999, 0.001, 1.5}, {2, 3, 2}, {0.5, 1, 1.9999}};
        for (int p = 0; p < 6; p++) {
            const double *q = points[p];
            double want = field(q[0], q[1], q[2]) + shift;
            float got = sc_sample_trilinear(v, q[0], q[1], q[2]);
            CHECK(fabs(got - want) <= 1e-6 * fabs(want) + 1e-3, "type %d at (%g, %g, %g): "
                  "%.6f, want %.6f", (int)types[t], q[0], q[1], q[2], (double)got, want);
        }
        /* Outside, positions are clamped into the box (NaN to 0). */
        CHECK(sc_sample_trilinear(v, -5, 1, 1) == sc_sample_trilinear(v, 0, 1, 1),
              "type %d: x < 0 not clamped", (int)types[t]);
        CHECK(sc_sample_trilinear(v, 2, 99, 1) == sc_sample_trilinear(v, 2, NY - 1, 1),
              "type %d: y > n - 1 not clamped", (int)types[t]);
        CHECK(sc_sample_trilinear(v, 2, 1, NAN) == sc_sample_trilinear(v, 2, 1, 0),
              "type %d: NaN not clamped to 0", (int)types[t]);
        /* The gradient of the linear field, in data units per voxel: exact
         * inside; at a face the clamped difference spans one voxel, not
         * two, so that component is halved. */
        double g_in = sqrt(bx * bx + by * by + bz * bz);
        double g_face = sqrt(bx * bx / 4 + by * by + bz * bz);
        CHECK_NEAR(sc_gradient_magnitude(v, 2, 1.5, 1), g_in, 1e-3, "gradient inside");
        CHECK_NEAR(sc_gradient_magnitude(v, 0, 1.5, 1), g_face, 1e-3, "gradient at x = 0");
        segcast_volume_release(v);
    }
}

static void test_dimension_of_one(void)
{
    /* 3 x 1 x 2 floats: y has one voxel, read at index 0 for any y. */
    const float data[6] = {1, 2, 3, 10, 20, 30};
    const size_t dims[3] = {3, 1, 2};
    const double spacing[3] = {1, 1, 1};
    segcast_volume *v = NULL;
    CHECK_STATUS(segcast_volume_create(NULL, data, SEGCAST_FLOAT32, dims, spacing,
                                       SEGCAST_VOLUME_BORROW, &v), SEGCAST_OK);
    if (!v) return;
    CHECK_NEAR(sc_sample_trilinear(v, 1.5, 0, 0.5), 0.5 * (2.5 + 25), 1e-5, "middle");
    CHECK_NEAR(sc_sample_trilinear(v, 1.5, 0.7, 0.5), 0.5 * (2.5 + 25), 1e-5, "y ignored");
    CHECK_NEAR(sc_sample_trilinear(v, 2, -3, 1), 30, 0, "last voxel exactly");
    /* x: (16.5 - 5.5) / 2; z: z +- 1 clamp to 1 and 0, (20 - 2) / 2; y: 0. */
    CHECK_NEAR(sc_gradient_magnitude(v, 1, 0, 0.5), sqrt(5.5 * 5.5 + 9.0 * 9.0), 1e-4,
               "gradient with a flat axis");
    segcast_volume_release(v);
}

int main(void)
{
    RUN(test_trilinear_every_type);
    RUN(test_dimension_of_one);
    return TEST_SUMMARY();
}
