/* test_segment_weight.c -- eq. 7: W(A, n) = sum_{k<n} (1-A)^k and the
 * segment opacity A W = 1 - (1-A)^n, in double and float, against a long
 * double reference (x87 extended: 11 more bits than double, and denormal
 * doubles are normal numbers there, so n A keeps its digits). */
#include "check.h"
#include "segcast.h"

#include <float.h>
#include <math.h>
#include <stdint.h>

/* Reference W in long double. */
static long double ref_weight(long double a, long double n)
{
    if (n == 0.0L) return 0.0L;
    if (a == 0.0L) return n;
    return -expm1l(n * log1pl(-a)) / a;
}

/* Reference (1 - A)^n. */
static long double ref_transmit(long double a, long double n)
{
    if (n == 0.0L) return 1.0L;
    return expl(n * log1pl(-a));
}

/* The spacing of doubles (mant = 52) or floats (23) at |x|, never below
 * the smallest denormal of the type. */
static long double ulp_of(long double x, int mant, long double tiny)
{
    int e;
    if (x == 0.0L) return tiny;
    frexpl(fabsl(x), &e); /* |x| in [2^(e-1), 2^e) */
    long double u = ldexpl(1.0L, e - 1 - mant);
    return u < tiny ? tiny : u;
}

static const double grid_n[] = {0, 1, 2, 3, 5, 100, 1e4, 1e6};
#define N_COUNT (sizeof grid_n / sizeof grid_n[0])
#define A_COUNT 9

static void grid_a_double(double a[A_COUNT])
{
    a[0] = 0.0; a[1] = nextafter(0.0, 1.0); a[2] = 1e-30; a[3] = 1e-12; a[4] = 1e-7;
    a[5] = 1e-3; a[6] = 0.5; a[7] = 1.0 - ldexp(1.0, -24); a[8] = 1.0;
}

static void grid_a_float(float a[A_COUNT])
{
    a[0] = 0.0f; a[1] = nextafterf(0.0f, 1.0f); a[2] = 1e-30f; a[3] = 1e-12f; a[4] = 1e-7f;
    a[5] = 1e-3f; a[6] = 0.5f; a[7] = 1.0f - ldexpf(1.0f, -24); a[8] = 1.0f;
}

static void test_double_grid_against_reference(void)
{
    double a[A_COUNT];
    grid_a_double(a);
    for (int i = 0; i < A_COUNT; i++) {
        for (size_t j = 0; j < N_COUNT; j++) {
            double n = grid_n[j];
            double w = segcast_segment_weight(a[i], n);
            long double ref = ref_weight(a[i], n);
            CHECK(isfinite(w), "W(%g, %g) = %g", a[i], n, w);
            long double ulps = fabsl((long double)w - ref) / ulp_of(ref, 52, 0x1p-1074L);
            CHECK(ulps <= 16.0L, "W(%g, %g) = %.17g, ref %.20Lg: %.1Lf ulp", a[i], n, w, ref, ulps);
            /* eq. 7: (1 - A)^n = 1 - A W */
            long double lhs = ref_transmit(a[i], n), rhs = 1.0L - (long double)a[i] * w;
            CHECK(fabsl(lhs - rhs) <= 4e-15L, "(1-A)^n = 1 - A W at A %g, n %g: %.20Lg vs %.20Lg",
                  a[i], n, lhs, rhs);
            double op = segcast_segment_opacity(a[i], n);
            long double op_ref = 1.0L - lhs;
            if (n != 0.0 && a[i] != 0.0) op_ref = -expm1l(n * log1pl(-(long double)a[i]));
            ulps = fabsl((long double)op - op_ref) / ulp_of(op_ref, 52, 0x1p-1074L);
            CHECK(ulps <= 16.0L, "opacity(%g, %g) = %.17g, ref %.20Lg: %.1Lf ulp",
                  a[i], n, op, op_ref, ulps);
            CHECK(op >= 0.0 && op <= 1.0, "opacity(%g, %g) = %g", a[i], n, op);
        }
    }
}

