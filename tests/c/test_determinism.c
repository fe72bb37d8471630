/* test_determinism.c -- the same inputs give the same bits: for any thread
 * count, tile size and run, and against golden images committed per ISA.
 *
 * Golden images live in tests/golden/ (or $SEGCAST_GOLDEN_DIR): for scene S
 * and ISA I the file S.I.f32 holds the 32 x 32 premultiplied RGBA float32
 * render, little-endian, row 0 first, and CHECKSUMS lists each file's FNV-1a
 * 64-bit checksum.  They are written only by
 *     make golden          (= build/tests/test_determinism --write-golden tests/golden)
 * and never by a test run: a render that no longer matches fails and names
 * the pixel, and whoever changed the numerics on purpose regenerates them,
 * looks at the diff the command prints and commits it (tests/golden/README.md). */
#include "check.h"
#include "golden_scene.h"
#include "segcast.h"

#include <errno.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define GOLDEN_W 32
#define GOLDEN_H 32
#define GOLDEN_FLOATS ((size_t)4 * GOLDEN_W * GOLDEN_H)

/* --- Scene data (integer-generated: the same voxels on every machine) ---- */

/* NX, NY, NZ and make_voxels: golden_scene.h. */

static segcast_context *ctx;
static segcast_volume *volume;
static segcast_tf *tf;
static segcast_camera *ortho, *persp;

static int make_scene(void)
{
    static const size_t dims[3] = {NX, NY, NZ};
    static const double spacing[3] = {1.0, 1.1, 1.3};
    static const double opacity[] = {0, 0, 50, 0, 100, 0.10, 200, 0.40, 255, 0.40};
    static const double color[] = {50, 0.8, 0.4, 0.3, 255, 1.0, 1.0, 0.9};
    static const double centre[3] = {11.5, 10.45, 11.05};
    static const double ortho_eye[3] = {11.5, 60.0, 11.05};
    static const double persp_eye[3] = {-20.0, 35.0, 30.0};
    static const double up[3] = {0.0, 0.0, 1.0};
    uint8_t voxels[NX * NY * NZ];
    make_voxels(voxels);
    if (segcast_context_create(&ctx) != SEGCAST_OK) return 0;
    segcast_status st = segcast_volume_create(ctx, voxels, SEGCAST_UINT8, dims, spacing,
                                              SEGCAST_VOLUME_COPY, &volume);
    if (st == SEGCAST_OK)
        st = segcast_tf_create_points(ctx, opacity, 5, color, 2, 0.0, 255.0, 256, 1.0, &tf);
    if (st == SEGCAST_OK)
        st = segcast_camera_create_orthographic(ctx, ortho_eye, centre, up, 30.0, &ortho);
    if (st == SEGCAST_OK)
        st = segcast_camera_create_perspective(ctx, persp_eye, centre, up, 35.0, &persp);
    CHECK(st == SEGCAST_OK, "scene: %s: %s", segcast_status_name(st), segcast_last_error(ctx));
    return st == SEGCAST_OK;
}

static int scene_ok;

static void test_scene_builds(void)
{
    scene_ok = make_scene();
    CHECK(scene_ok, "the scene (context, volume, TF, cameras) could not be made");
}

static void free_scene(void)
{
    segcast_camera_destroy(ortho);
    segcast_camera_destroy(persp);
    segcast_tf_release(tf);
    segcast_volume_release(volume);
    segcast_context_destroy(ctx);
}

/* --- The golden scenes: one per method, with the options that change the
 * arithmetic (gradient criterion, representative, early stop, background,
 * region) spread over them. */

typedef struct scene {
    const char *name;
    void (*setup)(segcast_settings *s);
    int perspective;
} scene;

/* The scenes but src-gradient-mean render in the exact mode, early_stop
 * = 1, as they did before the default became 1 - 2^-9. */
static void setup_trc(segcast_settings *s)
{
    s->method = SEGCAST_TRC;
    s->step = 0.5;
    s->early_stop = 1.0;
}

static void setup_src(segcast_settings *s)
{
    s->method = SEGCAST_SRC;   /* S = 3, M = 3, last sample: the paper's */
    s->early_stop = 1.0;
    s->background[2] = 0.25f;
    s->background[3] = 0.5f;
}

