/*
 * reader.h -- the volume readers (NRRD, NIfTI-1/2, raw), the gzip and bzip2
 * helpers and the grid orientation they share.
 *
 * Choice: small own readers rather than Teem's nrrd or nifti_clib from
 * Debian: we need four voxel types, two formats and strict size checks; the
 * readers are small, fuzzed, and add no run-time dependency but zlib and
 * libbz2 (NRRD's bzip2 encoding).
 *
 * Every reader parses a memory buffer (a mapped file, stdin read to memory,
 * or a fuzzer's input) and never calls the library, so the fuzz targets link
 * these files alone.  Memory rules, checked in this order:
 *   - every declared size is checked for overflow and against max_bytes
 *     (the voxel bytes, as stored and as converted) before any allocation;
 *   - raw data must be present in full in the buffer (trailing bytes are
 *     ignored); a gzip stream must inflate to exactly the declared bytes;
 *   - nothing larger than the declared data is ever allocated.
 */
#ifndef SEGCAST_CLI_READER_H
#define SEGCAST_CLI_READER_H

#include "segcast.h"

#include <stddef.h>
#include <stdint.h>

/* The documented default of --max-bytes: 8 GiB of voxel data. */
#define CLI_DEFAULT_MAX_BYTES ((uint64_t)8 << 30)

/* A voxel type as stored in a file. */
typedef enum cli_stype {
    CLI_S_NONE = 0,
    CLI_S_INT8, CLI_S_UINT8, CLI_S_INT16, CLI_S_UINT16,
    CLI_S_INT32, CLI_S_UINT32, CLI_S_INT64, CLI_S_UINT64,
    CLI_S_FLOAT32, CLI_S_FLOAT64
} cli_stype;

size_t cli_stype_size(cli_stype t);
const char *cli_stype_name(cli_stype t);
/* Parses "uint8", "int16", ... (the names cli_stype_name gives). */
cli_stype cli_stype_parse(const char *name);
/* The library type a stored type is read into: uint8, uint16, int16 and
 * float32 as they are, int8 widened to int16, every other type converted to
 * float32 (int32/int64 beyond 2^24 lose digits; info says "converted"). */
segcast_dtype cli_stype_memory(cli_stype t);
size_t cli_dtype_size(segcast_dtype t);
const char *cli_dtype_name(segcast_dtype t);

/* Memory: a byte range that someone else owns. */
typedef struct cli_bytes {
    const uint8_t *data;
    size_t size;
} cli_bytes;

/* How a detached NRRD data file is fetched: fills *out (valid until the
 * reader returns; *release is then called with *handle). */
typedef int (*cli_fetch_fn)(void *user, const char *name, cli_bytes *out,
                            void **handle, char *err, size_t errsize);
typedef void (*cli_release_fn)(void *user, void *handle);

/* Parameters of raw input (and a limit for all). */
typedef struct cli_read_opts {
    uint64_t max_bytes;         /* 0 = CLI_DEFAULT_MAX_BYTES */
    const char *name;           /* the input's file name (NULL or "" for a
                                   stream): a NIfTI .hdr finds its .img by it */
    cli_fetch_fn fetch;         /* NULL: detached NRRD data (or a NIfTI
                                   .img) is an error; names are relative to
                                   the input's directory */
    cli_release_fn release;
    void *fetch_user;
    /* raw only */
    size_t raw_dims[3];
    cli_stype raw_type;
    double raw_spacing[3];
    int raw_big_endian;
    uint64_t raw_offset;
} cli_read_opts;

/* What a reader found, and the voxels in the library's layout and native
 * byte order.  The grid is in the CLI's world, RAS patient space:
 * index (i, j, k) lies at origin + direction * diag(spacing) * (i, j, k),
 * direction row-major with column c the unit world direction of index axis
 * c (as segcast_volume_create_oriented takes them). */
