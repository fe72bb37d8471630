/*
 * nifti.c -- the NIfTI-1 and NIfTI-2 reader (nifti.nimh.nih.gov): single
 * files (.nii, .nii.gz: magic "n+1", "n+2") and header/image pairs (.hdr
 * with .img or .img.gz beside it: "ni1", "ni2").
 *
 * The version and byte order are found from sizeof_hdr (348 or 540, in
 * either order).  dim[1..3] are the volume; dim[0] < 3 counts missing axes
 * as 1, and axes 4..7 must be 1 (one volume: no time series, no CIFTI-2).
 * Datatypes 2 (uint8), 4 (int16), 512 (uint16) and 16 (float32) are read as
 * they are; 256 (int8) widens to int16; 8, 768, 1024, 1280 (32/64-bit
 * integers) and 64 (float64) are converted to float32; complex and RGB
 * types are rejected.
 *
 * The grid, as nibabel's get_best_affine chooses it: the sform when
 * sform_code > 0, else the qform when qform_code > 0 (the quaternion with
 * qfac = -1 when pixdim[0] < 0, else 1, and |pixdim[1..3]|, as nifti_clib
 * builds qto_xyz), else the standard's "method 1", diag(|pixdim|) at origin
 * 0, as nifti_clib builds it (ITK takes the identity in its LPS world,
 * nibabel flips x and centres the grid, the Analyze 7.5 guess: there is no
 * agreement, and method 1 keeps such files rendering as they did).  A sform whose axes are sheared gives way
 * to a valid qform (as ITK does); without one the nearest rotation is used.
 * The world is NIfTI's RAS+, the CLI's own.  xyzt_units: metres and
 * micrometres are converted to mm (as ITK does), no unit means mm.
 *
 * scl_slope/scl_inter as nifti_clib reads them: a slope that is zero or
 * not finite means no scaling; an intercept that is not finite is read as
 * 0 (nifti_clib's FIXED_FLOAT; nibabel refuses such a file).  Scaled
 * voxels become float32; (1, 0) is no scaling.
 */
#include "reader.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define NIFTI1_HEADER 348
#define NIFTI2_HEADER 540

static uint64_t get_uint(const uint8_t *p, int n, int big)
{
    uint64_t v = 0;
    for (int i = 0; i < n; i++) v = v << 8 | p[big ? i : n - 1 - i];
    return v;
}
static int64_t get_int(const uint8_t *p, int n, int big)
{
    uint64_t u = get_uint(p, n, big);
    if (n < 8 && (u >> (8 * n - 1))) u |= ~(uint64_t)0 << (8 * n);
    int64_t v;
    memcpy(&v, &u, 8);
    return v;
}
static double get_real(const uint8_t *p, int n, int big)
{
    uint64_t u = get_uint(p, n, big);
    if (n == 4) {
        uint32_t w = (uint32_t)u;
        float f;
        memcpy(&f, &w, 4);
        return f;
    }
    double d;
    memcpy(&d, &u, 8);
    return d;
}

static cli_stype nifti_type(int64_t datatype)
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

static const char *nifti_type_name(int64_t datatype)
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

/* The fields we use, from either version. */
typedef struct nifti_header {
    int version, big, pair;
    int64_t dim[8], datatype, bitpix, intent, vox_offset;
    double pixdim[8], slope, inter, quatern[3], qoffset[3], srow[12];
    int qform_code, sform_code, xyzt_units;
} nifti_header;

/* Byte offsets of the fields in the two layouts, and their sizes. */
static const struct layout {
    int size, dim, dim_n, datatype, bitpix, type_n, pixdim, real_n, vox_offset,
        vox_n, slope, inter, qform, sform, code_n, quatern, srow, units,
        units_n, intent, intent_n, magic;
} layouts[2] = {
    {348, 40, 2, 70, 72, 2, 76, 4, 108, 4, 112, 116, 252, 254, 2, 256, 280, 123,
     1, 68, 2, 344},
    {540, 16, 8, 12, 14, 2, 104, 8, 168, 8, 176, 184, 344, 348, 4, 352, 400, 500,
     4, 504, 4, 4},
};

