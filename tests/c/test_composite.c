/* test_composite.c -- segcast_composite: TRC (eq. 2), adaptive SRC and
 * fixed SRC (eq. 7-9) on sample values given directly, against closed forms
 * and hand-computed cases; early termination, representatives, the G
 * criterion, NaN samples, the background and the work counters. */
#include "check.h"
#include "internal.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* A TF from K entries given as r, g, b, a. */
static segcast_tf *make_tf(const float *rgba, size_t entries, double lo, double hi, double unit)
{
    segcast_tf *tf = NULL;
    segcast_status st = segcast_tf_create_table(NULL, rgba, entries, lo, hi, unit, &tf);
    CHECK(st == SEGCAST_OK, "make_tf: %s", segcast_status_name(st));
    return tf;
}

/* A TF with the same entry everywhere over [0, 255]. */
static segcast_tf *constant_tf(float r, float g, float b, float a, double unit)
{
    float e[8] = {r, g, b, a, r, g, b, a};
    return make_tf(e, 2, 0.0, 255.0, unit);
}

/* alpha(v) = v / 100 on [0, 100], colour red at 0 to blue at 100. */
static segcast_tf *ramp_tf(void)
{
    const float e[8] = {1, 0, 0, 0, 0, 0, 1, 1};
    return make_tf(e, 2, 0.0, 100.0, 1.0);
}

static segcast_settings settings_for(segcast_method method, double step)
{
    segcast_settings s;
    segcast_settings_default(&s);
    s.method = method;
    s.step = step;
    /* The exact mode: these tests compare SRC's closed forms with TRC,
     * which early termination would cut at different samples. */
    s.early_stop = 1.0;
    return s;
}

static segcast_status run(const segcast_tf *tf, const segcast_settings *s, const float *v,
                          const float *g, size_t rays, size_t n, float *out, segcast_stats *st)
{
    segcast_context *ctx = NULL;
    segcast_context_create(&ctx);
    segcast_status r = segcast_composite(ctx, tf, s, v, g, rays, n, out, 4 * rays, st);
    segcast_context_destroy(ctx);
    return r;
}

static uint64_t rng = 88172645463325252ull;
static double uniform01(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (double)(rng >> 11) * 0x1p-53;
}

#define RAYS 16
#define SPR 300

static void test_src_m1_is_trc(void)
{
    segcast_tf *tf = NULL;
    CHECK_STATUS(segcast_tf_create_preset(NULL, "mri-soft", &tf), SEGCAST_OK);
    if (!tf) return;
    float *v = malloc(sizeof(float) * RAYS * SPR);
    float trc[4 * RAYS], src[4 * RAYS];
    for (size_t i = 0; i < RAYS * SPR; i++) v[i] = (float)(255.0 * uniform01());
    segcast_settings s = settings_for(SEGCAST_TRC, 0.5);
    segcast_stats st_trc = SEGCAST_STATS_INIT, st_src = SEGCAST_STATS_INIT;
    CHECK_STATUS(run(tf, &s, v, NULL, RAYS, SPR, trc, &st_trc), SEGCAST_OK);
    s.method = SEGCAST_SRC;
    s.max_length = 1;
    s.similarity = 255.0; /* every sample "similar": only M = 1 splits */
    CHECK_STATUS(run(tf, &s, v, NULL, RAYS, SPR, src, &st_src), SEGCAST_OK);
    CHECK(memcmp(trc, src, sizeof trc) == 0, "SRC with M = 1 must be TRC bit for bit");
    CHECK(st_trc.composites == st_src.composites && st_trc.samples == st_src.samples &&
          st_trc.tf_lookups == st_src.tf_lookups, "same work");
    /* early_stop 1 may stop some rays (at A = 1): the same ones. */
    CHECK(st_trc.terminated_rays == st_src.terminated_rays, "same terminations");
    free(v);
    segcast_tf_release(tf);
}

/* Runs of exactly equal values, separated by jumps larger than S, with
 * runs no longer than M: each run is one segment, composited in closed form. */
