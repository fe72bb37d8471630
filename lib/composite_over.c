/*
 * composite_over.c -- segcast_composite_over: sort-last compositing of
 * partial premultiplied images (bricks rendered with a region, by other
 * threads, processes or machines) with the `over` operator, front to back.
 */
#include "internal.h"

#include <stdint.h>

/* The pixels [lo, hi) that a part of `count` pixels at `offset` shares with
 * a destination of `size` pixels at `dest` (64-bit: no overflow). */
static void overlap(uint32_t dest, uint32_t size, uint32_t offset, uint32_t count,
                    uint64_t *lo, uint64_t *hi)
{
    uint64_t a = dest > offset ? dest : offset;
    uint64_t b_dest = (uint64_t)dest + size, b_part = (uint64_t)offset + count;
    uint64_t b = b_dest < b_part ? b_dest : b_part;
    *lo = a;
    *hi = b > a ? b : a;
}

segcast_status segcast_composite_over(segcast_context *ctx, float *rgba, size_t rgba_floats,
    uint32_t x, uint32_t y, uint32_t width, uint32_t height,
    const segcast_image_part *parts, size_t count)
{
    static const char fn[] = "segcast_composite_over";
    if (!rgba && (size_t)width * height > 0)
        return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: rgba: is NULL", fn);
    if (!parts && count > 0)
        return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: parts: is NULL (count %zu)", fn,
                       count);
    if ((uint64_t)width * height > SIZE_MAX / 4)
        return sc_fail(ctx, SEGCAST_ERROR_LIMIT, "%s: %u x %u pixels overflow size_t", fn,
                       (unsigned)width, (unsigned)height);
    if (rgba_floats < (size_t)width * height * 4)
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                       "%s: rgba_floats %zu: fewer than 4 x %u x %u", fn, rgba_floats,
                       (unsigned)width, (unsigned)height);
    /* Check every part before writing anything: a failed call leaves the
     * destination as it was. */
    for (size_t i = 0; i < count; i++) {
        const segcast_image_part *p = &parts[i];
        if ((uint64_t)p->width * p->height > SIZE_MAX / 4)
            return sc_fail(ctx, SEGCAST_ERROR_LIMIT, "%s: parts[%zu]: %u x %u pixels overflow "
                           "size_t", fn, i, (unsigned)p->width, (unsigned)p->height);
        if (!p->rgba && p->width > 0 && p->height > 0)
            return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: parts[%zu].rgba: is NULL "
                           "for %u x %u pixels", fn, i, (unsigned)p->width, (unsigned)p->height);
    }
    sc_clear(ctx);
    for (size_t i = 0; i < count; i++) {
        const segcast_image_part *p = &parts[i];
        uint64_t x0, x1, y0, y1;
        overlap(x, width, p->x, p->width, &x0, &x1);
        overlap(y, height, p->y, p->height, &y0, &y1);
        for (uint64_t row = y0; row < y1; row++) {
            float *d = rgba + 4 * ((size_t)(row - y) * width + (size_t)(x0 - x));
            const float *s = p->rgba + 4 * ((size_t)(row - p->y) * p->width + (size_t)(x0 - p->x));
            for (uint64_t col = x0; col < x1; col++, d += 4, s += 4) {
                /* dest over part, premultiplied: the part shows through
                 * what is in front of it (eq. 2 applied to whole images).
                 * Float32 operations in this order, no fused multiply-add
                 * (the build has -ffp-contract=off): numpy's
                 * d + (1 - d[3]) * s gives the same bits. */
                float through = 1.0f - d[3];
                for (int c = 0; c < 4; c++) d[c] = d[c] + through * s[c];
            }
        }
    }
    return SEGCAST_OK;
}
