/*
 * bench.c -- `segcast demo` and `segcast bench`: speed next to error on the
 * standard scenes (scenes.c, docs/scenes.md).
 *
 * Timing protocol (docs/scenes.md): one warm-up render, then the median and
 * min-max of --repeat (default 5) renders; a frame's time is the render
 * itself (stats.render_ms), the classification and empty-space setup
 * (stats.setup_ms) and the scene load are reported separately.  Errors are
 * RMSE, PSNR and max error (segcast_image_compare) against the scene's
 * reference, TRC at step 1/16 voxel, computed once per scene and size and
 * cached on disk (a float32 NRRD under --cache-dir, default
 * build/bench-cache/, keyed by scene, size, step and library version).
 *
 * The method "sample" is the sampling microbenchmark: exactly the rays and
 * lattice points TRC takes, trilinear sampling only (no classification,
 * composition, skipping or termination), the machine's bound for the
 * renderer's sampling stage.  There is no public API for it, so this file
 * -- and only this file of the tool -- uses the library's internals
 * (lib/internal.h: sc_dispatch_sample_fn, sc_job_ray's job); the tool links
 * the static library, which has them.
 */
#include "cli.h"
#include "scenes.h"
#include "internal.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define BENCH_MAX_SCENES  16
#define BENCH_MAX_CHOICES 8
/* The reference cache of a checkout (run from its root, as make does). */
#define DEFAULT_CACHE_DIR "build/bench-cache"

/* --- Small helpers ----------------------------------------------------- */

/* What one configuration is asked to do. */
typedef enum bench_method {
    BENCH_TRC, BENCH_SRC, BENCH_SRC_FIXED, BENCH_SAMPLE
} bench_method;

static const char *const bench_method_names[] = {"trc", "src", "src-fixed", "sample"};

static int parse_double(const char *text, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(text, &end);
    if (end == text || *end != '\0' || errno == ERANGE || !isfinite(v)) return -1;
    *out = v;
    return 0;
}

static int parse_u32(const char *text, uint32_t lo, uint32_t hi, uint32_t *out)
{
    char *end;
    errno = 0;
    if (text[0] < '0' || text[0] > '9') return -1;
    unsigned long v = strtoul(text, &end, 10);
    if (end == text || *end != '\0' || errno == ERANGE || v < lo || v > hi) return -1;
    *out = (uint32_t)v;
    return 0;
}

/* "WxH", each side 1..SEGCAST_MAX_IMAGE_DIM. */
static int parse_size(const char *text, uint32_t *w, uint32_t *h)
{
    char buf[64];
    const char *x = strchr(text, 'x');
    if (!x || (size_t)(x - text) >= sizeof buf) return -1;
    memcpy(buf, text, (size_t)(x - text));
    buf[x - text] = '\0';
    return parse_u32(buf, 1, SEGCAST_MAX_IMAGE_DIM, w) != 0 ||
           parse_u32(x + 1, 1, SEGCAST_MAX_IMAGE_DIM, h) != 0 ? -1 : 0;
}

/* Matches `--name VALUE` and `--name=VALUE` at argv[*i]; advances *i past
 * the value.  Returns the value, NULL when argv[*i] is another option, and
 * sets *missing when the value is absent. */
static const char *option_value(int argc, char **argv, int *i, const char *name,
                                int *missing)
{
    size_t n = strlen(name);
    const char *arg = argv[*i];
    if (strncmp(arg, name, n) != 0) return NULL;
    if (arg[n] == '=') return arg + n + 1;
    if (arg[n] != '\0') return NULL;
    if (*i + 1 >= argc) {
        *missing = 1;
        return NULL;
    }
    return argv[++*i];
}

/* Splits a comma list into up to `max` items of `out` (pointing into buf). */
static int split_list(const char *text, char *buf, size_t bufsize,
                      const char **out, int max)
{
    if (strlen(text) >= bufsize) return -1;
    strcpy(buf, text);
    int n = 0;
    for (char *p = buf;;) {
        char *comma = strchr(p, ',');
        if (comma) *comma = '\0';
        if (*p == '\0' || n == max) return -1;
        out[n++] = p;
        if (!comma) break;
        p = comma + 1;
    }
    return n;
}

static int isa_from_name(const char *name, segcast_isa *out)
{
    for (int i = SEGCAST_ISA_AUTO; i <= SEGCAST_ISA_AVX512; i++) {
        const char *known = segcast_isa_name((segcast_isa)i);
        if (known && strcmp(known, name) == 0) {
            *out = (segcast_isa)i;
            return 0;
        }
    }
    return -1;
}