static void test_src_equal_runs_match_trc(void)
{
    segcast_tf *tf = NULL;
    CHECK_STATUS(segcast_tf_create_preset(NULL, "mri-soft", &tf), SEGCAST_OK);
    if (!tf) return;
    float *v = malloc(sizeof(float) * RAYS * SPR);
    for (size_t r = 0; r < RAYS; r++) {
        size_t i = 0;
        float value = 60.0f;
        while (i < SPR) {
            size_t len = 1 + (size_t)(8.0 * uniform01()); /* 1..8 <= M */
            /* A fresh value at least 10 > S away from the last one. */
            value = 60.0f + fmodf(value - 60.0f + 10.0f + (float)(floor(150.0 * uniform01())), 170.0f);
            for (size_t j = 0; j < len && i < SPR; j++) v[r * SPR + i++] = value;
        }
    }
    /* Make neighbouring runs distinguishable: values differ by >= 10. */
    for (size_t r = 0; r < RAYS; r++)
        for (size_t i = 1; i < SPR; i++) {
            float d = fabsf(v[r * SPR + i] - v[r * SPR + i - 1]);
            if (d != 0.0f && d <= 3.0f) v[r * SPR + i] = v[r * SPR + i - 1]; /* merge */
        }
    float trc[4 * RAYS], src[4 * RAYS];
    segcast_settings s = settings_for(SEGCAST_TRC, 0.25);
    segcast_stats st_trc = SEGCAST_STATS_INIT, st_src = SEGCAST_STATS_INIT;
    CHECK_STATUS(run(tf, &s, v, NULL, RAYS, SPR, trc, &st_trc), SEGCAST_OK);
    s.method = SEGCAST_SRC;
    s.similarity = 3.0;
    s.max_length = 8;
    for (int rep = SEGCAST_REP_LAST; rep <= SEGCAST_REP_MEAN; rep++) {
        s.representative = (segcast_representative)rep;
        CHECK_STATUS(run(tf, &s, v, NULL, RAYS, SPR, src, &st_src), SEGCAST_OK);
        for (size_t i = 0; i < 4 * RAYS; i++) CHECK_NEAR(src[i], trc[i], 1e-6, "SRC vs TRC");
        CHECK(st_src.composites < st_trc.composites / 2, "SRC merged: %llu vs %llu composites",
              (unsigned long long)st_src.composites, (unsigned long long)st_trc.composites);
    }
    free(v);
    segcast_tf_release(tf);
}

/* Entries whose opacities 1 - 2^-k make every corrected opacity below
 * exactly representable: alpha = 1 - (1 - a)^m = 1 - 2^-km. */
static void test_fixed_equals_trc_at_n_dt(void)
{
    const float e[] = {0.2f, 0.4f, 0.6f, 0.0f,
                       1.0f, 0.5f, 0.25f, 0.5f,
                       0.0f, 1.0f, 0.5f, 0.75f,
                       0.3f, 0.3f, 0.9f, 1.0f - 0x1p-6f};
    segcast_tf *tf = make_tf(e, 4, 0.0, 3.0, 1.0);
    if (!tf) return;
    const uint32_t n = 4;
    const size_t segs = 40, N = segs * n;
    float *v = malloc(sizeof(float) * RAYS * N), *every = malloc(sizeof(float) * RAYS * segs);
    for (size_t r = 0; r < RAYS; r++)
        for (size_t i = 0; i < N; i++) {
            /* Segment starts take entry values 0..3 (exact lookups, mostly
             * faint so rays do not stop at once); other samples anything. */
            float x = i % n == 0 ? (float)(uniform01() < 0.9 ? (int)(3.0 * uniform01()) : 3)
                                 : (float)(3.0 * uniform01());
            v[r * N + i] = x;
            if (i % n == 0) every[r * segs + i / n] = x;
        }
    float fixed[4 * RAYS], trc[4 * RAYS];
    segcast_settings s = settings_for(SEGCAST_SRC_FIXED, 1.0);
    s.fixed_length = n;
    segcast_stats st_fixed = SEGCAST_STATS_INIT, st_trc = SEGCAST_STATS_INIT;
    CHECK_STATUS(run(tf, &s, v, NULL, RAYS, N, fixed, &st_fixed), SEGCAST_OK);
    s = settings_for(SEGCAST_TRC, (double)n);
    CHECK_STATUS(run(tf, &s, every, NULL, RAYS, segs, trc, &st_trc), SEGCAST_OK);
    for (size_t i = 0; i < 4 * RAYS; i++)
        CHECK(fixed[i] == trc[i], "fixed SRC n = 4 vs TRC at 4 dt, float %zu: %.9g vs %.9g", i,
              (double)fixed[i], (double)trc[i]);
    CHECK(st_fixed.samples == st_trc.samples && st_fixed.composites == st_trc.composites &&
          st_fixed.tf_lookups == st_trc.tf_lookups, "fixed SRC reads one sample per segment");
    free(v);
    free(every);

    /* The last segment is shorter: 7 samples, n = 3 -> lengths 3, 3, 1.
     * Only sample 6 is visible (a = 0.5): the result is 0.5, not 0.875. */
    const float w[7] = {0.0f, 3.0f, 3.0f, 0.0f, 3.0f, 3.0f, 1.0f};
    float out[4];
    segcast_stats st = SEGCAST_STATS_INIT;
    s = settings_for(SEGCAST_SRC_FIXED, 1.0);
    s.fixed_length = 3;
    CHECK_STATUS(run(tf, &s, w, NULL, 1, 7, out, &st), SEGCAST_OK);
    CHECK_NEAR(out[3], 0.5, 1e-7, "last segment of length 1");
    CHECK_NEAR(out[0], 0.5, 1e-7, "its colour, premultiplied");
    CHECK(st.samples == 3 && st.composites == 3, "3 segments read: %llu",
          (unsigned long long)st.samples);
    /* A full segment of 3 at a = 0.5: 1 - 0.5^3. */
    const float w2[3] = {1.0f, 0.0f, 0.0f};
    CHECK_STATUS(run(tf, &s, w2, NULL, 1, 3, out, &st), SEGCAST_OK);
    CHECK_NEAR(out[3], 0.875, 1e-7, "segment of 3");
    segcast_tf_release(tf);
}

