/* test_api_errors_render.c -- every volume, camera, render, phantom and
 * ISA function given NULL, zero, negative, huge, NaN or inconsistent
 * arguments returns the documented status, leaves a message naming the
 * function, sets *out to NULL, and creates nothing. */
#include "check.h"
#include "segcast.h"

#include <stdlib.h>
#include <string.h>

static segcast_context *ctx;

/* The call fails with `want`, and the message names `fn`. */
#define CHECK_FAILS(expr, want, fn)                                            \
    do {                                                                       \
        segcast_status got_ = (expr);                                          \
        CHECK(got_ == (want), "%s: got %s, want %s", #expr,                    \
              segcast_status_name(got_), segcast_status_name(want));           \
        CHECK(strstr(segcast_last_error(ctx), (fn)) != NULL,                  \
              "%s: message \"%s\" does not name %s", #expr,                    \
              segcast_last_error(ctx), (fn));                                  \
    } while (0)

/* A non-NULL pointer value that must be overwritten with NULL. */
#define POISON ((void *)&poison_target)
static int poison_target;

static const uint8_t voxels[4 * 3 * 2] = {0};
static const size_t good_dims[3] = {4, 3, 2};
static const double unit_spacing[3] = {1, 1, 1};

static void test_dtype_size(void)
{
    CHECK(segcast_dtype_size(SEGCAST_UINT8) == 1, "uint8");
    CHECK(segcast_dtype_size(SEGCAST_UINT16) == 2, "uint16");
    CHECK(segcast_dtype_size(SEGCAST_INT16) == 2, "int16");
    CHECK(segcast_dtype_size(SEGCAST_FLOAT32) == 4, "float32");
    CHECK(segcast_dtype_size((segcast_dtype)0) == 0, "0");
    CHECK(segcast_dtype_size((segcast_dtype)5) == 0, "5");
    CHECK(segcast_dtype_size((segcast_dtype)-1) == 0, "-1");
}

static void test_volume_create_errors(void)
{
    static const char fn[] = "segcast_volume_create";
    segcast_volume *v = POISON;
    CHECK_FAILS(segcast_volume_create(ctx, voxels, SEGCAST_UINT8, good_dims, unit_spacing,
                                      SEGCAST_VOLUME_COPY, NULL),
                SEGCAST_ERROR_NULL_ARGUMENT, fn);
#define VC(data, type, dims, spacing, mode, want)                                     \
    do {                                                                              \
        v = POISON;                                                                   \
        CHECK_FAILS(segcast_volume_create(ctx, data, type, dims, spacing, mode, &v), \
                    want, fn);                                                        \
        CHECK(v == NULL, "*out not NULL after failure");                              \
    } while (0)
    VC(NULL, SEGCAST_UINT8, good_dims, unit_spacing, SEGCAST_VOLUME_COPY,
       SEGCAST_ERROR_NULL_ARGUMENT);
    VC(voxels, SEGCAST_UINT8, NULL, unit_spacing, SEGCAST_VOLUME_COPY,
       SEGCAST_ERROR_NULL_ARGUMENT);
    VC(voxels, SEGCAST_UINT8, good_dims, NULL, SEGCAST_VOLUME_COPY,
       SEGCAST_ERROR_NULL_ARGUMENT);
    VC(voxels, (segcast_dtype)0, good_dims, unit_spacing, SEGCAST_VOLUME_COPY,
       SEGCAST_ERROR_INVALID_ARGUMENT);
    VC(voxels, (segcast_dtype)77, good_dims, unit_spacing, SEGCAST_VOLUME_COPY,
       SEGCAST_ERROR_INVALID_ARGUMENT);
    VC(voxels, SEGCAST_UINT8, good_dims, unit_spacing, (segcast_volume_mode)2,
       SEGCAST_ERROR_INVALID_ARGUMENT);
    VC(voxels, SEGCAST_UINT8, good_dims, unit_spacing, (segcast_volume_mode)-1,
       SEGCAST_ERROR_INVALID_ARGUMENT);
    const size_t zero_dim[3] = {4, 0, 2}, huge_dim[3] = {4, 3, (size_t)SEGCAST_MAX_DIM + 1};
    const size_t max_size_dim[3] = {4, SIZE_MAX, 2};
    const size_t too_many[3] = {SEGCAST_MAX_DIM, SEGCAST_MAX_DIM, 5}; /* 5 * 2^32 > 2^34 */
    VC(voxels, SEGCAST_UINT8, zero_dim, unit_spacing, SEGCAST_VOLUME_COPY,
       SEGCAST_ERROR_INVALID_ARGUMENT);
    VC(voxels, SEGCAST_UINT8, huge_dim, unit_spacing, SEGCAST_VOLUME_COPY, SEGCAST_ERROR_LIMIT);
    VC(voxels, SEGCAST_UINT8, max_size_dim, unit_spacing, SEGCAST_VOLUME_BORROW,
       SEGCAST_ERROR_LIMIT);
    VC(voxels, SEGCAST_FLOAT32, too_many, unit_spacing, SEGCAST_VOLUME_BORROW,
       SEGCAST_ERROR_LIMIT);
    const double bad_spacings[5][3] = {
        {0, 1, 1}, {1, -1, 1}, {1, 1, NAN}, {INFINITY, 1, 1}, {1, 1, -0.0}};
    for (int i = 0; i < 5; i++)
        VC(voxels, SEGCAST_UINT8, good_dims, bad_spacings[i], SEGCAST_VOLUME_COPY,
           SEGCAST_ERROR_INVALID_ARGUMENT);
#undef VC
    /* A NULL context still gets the status. */
    v = POISON;
    CHECK_STATUS(segcast_volume_create(NULL, NULL, SEGCAST_UINT8, good_dims, unit_spacing,
                                       SEGCAST_VOLUME_COPY, &v), SEGCAST_ERROR_NULL_ARGUMENT);
    CHECK(v == NULL, "*out not NULL");
    /* Success clears the message. */
    CHECK_STATUS(segcast_volume_create(ctx, voxels, SEGCAST_UINT8, good_dims, unit_spacing,
                                       SEGCAST_VOLUME_BORROW, &v), SEGCAST_OK);
    CHECK(segcast_last_error(ctx)[0] == '\0', "message after success: %s",
          segcast_last_error(ctx));
    segcast_volume_release(v);
}

