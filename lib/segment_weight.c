/*
 * segment_weight.c -- the segment weight of eq. 7 and the opacity of a
 * segment, in double and float.
 *
 *   W(A, n) = sum_{k=0}^{n-1} (1 - A)^k = (1 - (1 - A)^n) / A,
 *   (1 - A)^n = 1 - A W(A, n)                                  (eq. 7)
 *
 * extended to real n >= 0 by the closed form.  Written naively the closed
 * form is 0/0 as A -> 0 and loses every digit in float once A is below the
 * epsilon; the stable form is A W = -expm1(n log1p(-A)).  For n A tiny the
 * binomial series W = n - C(n,2) A + C(n,3) A^2 - ... is used instead: it is
 * exact to rounding there, also for denormal A, where the product n A that
 * the closed form needs has already lost its digits to gradual underflow.
 */
#include "internal.h"

#include <math.h>

/* The series is used while |term j+1 / term j| = |n - j| A / (j + 1) stays
 * below 2.5e-6 for j = 1, 2, 3; the first neglected term is then below
 * (2.5e-6)^3 = 1.6e-17 of W, under half an ulp of double. */
#define SERIES_LIMIT 5e-6

/* Arguments outside the domain: A in [0, 1], n finite and >= 0. */
static int outside_domain(double alpha, double n)
{
    return !(alpha >= 0.0 && alpha <= 1.0) || !(n >= 0.0) || isinf(n);
}

/* The weight for 0 < A < 1, n > 0 (the edge cases are answered first). */
static double weight_inside(double alpha, double n)
{
    double m = n > 3.0 ? n : 3.0;
    double w;
    if (m * alpha <= SERIES_LIMIT) {
        /* W = n - n(n-1)/2 A + n(n-1)(n-2)/6 A^2, Horner in A. */
        w = n * (1.0 - (n - 1.0) / 2.0 * alpha * (1.0 - (n - 2.0) / 3.0 * alpha));
    } else {
        w = -expm1(n * log1p(-alpha)) / alpha;
    }
    /* W lies between n and 1: W = n at A = 0, W = 1 at A = 1, monotone in
     * A between.  Clamping keeps 1 <= W <= n (n >= 1) against the last
     * rounding. */
    double lo = n < 1.0 ? n : 1.0, hi = n < 1.0 ? 1.0 : n;
    return w < lo ? lo : (w > hi ? hi : w);
}

double segcast_segment_weight(double alpha, double n)
{
    if (outside_domain(alpha, n)) return NAN;
    if (n == 0.0) return 0.0;
    if (alpha == 0.0) return n;
    if (alpha == 1.0) return 1.0;   /* (1 - 1)^n = 0 for every n > 0 */
    if (n == 1.0) return 1.0;
    return weight_inside(alpha, n);
}

double segcast_segment_opacity(double alpha, double n)
{
    if (outside_domain(alpha, n)) return NAN;
    if (n == 0.0 || alpha == 0.0) return 0.0;
    if (alpha == 1.0) return 1.0;
    if (n == 1.0) return alpha;
    double m = n > 3.0 ? n : 3.0;
    /* Directly 1 - (1 - A)^n where it is stable (so it never exceeds 1);
     * A W by the series where n A is tiny. */
    double sa = m * alpha <= SERIES_LIMIT ? alpha * weight_inside(alpha, n)
                                          : -expm1(n * log1p(-alpha));
    return sa < 0.0 ? 0.0 : (sa > 1.0 ? 1.0 : sa);
}

/* The float versions compute in double and round once, so they are within
 * half an ulp of float of the double result (plus its own few ulp of
 * double).  Bounds survive the rounding: 1 and n are floats. */
float segcast_segment_weightf(float alpha, float n)
{
    return (float)segcast_segment_weight((double)alpha, (double)n);
}

float segcast_segment_opacityf(float alpha, float n)
{
    return (float)segcast_segment_opacity((double)alpha, (double)n);
}
