/* test_geometry.c -- where rays meet the volume and which lattice points
 * they take: degenerate volumes, anisotropic spacing, axis-parallel and
 * grazing rays, a camera inside the volume, NaN voxels, the opacity of a
 * homogeneous path, and the orientation of the standard camera. */
#include "check.h"
#include "internal.h"

#include <stdlib.h>
#include <string.h>

static segcast_context *ctx;
static segcast_tf *mri_soft;

static void *xmalloc(size_t n)
{
    void *p = malloc(n);
    if (!p) {
        fprintf(stderr, "out of memory\n");
        exit(2);
    }
    return p;
}

static segcast_volume *make_u8(const uint8_t *data, size_t nx, size_t ny, size_t nz,
                               const double spacing[3])
{
    const size_t dims[3] = {nx, ny, nz};
    segcast_volume *v = NULL;
    segcast_status st = segcast_volume_create(ctx, data, SEGCAST_UINT8, dims, spacing,
                                              SEGCAST_VOLUME_COPY, &v);
    CHECK(st == SEGCAST_OK, "volume: %s", segcast_last_error(ctx));
    return v;
}

static segcast_camera *ortho(const double eye[3], const double center[3], const double up[3],
                             double height)
{
    segcast_camera *c = NULL;
    segcast_status st = segcast_camera_create_orthographic(ctx, eye, center, up, height, &c);
    CHECK(st == SEGCAST_OK, "camera: %s", segcast_last_error(ctx));
    return c;
}

/* Settings that take every lattice point: TRC, no skipping, and a TF
 * that leaves zero voxels transparent so no ray stops early. */
static void counting_settings(segcast_settings *s)
{
    segcast_settings_default(s);
    s->method = SEGCAST_TRC;
    s->empty_space_skipping = 0;
    s->threads = 1;
}

/* Renders w x h and returns the image (caller frees), NULL on failure. */
static float *render_tf(const segcast_volume *v, const segcast_tf *tf,
                        const segcast_camera *cam, const segcast_settings *s, uint32_t w,
                        uint32_t h, segcast_stats *stats)
{
    float *img = xmalloc(sizeof(float) * 4 * w * h);
    segcast_status st = segcast_render(ctx, v, tf, cam, s, w, h, img, (size_t)4 * w * h, stats);
    CHECK(st == SEGCAST_OK, "render: %s: %s", segcast_status_name(st),
          segcast_last_error(ctx));
    if (st != SEGCAST_OK) {
        free(img);
        return NULL;
    }
    return img;
}

static float *render(const segcast_volume *v, const segcast_camera *cam,
                     const segcast_settings *s, uint32_t w, uint32_t h, segcast_stats *stats)
{
    return render_tf(v, mri_soft, cam, s, w, h, stats);
}

/* --- Degenerate volumes ----------------------------------------------- */

/* Every pixel is the background, no sample taken, every ray counted. */
static void check_background_only(const segcast_volume *v, const segcast_camera *cam,
                                  const char *what)
{
    const float bg[4] = {0.1f, 0.2f, 0.3f, 0.4f};
    const segcast_method methods[3] = {SEGCAST_TRC, SEGCAST_SRC, SEGCAST_SRC_FIXED};
    for (int m = 0; m < 3; m++) {
        segcast_settings s;
        segcast_settings_default(&s);
        s.method = methods[m];
        memcpy(s.background, bg, sizeof bg);
        segcast_stats st = SEGCAST_STATS_INIT;
        float *img = render(v, cam, &s, 9, 7, &st);
        if (!img) continue;
        CHECK(st.samples == 0, "%s, method %d: %llu samples", what, m,
              (unsigned long long)st.samples);
        CHECK(st.rays == 63, "%s: %llu rays", what, (unsigned long long)st.rays);
        int bad = 0;
        for (int p = 0; p < 63; p++)
            for (int c = 0; c < 4; c++) bad += img[4 * p + c] != bg[c];
        CHECK(bad == 0, "%s, method %d: %d channels are not the background", what, m, bad);
        free(img);
    }
}

