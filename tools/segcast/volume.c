/*
 * volume.c -- from a path (or "-") to a segcast_volume: the file in memory,
 * the reader its magic bytes call for, detached NRRD data beside the
 * header, and the raw-input options shared by render and info.
 */
#include "cli.h"

#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

void cli_read_opts_default(cli_read_opts *opts)
{
    memset(opts, 0, sizeof *opts);
    opts->max_bytes = CLI_DEFAULT_MAX_BYTES;
    opts->raw_type = CLI_S_NONE;
    opts->raw_spacing[0] = opts->raw_spacing[1] = opts->raw_spacing[2] = 1.0;
}

/* Detached data: the name is relative to the header's directory (to the
 * working directory when the header came from stdin). */
typedef struct fetch_ctx {
    const char *header_path;
    uint64_t limit;
} fetch_ctx;

static int fetch_file(void *user, const char *name, cli_bytes *out, void **handle,
                      char *err, size_t errsize)
{
    const fetch_ctx *fc = user;
    size_t dir_n = 0;
    if (name[0] != '/' && strcmp(fc->header_path, "-") != 0) {
        const char *slash = strrchr(fc->header_path, '/');
        if (slash) dir_n = (size_t)(slash - fc->header_path) + 1;
    }
    char *path = malloc(dir_n + strlen(name) + 1);
    cli_file *f = malloc(sizeof *f);
    if (!path || !f) {
        free(path);
        free(f);
        return cli_set_err(err, errsize, "out of memory");
    }
    memcpy(path, fc->header_path, dir_n);
    strcpy(path + dir_n, name);
    /* A header must not make us read a device or FIFO without end. */
    struct stat st;
    if (stat(path, &st) == 0 && !S_ISREG(st.st_mode)) {
        cli_set_err(err, errsize, "%s: not a regular file", path);
        free(path);
        free(f);
        return -1;
    }
    char ferr[256];
    if (cli_file_open(path, fc->limit, f, ferr, sizeof ferr)) {
        cli_set_err(err, errsize, "%s: %s", path, ferr);
        free(path);
        free(f);
        return -1;
    }
    free(path);
    *out = f->bytes;
    *handle = f;
    return 0;
}

static void release_file(void *user, void *handle)
{
    (void)user;
    if (handle) {
        cli_file_close(handle);
        free(handle);
    }
}

/* X.img or X.img.gz: the voxels of a NIfTI-1/Analyze pair, whose header
 * is X.hdr. */
static int is_image_of_pair(const char *path)
{
    size_t n = strlen(path);
    if (n > 3 && strcmp(path + n - 3, ".gz") == 0) n -= 3;
    return n > 4 && (strncmp(path + n - 4, ".img", 4) == 0 ||
                     strncmp(path + n - 4, ".IMG", 4) == 0);
}

static int image_of_pair_error(const char *path, char *err, size_t errsize)
{
    size_t n = strlen(path);
    if (n > 3 && strcmp(path + n - 3, ".gz") == 0) n -= 3;
    n -= 4;
    return cli_set_err(err, errsize,
                       "the image file of a NIfTI/Analyze pair: give its header, "
                       "%.*s%s", (int)n, path, path[n + 1] == 'I' ? ".HDR" : ".hdr");
}

/* The volume stream's header says how much to read (declared.c). */
static uint64_t need_declared(cli_bytes prefix, int at_end, int regular, void *user)
{
    return cli_declared_size(user, prefix, at_end, regular);
}

/* Reads PATH and creates the volume.  keep NULL: the volume copies the
 * voxels and every buffer is freed here; else it borrows them and *keep
 * receives what to free after the volume is gone. */
