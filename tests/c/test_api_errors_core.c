/* test_api_errors_core.c -- argument validation of the core API (context,
 * status names, transfer functions, settings, segcast_composite,
 * segcast_image_compare): each bad argument gives the documented status,
 * a message that names the argument, and no output handle. */
#include "check.h"
#include "internal.h"

#include <stdint.h>
#include <string.h>

static segcast_context *ctx;

/* The status is `want` and the context's message is non-empty and
 * contains `word` (the argument's name). */
#define EXPECT(expr, want, word)                                                   \
    do {                                                                           \
        sc_clear(ctx);                                                             \
        CHECK_STATUS((expr), (want));                                              \
        const char *m_ = segcast_last_error(ctx);                                  \
        CHECK(m_[0] != '\0' && strstr(m_, (word)) != NULL,                         \
              "message \"%s\" must name \"%s\"", m_, (word));                      \
    } while (0)

static void test_version_and_status_names(void)
{
    CHECK(strcmp(segcast_version(), SEGCAST_VERSION_STRING) == 0, "version %s", segcast_version());
    CHECK(segcast_version_number() == SEGCAST_VERSION_NUMBER, "version number");
    const char *names[] = {"SEGCAST_OK", "SEGCAST_ERROR_NULL_ARGUMENT",
        "SEGCAST_ERROR_INVALID_ARGUMENT", "SEGCAST_ERROR_LIMIT", "SEGCAST_ERROR_OUT_OF_MEMORY",
        "SEGCAST_ERROR_UNSUPPORTED", "SEGCAST_ERROR_BACKEND", "SEGCAST_ERROR_THREAD",
        "SEGCAST_ERROR_NOT_FOUND", "SEGCAST_ERROR_CANCELLED"};
    for (int s = 0; s <= 9; s++)
        CHECK(strcmp(segcast_status_name((segcast_status)s), names[s]) == 0, "status %d: %s", s,
              segcast_status_name((segcast_status)s));
    CHECK(strcmp(segcast_status_name((segcast_status)10), "SEGCAST_ERROR_UNKNOWN") == 0, "10");
    CHECK(strcmp(segcast_status_name((segcast_status)-1), "SEGCAST_ERROR_UNKNOWN") == 0, "-1");
    CHECK(strcmp(segcast_status_name((segcast_status)1000000), "SEGCAST_ERROR_UNKNOWN") == 0, "big");
}

static void test_context(void)
{
    CHECK_STATUS(segcast_context_create(NULL), SEGCAST_ERROR_NULL_ARGUMENT);
    const char *m = segcast_last_error(NULL);
    CHECK(m != NULL && m[0] != '\0', "NULL context: a fixed message");
    segcast_context_destroy(NULL);
    segcast_context *c = NULL;
    CHECK_STATUS(segcast_context_create(&c), SEGCAST_OK);
    CHECK(c && segcast_last_error(c)[0] == '\0', "a new context has no message");
    /* A failure leaves a message; a later success clears it. */
    segcast_tf *tf = NULL;
    CHECK_STATUS(segcast_tf_create_preset(c, "none", &tf), SEGCAST_ERROR_NOT_FOUND);
    CHECK(segcast_last_error(c)[0] != '\0', "message after failure");
    CHECK_STATUS(segcast_tf_create_preset(c, "mri-soft", &tf), SEGCAST_OK);
    CHECK(segcast_last_error(c)[0] == '\0', "message cleared by success");
    segcast_tf_release(tf);
    /* sc_fail: safe without context, truncates long messages. */
    CHECK_STATUS(sc_fail(NULL, SEGCAST_ERROR_LIMIT, "x %d", 1), SEGCAST_ERROR_LIMIT);
    char big[5000];
    memset(big, 'y', sizeof big - 1);
    big[sizeof big - 1] = '\0';
    CHECK_STATUS(sc_fail(c, SEGCAST_ERROR_LIMIT, "%s", big), SEGCAST_ERROR_LIMIT);
    CHECK(strlen(segcast_last_error(c)) == sizeof c->message - 1, "truncated message");
    segcast_context_destroy(c);
    CHECK(sc_next_id() < sc_next_id(), "ids increase");
    double t0 = sc_now_ms(), t1 = sc_now_ms();
    CHECK(t0 > 0.0 && t1 >= t0, "monotonic clock");
}