static int parse_header(const uint8_t *hdr, size_t have, nifti_header *h, char *err,
                        size_t errsize)
{
    memset(h, 0, sizeof *h);
    if (have < 4) return cli_set_err(err, errsize, "NIfTI header truncated");
    uint64_t le = get_uint(hdr, 4, 0), be = get_uint(hdr, 4, 1);
    if (le == NIFTI1_HEADER || be == NIFTI1_HEADER) h->version = 1;
    else if (le == NIFTI2_HEADER || be == NIFTI2_HEADER) h->version = 2;
    else return cli_set_err(err, errsize,
                            "not a NIfTI file (sizeof_hdr is neither 348 nor 540)");
    h->big = (h->version == 1 ? be == NIFTI1_HEADER : be == NIFTI2_HEADER);
    const struct layout *L = &layouts[h->version - 1];
    if (have < (size_t)L->size)
        return cli_set_err(err, errsize, "NIfTI-%d header truncated: %zu of %d bytes",
                           h->version, have, L->size);
    const uint8_t *magic = hdr + L->magic;
    if (h->version == 1) {
        if (memcmp(magic, "ni1", 4) == 0) h->pair = 1;
        else if (memcmp(magic, "n+1", 4) != 0)
            return cli_set_err(err, errsize,
                               "not a NIfTI-1 file (magic is neither \"n+1\" nor "
                               "\"ni1\": an Analyze 7.5 header?)");
    } else {
        if (memcmp(magic, "ni2", 4) == 0) h->pair = 1;
        else if (memcmp(magic, "n+2", 4) != 0)
            return cli_set_err(err, errsize,
                               "not a NIfTI-2 file (magic is neither \"n+2\" nor \"ni2\")");
        if (memcmp(magic + 4, "\r\n\032\n", 4) != 0)
            return cli_set_err(err, errsize,
                               "NIfTI-2 magic damaged (was the file copied as text?)");
    }
    int big = h->big;
    for (int i = 0; i < 8; i++) {
        h->dim[i] = get_int(hdr + L->dim + L->dim_n * i, L->dim_n, big);
        h->pixdim[i] = get_real(hdr + L->pixdim + L->real_n * i, L->real_n, big);
    }
    h->datatype = get_int(hdr + L->datatype, L->type_n, big);
    h->bitpix = get_int(hdr + L->bitpix, L->type_n, big);
    h->intent = get_int(hdr + L->intent, L->intent_n, big);
    double off = L->vox_n == 4 ? get_real(hdr + L->vox_offset, 4, big) : 0.0;
    if (L->vox_n == 8) {
        h->vox_offset = get_int(hdr + L->vox_offset, 8, big);
    } else {
        if (!(off >= 0) || off > 1e15 || off != floor(off))
            return cli_set_err(err, errsize, "vox_offset %g: must be a whole number", off);
        h->vox_offset = (int64_t)off;
    }
    h->slope = get_real(hdr + L->slope, L->real_n, big);
    h->inter = get_real(hdr + L->inter, L->real_n, big);
    h->qform_code = (int)get_int(hdr + L->qform, L->code_n, big);
    h->sform_code = (int)get_int(hdr + L->sform, L->code_n, big);
    for (int i = 0; i < 6; i++) {
        double v = get_real(hdr + L->quatern + L->real_n * i, L->real_n, big);
        if (i < 3) h->quatern[i] = v;
        else h->qoffset[i - 3] = v;
    }
    for (int i = 0; i < 12; i++)
        h->srow[i] = get_real(hdr + L->srow + L->real_n * i, L->real_n, big);
    h->xyzt_units = (int)get_int(hdr + L->units, L->units_n, big);
    return 0;
}

/* The qform's axis vectors (columns) as nifti_clib's
 * nifti_quatern_to_mat44 builds them. */
