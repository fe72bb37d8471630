/*
 * image_compare.c -- the error metrics of the standard scenes (docs/scenes.md):
 * RMSE, PSNR and maximum absolute error over the RGB channels of two
 * premultiplied RGBA images composited over black.
 */
#include "internal.h"

#include <math.h>
#include <stdint.h>

segcast_status segcast_image_compare(const float *rgba_a, const float *rgba_b,
    size_t width, size_t height, double *rmse, double *psnr, double *max_error)
{
    /* No context: the status alone tells what is wrong. */
    if (!rgba_a || !rgba_b) return SEGCAST_ERROR_NULL_ARGUMENT;
    if (width == 0 || height == 0) return SEGCAST_ERROR_INVALID_ARGUMENT;
    if (width > SIZE_MAX / height || width * height > SIZE_MAX / 4)
        return SEGCAST_ERROR_LIMIT;
    size_t pixels = width * height;
    /* Premultiplied over black is C + (1 - A) * 0 = C: the RGB as stored. */
    double sum_sq = 0.0, max_abs = 0.0;
    for (size_t i = 0; i < pixels; i++) {
        for (int c = 0; c < 3; c++) {
            double d = (double)rgba_a[4 * i + c] - (double)rgba_b[4 * i + c];
            double e = fabs(d);
            sum_sq += d * d;
            /* Written so that a NaN channel makes the maximum NaN too
             * instead of being skipped by the comparison. */
            if (e > max_abs || e != e) max_abs = e;
        }
    }
    double r = sqrt(sum_sq / (3.0 * (double)pixels));
    if (rmse) *rmse = r;
    if (psnr) *psnr = r == 0.0 ? INFINITY : 20.0 * log10(1.0 / r);
    if (max_error) *max_error = max_abs;
    return SEGCAST_OK;
}
