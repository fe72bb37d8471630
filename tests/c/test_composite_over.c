/* test_composite_over.c -- segcast_composite_over: the `over` operator on
 * placed parts, its argument checks, and the sort-last recipe of segcast.h
 * (bricks rendered with a region, cropped, composited front to back in the
 * documented visibility order) against the whole render, orthographic and
 * perspective, the eye outside and inside the brick grid: TRC, and fixed
 * SRC on its lattice of segments (fixed_lattice.h) on every backend. */
#include "check.h"
#include "internal.h"

#include <stdlib.h>
#include <string.h>

static segcast_context *ctx;

static void test_over_of_two_pixels(void)
{
    float d[4] = {0.2f, 0.1f, 0.0f, 0.5f};
    float p[8] = {9, 9, 9, 9, 0.4f, 0.3f, 0.2f, 0.8f};
    /* The part is two pixels wide at x = -1 .. 0 of a frame in which the
     * destination is the single pixel (0, 0): only its second pixel lands. */
    segcast_image_part part = {p, 0, 0, 2, 1};
    CHECK_STATUS(segcast_composite_over(ctx, d, 4, 1, 0, 1, 1, &part, 1), SEGCAST_OK);
    float want[4] = {0.2f + 0.5f * 0.4f, 0.1f + 0.5f * 0.3f, 0.5f * 0.2f, 0.5f + 0.5f * 0.8f};
    for (int c = 0; c < 4; c++) CHECK(d[c] == want[c], "channel %d: %g vs %g", c, d[c], want[c]);
}

