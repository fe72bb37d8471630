/* test_tolerance.c -- the tolerance mode (segcast.h, "Tolerance mode"):
 * tolerance 0 is TRC at the given step bit for bit; a tolerance keeps the
 * largest channel error against the scalar fine-step reference (TRC at
 * step 1/16, early_stop 1) near the tolerance on small standard scenes;
 * adversarial scenes (a one-value opacity spike, a step function, noise)
 * are measured and printed; huge tolerances give valid images; the chosen
 * work and the image do not depend on threads or tiles; bad tolerances
 * and unsupported combinations are refused. */
#include "check.h"
#include "segcast.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define W 48
#define H 48
#define FLOATS ((size_t)4 * W * H)

static segcast_context *ctx;

typedef struct scene {
    const char *name;
    segcast_volume *volume;
    segcast_tf *tf;
    segcast_camera *camera;
} scene;

static int camera_for(size_t n, segcast_camera **out)
{
    double c = (double)(n - 1) / 2.0;
    const double centre[3] = {c, c, c}, eye[3] = {c + 0.3 * (double)n, c - 2.0 * (double)n,
                                                  c + 0.4 * (double)n};
    const double up[3] = {0.0, 0.0, 1.0};
    return segcast_camera_create_orthographic(ctx, eye, centre, up, 1.1 * (double)n, out) ==
           SEGCAST_OK;
}

static int volume_of(const uint8_t *voxels, size_t n, segcast_volume **out)
{
    const size_t dims[3] = {n, n, n};
    const double spacing[3] = {1.0, 1.0, 1.0};
    return segcast_volume_create(ctx, voxels, SEGCAST_UINT8, dims, spacing,
                                 SEGCAST_VOLUME_COPY, out) == SEGCAST_OK;
}

/* A phantom with its own preset (lib/presets.c). */
static int phantom_scene(const char *name, size_t n, scene *s)
{
    uint8_t *v = malloc(n * n * n);
    int ok = v && segcast_phantom(ctx, name, n, v, n * n * n) == SEGCAST_OK &&
             volume_of(v, n, &s->volume) &&
             segcast_tf_create_preset(ctx, name, &s->tf) == SEGCAST_OK &&
             camera_for(n, &s->camera);
    free(v);
    s->name = name;
    return ok;
}

/* Adversarial: `kind` 0 a smooth ramp through a TF whose opacity is a spike
 * one value wide (150), 1 a step function (0 | 180) through mri-soft, 2
 * integer hash noise through mri-soft. */
static int adversarial_scene(int kind, size_t n, scene *s)
{
    static const double spike_opacity[] = {0, 0, 149, 0, 150, 0.9, 151, 0, 255, 0};
    static const double colour[] = {0, 1.0, 0.6, 0.2, 255, 0.2, 0.6, 1.0};
    uint8_t *v = malloc(n * n * n);
    if (!v) return 0;
    uint32_t h = 12345u;
    for (size_t z = 0; z < n; z++)
        for (size_t y = 0; y < n; y++)
            for (size_t x = 0; x < n; x++) {
                size_t i = x + n * (y + n * z);
                if (kind == 0) v[i] = (uint8_t)(100 + (x + y + z) * 100 / (3 * n));
                else if (kind == 1) v[i] = (uint8_t)(x + z > n ? 180 : 0);
                else {
                    h = h * 1664525u + 1013904223u;
                    v[i] = (uint8_t)(h >> 24);
                }
            }
    int ok = volume_of(v, n, &s->volume) && camera_for(n, &s->camera) &&
             (kind == 0 ? segcast_tf_create_points(ctx, spike_opacity, 5, colour, 2, 0.0,
                                                   255.0, 256, 1.0, &s->tf)
                        : segcast_tf_create_preset(ctx, "mri-soft", &s->tf)) == SEGCAST_OK;
    free(v);
    s->name = kind == 0 ? "opacity spike" : kind == 1 ? "step function" : "noise";
    return ok;
}

static void scene_free(scene *s)
{
    segcast_camera_destroy(s->camera);
    segcast_tf_release(s->tf);
    segcast_volume_release(s->volume);
    memset(s, 0, sizeof *s);
}

