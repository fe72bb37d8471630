/*
 * kernel/segment_weight.h -- the segment weight of eq. 7 and the opacity
 * of a segment, in sc_real (lib/segment_weight.c is the public double API
 * over these).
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
 * On OpenCL expm1 and log1p are the device's, so the last bits may differ
 * from glibc's.
 */
#ifndef SC_KERNEL_SEGMENT_WEIGHT_H
#define SC_KERNEL_SEGMENT_WEIGHT_H

#include "kernel/types.h"

/* The series is used while |term j+1 / term j| = |n - j| A / (j + 1) stays
 * below 2.5e-6 for j = 1, 2, 3; the first neglected term is then below
 * (2.5e-6)^3 = 1.6e-17 of W, under half an ulp of double. */
#define SC_SERIES_LIMIT 5e-6

/* Arguments outside the domain: A in [0, 1], n finite and >= 0. */
SC_KINLINE int sc_weight_outside_domain(sc_real alpha, sc_real n)
{
    return !(alpha >= 0.0 && alpha <= 1.0) || !(n >= 0.0) || isinf(n);
}

/* The weight for 0 < A < 1, n > 0 (the edge cases are answered first). */
SC_KINLINE sc_real sc_weight_inside(sc_real alpha, sc_real n)
{
    sc_real m = n > 3.0 ? n : 3.0;
    sc_real w;
    if (m * alpha <= SC_SERIES_LIMIT) {
        /* W = n - n(n-1)/2 A + n(n-1)(n-2)/6 A^2, Horner in A. */
        w = n * (1.0 - (n - 1.0) / 2.0 * alpha * (1.0 - (n - 2.0) / 3.0 * alpha));
    } else {
        w = -expm1(n * log1p(-alpha)) / alpha;
    }
    /* W lies between n and 1: W = n at A = 0, W = 1 at A = 1, monotone in
     * A between.  Clamping keeps 1 <= W <= n (n >= 1) against the last
     * rounding. */
    sc_real lo = n < 1.0 ? n : 1.0, hi = n < 1.0 ? 1.0 : n;
    return w < lo ? lo : (w > hi ? hi : w);
}

/* W(A, n); NaN outside the domain. */
SC_KINLINE sc_real sc_segment_weight(sc_real alpha, sc_real n)
{
    if (sc_weight_outside_domain(alpha, n)) return NAN;
    if (n == 0.0) return 0.0;
    if (alpha == 0.0) return n;
    if (alpha == 1.0) return 1.0;   /* (1 - 1)^n = 0 for every n > 0 */
    if (n == 1.0) return 1.0;
    return sc_weight_inside(alpha, n);
}

/* 1 - (1 - A)^n = A W(A, n); NaN outside the domain. */
SC_KINLINE sc_real sc_segment_opacity(sc_real alpha, sc_real n)
{
    if (sc_weight_outside_domain(alpha, n)) return NAN;
    if (n == 0.0 || alpha == 0.0) return 0.0;
    if (alpha == 1.0) return 1.0;
    if (n == 1.0) return alpha;
    sc_real m = n > 3.0 ? n : 3.0;
    /* Directly 1 - (1 - A)^n where it is stable (so it never exceeds 1);
     * A W by the series where n A is tiny. */
    sc_real sa = m * alpha <= SC_SERIES_LIMIT ? alpha * sc_weight_inside(alpha, n)
                                              : -expm1(n * log1p(-alpha));
    return sa < 0.0 ? 0.0 : (sa > 1.0 ? 1.0 : sa);
}

#endif /* SC_KERNEL_SEGMENT_WEIGHT_H */
