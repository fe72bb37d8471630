/*
 * cli.h -- what the files of the segcast command-line tool share.
 *
 * main.c holds the command table; render.c, info.c, phantom.c and tf.c the
 * subcommands; nifti.c, nrrd.c and raw.c the volume readers (each parses a
 * memory buffer, so the fuzz targets can call them directly); image.c the
 * image writers; util.c errors, option parsing, file and output helpers;
 * interrupt.c SIGINT and SIGTERM; declared.c how much of a stream to read;
 * demo.c `demo`, on the standard scenes of tools/scenes/.  segcast-bench
 * (tools/bench) links these files too, all but main.c.
 */
#ifndef SEGCAST_CLI_H
#define SEGCAST_CLI_H

#include "segcast.h"

#include <stddef.h>
#include <stdint.h>

#if defined(__GNUC__)
#define CLI_PRINTF(a, b) __attribute__((format(printf, a, b)))
#else
#define CLI_PRINTF(a, b)
#endif

/* --- The interface used by tools/scenes and tools/bench (keep these) ------- */

/* 0 on success; on failure a message "WHAT: what is wrong" in err. path may be "-". */
int cli_load_volume(segcast_context *ctx, const char *path, segcast_volume **out,
                    char *err, size_t errsize);
/* Writes 8-bit RGBA PNG (atomically, "-" = stdout). 0 on success. */
int cli_write_png(const char *path, const float *rgba, uint32_t w, uint32_t h,
                  char *err, size_t errsize);
/* Prints "segcast: WHAT: MESSAGE\n" on stderr. */
void cli_error(const char *what, const char *fmt, ...) CLI_PRINTF(2, 3);
/* The name messages start with: "segcast", or "segcast-bench" (main sets it). */
extern const char *cli_program;

/* --- The tool's own files ------------------------------------------------- */

#include "reader.h"

#include <stdio.h>

/* Exit statuses. */
#define CLI_EXIT_FAILURE 1
#define CLI_EXIT_USAGE 2

/* Prints "segcast: MESSAGE\n" (MESSAGE already "WHAT: what is wrong"). */
void cli_error_msg(const char *msg);
/* A usage error: prints "segcast: CMD: MESSAGE (see segcast CMD --help)"
 * (cmd NULL: "PROGRAM: MESSAGE (see PROGRAM --help)") and returns
 * CLI_EXIT_USAGE. */
int cli_usage(const char *cmd, const char *fmt, ...) CLI_PRINTF(2, 3);

/* Command-line scanning: options (-x, --long, --long=value) and operands
 * in any order; "--" ends the options; "-" alone is an operand. */
typedef struct cli_args {
    int argc;
    char **argv;
    int next;
    int options_done;
    const char *inline_value;   /* from --long=value */
    const char *cmd;            /* for messages */
} cli_args;

void cli_args_init(cli_args *a, const char *cmd, int argc, char **argv);
/* 1 with *opt = the option ("--size") or *operand = an operand (the other
 * set to NULL); 0 at the end. */
int cli_args_next(cli_args *a, const char **opt, const char **operand);
/* The value of option opt; a usage error (returns CLI_EXIT_USAGE) when
 * missing.  An option without a value given --opt=value is also one. */
int cli_args_value(cli_args *a, const char *opt, const char **value);
int cli_args_no_value(cli_args *a, const char *opt);

/* Strict number parsing for options: the whole text, finite, in range;
 * a usage error naming the option otherwise. */
int cli_num(const char *cmd, const char *opt, const char *text, double lo,
            double hi, double *out);
int cli_uint(const char *cmd, const char *opt, const char *text,
             unsigned long long lo, unsigned long long hi,
             unsigned long long *out);
/* n comma-separated numbers ("1,2,3"). */
int cli_num_list(const char *cmd, const char *opt, const char *text, int n,
                 double lo, double hi, double *out);

/* Files in memory, read with read(2) ("-" is stdin).  A regular file that
 * shrinks while it is read is an error ("changed while being read"). */
typedef struct cli_file {
    cli_bytes bytes;
    uint8_t *buf;       /* malloc'd; cli_file_close frees it */
} cli_file;
/* How much of a stream its first bytes declare: the total bytes to read,
 * or CLI_NEED_MORE when the prefix does not tell yet (at_end: there is no
 * more; regular: the input is a regular file, whose size bounds the read
 * anyway).  Called again with each longer prefix until it knows. */
#define CLI_NEED_MORE UINT64_MAX
typedef uint64_t (*cli_need_fn)(cli_bytes prefix, int at_end, int regular,
                                void *user);