static segcast_status render(const scene *s, const segcast_settings *set, float *rgba,
                             segcast_stats *stats)
{
    segcast_stats local = SEGCAST_STATS_INIT;
    return segcast_render(ctx, s->volume, s->tf, s->camera, set, W, H, rgba, FLOATS,
                          stats ? stats : &local);
}

/* The scalar fine-step reference: TRC at step 1/16, early_stop 1. */
static int reference(const scene *s, float *rgba)
{
    segcast_settings set;
    segcast_settings_default(&set);
    set.method = SEGCAST_TRC;
    set.step = 1.0 / 16.0;
    set.early_stop = 1.0;
    set.isa = SEGCAST_ISA_SCALAR;
    return render(s, &set, rgba, NULL) == SEGCAST_OK;
}

static double max_error(const float *a, const float *b)
{
    double rmse, psnr, max;
    segcast_image_compare(a, b, W, H, &rmse, &psnr, &max);
    return max;
}

/* --- Tolerance 0 --------------------------------------------------------- */

static void test_tolerance_zero_is_exact_trc(void)
{
    scene s;
    CHECK(phantom_scene("marschner-lobb", 24, &s), "scene");
    float *a = malloc(FLOATS * sizeof *a), *b = malloc(FLOATS * sizeof *b);
    static const segcast_isa isas[2] = {SEGCAST_ISA_SCALAR, SEGCAST_ISA_AUTO};
    for (int i = 0; i < 2; i++) {
        segcast_settings trc, zero;
        segcast_settings_default(&trc);
        trc.method = SEGCAST_TRC;
        trc.step = 0.7;
        trc.early_stop = 1.0;
        trc.isa = isas[i];
        /* The knobs tolerance 0 must override. */
        segcast_settings_default(&zero);
        zero.method = SEGCAST_SRC_FIXED;
        zero.step = 0.7;
        zero.early_stop = 0.5;
        zero.isa = isas[i];
        zero.tolerance = 0.0;
        segcast_stats st = SEGCAST_STATS_INIT;
        CHECK_STATUS(render(&s, &trc, a, NULL), SEGCAST_OK);
        CHECK_STATUS(render(&s, &zero, b, &st), SEGCAST_OK);
        CHECK(memcmp(a, b, FLOATS * sizeof *a) == 0, "tolerance 0 differs from TRC (isa %d)",
              (int)isas[i]);
        CHECK(st.tolerance == 0.0 && st.step == 0.7 && st.termination == 0.0,
              "stats: tolerance %g step %g termination %g", st.tolerance, st.step,
              st.termination);
        CHECK(st.brick_segments == 0 && st.coarse_segments == 0 && st.estimated_error == 0.0,
              "tolerance 0 reports segments");
    }
    free(a);
    free(b);
    scene_free(&s);
}

/* --- The bound on small scenes ------------------------------------------- */

/* The mode runs on the scalar renderer and on the SIMD lanes
 * (lib/simd/loop_tolerance.h): the checks below hold on both. */
static const segcast_isa all_isas[4] = {SEGCAST_ISA_SCALAR, SEGCAST_ISA_SSE2, SEGCAST_ISA_AVX2,
                                        SEGCAST_ISA_AVX512};
static const char *const all_names[4] = {"scalar", "sse2", "avx2", "avx512"};

/* Renders s at tolerance e; returns the largest channel error against ref
 * and checks what the stats say. */
static double tolerance_error_on(const scene *s, double e, segcast_isa isa, const float *ref,
                                 float *img, segcast_stats *st)
{
    segcast_settings set;
    segcast_settings_default(&set);
    set.tolerance = e;
    set.isa = isa;
    *st = (segcast_stats)SEGCAST_STATS_INIT;
    CHECK_STATUS(render(s, &set, img, st), SEGCAST_OK);
    CHECK(st->isa == isa, "%s: the tolerance mode ran on isa %d, not %d", s->name,
          (int)st->isa, (int)isa);
    CHECK(st->tolerance == e && st->step > 0.0 && st->termination > 0.0 &&
              st->termination <= e,
          "%s: stats tolerance %g step %g termination %g", s->name, st->tolerance, st->step,
          st->termination);
    return max_error(img, ref);
}

