/*
 * nifti.c -- the NIfTI-1 reader (nifti.nimh.nih.gov/nifti-1), .nii and
 * .nii.gz, single-file ("n+1") only.
 *
 * The byte order is found from sizeof_hdr (348, or 348 byte-swapped).
 * dim[1..3] are the volume; dim[0] < 3 counts missing axes as 1, and axes
 * 4..7 must be 1 (one volume, no time series).  Datatypes 2 (uint8),
 * 4 (int16), 512 (uint16) and 16 (float32) are read as they are; 256 (int8)
 * widens to int16; 8, 768, 1024, 1280 (32/64-bit integers) and 64 (float64)
 * are converted to float32; complex and RGB types are rejected.  Spacing is
 * |pixdim[1..3]|.  scl_slope/scl_inter are applied (voxels become float32)
 * when the slope is finite, non-zero and not (1, 0) with the intercept; a
 * zero slope means "no scaling" in the standard.
 */
#include "reader.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define NIFTI_HEADER 348

static uint32_t get_u32(const uint8_t *p, int big)
{
    return big ? (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3]
               : (uint32_t)p[3] << 24 | (uint32_t)p[2] << 16 | (uint32_t)p[1] << 8 | p[0];
}
static int16_t get_i16(const uint8_t *p, int big)
{
    uint16_t u = big ? (uint16_t)(p[0] << 8 | p[1]) : (uint16_t)(p[1] << 8 | p[0]);
    int16_t v;
    memcpy(&v, &u, 2);
    return v;
}
static float get_f32(const uint8_t *p, int big)
{
    uint32_t u = get_u32(p, big);
    float f;
    memcpy(&f, &u, 4);
    return f;
}

static cli_stype nifti_type(int datatype)
{
    switch (datatype) {
    case 2: return CLI_S_UINT8;
    case 4: return CLI_S_INT16;
    case 8: return CLI_S_INT32;
    case 16: return CLI_S_FLOAT32;
    case 64: return CLI_S_FLOAT64;
    case 256: return CLI_S_INT8;
    case 512: return CLI_S_UINT16;
    case 768: return CLI_S_UINT32;
    case 1024: return CLI_S_INT64;
    case 1280: return CLI_S_UINT64;
    default: return CLI_S_NONE;
    }
}

static const char *nifti_type_name(int datatype)
{
    switch (datatype) {
    case 32: return "complex64";
    case 128: return "rgb24";
    case 1536: return "float128";
    case 1792: return "complex128";
    case 2048: return "complex256";
    case 2304: return "rgba32";
    default: return "unknown";
    }
}