typedef struct cli_volume_data {
    const char *format;         /* "NRRD", "NIfTI-1", "NIfTI-2", "raw" */
    const char *encoding;       /* "raw", "gzip", "bzip2", "ascii", "hex" */
    size_t dims[3];
    double spacing[3];
    double origin[3];
    double direction[9];
    /* Where the grid came from: "sform", "qform", "pixdim" (NIfTI),
     * "space directions", "spacings", "none" (NRRD), "options" (raw). */
    const char *orientation_from;
    char space[48];             /* the file's space ("RAS", the NRRD space
                                   field, "" when it has none) */
    int sheared;                /* the file's axes were not orthogonal: the
                                   nearest rotation is used */
    const char *units;          /* the file's spatial unit ("mm", "um", "m",
                                   "" when it names none: mm assumed) */
    cli_stype stored;           /* the type in the file */
    segcast_dtype type;         /* the type of voxels */
    int big_endian;             /* byte order in the file */
    uint64_t data_offset;       /* bytes before the voxels (in the stream) */
    int has_scaling;            /* NIfTI: scl_slope, scl_inter present */
    double scl_slope, scl_inter;
    int scaling_applied;        /* slope != 0 and (slope, inter) != (1, 0) */
    char data_file[256];        /* NRRD detached data (the first of several
                                   files) or a NIfTI pair's .img, "" if none */
    size_t data_files;          /* how many data files (0: attached) */
    const void *voxels;         /* dims product, type, native order */
    void *owned;                /* free() it (may be == voxels or NULL) */
} cli_volume_data;

void cli_volume_data_free(cli_volume_data *v);

/* Each returns 0, or -1 with "what is wrong" in err (no path prefix).  On
 * failure nothing is allocated.  voxels may point into `in` (when no
 * conversion is needed and it is aligned): keep `in` until done. */
int cli_read_nrrd(cli_bytes in, const cli_read_opts *opts,
                  cli_volume_data *out, char *err, size_t errsize);
int cli_read_nifti(cli_bytes in, const cli_read_opts *opts,
                   cli_volume_data *out, char *err, size_t errsize);
int cli_read_raw(cli_bytes in, const cli_read_opts *opts,
                 cli_volume_data *out, char *err, size_t errsize);

/* Which reader a buffer's first bytes call for: "NRRD", "NIfTI-1" or
 * "NIfTI-2" (plain or gzip-compressed), or NULL (raw or unknown). */
const char *cli_sniff_format(cli_bytes in);

/* --- shared by the readers (convert.c) ------------------------------------ */

/* Checks dims (1..SEGCAST_MAX_DIM each, voxel count <= SEGCAST_MAX_VOXELS)
 * and the stored and converted byte counts against max_bytes; sets *bytes
 * to the stored size. */
int cli_check_size(const size_t dims[3], cli_stype stored, segcast_dtype mem,
                   uint64_t max_bytes, uint64_t *bytes, char *err,
                   size_t errsize);
/* Turns `count` stored voxels at src into out->voxels of out->type
 * (swapping bytes when the file order is not ours, applying
 * v * slope + inter when scale is nonzero).  src_owned: a malloc'd buffer
 * holding src that this function takes over (freed or kept as voxels), or
 * NULL when src belongs to the caller. */
int cli_convert_voxels(const uint8_t *src, void *src_owned, size_t count,
                       int scale, double slope, double inter,
                       cli_volume_data *out, char *err, size_t errsize);
int cli_host_big_endian(void);

/* --- gzip over memory (gz.c) ---------------------------------------------- */

/* Inflates a gzip (or zlib) stream from in into exactly `size` bytes of a
 * new malloc'd buffer, after discarding `skip` decompressed bytes; fails
 * when the stream is corrupt, ends early, or holds more than skip + size
 * bytes. */
int cli_gunzip_exact(cli_bytes in, uint64_t skip, uint64_t size, uint8_t **out,
                     char *err, size_t errsize);
/* Inflates at most `size` bytes from the start of a gzip stream into buf;
 * *got is how many came.  For reading a compressed header. */