/* A homogeneous medium: opacity 1 - (1 - a)^(L / unit) over path length L,
 * whatever the method, step and unit. */
static void test_homogeneous_path(void)
{
    const double unit = 2.0, a = 0.3;
    segcast_tf *tf = constant_tf(0.2f, 0.6f, 1.0f, (float)a, unit);
    if (!tf) return;
    const double steps[] = {0.37, 0.1, 1.0};
    for (size_t k = 0; k < 3; k++) {
        const size_t N = 60;
        float v[60];
        for (size_t i = 0; i < N; i++) v[i] = 100.0f;
        /* Each sample stands for dt = step * unit of path. */
        double want = 1.0 - pow(1.0 - (double)(float)a, N * steps[k]);
        for (int m = SEGCAST_TRC; m <= SEGCAST_SRC_FIXED; m++) {
            segcast_settings s = settings_for((segcast_method)m, steps[k]);
            s.fixed_length = 5;
            float out[4];
            CHECK_STATUS(run(tf, &s, v, NULL, 1, N, out, NULL), SEGCAST_OK);
            CHECK_NEAR(out[3], want, 1e-5, "homogeneous opacity");
            CHECK_NEAR(out[0], 0.2 * want, 1e-5, "homogeneous colour r");
            CHECK_NEAR(out[2], 1.0 * want, 1e-5, "homogeneous colour b");
        }
    }
    segcast_tf_release(tf);
}

/* 1e5 samples of corrected opacity 1e-6: 1 - (1 - 1e-6)^1e5 = 0.0951626. */
static void test_faint_long_ray(void)
{
    const double step = 0.5, alpha = 1e-6;
    /* 1 - (1 - a)^step = alpha  <=>  a = 1 - (1 - alpha)^(1 / step). */
    double a = -expm1(log1p(-alpha) / step);
    segcast_tf *tf = constant_tf(1.0f, 0.5f, 0.25f, (float)a, 1.0);
    if (!tf) return;
    const size_t N = 100000;
    float *v = malloc(sizeof(float) * N);
    for (size_t i = 0; i < N; i++) v[i] = 7.0f;
    double want = -expm1((double)N * log1p(-alpha));
    for (int m = SEGCAST_TRC; m <= SEGCAST_SRC_FIXED; m++) {
        segcast_settings s = settings_for((segcast_method)m, step);
        s.similarity = 0.0;
        float out[4];
        segcast_stats st = SEGCAST_STATS_INIT;
        CHECK_STATUS(run(tf, &s, v, NULL, 1, N, out, &st), SEGCAST_OK);
        CHECK_NEAR(out[3], want, 1e-5, "1e5 faint samples: opacity");
        CHECK_NEAR(out[1], 0.5 * want, 1e-5, "1e5 faint samples: colour");
        CHECK(st.terminated_rays == 0, "no termination");
    }
    free(v);
    segcast_tf_release(tf);
}