/* The estimate is calibrated on ch2-anterior; on these small scenes the
 * largest channel error is held to twice the tolerance (docs/report.md,
 * "The tolerance mode", lists the ratios measured on the standard scenes),
 * and the stats must say what the mode chose (tolerance_error). */
static void test_error_near_tolerance_on_standard_scenes(void)
{
    static const char *const names[3] = {"shepp-logan", "marschner-lobb", "noise"};
    static const double tolerances[3] = {1.0 / 32, 1.0 / 128, SEGCAST_TOLERANCE_8BIT};
    float *ref = malloc(FLOATS * sizeof *ref), *img = malloc(FLOATS * sizeof *img);
    for (int k = 0; k < 3; k++) {
        scene s;
        CHECK(phantom_scene(names[k], 40, &s), "scene %s", names[k]);
        CHECK(reference(&s, ref), "reference %s", names[k]);
        for (int i = 0; i < 4; i++) {
            if (!segcast_isa_supported(all_isas[i])) continue;
            for (int t = 0; t < 3; t++) {
                segcast_stats st;
                double err = tolerance_error_on(&s, tolerances[t], all_isas[i], ref, img, &st);
                printf("     %-6s %-15s tolerance %.6f: max error %.6f (%.2f x), estimate "
                       "%.6f, %llu samples, %llu brick / %llu coarse segments\n",
                       all_names[i], names[k], tolerances[t], err, err / tolerances[t],
                       st.estimated_error, (unsigned long long)st.samples,
                       (unsigned long long)st.brick_segments,
                       (unsigned long long)st.coarse_segments);
                CHECK(err <= 2.0 * tolerances[t], "%s %s: tolerance %g: max error %g",
                      all_names[i], names[k], tolerances[t], err);
                CHECK(st.samples > 0 && st.coarse_segments > 0 &&
                          st.estimated_error > 0.0 && st.estimated_error <= 2.0 * tolerances[t],
                      "%s %s: %llu samples, %llu coarse segments, estimate %g", all_names[i],
                      names[k], (unsigned long long)st.samples,
                      (unsigned long long)st.coarse_segments, st.estimated_error);
            }
        }
        scene_free(&s);
    }
    free(ref);
    free(img);
}

/* Brick segments on piecewise constant data: Shepp-Logan's interior bricks
 * hold one value, so a loose tolerance composites them without a sample. */
static void test_constant_bricks_become_segments(void)
{
    scene s;
    CHECK(phantom_scene("shepp-logan", 64, &s), "scene");
    float *img = malloc(FLOATS * sizeof *img);
    segcast_settings set;
    segcast_settings_default(&set);
    set.tolerance = 1.0 / 32;
    segcast_stats st = SEGCAST_STATS_INIT;
    CHECK_STATUS(render(&s, &set, img, &st), SEGCAST_OK);
    CHECK(st.brick_segments > 0, "no brick segment on Shepp-Logan");
    CHECK(st.coarse_segments > 0, "no coarse segment on Shepp-Logan");
    free(img);
    scene_free(&s);
}

static void test_adversarial_scenes_measured(void)
{
    float *ref = malloc(FLOATS * sizeof *ref), *img = malloc(FLOATS * sizeof *img);
    for (int kind = 0; kind < 3; kind++) {
        scene s;
        CHECK(adversarial_scene(kind, 32, &s), "scene %d", kind);
        CHECK(reference(&s, ref), "reference %d", kind);
        for (int i = 0; i < 4; i++) {
            if (!segcast_isa_supported(all_isas[i])) continue;
            for (int t = 0; t < 2; t++) {
                double e = t == 0 ? 1.0 / 32 : SEGCAST_TOLERANCE_8BIT;
                segcast_stats st;
                double err = tolerance_error_on(&s, e, all_isas[i], ref, img, &st);
                /* Estimates, not bounds: the ratios are printed for the
                 * record; the image must still be an image. */
                printf("     %-6s %-15s tolerance %.6f: max error %.6f (%.2f x), estimate "
                       "%.6f\n", all_names[i], s.name, e, err, err / e, st.estimated_error);
                CHECK(err <= 1.0, "%s %s: error %g", all_names[i], s.name, err);
            }
        }
        scene_free(&s);
    }
    free(ref);
    free(img);
}

/* --- Bad tolerances and refused combinations ---------------------------- */