static int compare_doubles(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median_of(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, compare_doubles);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* The default cache, only where a build/ folder already is: run from
 * elsewhere, the tool computes the reference without littering the current
 * directory.  An explicit --cache-dir is always created. */
static const char *default_cache_dir(void)
{
    struct stat st;
    return stat("build", &st) == 0 && S_ISDIR(st.st_mode) ? DEFAULT_CACHE_DIR : NULL;
}

/* mkdir -p; 0 when the directory exists afterwards. */
static int make_dirs(const char *path)
{
    char buf[4096];
    if (strlen(path) >= sizeof buf) return -1;
    strcpy(buf, path);
    for (char *p = buf + 1; *p; p++) {
        if (*p != '/') continue;
        *p = '\0';
        if (mkdir(buf, 0777) != 0 && errno != EEXIST) return -1;
        *p = '/';
    }
    if (mkdir(buf, 0777) != 0 && errno != EEXIST) return -1;
    struct stat st;
    return stat(buf, &st) == 0 && S_ISDIR(st.st_mode) ? 0 : -1;
}

static void json_string(FILE *f, const char *s)
{
    fputc('"', f);
    for (; *s; s++) {
        unsigned char c = (unsigned char)*s;
        if (c == '"' || c == '\\') fprintf(f, "\\%c", c);
        else if (c < 0x20) fprintf(f, "\\u%04x", c);
        else fputc(c, f);
    }
    fputc('"', f);
}

/* JSON has no Infinity: an exact match (PSNR infinite) is written null. */
static void json_number(FILE *f, double v)
{
    if (isfinite(v)) fprintf(f, "%.6g", v);
    else fputs("null", f);
}

/* docs/scenes.md: black background.  Opaque black leaves RGB (and so every
 * error figure) as over a transparent one and makes the PNGs look like the
 * scenes' definition, and like VTK's window. */
static void set_scene_background(segcast_settings *set)
{
    set->background[0] = set->background[1] = set->background[2] = 0.0f;
    set->background[3] = 1.0f;
}

/* --- Frames and their times --------------------------------------------- */

typedef struct frame_times {
    double median_ms, min_ms, max_ms;  /* per frame: the render itself */
    double call_median_ms;             /* the whole segcast_render call */
    double setup_ms;                   /* median classification/setup */
    int repeat;
} frame_times;

/* One warm-up, then `repeat` timed renders into rgba. */
static segcast_status time_renders(segcast_context *ctx, const scene *sc,
                                   const segcast_settings *set, int repeat,
                                   float *rgba, frame_times *times,
                                   segcast_stats *stats)
{
    size_t floats = (size_t)4 * sc->width * sc->height;
    double render_ms[64], call_ms[64], setup_ms[64];
    if (repeat > 64) repeat = 64;
    for (int r = -1; r < repeat; r++) {
        double t0 = scene_clock_ms();
        segcast_status st = segcast_render(ctx, sc->volume, sc->tf, sc->camera, set,
                                           sc->width, sc->height, rgba, floats, stats);
        double t1 = scene_clock_ms();
        if (st != SEGCAST_OK) return st;
        if (r < 0) continue; /* the warm-up */
        /* A backend that leaves render_ms 0 is timed by the call. */
        render_ms[r] = stats->render_ms > 0.0 ? stats->render_ms : t1 - t0;
        call_ms[r] = t1 - t0;
        setup_ms[r] = stats->setup_ms;
    }
    times->repeat = repeat;
    times->median_ms = median_of(render_ms, repeat);
    times->min_ms = render_ms[0];
    times->max_ms = render_ms[repeat - 1];
    times->call_median_ms = median_of(call_ms, repeat);
    times->setup_ms = median_of(setup_ms, repeat);
    return SEGCAST_OK;
}

/* --- The sampling microbenchmark (library internals) --------------------- */

/* The render job as segcast_render prepares it for the whole volume (no
 * region): the same dt, box, view size and tiles, so sc_job_ray gives the
 * very rays and lattice TRC takes. */
static segcast_status sampling_job_init(segcast_context *ctx, const scene *sc,
                                        const segcast_settings *set, float *rgba,
                                        sc_render_job *job)
{
    const segcast_volume *v = sc->volume;
    const segcast_camera *cam = sc->camera;
    memset(job, 0, sizeof *job);
    job->volume = v;
    job->tf = sc->tf;
    job->camera = cam;
    job->settings = set;
    job->width = sc->width;
    job->height = sc->height;
    job->rgba = rgba;
    double min_spacing = v->spacing[0];
    if (v->spacing[1] < min_spacing) min_spacing = v->spacing[1];
    if (v->spacing[2] < min_spacing) min_spacing = v->spacing[2];
    job->dt = set->step * min_spacing;
    for (int a = 0; a < 3; a++) {
        job->box_lo[a] = 0.0;
        job->box_hi[a] = (double)(v->dims[a] - 1);
        job->hi_closed[a] = 1;
    }
    job->view_height = cam->projection == SEGCAST_ORTHOGRAPHIC
        ? cam->param : 2.0 * tan(cam->param * (3.14159265358979323846 / 360.0));
    job->view_width = job->view_height * (double)sc->width / (double)sc->height;
    job->tile_size = set->tile_size ? set->tile_size : 32;
    job->accel = NULL;
    segcast_status st = sc_table_build(ctx, sc->tf, job->dt / sc->tf->unit, &job->table);
    if (st != SEGCAST_OK) return st;
    sc_compose_params_init(&job->params, set, &job->table);
    return SEGCAST_OK;
}

typedef struct sampling_run {
    const sc_render_job *job;
    sc_sample_fn fn;
    uint32_t tiles_x, tiles_y;
    uint32_t next_tile;       /* atomic: the next tile to take */
    sc_counters *tile_counters;
} sampling_run;

static void *sampling_worker(void *arg)
{
    sampling_run *run = arg;
    const sc_render_job *job = run->job;
    uint32_t tiles = run->tiles_x * run->tiles_y, ts = job->tile_size;
    for (;;) {
        uint32_t t = __atomic_fetch_add(&run->next_tile, 1, __ATOMIC_RELAXED);
        if (t >= tiles) break;
        uint32_t x0 = (t % run->tiles_x) * ts, y0 = (t / run->tiles_x) * ts;
        uint32_t x1 = x0 + ts < job->width ? x0 + ts : job->width;
        uint32_t y1 = y0 + ts < job->height ? y0 + ts : job->height;
        run->fn(job, x0, y0, x1, y1, &run->tile_counters[t]);
    }
    return NULL;
}

/* One frame of pure sampling on `threads` threads, like segcast_render's
 * tile loop.  Fills the counters and the time of the frame. */
static segcast_status sampling_frame(segcast_context *ctx, sc_render_job *job,
                                     sc_sample_fn fn, uint32_t threads,
                                     sc_counters *total, double *ms)
{
    sampling_run run;
    run.job = job;
    run.fn = fn;
    run.tiles_x = (job->width + job->tile_size - 1) / job->tile_size;
    run.tiles_y = (job->height + job->tile_size - 1) / job->tile_size;
    run.next_tile = 0;
    uint32_t tiles = run.tiles_x * run.tiles_y;
    run.tile_counters = calloc(tiles, sizeof *run.tile_counters);
    pthread_t *ids = calloc(threads, sizeof *ids);
    if (!run.tile_counters || !ids) {
        free(run.tile_counters);
        free(ids);
        return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY, "sampling benchmark: out of memory");
    }
    if (threads > tiles) threads = tiles;
    double t0 = scene_clock_ms();
    uint32_t started = 0;
    for (; started < threads; started++)
        if (pthread_create(&ids[started], NULL, sampling_worker, &run) != 0) break;
    for (uint32_t i = 0; i < started; i++) pthread_join(ids[i], NULL);
    *ms = scene_clock_ms() - t0;
    segcast_status st = SEGCAST_OK;
    if (started < threads) {
        st = sc_fail(ctx, SEGCAST_ERROR_THREAD, "sampling benchmark: thread %u: not started", started);
    } else {
        memset(total, 0, sizeof *total);
        for (uint32_t t = 0; t < tiles; t++) sc_counters_add(total, &run.tile_counters[t]);
    }
    free(run.tile_counters);
    free(ids);
    job->threads = threads;
    return st;
}

/* The microbenchmark under the timing protocol; fills stats like a render
 * (samples, rays, isa, threads, render_ms of the last frame). */
static segcast_status time_sampling(segcast_context *ctx, const scene *sc,
                                    const segcast_settings *set, int repeat,
                                    float *rgba, frame_times *times,
                                    segcast_stats *stats)
{
    sc_sample_fn fn = NULL;
    segcast_isa used = SEGCAST_ISA_SCALAR;
    segcast_status st = sc_dispatch_sample_fn(ctx, set->isa, &fn, &used);
    if (st != SEGCAST_OK) return st;
    sc_render_job job;
    st = sampling_job_init(ctx, sc, set, rgba, &job);
    if (st != SEGCAST_OK) return st;
    uint32_t threads = set->threads;
    if (threads == 0) {
        long cores = sysconf(_SC_NPROCESSORS_ONLN);
        threads = cores > 0 ? (uint32_t)cores : 1;
    }
    double frame_ms[64];
    if (repeat > 64) repeat = 64;
    sc_counters counters;
    memset(&counters, 0, sizeof counters);
    for (int r = -1; r < repeat && st == SEGCAST_OK; r++) {
        double ms = 0.0;
        st = sampling_frame(ctx, &job, fn, threads, &counters, &ms);
        if (r >= 0) frame_ms[r] = ms;
    }
    sc_table_free(&job.table);
    if (st != SEGCAST_OK) return st;
    memset(stats, 0, sizeof *stats);
    sc_counters_to_stats(&counters, stats);
    stats->backend = SEGCAST_BACKEND_CPU;
    stats->isa = used;
    stats->threads = job.threads;
    snprintf(stats->device, sizeof stats->device, "cpu");
    times->repeat = repeat;
    times->median_ms = median_of(frame_ms, repeat);
    times->min_ms = frame_ms[0];
    times->max_ms = frame_ms[repeat - 1];
    times->call_median_ms = times->median_ms;
    times->setup_ms = 0.0;
    stats->render_ms = times->median_ms;
    return SEGCAST_OK;
}