/* An opaque sample ends the ray: nothing behind it is read or counts. */
static void test_opaque_sample_stops(void)
{
    segcast_tf *tf = ramp_tf(); /* alpha(100) = 1 */
    if (!tf) return;
    float v[10] = {20, 30, 40, 100, 50, 60, 70, 80, 90, 10};
    float w[10] = {20, 30, 40, 100, 0, 100, 0, 0, 0, 0};
    for (int m = SEGCAST_TRC; m <= SEGCAST_SRC; m++) {
        segcast_settings s = settings_for((segcast_method)m, 1.0);
        s.similarity = 0.0; /* SRC: every sample its own segment here */
        float out_v[4], out_w[4], out_cut[4];
        segcast_stats st = SEGCAST_STATS_INIT, st_cut = SEGCAST_STATS_INIT;
        CHECK_STATUS(run(tf, &s, v, NULL, 1, 10, out_v, &st), SEGCAST_OK);
        CHECK_STATUS(run(tf, &s, w, NULL, 1, 10, out_w, NULL), SEGCAST_OK);
        CHECK_STATUS(run(tf, &s, v, NULL, 1, 4, out_cut, &st_cut), SEGCAST_OK);
        CHECK(memcmp(out_v, out_w, sizeof out_v) == 0, "values behind the opaque one matter");
        CHECK(memcmp(out_v, out_cut, sizeof out_v) == 0, "same as the ray cut after it");
        CHECK(out_v[3] == 1.0f, "opaque: A = 1, got %.9g", (double)out_v[3]);
        /* Adaptive SRC reads one sample more: the one that closes the
         * opaque sample's segment (S = 0: 50 differs from 100). */
        uint64_t read = m == SEGCAST_SRC ? 5 : 4;
        CHECK(st.samples == read && st.composites == 4 && st.terminated_rays == 1,
              "method %d: read %llu samples, %llu composites, %llu stopped", m,
              (unsigned long long)st.samples, (unsigned long long)st.composites,
              (unsigned long long)st.terminated_rays);
    }
    segcast_tf_release(tf);
}