static void test_volume_handles(void)
{
    segcast_volume_retain(NULL);
    segcast_volume_release(NULL);
    CHECK_STATUS(segcast_volume_info(NULL, NULL, NULL, NULL, NULL, NULL),
                 SEGCAST_ERROR_NULL_ARGUMENT);
    const int16_t data[4] = {-7, 300, 2, -1};
    const size_t dims[3] = {2, 2, 1};
    const double spacing[3] = {0.5, 2, 3};
    segcast_volume *v = NULL;
    CHECK_STATUS(segcast_volume_create(ctx, data, SEGCAST_INT16, dims, spacing,
                                       SEGCAST_VOLUME_COPY, &v), SEGCAST_OK);
    if (!v) return;
    CHECK_STATUS(segcast_volume_info(v, NULL, NULL, NULL, NULL, NULL), SEGCAST_OK);
    size_t d[3];
    double s[3], lo, hi;
    segcast_dtype t;
    CHECK_STATUS(segcast_volume_info(v, d, s, &t, &lo, &hi), SEGCAST_OK);
    CHECK(d[0] == 2 && d[1] == 2 && d[2] == 1 && s[0] == 0.5 && s[2] == 3 &&
          t == SEGCAST_INT16 && lo == -7 && hi == 300, "info: %g .. %g", lo, hi);
    segcast_volume_retain(v);
    segcast_volume_release(v);
    CHECK_STATUS(segcast_volume_info(v, NULL, NULL, NULL, NULL, NULL), SEGCAST_OK);
    segcast_volume_release(v);
    /* All NaN: the range is 0, 0. */
    const float nans[2] = {NAN, NAN};
    const size_t d2[3] = {2, 1, 1};
    CHECK_STATUS(segcast_volume_create(ctx, nans, SEGCAST_FLOAT32, d2, unit_spacing,
                                       SEGCAST_VOLUME_COPY, &v), SEGCAST_OK);
    if (!v) return;
    segcast_volume_info(v, NULL, NULL, NULL, &lo, &hi);
    CHECK(lo == 0 && hi == 0, "all-NaN range %g .. %g", lo, hi);
    segcast_volume_release(v);
}

