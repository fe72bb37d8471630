/*
 * demo.c -- `segcast demo`: the default standard scene (tools/scenes,
 * docs/scenes.md) with TRC and SRC side by side in one PNG, both frame
 * times under the timing protocol, and the errors of both against the
 * scene's reference (TRC at step 1/16, cached).  The benchmark proper is
 * segcast-bench (tools/bench), which is not installed.
 */
#include "cli.h"
#include "reference.h"
#include "timing.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void demo_usage(void)
{
    printf(
"usage: segcast demo [-o FILE.png] [options]\n"
"Renders the default scene (ch2-anterior, or shepp-logan-256 without the ch2\n"
"data) with TRC and SRC (S=3, M=3) at step 0.5, writes both side by side\n"
"(TRC left, SRC right) as one PNG, and prints both frame times (median and\n"
"min-max of --repeat renders after a warm-up) and the error of SRC against\n"
"TRC, and both against the scene's reference, TRC at step 1/16 (computed\n"
"once, about 8 TRC frames of work, then read from --cache-dir).\n"
"  -o FILE             the image (default demo.png)\n"
"  --scene NAME        another standard scene (below)\n"
"  --size WxH          override the image size of each half\n"
"  --threads N         render threads (default 0: all cores)\n"
"  --repeat N          timed renders after the warm-up (default 5)\n"
"  --no-reference      no comparison against the reference\n"
"  --cache-dir DIR     reference cache (default " REFERENCE_DEFAULT_CACHE_DIR " when\n"
"                      ./build exists, else none)\n"
"  --no-cache          recompute the reference, store nothing\n"
"\nscenes (docs/scenes.md):\n");
    for (size_t i = 0; i < scene_count(); i++) {
        const scene_def *d = scene_at(i);
        printf("  %-20s %s%s\n", d->name, d->description,
               scene_available(d) ? "" : " (data not installed)");
    }
}

static void print_error(const char *what, const float *a, const float *b, uint32_t w,
                        uint32_t h)
{
    double rmse, psnr, max_error;
    segcast_image_compare(a, b, w, h, &rmse, &psnr, &max_error);
    if (isinf(psnr)) printf("%-28s identical\n", what);
    else printf("%-28s RMSE %.5f  PSNR %.2f dB  max error %.4f\n", what, rmse, psnr, max_error);
}

/* "WxH", each side 1..SEGCAST_MAX_IMAGE_DIM. */
static int parse_size(const char *text, uint32_t *w, uint32_t *h)
{
    char part[32];
    const char *x = strchr(text, 'x');
    unsigned long long a, b;
    if (!x || (size_t)(x - text) >= sizeof part)
        return cli_usage("demo", "--size %s: WxH, each in 1..%u", text, SEGCAST_MAX_IMAGE_DIM);
    memcpy(part, text, (size_t)(x - text));
    part[x - text] = '\0';
    if (cli_uint("demo", "--size", part, 1, SEGCAST_MAX_IMAGE_DIM, &a) ||
        cli_uint("demo", "--size", x + 1, 1, SEGCAST_MAX_IMAGE_DIM, &b))
        return CLI_EXIT_USAGE;
    *w = (uint32_t)a;
    *h = (uint32_t)b;
    return 0;
}

typedef struct demo_opts {
    const char *out_path, *scene_name, *cache_dir;
    uint32_t width, height;
    unsigned long long threads, repeat;
    int with_reference;
} demo_opts;

/* 0 to go on, 1 after --help, CLI_EXIT_USAGE on a usage error. */
static int parse_options(int argc, char **argv, demo_opts *o)
{
    o->out_path = "demo.png";
    o->scene_name = "default";
    o->cache_dir = reference_default_cache_dir();
    o->width = o->height = 0;
    o->threads = 0;
    o->repeat = 5;
    o->with_reference = 1;
    cli_args a;
    cli_args_init(&a, "demo", argc, argv);
    const char *opt, *operand, *v;
    while (cli_args_next(&a, &opt, &operand)) {
        if (operand) return cli_usage("demo", "\"%s\": no operands", operand);
        if (strcmp(opt, "--help") == 0 || strcmp(opt, "-h") == 0) {
            if (cli_args_no_value(&a, opt)) return CLI_EXIT_USAGE;
            demo_usage();
            return 1;
        } else if (strcmp(opt, "--no-reference") == 0) {
            if (cli_args_no_value(&a, opt)) return CLI_EXIT_USAGE;
            o->with_reference = 0;
        } else if (strcmp(opt, "--no-cache") == 0) {
            if (cli_args_no_value(&a, opt)) return CLI_EXIT_USAGE;
            o->cache_dir = NULL;
        } else if (strcmp(opt, "-o") == 0) {
            if (cli_args_value(&a, opt, &o->out_path)) return CLI_EXIT_USAGE;
        } else if (strcmp(opt, "--scene") == 0) {
            if (cli_args_value(&a, opt, &o->scene_name)) return CLI_EXIT_USAGE;
            if (!scene_find(o->scene_name))
                return cli_usage("demo", "--scene %s: unknown scene", o->scene_name);
        } else if (strcmp(opt, "--size") == 0) {
            if (cli_args_value(&a, opt, &v) || parse_size(v, &o->width, &o->height))
                return CLI_EXIT_USAGE;
        } else if (strcmp(opt, "--threads") == 0) {
            if (cli_args_value(&a, opt, &v) ||
                cli_uint("demo", opt, v, 0, SEGCAST_MAX_THREADS, &o->threads))
                return CLI_EXIT_USAGE;
        } else if (strcmp(opt, "--repeat") == 0) {
            if (cli_args_value(&a, opt, &v) ||
                cli_uint("demo", opt, v, 1, TIMING_MAX_REPEAT, &o->repeat))
                return CLI_EXIT_USAGE;
        } else if (strcmp(opt, "--cache-dir") == 0) {
            if (cli_args_value(&a, opt, &o->cache_dir)) return CLI_EXIT_USAGE;
        } else {
            return cli_usage("demo", "%s: unknown option", opt);
        }
    }
    if (o->width && (uint64_t)o->width * 2 > SEGCAST_MAX_IMAGE_DIM)
        return cli_usage("demo", "--size: twice the width must be at most %u",
                         SEGCAST_MAX_IMAGE_DIM);
    return 0;
}

