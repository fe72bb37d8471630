/* test_opencl.c -- the OpenCL backend against the scalar CPU path.
 *
 * Every method (TRC; adaptive SRC with S, M, G and each representative;
 * fixed SRC) on the Shepp-Logan phantom and on the ch2 MRI head renders, on
 * the OpenCL device, an image within PSNR 60 dB of the scalar CPU path's
 * with the same work counters, both with empty-space skipping off and both
 * with it on (then skipped_samples must match too, and be > 0).  Also: every voxel type (NaN voxels included),
 * perspective and region renders, early ray termination and a background,
 * frames of several launches, the upload caches (a new TF, step or volume
 * is seen), two contexts rendering at once, device selection by index, name
 * and $SEGCAST_OPENCL_DEVICE, missing devices, build failures with their
 * log, and a process without any OpenCL platform.
 *
 * The kernels are the scalar path's code (lib/kernel/), so on a device
 * with doubles images and counters are expected bit for bit;
 * test_region_faces.c checks the partition of regions on every backend.
 *
 * Where no OpenCL platform exists the tests are skipped with the reason,
 * unless $CI is set: there, no platform is a failure. */
#include "check.h"
#include "segcast.h"

#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include "ch2.h"


typedef struct scene {
    const char *name;
    segcast_volume *volume;
    segcast_tf *tf;
    segcast_camera *camera;
    uint32_t width, height;
} scene;

static segcast_context *ctx;
static int exact_counters = 1;
/* Whether compare_backends renders with empty-space skipping (both
 * backends), and the skipped samples it has seen. */
static int skipping = 0;
static uint64_t skipped_seen = 0;

#define OK(expr)                                                                   \
    do {                                                                           \
        segcast_status ok_s_ = (expr);                                             \
        CHECK(ok_s_ == SEGCAST_OK, "%s: %s", segcast_status_name(ok_s_),           \
              segcast_last_error(ctx));                                            \
    } while (0)

/* --- Scenes ---------------------------------------------------------------- */

static uint8_t *phantom_voxels(size_t n)
{
    uint8_t *v = malloc(n * n * n);
    if (v) OK(segcast_phantom(ctx, "shepp-logan", n, v, n * n * n));
    return v;
}

static int make_phantom_scene(scene *s, uint32_t size, uint32_t image)
{
    memset(s, 0, sizeof *s);
    s->name = "shepp-logan";
    const size_t dims[3] = {size, size, size};
    const double spacing[3] = {1.0, 1.0, 1.0};
    uint8_t *v = phantom_voxels(size);
    if (!v) return 0;
    OK(segcast_volume_create(ctx, v, SEGCAST_UINT8, dims, spacing, SEGCAST_VOLUME_COPY,
                             &s->volume));
    free(v);
    OK(segcast_tf_create_preset(ctx, "shepp-logan", &s->tf));
    /* An oblique view, so that rays cross cells in every direction. */
    const double c = 0.5 * (size - 1);
    const double eye[3] = {c - 1.3 * size, c - 1.7 * size, c + 0.9 * size};
    const double center[3] = {c, c, c}, up[3] = {0.0, 0.0, 1.0};
    OK(segcast_camera_create_orthographic(ctx, eye, center, up, 1.5 * size, &s->camera));
    s->width = s->height = image;
    return s->volume && s->tf && s->camera;
}

/* ch2's voxels and dims (tests/c/ch2.h reads them). */
static uint8_t *load_ch2(size_t dims[3], char *why, size_t why_size)
{
    double spacing[3];
    return ch2_load(dims, spacing, why, why_size);
}

/* ch2-anterior (docs/scenes.md) at a small image size. */
static int make_ch2_scene(scene *s, uint32_t image, char *why, size_t why_size)
{
    memset(s, 0, sizeof *s);
    s->name = "ch2";
    size_t dims[3];
    uint8_t *v = load_ch2(dims, why, why_size);
    if (!v) return 0;
    const double spacing[3] = {1.0, 1.0, 1.0};
    OK(segcast_volume_create(ctx, v, SEGCAST_UINT8, dims, spacing, SEGCAST_VOLUME_COPY,
                             &s->volume));
    free(v);
    OK(segcast_tf_create_preset(ctx, "mri-soft", &s->tf));
    OK(segcast_camera_create_looking(ctx, s->volume, "-y", "+z", 192.0, &s->camera));
    s->width = s->height = image;
    return s->volume && s->tf && s->camera;
}

static void free_scene(scene *s)
{
    segcast_camera_destroy(s->camera);
    segcast_tf_release(s->tf);
    segcast_volume_release(s->volume);
    memset(s, 0, sizeof *s);
}

/* --- The comparison ---------------------------------------------------------- */

/* Renders with the scalar CPU path and with OpenCL (both with empty-space
 * skipping as `skipping` says) and checks PSNR >= 60 dB and equal counters.
 * Returns the PSNR. */