static void test_tf_table_errors(void)
{
    float rgba[8] = {0, 0, 0, 0, 1, 1, 1, 1};
    segcast_tf *tf = (segcast_tf *)&rgba; /* must become NULL on failure */
    EXPECT(segcast_tf_create_table(ctx, rgba, 2, 0, 1, 1, NULL), SEGCAST_ERROR_NULL_ARGUMENT, "out");
    EXPECT(segcast_tf_create_table(ctx, NULL, 2, 0, 1, 1, &tf), SEGCAST_ERROR_NULL_ARGUMENT, "rgba");
    CHECK(tf == NULL, "out NULL on failure");
    EXPECT(segcast_tf_create_table(ctx, rgba, 0, 0, 1, 1, &tf), SEGCAST_ERROR_INVALID_ARGUMENT, "entries");
    EXPECT(segcast_tf_create_table(ctx, rgba, 1, 0, 1, 1, &tf), SEGCAST_ERROR_INVALID_ARGUMENT, "entries");
    EXPECT(segcast_tf_create_table(ctx, rgba, SEGCAST_MAX_TF_ENTRIES + 1, 0, 1, 1, &tf),
           SEGCAST_ERROR_LIMIT, "entries");
    EXPECT(segcast_tf_create_table(ctx, rgba, SIZE_MAX, 0, 1, 1, &tf), SEGCAST_ERROR_LIMIT, "entries");
    EXPECT(segcast_tf_create_table(ctx, rgba, 2, NAN, 1, 1, &tf), SEGCAST_ERROR_INVALID_ARGUMENT, "lo");
    EXPECT(segcast_tf_create_table(ctx, rgba, 2, 0, INFINITY, 1, &tf), SEGCAST_ERROR_INVALID_ARGUMENT, "hi");
    EXPECT(segcast_tf_create_table(ctx, rgba, 2, 1, 1, 1, &tf), SEGCAST_ERROR_INVALID_ARGUMENT, "lo");
    EXPECT(segcast_tf_create_table(ctx, rgba, 2, 2, 1, 1, &tf), SEGCAST_ERROR_INVALID_ARGUMENT, "lo");
    EXPECT(segcast_tf_create_table(ctx, rgba, 2, -1e300, 1e300, 1, &tf),
           SEGCAST_ERROR_INVALID_ARGUMENT, "float32");
    EXPECT(segcast_tf_create_table(ctx, rgba, 2, 0, 1e-300, 1, &tf),
           SEGCAST_ERROR_INVALID_ARGUMENT, "float32");
    EXPECT(segcast_tf_create_table(ctx, rgba, 2, 0, 1, 0, &tf), SEGCAST_ERROR_INVALID_ARGUMENT, "unit");
    EXPECT(segcast_tf_create_table(ctx, rgba, 2, 0, 1, -1, &tf), SEGCAST_ERROR_INVALID_ARGUMENT, "unit");
    EXPECT(segcast_tf_create_table(ctx, rgba, 2, 0, 1, NAN, &tf), SEGCAST_ERROR_INVALID_ARGUMENT, "unit");
    EXPECT(segcast_tf_create_table(ctx, rgba, 2, 0, 1, INFINITY, &tf), SEGCAST_ERROR_INVALID_ARGUMENT, "unit");
    const float bad[] = {-0.1f, 1.1f, NAN, INFINITY};
    for (int i = 0; i < 4; i++) {
        rgba[5] = bad[i];
        EXPECT(segcast_tf_create_table(ctx, rgba, 2, 0, 1, 1, &tf), SEGCAST_ERROR_INVALID_ARGUMENT,
               "rgba[5]");
    }
    CHECK(tf == NULL, "out NULL on failure");
    CHECK_STATUS(segcast_tf_info(NULL, NULL, NULL, NULL, NULL, NULL), SEGCAST_ERROR_NULL_ARGUMENT);
}