static void setup_src_gradient(segcast_settings *s)
{
    s->method = SEGCAST_SRC;
    s->step = 0.37;
    s->similarity = 4.0;
    s->max_length = 5;
    s->gradient_similarity = 2.0;
    s->representative = SEGCAST_REP_MEAN;
    s->early_stop = 0.9;
}

static void setup_fixed_region(segcast_settings *s)
{
    s->method = SEGCAST_SRC_FIXED;
    s->early_stop = 1.0;
    s->fixed_length = 4;
    s->step = 0.8;
    s->use_region = 1;
    s->region_lo[0] = 3;  s->region_hi[0] = 20;
    s->region_lo[1] = 0;  s->region_hi[1] = NY - 1;
    s->region_lo[2] = 5;  s->region_hi[2] = NZ - 1;
}

static const scene scenes[] = {
    {"trc-ortho", setup_trc, 0},
    {"src-persp", setup_src, 1},
    {"src-gradient-mean", setup_src_gradient, 1},
    {"fixed-region", setup_fixed_region, 0},
};
#define SCENE_COUNT (sizeof scenes / sizeof scenes[0])

static const segcast_isa isas[] = {SEGCAST_ISA_SCALAR, SEGCAST_ISA_SSE2, SEGCAST_ISA_AVX2,
                                   SEGCAST_ISA_AVX512};
#define ISA_COUNT (sizeof isas / sizeof isas[0])

static segcast_status render(const scene *sc, segcast_backend backend, segcast_isa isa,
                             uint32_t threads, uint32_t tile, uint32_t w, uint32_t h,
                             float *rgba, segcast_stats *stats)
{
    segcast_settings s;
    segcast_settings_default(&s);
    sc->setup(&s);
    s.backend = backend;
    s.isa = isa;
    s.threads = threads;
    s.tile_size = tile;
    return segcast_render(ctx, volume, tf, sc->perspective ? persp : ortho, &s, w, h, rgba,
                          (size_t)4 * w * h, stats);
}

/* Supported by the CPU and built into the library: the scene renders one
 * pixel without UNSUPPORTED. */
static int isa_renders(segcast_isa isa)
{
    float rgba[4];
    if (!segcast_isa_supported(isa)) return 0;
    return render(&scenes[0], SEGCAST_BACKEND_CPU, isa, 1, 0, 1, 1, rgba, NULL) !=
           SEGCAST_ERROR_UNSUPPORTED;
}

/* --- Comparison that names the pixel -------------------------------------- */

/* The distance in units in the last place between two finite floats of the
 * same sign, as a rough size of a difference. */
static uint32_t ulps(float a, float b)
{
    uint32_t ua, ub;
    memcpy(&ua, &a, sizeof ua);
    memcpy(&ub, &b, sizeof ub);
    return ua > ub ? ua - ub : ub - ua;
}

/* 1 when got and want have the same bits; else prints which pixels differ. */
static int compare_bits(const char *what, const float *got, const float *want, uint32_t w,
                        uint32_t h)
{
    static const char channel[] = "rgba";
    size_t floats = (size_t)4 * w * h;
    if (memcmp(got, want, floats * sizeof(float)) == 0) return 1;
    size_t first = floats, worst = 0, count = 0;
    double worst_diff = -1.0;
    for (size_t i = 0; i < floats; i++) {
        if (memcmp(&got[i], &want[i], sizeof(float)) == 0) continue;
        double d = fabs((double)got[i] - (double)want[i]);
        if (first == floats) first = i;
        if (!(d <= worst_diff)) {   /* NaN counts as the worst */
            worst_diff = d;
            worst = i;
        }
        count++;
    }
    fprintf(stderr,
            "  %s: %zu of %zu channels differ; first at pixel (x %zu, y %zu) %c: got %.9g, "
            "want %.9g (diff %.3g, %u ulp); largest at pixel (x %zu, y %zu) %c: got %.9g, "
            "want %.9g (diff %.3g)\n",
            what, count, floats, first / 4 % w, first / 4 / w, channel[first % 4],
            (double)got[first], (double)want[first],
            fabs((double)got[first] - (double)want[first]), ulps(got[first], want[first]),
            worst / 4 % w, worst / 4 / w, channel[worst % 4], (double)got[worst],
            (double)want[worst], worst_diff);
    return 0;
}