static double compare_backends(segcast_context *c, const scene *sc,
                               const segcast_settings *base, const char *what)
{
    segcast_settings cpu = *base;
    cpu.backend = SEGCAST_BACKEND_CPU;
    cpu.isa = SEGCAST_ISA_SCALAR;
    cpu.empty_space_skipping = skipping;
    segcast_settings gpu = cpu;
    gpu.backend = SEGCAST_BACKEND_OPENCL;
    size_t floats = (size_t)4 * sc->width * sc->height;
    float *a = malloc(floats * sizeof *a), *b = malloc(floats * sizeof *b);
    double psnr = 0.0, max_error = 1.0;
    segcast_stats sa = SEGCAST_STATS_INIT, sb = SEGCAST_STATS_INIT;
    if (!a || !b) {
        CHECK(0, "%s: out of memory", what);
        goto done;
    }
    segcast_status st = segcast_render(c, sc->volume, sc->tf, sc->camera, &cpu, sc->width,
                                       sc->height, a, floats, &sa);
    CHECK(st == SEGCAST_OK, "%s %s cpu: %s: %s", sc->name, what, segcast_status_name(st),
          segcast_last_error(c));
    /* Poison the output, so that unwritten pixels cannot pass. */
    for (size_t i = 0; i < floats; i++) b[i] = -1.0f;
    st = segcast_render(c, sc->volume, sc->tf, sc->camera, &gpu, sc->width, sc->height, b,
                        floats, &sb);
    CHECK(st == SEGCAST_OK, "%s %s opencl: %s: %s", sc->name, what, segcast_status_name(st),
          segcast_last_error(c));
    if (st != SEGCAST_OK) goto done;
    segcast_image_compare(a, b, sc->width, sc->height, NULL, &psnr, &max_error);
    /* The metric sees RGB only: alpha is compared on its own, to the same
     * 1e-3 that 60 dB means for a channel. */
    double alpha_error = 0.0;
    for (size_t i = 3; i < floats; i += 4) {
        double e = fabs((double)a[i] - (double)b[i]);
        if (!(e <= alpha_error)) alpha_error = e; /* NaN, too */
    }
    CHECK(psnr >= 60.0, "%s %s: PSNR %.2f dB against the CPU (max error %.3g)", sc->name,
          what, psnr, max_error);
    CHECK(alpha_error <= 1e-3, "%s %s: alpha differs by %.3g", sc->name, what, alpha_error);
    CHECK(sa.samples > 0, "%s %s: the scene takes no sample", sc->name, what);
    /* The float kernel (devices without doubles) rounds positions
     * differently, so its counters may differ by a few samples. */
#define SAME(field)                                                                 \
    CHECK(!exact_counters || sa.field == sb.field, "%s %s: " #field " cpu %llu opencl %llu", sc->name, what, \
          (unsigned long long)sa.field, (unsigned long long)sb.field)
    SAME(rays);
    SAME(samples);
    SAME(gradient_samples);
    SAME(tf_lookups);
    SAME(composites);
    SAME(terminated_rays);
    SAME(skipped_samples);
#undef SAME
    skipped_seen += sb.skipped_samples;
    CHECK(sb.backend == SEGCAST_BACKEND_OPENCL && sb.isa == SEGCAST_ISA_SCALAR,
          "%s %s: stats backend %d isa %d", sc->name, what, (int)sb.backend, (int)sb.isa);
    CHECK(sb.device[0] != '\0' && strcmp(sb.device, "cpu") != 0, "%s %s: stats device \"%s\"",
          sc->name, what, sb.device);
    CHECK(sb.render_ms > 0.0 && sb.setup_ms >= 0.0, "%s %s: render_ms %g setup_ms %g",
          sc->name, what, sb.render_ms, sb.setup_ms);
done:
    free(a);
    free(b);
    return psnr;
}

/* The method variants every scene is rendered with. */
typedef struct variant {
    const char *name;
    segcast_method method;
    double similarity;
    uint32_t max_length;
    double gradient;
    segcast_representative rep;
    uint32_t fixed_length;
    double early_stop;
    float background[4];
} variant;

static const variant variants[] = {
    {"TRC", SEGCAST_TRC, 3, 3, -1, SEGCAST_REP_LAST, 3, 1.0, {0, 0, 0, 0}},
    {"TRC early-stop 0.9 over a background", SEGCAST_TRC, 3, 3, -1, SEGCAST_REP_LAST, 3, 0.9,
     {0.1f, 0.2f, 0.3f, 0.5f}},
    {"SRC S3 M3 last", SEGCAST_SRC, 3, 3, -1, SEGCAST_REP_LAST, 3, 1.0, {0, 0, 0, 0}},
    {"SRC S3 M3 first", SEGCAST_SRC, 3, 3, -1, SEGCAST_REP_FIRST, 3, 1.0, {0, 0, 0, 0}},
    {"SRC S3 M3 mean", SEGCAST_SRC, 3, 3, -1, SEGCAST_REP_MEAN, 3, 1.0, {0, 0, 0, 0}},
    {"SRC S3 M3 G2", SEGCAST_SRC, 3, 3, 2.0, SEGCAST_REP_LAST, 3, 1.0, {0, 0, 0, 0}},
    {"SRC S0 M1 (= TRC)", SEGCAST_SRC, 0, 1, -1, SEGCAST_REP_LAST, 3, 1.0, {0, 0, 0, 0}},
    {"SRC S8 M40 mean early-stop 0.95", SEGCAST_SRC, 8, 40, -1, SEGCAST_REP_MEAN, 3, 0.95,
     {0, 0, 0, 0}},
    {"SRC S5 M5 first G1 early-stop 0.8", SEGCAST_SRC, 5, 5, 1.0, SEGCAST_REP_FIRST, 3, 0.8,
     {0, 0, 0.2f, 0.2f}},
    {"fixed n3", SEGCAST_SRC_FIXED, 3, 3, -1, SEGCAST_REP_LAST, 3, 1.0, {0, 0, 0, 0}},
    {"fixed n1", SEGCAST_SRC_FIXED, 3, 3, -1, SEGCAST_REP_LAST, 1, 1.0, {0, 0, 0, 0}},
    {"fixed n24 early-stop 0.9", SEGCAST_SRC_FIXED, 3, 3, -1, SEGCAST_REP_LAST, 24, 0.9,
     {0, 0, 0, 0}},
};