static void test_single_voxel_is_background(void)
{
    const uint8_t voxel = 250;
    const double spacing[3] = {1, 1, 1};
    segcast_volume *v = make_u8(&voxel, 1, 1, 1, spacing);
    if (!v) return;
    segcast_camera *look = NULL, *persp = NULL;
    CHECK_STATUS(segcast_camera_create_looking(ctx, v, "-y", "+z", 0.0, &look), SEGCAST_OK);
    double height = 0;
    segcast_camera_info(look, NULL, NULL, NULL, NULL, &height);
    CHECK(height == 1.0, "a volume of zero extent gets view height 1, not %g", height);
    const double eye[3] = {0.3, -2, 0.1}, center[3] = {0, 0, 0}, up[3] = {0, 0, 1};
    CHECK_STATUS(segcast_camera_create_perspective(ctx, eye, center, up, 60, &persp),
                 SEGCAST_OK);
    if (look) check_background_only(v, look, "1x1x1, looking");
    if (persp) check_background_only(v, persp, "1x1x1, perspective");
    segcast_camera_destroy(look);
    segcast_camera_destroy(persp);
    segcast_volume_release(v);
}

static void test_line_and_slice_are_background(void)
{
    uint8_t voxels[9 * 9];
    memset(voxels, 250, sizeof voxels);
    const double spacing[3] = {1, 1, 1};
    segcast_volume *line = make_u8(voxels, 1, 9, 1, spacing);
    segcast_volume *slice = make_u8(voxels, 9, 9, 1, spacing);
    if (!line || !slice) return;
    /* A ray running exactly along the line (x = 0, z = 0) and views
     * across it: zero extent in x and z, so no sample anywhere. */
    const double along_eye[3] = {0, 20, 0}, along_center[3] = {0, 4, 0};
    const double up_z[3] = {0, 0, 1}, up_y[3] = {0, 1, 0};
    segcast_camera *along = ortho(along_eye, along_center, up_z, 1.0);
    segcast_camera *across = NULL;
    CHECK_STATUS(segcast_camera_create_looking(ctx, line, "-x", "+z", 0.0, &across),
                 SEGCAST_OK);
    if (along) check_background_only(line, along, "1x9x1 along");
    if (across) check_background_only(line, across, "1x9x1 across");
    const double top_eye[3] = {4, 4, 20}, top_center[3] = {4, 4, 0};
    segcast_camera *top = ortho(top_eye, top_center, up_y, 12.0);
    if (top) check_background_only(slice, top, "9x9x1 from above");
    segcast_camera_destroy(along);
    segcast_camera_destroy(across);
    segcast_camera_destroy(top);
    segcast_volume_release(line);
    segcast_volume_release(slice);
}

/* --- Anisotropic spacing ---------------------------------------------- */

/* f = g(i, j) + 3 z (world): linear in z, so trilinear interpolation of
 * 33 slices at spacing 1 and of 17 slices at spacing 2 gives the same
 * field, and both boxes span the same world box. */
static segcast_volume *linear_in_z(size_t nz, double sz)
{
    const size_t nx = 20, ny = 18;
    float *f = xmalloc(sizeof(float) * nx * ny * nz);
    for (size_t k = 0; k < nz; k++)
        for (size_t j = 0; j < ny; j++)
            for (size_t i = 0; i < nx; i++)
                f[i + nx * (j + ny * k)] =
                    (float)(40 + 30 * ((i * 7 + j * 3) % 5)) + 3.0f * (float)((double)k * sz);
    const size_t dims[3] = {nx, ny, nz};
    const double spacing[3] = {1, 1, sz};
    segcast_volume *v = NULL;
    CHECK_STATUS(segcast_volume_create(ctx, f, SEGCAST_FLOAT32, dims, spacing,
                                       SEGCAST_VOLUME_COPY, &v), SEGCAST_OK);
    free(f);
    return v;
}

