/*
 * raw.c -- headerless volumes (dims, type, spacing, byte order and offset
 * given by the user) and format detection by magic bytes.
 *
 * A raw file may be gzip-compressed (found by its magic); then --offset
 * counts decompressed bytes and the stream must give exactly offset + the
 * voxel bytes.  Uncompressed, the file must hold at least offset + the
 * voxel bytes; trailing bytes are ignored.
 */
#include "reader.h"

#include <math.h>
#include <string.h>

const char *cli_sniff_format(cli_bytes in)
{
    if (in.size >= 4 && memcmp(in.data, "NRRD", 4) == 0) return "NRRD";
    uint8_t hdr[348];
    size_t have = 0;
    if (cli_is_gzip(in)) {
        char err[64];
        if (cli_gunzip_prefix(in, hdr, sizeof hdr, &have, err, sizeof err))
            return NULL;
    } else {
        have = in.size < sizeof hdr ? in.size : sizeof hdr;
        if (have) memcpy(hdr, in.data, have);
    }
    if (have >= 4 && ((hdr[0] == 0x5c && hdr[1] == 1 && !hdr[2] && !hdr[3]) ||
                      (!hdr[0] && !hdr[1] && hdr[2] == 1 && hdr[3] == 0x5c)))
        return "NIfTI-1"; /* sizeof_hdr 348 in either byte order */
    if (have >= 4 && ((hdr[0] == 0x1c && hdr[1] == 2 && !hdr[2] && !hdr[3]) ||
                      (!hdr[0] && !hdr[1] && hdr[2] == 2 && hdr[3] == 0x1c)))
        return "NIfTI-2"; /* sizeof_hdr 540 */
    return NULL;
}

int cli_read_raw(cli_bytes in, const cli_read_opts *opts,
                 cli_volume_data *out, char *err, size_t errsize)
{
    memset(out, 0, sizeof *out);
    if (!opts || opts->raw_type == CLI_S_NONE)
        return cli_set_err(err, errsize, "raw data needs --dims and --type");
    for (int a = 0; a < 3; a++)
        if (!(opts->raw_spacing[a] > 0.0) || !isfinite(opts->raw_spacing[a]))
            return cli_set_err(err, errsize, "--spacing %g: must be positive",
                               opts->raw_spacing[a]);
    int gz = cli_is_gzip(in);
    out->format = "raw";
    out->encoding = gz ? "gzip" : "raw";
    memcpy(out->dims, opts->raw_dims, sizeof out->dims);
    memcpy(out->spacing, opts->raw_spacing, sizeof out->spacing);
    out->stored = opts->raw_type;
    out->type = cli_stype_memory(opts->raw_type);
    out->big_endian = opts->raw_big_endian;
    out->data_offset = opts->raw_offset;
    cli_grid_identity(out);
    out->orientation_from = "options";
    out->units = "";
    uint64_t bytes;
    uint64_t max = opts->max_bytes ? opts->max_bytes : CLI_DEFAULT_MAX_BYTES;
    if (cli_check_size(out->dims, out->stored, out->type, max, &bytes, err, errsize))
        return -1;
    size_t count = out->dims[0] * out->dims[1] * out->dims[2];
    if (gz) {
        uint8_t *raw;
        char gerr[256];
        if (cli_gunzip_exact(in, opts->raw_offset, bytes, &raw, gerr, sizeof gerr))
            return cli_set_err(err, errsize, "%s", gerr);
        return cli_convert_voxels(raw, raw, count, 0, 0, 0, out, err, errsize);
    }
    uint64_t off = opts->raw_offset;
    if (off > in.size || in.size - off < bytes)
        return cli_set_err(err, errsize,
                           "raw data truncated: %llu bytes after offset %llu, %llu "
                           "needed for %zux%zux%zu %s",
                           (unsigned long long)(off > in.size ? 0 : in.size - off),
                           (unsigned long long)off, (unsigned long long)bytes,
                           out->dims[0], out->dims[1], out->dims[2],
                           cli_stype_name(out->stored));
    return cli_convert_voxels(in.data + off, NULL, count, 0, 0, 0, out, err, errsize);
}
