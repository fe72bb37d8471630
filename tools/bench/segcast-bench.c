/*
 * segcast-bench.c -- the benchmark of `make bench` (tools/bench/bench.mk):
 * speed next to error on the standard scenes (docs/scenes.md).  Built into
 * build/segcast-bench, never installed.
 *
 * For each scene, backend, ISA, method and early_stop asked for, one
 * configuration under the timing protocol (tools/scenes/timing.h), its
 * error against the scene's reference (tools/scenes/reference.h) or, with
 * --against-cpu, against the first CPU image of the same method.  The
 * method "sample" is the sampling microbenchmark: exactly the rays and
 * lattice points TRC takes, trilinear sampling only (no classification,
 * composition, skipping or termination), the machine's bound for the
 * renderer's sampling stage: segcast_sample_benchmark, the one call of
 * segcast.h's experimental section used here.
 */
#include "bench.h"
#include "cli.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* --- One configuration ------------------------------------------------------- */

/* early_stop is the tolerance for BENCH_TOLERANCE, whose renders choose
 * their own termination. */
static void config_init(const bench_options *o, bench_method method, segcast_backend backend,
                        segcast_isa isa, double early_stop, bench_config *c)
{
    c->method = method;
    c->settings = o->base;
    c->settings.method = method == BENCH_SRC ? SEGCAST_SRC
                       : method == BENCH_SRC_FIXED ? SEGCAST_SRC_FIXED : SEGCAST_TRC;
    c->settings.backend = backend;
    c->settings.isa = backend == SEGCAST_BACKEND_CPU ? isa : SEGCAST_ISA_AUTO;
    c->settings.early_stop = early_stop;
    if (method == BENCH_TOLERANCE) {
        c->settings.early_stop = SEGCAST_DEFAULT_EARLY_STOP;
        c->settings.tolerance = early_stop;
    }
}

static segcast_status one_sampling(void *user, segcast_stats *stats)
{
    const scene_frame *f = user;
    const scene *sc = f->sc;
    return segcast_sample_benchmark(f->ctx, sc->volume, sc->camera, f->set, sc->width,
                                    sc->height, f->rgba, (size_t)4 * sc->width * sc->height,
                                    stats);
}