static void test_tf_points_errors(void)
{
    double op[4] = {0, 0, 1, 1};
    double col[8] = {0, 0, 0, 0, 1, 1, 1, 1};
    segcast_tf *tf = (segcast_tf *)op;
#define POINTS(o, no, c, nc, lo, hi, k, unit, out) \
    segcast_tf_create_points(ctx, o, no, c, nc, lo, hi, k, unit, out)
    EXPECT(POINTS(op, 2, col, 2, 0, 1, 2, 1, NULL), SEGCAST_ERROR_NULL_ARGUMENT, "out");
    EXPECT(POINTS(NULL, 2, col, 2, 0, 1, 2, 1, &tf), SEGCAST_ERROR_NULL_ARGUMENT, "opacity");
    CHECK(tf == NULL, "out NULL on failure");
    EXPECT(POINTS(op, 2, NULL, 2, 0, 1, 2, 1, &tf), SEGCAST_ERROR_NULL_ARGUMENT, "color");
    EXPECT(POINTS(op, 0, col, 2, 0, 1, 2, 1, &tf), SEGCAST_ERROR_INVALID_ARGUMENT, "opacity_points");
    EXPECT(POINTS(op, 2, col, 0, 0, 1, 2, 1, &tf), SEGCAST_ERROR_INVALID_ARGUMENT, "color_points");
    EXPECT(POINTS(op, SIZE_MAX / 8, col, 2, 0, 1, 2, 1, &tf), SEGCAST_ERROR_LIMIT, "opacity_points");
    EXPECT(POINTS(op, 2, col, SIZE_MAX / 16, 0, 1, 2, 1, &tf), SEGCAST_ERROR_LIMIT, "color_points");
    EXPECT(POINTS(op, 2, col, 2, 0, 1, 1, 1, &tf), SEGCAST_ERROR_INVALID_ARGUMENT, "entries");
    EXPECT(POINTS(op, 2, col, 2, 0, 1, SEGCAST_MAX_TF_ENTRIES + 1, 1, &tf), SEGCAST_ERROR_LIMIT, "entries");
    EXPECT(POINTS(op, 2, col, 2, 1, 0, 2, 1, &tf), SEGCAST_ERROR_INVALID_ARGUMENT, "lo");
    EXPECT(POINTS(op, 2, col, 2, 0, NAN, 2, 1, &tf), SEGCAST_ERROR_INVALID_ARGUMENT, "hi");
    EXPECT(POINTS(op, 2, col, 2, 0, 1, 2, 0, &tf), SEGCAST_ERROR_INVALID_ARGUMENT, "unit");
    op[2] = 0; /* duplicate value */
    EXPECT(POINTS(op, 2, col, 2, 0, 1, 2, 1, &tf), SEGCAST_ERROR_INVALID_ARGUMENT, "increasing");
    op[2] = -1; /* unsorted */
    EXPECT(POINTS(op, 2, col, 2, 0, 1, 2, 1, &tf), SEGCAST_ERROR_INVALID_ARGUMENT, "increasing");
    op[2] = NAN;
    EXPECT(POINTS(op, 2, col, 2, 0, 1, 2, 1, &tf), SEGCAST_ERROR_INVALID_ARGUMENT, "opacity point 1");
    op[2] = 1;
    op[3] = 1.5;
    EXPECT(POINTS(op, 2, col, 2, 0, 1, 2, 1, &tf), SEGCAST_ERROR_INVALID_ARGUMENT, "opacity point 1");
    op[3] = -0.5;
    EXPECT(POINTS(op, 2, col, 2, 0, 1, 2, 1, &tf), SEGCAST_ERROR_INVALID_ARGUMENT, "opacity point 1");
    op[3] = 1;
    col[6] = NAN;
    EXPECT(POINTS(op, 2, col, 2, 0, 1, 2, 1, &tf), SEGCAST_ERROR_INVALID_ARGUMENT, "color point 1");
    col[6] = 2;
    EXPECT(POINTS(op, 2, col, 2, 0, 1, 2, 1, &tf), SEGCAST_ERROR_INVALID_ARGUMENT, "color point 1");
    col[6] = 1;
    col[4] = 0;
    EXPECT(POINTS(op, 2, col, 2, 0, 1, 2, 1, &tf), SEGCAST_ERROR_INVALID_ARGUMENT, "increasing");
    col[4] = 1;
    CHECK(tf == NULL, "out NULL on failure");
    CHECK_STATUS(POINTS(op, 2, col, 2, 0, 1, 2, 1, &tf), SEGCAST_OK);
    segcast_tf_release(tf);
#undef POINTS

    EXPECT(segcast_tf_create_preset(ctx, "mri-soft", NULL), SEGCAST_ERROR_NULL_ARGUMENT, "out");
    EXPECT(segcast_tf_create_preset(ctx, NULL, &tf), SEGCAST_ERROR_NULL_ARGUMENT, "name");
    EXPECT(segcast_tf_create_preset(ctx, "", &tf), SEGCAST_ERROR_NOT_FOUND, "name");
    EXPECT(segcast_tf_create_preset(ctx, "MRI-SOFT", &tf), SEGCAST_ERROR_NOT_FOUND, "MRI-SOFT");
    CHECK(tf == NULL, "out NULL on failure");
    CHECK(segcast_tf_preset_name(4) == NULL && segcast_tf_preset_name(SIZE_MAX) == NULL,
          "past the last preset");
}