/* Reads what `need` declares (need NULL: the whole file), at most `limit`
 * bytes: more than that without `need` is an error. */
int cli_file_read(const char *path, uint64_t limit, cli_need_fn need,
                  void *need_user, cli_file *f, char *err, size_t errsize);
int cli_file_open(const char *path, uint64_t limit, cli_file *f, char *err,
                  size_t errsize);
void cli_file_close(cli_file *f);

/* Output that appears complete or not at all.  A new or regular PATH is
 * written to DIR/.segcast-XXXXXXXXXX.tmp beside it (a unique name made with
 * O_EXCL), synced, and renamed over PATH on success; a replaced file's mode
 * and owner carry over; a symbolic link to a file has that file replaced.  "-" (stdout), a character device (/dev/null) or a
 * FIFO is written directly.  Anything else (a directory, socket, block
 * device) is refused, and so is a write-protected file without
 * CLI_OUT_FORCE.  Temporary files are removed on SIGINT and SIGTERM. */
#define CLI_OUT_FORCE 1u
typedef struct cli_out {
    FILE *f;
    int is_stdout;
    int direct;         /* stdout, device or FIFO: no temporary file */
    int closed;
    char *path;
    char *tmp;          /* NULL when direct or published */
    int temp_slot;      /* registered with interrupt.c, -1 if none */
} cli_out;
/* Says whether PATH can be written as output (see above), without
 * touching it: a turntable checks all its names before the first render. */
int cli_out_check(const char *path, unsigned flags, char *err, size_t errsize);
/* "-", a character device or a FIFO: written directly. */
int cli_out_is_direct(const char *path);
int cli_out_open(cli_out *o, const char *path, unsigned flags, char *err,
                 size_t errsize);
/* "stdout" or the path, for messages. */
const char *cli_out_name(const cli_out *o);
/* Flushes, syncs and closes (checking every error, with its errno text);
 * the file stays at tmp. */
int cli_out_close(cli_out *o, char *err, size_t errsize);
/* Renames tmp to path (nothing to do when direct). */
int cli_out_publish(cli_out *o, char *err, size_t errsize);
/* Closes and removes tmp; frees.  Safe after publish (then only frees). */
void cli_out_discard(cli_out *o);

/* --- SIGINT and SIGTERM (interrupt.c) ------------------------------------- */

#include <signal.h>

/* Installs the handlers (each command that writes files calls it). */
void cli_interrupt_install(void);
/* Blocks SIGINT and SIGTERM around a critical step. */
void cli_interrupt_block(sigset_t *saved);
void cli_interrupt_unblock(const sigset_t *saved);
/* A temporary file the handler removes: the slot, or -1 when full. */
int cli_temp_register(const char *path);
void cli_temp_forget(int slot);
/* on: a signal only sets cli_interrupted() (a render polls it and stops);
 * off: a signal removes the temporary files and ends the process. */
void cli_interrupt_defer(int on);
/* The signal received (SIGINT, SIGTERM), 0 if none. */
int cli_interrupted(void);
/* After a deferred signal: removes the temporary files and dies of it, so
 * the shell reports 130 or 143.  Returns when no signal came. */
void cli_interrupt_die(void);

/* --- images (image.c) ------------------------------------------------------ */

typedef enum cli_image_format {
    CLI_IMAGE_PNG = 0,   /* 8-bit RGBA, straight alpha */
    CLI_IMAGE_PNG16,     /* 16-bit RGBA, straight alpha */
    CLI_IMAGE_RGB,       /* 8-bit RGB PNG: the colour over the background */
    CLI_IMAGE_NRRD       /* float32 4 x W x H, premultiplied RGBA */
} cli_image_format;

int cli_image_format_parse(const char *name, cli_image_format *out);
/* By the extension: .png, .nrrd; none: png.  -1 for another extension. */
int cli_image_format_of_path(const char *path, cli_image_format *out);
int cli_write_image_stream(FILE *f, cli_image_format format, const float *rgba,
                           uint32_t w, uint32_t h, char *err, size_t errsize);
int cli_write_image(const char *path, cli_image_format format,
                    const float *rgba, uint32_t w, uint32_t h, char *err,
                    size_t errsize);

/* --- volumes (volume.c) ---------------------------------------------------- */

/* Loads a volume with options (raw parameters, --max-bytes); raw is
 * nonzero when --dims was given.  meta (may be NULL) receives what the file
 * holds (its voxels already released).  0 or -1 with "PATH: ..." in err. */