int cli_read_nifti(cli_bytes in, const cli_read_opts *opts,
                   cli_volume_data *out, char *err, size_t errsize)
{
    memset(out, 0, sizeof *out);
    int gz = cli_is_gzip(in);
    uint8_t hdr[NIFTI_HEADER];
    size_t have;
    char gerr[256];
    if (gz) {
        if (cli_gunzip_prefix(in, hdr, sizeof hdr, &have, gerr, sizeof gerr))
            return cli_set_err(err, errsize, "%s", gerr);
    } else {
        have = in.size < sizeof hdr ? in.size : sizeof hdr;
        if (have) memcpy(hdr, in.data, have);
    }
    if (have < NIFTI_HEADER)
        return cli_set_err(err, errsize,
                           "NIfTI-1 header truncated: %zu of 348 bytes", have);
    int big;
    if (get_u32(hdr, 0) == NIFTI_HEADER) big = 0;
    else if (get_u32(hdr, 1) == NIFTI_HEADER) big = 1;
    else return cli_set_err(err, errsize, "not a NIfTI-1 file (sizeof_hdr is not 348)");
    if (memcmp(hdr + 344, "ni1", 4) == 0)
        return cli_set_err(err, errsize,
                           "a NIfTI-1 header/image pair (.hdr/.img) is not supported:"
                           " use a single .nii file");
    if (memcmp(hdr + 344, "n+1", 4) != 0)
        return cli_set_err(err, errsize, "not a NIfTI-1 file (magic is not \"n+1\")");

    int16_t dim[8];
    for (int i = 0; i < 8; i++) dim[i] = get_i16(hdr + 40 + 2 * i, big);
    if (dim[0] < 1 || dim[0] > 7)
        return cli_set_err(err, errsize, "dim[0] %d: must be in 1..7", dim[0]);
    size_t dims[3];
    for (int a = 1; a <= 3; a++) {
        int d = a <= dim[0] ? dim[a] : 1;
        if (d < 1)
            return cli_set_err(err, errsize, "dim[%d] %d: must be positive", a, d);
        dims[a - 1] = (size_t)d;
    }
    for (int a = 4; a <= dim[0]; a++)
        if (dim[a] != 1)
            return cli_set_err(err, errsize,
                               "dim[%d] %d: only single 3D volumes are supported",
                               a, dim[a]);
    int datatype = get_i16(hdr + 70, big);
    int bitpix = get_i16(hdr + 72, big);
    cli_stype stype = nifti_type(datatype);
    if (stype == CLI_S_NONE)
        return cli_set_err(err, errsize, "datatype %d (%s) is not supported",
                           datatype, nifti_type_name(datatype));
    if ((size_t)bitpix != 8 * cli_stype_size(stype))
        return cli_set_err(err, errsize, "bitpix %d does not match datatype %d (%s)",
                           bitpix, datatype, cli_stype_name(stype));
    double spacing[3];
    for (int a = 0; a < 3; a++) {
        double p = a < dim[0] ? fabs((double)get_f32(hdr + 76 + 4 * (a + 1), big))
                              : 1.0;
        if (!(p > 0.0) || !isfinite(p))
            return cli_set_err(err, errsize,
                               "pixdim[%d] %g: spacing must be non-zero and finite",
                               a + 1, p);
        spacing[a] = p;
    }
    double vox_offset = get_f32(hdr + 108, big);
    if (!(vox_offset >= NIFTI_HEADER) || vox_offset > 1e15 ||
        vox_offset != floor(vox_offset))
        return cli_set_err(err, errsize,
                           "vox_offset %g: must be a whole number >= 348", vox_offset);
    double slope = get_f32(hdr + 112, big), inter = get_f32(hdr + 116, big);
    int scale = isfinite(slope) && slope != 0.0 && isfinite(inter) &&
                !(slope == 1.0 && inter == 0.0);

    out->format = "NIfTI-1";
    out->encoding = gz ? "gzip" : "raw";
    memcpy(out->dims, dims, sizeof dims);
    memcpy(out->spacing, spacing, sizeof spacing);
    out->stored = stype;
    out->type = scale ? SEGCAST_FLOAT32 : cli_stype_memory(stype);
    out->big_endian = big;
    out->data_offset = (uint64_t)vox_offset;
    out->has_scaling = 1;
    out->scl_slope = slope;
    out->scl_inter = inter;
    out->scaling_applied = scale;

    uint64_t bytes;
    uint64_t max = opts && opts->max_bytes ? opts->max_bytes : CLI_DEFAULT_MAX_BYTES;
    if (cli_check_size(dims, stype, out->type, max, &bytes, err, errsize)) return -1;
    size_t count = dims[0] * dims[1] * dims[2];
    uint64_t offset = out->data_offset;
    if (gz) {
        uint8_t *raw;
        if (cli_gunzip_exact(in, offset, bytes, &raw, gerr, sizeof gerr))
            return cli_set_err(err, errsize, "%s", gerr);
        return cli_convert_voxels(raw, raw, count, scale, slope, inter, out, err,
                                  errsize);
    }
    if (offset > in.size || in.size - offset < bytes)
        return cli_set_err(err, errsize,
                           "data truncated: %llu bytes after vox_offset %llu, %llu "
                           "declared (%zux%zux%zu %s)",
                           (unsigned long long)(offset > in.size ? 0 : in.size - offset),
                           (unsigned long long)offset, (unsigned long long)bytes,
                           dims[0], dims[1], dims[2], cli_stype_name(stype));
    return cli_convert_voxels(in.data + offset, NULL, count, scale, slope, inter,
                              out, err, errsize);
}
