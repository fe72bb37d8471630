/* test_render.c -- the renderer on real-looking data: SRC against TRC
 * (PSNR), bit-identical images and statistics for any thread count and
 * tile size, and sub-box (region) rendering composited with `over`.
 *
 * Scenes: the Shepp-Logan phantom on 128^3 and, when installed, the ch2
 * MRI (/usr/share/mricron/templates/ch2.nii.gz, read here with zlib), both
 * with the mri-soft transfer function, camera looking -y with up +z. */
#include "check.h"
#include "internal.h"

#include <stdlib.h>
#include <string.h>
#include "ch2.h"


/* SRC (S = 3, M = 3) against TRC at step 0.5.  Measured with the scalar
 * renderer: ch2-anterior (160 x 160) 64.3 dB, max error 0.011;
 * shepp-logan-128 (128 x 128) 70.3 dB, max error 0.0026.  50 dB (RMSE
 * 0.003, under one 8-bit display level) keeps the paper's "no noticeable
 * degradation" with a margin of 14 dB for other ISAs and compilers, while
 * an SRC that composites a segment as one sample (no W, eq. 7 dropped)
 * measures 29-33 dB and fails; the usual 30-35 dB would let that pass. */
#define MIN_PSNR_DB 50.0

static segcast_context *ctx;
static segcast_tf *mri_soft;

static float *new_image(uint32_t w, uint32_t h)
{
    float *p = malloc(sizeof(float) * 4 * w * h);
    if (!p) {
        fprintf(stderr, "out of memory\n");
        exit(2);
    }
    return p;
}

/* Renders into a new image; NULL (after a failed CHECK) on error. */
static float *render(const segcast_volume *v, const segcast_camera *cam,
                     const segcast_settings *s, uint32_t w, uint32_t h,
                     segcast_stats *stats)
{
    float *img = new_image(w, h);
    segcast_status st = segcast_render(ctx, v, mri_soft, cam, s, w, h, img,
                                       (size_t)4 * w * h, stats);
    CHECK(st == SEGCAST_OK, "render: %s: %s", segcast_status_name(st),
          segcast_last_error(ctx));
    if (st != SEGCAST_OK) {
        free(img);
        return NULL;
    }
    return img;
}

static segcast_volume *shepp_logan_128(void)
{
    static uint8_t voxels[128 * 128 * 128];
    static const size_t dims[3] = {128, 128, 128};
    static const double spacing[3] = {1, 1, 1};
    segcast_volume *v = NULL;
    if (segcast_phantom(ctx, "shepp-logan", 128, voxels, sizeof voxels) != SEGCAST_OK)
        return NULL;
    segcast_volume_create(ctx, voxels, SEGCAST_UINT8, dims, spacing, SEGCAST_VOLUME_COPY, &v);
    return v;
}

/* ch2 as a volume (tests/c/ch2.h reads it). */
static segcast_volume *load_ch2(void)
{
    size_t dims[3];
    double spacing[3];
    char why[256];
    uint8_t *voxels = ch2_load(dims, spacing, why, sizeof why);
    CHECK(voxels != NULL, "%s", why);
    if (!voxels) return NULL;
    segcast_volume *v = NULL;
    segcast_status st = segcast_volume_create(ctx, voxels, SEGCAST_UINT8, dims, spacing,
                                              SEGCAST_VOLUME_COPY, &v);
    CHECK(st == SEGCAST_OK, "ch2 volume: %s", segcast_last_error(ctx));
    free(voxels);
    return v;
}

static int file_exists(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (f) fclose(f);
    return f != NULL;
}

/* --- SRC against TRC -------------------------------------------------- */

