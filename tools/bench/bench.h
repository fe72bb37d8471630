/*
 * bench.h -- what the files of segcast-bench share (tools/bench).
 *
 * segcast-bench.c runs the configurations, options.c reads the command
 * line (one table row per option), output.c writes the markdown table and
 * the JSON.  The scenes, the timing protocol and the cached reference are
 * tools/scenes' (shared with `segcast demo`); the volume readers and the
 * PNG writer are the segcast tool's.  Only the public API of segcast.h is
 * used, and its experimental section for the sampling microbenchmark.
 */
#ifndef SEGCAST_BENCH_H
#define SEGCAST_BENCH_H

#define SEGCAST_EXPERIMENTAL
#include "segcast.h"
#include "reference.h"
#include "scenes.h"
#include "timing.h"

#define BENCH_MAX_SCENES  16
#define BENCH_MAX_CHOICES 8

/* What one configuration is asked to do. */
typedef enum bench_method {
    BENCH_TRC, BENCH_SRC, BENCH_SRC_FIXED, BENCH_SAMPLE,
    BENCH_TOLERANCE, /* settings.tolerance > 0: the renderer chooses the work */
    BENCH_METHOD_COUNT
} bench_method;

extern const char *const bench_method_names[BENCH_METHOD_COUNT];

/* One measured configuration: the settings of its renders (the scene's
 * defaults, with the method's and the options' fields set) and what the
 * table and the JSON say about it. */
typedef struct bench_config {
    bench_method method;
    segcast_settings settings;
} bench_config;

typedef struct bench_result {
    const scene *sc;
    bench_config config;
    frame_times times;
    double round_ms[TIMING_MAX_REPEAT]; /* the timed frames' render_ms, round by round */
    segcast_stats stats;
    int have_error;
    double rmse, psnr, max_error;
    int reference;      /* index of the scene's reference, -1 for none */
} bench_result;

typedef struct bench_options {
    const char *scene_names[BENCH_MAX_SCENES];
    int scene_count, all;
    bench_method methods[BENCH_MAX_CHOICES];
    int method_count;
    segcast_backend backends[BENCH_MAX_CHOICES];
    int backend_count;
    segcast_isa isas[BENCH_MAX_CHOICES];
    int isa_count;
    double early_stops[BENCH_MAX_CHOICES];
    int early_stop_count;
    double tolerances[BENCH_MAX_CHOICES]; /* --tolerance, for BENCH_TOLERANCE */
    int tolerance_count;
    int shades[BENCH_MAX_CHOICES];        /* --shading: settings.shade of each */
    int shade_count;                      /* 0: --shade's (or the default's) only */
    segcast_settings base;      /* what every configuration shares */
    int repeat;
    uint32_t width, height;
    const char *json_path, *images_dir, *cache_dir;
    int use_reference;
    int against_cpu; /* errors against the CPU image of the same method */
    char scene_buf[1024], list_buf[1024];
} bench_options;

/* options.c: 0 to go on, 1 after --help or --list (exit 0), 2 after a
 * usage error (printed). */
int bench_parse(int argc, char **argv, bench_options *o);

/* options.c: "composite", "mip", "minip", "average" (--blend's names). */
const char *bench_blend_name(segcast_blend blend);

/* output.c */
void bench_table_header(void);
void bench_table_row(const bench_result *r);
/* Writes every result atomically (a temporary file renamed); 0 or -1
 * after printing why. */
int bench_write_json(const char *path, const bench_result *results, int count,
                     const reference *refs, int against_cpu);

#endif /* SEGCAST_BENCH_H */