static void test_camera_errors(void)
{
    static const char fo[] = "segcast_camera_create_orthographic";
    static const char fp[] = "segcast_camera_create_perspective";
    const double eye[3] = {0, -10, 0}, center[3] = {0, 0, 0}, up[3] = {0, 0, 1};
    const double nan3[3] = {0, NAN, 0}, inf3[3] = {INFINITY, 0, 0}, zero3[3] = {0, 0, 0};
    const double along[3] = {0, 3, 0}, against[3] = {0, -1e-3, 0};
    const double far_pos[3] = {0, 1e308, 0}, far_neg[3] = {0, -1e308, 0};
    segcast_camera *c = POISON;
    CHECK_FAILS(segcast_camera_create_orthographic(ctx, eye, center, up, 1, NULL),
                SEGCAST_ERROR_NULL_ARGUMENT, fo);
#define CO(e, ce, u, h, want)                                                          \
    do {                                                                               \
        c = POISON;                                                                    \
        CHECK_FAILS(segcast_camera_create_orthographic(ctx, e, ce, u, h, &c), want, fo); \
        CHECK(c == NULL, "*out not NULL");                                             \
        c = POISON;                                                                    \
        CHECK_FAILS(segcast_camera_create_perspective(ctx, e, ce, u,                   \
                                                      (h) > 0 ? 30 : (h), &c),         \
                    want, fp);                                                         \
        CHECK(c == NULL, "*out not NULL");                                             \
    } while (0)
    CO(NULL, center, up, 1, SEGCAST_ERROR_NULL_ARGUMENT);
    CO(eye, NULL, up, 1, SEGCAST_ERROR_NULL_ARGUMENT);
    CO(eye, center, NULL, 1, SEGCAST_ERROR_NULL_ARGUMENT);
    CO(nan3, center, up, 1, SEGCAST_ERROR_INVALID_ARGUMENT);
    CO(eye, inf3, up, 1, SEGCAST_ERROR_INVALID_ARGUMENT);
    CO(eye, center, nan3, 1, SEGCAST_ERROR_INVALID_ARGUMENT);
    CO(eye, eye, up, 1, SEGCAST_ERROR_INVALID_ARGUMENT);        /* eye == center */
    CO(eye, center, zero3, 1, SEGCAST_ERROR_INVALID_ARGUMENT);  /* no up */
    CO(eye, center, along, 1, SEGCAST_ERROR_INVALID_ARGUMENT);  /* up parallel */
    CO(eye, center, against, 1, SEGCAST_ERROR_INVALID_ARGUMENT); /* antiparallel */
    CO(far_neg, far_pos, up, 1, SEGCAST_ERROR_INVALID_ARGUMENT); /* center - eye overflows */
    CO(eye, center, up, 0, SEGCAST_ERROR_INVALID_ARGUMENT);
    CO(eye, center, up, -2, SEGCAST_ERROR_INVALID_ARGUMENT);
    CO(eye, center, up, NAN, SEGCAST_ERROR_INVALID_ARGUMENT);
#undef CO
    const double bad_heights[2] = {INFINITY, -INFINITY};
    for (int i = 0; i < 2; i++) {
        c = POISON;
        CHECK_FAILS(segcast_camera_create_orthographic(ctx, eye, center, up, bad_heights[i], &c),
                    SEGCAST_ERROR_INVALID_ARGUMENT, fo);
        CHECK(c == NULL, "*out not NULL");
    }
    const double bad_fovs[6] = {0, 180, -30, 1e9, NAN, INFINITY};
    for (int i = 0; i < 6; i++) {
        c = POISON;
        CHECK_FAILS(segcast_camera_create_perspective(ctx, eye, center, up, bad_fovs[i], &c),
                    SEGCAST_ERROR_INVALID_ARGUMENT, fp);
        CHECK(c == NULL, "*out not NULL");
    }
    /* Close to the limits, but valid. */
    const double tilted_up[3] = {0, 1, 1e-6};
    CHECK_STATUS(segcast_camera_create_perspective(ctx, eye, center, tilted_up, 179.9, &c),
                 SEGCAST_OK);
    segcast_camera_destroy(c);
    CHECK_STATUS(segcast_camera_create_orthographic(ctx, eye, center, up, 1e-300, &c),
                 SEGCAST_OK);
    segcast_projection proj = SEGCAST_PERSPECTIVE;
    double e[3], ce[3], u[3], param = 0;
    CHECK_STATUS(segcast_camera_info(c, &proj, e, ce, u, &param), SEGCAST_OK);
    CHECK(proj == SEGCAST_ORTHOGRAPHIC && e[1] == -10 && ce[1] == 0 && u[2] == 1 &&
          param == 1e-300, "camera_info");
    CHECK_STATUS(segcast_camera_info(c, NULL, NULL, NULL, NULL, NULL), SEGCAST_OK);
    segcast_camera_destroy(c);
    CHECK_STATUS(segcast_camera_info(NULL, NULL, NULL, NULL, NULL, NULL),
                 SEGCAST_ERROR_NULL_ARGUMENT);
    segcast_camera_destroy(NULL);
}