/* --- The reference image, cached on disk ---------------------------------- */

typedef struct reference {
    float *rgba;        /* 4 * width * height, or NULL when not computed */
    int valid;          /* computed or read (rgba may be freed since) */
    char path[4096];    /* the cache file ("" without a cache) */
    int from_cache;
    double render_ms;   /* the time it took to compute (0 from the cache) */
} reference;

/* The NRRD header of a cached reference: a float32 4 x W x H image with the
 * key that must match for the cache to be used. */
static void reference_header(const scene *sc, char *buf, size_t size)
{
    const uint16_t probe = 1;
    const char *endian = *(const uint8_t *)&probe ? "little" : "big";
    snprintf(buf, size,
             "NRRD0004\n"
             "# segcast bench reference: TRC, premultiplied RGBA float32\n"
             "type: float\ndimension: 3\nsizes: 4 %u %u\nendian: %s\nencoding: raw\n"
             "segcast_scene:=%s\nsegcast_version:=%s\nsegcast_method:=trc\n"
             "segcast_step:=%.17g\nsegcast_view_height:=%.17g\n\n",
             sc->width, sc->height, endian, sc->def->name, segcast_version(),
             SCENE_STEP_REFERENCE, sc->view_height);
}

static int reference_load(const char *path, const char *header, float *rgba, size_t floats)
{
    FILE *f = fopen(path, "rb");
    if (!f) return -1;
    size_t hlen = strlen(header);
    char *got = malloc(hlen + 1);
    int ok = got && fread(got, 1, hlen, f) == hlen && memcmp(got, header, hlen) == 0 &&
             fread(rgba, sizeof(float), floats, f) == floats && fgetc(f) == EOF;
    free(got);
    fclose(f);
    return ok ? 0 : -1;
}

/* Written beside the final name and renamed, so that a reader never sees a
 * partial file (two benches may share the cache). */
static int reference_store(const char *path, const char *header, const float *rgba,
                           size_t floats)
{
    char tmp[4200];
    snprintf(tmp, sizeof tmp, "%s.tmp.%ld", path, (long)getpid());
    FILE *f = fopen(tmp, "wb");
    if (!f) return -1;
    int ok = fwrite(header, 1, strlen(header), f) == strlen(header) &&
             fwrite(rgba, sizeof(float), floats, f) == floats;
    ok = fclose(f) == 0 && ok;
    if (ok && rename(tmp, path) == 0) return 0;
    unlink(tmp);
    return -1;
}

/* TRC at step 1/16 on the scene, from the cache when it holds it.  With
 * cached_only, a reference not in the cache is not computed: 1 is returned
 * and ref->rgba is NULL. */
static int reference_get(segcast_context *ctx, const scene *sc, uint32_t threads,
                         const char *cache_dir, int cached_only, reference *ref)
{
    size_t floats = (size_t)4 * sc->width * sc->height;
    memset(ref, 0, sizeof *ref);
    ref->rgba = malloc(floats * sizeof(float));
    if (!ref->rgba) {
        cli_error("bench", "%s: out of memory for the reference image", sc->def->name);
        return -1;
    }
    char header[1024];
    reference_header(sc, header, sizeof header);
    if (cache_dir) {
        snprintf(ref->path, sizeof ref->path, "%s/%s-%ux%u-trc-step%g-v%s.nrrd",
                 cache_dir, sc->def->name, sc->width, sc->height,
                 SCENE_STEP_REFERENCE, segcast_version());
        if (reference_load(ref->path, header, ref->rgba, floats) == 0) {
            ref->from_cache = ref->valid = 1;
            return 0;
        }
    }
    if (cached_only) {
        free(ref->rgba);
        ref->rgba = NULL;
        return 1;
    }
    segcast_settings set;
    segcast_settings_default(&set);
    set.method = SEGCAST_TRC;
    set.step = SCENE_STEP_REFERENCE;
    /* The oracle: exact (no early termination), double positions and
     * accumulators (segcast.h, "Numerics"). */
    set.early_stop = 1.0;
    set.isa = SEGCAST_ISA_SCALAR;
    set.threads = threads;
    set_scene_background(&set);
    segcast_stats stats = SEGCAST_STATS_INIT;
    double t0 = scene_clock_ms();
    segcast_status st = segcast_render(ctx, sc->volume, sc->tf, sc->camera, &set,
                                       sc->width, sc->height, ref->rgba, floats, &stats);
    ref->render_ms = scene_clock_ms() - t0;
    if (st != SEGCAST_OK) {
        cli_error("bench", "%s: reference: %s", sc->def->name, segcast_last_error(ctx));
        free(ref->rgba);
        ref->rgba = NULL;
        return -1;
    }
    ref->valid = 1;
    if (cache_dir && (make_dirs(cache_dir) != 0 ||
                      reference_store(ref->path, header, ref->rgba, floats) != 0)) {
        /* Not fatal: the figures are right, the next run just recomputes. */
        fprintf(stderr, "segcast: bench: %s: cannot write the cache, continuing without it\n",
                ref->path);
        ref->path[0] = '\0';
    }
    return 0;
}

/* --- One measured configuration ------------------------------------------- */

typedef struct bench_config {
    bench_method method;
    double step, similarity;
    double early_stop;          /* settings.early_stop */
    uint32_t max_length, fixed_length, threads;
    segcast_backend backend;
    segcast_isa isa;
    int skipping;
} bench_config;

typedef struct bench_result {
    const scene *sc;
    bench_config config;
    frame_times times;
    segcast_stats stats;
    int have_error;
    double rmse, psnr, max_error;
} bench_result;

static void config_settings(const bench_config *c, segcast_settings *set)
{
    segcast_settings_default(set);
    set->method = c->method == BENCH_SRC ? SEGCAST_SRC
                : c->method == BENCH_SRC_FIXED ? SEGCAST_SRC_FIXED : SEGCAST_TRC;
    set->step = c->step;
    set->similarity = c->similarity;
    set->max_length = c->max_length;
    set->fixed_length = c->fixed_length;
    set->threads = c->threads;
    set->backend = c->backend;
    set->isa = c->isa;
    set->empty_space_skipping = c->skipping;
    set->early_stop = c->early_stop;
    set_scene_background(set);
}

/* The early termination of a configuration: "ERT exact" (early_stop 1) or
 * "ERT A"; nothing for the sampling benchmark, which does not terminate. */
static void config_termination(const bench_config *c, char *buf, size_t size)
{
    if (c->method == BENCH_SAMPLE) buf[0] = '\0';
    else if (c->early_stop >= 1.0) snprintf(buf, size, " ERT exact");
    else snprintf(buf, size, " ERT %.9g", c->early_stop);
}

static void config_parameters(const bench_config *c, char *buf, size_t size)
{
    char ert[48];
    config_termination(c, ert, sizeof ert);
    switch (c->method) {
    case BENCH_SRC:
        snprintf(buf, size, "step %g S=%g M=%u%s", c->step, c->similarity, c->max_length, ert);
        break;
    case BENCH_SRC_FIXED:
        snprintf(buf, size, "step %g n=%u%s", c->step, c->fixed_length, ert);
        break;
    default:
        snprintf(buf, size, "step %g%s", c->step, ert);
        break;
    }
}

/* The backend column: the ISA used on the CPU, the device (without its
 * platform, which the JSON keeps) for OpenCL. */