typedef struct demo_run {
    segcast_stats stats;
    frame_times times;
} demo_run;

static int render_method(segcast_context *ctx, const scene *sc, const demo_opts *o,
                         segcast_method method, float *rgba, demo_run *r)
{
    segcast_settings set;
    scene_settings_default(&set);
    set.method = method;
    set.step = SCENE_STEP_STANDARD;
    set.similarity = 3.0;
    set.max_length = 3;
    set.threads = (uint32_t)o->threads;
    memset(r, 0, sizeof *r);
    r->stats.size = sizeof r->stats;
    if (timing_render(ctx, sc, &set, (int)o->repeat, rgba, &r->times, &r->stats) != SEGCAST_OK) {
        cli_error("demo", "%s: %s", sc->def->name, segcast_last_error(ctx));
        return -1;
    }
    return 0;
}

static void print_results(const scene *sc, const demo_opts *o, const demo_run *trc,
                          const demo_run *src, const float *trc_rgba, const float *src_rgba,
                          const reference *ref)
{
    uint32_t w = sc->width, h = sc->height;
    printf("scene %s: %s, %ux%u, step %g, %u threads, cpu %s\n", sc->def->name,
           sc->def->description, w, h, SCENE_STEP_STANDARD, trc->stats.threads,
           segcast_isa_name(trc->stats.isa));
    printf("%-28s %8.2f ms  (min %.2f, max %.2f; median of %llu after a warm-up), "
           "%llu samples\n", "TRC", trc->times.median_ms, trc->times.min_ms,
           trc->times.max_ms, o->repeat, (unsigned long long)trc->stats.samples);
    printf("%-28s %8.2f ms  (min %.2f, max %.2f), %llu samples, %llu composites, "
           "speed-up %.2fx\n", "SRC S=3 M=3", src->times.median_ms, src->times.min_ms,
           src->times.max_ms, (unsigned long long)src->stats.samples,
           (unsigned long long)src->stats.composites,
           src->times.median_ms > 0 ? trc->times.median_ms / src->times.median_ms : 0.0);
    print_error("SRC against TRC:", src_rgba, trc_rgba, w, h);
    if (ref->rgba) {
        printf("reference TRC step 1/16 %s (%.0f ms)\n",
               ref->from_cache ? "from the cache" : "computed", ref->render_ms);
        print_error("TRC against the reference:", trc_rgba, ref->rgba, w, h);
        print_error("SRC against the reference:", src_rgba, ref->rgba, w, h);
    }
    printf("wrote %s (%ux%u: TRC left, SRC right)\n", o->out_path, 2 * w, h);
}

int cmd_demo(int argc, char **argv)
{
    demo_opts o;
    int rc = parse_options(argc, argv, &o);
    if (rc) return rc == 1 ? 0 : rc;

    segcast_context *ctx = NULL;
    scene sc;
    memset(&sc, 0, sizeof sc);
    char err[1024];
    if (segcast_context_create(&ctx) != SEGCAST_OK) {
        cli_error("demo", "out of memory");
        return 1;
    }
    if (scene_open(ctx, scene_find(o.scene_name), o.width, o.height, &sc, err,
                   sizeof err) != 0) {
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

    demo_run r_trc, r_src;
    reference ref;
    memset(&ref, 0, sizeof ref);
    failed = failed || render_method(ctx, &sc, &o, SEGCAST_TRC, trc, &r_trc) != 0 ||
             render_method(ctx, &sc, &o, SEGCAST_SRC, src, &r_src) != 0;
    /* TRC at step 1/16 on the scalar oracle is 8 scalar TRC frames of work
     * (ch2: about 16 s on 2 cores), once: then it comes from the cache. */
    if (!failed && o.with_reference) {
        failed = reference_get(ctx, &sc, (uint32_t)o.threads, o.cache_dir, &ref, err,
                               sizeof err) != 0;
        if (failed) cli_error("demo", "%s", err);
        else if (ref.cache_unwritable)
            cli_error("demo", "%s: cannot write the cache, continuing without it", ref.path);
    }
    if (!failed) {
        for (uint32_t y = 0; y < h; y++) {
            memcpy(both + (size_t)4 * (2 * (size_t)w * y), trc + (size_t)4 * w * y,
                   (size_t)4 * w * sizeof(float));
            memcpy(both + (size_t)4 * (2 * (size_t)w * y + w), src + (size_t)4 * w * y,
                   (size_t)4 * w * sizeof(float));
        }
        if (cli_write_png(o.out_path, both, 2 * w, h, err, sizeof err) != 0) {
            cli_error("demo", "%s", err);
            failed = 1;
        }
    }
    if (!failed) print_results(&sc, &o, &r_trc, &r_src, trc, src, &ref);
    reference_free(&ref);
    free(trc);
    free(src);
    free(both);
    scene_close(&sc);
    segcast_context_destroy(ctx);
    return failed ? 1 : 0;
}