static void test_early_stop_threshold(void)
{
    /* a = 0.25 keeps every A exact in binary: A_k = 1 - 0.75^k = 0.25,
     * 0.4375, 0.578125, 0.68359375, ... */
    segcast_tf *tf = constant_tf(1, 1, 1, 0.25f, 1.0);
    if (!tf) return;
    float v[20];
    for (int i = 0; i < 20; i++) v[i] = 5.0f;
    float out[4];
    segcast_stats st = SEGCAST_STATS_INIT;
    segcast_settings s = settings_for(SEGCAST_TRC, 1.0);
    s.early_stop = 0.5;
    CHECK_STATUS(run(tf, &s, v, NULL, 1, 20, out, &st), SEGCAST_OK);
    CHECK(out[3] == 0.578125f, "stopped after 3 samples: %.9g", (double)out[3]);
    CHECK(st.samples == 3 && st.composites == 3 && st.terminated_rays == 1, "TRC stop counts");
    /* A >= early_stop: reaching it exactly stops; just above does not. */
    s.early_stop = 0.578125;
    CHECK_STATUS(run(tf, &s, v, NULL, 1, 20, out, &st), SEGCAST_OK);
    CHECK(st.samples == 3, "threshold A_3 exactly: %llu samples", (unsigned long long)st.samples);
    s.early_stop = nextafter(0.578125, 1.0);
    CHECK_STATUS(run(tf, &s, v, NULL, 1, 20, out, &st), SEGCAST_OK);
    CHECK(st.samples == 4 && out[3] == 0.68359375f, "threshold just above A_3: %llu samples",
          (unsigned long long)st.samples);
    /* early_stop 1: never reached by faint samples. */
    s.early_stop = 1.0;
    CHECK_STATUS(run(tf, &s, v, NULL, 1, 20, out, &st), SEGCAST_OK);
    CHECK(st.samples == 20 && st.terminated_rays == 0, "early_stop 1: all samples");
    /* SRC, M = 3: segments of 3; A = 0.578125 after the first. */
    s = settings_for(SEGCAST_SRC, 1.0);
    s.early_stop = 0.5;
    CHECK_STATUS(run(tf, &s, v, NULL, 1, 20, out, &st), SEGCAST_OK);
    CHECK_NEAR(out[3], 0.578125, 1e-7, "SRC stopped after 1 segment");
    CHECK(st.samples == 3 && st.composites == 1 && st.terminated_rays == 1, "SRC stop counts");
    s.early_stop = 0.6;
    CHECK_STATUS(run(tf, &s, v, NULL, 1, 20, out, &st), SEGCAST_OK);
    CHECK_NEAR(out[3], 1.0 - pow(0.75, 6), 1e-7, "SRC stopped after 2 segments");
    CHECK(st.samples == 6 && st.composites == 2, "SRC stop counts, 2 segments");
    /* Fixed, n = 2: 0.4375, 0.68359375 -> 2 segments, 2 samples read. */
    s = settings_for(SEGCAST_SRC_FIXED, 1.0);
    s.fixed_length = 2;
    s.early_stop = 0.5;
    CHECK_STATUS(run(tf, &s, v, NULL, 1, 20, out, &st), SEGCAST_OK);
    CHECK_NEAR(out[3], 0.68359375, 1e-7, "fixed stopped after 2 segments");
    CHECK(st.samples == 2 && st.composites == 2 && st.terminated_rays == 1, "fixed stop counts");
    segcast_tf_release(tf);
}

/* One segment of 10, 11, 15 (S = 5, M = 3) on alpha(v) = v / 100, colour
 * (1 - v/100, 0, v/100): SA = 1 - (1 - alpha(rep))^3. */
static void test_representatives(void)
{
    segcast_tf *tf = ramp_tf();
    if (!tf) return;
    const float v[3] = {10, 11, 15};
    const double rep_value[3] = {15, 10, 12}; /* LAST, FIRST, MEAN */
    for (int rep = 0; rep < 3; rep++) {
        segcast_settings s = settings_for(SEGCAST_SRC, 1.0);
        s.similarity = 5.0;
        s.representative = (segcast_representative)rep;
        float out[4];
        segcast_stats st = SEGCAST_STATS_INIT;
        CHECK_STATUS(run(tf, &s, v, NULL, 1, 3, out, &st), SEGCAST_OK);
        double x = rep_value[rep] / 100.0, sa = 1.0 - pow(1.0 - x, 3);
        CHECK_NEAR(out[3], sa, 1e-6, "representative: opacity");
        CHECK_NEAR(out[0], (1.0 - x) * sa, 1e-6, "representative: red");
        CHECK_NEAR(out[1], 0.0, 0, "representative: green");
        CHECK_NEAR(out[2], x * sa, 1e-6, "representative: blue");
        CHECK(st.composites == 1 && st.tf_lookups == 1 && st.samples == 3, "one segment");
    }
    /* 10, 11, 16: 16 is > S = 5 from V = 10, so two segments {10, 11}, {16}. */
    const float w[3] = {10, 11, 16};
    segcast_settings s = settings_for(SEGCAST_SRC, 1.0);
    s.similarity = 5.0;
    float out[4];
    segcast_stats st = SEGCAST_STATS_INIT;
    CHECK_STATUS(run(tf, &s, w, NULL, 1, 3, out, &st), SEGCAST_OK);
    double sa1 = 1.0 - pow(0.89, 2), sa2 = 0.16;
    CHECK_NEAR(out[3], sa1 + (1.0 - sa1) * sa2, 1e-6, "two segments: opacity");
    CHECK_NEAR(out[2], 0.11 * sa1 + (1.0 - sa1) * 0.16 * sa2, 1e-6, "two segments: blue");
    CHECK(st.composites == 2, "two segments");
    segcast_tf_release(tf);
}