static void compare_src_trc(const char *scene, const segcast_volume *v,
                            double view_height, uint32_t size)
{
    segcast_camera *cam = NULL;
    CHECK_STATUS(segcast_camera_create_looking(ctx, v, "-y", "+z", view_height, &cam),
                 SEGCAST_OK);
    if (!cam) return;
    segcast_settings s;
    segcast_settings_default(&s);
    s.step = 0.5;
    s.method = SEGCAST_TRC;
    s.early_stop = 1.0; /* the same samples: no termination */
    segcast_stats trc_stats = SEGCAST_STATS_INIT, src_stats = SEGCAST_STATS_INIT;
    float *trc = render(v, cam, &s, size, size, &trc_stats);
    s.method = SEGCAST_SRC;
    s.similarity = 3.0;
    s.max_length = 3;
    float *src = render(v, cam, &s, size, size, &src_stats);
    if (trc && src) {
        double rmse, psnr, max_error;
        CHECK_STATUS(segcast_image_compare(trc, src, size, size, &rmse, &psnr, &max_error),
                     SEGCAST_OK);
        printf("     %s %ux%u step 0.5: SRC(S=3,M=3) vs TRC: PSNR %.2f dB, max error "
               "%.4f; composites %llu vs %llu (%.2f)\n", scene, size, size, psnr, max_error,
               (unsigned long long)src_stats.composites,
               (unsigned long long)trc_stats.composites,
               (double)src_stats.composites / (double)trc_stats.composites);
        CHECK(psnr >= MIN_PSNR_DB, "%s: PSNR %.2f dB < %.1f", scene, psnr, MIN_PSNR_DB);
        /* Both took the same lattice samples, and SRC merged some; on the
         * float SIMD paths a ray whose 1 - A falls below 2^-25 stops even
         * with early_stop = 1 (segcast.h, "Numerics"), at a different
         * sample in TRC and SRC: then only nearly the same. */
        uint64_t a = src_stats.samples, b = trc_stats.samples, d = a > b ? a - b : b - a;
        if (src_stats.terminated_rays == 0 && trc_stats.terminated_rays == 0)
            CHECK(d == 0, "samples %llu vs %llu", (unsigned long long)a, (unsigned long long)b);
        else
            CHECK(d * 1000 <= b, "samples %llu vs %llu, terminated %llu, %llu",
                  (unsigned long long)a, (unsigned long long)b,
                  (unsigned long long)src_stats.terminated_rays,
                  (unsigned long long)trc_stats.terminated_rays);
        CHECK(src_stats.composites < trc_stats.composites, "SRC merged nothing");
        /* Not a blank image: the scene is visible. */
        double sum = 0;
        for (size_t i = 0; i < (size_t)4 * size * size; i += 4) sum += trc[i + 3];
        CHECK(sum > 0.05 * size * size, "%s: nearly empty image (mean alpha %g)", scene,
              sum / (size * size));
    }
    free(trc);
    free(src);
    segcast_camera_destroy(cam);
}

static void test_src_vs_trc_shepp_logan(void)
{
    segcast_volume *v = shepp_logan_128();
    CHECK(v != NULL, "phantom volume: %s", segcast_last_error(ctx));
    if (!v) return;
    compare_src_trc("shepp-logan-128", v, 0.0, 128);
    segcast_volume_release(v);
}

static void test_src_vs_trc_ch2(void)
{
    segcast_volume *v = load_ch2();
    CHECK(v != NULL, "ch2 could not be read");
    if (!v) return;
    /* ch2-anterior with a 160 x 160 image instead of 512 x 512. */
    compare_src_trc("ch2-anterior", v, 192.0, 160);
    segcast_volume_release(v);
}

/* --- Threads and tiles ------------------------------------------------ */

static int same_counters(const segcast_stats *a, const segcast_stats *b)
{
    return a->rays == b->rays && a->samples == b->samples &&
           a->gradient_samples == b->gradient_samples &&
           a->skipped_samples == b->skipped_samples && a->tf_lookups == b->tf_lookups &&
           a->composites == b->composites && a->terminated_rays == b->terminated_rays &&
           a->backend == b->backend && a->isa == b->isa && strcmp(a->device, b->device) == 0;
}