static int same_counters(const segcast_stats *a, const segcast_stats *b)
{
    return a->rays == b->rays && a->samples == b->samples &&
           a->gradient_samples == b->gradient_samples &&
           a->skipped_samples == b->skipped_samples && a->tf_lookups == b->tf_lookups &&
           a->composites == b->composites && a->terminated_rays == b->terminated_rays;
}

/* --- Thread count, tile size and repetition ------------------------------- */

/* An odd size, so that edge tiles are partial in both directions. */
#define ODD_W 37
#define ODD_H 29

static void check_invariance(segcast_backend backend, segcast_isa isa)
{
    static const uint32_t layouts[][2] = {
        /* threads, tile size */
        {1, 0}, {2, 1}, {3, 7}, {8, 16}, {5, 64}, {0, 0}, {16, 3}, {1, 0},
    };
    const size_t layout_count = backend == SEGCAST_BACKEND_OPENCL ? 2 : 8;
    float base[4 * ODD_W * ODD_H], image[4 * ODD_W * ODD_H];
    const char *isa_name = backend == SEGCAST_BACKEND_OPENCL ? "opencl" : segcast_isa_name(isa);
    for (size_t n = 0; n < SCENE_COUNT; n++) {
        segcast_stats base_stats = SEGCAST_STATS_INIT, stats = SEGCAST_STATS_INIT;
        segcast_status st = render(&scenes[n], backend, isa, 1, 0, ODD_W, ODD_H, base,
                                   &base_stats);
        CHECK(st == SEGCAST_OK, "%s %s: %s: %s", scenes[n].name, isa_name,
              segcast_status_name(st), segcast_last_error(ctx));
        if (st != SEGCAST_OK) continue;
        for (size_t l = 1; l < layout_count; l++) {
            char what[128];
            snprintf(what, sizeof what, "%s %s with %u threads, tile %u vs 1 thread",
                     scenes[n].name, isa_name, (unsigned)layouts[l][0],
                     (unsigned)layouts[l][1]);
            st = render(&scenes[n], backend, isa, layouts[l][0], layouts[l][1], ODD_W, ODD_H,
                        image, &stats);
            CHECK(st == SEGCAST_OK, "%s: %s: %s", what, segcast_status_name(st),
                  segcast_last_error(ctx));
            if (st != SEGCAST_OK) continue;
            CHECK(compare_bits(what, image, base, ODD_W, ODD_H), "%s: other bits", what);
            CHECK(same_counters(&stats, &base_stats),
                  "%s: other statistics (samples %llu vs %llu, composites %llu vs %llu)", what,
                  (unsigned long long)stats.samples, (unsigned long long)base_stats.samples,
                  (unsigned long long)stats.composites,
                  (unsigned long long)base_stats.composites);
        }
    }
}

static void test_cpu_bits_independent_of_threads_tiles_runs(void)
{
    for (size_t i = 0; i < ISA_COUNT; i++)
        if (isa_renders(isas[i])) check_invariance(SEGCAST_BACKEND_CPU, isas[i]);
}

static void test_auto_isa_is_the_best_isa(void)
{
    float a[4 * ODD_W * ODD_H], b[4 * ODD_W * ODD_H];
    segcast_stats stats = SEGCAST_STATS_INIT;
    const scene *sc = &scenes[1];
    CHECK_STATUS(render(sc, SEGCAST_BACKEND_CPU, SEGCAST_ISA_AUTO, 2, 0, ODD_W, ODD_H, a,
                        &stats), SEGCAST_OK);
    CHECK(stats.isa == segcast_isa_best(), "AUTO used %s, segcast_isa_best() says %s",
          segcast_isa_name(stats.isa), segcast_isa_name(segcast_isa_best()));
    CHECK_STATUS(render(sc, SEGCAST_BACKEND_CPU, segcast_isa_best(), 1, 0, ODD_W, ODD_H, b,
                        NULL), SEGCAST_OK);
    CHECK(compare_bits("AUTO vs its ISA", a, b, ODD_W, ODD_H), "AUTO differs");
}

