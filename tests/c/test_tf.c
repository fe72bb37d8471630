/* test_tf.c -- transfer functions: tables, control points, presets (mri-soft
 * against docs/scenes.md), the opacity-corrected classification table and its
 * interpolation, reference counting. */
#include "check.h"
#include "compose.h"
#include "internal.h"

#include <string.h>

#define TOL 1e-6

/* Entry k of a TF: rgba[4k .. 4k+3]. */
static const float *entry(const segcast_tf *tf, size_t k)
{
    const float *rgba = NULL;
    segcast_tf_info(tf, &rgba, NULL, NULL, NULL, NULL);
    return rgba + 4 * k;
}

static void test_table_copied_and_queried(void)
{
    float rgba[12] = {0.1f, 0.2f, 0.3f, 0.0f, 0.4f, 0.5f, 0.6f, 0.5f, 1.0f, 1.0f, 1.0f, 1.0f};
    segcast_tf *tf = NULL;
    CHECK_STATUS(segcast_tf_create_table(NULL, rgba, 3, -1.0, 1.0, 2.0, &tf), SEGCAST_OK);
    if (!tf) return;
    rgba[4] = 0.9f; /* the TF owns a copy */
    const float *t = NULL;
    size_t k = 0;
    double lo = 0, hi = 0, unit = 0;
    CHECK_STATUS(segcast_tf_info(tf, &t, &k, &lo, &hi, &unit), SEGCAST_OK);
    CHECK(k == 3 && lo == -1.0 && hi == 1.0 && unit == 2.0, "info %zu %g %g %g", k, lo, hi, unit);
    CHECK(t[4] == 0.4f && t[7] == 0.5f && t[11] == 1.0f, "table %g %g %g", (double)t[4],
          (double)t[7], (double)t[11]);
    CHECK_STATUS(segcast_tf_info(tf, NULL, NULL, NULL, NULL, NULL), SEGCAST_OK);
    segcast_tf_release(tf);
}

/* docs/scenes.md: opacity 0 at v <= 50, 0.10 at 100, 0.40 at 200 and above;
 * colour (0.8, 0.4, 0.3) at 50 -> (1.0, 1.0, 0.9) at 255, constant outside. */
static void expect_mri_soft(double v, double out[4])
{
    double a = v <= 50 ? 0.0 : v <= 100 ? 0.10 * (v - 50) / 50
             : v <= 200 ? 0.10 + 0.30 * (v - 100) / 100 : 0.40;
    double w = v <= 50 ? 0.0 : (v - 50) / 205.0;
    out[0] = 0.8 + 0.2 * w;
    out[1] = 0.4 + 0.6 * w;
    out[2] = 0.3 + 0.6 * w;
    out[3] = a;
}

static void test_mri_soft_matches_scenes(void)
{
    segcast_tf *tf = NULL;
    CHECK_STATUS(segcast_tf_create_preset(NULL, "mri-soft", &tf), SEGCAST_OK);
    if (!tf) return;
    size_t k = 0;
    double lo = -1, hi = -1, unit = -1;
    segcast_tf_info(tf, NULL, &k, &lo, &hi, &unit);
    CHECK(k == 256 && lo == 0.0 && hi == 255.0 && unit == 1.0, "mri-soft shape %zu %g %g %g",
          k, lo, hi, unit);
    /* The values docs/scenes.md names, literally. */
    CHECK_NEAR(entry(tf, 50)[3], 0.0, TOL, "a(50)");
    CHECK_NEAR(entry(tf, 75)[3], 0.05, TOL, "a(75)");
    CHECK_NEAR(entry(tf, 100)[3], 0.10, TOL, "a(100)");
    CHECK_NEAR(entry(tf, 150)[3], 0.25, TOL, "a(150)");
    CHECK_NEAR(entry(tf, 200)[3], 0.40, TOL, "a(200)");
    CHECK_NEAR(entry(tf, 255)[3], 0.40, TOL, "a(255)");
    CHECK_NEAR(entry(tf, 50)[0], 0.8, TOL, "r(50)");
    CHECK_NEAR(entry(tf, 50)[1], 0.4, TOL, "g(50)");
    CHECK_NEAR(entry(tf, 50)[2], 0.3, TOL, "b(50)");
    CHECK_NEAR(entry(tf, 255)[0], 1.0, TOL, "r(255)");
    CHECK_NEAR(entry(tf, 255)[1], 1.0, TOL, "g(255)");
    CHECK_NEAR(entry(tf, 255)[2], 0.9, TOL, "b(255)");
    const int probe[] = {50, 75, 100, 150, 200, 255};
    for (size_t i = 0; i < sizeof probe / sizeof probe[0]; i++) {
        double want[4];
        expect_mri_soft(probe[i], want);
        for (int c = 0; c < 4; c++)
            CHECK_NEAR(entry(tf, (size_t)probe[i])[c], want[c], TOL, "mri-soft entry");
    }
    /* Every entry, including the constant parts below 50. */
    for (size_t v = 0; v < 256; v++) {
        double want[4];
        expect_mri_soft((double)v, want);
        for (int c = 0; c < 4; c++) CHECK_NEAR(entry(tf, v)[c], want[c], TOL, "entry v");
    }
    segcast_tf_release(tf);
}