/* Runs one configuration; 0 done, 1 skipped (unsupported here), -1 failed. */
static int bench_one(segcast_context *ctx, const scene *sc, const bench_config *c, int repeat,
                     float *rgba, const reference *ref, bench_result *r)
{
    memset(r, 0, sizeof *r);
    r->stats.size = sizeof r->stats;
    r->sc = sc;
    r->config = *c;
    r->reference = -1;
    segcast_status st;
    if (c->method == BENCH_SAMPLE) {
        scene_frame f = {ctx, sc, &c->settings, rgba};
        st = timing_run(one_sampling, &f, repeat, &r->times, &r->stats);
    } else {
        st = timing_render(ctx, sc, &c->settings, repeat, rgba, &r->times, &r->stats);
    }
    const char *engine = c->settings.backend == SEGCAST_BACKEND_OPENCL
        ? "opencl" : segcast_isa_name(c->settings.isa);
    if (st == SEGCAST_ERROR_UNSUPPORTED) {
        fprintf(stderr, "segcast-bench: %s %s on %s: skipped: %s\n", sc->def->name,
                bench_method_names[c->method], engine, segcast_last_error(ctx));
        return 1;
    }
    if (st != SEGCAST_OK) {
        cli_error(sc->def->name, "%s on %s: %s", bench_method_names[c->method], engine,
                  segcast_last_error(ctx));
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
    if (c->settings.backend != SEGCAST_BACKEND_CPU) return 0;
    *cpu_image = malloc(floats * sizeof(float));
    if (!*cpu_image) {
        cli_error(sc->def->name, "out of memory for the CPU image");
        return -1;
    }
    memcpy(*cpu_image, rgba, floats * sizeof(float));
    return 0;
}

static int save_png(const char *dir, const char *scene_name, const char *what,
                    const float *rgba, uint32_t w, uint32_t h)
{
    char path[4096], err[512];
    snprintf(path, sizeof path, "%s/%s-%s.png", dir, scene_name, what);
    if (reference_make_dirs(dir) != 0 || cli_write_png(path, rgba, w, h, err, sizeof err) != 0) {
        cli_error(path, "cannot write the image");
        return -1;
    }
    return 0;
}

/* --- The run ---------------------------------------------------------------- */

typedef struct bench_run {
    const bench_options *o;
    segcast_context *ctx;
    bench_result *results;
    int count, table_started;
    reference *refs;         /* one per scene */
    float *rgba;             /* the current scene's image */
    /* --against-cpu: the CPU image of each method, of the current scene. */
    float *cpu_images[BENCH_MAX_CHOICES];
} bench_run;

/* Every configuration of one scene; 0, or -1 after printing why. */
static int run_scene(bench_run *run, const scene *sc, int s)
{
    const bench_options *o = run->o;
    const reference *ref = o->use_reference ? &run->refs[s] : NULL;
    for (int b = 0; b < o->backend_count; b++) {
        /* The ISA choice is the CPU's; OpenCL runs each method once. */
        int cpu = o->backends[b] == SEGCAST_BACKEND_CPU;
        for (int a = 0; a < (cpu ? o->isa_count : 1); a++) {
            for (int m = 0; m < o->method_count; m++) {
                /* The sampling benchmark runs on the CPU and does not
                 * terminate: one row. */
                if (o->methods[m] == BENCH_SAMPLE && !cpu) continue;
                int tol = o->methods[m] == BENCH_TOLERANCE;
                int stops = o->methods[m] == BENCH_SAMPLE ? 1
                          : tol ? o->tolerance_count : o->early_stop_count;
                for (int e = 0; e < stops; e++) {
                    bench_config c;
                    config_init(o, o->methods[m], o->backends[b], o->isas[a],
                                tol ? o->tolerances[e] : o->early_stops[e], &c);
                    bench_result *r = &run->results[run->count];
                    int got = bench_one(run->ctx, sc, &c, o->repeat, run->rgba, ref, r);
                    if (got < 0) return -1;
                    if (got > 0) continue;
                    if (o->against_cpu && c.method != BENCH_SAMPLE &&
                        against_cpu(sc, &c, run->rgba, &run->cpu_images[m], r) != 0)
                        return -1;
                    r->reference = ref ? s : -1;
                    run->count++;
                    if (!run->table_started) bench_table_header();
                    run->table_started = 1;
                    bench_table_row(r);
                    if (o->images_dir && c.method != BENCH_SAMPLE) {
                        char what[160];
                        snprintf(what, sizeof what, "%s-%s%s", bench_method_names[c.method],
                                 r->stats.backend == SEGCAST_BACKEND_OPENCL
                                     ? "opencl" : segcast_isa_name(r->stats.isa),
                                 c.settings.early_stop >= 1.0 && o->early_stop_count > 1
                                     ? "-exact" : "");
                        if (save_png(o->images_dir, sc->def->name, what, run->rgba, sc->width,
                                     sc->height) != 0)
                            return -1;
                    }
                }
            }
        }
    }
    return 0;
}

/* Opens scene s, gets its reference, runs it, closes it (the results keep
 * its name, size and load time and the reference's file). */
static int open_and_run(bench_run *run, const scene_def *def, scene *sc, int s)
{
    const bench_options *o = run->o;
    char err[1024];
    if (scene_open(run->ctx, def, o->width, o->height, sc, err, sizeof err) != 0) {
        cli_error_msg(err);
        return -1;
    }
    for (int m = 0; m < BENCH_MAX_CHOICES; m++) {
        free(run->cpu_images[m]);
        run->cpu_images[m] = NULL;
    }
    free(run->rgba);
    run->rgba = malloc((size_t)4 * sc->width * sc->height * sizeof(float));
    if (!run->rgba) {
        cli_error(def->name, "out of memory for the image");
        return -1;
    }
    reference *ref = &run->refs[s];
    if (o->use_reference) {
        if (reference_get(run->ctx, sc, o->base.threads, o->cache_dir, ref, err,
                          sizeof err) != 0) {
            cli_error_msg(err);
            return -1;
        }
        if (ref->cache_unwritable) {
            cli_error(ref->path, "cannot write the cache, continuing without it");
            ref->path[0] = '\0';
        }
        fprintf(stderr, "segcast-bench: %s: loaded in %.0f ms; reference TRC step 1/16 "
                "%s (%.0f ms)\n", def->name, sc->load_ms,
                ref->from_cache ? "from the cache" : "computed", ref->render_ms);
        if (o->images_dir &&
            save_png(o->images_dir, def->name, "reference", ref->rgba, sc->width,
                     sc->height) != 0)
            return -1;
    }
    int rc = run_scene(run, sc, s);
    scene_close(sc);
    reference_free(ref);
    return rc;
}

/* The scenes to run, into defs; their count. */
static int chosen_scenes(const bench_options *o, const scene_def **defs)
{
    int n = 0;
    if (o->all) {
        for (size_t i = 0; i < scene_count() && n < BENCH_MAX_SCENES; i++) {
            if (scene_available(scene_at(i))) defs[n++] = scene_at(i);
            else fprintf(stderr, "segcast-bench: %s: skipped: %s is not installed\n",
                         scene_at(i)->name, scene_at(i)->volume_path);
        }
    } else if (o->scene_count == 0) {
        defs[n++] = scene_find("default");
    } else {
        for (int s = 0; s < o->scene_count; s++) defs[n++] = scene_find(o->scene_names[s]);
    }
    return n;
}

int main(int argc, char **argv)
{
    cli_program = "segcast-bench";
    bench_options o;
    int rc = bench_parse(argc, argv, &o);
    if (rc == 1) return 0;
    if (rc != 0) return rc;

    const scene_def *defs[BENCH_MAX_SCENES];
    int ndefs = chosen_scenes(&o, defs);
    bench_run run;
    memset(&run, 0, sizeof run);
    run.o = &o;
    int choices = o.early_stop_count > o.tolerance_count ? o.early_stop_count
                                                         : o.tolerance_count;
    int max_results = ndefs * o.method_count * o.backend_count * o.isa_count * choices;
    run.results = calloc((size_t)max_results + 1, sizeof *run.results);
    run.refs = calloc((size_t)ndefs + 1, sizeof *run.refs);
    scene *scenes = calloc((size_t)ndefs + 1, sizeof *scenes);
    int failed = 0;
    if (!run.results || !run.refs || !scenes || segcast_context_create(&run.ctx) != SEGCAST_OK) {
        cli_error_msg("out of memory");
        failed = 1;
    }
    for (int s = 0; s < ndefs && !failed; s++)
        failed = open_and_run(&run, defs[s], &scenes[s], s) != 0;
    if (!failed && run.count == 0) fprintf(stderr, "segcast-bench: nothing could be run here\n");
    if (!failed && o.json_path &&
        bench_write_json(o.json_path, run.results, run.count, run.refs, o.against_cpu) != 0)
        failed = 1;

    for (int s = 0; scenes && run.refs && s < ndefs; s++) {
        scene_close(&scenes[s]);
        reference_free(&run.refs[s]);
    }
    for (int m = 0; m < BENCH_MAX_CHOICES; m++) free(run.cpu_images[m]);
    free(run.rgba);
    free(run.results);
    free(run.refs);
    free(scenes);
    segcast_context_destroy(run.ctx);
    return failed ? 1 : 0;
}