static void variant_settings(const variant *v, double step, segcast_settings *s)
{
    segcast_settings_default(s);
    s->method = v->method;
    s->step = step;
    s->similarity = v->similarity;
    s->max_length = v->max_length;
    s->gradient_similarity = v->gradient;
    s->representative = v->rep;
    s->fixed_length = v->fixed_length;
    s->early_stop = v->early_stop;
    memcpy(s->background, v->background, sizeof s->background);
}

static void every_variant(const scene *sc, double step)
{
    for (size_t i = 0; i < sizeof variants / sizeof variants[0]; i++) {
        segcast_settings s;
        variant_settings(&variants[i], step, &s);
        compare_backends(ctx, sc, &s, variants[i].name);
    }
}

/* --- Tests ------------------------------------------------------------------- */

static void test_devices(void)
{
    size_t count = 0;
    OK(segcast_opencl_device_count(ctx, &count));
    CHECK(count >= 1, "device count %zu", count);
    char name[128];
    for (size_t i = 0; i < count; i++) {
        OK(segcast_opencl_device_name(ctx, i, name, sizeof name));
        CHECK(strstr(name, ": ") != NULL, "device %zu name \"%s\": not \"platform: device\"",
              i, name);
        printf("     device %zu: %s\n", i, name);
    }
    /* Truncation keeps a terminated string. */
    char tiny[5];
    OK(segcast_opencl_device_name(ctx, 0, tiny, sizeof tiny));
    CHECK(strlen(tiny) == 4, "truncated name \"%s\"", tiny);
    CHECK_STATUS(segcast_opencl_device_name(ctx, count, name, sizeof name),
                 SEGCAST_ERROR_NOT_FOUND);
    CHECK_STATUS(segcast_opencl_device_name(ctx, 0, NULL, 8), SEGCAST_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(segcast_opencl_device_count(ctx, NULL), SEGCAST_ERROR_NULL_ARGUMENT);
    /* Without a context, too. */
    size_t again = 0;
    CHECK_STATUS(segcast_opencl_device_count(NULL, &again), SEGCAST_OK);
    CHECK(again == count, "count without a context %zu, with %zu", again, count);
}

static void test_phantom_every_method(void)
{
    scene sc;
    if (make_phantom_scene(&sc, 64, 72)) every_variant(&sc, 0.5);
    free_scene(&sc);
}

static void test_ch2_every_method(void)
{
    scene sc;
    char why[256];
    if (!make_ch2_scene(&sc, 64, why, sizeof why)) {
        CHECK(0, "%s", why);
        return;
    }
    every_variant(&sc, 0.5);
    free_scene(&sc);
}

/* uint16, int16 and float32 voxels (with NaNs, which are transparent),
 * anisotropic spacing, a perspective camera and a region. */
static void test_types_projection_region(void)
{
    const size_t n = 40;
    const size_t dims[3] = {n, n - 4, n - 8};
    const double spacing[3] = {1.0, 1.25, 0.8};
    size_t count = dims[0] * dims[1] * dims[2];
    uint8_t *base = phantom_voxels(n);
    uint16_t *u16 = malloc(count * sizeof *u16);
    int16_t *i16 = malloc(count * sizeof *i16);
    float *f32 = malloc(count * sizeof *f32);
    if (!base || !u16 || !i16 || !f32) {
        CHECK(0, "out of memory");
        goto done;
    }
    for (size_t k = 0; k < dims[2]; k++)
        for (size_t j = 0; j < dims[1]; j++)
            for (size_t i = 0; i < dims[0]; i++) {
                size_t at = i + dims[0] * (j + dims[1] * k);
                uint8_t v = base[i + n * (j + n * (k + 4))];
                u16[at] = (uint16_t)(v * 3);
                i16[at] = (int16_t)(v - 40);
                f32[at] = ((i * 7 + j * 3 + k) % 97 == 0) ? NAN : (float)v * 0.5f + 0.25f;
            }
    const struct { segcast_dtype type; const void *data; double lo, hi; const char *name; }
        kinds[3] = {{SEGCAST_UINT16, u16, 0, 765, "uint16"},
                    {SEGCAST_INT16, i16, -40, 215, "int16"},
                    {SEGCAST_FLOAT32, f32, 0, 128, "float32 with NaNs"}};
    const double opacity[] = {0.0, 0.0, 0.3, 0.05, 0.6, 0.2, 1.0, 0.5};
    const double color[] = {0.0, 0.9, 0.5, 0.2, 1.0, 0.3, 0.6, 1.0};
    for (int t = 0; t < 3; t++) {
        scene sc;
        memset(&sc, 0, sizeof sc);
        sc.name = kinds[t].name;
        sc.width = 48;
        sc.height = 40;
        OK(segcast_volume_create(ctx, kinds[t].data, kinds[t].type, dims, spacing,
                                 SEGCAST_VOLUME_BORROW, &sc.volume));
        double lo = kinds[t].lo, hi = kinds[t].hi, op[8], co[8];
        for (int p = 0; p < 4; p++) op[2 * p] = lo + opacity[2 * p] * (hi - lo);
        for (int p = 0; p < 4; p++) op[2 * p + 1] = opacity[2 * p + 1];
        for (int p = 0; p < 2; p++) {
            co[4 * p] = lo + color[4 * p] * (hi - lo);
            for (int c = 1; c < 4; c++) co[4 * p + c] = color[4 * p + c];
        }
        OK(segcast_tf_create_points(ctx, op, 4, co, 2, lo, hi, 128, 1.0, &sc.tf));
        /* A perspective eye close to the volume, looking in obliquely. */
        const double eye[3] = {-25.0, 70.0, 45.0}, center[3] = {20.0, 20.0, 13.0},
                     up[3] = {0.2, 0.0, 1.0};
        OK(segcast_camera_create_perspective(ctx, eye, center, up, 35.0, &sc.camera));
        if (!sc.volume || !sc.tf || !sc.camera) {
            free_scene(&sc);
            continue;
        }
        segcast_settings s;
        variant_settings(&variants[0], 0.7, &s);
        compare_backends(ctx, &sc, &s, "TRC perspective");
        s.use_region = 1;
        const size_t lo_box[3] = {5, 0, 9}, hi_box[3] = {30, dims[1] - 1, 20};
        memcpy(s.region_lo, lo_box, sizeof lo_box);
        memcpy(s.region_hi, hi_box, sizeof hi_box);
        compare_backends(ctx, &sc, &s, "TRC perspective region");
        if (kinds[t].type == SEGCAST_FLOAT32) {
            variant_settings(&variants[5], 0.6, &s); /* SRC with G */
            s.similarity = 2.0;
            compare_backends(ctx, &sc, &s, "SRC G perspective");
            variant_settings(&variants[9], 0.6, &s);
            s.use_region = 1;
            memcpy(s.region_lo, lo_box, sizeof lo_box);
            memcpy(s.region_hi, hi_box, sizeof hi_box);
            compare_backends(ctx, &sc, &s, "fixed region");
        }
        free_scene(&sc);
    }
done:
    free(base);
    free(u16);
    free(i16);
    free(f32);
}

/* Regions whose faces the lattice hits exactly (an axis-aligned view,
 * integer eye, step 0.5): half-open and closed faces must take or leave the
 * samples on them as the CPU does. */
static void test_region_faces(void)
{
    scene sc;
    if (!make_phantom_scene(&sc, 32, 40)) {
        free_scene(&sc);
        return;
    }
    const double eye[3] = {15.25, -10.0, 15.75}, center[3] = {15.25, 15.0, 15.75},
                 up[3] = {0.0, 0.0, 1.0};
    segcast_camera_destroy(sc.camera);
    sc.camera = NULL;
    OK(segcast_camera_create_orthographic(ctx, eye, center, up, 30.0, &sc.camera));
    static const size_t boxes[3][2][3] = {{{4, 6, 3}, {20, 18, 25}},
                                          {{20, 18, 25}, {31, 31, 31}},
                                          {{0, 0, 0}, {10, 31, 16}}};
    for (int b = 0; b < 3 && sc.camera; b++) {
        for (int m = 0; m < 3; m++) {
            segcast_settings s;
            variant_settings(&variants[m == 0 ? 0 : m == 1 ? 2 : 9], 0.5, &s);
            s.use_region = 1;
            memcpy(s.region_lo, boxes[b][0], sizeof boxes[b][0]);
            memcpy(s.region_hi, boxes[b][1], sizeof boxes[b][1]);
            char what[64];
            snprintf(what, sizeof what, "region %d method %d", b, m);
            compare_backends(ctx, &sc, &s, what);
        }
    }
    free_scene(&sc);
}

/* An opaque TF: rays reach A = 1 exactly and stop with early_stop = 1
 * (A >= early_stop), in TRC, SRC and fixed SRC. */
static void test_opaque_stop(void)
{
    scene sc;
    if (!make_phantom_scene(&sc, 40, 40)) {
        free_scene(&sc);
        return;
    }
    /* Alpha 1 exactly from value 85 up (entries 1..3). */
    static const float table[16] = {0, 0, 0, 0, 1, 0.5f, 0.2f, 1, 1, 1, 1, 1, 1, 1, 1, 1};
    segcast_tf *opaque = NULL;
    OK(segcast_tf_create_table(ctx, table, 4, 0.0, 255.0, 1.0, &opaque));
    segcast_tf_release(sc.tf);
    sc.tf = opaque;
    static const int picks[3] = {0, 2, 9};
    for (int m = 0; m < 3 && sc.tf; m++) {
        segcast_settings s;
        variant_settings(&variants[picks[m]], 0.5, &s);
        compare_backends(ctx, &sc, &s, variants[picks[m]].name);
    }
    free_scene(&sc);
}

/* Adaptive SRC whose open segment is closed by a skipped run and stops the
 * ray there: the CPU still counts the whole run as skipped (sc_accel_next
 * answers the run before the close), so the kernels must count it after
 * the ray has stopped.  A faint slab (value 2, within S of 0, so one
 * segment spans it and the zeros after it) lies across the view between
 * all-zero bricks; its mean representative stops the ray at early_stop
 * 0.1 when the empty brick closes the segment. */
static void test_skip_closes_and_stops(void)
{
    const size_t n = 48, dims[3] = {n, n, n};
    const double spacing[3] = {1.0, 1.0, 1.0};
    uint8_t *v = calloc(n * n * n, 1);
    if (!v) {
        CHECK(0, "out of memory");
        return;
    }
    /* Slab y = 9..14: inside brick 1 (cells 8..15); bricks 0 and 2.. are
     * all zero. */
    for (size_t z = 0; z < n; z++)
        for (size_t y = 9; y <= 14; y++)
            for (size_t x = 0; x < n; x++) v[x + n * (y + n * z)] = 2;
    scene sc;
    memset(&sc, 0, sizeof sc);
    sc.name = "faint slab";
    sc.width = sc.height = 40;
    OK(segcast_volume_create(ctx, v, SEGCAST_UINT8, dims, spacing, SEGCAST_VOLUME_COPY,
                             &sc.volume));
    free(v);
    static const float table[16] = {0, 0, 0, 0, 1, 0.5f, 0.2f, 1, 1, 1, 1, 1, 1, 1, 1, 1};
    OK(segcast_tf_create_table(ctx, table, 4, 0.0, 255.0, 1.0, &sc.tf));
    static const char *const looks[2] = {"+y", "-y"};
    for (int d = 0; d < 2 && sc.volume && sc.tf; d++) {
        OK(segcast_camera_create_looking(ctx, sc.volume, looks[d], "+z", 0.0, &sc.camera));
        segcast_settings s;
        segcast_settings_default(&s);
        s.method = SEGCAST_SRC;
        s.similarity = 3.0;
        s.max_length = 40;
        s.representative = SEGCAST_REP_MEAN;
        s.early_stop = 0.1;
        if (sc.camera) compare_backends(ctx, &sc, &s, looks[d]);
        segcast_camera_destroy(sc.camera);
        sc.camera = NULL;
    }
    free_scene(&sc);
}

/* The float kernel, the default (without $SEGCAST_OPENCL_FP64), and all
 * that devices without cl_khr_fp64 have: within 60 dB of the CPU
 * (segcast.h states that bound). */
static void test_float_kernel(void)
{
    segcast_context *outer = ctx, *inner = NULL;
    OK(segcast_context_create(&inner));
    if (!inner) return;
    unsetenv("SEGCAST_OPENCL_FP64");
    ctx = inner;
    exact_counters = 0;
    scene sc;
    if (make_phantom_scene(&sc, 64, 64)) {
        static const int picks[4] = {0, 2, 5, 9};
        for (skipping = 0; skipping <= 1; skipping++)
            for (int m = 0; m < 4; m++) {
                segcast_settings s;
                variant_settings(&variants[picks[m]], 0.5, &s);
                double psnr = compare_backends(ctx, &sc, &s, variants[picks[m]].name);
                printf("     float kernel, %s, skipping %s: %.1f dB\n",
                       variants[picks[m]].name, skipping ? "on" : "off", psnr);
            }
        skipping = 0;
    }
    free_scene(&sc);
    exact_counters = 1;
    ctx = outer;
    setenv("SEGCAST_OPENCL_FP64", "1", 1);
    segcast_context_destroy(inner);
}

/* An image of more pixels than one launch takes (lib/opencl.c renders in
 * bands of 2^21 pixels): every band lands in its rows. */
static void test_many_bands(void)
{
    scene sc;
    if (make_phantom_scene(&sc, 24, 1)) {
        /* 2200 x 1000 pixels (952 rows a band), the volume on few of them
         * (so that the CPU's reference stays quick) across rows 895-971. */
        const double eye[3] = {11.5 - 270.0, -100.0, 11.5 + 130.0},
                     center[3] = {11.5 - 270.0, 11.5, 11.5 + 130.0}, up[3] = {0.0, 0.0, 1.0};
        segcast_camera_destroy(sc.camera);
        sc.camera = NULL;
        OK(segcast_camera_create_orthographic(ctx, eye, center, up, 300.0, &sc.camera));
        sc.width = 2200;
        sc.height = 1000;
        segcast_settings s;
        variant_settings(&variants[0], 1.0, &s);
        if (sc.camera) compare_backends(ctx, &sc, &s, "TRC 2200 x 1000");
    }
    free_scene(&sc);
}

/* The context keeps the volume and the table on the device: a new TF, a
 * new step and a new volume must each be seen. */
static void test_upload_caches(void)
{
    scene sc;
    if (!make_phantom_scene(&sc, 48, 48)) {
        free_scene(&sc);
        return;
    }
    segcast_settings s;
    variant_settings(&variants[0], 0.5, &s);
    double p1 = compare_backends(ctx, &sc, &s, "first TF");
    segcast_tf *other = NULL;
    OK(segcast_tf_create_preset(ctx, "mri-soft", &other));
    segcast_tf *first = sc.tf;
    sc.tf = other;
    double p2 = compare_backends(ctx, &sc, &s, "second TF");
    sc.tf = first;
    segcast_tf_release(other);
    s.step = 0.8;
    double p3 = compare_backends(ctx, &sc, &s, "new step");
    /* A volume of the same size and type, other voxels. */
    size_t count = 48 * 48 * 48;
    uint8_t *v = malloc(count);
    if (v) {
        for (size_t i = 0; i < count; i++) v[i] = (uint8_t)((i * 2654435761u) >> 24);
        const size_t dims[3] = {48, 48, 48};
        const double spacing[3] = {1, 1, 1};
        segcast_volume *noise = NULL;
        OK(segcast_volume_create(ctx, v, SEGCAST_UINT8, dims, spacing, SEGCAST_VOLUME_COPY,
                                 &noise));
        segcast_volume *kept = sc.volume;
        sc.volume = noise;
        compare_backends(ctx, &sc, &s, "new volume");
        sc.volume = kept;
        segcast_volume_release(noise);
        compare_backends(ctx, &sc, &s, "first volume again");
        free(v);
    }
    CHECK(p1 >= 60 && p2 >= 60 && p3 >= 60, "PSNR %g %g %g", p1, p2, p3);
    free_scene(&sc);
}

/* Two contexts rendering at once from one shared volume and TF, each
 * compared with the CPU in its own thread. */
typedef struct worker {
    const scene *sc;
    segcast_method method;
    int failures;
} worker;

static void *worker_main(void *arg)
{
    worker *w = arg;
    segcast_context *c = NULL;
    if (segcast_context_create(&c) != SEGCAST_OK) {
        w->failures = 1;
        return NULL;
    }
    segcast_settings s;
    segcast_settings_default(&s);
    s.method = w->method;
    int before = check_failures;
    for (int r = 0; r < 2; r++) compare_backends(c, w->sc, &s, "in a thread");
    /* check_failures is shared: only read whether this thread's grew. */
    w->failures = check_failures != before;
    segcast_context_destroy(c);
    return NULL;
}

static void test_two_contexts_at_once(void)
{
    scene sc;
    if (make_phantom_scene(&sc, 48, 56)) {
        worker w[2] = {{&sc, SEGCAST_TRC, 0}, {&sc, SEGCAST_SRC, 0}};
        pthread_t t[2];
        int started[2];
        for (int i = 0; i < 2; i++) started[i] = pthread_create(&t[i], NULL, worker_main, &w[i]) == 0;
        for (int i = 0; i < 2; i++) {
            CHECK(started[i], "pthread_create %d", i);
            if (started[i]) pthread_join(t[i], NULL);
        }
        CHECK(!w[0].failures && !w[1].failures, "a thread failed");
    }
    free_scene(&sc);
}

static segcast_status render_on(const scene *sc, const char *device, segcast_stats *stats)
{
    segcast_settings s;
    segcast_settings_default(&s);
    s.backend = SEGCAST_BACKEND_OPENCL;
    s.opencl_device = device;
    size_t floats = (size_t)4 * sc->width * sc->height;
    float *rgba = malloc(floats * sizeof *rgba);
    if (!rgba) return SEGCAST_ERROR_OUT_OF_MEMORY;
    segcast_status st = segcast_render(ctx, sc->volume, sc->tf, sc->camera, &s, sc->width,
                                       sc->height, rgba, floats, stats);
    free(rgba);
    return st;
}

static void test_device_selection(void)
{
    scene sc;
    if (!make_phantom_scene(&sc, 16, 8)) {
        free_scene(&sc);
        return;
    }
    char name[128];
    OK(segcast_opencl_device_name(ctx, 0, name, sizeof name));
    segcast_stats stats = SEGCAST_STATS_INIT;
    OK(render_on(&sc, "0", &stats));
    CHECK(strcmp(stats.device, name) == 0, "device \"0\" gave \"%s\", device 0 is \"%s\"",
          stats.device, name);
    OK(render_on(&sc, name, &stats));
    CHECK(strcmp(stats.device, name) == 0, "by name: \"%s\"", stats.device);

    segcast_status st = render_on(&sc, "no-such-device", &stats);
    CHECK(st == SEGCAST_ERROR_NOT_FOUND || st == SEGCAST_ERROR_UNSUPPORTED, "got %s",
          segcast_status_name(st));
    CHECK(strstr(segcast_last_error(ctx), "no-such-device") != NULL, "message \"%s\"",
          segcast_last_error(ctx));
    CHECK_STATUS(render_on(&sc, "4096", &stats), SEGCAST_ERROR_NOT_FOUND);

    /* $SEGCAST_OPENCL_DEVICE, read when settings name no device. */
    setenv("SEGCAST_OPENCL_DEVICE", "no-such-device-either", 1);
    st = render_on(&sc, NULL, &stats);
    CHECK(st == SEGCAST_ERROR_NOT_FOUND || st == SEGCAST_ERROR_UNSUPPORTED, "got %s",
          segcast_status_name(st));
    CHECK(strstr(segcast_last_error(ctx), "SEGCAST_OPENCL_DEVICE") != NULL, "message \"%s\"",
          segcast_last_error(ctx));
    /* settings win over the environment. */
    OK(render_on(&sc, "0", &stats));
    setenv("SEGCAST_OPENCL_DEVICE", "0", 1);
    OK(render_on(&sc, NULL, &stats));
    CHECK(strcmp(stats.device, name) == 0, "$SEGCAST_OPENCL_DEVICE=0 gave \"%s\"",
          stats.device);
    unsetenv("SEGCAST_OPENCL_DEVICE");
    OK(render_on(&sc, NULL, &stats));
    free_scene(&sc);
}

/* $SEGCAST_CL_DIR: kernels read from a folder; a kernel that does not
 * compile gives SEGCAST_ERROR_BACKEND with the CL error and the build log;
 * a folder without the kernel, SEGCAST_ERROR_NOT_FOUND. */
static void test_kernel_dir(void)
{
    scene sc;
    if (!make_phantom_scene(&sc, 16, 8)) {
        free_scene(&sc);
        return;
    }
    char dir[] = "/tmp/segcast-test-opencl-XXXXXX";
    if (!mkdtemp(dir)) {
        CHECK(0, "mkdtemp failed");
        free_scene(&sc);
        return;
    }
    /* Every kernel file the library has must be there: render.cl broken. */
    char path[128];
    snprintf(path, sizeof path, "%s/render.cl", dir);
    FILE *f = fopen(path, "w");
    CHECK(f != NULL, "cannot write %s", path);
    if (f) {
        fputs("__kernel void sc_render_trc(__global float *x) { x[0] = undeclared_name; }\n", f);
        fclose(f);
    }
    setenv("SEGCAST_CL_DIR", dir, 1);
    segcast_stats stats = SEGCAST_STATS_INIT;
    CHECK_STATUS(render_on(&sc, NULL, &stats), SEGCAST_ERROR_BACKEND);
    const char *m = segcast_last_error(ctx);
    CHECK(strstr(m, "CL_BUILD_PROGRAM_FAILURE") && strstr(m, "undeclared_name"),
          "message without the CL error or the build log: \"%s\"", m);
    remove(path);
    CHECK_STATUS(render_on(&sc, NULL, &stats), SEGCAST_ERROR_NOT_FOUND);
    unsetenv("SEGCAST_CL_DIR");
    rmdir(dir);
    /* The embedded kernels again, in the same context. */
    OK(render_on(&sc, NULL, &stats));
    free_scene(&sc);
}

/* A process whose ICD loader finds no platform: the library still loads
 * and renders on the CPU; OpenCL answers UNSUPPORTED with the reason.  Run
 * as a child (ocl-icd reads $OCL_ICD_VENDORS once per process). */
static int no_platform_child(void)
{
    segcast_context *c = NULL;
    if (segcast_context_create(&c) != SEGCAST_OK) return 10;
    size_t count = 99;
    segcast_status st = segcast_opencl_device_count(c, &count);
    if (st != SEGCAST_ERROR_UNSUPPORTED || count != 0) {
        fprintf(stderr, "device_count: %s, %zu\n", segcast_status_name(st), count);
        return 11;
    }
    if (!strstr(segcast_last_error(c), "platform") && !strstr(segcast_last_error(c), "loader")) {
        fprintf(stderr, "message \"%s\"\n", segcast_last_error(c));
        return 12;
    }
    static const size_t dims[3] = {4, 4, 4};
    static const double spacing[3] = {1, 1, 1}, eye[3] = {1.5, -9, 1.5},
                        center[3] = {1.5, 1.5, 1.5}, up[3] = {0, 0, 1};
    uint8_t voxels[64];
    for (int i = 0; i < 64; i++) voxels[i] = (uint8_t)(i * 4);
    static const float table[8] = {0, 0, 0, 0, 1, 1, 1, 0.5f};
    segcast_volume *v = NULL;
    segcast_tf *tf = NULL;
    segcast_camera *cam = NULL;
    if (segcast_volume_create(c, voxels, SEGCAST_UINT8, dims, spacing, SEGCAST_VOLUME_COPY,
                              &v) != SEGCAST_OK ||
        segcast_tf_create_table(c, table, 2, 0, 255, 1, &tf) != SEGCAST_OK ||
        segcast_camera_create_orthographic(c, eye, center, up, 4, &cam) != SEGCAST_OK)
        return 13;
    segcast_settings s;
    segcast_settings_default(&s);
    float rgba[4 * 16];
    if (segcast_render(c, v, tf, cam, &s, 4, 4, rgba, 64, NULL) != SEGCAST_OK) return 14;
    s.backend = SEGCAST_BACKEND_OPENCL;
    st = segcast_render(c, v, tf, cam, &s, 4, 4, rgba, 64, NULL);
    if (st != SEGCAST_ERROR_UNSUPPORTED) {
        fprintf(stderr, "opencl render: %s\n", segcast_status_name(st));
        return 15;
    }
    printf("     (child: %s)\n", segcast_last_error(c));
    segcast_camera_destroy(cam);
    segcast_tf_release(tf);
    segcast_volume_release(v);
    segcast_context_destroy(c);
    return 0;
}

static void test_no_platform(void)
{
    char dir[] = "/tmp/segcast-test-no-icd-XXXXXX";
    if (!mkdtemp(dir)) {
        CHECK(0, "mkdtemp failed");
        return;
    }
    fflush(stdout);
    pid_t pid = fork();
    if (pid == 0) {
        setenv("OCL_ICD_VENDORS", dir, 1);
        execl("/proc/self/exe", "test_opencl", "--no-platform-child", (char *)NULL);
        _exit(127);
    }
    int status = 0;
    CHECK(pid > 0, "fork failed");
    if (pid > 0) waitpid(pid, &status, 0);
    rmdir(dir);
    CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 0, "child status %d (exit %d)", status,
          WIFEXITED(status) ? WEXITSTATUS(status) : -1);
}