static void test_points_sampling(void)
{
    /* Positions lo + k (hi - lo) / (K - 1) = 0, 0.25, 0.5, 0.75, 1. */
    const double op[] = {0.1, 0.2, 0.6, 0.7};
    const double col[] = {0.5, 0.0, 1.0, 0.25};
    segcast_tf *tf = NULL;
    CHECK_STATUS(segcast_tf_create_points(NULL, op, 2, col, 1, 0.0, 1.0, 5, 1.0, &tf), SEGCAST_OK);
    if (!tf) return;
    const double want_a[] = {0.2, 0.2 + 0.5 * 0.15 / 0.5, 0.2 + 0.5 * 0.4 / 0.5, 0.7, 0.7};
    for (size_t k = 0; k < 5; k++) {
        CHECK_NEAR(entry(tf, k)[3], want_a[k], TOL, "piecewise-linear opacity");
        /* One colour point: constant everywhere. */
        CHECK_NEAR(entry(tf, k)[0], 0.0, TOL, "r");
        CHECK_NEAR(entry(tf, k)[1], 1.0, TOL, "g");
        CHECK_NEAR(entry(tf, k)[2], 0.25, TOL, "b");
    }
    segcast_tf_release(tf);

    /* Many points, several per table interval, over a domain that does not
     * start at 0. */
    const double op2[] = {-10, 0.0, -9, 1.0, -8, 0.0, -5, 0.5, 10, 0.5, 20, 1.0};
    const double col2[] = {-10, 0, 0, 0, 10, 1, 0.5, 0};
    CHECK_STATUS(segcast_tf_create_points(NULL, op2, 6, col2, 2, -10.0, 10.0, 21, 1.0, &tf),
                 SEGCAST_OK);
    if (!tf) return;
    const double want2[] = {0.0, 1.0, 0.0, 0.5 / 3, 1.0 / 3, 0.5};
    for (size_t k = 0; k < 6; k++) CHECK_NEAR(entry(tf, k)[3], want2[k], TOL, "opacity points");
    CHECK_NEAR(entry(tf, 20)[3], 0.5, TOL, "last entry lies at point 10");
    CHECK_NEAR(entry(tf, 10)[0], 0.5, TOL, "colour midpoint r");
    CHECK_NEAR(entry(tf, 10)[1], 0.25, TOL, "colour midpoint g");
    segcast_tf_release(tf);
}

static void test_presets(void)
{
    size_t count = 0;
    while (segcast_tf_preset_name(count)) count++;
    CHECK(count == 4, "%zu presets", count);
    const char *names[] = {"mri-soft", "shepp-logan", "marschner-lobb", "noise"};
    for (size_t i = 0; i < 4 && i < count; i++)
        CHECK(strcmp(segcast_tf_preset_name(i), names[i]) == 0, "preset %zu is %s", i,
              segcast_tf_preset_name(i));
    for (size_t i = 0; i < count; i++) {
        segcast_tf *tf = NULL;
        CHECK_STATUS(segcast_tf_create_preset(NULL, segcast_tf_preset_name(i), &tf), SEGCAST_OK);
        if (!tf) continue;
        size_t k = 0;
        double lo, hi, unit;
        segcast_tf_info(tf, NULL, &k, &lo, &hi, &unit);
        CHECK(k == 256 && lo == 0.0 && hi == 255.0 && unit == 1.0, "%s shape", names[i]);
        int visible = 0;
        for (size_t e = 0; e < 4 * k; e++) {
            float x = entry(tf, 0)[e];
            CHECK(x >= 0.0f && x <= 1.0f, "%s: value %g", names[i], (double)x);
            if (e % 4 == 3 && x > 0.0f) visible = 1;
        }
        CHECK(visible && entry(tf, 0)[3] == 0.0f, "%s: background 0 must be transparent, "
              "something must be visible", names[i]);
        segcast_tf_release(tf);
    }
    segcast_tf *tf = (segcast_tf *)&count;
    CHECK_STATUS(segcast_tf_create_preset(NULL, "mri", &tf), SEGCAST_ERROR_NOT_FOUND);
    CHECK(tf == NULL, "out must be NULL on failure");
}

/* The per-render table: opacity corrected per entry, then linear
 * interpolation between entries at non-integer positions. */
