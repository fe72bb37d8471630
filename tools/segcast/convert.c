/*
 * convert.c -- voxel types, size checks and the conversion of stored voxels
 * (any byte order, ten types, optional NIfTI scaling) into the library's
 * four types.  Shared by the three readers; no library calls.
 */
#include "reader.h"

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int cli_set_err(char *err, size_t errsize, const char *fmt, ...)
{
    if (err && errsize > 0) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err, errsize, fmt, ap);
        va_end(ap);
    }
    return -1;
}

static const struct {
    cli_stype type;
    const char *name;
    size_t size;
} stypes[] = {
    {CLI_S_INT8, "int8", 1},     {CLI_S_UINT8, "uint8", 1},
    {CLI_S_INT16, "int16", 2},   {CLI_S_UINT16, "uint16", 2},
    {CLI_S_INT32, "int32", 4},   {CLI_S_UINT32, "uint32", 4},
    {CLI_S_INT64, "int64", 8},   {CLI_S_UINT64, "uint64", 8},
    {CLI_S_FLOAT32, "float32", 4}, {CLI_S_FLOAT64, "float64", 8},
};
#define N_STYPES (sizeof stypes / sizeof stypes[0])

size_t cli_stype_size(cli_stype t)
{
    for (size_t i = 0; i < N_STYPES; i++)
        if (stypes[i].type == t) return stypes[i].size;
    return 0;
}

const char *cli_stype_name(cli_stype t)
{
    for (size_t i = 0; i < N_STYPES; i++)
        if (stypes[i].type == t) return stypes[i].name;
    return "unknown";
}

cli_stype cli_stype_parse(const char *name)
{
    for (size_t i = 0; i < N_STYPES; i++)
        if (strcmp(stypes[i].name, name) == 0) return stypes[i].type;
    return CLI_S_NONE;
}

segcast_dtype cli_stype_memory(cli_stype t)
{
    switch (t) {
    case CLI_S_UINT8: return SEGCAST_UINT8;
    case CLI_S_UINT16: return SEGCAST_UINT16;
    case CLI_S_INT8:
    case CLI_S_INT16: return SEGCAST_INT16;
    default: return SEGCAST_FLOAT32;
    }
}

size_t cli_dtype_size(segcast_dtype t)
{
    switch (t) {
    case SEGCAST_UINT8: return 1;
    case SEGCAST_UINT16:
    case SEGCAST_INT16: return 2;
    case SEGCAST_FLOAT32: return 4;
    }
    return 0;
}

const char *cli_dtype_name(segcast_dtype t)
{
    switch (t) {
    case SEGCAST_UINT8: return "uint8";
    case SEGCAST_UINT16: return "uint16";
    case SEGCAST_INT16: return "int16";
    case SEGCAST_FLOAT32: return "float32";
    }
    return "unknown";
}

int cli_host_big_endian(void)
{
    const uint16_t one = 1;
    unsigned char first;
    memcpy(&first, &one, 1);
    return first == 0;
}

void cli_volume_data_free(cli_volume_data *v)
{
    if (!v) return;
    free(v->owned);
    v->owned = NULL;
    v->voxels = NULL;
}

int cli_check_size(const size_t dims[3], cli_stype stored, segcast_dtype mem,
                   uint64_t max_bytes, uint64_t *bytes, char *err,
                   size_t errsize)
{
    if (max_bytes == 0) max_bytes = CLI_DEFAULT_MAX_BYTES;
    uint64_t count = 1;
    for (int a = 0; a < 3; a++) {
        if (dims[a] < 1 || dims[a] > SEGCAST_MAX_DIM)
            return cli_set_err(err, errsize,
                               "size %zu along axis %d: must be in 1..%u",
                               dims[a], a, SEGCAST_MAX_DIM);
        count *= (uint64_t)dims[a]; /* <= 2^48: cannot overflow */
    }
    if (count > SEGCAST_MAX_VOXELS)
        return cli_set_err(err, errsize,
                           "%llu voxels: more than the limit of %llu",
                           (unsigned long long)count,
                           (unsigned long long)SEGCAST_MAX_VOXELS);
    uint64_t stored_bytes = count * cli_stype_size(stored);
    uint64_t mem_bytes = count * cli_dtype_size(mem);
    uint64_t biggest = stored_bytes > mem_bytes ? stored_bytes : mem_bytes;
    if (biggest > max_bytes)
        return cli_set_err(err, errsize,
                           "%zux%zux%zu %s voxels need %llu bytes: more than "
                           "--max-bytes %llu",
                           dims[0], dims[1], dims[2], cli_stype_name(stored),
                           (unsigned long long)biggest,
                           (unsigned long long)max_bytes);
    if (biggest > (uint64_t)SIZE_MAX)
        return cli_set_err(err, errsize, "%llu bytes do not fit in memory here",
                           (unsigned long long)biggest);
    *bytes = stored_bytes;
    return 0;
}