static void test_looking_camera_errors(void)
{
    static const char fn[] = "segcast_camera_create_looking";
    segcast_volume *v = NULL;
    CHECK_STATUS(segcast_volume_create(ctx, voxels, SEGCAST_UINT8, good_dims, unit_spacing,
                                       SEGCAST_VOLUME_BORROW, &v), SEGCAST_OK);
    segcast_camera *c = POISON;
    CHECK_FAILS(segcast_camera_create_looking(ctx, v, "-y", "+z", 0, NULL),
                SEGCAST_ERROR_NULL_ARGUMENT, fn);
#define CL(vol, d, u, h, want)                                                     \
    do {                                                                           \
        c = POISON;                                                                \
        CHECK_FAILS(segcast_camera_create_looking(ctx, vol, d, u, h, &c), want, fn); \
        CHECK(c == NULL, "*out not NULL");                                         \
    } while (0)
    CL(NULL, "-y", "+z", 0, SEGCAST_ERROR_NULL_ARGUMENT);
    CL(v, NULL, "+z", 0, SEGCAST_ERROR_NULL_ARGUMENT);
    CL(v, "-y", NULL, 0, SEGCAST_ERROR_NULL_ARGUMENT);
    const char *bad_names[7] = {"", "y", "+w", "-yy", "-Y", "--y", "y-"};
    for (int i = 0; i < 7; i++) {
        CL(v, bad_names[i], "+z", 0, SEGCAST_ERROR_INVALID_ARGUMENT);
        CL(v, "-y", bad_names[i], 0, SEGCAST_ERROR_INVALID_ARGUMENT);
    }
    CL(v, "+x", "-x", 0, SEGCAST_ERROR_INVALID_ARGUMENT);
    CL(v, "+z", "+z", 0, SEGCAST_ERROR_INVALID_ARGUMENT);
    CL(v, "-y", "+z", -1, SEGCAST_ERROR_INVALID_ARGUMENT);
    CL(v, "-y", "+z", NAN, SEGCAST_ERROR_INVALID_ARGUMENT);
    CL(v, "-y", "+z", INFINITY, SEGCAST_ERROR_INVALID_ARGUMENT);
#undef CL
    /* Every valid pair of axes works. */
    const char *axes[6] = {"+x", "-x", "+y", "-y", "+z", "-z"};
    int made = 0;
    for (int i = 0; i < 6; i++)
        for (int j = 0; j < 6; j++) {
            if (i / 2 == j / 2) continue;
            if (segcast_camera_create_looking(ctx, v, axes[i], axes[j], 5, &c) == SEGCAST_OK) {
                made++;
                segcast_camera_destroy(c);
            }
        }
    CHECK(made == 24, "%d of 24 axis pairs", made);
    segcast_volume_release(v);
}