static void test_settings_defaults(void)
{
    segcast_settings s;
    memset(&s, 0x5a, sizeof s);
    segcast_settings_default(&s);
    CHECK(s.method == SEGCAST_SRC && s.step == 0.5 && s.similarity == 3.0 && s.max_length == 3 &&
          s.gradient_similarity < 0 && s.fixed_length == 3 && s.representative == SEGCAST_REP_LAST &&
          s.early_stop == SEGCAST_DEFAULT_EARLY_STOP && s.threads == 0 && s.tile_size == 0 &&
          s.backend == SEGCAST_BACKEND_CPU && s.isa == SEGCAST_ISA_AUTO &&
          s.empty_space_skipping == 1 && s.opencl_device == NULL && s.use_region == 0,
          "documented defaults");
    for (int c = 0; c < 4; c++) CHECK(s.background[c] == 0.0f, "background 0");
    segcast_settings_default(NULL);
    CHECK_STATUS(sc_settings_check(ctx, "t", &s), SEGCAST_OK);
}

static void test_settings_errors(void)
{
    segcast_tf *tf = NULL;
    CHECK_STATUS(segcast_tf_create_preset(NULL, "mri-soft", &tf), SEGCAST_OK);
    float v[4] = {100, 100, 100, 100}, out[4];
    segcast_settings s;
#define BAD(field, value, want, word)                                              \
    do {                                                                           \
        segcast_settings_default(&s);                                              \
        s.field = value;                                                           \
        EXPECT(segcast_composite(ctx, tf, &s, v, v, 1, 4, out, 4, NULL), want, word); \
    } while (0)
    const segcast_status inv = SEGCAST_ERROR_INVALID_ARGUMENT;
    BAD(method, (segcast_method)3, inv, "method");
    BAD(method, (segcast_method)-1, inv, "method");
    BAD(step, 0.0, inv, "step");
    BAD(step, SEGCAST_MIN_STEP / 2, inv, "step");
    BAD(step, -1.0, inv, "step");
    BAD(step, NAN, inv, "step");
    BAD(step, INFINITY, inv, "step");
    BAD(similarity, -1.0, inv, "similarity");
    BAD(similarity, NAN, inv, "similarity");
    BAD(similarity, INFINITY, inv, "similarity");
    BAD(max_length, 0, inv, "max_length");
    BAD(gradient_similarity, NAN, inv, "gradient_similarity");
    BAD(gradient_similarity, -INFINITY, inv, "gradient_similarity");
    BAD(fixed_length, 0, inv, "fixed_length");
    BAD(representative, (segcast_representative)3, inv, "representative");
    BAD(early_stop, 0.0, inv, "early_stop");
    BAD(early_stop, -0.5, inv, "early_stop");
    BAD(early_stop, 1.0 + 1e-12, inv, "early_stop");
    BAD(early_stop, NAN, inv, "early_stop");
    BAD(background[0], -0.1f, inv, "background[0]");
    BAD(background[2], 1.5f, inv, "background[2]");
    BAD(background[3], NAN, inv, "background[3]");
    BAD(background[1], INFINITY, inv, "background[1]");
    BAD(threads, SEGCAST_MAX_THREADS + 1, SEGCAST_ERROR_LIMIT, "threads");
    BAD(threads, UINT32_MAX, SEGCAST_ERROR_LIMIT, "threads");
    BAD(tile_size, UINT32_MAX, SEGCAST_ERROR_LIMIT, "tile_size");
    BAD(backend, (segcast_backend)2, inv, "backend");
    BAD(isa, (segcast_isa)5, inv, "isa");
    BAD(isa, (segcast_isa)-1, inv, "isa");
#undef BAD
    /* Fixed SRC takes the first sample of each segment: a mean it would
     * ignore is refused, FIRST and the default LAST are its own rule. */
    segcast_settings_default(&s);
    s.method = SEGCAST_SRC_FIXED;
    s.representative = SEGCAST_REP_MEAN;
    EXPECT(segcast_composite(ctx, tf, &s, v, v, 1, 4, out, 4, NULL), inv, "SEGCAST_REP_MEAN");
    EXPECT(sc_settings_check(ctx, "segcast_render", &s), inv, "fixed SRC");
    s.representative = SEGCAST_REP_FIRST;
    CHECK_STATUS(segcast_composite(ctx, tf, &s, v, v, 1, 4, out, 4, NULL), SEGCAST_OK);
    s.representative = SEGCAST_REP_LAST;
    CHECK_STATUS(segcast_composite(ctx, tf, &s, v, v, 1, 4, out, 4, NULL), SEGCAST_OK);
    /* The limits themselves are valid. */
    segcast_settings_default(&s);
    s.step = SEGCAST_MIN_STEP;
    s.threads = SEGCAST_MAX_THREADS;
    s.early_stop = 1e-300;
    s.similarity = 0.0;
    s.gradient_similarity = 0.0;
    s.background[0] = 1.0f;
    s.max_length = UINT32_MAX;
    CHECK_STATUS(segcast_composite(ctx, tf, &s, v, v, 1, 4, out, 4, NULL), SEGCAST_OK);
    EXPECT(segcast_composite(ctx, tf, NULL, v, v, 1, 4, out, 4, NULL), SEGCAST_ERROR_NULL_ARGUMENT,
           "settings");
    EXPECT(sc_settings_check(ctx, "caller_name", NULL), SEGCAST_ERROR_NULL_ARGUMENT, "caller_name");
    segcast_tf_release(tf);
}