static void test_bad_tolerances_are_refused(void)
{
    scene s;
    CHECK(phantom_scene("noise", 16, &s), "scene");
    float *img = malloc(FLOATS * sizeof *img);
    static const double bad[4] = {-0.5, -2.0, NAN, INFINITY};
    for (int i = 0; i < 4; i++) {
        segcast_settings set;
        segcast_settings_default(&set);
        set.tolerance = bad[i];
        CHECK_STATUS(render(&s, &set, img, NULL), SEGCAST_ERROR_INVALID_ARGUMENT);
        CHECK(strstr(segcast_last_error(ctx), "tolerance") != NULL, "message: %s",
              segcast_last_error(ctx));
    }
    segcast_settings set;
    segcast_settings_default(&set);
    CHECK(set.tolerance == -1.0, "default tolerance %g", set.tolerance);
    set.tolerance = 0.01;
    set.shade = 1;
    CHECK_STATUS(render(&s, &set, img, NULL), SEGCAST_ERROR_INVALID_ARGUMENT);
    set.shade = 0;
    set.blend = SEGCAST_BLEND_MIP;
    CHECK_STATUS(render(&s, &set, img, NULL), SEGCAST_ERROR_INVALID_ARGUMENT);
    set.blend = SEGCAST_BLEND_COMPOSITE;
    set.backend = SEGCAST_BACKEND_OPENCL;
    CHECK_STATUS(render(&s, &set, img, NULL), SEGCAST_ERROR_UNSUPPORTED);
    free(img);
    scene_free(&s);
}

/* --- 8bit, degenerate tolerances, determinism: on every ISA --------------- */


/* --tolerance 8bit (issue 15): the largest channel error within 1/255 of
 * the reference, and the 8-bit channels (RGB over black, alpha) within one
 * level in >= 99.9 % of the channels, on every ISA. */
static void test_8bit_tolerance_on_every_isa(void)
{
    static const char *const names[3] = {"shepp-logan", "marschner-lobb", "noise"};
    static const segcast_isa isas[4] = {SEGCAST_ISA_SCALAR, SEGCAST_ISA_SSE2, SEGCAST_ISA_AVX2,
                                        SEGCAST_ISA_AVX512};
    float *ref = malloc(FLOATS * sizeof *ref), *img = malloc(FLOATS * sizeof *img);
    for (int k = 0; k < 3; k++) {
        scene s;
        CHECK(phantom_scene(names[k], 40, &s), "scene %s", names[k]);
        CHECK(reference(&s, ref), "reference %s", names[k]);
        for (int i = 0; i < 4; i++) {
            if (!segcast_isa_supported(isas[i])) continue;
            segcast_stats st;
            double err = tolerance_error_on(&s, SEGCAST_TOLERANCE_8BIT, isas[i], ref, img, &st);
            CHECK(err <= 1.0 / 255.0, "%s isa %d: 8bit: max error %g", names[k], (int)isas[i],
                  err);
            size_t off = 0;
            for (size_t c = 0; c < FLOATS; c++) {
                long a = lroundf(255.0f * img[c]), b = lroundf(255.0f * ref[c]);
                if (labs(a - b) > 1) off++;
            }
            CHECK((double)off <= 0.001 * (double)FLOATS, "%s isa %d: 8bit: %zu of %zu channels "
                  "more than one level off", names[k], (int)isas[i], off, FLOATS);
        }
        scene_free(&s);
    }
    free(ref);
    free(img);
}

/* On the scalar renderer and every SIMD ISA: tolerance 0 is TRC bit for
 * bit, huge tolerances give valid images, and the stats name the ISA. */
