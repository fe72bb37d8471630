/*
 * segment_weight.c -- the segment weight of eq. 7 and the opacity of a
 * segment, in double and float: the public API over kernel/segment_weight.h
 * (which explains the numerics and is shared with the OpenCL kernels).
 */
#include "internal.h"
#include "kernel/segment_weight.h"

double segcast_segment_weight(double alpha, double n) { return sc_segment_weight(alpha, n); }

double segcast_segment_opacity(double alpha, double n) { return sc_segment_opacity(alpha, n); }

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