static void result_engine(const bench_result *r, char *buf, size_t size)
{
    if (r->stats.backend == SEGCAST_BACKEND_OPENCL) {
        const char *device = strrchr(r->stats.device, ':');
        device = device ? device + 1 : r->stats.device;
        while (*device == ' ') device++;
        snprintf(buf, size, "opencl %.40s", device);
    } else
        snprintf(buf, size, "cpu %s", segcast_isa_name(r->stats.isa));
}

static double result_msamples_per_s(const bench_result *r)
{
    return r->times.median_ms > 0.0
        ? (double)r->stats.samples / (r->times.median_ms * 1e3) : 0.0;
}

/* The frame time per pixel's ray (setup, empty space and samples). */
static double result_ns_per_ray(const bench_result *r)
{
    return r->stats.rays ? r->times.median_ms * 1e6 / (double)r->stats.rays : 0.0;
}

static void table_header(void)
{
    printf("| scene | size | method | parameters | backend | threads | median ms | min-max ms "
           "| setup ms | Msamples/s | ns/ray | samples | TF lookups | composites | PSNR dB | RMSE "
           "| max error |\n");
    printf("|---|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
}

static void table_row(const bench_result *r)
{
    char params[128], engine[200], err[96];
    config_parameters(&r->config, params, sizeof params);
    result_engine(r, engine, sizeof engine);
    if (!r->have_error) snprintf(err, sizeof err, "- | - | -");
    else if (isinf(r->psnr)) snprintf(err, sizeof err, "inf | 0 | 0");
    else snprintf(err, sizeof err, "%.2f | %.5f | %.4f", r->psnr, r->rmse, r->max_error);
    char threads[16] = "-"; /* OpenCL: the device's own */
    if (r->stats.backend == SEGCAST_BACKEND_CPU)
        snprintf(threads, sizeof threads, "%u", r->stats.threads);
    printf("| %s | %ux%u | %s | %s | %s | %s | %.2f | %.2f-%.2f | %.3f | %.1f | %.1f | %llu "
           "| %llu | %llu | %s |\n",
           r->sc->def->name, r->sc->width, r->sc->height,
           bench_method_names[r->config.method], params, engine, threads,
           r->times.median_ms, r->times.min_ms, r->times.max_ms, r->times.setup_ms,
           result_msamples_per_s(r), result_ns_per_ray(r),
           (unsigned long long)r->stats.samples, (unsigned long long)r->stats.tf_lookups,
           (unsigned long long)r->stats.composites, err);
    fflush(stdout);
}

static void json_result(FILE *f, const bench_result *r, const reference *ref)
{
    const bench_config *c = &r->config;
    fprintf(f, "    {\"scene\": ");
    json_string(f, r->sc->def->name);
    fprintf(f, ", \"width\": %u, \"height\": %u, \"method\": \"%s\",\n",
            r->sc->width, r->sc->height, bench_method_names[c->method]);
    fprintf(f, "     \"parameters\": {\"step\": %.6g", c->step);
    if (c->method == BENCH_SRC)
        fprintf(f, ", \"S\": %.6g, \"M\": %u", c->similarity, c->max_length);
    if (c->method == BENCH_SRC_FIXED) fprintf(f, ", \"n\": %u", c->fixed_length);
    if (c->method != BENCH_SAMPLE) fprintf(f, ", \"early_stop\": %.9g", c->early_stop);
    fprintf(f, ", \"empty_space_skipping\": %s},\n", c->skipping ? "true" : "false");
    fprintf(f, "     \"backend\": \"%s\", \"isa\": ",
            r->stats.backend == SEGCAST_BACKEND_OPENCL ? "opencl" : "cpu");
    if (r->stats.backend == SEGCAST_BACKEND_OPENCL) fputs("null", f);
    else json_string(f, segcast_isa_name(r->stats.isa));
    fprintf(f, ", \"device\": ");
    json_string(f, r->stats.device);
    if (r->stats.backend == SEGCAST_BACKEND_CPU)
        fprintf(f, ", \"threads\": %u", r->stats.threads);
    else
        fputs(", \"threads\": null", f);
    fprintf(f, ", \"repeat\": %d,\n", r->times.repeat);
    fprintf(f, "     \"median_ms\": %.4f, \"min_ms\": %.4f, \"max_ms\": %.4f, "
               "\"call_median_ms\": %.4f, \"setup_ms\": %.4f, \"load_ms\": %.4f,\n",
            r->times.median_ms, r->times.min_ms, r->times.max_ms, r->times.call_median_ms,
            r->times.setup_ms, r->sc->load_ms);
    fprintf(f, "     \"ns_per_ray\": %.4f,\n", result_ns_per_ray(r));
    fprintf(f, "     \"msamples_per_s\": %.4f, \"rays\": %llu, \"samples\": %llu, "
               "\"tf_lookups\": %llu, \"composites\": %llu, \"skipped_samples\": %llu, "
               "\"terminated_rays\": %llu, \"gradient_samples\": %llu,\n",
            result_msamples_per_s(r), (unsigned long long)r->stats.rays,
            (unsigned long long)r->stats.samples, (unsigned long long)r->stats.tf_lookups,
            (unsigned long long)r->stats.composites,
            (unsigned long long)r->stats.skipped_samples,
            (unsigned long long)r->stats.terminated_rays,
            (unsigned long long)r->stats.gradient_samples);
    fprintf(f, "     \"psnr\": ");
    if (r->have_error) json_number(f, r->psnr); else fputs("null", f);
    fprintf(f, ", \"rmse\": ");
    if (r->have_error) json_number(f, r->rmse); else fputs("null", f);
    fprintf(f, ", \"max_error\": ");
    if (r->have_error) json_number(f, r->max_error); else fputs("null", f);
    fprintf(f, ",\n     \"reference\": ");
    if (ref && ref->valid) {
        fprintf(f, "{\"method\": \"trc\", \"step\": %.6g, \"file\": ", SCENE_STEP_REFERENCE);
        json_string(f, ref->path);
        fprintf(f, ", \"cached\": %s, \"render_ms\": %.2f}", ref->from_cache ? "true" : "false",
                ref->render_ms);
    } else {
        fputs("null", f);
    }
    fputs("}", f);
}

/* --- segcast bench ---------------------------------------------------------- */

static void bench_usage(FILE *f)
{
    fprintf(f,
"usage: segcast bench [--scene NAME[,NAME...]|--all] [--method LIST] [options]\n"
"Renders standard scenes (docs/scenes.md) with the timing protocol: one warm-up,\n"
"then the median and min-max of --repeat renders (the render itself; setup\n"
"and load reported separately), next to the error against the scene's\n"
"reference (TRC at step 1/16, cached in --cache-dir).  Prints a markdown\n"
"table; --json writes the figures.\n"
"  --scene LIST        scenes (default: default); --list shows them\n"
"  --all               every scene whose data is installed\n"
"  --method LIST       trc,src,src-fixed,sample (default trc,src); sample is the\n"
"                      sampling microbenchmark (TRC's samples, no composition)\n"
"  -S X  -M N  -n N    SRC similarity (3), maximum length (3), fixed length (3)\n"
"  --step X            sample distance in voxels (default 0.5)\n"
"  --early-stop LIST   early_stop values, each a number in (0, 1] or default\n"
"                      (1 - 2^-9); 1 is exact (default: default)\n"
"  --backend LIST      cpu,opencl (default cpu)\n"
"  --isa LIST          auto,scalar,sse2,avx2,avx512 or all (supported ones);\n"
"                      default auto\n"
"  --threads N         render threads (default 0: all cores)\n"
"  --repeat N          timed renders after the warm-up (default 5)\n"
"  --size WxH          override the scene's image size (same view)\n"
"  --no-skip           disable empty-space skipping\n"
"  --json FILE         write the results as JSON\n"
"  --save-images DIR   write each image (and the reference) as PNG into DIR\n"
"  --cache-dir DIR     reference cache (default " DEFAULT_CACHE_DIR " when\n"
"                      ./build exists, else none)\n"
"  --no-cache          always recompute the reference, store nothing\n"
"  --no-reference      skip the reference and the error columns\n"
"  --against-cpu       errors against the CPU render (first ISA) of the same\n"
"                      scene and method instead of the reference: how far\n"
"                      OpenCL devices and other ISAs are from it\n");
}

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
    bench_config base;
    int repeat;
    uint32_t width, height;
    const char *json_path, *images_dir, *cache_dir;
    int use_reference;
    int against_cpu; /* errors against the CPU image of the same method */
    char scene_buf[1024], list_buf[1024];
} bench_options;