static void test_gradient_criterion(void)
{
    segcast_tf *tf = ramp_tf();
    if (!tf) return;
    const float v[4] = {30, 30, 30, 30};
    const float g[4] = {0.0f, 1.0f, 5.0f, 5.5f};
    segcast_settings s = settings_for(SEGCAST_SRC, 1.0);
    s.max_length = 10;
    s.gradient_similarity = 2.0;
    float out[4], out_nog[4];
    segcast_stats st = SEGCAST_STATS_INIT;
    CHECK_STATUS(run(tf, &s, v, g, 1, 4, out, &st), SEGCAST_OK);
    CHECK(st.composites == 2, "G = 2 splits {0, 1} | {5, 5.5}: %llu composites",
          (unsigned long long)st.composites);
    CHECK(st.gradient_samples == 0, "no trilinear gradient samples in composite");
    CHECK_NEAR(out[3], 1.0 - pow(0.7, 4), 1e-6, "same medium, same opacity");
    s.gradient_similarity = 0.6;
    CHECK_STATUS(run(tf, &s, v, g, 1, 4, out, &st), SEGCAST_OK);
    CHECK(st.composites == 3, "G = 0.6: {0} {1} {5, 5.5}: %llu", (unsigned long long)st.composites);
    s.gradient_similarity = 0.0;
    CHECK_STATUS(run(tf, &s, v, g, 1, 4, out, &st), SEGCAST_OK);
    CHECK(st.composites == 4, "G = 0: all split: %llu", (unsigned long long)st.composites);
    s.gradient_similarity = -1.0;
    CHECK_STATUS(run(tf, &s, v, g, 1, 4, out_nog, &st), SEGCAST_OK);
    CHECK(st.composites == 1, "without G: one segment");
    CHECK_STATUS(run(tf, &s, v, NULL, 1, 4, out_nog, &st), SEGCAST_OK);
    s.gradient_similarity = 2.0;
    CHECK_STATUS(run(tf, &s, v, NULL, 1, 4, out, &st), SEGCAST_ERROR_NULL_ARGUMENT);
    segcast_tf_release(tf);
}

static void test_nan_transparent(void)
{
    segcast_tf *tf = ramp_tf();
    if (!tf) return;
    const float with_nan[5] = {NAN, 40, NAN, NAN, 70};
    const float without[2] = {40, 70};
    float a[4], b[4];
    segcast_settings s = settings_for(SEGCAST_TRC, 1.0);
    CHECK_STATUS(run(tf, &s, with_nan, NULL, 1, 5, a, NULL), SEGCAST_OK);
    CHECK_STATUS(run(tf, &s, without, NULL, 1, 2, b, NULL), SEGCAST_OK);
    CHECK(memcmp(a, b, sizeof a) == 0, "TRC: NaN samples add nothing");
    for (int m = SEGCAST_SRC; m <= SEGCAST_SRC_FIXED; m++) {
        s = settings_for((segcast_method)m, 1.0);
        s.fixed_length = 1;
        CHECK_STATUS(run(tf, &s, with_nan, NULL, 1, 5, a, NULL), SEGCAST_OK);
        for (int c = 0; c < 4; c++) CHECK_NEAR(a[c], b[c], 1e-6, "NaN transparent");
    }
    const float all_nan[3] = {NAN, NAN, NAN};
    s = settings_for(SEGCAST_SRC, 1.0);
    s.background[0] = 0.25f;
    CHECK_STATUS(run(tf, &s, all_nan, NULL, 1, 3, a, NULL), SEGCAST_OK);
    CHECK(a[0] == 0.25f && a[1] == 0.0f && a[3] == 0.0f, "all NaN: the background");
    segcast_tf_release(tf);
}