static void test_anisotropic_spacing_same_object(void)
{
    segcast_volume *fine = linear_in_z(33, 1.0), *coarse = linear_in_z(17, 2.0);
    if (!fine || !coarse) return;
    const double eye[3] = {-30, -25, 60}, center[3] = {9.5, 8.5, 16}, up[3] = {0, 0, 1};
    segcast_camera *cam = NULL;
    CHECK_STATUS(segcast_camera_create_perspective(ctx, eye, center, up, 50, &cam),
                 SEGCAST_OK);
    const segcast_method methods[2] = {SEGCAST_TRC, SEGCAST_SRC_FIXED};
    for (int m = 0; m < 2 && cam; m++) {
        segcast_settings s;
        counting_settings(&s);
        s.method = methods[m];
        segcast_stats a = SEGCAST_STATS_INIT, b = SEGCAST_STATS_INIT;
        float *ia = render(fine, cam, &s, 48, 40, &a);
        float *ib = render(coarse, cam, &s, 48, 40, &b);
        if (ia && ib) {
            /* The same world lattice inside the same world box. */
            CHECK(a.samples == b.samples && a.samples > 0, "samples %llu vs %llu",
                  (unsigned long long)a.samples, (unsigned long long)b.samples);
            double max_diff = 0, max_alpha = 0;
            for (size_t i = 0; i < 4 * 48 * 40; i++) {
                double d = fabs((double)ia[i] - (double)ib[i]);
                if (d > max_diff) max_diff = d;
                if (i % 4 == 3 && ia[i] > max_alpha) max_alpha = ia[i];
            }
            CHECK(max_diff <= 1e-4, "method %d: spacing (1,1,2) differs by %g", m, max_diff);
            CHECK(max_alpha > 0.5, "method %d: max alpha %g: not a real test", m, max_alpha);
        }
        free(ia);
        free(ib);
    }
    segcast_camera_destroy(cam);
    segcast_volume_release(fine);
    segcast_volume_release(coarse);
}

/* --- Axis-parallel and grazing rays ------------------------------------ */

enum { NX = 9, NY = 13, NZ = 17 };

static segcast_volume *zero_box(void)
{
    static uint8_t zeros[NX * NY * NZ];
    const double spacing[3] = {1, 1, 1};
    return make_u8(zeros, NX, NY, NZ, spacing);
}

/* Samples taken by the rays of a w x h orthographic view. */
static uint64_t samples_of(const segcast_volume *v, const double eye[3], const double center[3],
                           const double up[3], double height, uint32_t w, uint32_t h)
{
    segcast_camera *cam = ortho(eye, center, up, height);
    if (!cam) return 0;
    segcast_settings s;
    counting_settings(&s);
    segcast_stats st = SEGCAST_STATS_INIT;
    float *img = render(v, cam, &s, w, h, &st);
    free(img);
    segcast_camera_destroy(cam);
    return st.samples;
}

static void test_axis_parallel_sample_counts(void)
{
    segcast_volume *v = zero_box();
    if (!v) return;
    const size_t n[3] = {NX, NY, NZ};
    const double mid[3] = {4, 6, 8};
    for (int a = 0; a < 3; a++) {
        for (int sign = -1; sign <= 1; sign += 2) {
            /* The eye a whole number of steps (dt = 0.5) before the entry
             * face: both faces carry a lattice point, 2 (n - 1) + 1 in all;
             * a quarter step more: 2 (n - 1). */
            for (int quarter = 0; quarter <= 1; quarter++) {
                double gap = 10.0 + 0.25 * quarter;
                double eye[3] = {mid[0], mid[1], mid[2]};
                eye[a] = sign > 0 ? -gap : (double)(n[a] - 1) + gap;
                double center[3] = {mid[0], mid[1], mid[2]};
                double up[3] = {0, 0, 0};
                up[(a + 1) % 3] = 1;
                /* 4 x 4 rays, all well inside the cross-section. */
                uint64_t got = samples_of(v, eye, center, up, 2.0, 4, 4);
                uint64_t per_ray = 2 * (n[a] - 1) + (quarter ? 0 : 1);
                CHECK(got == 16 * per_ray, "axis %d sign %d gap %g: %llu samples, want 16 x "
                      "%llu", a, sign, gap, (unsigned long long)got,
                      (unsigned long long)per_ray);
            }
        }
    }
    segcast_volume_release(v);
}