int cli_gunzip_prefix(cli_bytes in, uint8_t *buf, size_t size, size_t *got,
                      char *err, size_t errsize);
int cli_is_gzip(cli_bytes in);
/* Inflates from in into exactly size bytes at out (which the caller owns),
 * after discarding skip decompressed bytes; the same checks as
 * cli_gunzip_exact. */
int cli_gunzip_into(cli_bytes in, uint64_t skip, uint8_t *out, uint64_t size,
                    char *err, size_t errsize);

/* --- bzip2 over memory (bz2.c) --------------------------------------------- */

/* As cli_gunzip_into, for a bzip2 stream (concatenated streams as one). */
int cli_bunzip2_into(cli_bytes in, uint64_t skip, uint8_t *out, uint64_t size,
                     char *err, size_t errsize);

/* --- grid orientation (orient.c) --------------------------------------------- */

/* From the axis vectors of a grid (m row-major, column c = the world step
 * along index axis c, any length) to spacing (the lengths) and an
 * orthonormal direction.  Columns orthogonal within 1e-4 are
 * orthonormalised exactly; *sheared is set when they are further from
 * orthogonal (the nearest rotation, by polar decomposition, is used).  -1
 * when a column is zero or not finite or the axes are (nearly) dependent. */
int cli_grid_from_axes(const double m[9], double spacing[3], double direction[9],
                       int *sheared);
/* The three-letter code of a direction (nibabel's aff2axcodes): for each
 * index axis the world axis it runs closest to, R/L, A/P, S/I.  code gets
 * 4 bytes. */
void cli_axis_codes(const double direction[9], char code[4]);
/* An identity grid: origin 0, direction I. */
void cli_grid_identity(cli_volume_data *v);
/* --- transfer function files (tffile.c) ---------------------------------- */

/* How colours between two points are interpolated (VTK's
 * vtkColorTransferFunction colour spaces). */
typedef enum cli_tf_space {
    CLI_TF_RGB = 0, CLI_TF_HSV, CLI_TF_LAB, CLI_TF_DIVERGING
} cli_tf_space;

/* Control points as segcast_tf_create_points takes them: opacity pairs
 * (value, a) and colour quads (value, r, g, b). */
typedef struct cli_tf_points {
    double *opacity;
    size_t opacity_points;
    double *color;
    size_t color_points;
    cli_tf_space space;
    /* The values are fractions of the domain: a JSON colour map (a ParaView
     * preset) or a text file saying `normalized`, with every value in
     * [0, 1]. */
    int normalized;
} cli_tf_points;

#define CLI_TF_MAX_POINTS 65536

/* Parses a TF file: ParaView colour-map JSON when its first non-blank byte
 * is '[' or '{' ("RGBPoints" [v,r,g,b,...], optional "Points"
 * [v,a,mid,sharp,...]; midpoint and sharpness are ignored; "ColorSpace"),
 * else the text format: per line `v a` (opacity) or `v r g b` (colour), `#`
 * comments, and the directives `normalized` and `colorspace NAME`.  A
 * UTF-8 byte-order mark is skipped.  Values must not decrease (two points
 * at one value make a step; three are an error), a, r, g, b lie in [0, 1],
 * all finite.  Either list may be empty (the caller decides).  Errors name
 * the line. */
int cli_parse_tf(cli_bytes in, cli_tf_points *out, char *err, size_t errsize);
/* "RGB", "HSV", "Lab" (or "CIELAB"), "Diverging": 0, else -1. */
int cli_tf_space_parse(const char *name, cli_tf_space *out);
/* The colour at t in [0, 1] between colours a and b (colorspace.c). */
void cli_tf_interpolate(cli_tf_space space, const double a[3], const double b[3],
                        double t, double out[3]);
void cli_tf_points_free(cli_tf_points *p);

/* --- errors --------------------------------------------------------------- */

/* snprintf into err; returns -1 so readers can `return cli_set_err(...)`. */
int cli_set_err(char *err, size_t errsize, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

#endif /* SEGCAST_CLI_READER_H */
