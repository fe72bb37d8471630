/*
 * volume.c -- volumes: validation, copy or borrow, the value range, the
 * place in the world (orientation.c), reference counting and queries.
 */
#include "internal.h"

#include <math.h>
#include <string.h>

size_t segcast_dtype_size(segcast_dtype type)
{
    switch (type) {
    case SEGCAST_UINT8: return 1;
    case SEGCAST_UINT16: return 2;
    case SEGCAST_INT16: return 2;
    case SEGCAST_FLOAT32: return 4;
    }
    return 0; /* not a type: callers may pass any integer through the enum */
}

/* The value range of the voxels, NaNs ignored; 0, 0 when every voxel is
 * NaN.  The integer types cannot hold NaN. */
static void value_range(const void *data, segcast_dtype type, size_t count,
                        double *min_out, double *max_out)
{
    double lo = INFINITY, hi = -INFINITY;
    switch (type) {
    case SEGCAST_UINT8: {
        const uint8_t *p = data;
        uint8_t a = p[0], b = p[0];
        for (size_t i = 1; i < count; i++) {
            if (p[i] < a) a = p[i];
            if (p[i] > b) b = p[i];
        }
        lo = a, hi = b;
        break;
    }
    case SEGCAST_UINT16: {
        const uint16_t *p = data;
        uint16_t a = p[0], b = p[0];
        for (size_t i = 1; i < count; i++) {
            if (p[i] < a) a = p[i];
            if (p[i] > b) b = p[i];
        }
        lo = a, hi = b;
        break;
    }
    case SEGCAST_INT16: {
        const int16_t *p = data;
        int16_t a = p[0], b = p[0];
        for (size_t i = 1; i < count; i++) {
            if (p[i] < a) a = p[i];
            if (p[i] > b) b = p[i];
        }
        lo = a, hi = b;
        break;
    }
    case SEGCAST_FLOAT32: {
        const float *p = data;
        float a = INFINITY, b = -INFINITY;
        for (size_t i = 0; i < count; i++) {
            /* Comparisons with NaN are false: NaNs never enter a or b. */
            if (p[i] < a) a = p[i];
            if (p[i] > b) b = p[i];
        }
        lo = a, hi = b;
        break;
    }
    }
    if (!(lo <= hi)) lo = hi = 0.0; /* no value but NaN */
    *min_out = lo;
    *max_out = hi;
}