static void test_render_errors(void)
{
    static const char fn[] = "segcast_render";
    segcast_volume *v = NULL, *flat = NULL;
    segcast_tf *tf = NULL;
    segcast_camera *cam = NULL;
    CHECK_STATUS(segcast_volume_create(ctx, voxels, SEGCAST_UINT8, good_dims, unit_spacing,
                                       SEGCAST_VOLUME_BORROW, &v), SEGCAST_OK);
    const size_t flat_dims[3] = {4, 6, 1};
    CHECK_STATUS(segcast_volume_create(ctx, voxels, SEGCAST_UINT8, flat_dims, unit_spacing,
                                       SEGCAST_VOLUME_BORROW, &flat), SEGCAST_OK);
    CHECK_STATUS(segcast_tf_create_preset(ctx, "mri-soft", &tf), SEGCAST_OK);
    CHECK_STATUS(segcast_camera_create_looking(ctx, v, "-y", "+z", 0, &cam), SEGCAST_OK);
    if (!v || !flat || !tf || !cam) return;
    segcast_settings s;
    segcast_settings_default(&s);
    float img[4 * 8 * 8];
    const size_t n = 4 * 8 * 8;
    /* A NULL context is allowed (test_null_context.c): the same checks. */
    CHECK_STATUS(segcast_render(NULL, NULL, tf, cam, &s, 8, 8, img, n, NULL),
                 SEGCAST_ERROR_NULL_ARGUMENT);
    CHECK_FAILS(segcast_render(ctx, NULL, tf, cam, &s, 8, 8, img, n, NULL),
                SEGCAST_ERROR_NULL_ARGUMENT, fn);
    CHECK_FAILS(segcast_render(ctx, v, NULL, cam, &s, 8, 8, img, n, NULL),
                SEGCAST_ERROR_NULL_ARGUMENT, fn);
    CHECK_FAILS(segcast_render(ctx, v, tf, NULL, &s, 8, 8, img, n, NULL),
                SEGCAST_ERROR_NULL_ARGUMENT, fn);
    CHECK_FAILS(segcast_render(ctx, v, tf, cam, NULL, 8, 8, img, n, NULL),
                SEGCAST_ERROR_NULL_ARGUMENT, fn);
    CHECK_FAILS(segcast_render(ctx, v, tf, cam, &s, 8, 8, NULL, n, NULL),
                SEGCAST_ERROR_NULL_ARGUMENT, fn);
    CHECK_FAILS(segcast_render(ctx, v, tf, cam, &s, 0, 8, img, n, NULL),
                SEGCAST_ERROR_INVALID_ARGUMENT, fn);
    CHECK_FAILS(segcast_render(ctx, v, tf, cam, &s, 8, 0, img, n, NULL),
                SEGCAST_ERROR_INVALID_ARGUMENT, fn);
    CHECK_FAILS(segcast_render(ctx, v, tf, cam, &s, SEGCAST_MAX_IMAGE_DIM + 1, 1, img,
                               SIZE_MAX, NULL), SEGCAST_ERROR_LIMIT, fn);
    CHECK_FAILS(segcast_render(ctx, v, tf, cam, &s, 1, UINT32_MAX, img, SIZE_MAX, NULL),
                SEGCAST_ERROR_LIMIT, fn);
    CHECK_FAILS(segcast_render(ctx, v, tf, cam, &s, 8, 8, img, n - 1, NULL),
                SEGCAST_ERROR_INVALID_ARGUMENT, fn);
    CHECK_FAILS(segcast_render(ctx, v, tf, cam, &s, 8, 8, img, 0, NULL),
                SEGCAST_ERROR_INVALID_ARGUMENT, fn);
    /* Settings are checked (a few; settings.c has its own tests). */
    s.step = NAN;
    CHECK_FAILS(segcast_render(ctx, v, tf, cam, &s, 8, 8, img, n, NULL),
                SEGCAST_ERROR_INVALID_ARGUMENT, fn);
    segcast_settings_default(&s);
    s.threads = SEGCAST_MAX_THREADS + 1;
    CHECK_FAILS(segcast_render(ctx, v, tf, cam, &s, 8, 8, img, n, NULL),
                SEGCAST_ERROR_LIMIT, fn);
    segcast_settings_default(&s);
    s.isa = (segcast_isa)9;
    CHECK_FAILS(segcast_render(ctx, v, tf, cam, &s, 8, 8, img, n, NULL),
                SEGCAST_ERROR_INVALID_ARGUMENT, fn);
    /* Regions: lo < hi <= n - 1 on axes with n > 1, 0, 0 where n = 1. */
    struct { size_t lo[3], hi[3]; } bad[6] = {
        {{0, 0, 0}, {3, 2, 2}},      /* z: hi 2 > n - 1 = 1 */
        {{2, 0, 0}, {2, 2, 1}},      /* x: lo == hi */
        {{3, 0, 0}, {1, 2, 1}},      /* x: lo > hi */
        {{0, 0, 0}, {4, 2, 1}},      /* x: hi 4 > 3 */
        {{0, 0, 0}, {3, SIZE_MAX, 1}},
        {{SIZE_MAX, 0, 0}, {3, 2, 1}},
    };
    for (int i = 0; i < 6; i++) {
        segcast_settings_default(&s);
        s.use_region = 1;
        memcpy(s.region_lo, bad[i].lo, sizeof s.region_lo);
        memcpy(s.region_hi, bad[i].hi, sizeof s.region_hi);
        CHECK_FAILS(segcast_render(ctx, v, tf, cam, &s, 8, 8, img, n, NULL),
                    SEGCAST_ERROR_INVALID_ARGUMENT, fn);
    }
    segcast_settings_default(&s);
    s.use_region = 1;
    s.region_hi[0] = 3;
    s.region_hi[1] = 5;
    s.region_hi[2] = 1; /* the flat volume has nz = 1: must be 0, 0 */
    CHECK_FAILS(segcast_render(ctx, flat, tf, cam, &s, 8, 8, img, n, NULL),
                SEGCAST_ERROR_INVALID_ARGUMENT, fn);
    s.region_hi[2] = 0;
    CHECK_STATUS(segcast_render(ctx, flat, tf, cam, &s, 8, 8, img, n, NULL), SEGCAST_OK);
    CHECK(segcast_last_error(ctx)[0] == '\0', "message after success");
    /* An ISA the CPU lacks, or that is not built, is UNSUPPORTED. */
    for (int isa = SEGCAST_ISA_SSE2; isa <= SEGCAST_ISA_AVX512; isa++) {
        segcast_settings_default(&s);
        s.isa = (segcast_isa)isa;
        segcast_status st = segcast_render(ctx, v, tf, cam, &s, 8, 8, img, n, NULL);
        CHECK(st == SEGCAST_OK || st == SEGCAST_ERROR_UNSUPPORTED, "isa %d: %s", isa,
              segcast_status_name(st));
        if (!segcast_isa_supported((segcast_isa)isa))
            CHECK(st == SEGCAST_ERROR_UNSUPPORTED, "isa %d is not supported here", isa);
        if (st != SEGCAST_OK)
            CHECK(strstr(segcast_last_error(ctx), segcast_isa_name((segcast_isa)isa)),
                  "message \"%s\" does not name the ISA", segcast_last_error(ctx));
    }
    /* An unknown $SEGCAST_ISA fails AUTO renders with a message; a valid
     * one is honoured by segcast_isa_best. */
    segcast_settings_default(&s);
    setenv("SEGCAST_ISA", "bogus", 1);
    CHECK_FAILS(segcast_render(ctx, v, tf, cam, &s, 8, 8, img, n, NULL),
                SEGCAST_ERROR_INVALID_ARGUMENT, "SEGCAST_ISA");
    setenv("SEGCAST_ISA", "scalar", 1);
    CHECK(segcast_isa_best() == SEGCAST_ISA_SCALAR, "SEGCAST_ISA=scalar not honoured");
    segcast_stats stats = SEGCAST_STATS_INIT;
    CHECK_STATUS(segcast_render(ctx, v, tf, cam, &s, 8, 8, img, n, &stats), SEGCAST_OK);
    CHECK(stats.isa == SEGCAST_ISA_SCALAR, "isa used %d", (int)stats.isa);
    unsetenv("SEGCAST_ISA");
    segcast_camera_destroy(cam);
    segcast_tf_release(tf);
    segcast_volume_release(v);
    segcast_volume_release(flat);
}