static void test_degenerate_tolerances(void)
{
    scene s;
    CHECK(phantom_scene("noise", 32, &s), "scene");
    float *a = malloc(FLOATS * sizeof *a), *b = malloc(FLOATS * sizeof *b);
    static const double huge[3] = {0.9, 1e3, 1e300};
    for (int i = 0; i < 4; i++) {
        if (!segcast_isa_supported(all_isas[i])) continue;
        segcast_settings trc, set;
        segcast_settings_default(&trc);
        trc.method = SEGCAST_TRC;
        trc.step = 0.6;
        trc.early_stop = 1.0;
        trc.isa = all_isas[i];
        set = trc;
        set.method = SEGCAST_SRC;
        set.tolerance = 0.0;
        segcast_stats st = SEGCAST_STATS_INIT;
        CHECK_STATUS(render(&s, &trc, a, NULL), SEGCAST_OK);
        CHECK_STATUS(render(&s, &set, b, &st), SEGCAST_OK);
        CHECK(memcmp(a, b, FLOATS * sizeof *a) == 0, "%s: tolerance 0 differs from TRC",
              all_names[i]);
        CHECK(st.isa == all_isas[i], "%s: tolerance 0 ran on isa %d", all_names[i],
              (int)st.isa);
        for (int h = 0; h < 3; h++) {
            segcast_settings_default(&set);
            set.tolerance = huge[h];
            set.isa = all_isas[i];
            set.background[0] = set.background[3] = 0.5f;
            st = (segcast_stats)SEGCAST_STATS_INIT;
            CHECK_STATUS(render(&s, &set, b, &st), SEGCAST_OK);
            CHECK(st.isa == all_isas[i], "%s: tolerance %g ran on isa %d", all_names[i],
                  huge[h], (int)st.isa);
            int bad = 0;
            for (size_t p = 0; p < (size_t)W * H; p++)
                for (int c = 0; c < 4; c++)
                    if (!(b[4 * p + c] >= 0.0f && b[4 * p + c] <= 1.0f + 1e-6f)) bad++;
            CHECK(bad == 0, "%s: tolerance %g: %d channels outside [0, 1]", all_names[i],
                  huge[h], bad);
        }
    }
    free(a);
    free(b);
    scene_free(&s);
}

/* Per ISA, the scalar renderer's included, the chosen work and the image
 * do not depend on threads or tiles (each ray's plan depends only on the
 * ray). */
static void test_chosen_work_is_deterministic(void)
{
    scene s;
    CHECK(phantom_scene("marschner-lobb", 32, &s), "scene");
    float *a = malloc(FLOATS * sizeof *a), *b = malloc(FLOATS * sizeof *b);
    for (int i = 0; i < 4; i++) {
        if (!segcast_isa_supported(all_isas[i])) continue;
        segcast_settings set;
        segcast_settings_default(&set);
        set.tolerance = 1.0 / 256;
        set.threads = 1;
        set.isa = all_isas[i];
        segcast_stats first = SEGCAST_STATS_INIT;
        CHECK_STATUS(render(&s, &set, a, &first), SEGCAST_OK);
        CHECK(first.isa == all_isas[i], "%s: ran on isa %d", all_names[i], (int)first.isa);
        static const uint32_t threads[3] = {2, 3, 1}, tiles[3] = {0, 7, 16};
        for (int t = 0; t < 3; t++) {
            set.threads = threads[t];
            set.tile_size = tiles[t];
            segcast_stats st = SEGCAST_STATS_INIT;
            CHECK_STATUS(render(&s, &set, b, &st), SEGCAST_OK);
            CHECK(memcmp(a, b, FLOATS * sizeof *a) == 0, "%s: image differs at %u threads, "
                  "tile %u", all_names[i], threads[t], tiles[t]);
            CHECK(st.samples == first.samples && st.brick_segments == first.brick_segments &&
                      st.coarse_segments == first.coarse_segments &&
                      st.skipped_samples == first.skipped_samples &&
                      st.terminated_rays == first.terminated_rays &&
                      st.estimated_error == first.estimated_error && st.step == first.step,
                  "%s: chosen work differs at %u threads, tile %u", all_names[i], threads[t],
                  tiles[t]);
        }
    }
    free(a);
    free(b);
    scene_free(&s);
}

int main(void)
{
    if (segcast_context_create(&ctx) != SEGCAST_OK) return 1;
    RUN(test_tolerance_zero_is_exact_trc);
    RUN(test_error_near_tolerance_on_standard_scenes);
    RUN(test_constant_bricks_become_segments);
    RUN(test_adversarial_scenes_measured);
    RUN(test_bad_tolerances_are_refused);
    RUN(test_8bit_tolerance_on_every_isa);
    RUN(test_degenerate_tolerances);
    RUN(test_chosen_work_is_deterministic);
    segcast_context_destroy(ctx);
    return TEST_SUMMARY();
}