/* One ray: a 1 x 1 orthographic image, whose ray starts at the eye. */
static uint64_t one_ray(const segcast_volume *v, double ex, double ey, double ez,
                        double cx, double cy, double cz)
{
    const double eye[3] = {ex, ey, ez}, center[3] = {cx, cy, cz}, up[3] = {0, 0, 1};
    return samples_of(v, eye, center, up, 1.0, 1, 1);
}

static void test_grazing_rays(void)
{
    segcast_volume *v = zero_box();
    if (!v) return;
    const uint64_t along_x = 2 * (NX - 1) + 1; /* eye 10 = 20 steps before x = 0 */
    /* Along the edges y = 0, z = 0 and y = NY-1, z = NZ-1, and along the
     * face y = 0: the closed box takes them like interior rays. */
    CHECK(one_ray(v, -10, 0, 0, 0, 0, 0) == along_x, "edge y = 0, z = 0");
    CHECK(one_ray(v, -10, NY - 1, NZ - 1, 0, NY - 1, NZ - 1) == along_x, "edge at the top");
    CHECK(one_ray(v, -10, 0, 5, 0, 0, 5) == along_x, "face y = 0");
    CHECK(one_ray(v, 18, NY - 1, 3, 8, NY - 1, 3) == along_x, "face y = NY-1, towards -x");
    /* Just outside those: nothing. */
    CHECK(one_ray(v, -10, -1e-9, 0, 0, -1e-9, 0) == 0, "just below y = 0");
    CHECK(one_ray(v, -10, NY - 1 + 1e-9, 5, 0, NY - 1 + 1e-9, 5) == 0, "just above the top");
    /* A diagonal ray on the face z = 0 takes as many samples as the same
     * path at z = 1 inside. */
    uint64_t inside = one_ray(v, -3, -1, 1, 1, 3, 1), on_face = one_ray(v, -3, -1, 0, 1, 3, 0);
    CHECK(inside > 0 && on_face == inside, "diagonal on the face: %llu vs %llu inside",
          (unsigned long long)on_face, (unsigned long long)inside);
    /* Direction (3, -4, 0) / 5 from (-3, 4, 1) touches the box only on the
     * edge x = 0, y = 0, at t = 5: lattice point k = 10 lies on it. */
    uint64_t corner = one_ray(v, -3, 4, 1, 0, 0, 1);
    CHECK(corner == 1, "ray grazing the edge x = y = 0: %llu samples, want 1",
          (unsigned long long)corner);
    segcast_volume_release(v);
}

/* Samples of one ray (1 x 1 orthographic image from eye towards center)
 * inside the region [lo, hi] of the zero box. */
static uint64_t region_ray(const segcast_volume *v, const double eye[3],
                           const double center[3], const size_t lo[3], const size_t hi[3])
{
    const double up[3] = {0, 0, 1};
    segcast_camera *cam = ortho(eye, center, up, 1.0);
    if (!cam) return 0;
    segcast_settings s;
    counting_settings(&s);
    if (lo) {
        s.use_region = 1;
        memcpy(s.region_lo, lo, sizeof s.region_lo);
        memcpy(s.region_hi, hi, sizeof s.region_hi);
    }
    segcast_stats st = SEGCAST_STATS_INIT;
    free(render(v, cam, &s, 1, 1, &st));
    segcast_camera_destroy(cam);
    return st.samples;
}