int cli_load_volume_ex(segcast_context *ctx, const char *path,
                       const cli_read_opts *opts, int raw,
                       segcast_volume **out, cli_volume_data *meta, char *err,
                       size_t errsize);
/* As cli_load_volume_ex, but the volume borrows the buffer the reader
 * filled instead of copying it (a 2 GiB volume costs 2 GiB, not 4):
 * *keep holds that memory; cli_volume_keep_free it after the volume's
 * last release and the context's destruction. */
typedef struct cli_volume_keep {
    void *memory;
} cli_volume_keep;
int cli_load_volume_borrowing(segcast_context *ctx, const char *path,
                              const cli_read_opts *opts, int raw,
                              segcast_volume **out, cli_volume_data *meta,
                              cli_volume_keep *keep, char *err, size_t errsize);
void cli_volume_keep_free(cli_volume_keep *keep);
/* Parses the raw-reader and limit options shared by render and info:
 * returns 1 when opt was one of them (and stored), 0 when not, -1 on a
 * usage error (already printed).  *raw gets bit 0 for --dims, bit 1 for
 * another raw option (which alone is a usage error: see cli_raw_check). */
int cli_volume_option(cli_args *a, const char *opt, cli_read_opts *opts,
                      int *raw);
void cli_read_opts_default(cli_read_opts *opts);
/* CLI_EXIT_USAGE (printed) when raw options came without --dims. */
int cli_raw_check(const char *cmd, int raw);
#define CLI_VOLUME_OPTIONS_HELP \
"  --dims X,Y,Z        raw input: voxels along x, y, z\n" \
"  --type T            raw input: uint8|uint16|int16|float32 (also int8,\n" \
"                      int32, uint32, int64, uint64, float64: converted)\n" \
"  --spacing SX,SY,SZ  raw input: voxel spacing (default 1,1,1)\n" \
"  --endian E          raw input: little|big (default little)\n" \
"  --offset BYTES      raw input: bytes before the voxels (default 0)\n" \
"  --max-bytes N       refuse volumes of more voxel bytes (default 8 GiB)\n"

/* How many bytes of a volume stream to read (declared.c): what the header
 * in `prefix` declares, CLI_NEED_MORE when it needs more bytes to tell,
 * `limit` when it cannot tell.  raw: as cli_volume_option sets it.  Called
 * with ever longer prefixes of one stream; cli_declared_free after. */
typedef struct cli_declared {
    const cli_read_opts *opts;
    int raw;
    uint64_t limit;
    struct cli_gz_end *gz;      /* a gzip stream followed to its end */
} cli_declared;
uint64_t cli_declared_size(cli_declared *d, cli_bytes prefix, int at_end, int regular);
void cli_declared_free(cli_declared *d);

/* --- transfer functions (tfload.c) --------------------------------------- */

/* --tf NAME|FILE with optional --opacity FILE and --tf-domain: a preset
 * when NAME is one, else a file.  domain NULL: the preset's, or the span of
 * the file's points; a normalised file goes onto domain, else onto
 * data_range (the volume's value range; NULL: [0, 1]). */
int cli_load_tf(segcast_context *ctx, const char *spec, const char *opacity_file,
                const double *domain, const double *data_range, segcast_tf **out,
                char *err, size_t errsize);

/* --- the progress bar (progress.c) ---------------------------------------- */

typedef struct cli_progress {
    int mode;           /* -1 --no-progress, 0 automatic, 1 --progress */
    int terminal;       /* stderr is one */
    int shown;          /* a bar is on the line now */
    double start, last_draw;
    unsigned long long frames, frame;
    double fraction;    /* of the current frame */
} cli_progress;
void cli_progress_init(cli_progress *p, int mode, unsigned long long frames);
/* The fraction of the current frame done, in [0, 1]; draws when due. */
void cli_progress_update(cli_progress *p, double fraction);
void cli_progress_next_frame(cli_progress *p);
/* Erases the bar before other output on stderr (a newline where stderr is
 * not a terminal). */
void cli_progress_clear(cli_progress *p);

/* --- subcommands --------------------------------------------------------- */

int cmd_render(int argc, char **argv);
int cmd_info(int argc, char **argv);
int cmd_phantom(int argc, char **argv);
int cmd_tf(int argc, char **argv);
int cmd_demo(int argc, char **argv);

/* JSON string output with escapes. */
void cli_json_string(FILE *f, const char *s);

#endif /* SEGCAST_CLI_H */