static int load_volume(segcast_context *ctx, const char *path,
                       const cli_read_opts *opts_in, int raw, segcast_volume **out,
                       cli_volume_data *meta, cli_volume_keep *keep, char *err,
                       size_t errsize)
{
    *out = NULL;
    if (keep) memset(keep, 0, sizeof *keep);
    cli_read_opts opts;
    if (opts_in) opts = *opts_in;
    else cli_read_opts_default(&opts);
    if (opts.max_bytes == 0) opts.max_bytes = CLI_DEFAULT_MAX_BYTES;
    fetch_ctx fc = {path, opts.max_bytes + ((uint64_t)16 << 20)};
    opts.fetch = fetch_file;
    opts.release = release_file;
    opts.fetch_user = &fc;
    opts.name = strcmp(path, "-") == 0 ? "" : path;
    const char *shown = strcmp(path, "-") == 0 ? "stdin" : path;

    cli_file file;
    char ferr[512];
    if (strcmp(path, "-") == 0 && isatty(0))
        return cli_set_err(err, errsize, "stdin: is a terminal; give a file or a pipe");
    /* A header, NIfTI extensions or a compressed stream besides the
     * voxels: 16 MiB above the voxel limit is room enough.  Only what the
     * header declares is read: a device or pipe may never end. */
    cli_declared declared = {&opts, raw, opts.max_bytes + ((uint64_t)16 << 20), NULL};
    int bad = cli_file_read(path, declared.limit, need_declared, &declared, &file, ferr,
                            sizeof ferr);
    cli_declared_free(&declared);
    if (bad) return cli_set_err(err, errsize, "%s: %s", shown, ferr);
    cli_volume_data v;
    int rc;
    const char *format = cli_sniff_format(file.bytes);
    if (raw & 1) {
        rc = cli_read_raw(file.bytes, &opts, &v, ferr, sizeof ferr);
    } else if (format && strcmp(format, "NRRD") == 0) {
        rc = cli_read_nrrd(file.bytes, &opts, &v, ferr, sizeof ferr);
    } else if (format) {
        rc = cli_read_nifti(file.bytes, &opts, &v, ferr, sizeof ferr);
    } else if (cli_is_gzip(file.bytes)) {
        uint8_t head[8];
        size_t got;
        rc = cli_gunzip_prefix(file.bytes, head, sizeof head, &got, ferr, sizeof ferr);
        if (rc == 0)
            rc = is_image_of_pair(path)
                ? image_of_pair_error(path, ferr, sizeof ferr)
                : cli_set_err(ferr, sizeof ferr,
                              "gzip-compressed, but neither NRRD nor NIfTI inside "
                              "(raw data needs --dims and --type)");
    } else if (is_image_of_pair(path) && file.bytes.size > 0) {
        rc = image_of_pair_error(path, ferr, sizeof ferr);
    } else {
        rc = cli_set_err(ferr, sizeof ferr,
                         file.bytes.size == 0
                             ? "empty input"
                             : "unknown format: neither NRRD nor NIfTI (raw data "
                               "needs --dims and --type)");
    }
    if (rc) {
        cli_file_close(&file);
        return cli_set_err(err, errsize, "%s: %s", shown, ferr);
    }
    /* The voxels are the reader's own buffer (converted, inflated) or a
     * range of the file's: the other one can go now.  The reader's grid,
     * in the CLI's RAS world (reader.h). */
    if (v.owned) cli_file_close(&file);
    segcast_status st = segcast_volume_create_oriented(ctx, v.voxels, v.type, v.dims,
                                                       v.spacing, v.origin, v.direction,
                                                       keep ? SEGCAST_VOLUME_BORROW
                                                            : SEGCAST_VOLUME_COPY,
                                                       out);
    if (st == SEGCAST_OK && keep) {
        keep->memory = v.owned ? v.owned : file.buf;
        v.owned = NULL;
        file.buf = NULL;
    }
    cli_volume_data_free(&v);
    cli_file_close(&file);
    if (st != SEGCAST_OK) {
        *out = NULL;
        return cli_set_err(err, errsize, "%s: %s", shown, segcast_last_error(ctx));
    }
    if (meta) *meta = v;
    return 0;
}

