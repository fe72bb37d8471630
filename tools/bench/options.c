/*
 * options.c -- segcast-bench's command line: one row of `options` per
 * option (name, value, help, what to do), so that an option is one line
 * here plus, where it sets a render setting, one small function.  The
 * names, values and defaults are those `segcast bench` had.
 */
#include "bench.h"
#include "cli.h"

#include <errno.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *const bench_method_names[BENCH_METHOD_COUNT] = {"trc", "src", "src-fixed",
                                                            "sample", "tolerance"};

/* --- Values ------------------------------------------------------------------ */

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

/* Splits a comma list into up to `max` items of `out` (pointing into buf). */
static int split_list(const char *text, char *buf, size_t bufsize, const char **out, int max)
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

/* --- The options' rows ------------------------------------------------------- */

typedef struct bench_option bench_option;
struct bench_option {
    const char *name;
    const char *value;   /* the value's name in --help; NULL: a flag */
    int (*set)(bench_options *o, const bench_option *opt, const char *value);
    const char *must_be; /* what a bad value is told it must be */
    const char *help;    /* lines after the first start with 22 spaces */
    /* For the setters of a segcast_settings field (o->base, which every
     * configuration starts from): its offset, and the range of a number. */
    size_t field;
    double lo, hi;
};

/* --- What each option does: 0, or -1 for a value it does not take ---------- */

static int set_scene(bench_options *o, const bench_option *opt, const char *v)
{
    (void)opt;
    int n = split_list(v, o->scene_buf, sizeof o->scene_buf, o->scene_names, BENCH_MAX_SCENES);
    if (n < 0) return -1;
    o->scene_count = n;
    return 0;
}

static int set_all(bench_options *o, const bench_option *opt, const char *v)
{
    (void)opt, (void)v;
    o->all = 1;
    return 0;
}

static int set_method(bench_options *o, const bench_option *opt, const char *v)
{
    (void)opt;
    const char *items[BENCH_MAX_CHOICES];
    int n = split_list(v, o->list_buf, sizeof o->list_buf, items, BENCH_MAX_CHOICES);
    if (n < 0) return -1;
    o->method_count = 0;
    for (int i = 0; i < n; i++) {
        int found = -1;
        for (int m = 0; m < BENCH_METHOD_COUNT; m++)
            if (strcmp(items[i], bench_method_names[m]) == 0) found = m;
        if (found < 0) return -1;
        o->methods[o->method_count++] = (bench_method)found;
    }
    return 0;
}