static void test_region_faces_partition_grazing_rays(void)
{
    segcast_volume *v = zero_box();
    if (!v) return;
    /* Regions x in [0, 4) and [4, 8]: rays along y that run in the face
     * x = 4 or cross it at slopes down to 1e-16, where positions change by
     * less than one ulp per step, take each lattice point exactly once. */
    const size_t lo_a[3] = {0, 0, 0}, hi_a[3] = {4, NY - 1, NZ - 1};
    const size_t lo_b[3] = {4, 0, 0}, hi_b[3] = {NX - 1, NY - 1, NZ - 1};
    const double slopes[6] = {0, 1e-13, -1e-13, 1e-16, -1e-16, 3e-15};
    for (int i = 0; i < 6; i++) {
        double sl = slopes[i];
        /* Crossing x = 4 at y = 5, inside the box (y in [0, 12]). */
        const double eye[3] = {4 - 15 * sl, -10, 8}, center[3] = {4 - 5 * sl, 0, 8};
        uint64_t whole = region_ray(v, eye, center, NULL, NULL);
        uint64_t a = region_ray(v, eye, center, lo_a, hi_a);
        uint64_t b = region_ray(v, eye, center, lo_b, hi_b);
        CHECK(whole == 2 * (NY - 1) + 1, "slope %g: %llu samples", sl,
              (unsigned long long)whole);
        CHECK(a + b == whole, "slope %g: %llu + %llu samples in the halves, %llu in all", sl,
              (unsigned long long)a, (unsigned long long)b, (unsigned long long)whole);
        if (sl == 0) CHECK(a == 0, "the face x = 4 belongs to the upper box, not the lower");
    }
    segcast_volume_release(v);
}

/* --- Camera inside the volume ------------------------------------------ */

static void test_camera_inside_sees_only_in_front(void)
{
    /* Material (200) where x <= 7, empty (0) where x >= 9. */
    enum { N = 17 };
    static uint8_t voxels[N * N * N];
    for (int k = 0; k < N; k++)
        for (int j = 0; j < N; j++)
            for (int i = 0; i < N; i++) voxels[i + N * (j + N * k)] = i <= 7 ? 200 : 0;
    const double spacing[3] = {1, 1, 1};
    segcast_volume *v = make_u8(voxels, N, N, N, spacing);
    if (!v) return;
    const double eye[3] = {10, 8, 8}, up[3] = {0, 0, 1};
    const double to_empty[3] = {16, 8, 8}, to_material[3] = {0, 8, 8};
    segcast_settings s;
    counting_settings(&s);
    for (int proj = 0; proj < 2; proj++) {
        for (int dir = 0; dir < 2; dir++) {
            const double *center = dir == 0 ? to_empty : to_material;
            segcast_camera *cam = NULL;
            if (proj == 0) cam = ortho(eye, center, up, 4.0);
            else
                CHECK_STATUS(segcast_camera_create_perspective(ctx, eye, center, up, 60, &cam),
                             SEGCAST_OK);
            if (!cam) continue;
            segcast_stats st = SEGCAST_STATS_INIT;
            float *img = render(v, cam, &s, 8, 8, &st);
            if (img) {
                double max_alpha = 0;
                for (int p = 0; p < 64; p++)
                    if (img[4 * p + 3] > max_alpha) max_alpha = img[4 * p + 3];
                if (dir == 0) {
                    /* Material is only behind the eye (plane). */
                    CHECK(max_alpha == 0.0, "projection %d: sees behind it (alpha %g)", proj,
                          max_alpha);
                    if (proj == 0)
                        CHECK(st.samples == 64 * 13, "orthographic from x = 10: %llu samples, "
                              "want 64 x 13 (t = 0 .. 6)", (unsigned long long)st.samples);
                } else {
                    CHECK(max_alpha > 0.5, "projection %d: the material in front is not "
                          "seen (alpha %g)", proj, max_alpha);
                }
                CHECK(st.samples > 0, "projection %d: no samples from inside", proj);
                free(img);
            }
            segcast_camera_destroy(cam);
        }
    }
    segcast_volume_release(v);
}

/* --- NaN voxels ------------------------------------------------------- */