static void test_threads_and_tiles_bit_identical(void)
{
    segcast_volume *v = shepp_logan_128();
    if (!v) {
        CHECK(0, "phantom volume");
        return;
    }
    /* An oblique perspective view, and an image whose sides are no
     * multiple of the tile sizes. */
    const double eye[3] = {200, 190, 150}, center[3] = {63.5, 63.5, 63.5}, up[3] = {0, 0, 1};
    segcast_camera *cam = NULL;
    CHECK_STATUS(segcast_camera_create_perspective(ctx, eye, center, up, 40.0, &cam),
                 SEGCAST_OK);
    const uint32_t w = 101, h = 77;
    const segcast_method methods[3] = {SEGCAST_TRC, SEGCAST_SRC, SEGCAST_SRC_FIXED};
    const uint32_t threads[3] = {1, 2, 7}, tiles[3] = {8, 32, 50};
    for (int m = 0; m < 3 && cam; m++) {
        segcast_settings s;
        segcast_settings_default(&s);
        s.method = methods[m];
        s.early_stop = 0.95; /* terminated_rays must be counted the same too */
        if (s.method == SEGCAST_SRC) s.gradient_similarity = 2.0;
        s.threads = 1;
        s.tile_size = 32;
        segcast_stats ref_stats = SEGCAST_STATS_INIT;
        float *ref = render(v, cam, &s, w, h, &ref_stats);
        if (!ref) continue;
        CHECK(ref_stats.rays == (uint64_t)w * h, "rays %llu",
              (unsigned long long)ref_stats.rays);
        CHECK(ref_stats.threads == 1, "threads %u", ref_stats.threads);
        CHECK(strcmp(ref_stats.device, "cpu") == 0, "device \"%s\"", ref_stats.device);
        for (int t = 0; t < 3; t++) {
            for (int z = 0; z < 3; z++) {
                s.threads = threads[t];
                s.tile_size = tiles[z];
                segcast_stats st = SEGCAST_STATS_INIT;
                float *img = render(v, cam, &s, w, h, &st);
                if (!img) continue;
                CHECK(memcmp(img, ref, sizeof(float) * 4 * w * h) == 0,
                      "method %d threads %u tile %u: image differs", (int)methods[m],
                      threads[t], tiles[z]);
                CHECK(same_counters(&st, &ref_stats),
                      "method %d threads %u tile %u: statistics differ", (int)methods[m],
                      threads[t], tiles[z]);
                uint32_t tile_count = ((w + tiles[z] - 1) / tiles[z]) *
                                      ((h + tiles[z] - 1) / tiles[z]);
                uint32_t want = threads[t] < tile_count ? threads[t] : tile_count;
                CHECK(st.threads == want, "threads used %u, want %u", st.threads, want);
                free(img);
            }
        }
        free(ref);
    }
    segcast_camera_destroy(cam);
    segcast_volume_release(v);
}

/* --- Regions ---------------------------------------------------------- */

/* dst = front over back (premultiplied). */
static void over(const float *front, const float *back, float *dst, size_t pixels)
{
    for (size_t p = 0; p < pixels; p++)
        for (int c = 0; c < 4; c++)
            dst[4 * p + c] = front[4 * p + c] + (1.0f - front[4 * p + 3]) * back[4 * p + c];
}

static void check_halves_on(const segcast_volume *v, const segcast_camera *cam, int axis,
                            size_t cut, int upper_in_front, const char *what,
                            segcast_isa isa, double bound);

/* Splits the volume at index `cut` on `axis`; `upper_in_front` says which
 * half the rays meet first. */
static void check_halves(const segcast_volume *v, const segcast_camera *cam, int axis,
                         size_t cut, int upper_in_front, const char *what)
{
    /* The scalar renderer composites in double; the SIMD ones in float
     * (segcast.h, "Numerics"), which bounds how well halves add up. */
    const segcast_isa isas[2] = {SEGCAST_ISA_SCALAR, SEGCAST_ISA_AUTO};
    const double bounds[2] = {1e-6, 1e-5};
    for (int i = 0; i < 2; i++) check_halves_on(v, cam, axis, cut, upper_in_front, what,
                                                isas[i], bounds[i]);
}

static void check_halves_on(const segcast_volume *v, const segcast_camera *cam, int axis,
                            size_t cut, int upper_in_front, const char *what,
                            segcast_isa isa, double bound)
{
    const uint32_t w = 96, h = 96;
    segcast_settings s;
    segcast_settings_default(&s);
    s.method = SEGCAST_TRC;
    s.isa = isa;
    s.early_stop = 1.0; /* halves compose to the whole only without termination */
    segcast_stats whole_stats = SEGCAST_STATS_INIT, lo_stats = SEGCAST_STATS_INIT, hi_stats = SEGCAST_STATS_INIT;
    float *whole = render(v, cam, &s, w, h, &whole_stats);
    s.use_region = 1;
    for (int a = 0; a < 3; a++) {
        s.region_lo[a] = 0;
        s.region_hi[a] = v->dims[a] - 1;
    }
    s.region_hi[axis] = cut;
    float *lower = render(v, cam, &s, w, h, &lo_stats);
    s.region_lo[axis] = cut;
    s.region_hi[axis] = v->dims[axis] - 1;
    float *upper = render(v, cam, &s, w, h, &hi_stats);
    if (whole && lower && upper) {
        /* The boxes partition the lattice samples exactly. */
        CHECK(lo_stats.samples + hi_stats.samples == whole_stats.samples,
              "%s: samples %llu + %llu != %llu", what, (unsigned long long)lo_stats.samples,
              (unsigned long long)hi_stats.samples, (unsigned long long)whole_stats.samples);
        CHECK(lo_stats.samples > 0 && hi_stats.samples > 0, "%s: an empty half", what);
        float *sum = new_image(w, h);
        if (upper_in_front) over(upper, lower, sum, (size_t)w * h);
        else over(lower, upper, sum, (size_t)w * h);
        double max_diff = 0, max_alpha = 0;
        for (size_t i = 0; i < (size_t)4 * w * h; i++) {
            double d = fabs((double)sum[i] - (double)whole[i]);
            if (d > max_diff) max_diff = d;
            if (i % 4 == 3 && whole[i] > max_alpha) max_alpha = whole[i];
        }
        CHECK(max_diff <= bound, "%s, %s: halves over each other differ from the whole by "
              "%g", what, segcast_isa_name(isa), max_diff);
        CHECK(max_alpha > 0.2, "%s: nothing visible (max alpha %g)", what, max_alpha);
        free(sum);
    }
    free(whole);
    free(lower);
    free(upper);
}