static void test_background(void)
{
    segcast_tf *tf = ramp_tf();
    if (!tf) return;
    segcast_settings s = settings_for(SEGCAST_TRC, 1.0);
    const float bg[4] = {0.1f, 0.2f, 0.3f, 0.5f};
    memcpy(s.background, bg, sizeof bg);
    const float v[2] = {50, 0};
    float out[8];
    /* Two rays of one sample each: alpha 0.5 colour (0.5, 0, 0.5), and 0. */
    CHECK_STATUS(run(tf, &s, v, NULL, 2, 1, out, NULL), SEGCAST_OK);
    CHECK_NEAR(out[0], 0.25 + 0.5 * 0.1, 1e-7, "over bg: r");
    CHECK_NEAR(out[1], 0.5 * 0.2, 1e-7, "over bg: g");
    CHECK_NEAR(out[2], 0.25 + 0.5 * 0.3, 1e-7, "over bg: b");
    CHECK_NEAR(out[3], 0.5 + 0.5 * 0.5, 1e-7, "over bg: a");
    CHECK(memcmp(out + 4, bg, sizeof bg) == 0, "a transparent ray is the background");
    /* No samples at all. */
    CHECK_STATUS(run(tf, &s, v, NULL, 2, 0, out, NULL), SEGCAST_OK);
    CHECK(memcmp(out, bg, sizeof bg) == 0 && memcmp(out + 4, bg, sizeof bg) == 0,
          "empty rays are the background");
    segcast_tf_release(tf);
}

static void test_stats_exact(void)
{
    segcast_tf *tf = ramp_tf();
    if (!tf) return;
    const float v[18] = {10, 10, 10, 10, 10, 10,
                         10, 20, 30, 40, 50, 60,
                         10, 11, 20, 21, 22, 90};
    segcast_stats st = SEGCAST_STATS_INIT;
    float out[12];
    segcast_settings s = settings_for(SEGCAST_TRC, 1.0);
    memset(&st, 0xff, sizeof st);
    CHECK_STATUS(run(tf, &s, v, NULL, 3, 6, out, &st), SEGCAST_OK);
    CHECK(st.rays == 3 && st.samples == 18 && st.tf_lookups == 18 && st.composites == 18 &&
          st.terminated_rays == 0 && st.gradient_samples == 0 && st.skipped_samples == 0,
          "TRC counts");
    CHECK(st.backend == SEGCAST_BACKEND_CPU && st.isa == SEGCAST_ISA_SCALAR && st.threads == 1 &&
          strcmp(st.device, "cpu") == 0, "TRC identity");
    CHECK(st.render_ms >= 0.0 && st.render_ms < 1e4 && st.setup_ms >= 0.0, "times");
    /* SRC, S = 3, M = 3: {10,10,10}{10,10,10} | 6 singles | {10,11}{20,21,22}{90}. */
    s = settings_for(SEGCAST_SRC, 1.0);
    CHECK_STATUS(run(tf, &s, v, NULL, 3, 6, out, &st), SEGCAST_OK);
    CHECK(st.rays == 3 && st.samples == 18 && st.tf_lookups == 11 && st.composites == 11 &&
          st.terminated_rays == 0, "SRC counts: %llu lookups, %llu composites",
          (unsigned long long)st.tf_lookups, (unsigned long long)st.composites);
    /* Fixed n = 4: segments of 4 and 2 per ray, one sample read each. */
    s = settings_for(SEGCAST_SRC_FIXED, 1.0);
    s.fixed_length = 4;
    CHECK_STATUS(run(tf, &s, v, NULL, 3, 6, out, &st), SEGCAST_OK);
    CHECK(st.rays == 3 && st.samples == 6 && st.tf_lookups == 6 && st.composites == 6,
          "fixed counts: %llu samples", (unsigned long long)st.samples);
    /* A ray that stops: the opaque 100 at index 2 of the second ray. */
    const float w[12] = {10, 20, 30, 40, 50, 60, 10, 20, 100, 40, 50, 60};
    s = settings_for(SEGCAST_TRC, 1.0);
    CHECK_STATUS(run(tf, &s, w, NULL, 2, 6, out, &st), SEGCAST_OK);
    CHECK(st.rays == 2 && st.samples == 9 && st.composites == 9 && st.terminated_rays == 1,
          "terminated counts: %llu samples", (unsigned long long)st.samples);
    segcast_tf_release(tf);
}

int main(void)
{
    RUN(test_src_m1_is_trc);
    RUN(test_src_equal_runs_match_trc);
    RUN(test_fixed_equals_trc_at_n_dt);
    RUN(test_homogeneous_path);
    RUN(test_faint_long_ray);
    RUN(test_opaque_sample_stops);
    RUN(test_early_stop_threshold);
    RUN(test_representatives);
    RUN(test_gradient_criterion);
    RUN(test_nan_transparent);
    RUN(test_background);
    RUN(test_stats_exact);
    return TEST_SUMMARY();
}