static void test_nan_voxels_give_no_nan_pixel(void)
{
    enum { N = 16 };
    float *f = xmalloc(sizeof(float) * N * N * N);
    for (int i = 0; i < N * N * N; i++)
        f[i] = (i % 53 == 3) ? NAN : (float)(60 + (i * 37) % 190);
    const size_t dims[3] = {N, N, N};
    const double spacing[3] = {1, 1, 1};
    segcast_volume *v = NULL;
    CHECK_STATUS(segcast_volume_create(ctx, f, SEGCAST_FLOAT32, dims, spacing,
                                       SEGCAST_VOLUME_COPY, &v), SEGCAST_OK);
    free(f);
    if (!v) return;
    double lo, hi;
    segcast_volume_info(v, NULL, NULL, NULL, &lo, &hi);
    CHECK(lo == 60 && hi <= 249 && hi >= 240, "range ignoring NaN: %g .. %g", lo, hi);
    segcast_camera *cam = NULL;
    CHECK_STATUS(segcast_camera_create_looking(ctx, v, "+x", "+z", 0.0, &cam), SEGCAST_OK);
    for (int variant = 0; variant < 6 && cam; variant++) {
        segcast_settings s;
        segcast_settings_default(&s);
        s.method = variant == 0 ? SEGCAST_TRC : variant == 5 ? SEGCAST_SRC_FIXED : SEGCAST_SRC;
        if (variant == 2) s.representative = SEGCAST_REP_FIRST;
        if (variant == 3) s.representative = SEGCAST_REP_MEAN;
        if (variant == 4) s.gradient_similarity = 2.0;
        if (variant >= 1 && variant <= 4) s.similarity = 400; /* long segments */
        segcast_stats st = SEGCAST_STATS_INIT;
        float *img = render(v, cam, &s, 20, 20, &st);
        if (!img) continue;
        int nans = 0;
        double alpha = 0;
        for (int i = 0; i < 4 * 400; i++) nans += img[i] != img[i];
        for (int p = 0; p < 400; p++) alpha += img[4 * p + 3];
        CHECK(nans == 0, "variant %d: %d NaN channels", variant, nans);
        CHECK(alpha > 10, "variant %d: nothing visible", variant);
        free(img);
    }
    segcast_camera_destroy(cam);
    segcast_volume_release(v);
}

/* --- A homogeneous path ------------------------------------------------ */

/* Along x through a box of constant value with TF opacity a (per unit
 * world length), entering a half step off the lattice so that the N
 * samples stand for a path of exactly L = N dt: A = 1 - (1 - a)^(L/unit). */
static void check_homogeneous(double sx, double unit, segcast_method method)
{
    const double a = 0.3;
    const size_t nx = (size_t)(10.0 / sx) + 1; /* L = 10 world units */
    uint8_t *vox = xmalloc(nx * 5 * 5);
    memset(vox, 100, nx * 5 * 5);
    const double spacing[3] = {sx, 1, 1};
    segcast_volume *v = make_u8(vox, nx, 5, 5, spacing);
    free(vox);
    const float table[8] = {0.5f, 0.5f, 0.5f, (float)a, 0.5f, 0.5f, 0.5f, (float)a};
    segcast_tf *tf = NULL;
    CHECK_STATUS(segcast_tf_create_table(ctx, table, 2, 0, 255, unit, &tf), SEGCAST_OK);
    segcast_settings s;
    counting_settings(&s);
    s.method = method;
    double dt = s.step * (sx < 1 ? sx : 1);
    const double eye[3] = {-10 - dt / 2, 2, 2}, center[3] = {0, 2, 2}, up[3] = {0, 0, 1};
    segcast_camera *cam = ortho(eye, center, up, 1.0);
    if (v && tf && cam) {
        segcast_stats st = SEGCAST_STATS_INIT;
        float *img = render_tf(v, tf, cam, &s, 1, 1, &st);
        if (img) {
            double want = 1.0 - pow(1.0 - a, 10.0 / unit);
            uint64_t want_samples = method == SEGCAST_SRC_FIXED ? (uint64_t)(10 / dt + 2) / 3
                                                                : (uint64_t)(10 / dt);
            CHECK(st.samples == want_samples, "sx %g method %d: %llu samples, want %llu", sx,
                  (int)method, (unsigned long long)st.samples,
                  (unsigned long long)want_samples);
            CHECK_NEAR(img[3], want, 1e-5, "opacity of the path");
            CHECK_NEAR(img[0], 0.5 * want, 1e-5, "premultiplied red");
            free(img);
        }
    }
    segcast_camera_destroy(cam);
    segcast_tf_release(tf);
    segcast_volume_release(v);
}