static void test_region_halves_compose_to_whole(void)
{
    segcast_volume *v = shepp_logan_128();
    if (!v) {
        CHECK(0, "phantom volume");
        return;
    }
    /* The standard view -y (the half of larger y is in front), with the eye
     * a whole number of steps from the cut so that lattice points lie
     * exactly on the shared face: each must be taken by one half only. */
    const double eye_f[3] = {63.5, 200.0, 63.5}, center_f[3] = {63.5, 63.5, 63.5};
    const double up_f[3] = {0, 0, 1};
    segcast_camera *front = NULL;
    CHECK_STATUS(segcast_camera_create_orthographic(ctx, eye_f, center_f, up_f, 200.0, &front),
                 SEGCAST_OK);
    if (front) check_halves(v, front, 1, 64, 1, "looking -y, cut y = 64");
    /* An oblique orthographic view from the -x side (rays run towards +x,
     * so the lower half in x is in front), with a cut on a lattice-dense
     * face, and a perspective view from +z. */
    const double eye_o[3] = {-120, 30, 90}, center[3] = {63.5, 63.5, 63.5};
    const double up_z[3] = {0, 0, 1}, up_y[3] = {0, 1, 0};
    segcast_camera *oblique = NULL, *persp = NULL;
    CHECK_STATUS(segcast_camera_create_orthographic(ctx, eye_o, center, up_z, 190.0, &oblique),
                 SEGCAST_OK);
    if (oblique) check_halves(v, oblique, 0, 50, 0, "oblique orthographic, cut x = 50");
    const double eye_p[3] = {70, 40, 300};
    CHECK_STATUS(segcast_camera_create_perspective(ctx, eye_p, center, up_y, 45.0, &persp),
                 SEGCAST_OK);
    if (persp) check_halves(v, persp, 2, 77, 1, "perspective from +z, cut z = 77");
    segcast_camera_destroy(front);
    segcast_camera_destroy(oblique);
    segcast_camera_destroy(persp);
    segcast_volume_release(v);
}

/* --- Empty-space skipping ----------------------------------------------- */

/* Skipping is exact for TRC and fixed SRC (the skipped samples are
 * transparent), and in TRC every lattice point is either taken or
 * skipped.  Adaptive SRC may differ a little: a skipped run closes the
 * open segment. */
static void test_empty_space_skipping_exact(void)
{
    segcast_volume *v = shepp_logan_128();
    if (!v) {
        CHECK(0, "phantom volume");
        return;
    }
    const double eye[3] = {-90, 200, 150}, center[3] = {63.5, 63.5, 63.5}, up[3] = {0, 0, 1};
    segcast_camera *cam = NULL;
    CHECK_STATUS(segcast_camera_create_perspective(ctx, eye, center, up, 45.0, &cam),
                 SEGCAST_OK);
    const segcast_method methods[3] = {SEGCAST_TRC, SEGCAST_SRC_FIXED, SEGCAST_SRC};
    for (int m = 0; m < 3 && cam; m++) {
        segcast_settings s;
        segcast_settings_default(&s);
        s.method = methods[m];
        s.empty_space_skipping = 0;
        segcast_stats off = SEGCAST_STATS_INIT, on = SEGCAST_STATS_INIT;
        float *plain = render(v, cam, &s, 96, 96, &off);
        s.empty_space_skipping = 1;
        float *skipping = render(v, cam, &s, 96, 96, &on);
        if (plain && skipping) {
            CHECK(off.skipped_samples == 0, "skipped %llu with skipping off",
                  (unsigned long long)off.skipped_samples);
            if (methods[m] == SEGCAST_SRC) {
                double psnr;
                segcast_image_compare(plain, skipping, 96, 96, NULL, &psnr, NULL);
                CHECK(psnr >= MIN_PSNR_DB, "adaptive SRC with skipping: %.1f dB", psnr);
            } else {
                CHECK(memcmp(plain, skipping, sizeof(float) * 4 * 96 * 96) == 0,
                      "method %d: skipping changed the image", (int)methods[m]);
            }
            if (methods[m] == SEGCAST_TRC)
                CHECK(on.samples + on.skipped_samples == off.samples,
                      "TRC: %llu taken + %llu skipped != %llu lattice points",
                      (unsigned long long)on.samples, (unsigned long long)on.skipped_samples,
                      (unsigned long long)off.samples);
            if (m == 0)
                printf("     skipping: %llu of %llu TRC samples skipped\n",
                       (unsigned long long)on.skipped_samples, (unsigned long long)off.samples);
        }
        free(plain);
        free(skipping);
    }
    segcast_camera_destroy(cam);
    segcast_volume_release(v);
}