static void test_composite_errors(void)
{
    segcast_tf *tf = NULL;
    CHECK_STATUS(segcast_tf_create_preset(NULL, "mri-soft", &tf), SEGCAST_OK);
    float v[8] = {100, 100, 100, 100, 100, 100, 100, 100}, out[8];
    segcast_settings s;
    segcast_settings_default(&s);
    EXPECT(segcast_composite(ctx, NULL, &s, v, NULL, 1, 4, out, 4, NULL), SEGCAST_ERROR_NULL_ARGUMENT, "tf");
    EXPECT(segcast_composite(ctx, tf, &s, NULL, NULL, 1, 4, out, 4, NULL), SEGCAST_ERROR_NULL_ARGUMENT, "samples");
    EXPECT(segcast_composite(ctx, tf, &s, v, NULL, 1, 4, NULL, 4, NULL), SEGCAST_ERROR_NULL_ARGUMENT, "rgba");
    EXPECT(segcast_composite(ctx, tf, &s, v, NULL, 2, 4, out, 7, NULL), SEGCAST_ERROR_INVALID_ARGUMENT,
           "rgba_floats");
    EXPECT(segcast_composite(ctx, tf, &s, v, NULL, 1, 4, out, 0, NULL), SEGCAST_ERROR_INVALID_ARGUMENT,
           "rgba_floats");
    EXPECT(segcast_composite(ctx, tf, &s, v, NULL, SIZE_MAX / 2, 4, out, 8, NULL), SEGCAST_ERROR_LIMIT,
           "samples_per_ray");
    EXPECT(segcast_composite(ctx, tf, &s, v, NULL, SIZE_MAX / 2, 1, out, 8, NULL), SEGCAST_ERROR_LIMIT,
           "rays");
    s.gradient_similarity = 2.0;
    EXPECT(segcast_composite(ctx, tf, &s, v, NULL, 1, 4, out, 4, NULL), SEGCAST_ERROR_NULL_ARGUMENT,
           "gradients");
    s.method = SEGCAST_TRC; /* required whenever G >= 0 */
    EXPECT(segcast_composite(ctx, tf, &s, v, NULL, 1, 4, out, 4, NULL), SEGCAST_ERROR_NULL_ARGUMENT,
           "gradients");
    /* Zero rays or zero samples are valid; a NULL context is allowed. */
    segcast_settings_default(&s);
    CHECK_STATUS(segcast_composite(ctx, tf, &s, v, NULL, 0, 4, out, 0, NULL), SEGCAST_OK);
    CHECK(segcast_last_error(ctx)[0] == '\0', "success clears the message");
    CHECK_STATUS(segcast_composite(NULL, tf, &s, v, NULL, 2, 0, out, 8, NULL), SEGCAST_OK);
    CHECK_STATUS(segcast_composite(NULL, NULL, &s, v, NULL, 2, 0, out, 8, NULL),
                 SEGCAST_ERROR_NULL_ARGUMENT);
    segcast_tf_release(tf);

    sc_table t;
    EXPECT(sc_table_build(ctx, NULL, 1.0, &t), SEGCAST_ERROR_NULL_ARGUMENT, "tf");
    CHECK(t.rgba == NULL, "no table on failure");
}