static void test_phantom_errors(void)
{
    static const char fn[] = "segcast_phantom";
    static uint8_t buf[17 * 17 * 17];
    CHECK_FAILS(segcast_phantom(ctx, NULL, 8, buf, sizeof buf), SEGCAST_ERROR_NULL_ARGUMENT, fn);
    CHECK_FAILS(segcast_phantom(ctx, "noise", 8, NULL, sizeof buf),
                SEGCAST_ERROR_NULL_ARGUMENT, fn);
    CHECK_FAILS(segcast_phantom(ctx, "bunny", 8, buf, sizeof buf), SEGCAST_ERROR_NOT_FOUND, fn);
    CHECK_FAILS(segcast_phantom(ctx, "", 8, buf, sizeof buf), SEGCAST_ERROR_NOT_FOUND, fn);
    CHECK_FAILS(segcast_phantom(ctx, "Noise", 8, buf, sizeof buf), SEGCAST_ERROR_NOT_FOUND, fn);
    CHECK_FAILS(segcast_phantom(ctx, "noise", 0, buf, sizeof buf),
                SEGCAST_ERROR_INVALID_ARGUMENT, fn);
    CHECK_FAILS(segcast_phantom(ctx, "noise", 1, buf, sizeof buf),
                SEGCAST_ERROR_INVALID_ARGUMENT, fn);
    CHECK_FAILS(segcast_phantom(ctx, "noise", 1025, buf, SIZE_MAX), SEGCAST_ERROR_LIMIT, fn);
    CHECK_FAILS(segcast_phantom(ctx, "noise", SIZE_MAX, buf, SIZE_MAX), SEGCAST_ERROR_LIMIT, fn);
    CHECK_FAILS(segcast_phantom(ctx, "shepp-logan", 17, buf, 17 * 17 * 17 - 1),
                SEGCAST_ERROR_INVALID_ARGUMENT, fn);
    for (size_t i = 0; i < 3; i++) {
        const char *name = segcast_phantom_name(i);
        CHECK(name != NULL, "phantom %zu has no name", i);
        if (!name) continue;
        CHECK_STATUS(segcast_phantom(ctx, name, 17, buf, sizeof buf), SEGCAST_OK);
        CHECK_STATUS(segcast_phantom(ctx, name, 2, buf, 8), SEGCAST_OK);
    }
    CHECK(segcast_phantom_name(3) == NULL, "a fourth phantom");
    CHECK(segcast_phantom_name(SIZE_MAX) == NULL, "phantom SIZE_MAX");
}