static void test_arguments(void)
{
    float d[16] = {0};
    segcast_image_part part = {NULL, 0, 0, 1, 1};
    CHECK_STATUS(segcast_composite_over(ctx, NULL, 16, 0, 0, 2, 2, NULL, 0),
                 SEGCAST_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(segcast_composite_over(ctx, d, 16, 0, 0, 2, 2, NULL, 1),
                 SEGCAST_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(segcast_composite_over(ctx, d, 16, 0, 0, 2, 2, &part, 1),
                 SEGCAST_ERROR_NULL_ARGUMENT);
    CHECK(strstr(segcast_last_error(ctx), "parts[0].rgba") != NULL, "%s", segcast_last_error(ctx));
    CHECK_STATUS(segcast_composite_over(ctx, d, 15, 0, 0, 2, 2, NULL, 0),
                 SEGCAST_ERROR_INVALID_ARGUMENT);
    part.width = 0; /* empty parts need no pixels */
    CHECK_STATUS(segcast_composite_over(NULL, d, 16, 0, 0, 2, 2, &part, 1), SEGCAST_OK);
    /* A part far outside the destination, at the end of the uint32 range. */
    float p[4] = {1, 1, 1, 1};
    segcast_image_part far = {p, UINT32_MAX, UINT32_MAX, 1, 1};
    CHECK_STATUS(segcast_composite_over(ctx, d, 16, 0, 0, 2, 2, &far, 1), SEGCAST_OK);
    for (int i = 0; i < 16; i++) CHECK(d[i] == 0.0f, "d[%d] = %g", i, d[i]);
}

/* The bricks' rank along one axis for the camera: 0 for the brick in
 * front (segcast.h, segcast_composite_over). */
static int brick_rank(int brick, int bricks, const size_t *cut, double eye, double dir,
                      int perspective)
{
    if (!perspective) return dir >= 0 ? brick : bricks - 1 - brick;
    int at = 0; /* the brick holding the eye's coordinate (clamped) */
    while (at < bricks - 1 && eye >= (double)cut[at + 1]) at++;
    return abs(brick - at);
}

/* Renders 48^3 Shepp-Logan whole with settings *whole_settings and as 3 x 2
 * x 2 bricks of uneven sizes with *base (both early_stop 1, as the recipe
 * says), composites the bricks' cropped images and checks that they differ
 * from the whole render by at most `bound` per channel.  Returns that
 * difference. */
static double recipe_case(const segcast_camera *cam, const double eye_index[3],
                          const double dir_index[3], int perspective,
                          const segcast_settings *whole_settings,
                          const segcast_settings *base, double bound, const char *what)
{
    enum { N = 48, W = 64, H = 56 };
    static uint8_t vox[N * N * N];
    CHECK_STATUS(segcast_phantom(ctx, "shepp-logan", N, vox, sizeof vox), SEGCAST_OK);
    size_t dims[3] = {N, N, N};
    double spacing[3] = {1, 1, 1};
    segcast_volume *vol = NULL;
    segcast_tf *tf = NULL;
    CHECK_STATUS(segcast_volume_create(ctx, vox, SEGCAST_UINT8, dims, spacing,
                                       SEGCAST_VOLUME_BORROW, &vol), SEGCAST_OK);
    CHECK_STATUS(segcast_tf_create_preset(ctx, "shepp-logan", &tf), SEGCAST_OK);
    segcast_settings s = *base;
    float *whole = calloc(4 * W * H, sizeof *whole), *sum = calloc(4 * W * H, sizeof *sum);
    CHECK_STATUS(segcast_render(ctx, vol, tf, cam, whole_settings, W, H, whole, 4 * W * H, NULL),
                 SEGCAST_OK);
    /* Brick boundaries per axis (cut[b] .. cut[b + 1], the last closed). */
    const size_t cuts[3][4] = {{0, 13, 30, N - 1}, {0, 25, N - 1, 0}, {0, 20, N - 1, 0}};
    const int counts[3] = {3, 2, 2};
    enum { BRICKS = 12 };
    float *images[BRICKS];
    segcast_image_part parts[BRICKS];
    int order[BRICKS], key[BRICKS], n = 0;
    for (int bz = 0; bz < 2; bz++)
        for (int by = 0; by < 2; by++)
            for (int bx = 0; bx < 3; bx++, n++) {
                int b[3] = {bx, by, bz};
                s.use_region = 1;
                key[n] = 0;
                for (int a = 0; a < 3; a++) {
                    s.region_lo[a] = cuts[a][b[a]];
                    s.region_hi[a] = cuts[a][b[a] + 1];
                    key[n] += brick_rank(b[a], counts[a], cuts[a], eye_index[a], dir_index[a],
                                         perspective);
                }
                images[n] = calloc(4 * W * H, sizeof(float));
                CHECK_STATUS(segcast_render(ctx, vol, tf, cam, &s, W, H, images[n], 4 * W * H,
                                            NULL), SEGCAST_OK);
                /* Crop to the rows and columns the brick touched. */
                uint32_t x0 = W, x1 = 0, y0 = H, y1 = 0;
                for (uint32_t y = 0; y < H; y++)
                    for (uint32_t x = 0; x < W; x++)
                        if (images[n][4 * (y * W + x) + 3] != 0.0f) {
                            if (x < x0) x0 = x;
                            if (x + 1 > x1) x1 = x + 1;
                            if (y < y0) y0 = y;
                            if (y + 1 > y1) y1 = y + 1;
                        }
                if (x1 < x0) x0 = x1 = y0 = y1 = 0;
                for (uint32_t y = y0; y < y1; y++) /* pack the crop in place */
                    memmove(images[n] + 4 * (y - y0) * (x1 - x0), images[n] + 4 * (y * W + x0),
                            4 * (x1 - x0) * sizeof(float));
                parts[n] = (segcast_image_part){images[n], x0, y0, x1 - x0, y1 - y0};
                order[n] = n;
            }
    /* Sum of per-axis ranks: a linear extension of the visibility order. */
    for (int i = 1; i < BRICKS; i++)
        for (int j = i; j > 0 && key[order[j]] < key[order[j - 1]]; j--) {
            int t = order[j];
            order[j] = order[j - 1];
            order[j - 1] = t;
        }
    segcast_image_part sorted[BRICKS];
    for (int i = 0; i < BRICKS; i++) sorted[i] = parts[order[i]];
    /* A tree: the front half into one buffer, the back half into another,
     * then the two. */
    float *back = calloc(4 * W * H, sizeof *back);
    CHECK_STATUS(segcast_composite_over(ctx, sum, 4 * W * H, 0, 0, W, H, sorted, BRICKS / 2),
                 SEGCAST_OK);
    CHECK_STATUS(segcast_composite_over(ctx, back, 4 * W * H, 0, 0, W, H, sorted + BRICKS / 2,
                                        BRICKS / 2), SEGCAST_OK);
    segcast_image_part rest = {back, 0, 0, W, H};
    CHECK_STATUS(segcast_composite_over(ctx, sum, 4 * W * H, 0, 0, W, H, &rest, 1), SEGCAST_OK);
    double max_error = 0, peak = 0;
    for (int i = 0; i < 4 * W * H; i++) {
        double e = fabs((double)sum[i] - whole[i]);
        if (e > max_error) max_error = e;
        if (whole[i] > peak) peak = whole[i];
    }
    CHECK(peak > 0.1, "%s: the scene is empty (peak %g)", what, peak);
    CHECK(max_error <= bound, "%s: bricks differ from the whole by %.3g (bound %.3g)", what,
          max_error, bound);
    /* The reversed order is wrong where bricks overlap on screen. */
    segcast_image_part reversed[BRICKS];
    for (int i = 0; i < BRICKS; i++) reversed[i] = sorted[BRICKS - 1 - i];
    memset(back, 0, 4 * W * H * sizeof *back);
    CHECK_STATUS(segcast_composite_over(ctx, back, 4 * W * H, 0, 0, W, H, reversed, BRICKS),
                 SEGCAST_OK);
    double wrong = 0;
    for (int i = 0; i < 4 * W * H; i++)
        if (fabs((double)back[i] - whole[i]) > wrong) wrong = fabs((double)back[i] - whole[i]);
    CHECK(wrong > 1e-3, "%s: back to front is as good (%.3g): the test cannot tell", what, wrong);
    for (int i = 0; i < BRICKS; i++) free(images[i]);
    free(whole);
    free(sum);
    free(back);
    segcast_tf_release(tf);
    segcast_volume_release(vol);
    return max_error;
}

/* The settings of a recipe run: early_stop 1 (a brick cannot see the
 * opacity in front of it), the method, the backend or ISA. */
static segcast_settings recipe_settings(segcast_method method, segcast_backend backend,
                                        segcast_isa isa)
{
    segcast_settings s;
    segcast_settings_default(&s);
    s.method = method;
    s.fixed_length = 4;
    s.backend = backend;
    s.isa = isa;
    s.early_stop = 1.0;
    return s;
}

/* Every camera of the recipe tests: the whole render with *w, the bricks
 * with *s. */
static void recipe_cameras(const segcast_settings *w, const segcast_settings *s, double bound,
                           const char *what)
{
    char name[160];
    double eye[3] = {-40, 90, 70}, center[3] = {23.5, 23.5, 23.5}, up[3] = {0, 0, 1};
    segcast_camera *cam = NULL;
    CHECK_STATUS(segcast_camera_create_orthographic(ctx, eye, center, up, 80, &cam), SEGCAST_OK);
    double dir[3] = {center[0] - eye[0], center[1] - eye[1], center[2] - eye[2]};
    snprintf(name, sizeof name, "%s, orthographic", what);
    double e = recipe_case(cam, eye, dir, 0, w, s, bound, name);
    segcast_camera_destroy(cam);
    /* The eye outside, then inside the grid (between the bricks' faces on
     * every axis), where bricks on both sides of it count. */
    double eyes[2][3] = {{-30, 80, 60}, {20, 30, 21}};
    double centers[2][3] = {{23.5, 23.5, 23.5}, {40, 5, 30}};
    for (int i = 0; i < 2; i++) {
        CHECK_STATUS(segcast_camera_create_perspective(ctx, eyes[i], centers[i], up, 70, &cam),
                     SEGCAST_OK);
        double none[3] = {0, 0, 0};
        snprintf(name, sizeof name, "%s, perspective%s", what, i ? ", eye inside" : "");
        e = fmax(e, recipe_case(cam, eyes[i], none, 1, w, s, bound, name));
        segcast_camera_destroy(cam);
    }
    printf("     %s: bricks vs whole at most %.3g\n", what, e);
}

static void test_recipe_trc(void)
{
    segcast_settings s = recipe_settings(SEGCAST_TRC, SEGCAST_BACKEND_CPU, SEGCAST_ISA_SCALAR);
    recipe_cameras(&s, &s, 1e-6, "TRC scalar");
}

/* Fixed SRC's segments lie on the lattice (segment j: k / n == j) and take
 * the representative of the whole render, also where a brick starts inside
 * a segment: the bricks composite to the whole image up to float rounding,
 * as TRC does (segments that started at each brick's entry face differed by
 * up to 0.1 here).  With and without empty-space skipping (a transparent
 * representative composites nothing, in a brick as in the whole). */
static void test_recipe_fixed_scalar(void)
{
    segcast_settings s = recipe_settings(SEGCAST_SRC_FIXED, SEGCAST_BACKEND_CPU,
                                         SEGCAST_ISA_SCALAR);
    recipe_cameras(&s, &s, 1e-6, "fixed SRC n 4 scalar");
    s.empty_space_skipping = 0;
    recipe_cameras(&s, &s, 1e-6, "fixed SRC n 4 scalar, no skipping");
}

/* The SIMD renderers: float positions relative to anchors placed from each
 * span's k0, and float accumulators, so a brick's samples are the scalar
 * ones within the position bound of segcast.h ("Numerics"), not the SIMD
 * whole render's bits.  The SIMD bricks are held to the scalar whole render
 * within 2e-5: the whole AVX2 render itself is 1.2e-5 from the scalar one
 * on this scene (fixed SRC's W(alpha, 4) amplifies the sample errors of
 * segcast.h's bound), the bricks measured 1.1e-5. */
static void test_recipe_fixed_simd(void)
{
    const segcast_isa isas[] = {SEGCAST_ISA_SSE2, SEGCAST_ISA_AVX2, SEGCAST_ISA_AVX512};
    const char *names[] = {"sse2", "avx2", "avx512"};
    for (int i = 0; i < 3; i++) {
        if (!segcast_isa_supported(isas[i])) {
            printf("     %s: not supported here, left out\n", names[i]);
            continue;
        }
        segcast_settings w = recipe_settings(SEGCAST_SRC_FIXED, SEGCAST_BACKEND_CPU,
                                             SEGCAST_ISA_SCALAR);
        segcast_settings s = recipe_settings(SEGCAST_SRC_FIXED, SEGCAST_BACKEND_CPU, isas[i]);
        char what[64];
        snprintf(what, sizeof what, "fixed SRC n 4 %s bricks vs scalar", names[i]);
        recipe_cameras(&w, &s, 2e-5, what);
    }
}

/* OpenCL (PoCL here): the lattice of kernel/march.h in cl/render.cl, with
 * the double kernels ($SEGCAST_OPENCL_FP64, read when this context first
 * opens its device). */
static void test_recipe_fixed_opencl(void)
{
    setenv("SEGCAST_OPENCL_FP64", "1", 1);
    segcast_settings s = recipe_settings(SEGCAST_SRC_FIXED, SEGCAST_BACKEND_OPENCL,
                                         SEGCAST_ISA_AUTO);
    recipe_cameras(&s, &s, 1e-6, "fixed SRC n 4 OpenCL");
    s.empty_space_skipping = 0;
    recipe_cameras(&s, &s, 1e-6, "fixed SRC n 4 OpenCL, no skipping");
}

int main(void)
{
    CHECK_STATUS(segcast_context_create(&ctx), SEGCAST_OK);
    RUN(test_over_of_two_pixels);
    RUN(test_arguments);
    RUN(test_recipe_trc);
    RUN(test_recipe_fixed_scalar);
    RUN(test_recipe_fixed_simd);
    size_t devices = 0;
    if (segcast_opencl_device_count(ctx, &devices) == SEGCAST_OK && devices > 0)
        RUN(test_recipe_fixed_opencl);
    else
        SKIP(test_recipe_fixed_opencl, segcast_last_error(ctx));
    segcast_context_destroy(ctx);
    return TEST_SUMMARY();
}