static void test_image_compare(void)
{
    float a[8] = {0.5f, 0.25f, 0.0f, 1.0f, 0.0f, 0.0f, 0.0f, 0.0f};
    float b[8] = {0.5f, 0.25f, 0.0f, 0.0f, 0.3f, 0.0f, 0.4f, 1.0f};
    double rmse = -1, psnr = -1, max_err = -1;
    CHECK_STATUS(segcast_image_compare(a, a, 2, 1, &rmse, &psnr, &max_err), SEGCAST_OK);
    CHECK(rmse == 0.0 && isinf(psnr) && psnr > 0 && max_err == 0.0, "equal images");
    /* Alpha is not compared; RGB differences 0.3 and 0.4 over 6 channels. */
    CHECK_STATUS(segcast_image_compare(a, b, 2, 1, &rmse, &psnr, &max_err), SEGCAST_OK);
    double want = sqrt((0.09 + 0.16) / 6.0);
    CHECK_NEAR(rmse, want, 1e-7, "rmse");
    CHECK_NEAR(psnr, 20.0 * log10(1.0 / want), 1e-5, "psnr");
    CHECK_NEAR(max_err, 0.4, 1e-7, "max error");
    CHECK_STATUS(segcast_image_compare(a, b, 1, 2, NULL, NULL, NULL), SEGCAST_OK);
    CHECK_STATUS(segcast_image_compare(NULL, b, 2, 1, &rmse, NULL, NULL), SEGCAST_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(segcast_image_compare(a, NULL, 2, 1, &rmse, NULL, NULL), SEGCAST_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(segcast_image_compare(a, b, 0, 1, &rmse, NULL, NULL), SEGCAST_ERROR_INVALID_ARGUMENT);
    CHECK_STATUS(segcast_image_compare(a, b, 2, 0, &rmse, NULL, NULL), SEGCAST_ERROR_INVALID_ARGUMENT);
    CHECK_STATUS(segcast_image_compare(a, b, SIZE_MAX, 2, &rmse, NULL, NULL), SEGCAST_ERROR_LIMIT);
    CHECK_STATUS(segcast_image_compare(a, b, SIZE_MAX / 4, 2, &rmse, NULL, NULL), SEGCAST_ERROR_LIMIT);
    b[0] = NAN;
    CHECK_STATUS(segcast_image_compare(a, b, 2, 1, &rmse, &psnr, &max_err), SEGCAST_OK);
    CHECK(isnan(rmse) && isnan(max_err), "a NaN channel is not hidden");
}

int main(void)
{
    if (segcast_context_create(&ctx) != SEGCAST_OK) return 1;
    RUN(test_version_and_status_names);
    RUN(test_context);
    RUN(test_tf_table_errors);
    RUN(test_tf_points_errors);
    RUN(test_settings_defaults);
    RUN(test_settings_errors);
    RUN(test_composite_errors);
    RUN(test_image_compare);
    segcast_context_destroy(ctx);
    return TEST_SUMMARY();
}