static void qform_axes(const nifti_header *h, const double pix[3], double m[9])
{
    double b = h->quatern[0], c = h->quatern[1], d = h->quatern[2];
    double a = 1.0 - (b * b + c * c + d * d);
    if (a < 1e-7) {
        /* A 180-degree rotation, stored with rounding: renormalise. */
        double n = sqrt(b * b + c * c + d * d);
        if (n > 0) b /= n, c /= n, d /= n;
        a = 0.0;
    } else {
        a = sqrt(a);
    }
    double r[9] = {a * a + b * b - c * c - d * d, 2 * (b * c - a * d), 2 * (b * d + a * c),
                   2 * (b * c + a * d), a * a + c * c - b * b - d * d, 2 * (c * d - a * b),
                   2 * (b * d - a * c), 2 * (c * d + a * b), a * a + d * d - c * c - b * b};
    double qfac = h->pixdim[0] < 0 ? -1.0 : 1.0;
    double s[3] = {pix[0], pix[1], qfac * pix[2]};
    for (int row = 0; row < 3; row++)
        for (int col = 0; col < 3; col++) m[3 * row + col] = r[3 * row + col] * s[col];
}

/* The grid per the NIfTI rules (see the top of the file). */
static int nifti_grid(const nifti_header *h, cli_volume_data *out, char *err,
                      size_t errsize)
{
    double m[9];
    int sheared = 0;
    out->orientation_from = NULL;
    if (h->sform_code > 0) {
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++) m[3 * r + c] = h->srow[4 * r + c];
        if (cli_grid_from_axes(m, out->spacing, out->direction, &sheared) == 0 &&
            !(sheared && h->qform_code > 0)) {
            for (int r = 0; r < 3; r++) out->origin[r] = h->srow[4 * r + 3];
            out->orientation_from = "sform";
        } else if (h->qform_code <= 0) {
            return cli_set_err(err, errsize,
                               "sform (code %d): its axes are zero, not finite or "
                               "dependent, and there is no qform", h->sform_code);
        }
    }
    if (!out->orientation_from) {
        double pix[3];
        for (int a = 0; a < 3; a++) {
            double p = a < h->dim[0] ? fabs(h->pixdim[a + 1]) : 1.0;
            if (!(p > 0.0) || !isfinite(p))
                return cli_set_err(err, errsize,
                                   "pixdim[%d] %g: spacing must be non-zero and finite",
                                   a + 1, p);
            pix[a] = p;
        }
        if (h->qform_code > 0) {
            qform_axes(h, pix, m);
            for (int a = 0; a < 3; a++) out->origin[a] = h->qoffset[a];
            out->orientation_from = "qform";
        } else {
            memset(m, 0, sizeof m);
            m[0] = pix[0], m[4] = pix[1], m[8] = pix[2];
            memset(out->origin, 0, sizeof out->origin);
            out->orientation_from = "pixdim";
        }
        if (cli_grid_from_axes(m, out->spacing, out->direction, &sheared))
            return cli_set_err(err, errsize, "qform: quaternion not finite");
        for (int a = 0; a < 3; a++)
            if (!isfinite(out->origin[a]))
                return cli_set_err(err, errsize, "qoffset: not finite");
    }
    for (int a = 0; a < 3; a++)
        if (!isfinite(out->origin[a]))
            return cli_set_err(err, errsize, "sform: origin not finite");
    out->sheared = sheared;
    strcpy(out->space, "RAS");
    /* xyzt_units, bits 0-2: 1 metre, 2 mm, 3 micrometre. */
    double unit = 1.0;
    switch (h->xyzt_units & 7) {
    case 1: unit = 1000.0; out->units = "m"; break;
    case 2: out->units = "mm"; break;
    case 3: unit = 0.001; out->units = "um"; break;
    default: out->units = ""; break;
    }
    for (int a = 0; a < 3; a++) {
        out->spacing[a] *= unit;
        out->origin[a] *= unit;
    }
    return 0;
}