static int usage_error(const char *cmd, const char *fmt, const char *arg)
{
    char msg[512];
    snprintf(msg, sizeof msg, fmt, arg);
    cli_error(cmd, "%s (see segcast %s --help)", msg, cmd);
    return 2;
}

static int parse_methods(const char *text, bench_options *o)
{
    const char *items[BENCH_MAX_CHOICES];
    int n = split_list(text, o->list_buf, sizeof o->list_buf, items, BENCH_MAX_CHOICES);
    if (n < 0) return -1;
    o->method_count = 0;
    for (int i = 0; i < n; i++) {
        int found = -1;
        for (int m = 0; m < 4; m++)
            if (strcmp(items[i], bench_method_names[m]) == 0) found = m;
        if (found < 0) return -1;
        o->methods[o->method_count++] = (bench_method)found;
    }
    return 0;
}

static int parse_backends(const char *text, bench_options *o)
{
    const char *items[BENCH_MAX_CHOICES];
    int n = split_list(text, o->list_buf, sizeof o->list_buf, items, BENCH_MAX_CHOICES);
    if (n < 0) return -1;
    o->backend_count = 0;
    for (int i = 0; i < n; i++) {
        if (strcmp(items[i], "cpu") == 0) o->backends[o->backend_count++] = SEGCAST_BACKEND_CPU;
        else if (strcmp(items[i], "opencl") == 0)
            o->backends[o->backend_count++] = SEGCAST_BACKEND_OPENCL;
        else return -1;
    }
    return 0;
}

static int parse_isas(const char *text, bench_options *o)
{
    const char *items[BENCH_MAX_CHOICES];
    int n = split_list(text, o->list_buf, sizeof o->list_buf, items, BENCH_MAX_CHOICES);
    if (n < 0) return -1;
    o->isa_count = 0;
    for (int i = 0; i < n; i++) {
        if (strcmp(items[i], "all") == 0) {
            /* The scalar reference and each SIMD ISA this CPU runs. */
            for (int a = SEGCAST_ISA_SCALAR; a <= SEGCAST_ISA_AVX512; a++)
                if (segcast_isa_supported((segcast_isa)a) && o->isa_count < BENCH_MAX_CHOICES)
                    o->isas[o->isa_count++] = (segcast_isa)a;
            continue;
        }
        segcast_isa isa;
        if (isa_from_name(items[i], &isa) != 0 || o->isa_count == BENCH_MAX_CHOICES) return -1;
        o->isas[o->isa_count++] = isa;
    }
    return 0;
}

static int parse_early_stops(const char *text, bench_options *o)
{
    const char *items[BENCH_MAX_CHOICES];
    int n = split_list(text, o->list_buf, sizeof o->list_buf, items, BENCH_MAX_CHOICES);
    if (n < 0) return -1;
    o->early_stop_count = 0;
    for (int i = 0; i < n; i++) {
        double v = SEGCAST_DEFAULT_EARLY_STOP;
        if (strcmp(items[i], "default") != 0 &&
            (parse_double(items[i], &v) != 0 || !(v > 0.0) || !(v <= 1.0)))
            return -1;
        o->early_stops[o->early_stop_count++] = v;
    }
    return 0;
}

static void list_scenes(void)
{
    for (size_t i = 0; i < scene_count(); i++) {
        const scene_def *d = scene_at(i);
        printf("%-20s %ux%u  %s%s\n", d->name, d->width, d->height, d->description,
               scene_available(d) ? "" : "  (data not installed)");
    }
    printf("%-20s %s\n", "default", scene_find("default")->name);
}