/* Both public constructors; fn names the one called in messages. */
static segcast_status volume_create(segcast_context *ctx, const char *fn,
    const void *data, segcast_dtype type, const size_t dims[3],
    const double spacing[3], const double origin[3], const double direction[9],
    segcast_volume_mode mode, segcast_volume **out)
{
    if (!out) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: out: is NULL", fn);
    *out = NULL;
    if (!data) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: data: is NULL", fn);
    if (!dims) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: dims: is NULL", fn);
    if (!spacing)
        return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: spacing: is NULL", fn);
    size_t voxel_bytes = segcast_dtype_size(type);
    if (voxel_bytes == 0)
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT, "%s: type %d: must be "
                       "SEGCAST_UINT8, SEGCAST_UINT16, SEGCAST_INT16 or SEGCAST_FLOAT32",
                       fn, (int)type);
    if (mode != SEGCAST_VOLUME_COPY && mode != SEGCAST_VOLUME_BORROW)
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT, "%s: mode %d: must be "
                       "SEGCAST_VOLUME_COPY or SEGCAST_VOLUME_BORROW", fn, (int)mode);
    for (int a = 0; a < 3; a++) {
        if (dims[a] == 0)
            return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                           "%s: dims[%d] 0: must be in 1..%u", fn, a, SEGCAST_MAX_DIM);
        if (dims[a] > SEGCAST_MAX_DIM)
            return sc_fail(ctx, SEGCAST_ERROR_LIMIT, "%s: dims[%d] %zu: must be in 1..%u",
                           fn, a, dims[a], SEGCAST_MAX_DIM);
        if (!isfinite(spacing[a]) || !(spacing[a] > 0.0))
            return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                           "%s: spacing[%d] %g: must be finite and > 0", fn, a, spacing[a]);
    }
    static const double identity[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    double kept[9];
    segcast_status st = sc_direction_prepare(ctx, fn, direction ? direction : identity, kept);
    if (st != SEGCAST_OK) return st;
    double at[3] = {0.0, 0.0, 0.0};
    if (origin) {
        for (int a = 0; a < 3; a++) {
            if (!isfinite(origin[a]))
                return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                               "%s: origin[%d] %g: must be finite", fn, a, origin[a]);
            at[a] = origin[a];
        }
    }
    /* Every world coordinate of the box must be finite, or cameras and
     * rays built from it would be NaN: |w_a| <= |o_a| + the sum of the
     * extents, since the entries of D are at most 1 + 1e-4 in size. */
    double reach = 0.0;
    for (int a = 0; a < 3; a++) reach += (double)(dims[a] - 1) * spacing[a];
    for (int a = 0; a < 3; a++)
        if (!isfinite(fabs(at[a]) + 2.0 * reach))
            return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                           "%s: origin (%g, %g, %g), spacing (%g, %g, %g): the box's world "
                           "coordinates overflow", fn, at[0], at[1], at[2], spacing[0],
                           spacing[1], spacing[2]);
    /* Each dim is <= 2^16, so the product fits in 64 bits; it must also
     * fit the limit and, in bytes, size_t (a concern on 32-bit systems). */
    uint64_t voxels = (uint64_t)dims[0] * (uint64_t)dims[1] * (uint64_t)dims[2];
    if (voxels > SEGCAST_MAX_VOXELS)
        return sc_fail(ctx, SEGCAST_ERROR_LIMIT, "%s: %zu x %zu x %zu voxels: more than "
                       "the limit of %llu", fn, dims[0], dims[1], dims[2],
                       (unsigned long long)SEGCAST_MAX_VOXELS);
    if (voxels > (uint64_t)(SIZE_MAX / voxel_bytes))
        return sc_fail(ctx, SEGCAST_ERROR_LIMIT, "%s: %zu x %zu x %zu voxels of %zu bytes: "
                       "the size overflows size_t", fn, dims[0], dims[1], dims[2],
                       voxel_bytes);
    size_t count = (size_t)voxels;

    segcast_volume *v = sc_calloc(1, sizeof *v);
    if (!v)
        return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY, "%s: volume: out of memory", fn);
    if (mode == SEGCAST_VOLUME_COPY) {
        v->owned = sc_malloc_array(count, voxel_bytes);
        if (!v->owned) {
            sc_free(v);
            return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY, "%s: copy of %zu x %zu x %zu "
                           "voxels (%zu bytes each): out of memory", fn, dims[0], dims[1],
                           dims[2], voxel_bytes);
        }
        memcpy(v->owned, data, count * voxel_bytes);
        v->data = v->owned;
    } else {
        v->owned = NULL;
        v->data = data;
    }
    if (pthread_mutex_init(&v->accel_lock, NULL) != 0) {
        sc_free(v->owned);
        sc_free(v);
        return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY,
                       "%s: the volume's mutex could not be initialised", fn);
    }
    v->refs = 1;
    v->id = sc_next_id();
    v->type = type;
    v->identity = memcmp(kept, identity, sizeof kept) == 0;
    for (int a = 0; a < 3; a++) {
        v->dims[a] = dims[a];
        v->spacing[a] = spacing[a];
        v->origin[a] = at[a];
        /* == 0.0 also holds for -0.0, which moves nothing either. */
        if (at[a] != 0.0) v->identity = 0;
    }
    memcpy(v->direction, kept, sizeof kept);
    value_range(v->data, type, count, &v->min_value, &v->max_value);
    v->accel = NULL;
    sc_clear(ctx);
    *out = v;
    return SEGCAST_OK;
}

segcast_status segcast_volume_create(segcast_context *ctx,
    const void *data, segcast_dtype type, const size_t dims[3],
    const double spacing[3], segcast_volume_mode mode, segcast_volume **out)
{
    return volume_create(ctx, "segcast_volume_create", data, type, dims, spacing, NULL,
                         NULL, mode, out);
}

segcast_status segcast_volume_create_oriented(segcast_context *ctx,
    const void *data, segcast_dtype type, const size_t dims[3],
    const double spacing[3], const double origin[3], const double direction[9],
    segcast_volume_mode mode, segcast_volume **out)
{
    return volume_create(ctx, "segcast_volume_create_oriented", data, type, dims, spacing,
                         origin, direction, mode, out);
}

void segcast_volume_retain(segcast_volume *volume)
{
    if (volume) sc_ref_inc(&volume->refs);
}

void segcast_volume_release(segcast_volume *volume)
{
    if (!volume || sc_ref_dec(&volume->refs) != 0) return;
    sc_accel_free(volume->accel);
    sc_free(volume->gradients);
    pthread_mutex_destroy(&volume->accel_lock);
    sc_free(volume->owned);
    sc_free(volume);
}

segcast_status segcast_volume_info(const segcast_volume *volume,
    size_t dims[3], double spacing[3], segcast_dtype *type,
    double *min_value, double *max_value)
{
    if (!volume) return SEGCAST_ERROR_NULL_ARGUMENT; /* no context for a message */
    for (int a = 0; a < 3; a++) {
        if (dims) dims[a] = volume->dims[a];
        if (spacing) spacing[a] = volume->spacing[a];
    }
    if (type) *type = volume->type;
    if (min_value) *min_value = volume->min_value;
    if (max_value) *max_value = volume->max_value;
    return SEGCAST_OK;
}

segcast_status segcast_volume_orientation(const segcast_volume *volume,
    double origin[3], double direction[9])
{
    if (!volume) return SEGCAST_ERROR_NULL_ARGUMENT; /* no context for a message */
    if (origin) memcpy(origin, volume->origin, sizeof volume->origin);
    if (direction) memcpy(direction, volume->direction, sizeof volume->direction);
    return SEGCAST_OK;
}
