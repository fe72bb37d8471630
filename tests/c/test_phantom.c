/* test_phantom.c -- the built-in phantoms have the documented values:
 * Shepp-Logan's intensity levels and a few known voxels, Marschner-Lobb's
 * formula at known points, and value noise that is deterministic, spans
 * 0..255 and decorrelates within a few voxels. */
#include "check.h"
#include "segcast.h"

#include <stdlib.h>
#include <string.h>

static uint8_t *make(const char *name, size_t n)
{
    uint8_t *p = malloc(n * n * n);
    if (!p) exit(2);
    segcast_status st = segcast_phantom(NULL, name, n, p, n * n * n);
    CHECK(st == SEGCAST_OK, "%s %zu: %s", name, n, segcast_status_name(st));
    return p;
}

/* The voxel nearest to (x, y, z) in [-1, 1]^3 on an n^3 grid. */
static uint8_t at(const uint8_t *p, size_t n, double x, double y, double z)
{
    size_t i = (size_t)((x + 1) * 0.5 * (double)(n - 1) + 0.5);
    size_t j = (size_t)((y + 1) * 0.5 * (double)(n - 1) + 0.5);
    size_t k = (size_t)((z + 1) * 0.5 * (double)(n - 1) + 0.5);
    return p[i + n * (j + n * k)];
}

static void test_shepp_logan_levels(void)
{
    const size_t n = 129; /* voxel centres at multiples of 1/64 */
    uint8_t *p = make("shepp-logan", n);
    int seen[256] = {0};
    for (size_t i = 0; i < n * n * n; i++) seen[p[i]] = 1;
    /* Background and ventricles 0, brain 51, features 77 and 102 (153
     * where two overlap), skull 255: nothing else. */
    const int levels[6] = {0, 51, 77, 102, 153, 255};
    int others = 0;
    for (int v = 0; v < 256; v++) {
        int expected = 0;
        for (int l = 0; l < 6; l++) expected |= v == levels[l];
        if (seen[v] && !expected) others++;
    }
    CHECK(others == 0, "%d unexpected levels", others);
    CHECK(seen[0] && seen[51] && seen[102] && seen[255], "a main level is missing");
    CHECK(at(p, n, 0, 0, 0) == 51, "centre: brain, got %d", at(p, n, 0, 0, 0));
    CHECK(at(p, n, 0, 0.9, 0) == 255, "y = 0.9: skull, got %d", at(p, n, 0, 0.9, 0));
    CHECK(at(p, n, 0, 0, 0.89) == 255, "z = 0.89: skull, got %d", at(p, n, 0, 0, 0.89));
    CHECK(at(p, n, 0.95, 0, 0) == 0, "x = 0.95: outside, got %d", at(p, n, 0.95, 0, 0));
    CHECK(at(p, n, -0.22, 0, -0.25) == 0, "left ventricle, got %d", at(p, n, -0.22, 0, -0.25));
    CHECK(at(p, n, 0, 0.35, -0.25) == 102, "ellipsoid e, got %d", at(p, n, 0, 0.35, -0.25));
    CHECK(at(p, n, 0, 0.125, -0.25) == 153, "f inside e, got %d", at(p, n, 0, 0.125, -0.25));
    free(p);
}

static void test_marschner_lobb_formula(void)
{
    const size_t n = 65;
    uint8_t *p = make("marschner-lobb", n);
    const double pi = 3.14159265358979323846;
    /* rho = (1 - sin(pi z / 2) + 0.25 (1 + cos(12 pi cos(pi r / 2)))) / 2.5 */
    for (int t = 0; t < 50; t++) {
        size_t i = (size_t)(t * 7) % n, j = (size_t)(t * 13 + 5) % n, k = (size_t)(t * 29 + 1) % n;
        double x = -1 + 2.0 * i / (n - 1), y = -1 + 2.0 * j / (n - 1), z = -1 + 2.0 * k / (n - 1);
        double r = sqrt(x * x + y * y);
        double rho = (1 - sin(pi * z / 2) + 0.25 * (1 + cos(2 * pi * 6 * cos(pi * r / 2)))) / 2.5;
        int want = (int)floor(255 * rho + 0.5);
        int got = p[i + n * (j + n * k)];
        CHECK(abs(got - want) <= 1, "(%zu, %zu, %zu): %d, want %d", i, j, k, got, want);
    }
    CHECK(at(p, n, 0, 0, 0) == 153, "centre %d, want round(255 * 0.6)", at(p, n, 0, 0, 0));
    CHECK(at(p, n, 0, 0, 1) == 51, "top centre %d, want round(255 * 0.2)", at(p, n, 0, 0, 1));
    free(p);
}

static void test_noise_properties(void)
{
    const size_t n = 64;
    uint8_t *p = make("noise", n);
    uint8_t *q = make("noise", n);
    CHECK(memcmp(p, q, n * n * n) == 0, "two calls differ");
    /* Deterministic on every machine: integer arithmetic only, so the
     * bytes are pinned by a checksum (FNV-1a 64 of the 40^3 phantom). */
    uint8_t *r = make("noise", 40);
    uint64_t h = 1469598103934665603ull;
    for (size_t i = 0; i < 40 * 40 * 40; i++) {
        h ^= r[i];
        h *= 1099511628211ull;
    }
    CHECK(h == 0xd6c7fc3980cf4cb1ull, "checksum %016llx", (unsigned long long)h);
    double mean = 0;
    int lo = 255, hi = 0;
    for (size_t i = 0; i < n * n * n; i++) {
        mean += p[i];
        if (p[i] < lo) lo = p[i];
        if (p[i] > hi) hi = p[i];
    }
    mean /= (double)(n * n * n);
    CHECK(fabs(mean - 127.5) < 8, "mean %g", mean);
    CHECK(lo < 20 && hi > 235, "range %d .. %d", lo, hi);
    /* Smooth at one voxel, (nearly) uncorrelated at eight along x. */
    double corr[9];
    for (int lag = 0; lag <= 8; lag++) {
        double c = 0, v = 0;
        for (size_t jk = 0; jk < n * n; jk++)
            for (size_t i = 0; i + (size_t)lag < n; i++) {
                double a = p[i + n * jk] - mean, b = p[i + (size_t)lag + n * jk] - mean;
                c += a * b;
                v += a * a;
            }
        corr[lag] = c / v;
    }
    CHECK(corr[1] > 0.7, "lag 1 correlation %g: not smooth", corr[1]);
    CHECK(fabs(corr[8]) < 0.1, "lag 8 correlation %g: too coherent", corr[8]);
    free(p);
    free(q);
    free(r);
}

int main(void)
{
    RUN(test_shepp_logan_levels);
    RUN(test_marschner_lobb_formula);
    RUN(test_noise_properties);
    return TEST_SUMMARY();
}