static int opencl_available(void)
{
    size_t count = 0;
    return segcast_opencl_device_count(ctx, &count) == SEGCAST_OK && count > 0;
}

static void test_opencl_bits_repeat(void)
{
    check_invariance(SEGCAST_BACKEND_OPENCL, SEGCAST_ISA_AUTO);
}

/* --- Golden images ----------------------------------------------------------- */

static const char *golden_dir(void)
{
    const char *dir = getenv("SEGCAST_GOLDEN_DIR");
    return dir && *dir ? dir : "tests/golden";
}

/* The checksum CHECKSUMS records for file `name`; 0 when it has none. */
static int listed_checksum(const char *dir, const char *name, uint64_t *sum)
{
    char path[1024], line[256], listed[128];
    unsigned long long value;
    snprintf(path, sizeof path, "%s/CHECKSUMS", dir);
    FILE *f = fopen(path, "r");
    if (!f) return 0;
    int found = 0;
    while (!found && fgets(line, sizeof line, f))
        if (sscanf(line, "%127s %llx", listed, &value) == 2 && strcmp(listed, name) == 0) {
            *sum = value;
            found = 1;
        }
    fclose(f);
    return found;
}

/* 1 when the file has exactly GOLDEN_FLOATS floats. */
static int read_golden(const char *path, float *rgba)
{
    FILE *f = fopen(path, "rb");
    if (!f) return 0;
    size_t n = fread(rgba, sizeof(float), GOLDEN_FLOATS, f);
    int extra = fgetc(f) != EOF;
    fclose(f);
    return n == GOLDEN_FLOATS && !extra;
}

static void test_golden_images(void)
{
    const char *dir = golden_dir();
    for (size_t i = 0; i < ISA_COUNT; i++) {
        const char *isa = segcast_isa_name(isas[i]);
        if (!segcast_isa_supported(isas[i])) {
            printf("     (golden %s: this CPU cannot run it, not compared)\n", isa);
            continue;
        }
        if (!isa_renders(isas[i])) {
            /* The CPU has it but the library has no renderer for it: only
             * acceptable while no golden image says it once had one. */
            char path[1024];
            float want[GOLDEN_FLOATS];
            snprintf(path, sizeof path, "%s/%s.%s.f32", dir, scenes[0].name, isa);
            CHECK(!read_golden(path, want), "%s exists, but this library cannot render %s",
                  path, isa);
            printf("     (golden %s: not built into this library, not compared)\n", isa);
            continue;
        }
        /* An ISA without any golden image was never generated (README:
         * `make golden` writes only the ISAs its CPU runs): say so; one
         * with some but not all of them is damaged and fails below. */
        size_t present = 0;
        for (size_t n = 0; n < SCENE_COUNT; n++) {
            char path[1024];
            float want[GOLDEN_FLOATS];
            snprintf(path, sizeof path, "%s/%s.%s.f32", dir, scenes[n].name, isa);
            present += (size_t)read_golden(path, want);
        }
        if (present == 0) {
            printf("     (golden %s: no images in %s, not compared: run `make golden` on a "
                   "CPU that runs %s)\n", isa, dir, isa);
            continue;
        }
        for (size_t n = 0; n < SCENE_COUNT; n++) {
            char name[128], path[1024];
            float got[GOLDEN_FLOATS], want[GOLDEN_FLOATS];
            uint64_t listed = 0;
            snprintf(name, sizeof name, "%s.%s.f32", scenes[n].name, isa);
            snprintf(path, sizeof path, "%s/%s", dir, name);
            segcast_status st = render(&scenes[n], SEGCAST_BACKEND_CPU, isas[i], 1, 0, GOLDEN_W,
                                       GOLDEN_H, got, NULL);
            CHECK(st == SEGCAST_OK, "%s: %s: %s", name, segcast_status_name(st),
                  segcast_last_error(ctx));
            if (st != SEGCAST_OK) continue;
            errno = 0;
            if (!read_golden(path, want)) {
                CHECK(0, "%s: missing or not %zu floats (%s); golden images are made only by "
                      "`make golden` (see tests/golden/README.md)", path, GOLDEN_FLOATS,
                      errno ? strerror(errno) : "wrong size");
                continue;
            }
            uint64_t file_sum = fnv1a64(want, sizeof want);
            CHECK(listed_checksum(dir, name, &listed) && listed == file_sum,
                  "%s: checksum %016llx, CHECKSUMS says %016llx: the file was changed "
                  "without `make golden`", path, (unsigned long long)file_sum,
                  (unsigned long long)listed);
            char what[192];
            snprintf(what, sizeof what, "golden %s (checksum %016llx, render %016llx)", name,
                     (unsigned long long)file_sum,
                     (unsigned long long)fnv1a64(got, sizeof got));
            CHECK(compare_bits(what, got, want, GOLDEN_W, GOLDEN_H),
                  "%s: the render no longer gives the golden bits", name);
        }
    }
}