/* 0 to go on, 1 for --help/--list (exit 0), 2 for a usage error. */
static int bench_parse(int argc, char **argv, bench_options *o)
{
    memset(o, 0, sizeof *o);
    o->methods[0] = BENCH_TRC;
    o->methods[1] = BENCH_SRC;
    o->method_count = 2;
    o->backends[0] = SEGCAST_BACKEND_CPU;
    o->backend_count = 1;
    o->isas[0] = SEGCAST_ISA_AUTO;
    o->isa_count = 1;
    o->early_stops[0] = SEGCAST_DEFAULT_EARLY_STOP;
    o->early_stop_count = 1;
    o->base.step = SCENE_STEP_STANDARD;
    o->base.similarity = 3.0;
    o->base.max_length = 3;
    o->base.fixed_length = 3;
    o->base.skipping = 1;
    o->base.early_stop = SEGCAST_DEFAULT_EARLY_STOP;
    o->repeat = 5;
    o->cache_dir = default_cache_dir();
    o->use_reference = 1;
    const char *cmd = argv[0];
    for (int i = 1; i < argc; i++) {
        int missing = 0;
        const char *v, *arg = argv[i];
        if (strcmp(arg, "--help") == 0 || strcmp(arg, "-h") == 0) {
            bench_usage(stdout);
            return 1;
        } else if (strcmp(arg, "--list") == 0) {
            list_scenes();
            return 1;
        } else if (strcmp(arg, "--all") == 0) {
            o->all = 1;
        } else if (strcmp(arg, "--no-skip") == 0) {
            o->base.skipping = 0;
        } else if (strcmp(arg, "--no-cache") == 0) {
            o->cache_dir = NULL;
        } else if (strcmp(arg, "--no-reference") == 0) {
            o->use_reference = 0;
        } else if (strcmp(arg, "--against-cpu") == 0) {
            o->against_cpu = 1;
        } else if ((v = option_value(argc, argv, &i, "--scene", &missing))) {
            int n = split_list(v, o->scene_buf, sizeof o->scene_buf, o->scene_names,
                               BENCH_MAX_SCENES);
            if (n < 0) return usage_error(cmd, "--scene %s: a comma list of scene names", v);
            o->scene_count = n;
        } else if ((v = option_value(argc, argv, &i, "--method", &missing))) {
            if (parse_methods(v, o) != 0)
                return usage_error(cmd, "--method %s: a comma list of trc, src, src-fixed, sample", v);
        } else if ((v = option_value(argc, argv, &i, "--backend", &missing))) {
            if (parse_backends(v, o) != 0)
                return usage_error(cmd, "--backend %s: cpu, opencl or both", v);
        } else if ((v = option_value(argc, argv, &i, "--isa", &missing))) {
            if (parse_isas(v, o) != 0)
                return usage_error(cmd, "--isa %s: a comma list of auto, scalar, sse2, avx2, avx512, all", v);
        } else if ((v = option_value(argc, argv, &i, "--early-stop", &missing))) {
            if (parse_early_stops(v, o) != 0)
                return usage_error(cmd, "--early-stop %s: a comma list of numbers in (0, 1] "
                                   "or default", v);
        } else if ((v = option_value(argc, argv, &i, "--step", &missing))) {
            if (parse_double(v, &o->base.step) != 0 || o->base.step < SEGCAST_MIN_STEP)
                return usage_error(cmd, "--step %s: a number >= 1/1024", v);
        } else if ((v = option_value(argc, argv, &i, "-S", &missing))) {
            if (parse_double(v, &o->base.similarity) != 0 || o->base.similarity < 0.0)
                return usage_error(cmd, "-S %s: a number >= 0", v);
        } else if ((v = option_value(argc, argv, &i, "-M", &missing))) {
            if (parse_u32(v, 1, UINT32_MAX, &o->base.max_length) != 0)
                return usage_error(cmd, "-M %s: an integer >= 1", v);
        } else if ((v = option_value(argc, argv, &i, "-n", &missing))) {
            if (parse_u32(v, 1, UINT32_MAX, &o->base.fixed_length) != 0)
                return usage_error(cmd, "-n %s: an integer >= 1", v);
        } else if ((v = option_value(argc, argv, &i, "--threads", &missing))) {
            if (parse_u32(v, 0, SEGCAST_MAX_THREADS, &o->base.threads) != 0)
                return usage_error(cmd, "--threads %s: an integer in 0..256", v);
        } else if ((v = option_value(argc, argv, &i, "--repeat", &missing))) {
            uint32_t r;
            if (parse_u32(v, 1, 64, &r) != 0)
                return usage_error(cmd, "--repeat %s: an integer in 1..64", v);
            o->repeat = (int)r;
        } else if ((v = option_value(argc, argv, &i, "--size", &missing))) {
            if (parse_size(v, &o->width, &o->height) != 0)
                return usage_error(cmd, "--size %s: WxH, each in 1..65536", v);
        } else if ((v = option_value(argc, argv, &i, "--json", &missing))) {
            o->json_path = v;
        } else if ((v = option_value(argc, argv, &i, "--save-images", &missing))) {
            o->images_dir = v;
        } else if ((v = option_value(argc, argv, &i, "--cache-dir", &missing))) {
            o->cache_dir = v;
        } else if (missing) {
            return usage_error(cmd, "%s: missing value", arg);
        } else {
            return usage_error(cmd, "%s: unknown option", arg);
        }
        if (missing) return usage_error(cmd, "%s: missing value", arg);
    }
    if (o->all && o->scene_count)
        return usage_error(cmd, "%s: give --scene or --all, not both", "--all");
    if (o->against_cpu) {
        /* The CPU rows run first, so that each later row has its image. */
        int cpu = -1;
        for (int b = 0; b < o->backend_count; b++)
            if (o->backends[b] == SEGCAST_BACKEND_CPU) cpu = b;
        if (cpu < 0)
            return usage_error(cmd, "%s: needs cpu among --backend", "--against-cpu");
        o->backends[cpu] = o->backends[0];
        o->backends[0] = SEGCAST_BACKEND_CPU;
        o->use_reference = 0;
    }
    for (int s = 0; s < o->scene_count; s++)
        if (!scene_find(o->scene_names[s]))
            return usage_error(cmd, "--scene %s: unknown scene (segcast bench --list)",
                               o->scene_names[s]);
    return 0;
}

static int save_png(const char *dir, const char *scene_name, const char *what,
                    const float *rgba, uint32_t w, uint32_t h)
{
    char path[4096], err[512];
    snprintf(path, sizeof path, "%s/%s-%s.png", dir, scene_name, what);
    if (make_dirs(dir) != 0 || cli_write_png(path, rgba, w, h, err, sizeof err) != 0) {
        cli_error("bench", "%s: cannot write the image", path);
        return -1;
    }
    return 0;
}

/* Runs one configuration; 0 done, 1 skipped (unsupported here), -1 failed. */
static int bench_one(segcast_context *ctx, const scene *sc, const bench_config *c,
                     int repeat, float *rgba, const reference *ref, bench_result *r)
{
    segcast_settings set;
    config_settings(c, &set);
    memset(r, 0, sizeof *r);
    r->stats.size = sizeof r->stats;
    r->sc = sc;
    r->config = *c;
    segcast_status st = c->method == BENCH_SAMPLE
        ? time_sampling(ctx, sc, &set, repeat, rgba, &r->times, &r->stats)
        : time_renders(ctx, sc, &set, repeat, rgba, &r->times, &r->stats);
    const char *engine = c->backend == SEGCAST_BACKEND_OPENCL ? "opencl" : segcast_isa_name(c->isa);
    if (st == SEGCAST_ERROR_UNSUPPORTED) {
        fprintf(stderr, "segcast: bench: %s %s on %s: skipped: %s\n", sc->def->name,
                bench_method_names[c->method], engine, segcast_last_error(ctx));
        return 1;
    }
    if (st != SEGCAST_OK) {
        cli_error("bench", "%s %s on %s: %s", sc->def->name, bench_method_names[c->method],
                  engine, segcast_last_error(ctx));
        return -1;
    }
    /* The microbenchmark's image is sums of samples, not colours. */
    if (ref && ref->rgba && c->method != BENCH_SAMPLE) {
        segcast_image_compare(rgba, ref->rgba, sc->width, sc->height, &r->rmse, &r->psnr,
                              &r->max_error);
        r->have_error = 1;
    }
    return 0;
}

/* --against-cpu: the first CPU row of a method keeps its image; later rows
 * of the method (OpenCL, other ISAs) get their errors against it. */
static int against_cpu(const scene *sc, const bench_config *c, const float *rgba,
                       float **cpu_image, bench_result *r)
{
    size_t floats = (size_t)4 * sc->width * sc->height;
    if (*cpu_image) {
        segcast_image_compare(rgba, *cpu_image, sc->width, sc->height, &r->rmse, &r->psnr,
                              &r->max_error);
        r->have_error = 1;
        return 0;
    }
    if (c->backend != SEGCAST_BACKEND_CPU) return 0;
    *cpu_image = malloc(floats * sizeof(float));
    if (!*cpu_image) {
        cli_error("bench", "%s: out of memory for the CPU image", sc->def->name);
        return -1;
    }
    memcpy(*cpu_image, rgba, floats * sizeof(float));
    return 0;
}

static int write_json(const char *path, const bench_result *results, const reference *refs,
                      const int *result_ref, int count, int against_cpu)
{
    char tmp[4200];
    snprintf(tmp, sizeof tmp, "%s.tmp.%ld", path, (long)getpid());
    FILE *f = fopen(tmp, "w");
    if (!f) {
        cli_error("bench", "%s: %s", path, strerror(errno));
        return -1;
    }
    fprintf(f, "{\"tool\": \"segcast bench\", \"segcast_version\": ");
    json_string(f, segcast_version());
    fprintf(f, ", \"timing\": \"median and min-max of repeat renders after one warm-up; "
               "render only (stats.render_ms)\",\n  \"errors_against\": \"%s\",\n"
               "  \"results\": [\n", against_cpu ? "cpu" : "reference");
    for (int i = 0; i < count; i++) {
        json_result(f, &results[i], result_ref[i] >= 0 ? &refs[result_ref[i]] : NULL);
        fputs(i + 1 < count ? ",\n" : "\n", f);
    }
    fputs("  ]\n}\n", f);
    int ok = !ferror(f);
    ok = fclose(f) == 0 && ok;
    if (!ok || rename(tmp, path) != 0) {
        cli_error("bench", "%s: cannot write", path);
        unlink(tmp);
        return -1;
    }
    return 0;
}