static void test_float_grid_against_reference(void)
{
    float a[A_COUNT];
    grid_a_float(a);
    for (int i = 0; i < A_COUNT; i++) {
        for (size_t j = 0; j < N_COUNT; j++) {
            float n = (float)grid_n[j];
            float w = segcast_segment_weightf(a[i], n);
            long double ref = ref_weight(a[i], n);
            CHECK(isfinite(w), "Wf(%g, %g) = %g", (double)a[i], (double)n, (double)w);
            long double ulps = fabsl((long double)w - ref) / ulp_of(ref, 23, 0x1p-149L);
            CHECK(ulps <= 8.0L, "Wf(%g, %g) = %.9g, ref %.20Lg: %.1Lf ulp", (double)a[i],
                  (double)n, (double)w, ref, ulps);
            long double lhs = ref_transmit(a[i], n), rhs = 1.0L - (long double)a[i] * w;
            CHECK(fabsl(lhs - rhs) <= 1e-6L, "float (1-A)^n = 1 - A W at A %g, n %g",
                  (double)a[i], (double)n);
            float op = segcast_segment_opacityf(a[i], n);
            long double op_ref = 1.0L - lhs;
            if (n != 0.0f && a[i] != 0.0f) op_ref = -expm1l(n * log1pl(-(long double)a[i]));
            ulps = fabsl((long double)op - op_ref) / ulp_of(op_ref, 23, 0x1p-149L);
            CHECK(ulps <= 8.0L, "opacityf(%g, %g) = %.9g, ref %.20Lg: %.1Lf ulp",
                  (double)a[i], (double)n, (double)op, op_ref, ulps);
        }
    }
}

/* The exact values the header promises. */
static void test_exact_limits(void)
{
    double tiny = nextafter(0.0, 1.0);
    float tinyf = nextafterf(0.0f, 1.0f);
    for (size_t j = 0; j < N_COUNT; j++) {
        double n = grid_n[j];
        CHECK(segcast_segment_weight(0.0, n) == n, "W(0, %g) must be n", n);
        CHECK(segcast_segment_weight(tiny, n) == n, "W(denormal, %g) = %.17g must be n", n,
              segcast_segment_weight(tiny, n));
        CHECK(segcast_segment_weight(1e-300, n) == n, "W(1e-300, %g) must be n", n);
        CHECK(segcast_segment_weightf(tinyf, (float)n) == (float)n, "Wf(denormal, %g)", n);
        CHECK(segcast_segment_weightf(1e-38f, (float)n) == (float)n, "Wf(1e-38, %g)", n);
        if (n >= 1) {
            CHECK(segcast_segment_weight(1.0, n) == 1.0, "W(1, %g) must be 1", n);
            CHECK(segcast_segment_weightf(1.0f, (float)n) == 1.0f, "Wf(1, %g) must be 1", n);
            CHECK(segcast_segment_opacity(1.0, n) == 1.0, "opacity(1, %g) must be 1", n);
        }
    }
    CHECK(segcast_segment_weight(0.3, 0.0) == 0.0, "W(A, 0) must be 0");
    CHECK(segcast_segment_weightf(0.3f, 0.0f) == 0.0f, "Wf(A, 0) must be 0");
    CHECK(segcast_segment_opacity(0.3, 0.0) == 0.0, "opacity(A, 0) must be 0");
    CHECK(segcast_segment_weight(0.3, 1.0) == 1.0, "W(A, 1) must be 1");
    CHECK(segcast_segment_opacity(0.3, 1.0) == 0.3, "opacity(A, 1) must be A");
    /* Integer n: the finite geometric sum. */
    CHECK_NEAR(segcast_segment_weight(0.5, 3.0), 1.75, 1e-15, "W(0.5, 3) = 1 + 0.5 + 0.25");
    CHECK_NEAR(segcast_segment_weight(0.25, 2.0), 1.75, 1e-15, "W(0.25, 2) = 1 + 0.75");
}

/* Deterministic 64-bit generator for the dense sweeps. */
static uint64_t rng_state = 0x9E3779B97F4A7C15ull;
static double uniform01(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (double)(rng_state >> 11) * 0x1p-53;
}

/* Random A log-uniform in [1e-320, 1] and n log-uniform in [1e-3, 1e9]:
 * finite, within bounds, close to the reference. */
static void test_random_sweep(void)
{
    int bad = 0;
    for (int t = 0; t < 200000 && bad < 5; t++) {
        double a = t % 7 == 0 ? uniform01() : pow(10.0, -320.0 * uniform01());
        double n = t % 5 == 0 ? floor(1000.0 * uniform01()) : pow(10.0, -3.0 + 12.0 * uniform01());
        double w = segcast_segment_weight(a, n);
        long double ref = ref_weight(a, n);
        long double ulps = fabsl((long double)w - ref) / ulp_of(ref, 52, 0x1p-1074L);
        int ok = isfinite(w) && ulps <= 16.0L;
        if (n >= 1.0) ok = ok && w >= 1.0 && w <= n;
        else ok = ok && w >= n && w <= 1.0;
        float wf = segcast_segment_weightf((float)a, (float)n);
        long double reff = ref_weight((float)a, (float)n);
        ok = ok && isfinite(wf) &&
             fabsl((long double)wf - reff) / ulp_of(reff, 23, 0x1p-149L) <= 8.0L;
        if (!ok) bad++;
        CHECK(ok, "A %.17g n %.17g: W %.17g (ref %.20Lg, %.1Lf ulp), Wf %.9g (ref %.12Lg)",
              a, n, w, ref, ulps, (double)wf, reff);
    }
}