/* make golden: renders every golden image this CPU can, writes it and its
 * checksum, and says which ones changed. */
static int write_golden(const char *dir)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/CHECKSUMS", dir);
    FILE *sums = fopen(path, "w");
    if (!sums) {
        fprintf(stderr, "test_determinism: %s: %s\n", path, strerror(errno));
        return 1;
    }
    fprintf(sums, "# FNV-1a 64 of each golden image (32x32 RGBA float32, little-endian).\n"
                  "# Written by `make golden` only; see README.md.\n");
    int failed = 0;
    for (size_t i = 0; i < ISA_COUNT; i++) {
        if (!isa_renders(isas[i])) {
            printf("%s: not supported by this CPU or library, no golden images written\n",
                   segcast_isa_name(isas[i]));
            continue;
        }
        for (size_t n = 0; n < SCENE_COUNT; n++) {
            char name[128];
            float got[GOLDEN_FLOATS], old[GOLDEN_FLOATS];
            snprintf(name, sizeof name, "%s.%s.f32", scenes[n].name, segcast_isa_name(isas[i]));
            snprintf(path, sizeof path, "%s/%s", dir, name);
            segcast_status st = render(&scenes[n], SEGCAST_BACKEND_CPU, isas[i], 1, 0, GOLDEN_W,
                                       GOLDEN_H, got, NULL);
            if (st != SEGCAST_OK) {
                fprintf(stderr, "%s: %s: %s\n", name, segcast_status_name(st),
                        segcast_last_error(ctx));
                failed = 1;
                continue;
            }
            int had = read_golden(path, old);
            const char *change = !had ? "new" : memcmp(old, got, sizeof got) ? "CHANGED"
                                                                            : "unchanged";
            if (had && memcmp(old, got, sizeof got))
                compare_bits(name, got, old, GOLDEN_W, GOLDEN_H);
            FILE *f = fopen(path, "wb");
            if (!f || fwrite(got, sizeof(float), GOLDEN_FLOATS, f) != GOLDEN_FLOATS) {
                fprintf(stderr, "%s: cannot write\n", path);
                failed = 1;
            }
            if (f && fclose(f) != 0) failed = 1;
            uint64_t sum = fnv1a64(got, sizeof got);
            fprintf(sums, "%s %016llx\n", name, (unsigned long long)sum);
            printf("%-36s %016llx %s\n", name, (unsigned long long)sum, change);
        }
    }
    if (fclose(sums) != 0) failed = 1;
    return failed;
}

int main(int argc, char **argv)
{
    int writing = argc > 2 && strcmp(argv[1], "--write-golden") == 0;
    if (argc > 1 && !writing) {
        fprintf(stderr, "usage: test_determinism [--write-golden DIR]\n");
        return 2;
    }
    if (writing) {
        int failed = !make_scene() || write_golden(argv[2]);
        free_scene();
        return failed;
    }
    RUN(test_scene_builds);
    if (!scene_ok) {
        free_scene();
        return TEST_SUMMARY();
    }
    RUN(test_cpu_bits_independent_of_threads_tiles_runs);
    RUN(test_auto_isa_is_the_best_isa);
    if (opencl_available())
        RUN(test_opencl_bits_repeat);
    else
        SKIP(test_opencl_bits_repeat, "no OpenCL device");
    RUN(test_golden_images);
    free_scene();
    return TEST_SUMMARY();
}
