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
                        segcast_isa isa, double early_stop, int shade, bench_config *c)
{
    c->method = method;
    c->settings = o->base;
    c->settings.shade = shade;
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

static segcast_status one_render(void *user, segcast_stats *stats)
{
    const scene_frame *f = user;
    const scene *sc = f->sc;
    return segcast_render(f->ctx, sc->volume, sc->tf, sc->camera, f->set, sc->width,
                          sc->height, f->rgba, (size_t)4 * sc->width * sc->height, stats);
}

/* One configuration of a scene while its frames run: its settings, image
 * and the times of its timed frames. */
typedef struct bench_slot {
    bench_config c;
    scene_frame f;
    float *rgba;
    double render_ms[TIMING_MAX_REPEAT], call_ms[TIMING_MAX_REPEAT],
        setup_ms[TIMING_MAX_REPEAT];
    segcast_stats stats;
} bench_slot;

/* One frame of slot s into its arrays at index at; 0, 1 when the
 * configuration is not supported here (printed), -1 after printing why it
 * failed. */
static int slot_frame(const scene *sc, bench_slot *s, int at)
{
    s->stats.size = sizeof s->stats;
    segcast_status st = timing_frame(s->c.method == BENCH_SAMPLE ? one_sampling : one_render,
                                     &s->f, &s->stats, &s->render_ms[at], &s->call_ms[at],
                                     &s->setup_ms[at]);
    if (st == SEGCAST_OK) return 0;
    const char *engine = s->c.settings.backend == SEGCAST_BACKEND_OPENCL
        ? "opencl" : segcast_isa_name(s->c.settings.isa);
    if (st == SEGCAST_ERROR_UNSUPPORTED) {
        fprintf(stderr, "segcast-bench: %s %s on %s: skipped: %s\n", sc->def->name,
                bench_method_names[s->c.method], engine, segcast_last_error(s->f.ctx));
        return 1;
    }
    cli_error(sc->def->name, "%s on %s: %s", bench_method_names[s->c.method], engine,
              segcast_last_error(s->f.ctx));
    return -1;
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
    /* --against-cpu: the CPU image of each method, of the current scene. */
    float *cpu_images[BENCH_MAX_CHOICES];
} bench_run;

/* The configurations of one scene asked for, in the table's order, into
 * slots (at most max); their count. */
static int scene_configs(const bench_options *o, bench_slot *slots, int max)
{
    int n = 0;
    for (int b = 0; b < o->backend_count; b++) {
        /* The ISA choice is the CPU's; OpenCL runs each method once. */
        int cpu = o->backends[b] == SEGCAST_BACKEND_CPU;
        for (int a = 0; a < (cpu ? o->isa_count : 1); a++)
            for (int m = 0; m < o->method_count; m++) {
                /* The sampling benchmark runs on the CPU and does not
                 * terminate: one row. */
                if (o->methods[m] == BENCH_SAMPLE && !cpu) continue;
                int tol = o->methods[m] == BENCH_TOLERANCE;
                int stops = o->methods[m] == BENCH_SAMPLE ? 1
                          : tol ? o->tolerance_count : o->early_stop_count;
                /* The sampling benchmark and the tolerance mode do not
                 * shade: their unshaded configuration only. */
                int shades = o->methods[m] == BENCH_SAMPLE || tol ? 1 : o->shade_count;
                for (int e = 0; e < stops; e++)
                    for (int h = 0; h < shades && n < max; h++)
                        config_init(o, o->methods[m], o->backends[b], o->isas[a],
                                    tol ? o->tolerances[e] : o->early_stops[e],
                                    shades == 1 && o->shade_count > 1 ? 0 : o->shades[h],
                                    &slots[n++].c);
            }
    }
    return n;
}

/* Every configuration of one scene; 0, or -1 after printing why.  The
 * timed frames run in rounds, one frame of each configuration per round
 * (after one warm-up frame each), so that a load that changes while the
 * scene runs (the machine is shared) falls on every row alike and the
 * ratios of rows stay meaningful. */
static int run_scene(bench_run *run, const scene *sc, int s)
{
    const bench_options *o = run->o;
    const reference *ref = o->use_reference ? &run->refs[s] : NULL;
    const int choices = o->early_stop_count > o->tolerance_count ? o->early_stop_count
                                                                 : o->tolerance_count;
    const int max = o->backend_count * o->isa_count * o->method_count * choices * o->shade_count;
    bench_slot *slots = calloc((size_t)max + 1, sizeof *slots);
    if (!slots) {
        cli_error(sc->def->name, "out of memory for the configurations");
        return -1;
    }
    int n = scene_configs(o, slots, max), rc = 0;
    int repeat = o->repeat < 1 ? 1 : o->repeat > TIMING_MAX_REPEAT ? TIMING_MAX_REPEAT
                                                                    : o->repeat;
    const size_t floats = (size_t)4 * sc->width * sc->height;
    /* The warm-ups; the configurations not supported here drop out. */
    int live = 0;
    for (int i = 0; i < n && rc == 0; i++) {
        bench_slot *sl = &slots[live];
        if (i != live) sl->c = slots[i].c;
        sl->rgba = malloc(floats * sizeof(float));
        if (!sl->rgba) {
            cli_error(sc->def->name, "out of memory for the images");
            rc = -1;
            break;
        }
        scene_frame f = {run->ctx, sc, &sl->c.settings, sl->rgba};
        sl->f = f;
        int got = slot_frame(sc, sl, 0);
        if (got < 0) rc = -1;
        if (got == 0) live++;
        else {
            free(sl->rgba);
            sl->rgba = NULL;
        }
    }
    for (int r = 0; r < repeat && rc == 0; r++)
        for (int i = 0; i < live && rc == 0; i++)
            if (slot_frame(sc, &slots[i], r) != 0) rc = -1;
    for (int i = 0; i < live && rc == 0; i++) {
        bench_slot *sl = &slots[i];
        const bench_config *c = &sl->c;
        bench_result *r = &run->results[run->count];
        memset(r, 0, sizeof *r);
        r->sc = sc;
        r->config = *c;
        r->stats = sl->stats;
        memcpy(r->round_ms, sl->render_ms, sizeof r->round_ms); /* before they get sorted */
        timing_summarise(sl->render_ms, sl->call_ms, sl->setup_ms, repeat, &r->times);
        r->reference = -1;
        /* The microbenchmark's image is sums of samples, not colours. */
        const int unshaded = !c->settings.shade;
        if (ref && ref->rgba && c->method != BENCH_SAMPLE && unshaded) {
            segcast_image_compare(sl->rgba, ref->rgba, sc->width, sc->height, &r->rmse,
                                  &r->psnr, &r->max_error);
            r->have_error = 1;
        }
        int m = 0;
        while (m < o->method_count - 1 && o->methods[m] != c->method) m++;
        if (o->against_cpu && c->method != BENCH_SAMPLE &&
            against_cpu(sc, c, sl->rgba, &run->cpu_images[m], r) != 0) {
            rc = -1;
            break;
        }
        r->reference = ref && unshaded ? s : -1;
        run->count++;
        if (!run->table_started) bench_table_header();
        run->table_started = 1;
        bench_table_row(r);
        if (o->images_dir && c->method != BENCH_SAMPLE) {
            char what[160];
            snprintf(what, sizeof what, "%s-%s%s%s", bench_method_names[c->method],
                     r->stats.backend == SEGCAST_BACKEND_OPENCL
                         ? "opencl" : segcast_isa_name(r->stats.isa),
                     c->settings.early_stop >= 1.0 && o->early_stop_count > 1 ? "-exact" : "",
                     c->settings.shade && o->shade_count > 1 ? "-shaded" : "");
            if (save_png(o->images_dir, sc->def->name, what, sl->rgba, sc->width,
                         sc->height) != 0)
                rc = -1;
        }
    }
    for (int i = 0; i < n; i++) free(slots[i].rgba);
    free(slots);
    return rc;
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
    int max_results =
        ndefs * o.method_count * o.backend_count * o.isa_count * choices * o.shade_count;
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
    free(run.results);
    free(run.refs);
    free(scenes);
    segcast_context_destroy(run.ctx);
    return failed ? 1 : 0;
}