static void test_classification(void)
{
    const float rgba[] = {0.0f, 0.0f, 0.0f, 0.0f,   1.0f, 0.5f, 0.0f, 0.5f,
                          0.0f, 1.0f, 1.0f, 1.0f,   0.2f, 0.2f, 0.2f, 1e-7f};
    segcast_tf *tf = NULL;
    CHECK_STATUS(segcast_tf_create_table(NULL, rgba, 4, 10.0, 40.0, 2.0, &tf), SEGCAST_OK);
    if (!tf) return;
    sc_table t;
    /* dt / unit = 0.25: alpha_k = 1 - (1 - a_k)^0.25. */
    CHECK_STATUS(sc_table_build(NULL, tf, 0.25, &t), SEGCAST_OK);
    CHECK(t.entries == 4 && t.lo == 10.0f && t.scale == 0.1f && t.last == 3.0f, "table shape");
    CHECK_NEAR(t.rgba[3], 0.0, 0, "alpha 0 stays 0");
    CHECK_NEAR(t.rgba[7], 1.0 - pow(0.5, 0.25), 1e-7, "alpha_1");
    CHECK(t.rgba[11] == 1.0f, "a = 1 gives alpha exactly 1");
    CHECK_NEAR(t.rgba[15], 0.25e-7, 1e-14, "faint alpha keeps its digits");
    CHECK(t.rgba[4] == 1.0f && t.rgba[5] == 0.5f && t.rgba[6] == 0.0f, "colour not premultiplied");
    float rgb[3];
    float alpha = sc_classify(&t, 20.0f, rgb);
    CHECK_NEAR(alpha, t.rgba[7], 0, "at an entry");
    alpha = sc_classify(&t, 25.0f, rgb); /* halfway between entries 1 and 2 */
    CHECK_NEAR(alpha, 0.5 * (t.rgba[7] + 1.0), 1e-7, "interpolated alpha");
    CHECK_NEAR(rgb[0], 0.5, 1e-7, "interpolated r");
    CHECK_NEAR(rgb[1], 0.75, 1e-7, "interpolated g");
    CHECK_NEAR(rgb[2], 0.5, 1e-7, "interpolated b");
    alpha = sc_classify(&t, 12.5f, rgb); /* a quarter into entry 0 -> 1 */
    CHECK_NEAR(alpha, 0.25 * t.rgba[7], 1e-7, "quarter alpha");
    CHECK_NEAR(rgb[0], 0.25, 1e-7, "quarter r");
    alpha = sc_classify(&t, -100.0f, rgb);
    CHECK(alpha == 0.0f && rgb[0] == 0.0f, "below lo: clamped to the first entry");
    alpha = sc_classify(&t, 1e30f, rgb);
    /* (The lookup interpolates with weight 1 there: exact to float rounding.) */
    CHECK_NEAR(alpha, t.rgba[15], 1e-7, "above hi: clamped to the last entry");
    CHECK_NEAR(rgb[0], 0.2, 1e-7, "above hi: last colour");
    alpha = sc_classify(&t, 40.0f, rgb);
    CHECK_NEAR(alpha, t.rgba[15], 1e-7, "at hi: the last entry");
    alpha = sc_classify(&t, NAN, rgb);
    CHECK(alpha == 0.0f && rgb[0] == 0.0f && rgb[1] == 0.0f && rgb[2] == 0.0f, "NaN transparent");
    sc_table_free(&t);
    CHECK(t.rgba == NULL, "freed");

    /* dt / unit = 1 leaves opacities as given. */
    CHECK_STATUS(sc_table_build(NULL, tf, 1.0, &t), SEGCAST_OK);
    CHECK_NEAR(t.rgba[7], 0.5, 1e-7, "unit step: alpha = a");
    sc_table_free(&t);
    CHECK_STATUS(sc_table_build(NULL, tf, 0.0, &t), SEGCAST_ERROR_INVALID_ARGUMENT);
    CHECK_STATUS(sc_table_build(NULL, NULL, 1.0, &t), SEGCAST_ERROR_NULL_ARGUMENT);
    segcast_tf_release(tf);
}

static void test_retain_release(void)
{
    segcast_tf *a = NULL, *b = NULL;
    CHECK_STATUS(segcast_tf_create_preset(NULL, "noise", &a), SEGCAST_OK);
    CHECK_STATUS(segcast_tf_create_preset(NULL, "noise", &b), SEGCAST_OK);
    if (!a || !b) return;
    CHECK(a->refs == 1, "a new TF holds one reference");
    CHECK(a->id != 0 && b->id != 0 && a->id != b->id, "ids %llu %llu",
          (unsigned long long)a->id, (unsigned long long)b->id);
    segcast_tf_retain(a);
    segcast_tf_retain(a);
    CHECK(a->refs == 3, "retained twice: %d", a->refs);
    segcast_tf_release(a);
    segcast_tf_release(a);
    CHECK(a->refs == 1, "released twice: %d", a->refs);
    CHECK(entry(a, 255)[3] > 0.0f, "still usable");
    segcast_tf_release(a);
    segcast_tf_release(b);
    segcast_tf_release(NULL);
    segcast_tf_retain(NULL);
}

int main(void)
{
    RUN(test_table_copied_and_queried);
    RUN(test_mri_soft_matches_scenes);
    RUN(test_points_sampling);
    RUN(test_presets);
    RUN(test_classification);
    RUN(test_retain_release);
    return TEST_SUMMARY();
}