static int set_backend(bench_options *o, const bench_option *opt, const char *v)
{
    (void)opt;
    const char *items[BENCH_MAX_CHOICES];
    int n = split_list(v, o->list_buf, sizeof o->list_buf, items, BENCH_MAX_CHOICES);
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

static int set_isa(bench_options *o, const bench_option *opt, const char *v)
{
    (void)opt;
    const char *items[BENCH_MAX_CHOICES];
    int n = split_list(v, o->list_buf, sizeof o->list_buf, items, BENCH_MAX_CHOICES);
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

static int set_early_stop(bench_options *o, const bench_option *opt, const char *v)
{
    (void)opt;
    const char *items[BENCH_MAX_CHOICES];
    int n = split_list(v, o->list_buf, sizeof o->list_buf, items, BENCH_MAX_CHOICES);
    if (n < 0) return -1;
    o->early_stop_count = 0;
    for (int i = 0; i < n; i++) {
        double e = SEGCAST_DEFAULT_EARLY_STOP;
        if (strcmp(items[i], "default") != 0 &&
            (parse_double(items[i], &e) != 0 || !(e > 0.0) || !(e <= 1.0)))
            return -1;
        o->early_stops[o->early_stop_count++] = e;
    }
    return 0;
}

/* --tolerance: numbers > 0 or 8bit (SEGCAST_TOLERANCE_8BIT). */
static int set_tolerance(bench_options *o, const bench_option *opt, const char *v)
{
    (void)opt;
    const char *items[BENCH_MAX_CHOICES];
    int n = split_list(v, o->list_buf, sizeof o->list_buf, items, BENCH_MAX_CHOICES);
    if (n < 0) return -1;
    o->tolerance_count = 0;
    for (int i = 0; i < n; i++) {
        double e = SEGCAST_TOLERANCE_8BIT;
        if (strcmp(items[i], "8bit") != 0 && (parse_double(items[i], &e) != 0 || !(e > 0.0)))
            return -1;
        o->tolerances[o->tolerance_count++] = e;
    }
    return 0;
}

/* --shading: off and on, a configuration each (their frames alternate, so
 * the shading cost is a ratio of rows measured in the same rounds). */
static int set_shading(bench_options *o, const bench_option *opt, const char *v)
{
    (void)opt;
    const char *items[BENCH_MAX_CHOICES];
    int n = split_list(v, o->list_buf, sizeof o->list_buf, items, BENCH_MAX_CHOICES);
    if (n < 0) return -1;
    o->shade_count = 0;
    for (int i = 0; i < n; i++) {
        if (strcmp(items[i], "off") != 0 && strcmp(items[i], "on") != 0) return -1;
        o->shades[o->shade_count++] = strcmp(items[i], "on") == 0;
    }
    return 0;
}

static int set_repeat(bench_options *o, const bench_option *opt, const char *v)
{
    (void)opt;
    uint32_t r;
    if (parse_u32(v, 1, TIMING_MAX_REPEAT, &r) != 0) return -1;
    o->repeat = (int)r;
    return 0;
}

/* "WxH", each side 1..SEGCAST_MAX_IMAGE_DIM. */
static int set_size(bench_options *o, const bench_option *opt, const char *v)
{
    (void)opt;
    char buf[64];
    const char *x = strchr(v, 'x');
    if (!x || (size_t)(x - v) >= sizeof buf) return -1;
    memcpy(buf, v, (size_t)(x - v));
    buf[x - v] = '\0';
    return parse_u32(buf, 1, SEGCAST_MAX_IMAGE_DIM, &o->width) != 0 ||
           parse_u32(x + 1, 1, SEGCAST_MAX_IMAGE_DIM, &o->height) != 0 ? -1 : 0;
}

static int set_json(bench_options *o, const bench_option *opt, const char *v)
{
    (void)opt;
    o->json_path = v;
    return 0;
}
static int set_images(bench_options *o, const bench_option *opt, const char *v)
{
    (void)opt;
    o->images_dir = v;
    return 0;
}
static int set_cache_dir(bench_options *o, const bench_option *opt, const char *v)
{
    (void)opt;
    o->cache_dir = v;
    return 0;
}
static int set_no_cache(bench_options *o, const bench_option *opt, const char *v)
{
    (void)opt, (void)v;
    o->cache_dir = NULL;
    return 0;
}

static int set_no_reference(bench_options *o, const bench_option *opt, const char *v)
{
    (void)opt, (void)v;
    o->use_reference = 0;
    return 0;
}

static int set_against_cpu(bench_options *o, const bench_option *opt, const char *v)
{
    (void)opt, (void)v;
    o->against_cpu = 1;
    return 0;
}

/* --- The table ------------------------------------------------------------------ */

#define FIELD(name) offsetof(segcast_settings, name)
#define SETTING(o, opt, type) ((type *)(void *)((char *)&(o)->base + (opt)->field))

/* A double setting in [lo, hi]. */
static int set_double(bench_options *o, const bench_option *opt, const char *v)
{
    double x;
    if (parse_double(v, &x) != 0 || x < opt->lo || x > opt->hi) return -1;
    *SETTING(o, opt, double) = x;
    return 0;
}

/* A uint32_t setting in [lo, hi]. */
static int set_u32(bench_options *o, const bench_option *opt, const char *v)
{
    return parse_u32(v, (uint32_t)opt->lo, (uint32_t)opt->hi, SETTING(o, opt, uint32_t));
}

/* --blend: the blend mode of segcast render's --blend. */
static const char *const blend_names[] = {"composite", "mip", "minip", "average"};

static int set_blend(bench_options *o, const bench_option *opt, const char *v)
{
    (void)opt;
    for (int i = 0; i < 4; i++)
        if (strcmp(v, blend_names[i]) == 0) {
            o->base.blend = (segcast_blend)i;
            return 0;
        }
    return -1;
}

const char *bench_blend_name(segcast_blend blend)
{
    return (unsigned)blend < 4 ? blend_names[blend] : "unknown";
}

/* A flag setting an int setting to lo. */
static int set_int(bench_options *o, const bench_option *opt, const char *v)
{
    (void)v;
    *SETTING(o, opt, int) = (int)opt->lo;
    return 0;
}


static const bench_option options[] = {
    {"--scene", "LIST", set_scene, "a comma list of scene names",
     "scenes (default: default); --list shows them", 0, 0, 0},
    {"--all", NULL, set_all, NULL, "every scene whose data is installed", 0, 0, 0},
    {"--method", "LIST", set_method, "a comma list of trc, src, src-fixed, sample, tolerance",
     "trc,src,src-fixed,sample,tolerance (default trc,src); sample\n"
     "is the sampling microbenchmark (TRC's samples, no composition);\n"
     "tolerance the tolerance mode at each --tolerance", 0, 0, 0},
    {"--tolerance", "LIST", set_tolerance, "a comma list of numbers > 0 or 8bit",
     "tolerances of the method tolerance, each a number > 0 or\n"
     "8bit (1/510; the default)", 0, 0, 0},
    {"-S", "X", set_double, "a number >= 0", "SRC similarity (default 3)",
     FIELD(similarity), 0.0, HUGE_VAL},
    {"-M", "N", set_u32, "an integer >= 1", "SRC maximum length (default 3)",
     FIELD(max_length), 1, UINT32_MAX},
    {"-n", "N", set_u32, "an integer >= 1", "fixed SRC length (default 3)",
     FIELD(fixed_length), 1, UINT32_MAX},
    {"--step", "X", set_double, "a number >= 1/1024", "sample distance in voxels (default 0.5)",
     FIELD(step), SEGCAST_MIN_STEP, HUGE_VAL},
    {"--early-stop", "LIST", set_early_stop, "a comma list of numbers in (0, 1] or default",
     "early_stop values, each a number in (0, 1] or default\n"
     "(1 - 2^-9); 1 is exact (default: default)", 0, 0, 0},
    {"--backend", "LIST", set_backend, "cpu, opencl or both", "cpu,opencl (default cpu)",
     0, 0, 0},
    {"--isa", "LIST", set_isa, "a comma list of auto, scalar, sse2, avx2, avx512, all",
     "auto,scalar,sse2,avx2,avx512 or all (supported ones);\ndefault auto", 0, 0, 0},
    {"--threads", "N", set_u32, "an integer in 0..256", "render threads (default 0: all cores)",
     FIELD(threads), 0, SEGCAST_MAX_THREADS},
    {"--repeat", "N", set_repeat, "an integer in 1..64",
     "timed renders after the warm-up (default 5)", 0, 0, 0},
    {"--size", "WxH", set_size, "WxH, each in 1..65536",
     "override the scene's image size (same view)", 0, 0, 0},
    {"--no-skip", NULL, set_int, NULL, "disable empty-space skipping",
     FIELD(empty_space_skipping), 0, 0},
    /* Shading, blend and composition order: segcast render's names and ranges. */
    {"--shade", NULL, set_int, NULL, "Blinn-Phong gradient shading (no error columns:\n"
     "the reference is unshaded)", FIELD(shade), 1, 0},
    {"--shading", "LIST", set_shading, "a comma list of off and on",
     "off,on: each configuration unshaded and shaded, their\n"
     "frames in the same rounds (default: --shade's)", 0, 0, 0},
    {"--ambient", "K", set_double, "a number in 0..1e6", "ambient coefficient (default 0.1)",
     FIELD(ambient), 0.0, 1e6},
    {"--diffuse", "K", set_double, "a number in 0..1e6", "diffuse coefficient (default 0.7)",
     FIELD(diffuse), 0.0, 1e6},
    {"--specular", "K", set_double, "a number in 0..1e6", "specular coefficient (default 0.2)",
     FIELD(specular), 0.0, 1e6},
    {"--specular-power", "P", set_double, "a number in 0..1e6",
     "specular exponent (default 10)", FIELD(specular_power), 0.0, 1e6},
    {"--blend", "B", set_blend, "composite, mip, minip or average",
     "composite|mip|minip|average (default composite; the\n"
     "others have no error columns)", 0, 0, 0},
    {"--back-to-front", NULL, set_int, NULL, "composite back to front (eq. 3 / eq. 10)",
     FIELD(back_to_front), 1, 0},
    {"--json", "FILE", set_json, NULL, "write the results as JSON", 0, 0, 0},
    {"--save-images", "DIR", set_images, NULL,
     "write each image (and the reference) as PNG into DIR", 0, 0, 0},
    {"--cache-dir", "DIR", set_cache_dir, NULL,
     "reference cache (default " REFERENCE_DEFAULT_CACHE_DIR " when\n./build exists, else none)",
     0, 0, 0},
    {"--no-cache", NULL, set_no_cache, NULL, "always recompute the reference, store nothing",
     0, 0, 0},
    {"--no-reference", NULL, set_no_reference, NULL,
     "skip the reference and the error columns", 0, 0, 0},
    {"--against-cpu", NULL, set_against_cpu, NULL,
     "errors against the CPU render (first ISA) of the same\n"
     "scene and method instead of the reference: how far\n"
     "OpenCL devices and other ISAs are from it", 0, 0, 0},
};
#define OPTION_COUNT (sizeof options / sizeof options[0])

static void usage(void)
{
    printf("usage: segcast-bench [--scene NAME[,NAME...]|--all] [--method LIST] [options]\n"
           "Renders standard scenes (docs/scenes.md) with the timing protocol: one warm-up,\n"
           "then the median and min-max of --repeat renders (the render itself; setup\n"
           "and load reported separately), next to the error against the scene's\n"
           "reference (TRC at step 1/16, cached in --cache-dir).  Prints a markdown\n"
           "table; --json writes the figures.  `make bench` runs it (tools/bench/bench.mk).\n");
    for (size_t i = 0; i < OPTION_COUNT; i++) {
        char left[32];
        snprintf(left, sizeof left, "%s%s%s", options[i].name, options[i].value ? " " : "",
                 options[i].value ? options[i].value : "");
        printf("  %-19s ", left);
        for (const char *p = options[i].help; *p; p++) {
            putchar(*p);
            if (*p == '\n') printf("%22s", "");
        }
        putchar('\n');
    }
    printf("  %-19s the scenes and whether their data is installed\n", "--list");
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

static const bench_option *find_option(const char *name)
{
    for (size_t i = 0; i < OPTION_COUNT; i++)
        if (strcmp(options[i].name, name) == 0) return &options[i];
    return NULL;
}

static void set_defaults(bench_options *o)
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
    o->tolerances[0] = SEGCAST_TOLERANCE_8BIT;
    o->tolerance_count = 1;
    /* The library's defaults are the scenes' (S = 3, M = 3, n = 3,
     * skipping on), on the scenes' background, at the standard step. */
    scene_settings_default(&o->base);
    o->base.step = SCENE_STEP_STANDARD;
    o->repeat = 5;
    o->cache_dir = reference_default_cache_dir();
    o->use_reference = 1;
}

int bench_parse(int argc, char **argv, bench_options *o)
{
    set_defaults(o);
    cli_args a;
    cli_args_init(&a, NULL, argc, argv);
    const char *name, *operand, *value = NULL;
    while (cli_args_next(&a, &name, &operand)) {
        if (operand) return cli_usage(NULL, "\"%s\": no operands (--scene names scenes)", operand);
        if (strcmp(name, "--help") == 0 || strcmp(name, "-h") == 0 ||
            strcmp(name, "--list") == 0) {
            if (cli_args_no_value(&a, name)) return CLI_EXIT_USAGE;
            if (strcmp(name, "--list") == 0) list_scenes();
            else usage();
            return 1;
        }
        const bench_option *opt = find_option(name);
        if (!opt) return cli_usage(NULL, "%s: unknown option", name);
        if (opt->value ? cli_args_value(&a, name, &value) : cli_args_no_value(&a, name))
            return CLI_EXIT_USAGE;
        if (opt->set(o, opt, opt->value ? value : NULL) != 0)
            return cli_usage(NULL, "%s %s: %s", name, value, opt->must_be);
    }
    if (o->all && o->scene_count) return cli_usage(NULL, "--all: give --scene or --all, not both");
    if (o->against_cpu) {
        /* The CPU rows run first, so that each later row has its image. */
        int cpu = -1;
        for (int b = 0; b < o->backend_count; b++)
            if (o->backends[b] == SEGCAST_BACKEND_CPU) cpu = b;
        if (cpu < 0) return cli_usage(NULL, "--against-cpu: needs cpu among --backend");
        o->backends[cpu] = o->backends[0];
        o->backends[0] = SEGCAST_BACKEND_CPU;
        o->use_reference = 0;
    }
    /* --shading off,on overrides --shade; without it, --shade's value. */
    int any_shade = 0, all_shade = 1;
    if (o->shade_count == 0) o->shades[o->shade_count++] = o->base.shade != 0;
    for (int i = 0; i < o->shade_count; i++) {
        any_shade |= o->shades[i];
        all_shade &= o->shades[i];
    }
    if (o->base.blend != SEGCAST_BLEND_COMPOSITE && (any_shade || o->base.back_to_front))
        return cli_usage(NULL, "--%s: applies to --blend composite only",
                         any_shade ? "shade" : "back-to-front");
    /* The cached reference is the unshaded composite: it is no reference
     * for a shaded image (those rows get no error columns) or a projection
     * (back to front it still is). */
    if (all_shade || o->base.blend != SEGCAST_BLEND_COMPOSITE) o->use_reference = 0;
    for (int s = 0; s < o->scene_count; s++)
        if (!scene_find(o->scene_names[s]))
            return cli_usage(NULL, "--scene %s: unknown scene (segcast-bench --list)",
                             o->scene_names[s]);
    return 0;
}
