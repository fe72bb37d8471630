/* test_null_context.c -- segcast.h, "NULL context": every function that
 * takes a segcast_context accepts NULL for it, does the same work and
 * returns the same status as with a context; it only leaves no message.
 * Each function is called both ways, on good and on bad arguments, and the
 * results compared (images bit for bit). */
#include "check.h"
#include "segcast.h"

#include <string.h>

static segcast_context *ctx;

/* The same status with and without a context. */
#define SAME(call_with_ctx, call_without)                                        \
    do {                                                                         \
        segcast_status with_ = (call_with_ctx), without_ = (call_without);        \
        CHECK(with_ == without_, "with a context %s, with NULL %s",              \
              segcast_status_name(with_), segcast_status_name(without_));        \
    } while (0)

static uint8_t voxels[24 * 20 * 16];
static const size_t dims[3] = {24, 20, 16};
static const double spacing[3] = {1.0, 1.0, 1.5};

static segcast_volume *v; /* the volume and TF of the renders */
static segcast_tf *t;

static void test_volume(void)
{
    segcast_volume *a = NULL, *b = NULL;
    CHECK_STATUS(segcast_volume_create(NULL, voxels, SEGCAST_UINT8, dims, spacing,
                                       SEGCAST_VOLUME_COPY, &a), SEGCAST_OK);
    CHECK(a != NULL, "made");
    const double bad_spacing[3] = {1.0, -1.0, 1.0};
    SAME(segcast_volume_create(ctx, voxels, SEGCAST_UINT8, dims, bad_spacing,
                               SEGCAST_VOLUME_COPY, &b),
         segcast_volume_create(NULL, voxels, SEGCAST_UINT8, dims, bad_spacing,
                               SEGCAST_VOLUME_COPY, &b));
    CHECK(b == NULL, "no volume on failure");
    segcast_volume_release(a);
}

static void test_tf(void)
{
    segcast_tf *made = NULL;
    CHECK_STATUS(segcast_tf_create_preset(NULL, "mri-soft", &made), SEGCAST_OK);
    segcast_tf_release(made);
    made = NULL;
    SAME(segcast_tf_create_preset(ctx, "no-such", &made),
         segcast_tf_create_preset(NULL, "no-such", &made));
    const float rgba[8] = {0, 0, 0, 0, 1, 1, 1, 1};
    CHECK_STATUS(segcast_tf_create_table(NULL, rgba, 2, 0, 1, 1, &made), SEGCAST_OK);
    segcast_tf_release(made);
    made = NULL;
    SAME(segcast_tf_create_table(ctx, rgba, 2, 1, 0, 1, &made),
         segcast_tf_create_table(NULL, rgba, 2, 1, 0, 1, &made));
    const double op[4] = {0, 0, 1, 1}, col[4] = {0, 1, 1, 1};
    CHECK_STATUS(segcast_tf_create_points(NULL, op, 2, col, 1, 0, 1, 16, 1, &made), SEGCAST_OK);
    segcast_tf_release(made);
    made = NULL;
    SAME(segcast_tf_create_points(ctx, op, 2, col, 1, 0, 1, 1, 1, &made),
         segcast_tf_create_points(NULL, op, 2, col, 1, 0, 1, 1, 1, &made));
    CHECK(made == NULL, "no TF on failure");
}

static void test_camera(void)
{
    const double eye[3] = {0, -50, 0}, center[3] = {0, 0, 0}, up[3] = {0, 0, 1};
    segcast_camera *c = NULL;
    CHECK_STATUS(segcast_camera_create_orthographic(NULL, eye, center, up, 10, &c), SEGCAST_OK);
    segcast_camera_destroy(c);
    CHECK_STATUS(segcast_camera_create_perspective(NULL, eye, center, up, 30, &c), SEGCAST_OK);
    segcast_camera_destroy(c);
    CHECK_STATUS(segcast_camera_create_looking(NULL, v, "-y", "+z", 0, &c), SEGCAST_OK);
    segcast_camera_destroy(c);
    c = NULL;
    SAME(segcast_camera_create_orthographic(ctx, eye, eye, up, 10, &c),
         segcast_camera_create_orthographic(NULL, eye, eye, up, 10, &c));
    SAME(segcast_camera_create_perspective(ctx, eye, center, up, 180, &c),
         segcast_camera_create_perspective(NULL, eye, center, up, 180, &c));
    SAME(segcast_camera_create_looking(ctx, v, "-y", "-y", 0, &c),
         segcast_camera_create_looking(NULL, v, "-y", "-y", 0, &c));
    CHECK(c == NULL, "no camera on failure");
}