int cmd_bench(int argc, char **argv)
{
    bench_options o;
    int rc = bench_parse(argc, argv, &o);
    if (rc == 1) return 0;
    if (rc != 0) return rc;

    /* The scenes to run. */
    const scene_def *defs[BENCH_MAX_SCENES];
    int ndefs = 0;
    if (o.all) {
        for (size_t i = 0; i < scene_count() && ndefs < BENCH_MAX_SCENES; i++) {
            if (scene_available(scene_at(i))) defs[ndefs++] = scene_at(i);
            else fprintf(stderr, "segcast: bench: %s: skipped: %s is not installed\n",
                         scene_at(i)->name, scene_at(i)->volume_path);
        }
    } else if (o.scene_count == 0) {
        defs[ndefs++] = scene_find("default");
    } else {
        for (int s = 0; s < o.scene_count; s++) defs[ndefs++] = scene_find(o.scene_names[s]);
    }

    int max_results = ndefs * o.method_count * o.backend_count * o.isa_count *
                      o.early_stop_count;
    bench_result *results = calloc((size_t)max_results + 1, sizeof *results);
    int *result_ref = calloc((size_t)max_results + 1, sizeof *result_ref);
    scene *scenes = calloc((size_t)ndefs, sizeof *scenes);
    reference *refs = calloc((size_t)ndefs, sizeof *refs);
    segcast_context *ctx = NULL;
    float *rgba = NULL;
    /* --against-cpu: the CPU image of each method, of the current scene. */
    float *cpu_images[BENCH_MAX_CHOICES] = {NULL};
    int count = 0, failed = 0, table_started = 0;
    if (!results || !result_ref || !scenes || !refs ||
        segcast_context_create(&ctx) != SEGCAST_OK) {
        cli_error("bench", "out of memory");
        failed = 1;
    }

    for (int s = 0; s < ndefs && !failed; s++) {
        char err[1024];
        scene *sc = &scenes[s];
        if (scene_open(ctx, defs[s], o.width, o.height, sc, err, sizeof err) != 0) {
            cli_error("bench", "%s", err);
            failed = 1;
            break;
        }
        free(rgba);
        for (int m = 0; m < BENCH_MAX_CHOICES; m++) {
            free(cpu_images[m]);
            cpu_images[m] = NULL;
        }
        rgba = malloc((size_t)4 * sc->width * sc->height * sizeof(float));
        if (!rgba) {
            cli_error("bench", "%s: out of memory for the image", defs[s]->name);
            failed = 1;
            break;
        }
        if (o.use_reference) {
            if (reference_get(ctx, sc, o.base.threads, o.cache_dir, 0, &refs[s]) != 0) {
                failed = 1;
                break;
            }
            fprintf(stderr, "segcast: bench: %s: loaded in %.0f ms; reference TRC step 1/16 "
                    "%s (%.0f ms)\n", defs[s]->name, sc->load_ms,
                    refs[s].from_cache ? "from the cache" : "computed", refs[s].render_ms);
            if (o.images_dir &&
                save_png(o.images_dir, defs[s]->name, "reference", refs[s].rgba, sc->width,
                         sc->height) != 0) {
                failed = 1;
                break;
            }
        }
        for (int b = 0; b < o.backend_count && !failed; b++) {
            /* The ISA choice is the CPU's; OpenCL runs each method once. */
            int isas = o.backends[b] == SEGCAST_BACKEND_CPU ? o.isa_count : 1;
            for (int a = 0; a < isas && !failed; a++) {
                for (int m = 0; m < o.method_count && !failed; m++) {
                  /* The sampling benchmark does not terminate: one row. */
                  int stops = o.methods[m] == BENCH_SAMPLE ? 1 : o.early_stop_count;
                  for (int e = 0; e < stops && !failed; e++) {
                    bench_config c = o.base;
                    c.method = o.methods[m];
                    c.early_stop = o.early_stops[e];
                    c.backend = o.backends[b];
                    c.isa = o.backends[b] == SEGCAST_BACKEND_CPU ? o.isas[a] : SEGCAST_ISA_AUTO;
                    if (c.method == BENCH_SAMPLE && c.backend != SEGCAST_BACKEND_CPU) continue;
                    bench_result *r = &results[count];
                    int got = bench_one(ctx, sc, &c, o.repeat, rgba,
                                        o.use_reference ? &refs[s] : NULL, r);
                    if (got < 0) failed = 1;
                    if (got != 0) continue;
                    if (o.against_cpu && c.method != BENCH_SAMPLE &&
                        against_cpu(sc, &c, rgba, &cpu_images[m], r) != 0) {
                        failed = 1;
                        continue;
                    }
                    result_ref[count] = o.use_reference ? s : -1;
                    count++;
                    if (!table_started) {
                        table_header();
                        table_started = 1;
                    }
                    table_row(r);
                    if (o.images_dir && c.method != BENCH_SAMPLE) {
                        char what[160];
                        snprintf(what, sizeof what, "%s-%s%s", bench_method_names[c.method],
                                 r->stats.backend == SEGCAST_BACKEND_OPENCL
                                     ? "opencl" : segcast_isa_name(r->stats.isa),
                                 c.early_stop >= 1.0 && o.early_stop_count > 1 ? "-exact" : "");
                        if (save_png(o.images_dir, defs[s]->name, what, rgba, sc->width,
                                     sc->height) != 0)
                            failed = 1;
                    }
                  }
                }
            }
        }
        /* The results keep the scene's name, size and load time and the
         * reference's file; the volume and the images can go. */
        scene_close(sc);
        free(refs[s].rgba);
        refs[s].rgba = NULL;
    }
    if (!failed && count == 0) fprintf(stderr, "segcast: bench: nothing could be run here\n");
    if (!failed && o.json_path && write_json(o.json_path, results, refs, result_ref, count,
                                          o.against_cpu) != 0)
        failed = 1;

    for (int s = 0; scenes && refs && s < ndefs; s++) {
        scene_close(&scenes[s]);
        free(refs[s].rgba);
    }
    free(rgba);
    for (int m = 0; m < BENCH_MAX_CHOICES; m++) free(cpu_images[m]);
    free(results);
    free(result_ref);
    free(scenes);
    free(refs);
    segcast_context_destroy(ctx);
    return failed ? 1 : 0;
}

/* --- segcast demo ------------------------------------------------------------- */

static void demo_usage(FILE *f)
{
    fprintf(f,
"usage: segcast demo [-o FILE.png] [options]\n"
"Renders the default scene (ch2-anterior, or shepp-logan-256 without the ch2\n"
"data) with TRC and SRC (S=3, M=3) at step 0.5, writes both side by side\n"
"(TRC left, SRC right) as one PNG, and prints both frame times (median and\n"
"min-max of --repeat renders after a warm-up) and the error of SRC against\n"
"TRC, and both against the scene's reference, TRC at step 1/16 (computed\n"
"once, about 8 TRC frames of work, then read from --cache-dir, the cache of\n"
"segcast bench).\n"
"  -o FILE             the image (default demo.png)\n"
"  --scene NAME        another standard scene (segcast bench --list)\n"
"  --size WxH          override the image size of each half\n"
"  --threads N         render threads (default 0: all cores)\n"
"  --repeat N          timed renders after the warm-up (default 5)\n"
"  --no-reference      no comparison against the reference\n"
"  --cache-dir DIR     reference cache (default " DEFAULT_CACHE_DIR " when\n"
"                      ./build exists, else none)\n"
"  --no-cache          recompute the reference, store nothing\n");
}