/* The scenes above skip empty space when asked to (else the comparisons
 * with skipping on would test nothing), and never when not. */
static void test_skipped_some(void)
{
    if (skipping) CHECK(skipped_seen > 0, "no sample was skipped with skipping on");
    else CHECK(skipped_seen == 0, "%llu samples skipped with skipping off",
               (unsigned long long)skipped_seen);
}

/* --- Main ---------------------------------------------------------------- */

static void no_opencl_in_ci(void)
{
    CHECK(0, "$CI is set and no OpenCL platform is usable: %s", segcast_last_error(ctx));
}

int main(int argc, char **argv)
{
    if (argc > 1 && strcmp(argv[1], "--no-platform-child") == 0) return no_platform_child();
    /* The double kernels, the scalar path's bits (PoCL has cl_khr_fp64);
     * test_float_kernel renders in the default float. */
    setenv("SEGCAST_OPENCL_FP64", "1", 1);
    if (segcast_context_create(&ctx) != SEGCAST_OK) {
        printf("cannot create a context\n");
        return 1;
    }
    size_t count = 0;
    segcast_status st = segcast_opencl_device_count(ctx, &count);
    if (st != SEGCAST_OK || count == 0) {
        if (getenv("CI")) {
            RUN(no_opencl_in_ci);
        } else {
            const char *why = segcast_last_error(ctx);
            SKIP(test_devices, why);
            SKIP(test_phantom_every_method, why);
            SKIP(test_ch2_every_method, why);
            SKIP(test_types_projection_region, why);
            SKIP(test_region_faces, why);
            SKIP(test_opaque_stop, why);
            SKIP(test_skip_closes_and_stops, why);
            SKIP(test_skipped_some, why);
            SKIP(test_float_kernel, why);
            SKIP(test_many_bands, why);
            SKIP(test_upload_caches, why);
            SKIP(test_two_contexts_at_once, why);
            SKIP(test_device_selection, why);
            SKIP(test_kernel_dir, why);
            RUN(test_no_platform);
        }
        segcast_context_destroy(ctx);
        return TEST_SUMMARY();
    }
    RUN(test_devices);
    char why[256];
    size_t dims[3];
    uint8_t *probe = load_ch2(dims, why, sizeof why);
    for (skipping = 0; skipping <= 1; skipping++) {
        printf("     empty-space skipping %s:\n", skipping ? "on" : "off");
        skipped_seen = 0;
        RUN(test_phantom_every_method);
        if (probe) RUN(test_ch2_every_method);
        else SKIP(test_ch2_every_method, why);
        RUN(test_types_projection_region);
        RUN(test_region_faces);
        RUN(test_opaque_stop);
        RUN(test_skip_closes_and_stops);
        RUN(test_many_bands);
        RUN(test_skipped_some);
    }
    skipping = 0;
    free(probe);
    RUN(test_float_kernel);
    RUN(test_upload_caches);
    RUN(test_two_contexts_at_once);
    RUN(test_device_selection);
    RUN(test_kernel_dir);
    RUN(test_no_platform);
    segcast_context_destroy(ctx);
    return TEST_SUMMARY();
}