static void test_isa_queries(void)
{
    CHECK(segcast_isa_supported(SEGCAST_ISA_AUTO) && segcast_isa_supported(SEGCAST_ISA_SCALAR),
          "AUTO and SCALAR are always supported");
    CHECK(!segcast_isa_supported((segcast_isa)5) && !segcast_isa_supported((segcast_isa)-1),
          "unknown ISAs are not supported");
    /* The ISAs nest: AVX-512 implies AVX2 implies SSE2. */
    if (segcast_isa_supported(SEGCAST_ISA_AVX512))
        CHECK(segcast_isa_supported(SEGCAST_ISA_AVX2), "avx512 without avx2");
    if (segcast_isa_supported(SEGCAST_ISA_AVX2))
        CHECK(segcast_isa_supported(SEGCAST_ISA_SSE2), "avx2 without sse2");
    const char *names[5] = {"auto", "scalar", "sse2", "avx2", "avx512"};
    for (int i = 0; i < 5; i++) {
        const char *got = segcast_isa_name((segcast_isa)i);
        CHECK(got && strcmp(got, names[i]) == 0, "isa %d name %s", i, got ? got : "NULL");
    }
    CHECK(segcast_isa_name((segcast_isa)5) == NULL, "isa 5 has a name");
    CHECK(segcast_isa_name((segcast_isa)-1) == NULL, "isa -1 has a name");
    unsetenv("SEGCAST_ISA");
    segcast_isa best = segcast_isa_best();
    CHECK(best != SEGCAST_ISA_AUTO && segcast_isa_supported(best), "best %d", (int)best);
    setenv("SEGCAST_ISA", "nonsense", 1);
    CHECK(segcast_isa_best() == best, "an unknown $SEGCAST_ISA changes the best ISA");
    setenv("SEGCAST_ISA", "auto", 1);
    CHECK(segcast_isa_best() == best, "$SEGCAST_ISA=auto changes the best ISA");
    unsetenv("SEGCAST_ISA");
}

int main(void)
{
    if (segcast_context_create(&ctx) != SEGCAST_OK) return 1;
    RUN(test_dtype_size);
    RUN(test_volume_create_errors);
    RUN(test_volume_handles);
    RUN(test_camera_errors);
    RUN(test_looking_camera_errors);
    RUN(test_render_errors);
    RUN(test_phantom_errors);
    RUN(test_isa_queries);
    segcast_context_destroy(ctx);
    return TEST_SUMMARY();
}