/* The default early termination (segcast.h): no channel of the output
 * moves by more than 1 - SEGCAST_DEFAULT_EARLY_STOP = 2^-9 against the
 * exact mode, over a background too, on the scalar and the best ISA; and
 * it does terminate rays. */
static void test_default_early_stop_within_bound(void)
{
    segcast_volume *v = shepp_logan_128();
    if (!v) {
        CHECK(0, "phantom volume");
        return;
    }
    segcast_camera *cam = NULL;
    CHECK_STATUS(segcast_camera_create_looking(ctx, v, "-y", "+z", 0.0, &cam), SEGCAST_OK);
    const segcast_method methods[3] = {SEGCAST_TRC, SEGCAST_SRC, SEGCAST_SRC_FIXED};
    const segcast_isa isas[2] = {SEGCAST_ISA_SCALAR, SEGCAST_ISA_AUTO};
    const double bound = 1.0 - SEGCAST_DEFAULT_EARLY_STOP;
    CHECK(bound == 1.0 / 512.0, "the default is 1 - 2^-9, not 1 - %g", bound);
    for (int i = 0; i < 2 && cam; i++)
        for (int m = 0; m < 3; m++) {
            segcast_settings s;
            segcast_settings_default(&s);
            s.method = methods[m];
            s.isa = isas[i];
            s.background[0] = 0.2f;
            s.background[1] = 0.9f;
            s.background[3] = 1.0f;
            segcast_stats fast = SEGCAST_STATS_INIT, exact = SEGCAST_STATS_INIT;
            float *def = render(v, cam, &s, 64, 64, &fast);
            s.early_stop = 1.0;
            float *ref = render(v, cam, &s, 64, 64, &exact);
            if (def && ref) {
                double max_diff = 0;
                for (size_t c = 0; c < (size_t)4 * 64 * 64; c++)
                    max_diff = fmax(max_diff, fabs((double)def[c] - (double)ref[c]));
                CHECK(max_diff <= bound, "method %d %s: default early_stop moves a channel "
                      "by %g > 2^-9", (int)methods[m], segcast_isa_name(isas[i]), max_diff);
                CHECK(fast.terminated_rays > 0 && fast.samples < exact.samples,
                      "method %d: the default terminated %llu rays, %llu of %llu samples",
                      (int)methods[m], (unsigned long long)fast.terminated_rays,
                      (unsigned long long)fast.samples, (unsigned long long)exact.samples);
            }
            free(def);
            free(ref);
        }
    segcast_camera_destroy(cam);
    segcast_volume_release(v);
}

int main(void)
{
    if (segcast_context_create(&ctx) != SEGCAST_OK ||
        segcast_tf_create_preset(ctx, "mri-soft", &mri_soft) != SEGCAST_OK) {
        printf("setup failed: %s\n", segcast_last_error(ctx));
        return 1;
    }
    RUN(test_src_vs_trc_shepp_logan);
    if (file_exists(CH2_PATH)) RUN(test_src_vs_trc_ch2);
    else SKIP(test_src_vs_trc_ch2, CH2_PATH " is not installed");
    RUN(test_threads_and_tiles_bit_identical);
    RUN(test_region_halves_compose_to_whole);
    RUN(test_empty_space_skipping_exact);
    RUN(test_default_early_stop_within_bound);
    segcast_tf_release(mri_soft);
    segcast_context_destroy(ctx);
    return TEST_SUMMARY();
}