static void test_render(void)
{
    segcast_camera *c = NULL;
    CHECK_STATUS(segcast_camera_create_looking(ctx, v, "-y", "+z", 0, &c), SEGCAST_OK);
    if (!c) return;
    enum { W = 24, H = 20 };
    static float a[4 * W * H], b[4 * W * H];
    segcast_settings s;
    segcast_settings_default(&s);
    segcast_stats sa = SEGCAST_STATS_INIT, sb = SEGCAST_STATS_INIT;
    for (int method = SEGCAST_TRC; method <= SEGCAST_SRC_FIXED; method++) {
        s.method = (segcast_method)method;
        CHECK_STATUS(segcast_render(ctx, v, t, c, &s, W, H, a, 4 * W * H, &sa), SEGCAST_OK);
        memset(b, 0xff, sizeof b);
        CHECK_STATUS(segcast_render(NULL, v, t, c, &s, W, H, b, 4 * W * H, &sb), SEGCAST_OK);
        CHECK(memcmp(a, b, sizeof a) == 0, "method %d: the same image", method);
        CHECK(sa.samples == sb.samples && sa.composites == sb.composites &&
              sa.skipped_samples == sb.skipped_samples && sa.isa == sb.isa,
              "method %d: the same statistics", method);
    }
    SAME(segcast_render(ctx, v, t, c, &s, W, H, a, 4 * W * H - 1, NULL),
         segcast_render(NULL, v, t, c, &s, W, H, a, 4 * W * H - 1, NULL));
    SAME(segcast_render(ctx, NULL, t, c, &s, W, H, a, 4 * W * H, NULL),
         segcast_render(NULL, NULL, t, c, &s, W, H, a, 4 * W * H, NULL));
    s.step = 0.0;
    SAME(segcast_render(ctx, v, t, c, &s, W, H, a, 4 * W * H, NULL),
         segcast_render(NULL, v, t, c, &s, W, H, a, 4 * W * H, NULL));
    segcast_settings_default(&s);
    s.backend = SEGCAST_BACKEND_OPENCL;
    s.opencl_device = "no device has this name";
    SAME(segcast_render(ctx, v, t, c, &s, W, H, a, 4 * W * H, NULL),
         segcast_render(NULL, v, t, c, &s, W, H, a, 4 * W * H, NULL));
    segcast_camera_destroy(c);
}

static void test_composite(void)
{
    const float samples[6] = {10, 80, 120, 160, 200, 240};
    float a[8], b[8];
    segcast_settings s;
    segcast_settings_default(&s);
    CHECK_STATUS(segcast_composite(ctx, t, &s, samples, NULL, 2, 3, a, 8, NULL), SEGCAST_OK);
    CHECK_STATUS(segcast_composite(NULL, t, &s, samples, NULL, 2, 3, b, 8, NULL), SEGCAST_OK);
    CHECK(memcmp(a, b, sizeof a) == 0, "the same colours");
    SAME(segcast_composite(ctx, t, &s, samples, NULL, 2, 3, a, 7, NULL),
         segcast_composite(NULL, t, &s, samples, NULL, 2, 3, a, 7, NULL));
}

static void test_phantom_and_devices(void)
{
    static uint8_t a[8 * 8 * 8], b[8 * 8 * 8];
    CHECK_STATUS(segcast_phantom(ctx, "shepp-logan", 8, a, sizeof a), SEGCAST_OK);
    CHECK_STATUS(segcast_phantom(NULL, "shepp-logan", 8, b, sizeof b), SEGCAST_OK);
    CHECK(memcmp(a, b, sizeof a) == 0, "the same phantom");
    SAME(segcast_phantom(ctx, "shepp-logan", 1, a, sizeof a),
         segcast_phantom(NULL, "shepp-logan", 1, a, sizeof a));
    size_t n1 = 0, n2 = 0;
    SAME(segcast_opencl_device_count(ctx, &n1), segcast_opencl_device_count(NULL, &n2));
    CHECK(n1 == n2, "%zu vs %zu devices", n1, n2);
    char name[64];
    SAME(segcast_opencl_device_name(ctx, n1, name, sizeof name),
         segcast_opencl_device_name(NULL, n1, name, sizeof name));
}

int main(void)
{
    for (size_t i = 0; i < sizeof voxels; i++) voxels[i] = (uint8_t)((i * 37) % 251);
    if (segcast_context_create(&ctx) != SEGCAST_OK) return 1;
    if (segcast_volume_create(ctx, voxels, SEGCAST_UINT8, dims, spacing, SEGCAST_VOLUME_BORROW,
                              &v) != SEGCAST_OK ||
        segcast_tf_create_preset(ctx, "mri-soft", &t) != SEGCAST_OK)
        return 1;
    RUN(test_volume);
    RUN(test_tf);
    RUN(test_camera);
    RUN(test_render);
    RUN(test_composite);
    RUN(test_phantom_and_devices);
    segcast_tf_release(t);
    segcast_volume_release(v);
    segcast_context_destroy(ctx);
    return TEST_SUMMARY();
}