int cli_load_volume_ex(segcast_context *ctx, const char *path,
                       const cli_read_opts *opts, int raw, segcast_volume **out,
                       cli_volume_data *meta, char *err, size_t errsize)
{
    return load_volume(ctx, path, opts, raw, out, meta, NULL, err, errsize);
}

int cli_load_volume_borrowing(segcast_context *ctx, const char *path,
                              const cli_read_opts *opts, int raw,
                              segcast_volume **out, cli_volume_data *meta,
                              cli_volume_keep *keep, char *err, size_t errsize)
{
    return load_volume(ctx, path, opts, raw, out, meta, keep, err, errsize);
}

void cli_volume_keep_free(cli_volume_keep *keep)
{
    if (!keep) return;
    free(keep->memory);
    keep->memory = NULL;
}

int cli_load_volume(segcast_context *ctx, const char *path, segcast_volume **out,
                    char *err, size_t errsize)
{
    if (out) *out = NULL;
    if (!ctx || !path || !out)
        return cli_set_err(err, errsize, "cli_load_volume: missing argument");
    return cli_load_volume_ex(ctx, path, NULL, 0, out, NULL, err, errsize);
}

int cli_volume_option(cli_args *a, const char *opt, cli_read_opts *opts, int *raw)
{
    const char *v;
    if (strcmp(opt, "--dims") == 0) {
        double d[3];
        if (cli_args_value(a, opt, &v) ||
            cli_num_list(a->cmd, opt, v, 3, 1, SEGCAST_MAX_DIM, d))
            return -1;
        for (int i = 0; i < 3; i++) {
            if (d[i] != (double)(size_t)d[i]) {
                cli_usage(a->cmd, "%s: \"%s\": whole numbers expected", opt, v);
                return -1;
            }
            opts->raw_dims[i] = (size_t)d[i];
        }
        *raw |= 1;
        if (opts->raw_type == CLI_S_NONE) opts->raw_type = CLI_S_UINT8;
        return 1;
    }
    if (strcmp(opt, "--type") == 0) {
        if (cli_args_value(a, opt, &v)) return -1;
        cli_stype t = cli_stype_parse(v);
        if (t == CLI_S_NONE) {
            cli_usage(a->cmd, "%s: \"%s\": uint8, uint16, int16, float32, int8, "
                      "int32, uint32, int64, uint64 or float64", opt, v);
            return -1;
        }
        opts->raw_type = t;
        *raw |= 2;
        return 1;
    }
    if (strcmp(opt, "--spacing") == 0) {
        if (cli_args_value(a, opt, &v) ||
            cli_num_list(a->cmd, opt, v, 3, 1e-300, 1e300, opts->raw_spacing))
            return -1;
        *raw |= 2;
        return 1;
    }
    if (strcmp(opt, "--endian") == 0) {
        if (cli_args_value(a, opt, &v)) return -1;
        if (strcmp(v, "little") == 0) opts->raw_big_endian = 0;
        else if (strcmp(v, "big") == 0) opts->raw_big_endian = 1;
        else {
            cli_usage(a->cmd, "%s: \"%s\": little or big", opt, v);
            return -1;
        }
        *raw |= 2;
        return 1;
    }
    if (strcmp(opt, "--offset") == 0 || strcmp(opt, "--max-bytes") == 0) {
        unsigned long long n;
        int is_max = opt[2] == 'm';
        if (cli_args_value(a, opt, &v) ||
            cli_uint(a->cmd, opt, v, is_max ? 1 : 0, UINT64_MAX / 2, &n))
            return -1;
        if (is_max) opts->max_bytes = n;
        else {
            opts->raw_offset = n;
            *raw |= 2;
        }
        return 1;
    }
    return 0;
}

int cli_raw_check(const char *cmd, int raw)
{
    if ((raw & 2) && !(raw & 1))
        return cli_usage(cmd, "--type, --spacing, --endian and --offset describe raw "
                         "input and need --dims");
    return 0;
}