static void test_homogeneous_opacity_over_path(void)
{
    const segcast_method methods[3] = {SEGCAST_TRC, SEGCAST_SRC, SEGCAST_SRC_FIXED};
    for (int m = 0; m < 3; m++) {
        check_homogeneous(1.0, 1.0, methods[m]);
        check_homogeneous(0.5, 1.0, methods[m]);
        check_homogeneous(1.0, 2.5, methods[m]);
    }
}

/* --- The standard camera ----------------------------------------------- */

static void test_standard_camera_right_is_minus_x(void)
{
    enum { N = 32 };
    static uint8_t voxels[N * N * N];
    /* A blob at small x and large z, centred in y. */
    for (int k = 22; k <= 28; k++)
        for (int j = 12; j <= 20; j++)
            for (int i = 2; i <= 8; i++) voxels[i + N * (j + N * k)] = 220;
    const double spacing[3] = {1, 1, 1};
    segcast_volume *v = make_u8(voxels, N, N, N, spacing);
    segcast_camera *cam = NULL;
    CHECK_STATUS(segcast_camera_create_looking(ctx, v, "-y", "+z", 0.0, &cam), SEGCAST_OK);
    if (!v || !cam) return;
    CHECK(cam->right[0] == -1.0 && cam->right[1] == 0.0 && cam->right[2] == 0.0,
          "right (%g, %g, %g)", cam->right[0], cam->right[1], cam->right[2]);
    CHECK(cam->up[2] == 1.0 && cam->dir[1] == -1.0, "up or dir wrong");
    double eye[3];
    segcast_camera_info(cam, NULL, eye, NULL, NULL, NULL);
    CHECK(eye[1] > N - 1, "the eye (y = %g) is not outside on the +y side", eye[1]);
    segcast_settings s;
    segcast_settings_default(&s);
    segcast_stats st = SEGCAST_STATS_INIT;
    float *img = render(v, cam, &s, N, N, &st);
    if (img) {
        double sum = 0, sx = 0, sy = 0;
        for (int y = 0; y < N; y++)
            for (int x = 0; x < N; x++) {
                double a = img[4 * (y * N + x) + 3];
                sum += a;
                sx += a * x;
                sy += a * y;
            }
        CHECK(sum > 1, "the blob is not visible");
        if (sum > 0) {
            /* Small x appears on the right, large z at the top (row 0). */
            CHECK(sx / sum > 0.6 * N, "blob at column %g: small x is not on the right",
                  sx / sum);
            CHECK(sy / sum < 0.4 * N, "blob at row %g: large z is not at the top", sy / sum);
        }
        free(img);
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
    RUN(test_single_voxel_is_background);
    RUN(test_line_and_slice_are_background);
    RUN(test_anisotropic_spacing_same_object);
    RUN(test_axis_parallel_sample_counts);
    RUN(test_grazing_rays);
    RUN(test_region_faces_partition_grazing_rays);
    RUN(test_camera_inside_sees_only_in_front);
    RUN(test_nan_voxels_give_no_nan_pixel);
    RUN(test_homogeneous_opacity_over_path);
    RUN(test_standard_camera_right_is_minus_x);
    segcast_tf_release(mri_soft);
    segcast_context_destroy(ctx);
    return TEST_SUMMARY();
}