static void test_bounds_and_monotone_in_n(void)
{
    double a[A_COUNT];
    grid_a_double(a);
    for (int i = 0; i < A_COUNT; i++) {
        double prev = -1.0;
        for (size_t j = 0; j < N_COUNT; j++) {
            double n = grid_n[j], w = segcast_segment_weight(a[i], n);
            if (n >= 1) CHECK(w >= 1.0 && w <= n, "1 <= W(%g, %g) = %.17g <= n", a[i], n, w);
            CHECK(w >= prev, "W(%g, n) not monotone at n = %g: %.17g < %.17g", a[i], n, w, prev);
            prev = w;
        }
    }
    /* Dense sweeps in n, across the switch between the series (n A tiny)
     * and the closed form: monotone step by step. */
    const double alphas[] = {1e-12, 1e-9, 3e-7, 1e-6, 1e-3, 0.5};
    for (size_t i = 0; i < sizeof alphas / sizeof alphas[0]; i++) {
        double prev = 0.0, prev_n = 0.0;
        int bad = 0;
        for (int s = 0; s <= 200000 && bad < 3; s++) {
            double n = pow(10.0, -2.0 + 12.0 * s / 200000.0);
            double w = segcast_segment_weight(alphas[i], n);
            if (w < prev) bad++;
            CHECK(w >= prev, "W(%g, n) decreases from n %.17g (%.17g) to n %.17g (%.17g)",
                  alphas[i], prev_n, prev, n, w);
            prev = w;
            prev_n = n;
        }
    }
}

static void test_nan_outside_domain(void)
{
    const double bad_a[] = {-1e-300, -0.5, nextafter(1.0, 2.0), 2.0, NAN, INFINITY, -INFINITY};
    const double bad_n[] = {-1e-300, -1.0, NAN, INFINITY, -INFINITY};
    const float bad_af[] = {-1e-40f, -0.5f, 1.0f + 0x1p-23f, 2.0f, NAN, INFINITY, -INFINITY};
    const float bad_nf[] = {-1e-40f, -1.0f, NAN, INFINITY, -INFINITY};
    for (size_t i = 0; i < sizeof bad_a / sizeof bad_a[0]; i++) {
        CHECK(isnan(segcast_segment_weight(bad_a[i], 2.0)), "W(%g, 2) must be NaN", bad_a[i]);
        CHECK(isnan(segcast_segment_opacity(bad_a[i], 2.0)), "opacity(%g, 2) must be NaN", bad_a[i]);
        CHECK(isnan(segcast_segment_weightf(bad_af[i], 2.0f)), "Wf(%g, 2) must be NaN",
              (double)bad_af[i]);
        CHECK(isnan(segcast_segment_opacityf(bad_af[i], 2.0f)), "opacityf(%g, 2) must be NaN",
              (double)bad_af[i]);
    }
    for (size_t i = 0; i < sizeof bad_n / sizeof bad_n[0]; i++) {
        CHECK(isnan(segcast_segment_weight(0.5, bad_n[i])), "W(0.5, %g) must be NaN", bad_n[i]);
        CHECK(isnan(segcast_segment_weight(0.0, bad_n[i])), "W(0, %g) must be NaN", bad_n[i]);
        CHECK(isnan(segcast_segment_weight(1.0, bad_n[i])), "W(1, %g) must be NaN", bad_n[i]);
        CHECK(isnan(segcast_segment_opacity(0.5, bad_n[i])), "opacity(0.5, %g) must be NaN", bad_n[i]);
        CHECK(isnan(segcast_segment_weightf(0.5f, bad_nf[i])), "Wf(0.5, %g) must be NaN",
              (double)bad_nf[i]);
        CHECK(isnan(segcast_segment_opacityf(0.5f, bad_nf[i])), "opacityf(0.5, %g) must be NaN",
              (double)bad_nf[i]);
    }
}

int main(void)
{
    RUN(test_double_grid_against_reference);
    RUN(test_float_grid_against_reference);
    RUN(test_exact_limits);
    RUN(test_random_sweep);
    RUN(test_bounds_and_monotone_in_n);
    RUN(test_nan_outside_domain);
    return TEST_SUMMARY();
}