/* A pair's image file: X.hdr -> X.img or X.img.gz (X.HDR -> X.IMG). */
static int fetch_image(const cli_read_opts *opts, cli_bytes *data, void **handle,
                       cli_volume_data *out, char *err, size_t errsize)
{
    const char *name = opts ? opts->name : NULL;
    if (!name || !name[0] || !opts->fetch)
        return cli_set_err(err, errsize,
                           "a NIfTI header (.hdr) whose image (.img) cannot be "
                           "found from a stream: give the .hdr file");
    const char *base = strrchr(name, '/');
    base = base ? base + 1 : name;
    size_t n = strlen(base);
    /* Room for ".img.gz" after the stem, visibly to the compiler. */
    char stem[sizeof out->data_file - 8];
    if (n >= sizeof stem)
        return cli_set_err(err, errsize, "file name too long for its .img");
    memcpy(stem, base, n + 1);
    int upper = 0;
    size_t k = n;
    if (k > 3 && strcmp(stem + k - 3, ".gz") == 0) k -= 3;
    if (k > 4 && (strncmp(stem + k - 4, ".hdr", 4) == 0 ||
                  strncmp(stem + k - 4, ".HDR", 4) == 0 ||
                  strncmp(stem + k - 4, ".nii", 4) == 0)) {
        upper = stem[k - 3] == 'H';
        k -= 4;
    }
    stem[k] = '\0';
    char first_err[512] = "";
    for (int gz = 0; gz < 2; gz++) {
        snprintf(out->data_file, sizeof out->data_file, "%s%s%s", stem,
                 upper ? ".IMG" : ".img", gz ? (upper ? ".GZ" : ".gz") : "");
        char ferr[512];
        if (opts->fetch(opts->fetch_user, out->data_file, data, handle, ferr,
                        sizeof ferr) == 0) {
            out->data_files = 1;
            return 0;
        }
        if (!gz) memcpy(first_err, ferr, sizeof first_err);
    }
    out->data_file[0] = '\0';
    return cli_set_err(err, errsize, "image file of the header pair: %s", first_err);
}