static void demo_print_error(const char *what, const float *a, const float *b,
                             uint32_t w, uint32_t h)
{
    double rmse, psnr, max_error;
    segcast_image_compare(a, b, w, h, &rmse, &psnr, &max_error);
    if (isinf(psnr)) printf("%-28s identical\n", what);
    else printf("%-28s RMSE %.5f  PSNR %.2f dB  max error %.4f\n", what, rmse, psnr, max_error);
}

int cmd_demo(int argc, char **argv)
{
    const char *out_path = "demo.png", *scene_name = "default";
    const char *cache_dir = default_cache_dir();
    const char *cmd = argv[0];
    uint32_t width = 0, height = 0, threads = 0, repeat = 5;
    int with_reference = 1;
    for (int i = 1; i < argc; i++) {
        int missing = 0;
        const char *v, *arg = argv[i];
        if (strcmp(arg, "--help") == 0 || strcmp(arg, "-h") == 0) {
            demo_usage(stdout);
            return 0;
        } else if (strcmp(arg, "--no-reference") == 0) {
            with_reference = 0;
        } else if (strcmp(arg, "--no-cache") == 0) {
            cache_dir = NULL;
        } else if ((v = option_value(argc, argv, &i, "-o", &missing))) {
            out_path = v;
        } else if ((v = option_value(argc, argv, &i, "--scene", &missing))) {
            if (!scene_find(v))
                return usage_error(cmd, "--scene %s: unknown scene (segcast bench --list)", v);
            scene_name = v;
        } else if ((v = option_value(argc, argv, &i, "--size", &missing))) {
            if (parse_size(v, &width, &height) != 0)
                return usage_error(cmd, "--size %s: WxH, each in 1..65536", v);
        } else if ((v = option_value(argc, argv, &i, "--threads", &missing))) {
            if (parse_u32(v, 0, SEGCAST_MAX_THREADS, &threads) != 0)
                return usage_error(cmd, "--threads %s: an integer in 0..256", v);
        } else if ((v = option_value(argc, argv, &i, "--repeat", &missing))) {
            if (parse_u32(v, 1, 64, &repeat) != 0)
                return usage_error(cmd, "--repeat %s: an integer in 1..64", v);
        } else if ((v = option_value(argc, argv, &i, "--cache-dir", &missing))) {
            cache_dir = v;
        } else if (missing) {
            return usage_error(cmd, "%s: missing value", arg);
        } else {
            return usage_error(cmd, "%s: unknown option", arg);
        }
        if (missing) return usage_error(cmd, "%s: missing value", arg);
    }
    if (width && (uint64_t)width * 2 > SEGCAST_MAX_IMAGE_DIM)
        return usage_error(cmd, "--size %s: twice the width must be at most 65536", "WxH");

    segcast_context *ctx = NULL;
    scene sc;
    memset(&sc, 0, sizeof sc);
    char err[1024];
    if (segcast_context_create(&ctx) != SEGCAST_OK) {
        cli_error("demo", "out of memory");
        return 1;
    }
    if (scene_open(ctx, scene_find(scene_name), width, height, &sc, err, sizeof err) != 0) {
        cli_error("demo", "%s", err);
        segcast_context_destroy(ctx);
        return 1;
    }
    uint32_t w = sc.width, h = sc.height;
    size_t floats = (size_t)4 * w * h;
    float *trc = malloc(floats * sizeof(float)), *src = malloc(floats * sizeof(float));
    float *both = malloc(2 * floats * sizeof(float));
    int failed = !trc || !src || !both;
    if (failed) cli_error("demo", "out of memory for the images");

    bench_result r_trc, r_src;
    reference ref;
    memset(&ref, 0, sizeof ref);
    bench_config c;
    memset(&c, 0, sizeof c);
    c.step = SCENE_STEP_STANDARD;
    c.similarity = 3.0;
    c.max_length = 3;
    c.fixed_length = 3;
    c.threads = threads;
    c.skipping = 1;
    c.early_stop = SEGCAST_DEFAULT_EARLY_STOP;
    c.backend = SEGCAST_BACKEND_CPU;
    c.isa = SEGCAST_ISA_AUTO;
    if (!failed) {
        c.method = BENCH_TRC;
        failed = bench_one(ctx, &sc, &c, (int)repeat, trc, NULL, &r_trc) != 0;
    }
    if (!failed) {
        c.method = BENCH_SRC;
        failed = bench_one(ctx, &sc, &c, (int)repeat, src, NULL, &r_src) != 0;
    }
    /* TRC at step 1/16 on the scalar oracle is 8 scalar TRC frames of work
     * (ch2: about 16 s on 2 cores), once: then it comes from the cache. */
    if (!failed && with_reference)
        failed = reference_get(ctx, &sc, threads, cache_dir, 0, &ref) != 0;
    if (!failed) {
        for (uint32_t y = 0; y < h; y++) {
            memcpy(both + (size_t)4 * (2 * (size_t)w * y), trc + (size_t)4 * w * y,
                   (size_t)4 * w * sizeof(float));
            memcpy(both + (size_t)4 * (2 * (size_t)w * y + w), src + (size_t)4 * w * y,
                   (size_t)4 * w * sizeof(float));
        }
        if (cli_write_png(out_path, both, 2 * w, h, err, sizeof err) != 0) {
            cli_error("demo", "%s", err);
            failed = 1;
        }
    }
    if (!failed) {
        printf("scene %s: %s, %ux%u, step %g, %u threads, cpu %s\n", sc.def->name,
               sc.def->description, w, h, c.step, r_trc.stats.threads,
               segcast_isa_name(r_trc.stats.isa));
        printf("%-28s %8.2f ms  (min %.2f, max %.2f; median of %u after a warm-up), "
               "%llu samples\n", "TRC", r_trc.times.median_ms, r_trc.times.min_ms,
               r_trc.times.max_ms, repeat, (unsigned long long)r_trc.stats.samples);
        printf("%-28s %8.2f ms  (min %.2f, max %.2f), %llu samples, %llu composites, "
               "speed-up %.2fx\n", "SRC S=3 M=3", r_src.times.median_ms, r_src.times.min_ms,
               r_src.times.max_ms, (unsigned long long)r_src.stats.samples,
               (unsigned long long)r_src.stats.composites,
               r_src.times.median_ms > 0 ? r_trc.times.median_ms / r_src.times.median_ms : 0.0);
        demo_print_error("SRC against TRC:", src, trc, w, h);
        if (ref.rgba) {
            printf("reference TRC step 1/16 %s (%.0f ms)\n",
                   ref.from_cache ? "from the cache" : "computed", ref.render_ms);
            demo_print_error("TRC against the reference:", trc, ref.rgba, w, h);
            demo_print_error("SRC against the reference:", src, ref.rgba, w, h);
        }
        printf("wrote %s (%ux%u: TRC left, SRC right)\n", out_path, 2 * w, h);
    }
    free(ref.rgba);
    free(trc);
    free(src);
    free(both);
    scene_close(&sc);
    segcast_context_destroy(ctx);
    return failed ? 1 : 0;
}