/* One stored voxel at p (file byte order `swap`ped when needed) as double. */
static double load_voxel(const uint8_t *p, cli_stype t, int swap)
{
    uint8_t b[8];
    size_t n = cli_stype_size(t);
    for (size_t i = 0; i < n; i++) b[i] = swap ? p[n - 1 - i] : p[i];
    switch (t) {
    case CLI_S_INT8: { int8_t v; memcpy(&v, b, 1); return v; }
    case CLI_S_UINT8: return b[0];
    case CLI_S_INT16: { int16_t v; memcpy(&v, b, 2); return v; }
    case CLI_S_UINT16: { uint16_t v; memcpy(&v, b, 2); return v; }
    case CLI_S_INT32: { int32_t v; memcpy(&v, b, 4); return v; }
    case CLI_S_UINT32: { uint32_t v; memcpy(&v, b, 4); return v; }
    case CLI_S_INT64: { int64_t v; memcpy(&v, b, 8); return (double)v; }
    case CLI_S_UINT64: { uint64_t v; memcpy(&v, b, 8); return (double)v; }
    case CLI_S_FLOAT32: { float v; memcpy(&v, b, 4); return v; }
    case CLI_S_FLOAT64: { double v; memcpy(&v, b, 8); return v; }
    default: return 0.0;
    }
}

int cli_convert_voxels(const uint8_t *src, void *src_owned, size_t count,
                       int scale, double slope, double inter,
                       cli_volume_data *out, char *err, size_t errsize)
{
    size_t in_size = cli_stype_size(out->stored);
    size_t mem_size = cli_dtype_size(out->type);
    int swap = in_size > 1 && out->big_endian != cli_host_big_endian();
    /* The four library types are stored as they are; every other type is
     * converted, even where the sizes agree (int32 vs float32). */
    int same_type = !scale && strcmp(cli_stype_name(out->stored),
                                     cli_dtype_name(out->type)) == 0;

    /* As it is: no copy when aligned (the library reads typed pointers). */
    if (same_type && !swap && ((uintptr_t)src % mem_size) == 0) {
        out->voxels = src;
        out->owned = src_owned;
        return 0;
    }
    if (same_type && src_owned && ((uintptr_t)src % mem_size) == 0) {
        /* Swap in place. */
        uint8_t *p = (uint8_t *)src;
        for (size_t i = 0; i < count; i++, p += in_size)
            for (size_t j = 0; j < in_size / 2; j++) {
                uint8_t t = p[j];
                p[j] = p[in_size - 1 - j];
                p[in_size - 1 - j] = t;
            }
        out->voxels = src;
        out->owned = src_owned;
        return 0;
    }
    if (count > SIZE_MAX / mem_size) {
        free(src_owned);
        return cli_set_err(err, errsize, "too many voxels");
    }
    void *dst = malloc(count > 0 ? count * mem_size : 1);
    if (!dst) {
        free(src_owned);
        return cli_set_err(err, errsize, "out of memory for %zu voxels", count);
    }
    const uint8_t *p = src;
    for (size_t i = 0; i < count; i++, p += in_size) {
        double v = load_voxel(p, out->stored, swap);
        switch (out->type) {
        case SEGCAST_UINT8: ((uint8_t *)dst)[i] = (uint8_t)v; break;
        case SEGCAST_UINT16: ((uint16_t *)dst)[i] = (uint16_t)v; break;
        case SEGCAST_INT16: ((int16_t *)dst)[i] = (int16_t)v; break;
        case SEGCAST_FLOAT32:
            if (scale) v = v * slope + inter;
            /* Out of float's range the cast is undefined: saturate. */
            if (v > FLT_MAX) v = INFINITY;
            else if (v < -FLT_MAX) v = -INFINITY;
            ((float *)dst)[i] = (float)v;
            break;
        }
    }
    free(src_owned);
    out->voxels = dst;
    out->owned = dst;
    return 0;
}