int cli_read_nifti(cli_bytes in, const cli_read_opts *opts,
                   cli_volume_data *out, char *err, size_t errsize)
{
    memset(out, 0, sizeof *out);
    int gz = cli_is_gzip(in);
    uint8_t hdr[NIFTI2_HEADER];
    size_t have;
    char gerr[256];
    if (gz) {
        if (cli_gunzip_prefix(in, hdr, sizeof hdr, &have, gerr, sizeof gerr))
            return cli_set_err(err, errsize, "%s", gerr);
    } else {
        have = in.size < sizeof hdr ? in.size : sizeof hdr;
        if (have) memcpy(hdr, in.data, have);
    }
    nifti_header h;
    if (parse_header(hdr, have, &h, err, errsize)) return -1;
    const int hsize = h.version == 1 ? NIFTI1_HEADER : NIFTI2_HEADER;

    if (h.dim[0] < 1 || h.dim[0] > 7)
        return cli_set_err(err, errsize, "dim[0] %lld: must be in 1..7",
                           (long long)h.dim[0]);
    size_t dims[3];
    for (int a = 1; a <= 3; a++) {
        int64_t d = a <= h.dim[0] ? h.dim[a] : 1;
        if (d < 1)
            return cli_set_err(err, errsize, "dim[%d] %lld: must be positive", a,
                               (long long)d);
        if (d > SEGCAST_MAX_DIM)
            return cli_set_err(err, errsize, "dim[%d] %lld: more than %u", a,
                               (long long)d, SEGCAST_MAX_DIM);
        dims[a - 1] = (size_t)d;
    }
    for (int a = 4; a <= h.dim[0]; a++)
        if (h.dim[a] != 1)
            return cli_set_err(err, errsize,
                               "dim[%d] %lld: only single 3D volumes are supported%s",
                               a, (long long)h.dim[a],
                               h.intent >= 3000 && h.intent < 3100
                                   ? " (this is a CIFTI-2 file, not a volume)" : "");
    cli_stype stype = nifti_type(h.datatype);
    if (stype == CLI_S_NONE)
        return cli_set_err(err, errsize, "datatype %lld (%s) is not supported",
                           (long long)h.datatype, nifti_type_name(h.datatype));
    if ((size_t)h.bitpix != 8 * cli_stype_size(stype))
        return cli_set_err(err, errsize, "bitpix %lld does not match datatype %lld (%s)",
                           (long long)h.bitpix, (long long)h.datatype,
                           cli_stype_name(stype));
    if (nifti_grid(&h, out, err, errsize)) return -1;
    if (h.vox_offset < (h.pair ? 0 : hsize) || h.vox_offset > ((int64_t)1 << 50))
        return cli_set_err(err, errsize, "vox_offset %lld: must be a whole number >= %d",
                           (long long)h.vox_offset, h.pair ? 0 : hsize);
    /* nifti_clib's FIXED_FLOAT: a slope that is not finite is 0 (none). */
    double slope = isfinite(h.slope) ? h.slope : 0.0;
    double inter = isfinite(h.inter) ? h.inter : 0.0;
    int scale = slope != 0.0 && !(slope == 1.0 && inter == 0.0);

    out->format = h.version == 1 ? "NIfTI-1" : "NIfTI-2";
    out->encoding = gz ? "gzip" : "raw";
    memcpy(out->dims, dims, sizeof dims);
    out->stored = stype;
    out->type = scale ? SEGCAST_FLOAT32 : cli_stype_memory(stype);
    out->big_endian = h.big;
    out->data_offset = (uint64_t)h.vox_offset;
    out->has_scaling = 1;
    out->scl_slope = h.slope;
    out->scl_inter = h.inter;
    out->scaling_applied = scale;

    uint64_t bytes;
    uint64_t max = opts && opts->max_bytes ? opts->max_bytes : CLI_DEFAULT_MAX_BYTES;
    if (cli_check_size(dims, stype, out->type, max, &bytes, err, errsize)) return -1;
    size_t count = dims[0] * dims[1] * dims[2];
    uint64_t offset = out->data_offset;
    cli_bytes data = in;
    void *handle = NULL;
    if (h.pair) {
        if (fetch_image(opts, &data, &handle, out, err, errsize)) return -1;
        gz = cli_is_gzip(data);
        out->encoding = gz ? "gzip" : "raw";
    }
    int rc;
    uint8_t *raw = NULL;
    if (gz) {
        rc = cli_gunzip_exact(data, offset, bytes, &raw, gerr, sizeof gerr);
        if (rc) cli_set_err(err, errsize, "%s%s", h.pair ? "image file: " : "", gerr);
    } else if (offset > data.size || data.size - offset < bytes) {
        rc = cli_set_err(err, errsize,
                         "data truncated: %llu bytes after vox_offset %llu, %llu "
                         "declared (%zux%zux%zu %s)",
                         (unsigned long long)(offset > data.size ? 0 : data.size - offset),
                         (unsigned long long)offset, (unsigned long long)bytes,
                         dims[0], dims[1], dims[2], cli_stype_name(stype));
    } else if (h.pair) {
        /* The fetched file goes away: copy before converting. */
        raw = malloc(bytes ? (size_t)bytes : 1);
        rc = raw ? 0 : cli_set_err(err, errsize, "out of memory for %llu bytes",
                                   (unsigned long long)bytes);
        if (raw) memcpy(raw, data.data + offset, (size_t)bytes);
    } else {
        rc = 0;
    }
    if (h.pair && opts->release) opts->release(opts->fetch_user, handle);
    if (rc) return -1;
    if (raw)
        return cli_convert_voxels(raw, raw, count, scale, slope, inter, out, err,
                                  errsize);
    return cli_convert_voxels(in.data + offset, NULL, count, scale, slope, inter, out,
                              err, errsize);
}
