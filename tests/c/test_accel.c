/* test_accel.c -- empty-space skipping (lib/accel.c).
 *
 * Skipping must be invisible for TRC and fixed SRC: images bit for bit the
 * same with it on and off, on every ISA this machine runs, including
 * volumes whose only visible voxels sit on brick faces (a sample reads the
 * 8 voxels of its cell, so the grid must count a brick's face voxels) and
 * float volumes with NaN.  Adaptive SRC may differ a little (a skipped run
 * ends a segment).  Skipping must happen where there is empty space, the
 * per-TF part must be rebuilt when the TF, step or volume change (a TF that
 * shows everything, one that shows nothing, and back), the walk functions
 * must agree with each other and only ever pass over samples that classify
 * to alpha 0, and contexts sharing a volume may build its grid at once. */
#include "check.h"
#include "compose.h"

#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#define W 48
#define H 40

static segcast_context *ctx;

static const segcast_isa isas[] = {SEGCAST_ISA_SCALAR, SEGCAST_ISA_SSE2, SEGCAST_ISA_AVX2,
                                   SEGCAST_ISA_AVX512};
#define ISA_COUNT (sizeof isas / sizeof isas[0])

/* --- Scenes ---------------------------------------------------------------- */

/* 8-bit ball of noisy tissue (values 60..250) in air (0..20), with a
 * ventricle-like hole of air: empty space outside and inside. */
static uint8_t ball_value(size_t i, size_t j, size_t k)
{
    double x = ((double)i - 24.0) / 22.0, y = ((double)j - 22.0) / 20.0,
           z = ((double)k - 20.0) / 18.0;
    double r2 = x * x + y * y + z * z;
    unsigned h = (unsigned)(i * 2654435761u) ^ (unsigned)(j * 40503u) ^ (unsigned)(k * 97u);
    if (r2 > 0.8 || (x - 0.1) * (x - 0.1) + y * y + z * z < 0.05) return (uint8_t)(h % 21);
    return (uint8_t)(60 + (h >> 3) % 40 + (unsigned)(150.0 * (0.8 - r2)));
}

static segcast_volume *ball_volume(void)
{
    static uint8_t v[50 * 45 * 41];
    const size_t dims[3] = {50, 45, 41};
    const double spacing[3] = {1.0, 1.0, 1.0};
    for (size_t k = 0; k < dims[2]; k++)
        for (size_t j = 0; j < dims[1]; j++)
            for (size_t i = 0; i < dims[0]; i++)
                v[i + dims[0] * (j + dims[1] * k)] = ball_value(i, j, k);
    segcast_volume *vol = NULL;
    CHECK_STATUS(segcast_volume_create(ctx, v, SEGCAST_UINT8, dims, spacing,
                                       SEGCAST_VOLUME_COPY, &vol), SEGCAST_OK);
    return vol;
}

/* Air everywhere except single bright voxels on brick faces, edges and
 * corners (bricks are 8 cells: faces at multiples of 8) and at the last
 * voxels: a grid that forgot the trilinear footprint skips their glow. */
static segcast_volume *sparse_volume(segcast_dtype type)
{
    static float f[33 * 25 * 19];
    static uint16_t u[33 * 25 * 19];
    const size_t dims[3] = {33, 25, 19};
    const double spacing[3] = {1.0, 1.0, 1.0};
    const size_t hot[][3] = {{8, 8, 8},  {16, 3, 5},  {5, 16, 9}, {3, 7, 16},
                             {24, 24, 18}, {32, 0, 0}, {0, 24, 18}, {8, 20, 12},
                             {31, 17, 8}, {7, 9, 17}};
    for (size_t n = 0; n < dims[0] * dims[1] * dims[2]; n++) {
        f[n] = n % 11 == 3 ? NAN : 0.0f; /* NaN air: transparent too */
        u[n] = 0;
    }
    for (size_t h = 0; h < sizeof hot / sizeof hot[0]; h++) {
        size_t n = hot[h][0] + dims[0] * (hot[h][1] + dims[1] * hot[h][2]);
        f[n] = 1.0f;
        u[n] = 255;
    }
    segcast_volume *vol = NULL;
    CHECK_STATUS(segcast_volume_create(ctx, type == SEGCAST_FLOAT32 ? (const void *)f :
                                       (const void *)u, type, dims, spacing,
                                       SEGCAST_VOLUME_COPY, &vol), SEGCAST_OK);
    return vol;
}

/* Opacity 0 up to `from` (of [lo, hi]), then a ramp to 0.5. */
static segcast_tf *tf_from(double lo, double hi, double from)
{
    const double opacity[] = {from, 0.0, from + 0.1 * (hi - lo), 0.3, hi, 0.5};
    const double color[] = {lo, 1.0, 0.6, 0.3, hi, 0.3, 0.6, 1.0};
    segcast_tf *tf = NULL;
    CHECK_STATUS(segcast_tf_create_points(ctx, opacity, 3, color, 2, lo, hi, 256, 1.0, &tf),
                 SEGCAST_OK);
    return tf;
}

/* Constant opacity a: a > 0 shows everything, a = 0 nothing. */
static segcast_tf *tf_constant(float a)
{
    float rgba[8] = {0.9f, 0.5f, 0.2f, a, 0.2f, 0.5f, 0.9f, a};
    segcast_tf *tf = NULL;
    CHECK_STATUS(segcast_tf_create_table(ctx, rgba, 2, 0.0, 255.0, 1.0, &tf), SEGCAST_OK);
    return tf;
}

static segcast_camera *oblique_camera(const segcast_volume *v)
{
    size_t d[3];
    segcast_volume_info(v, d, NULL, NULL, NULL, NULL);
    const double center[3] = {(double)(d[0] - 1) / 2, (double)(d[1] - 1) / 2,
                              (double)(d[2] - 1) / 2};
    const double eye[3] = {center[0] + 70.0, center[1] - 45.0, center[2] + 30.0};
    const double up[3] = {0.0, 0.3, 1.0};
    segcast_camera *cam = NULL;
    CHECK_STATUS(segcast_camera_create_orthographic(ctx, eye, center, up, 60.0, &cam),
                 SEGCAST_OK);
    return cam;
}

static segcast_status render(const segcast_volume *v, const segcast_tf *tf,
                             const segcast_camera *cam, segcast_method method,
                             segcast_isa isa, int skip, double step, float *img,
                             segcast_stats *stats)
{
    segcast_settings s;
    segcast_settings_default(&s);
    s.method = method;
    s.isa = isa;
    s.empty_space_skipping = skip;
    s.step = step;
    s.threads = 2;
    s.tile_size = 16;
    segcast_status st = segcast_render(ctx, v, tf, cam, &s, W, H, img, 4 * W * H, stats);
    CHECK(st == SEGCAST_OK, "render: %s", segcast_last_error(ctx));
    return st;
}

/* Skipping on against off: bit for bit for TRC and fixed SRC; returns the
 * skipped count (of the TRC render). */
static uint64_t on_off_exact(const segcast_volume *v, const segcast_tf *tf,
                             const segcast_camera *cam, segcast_isa isa, double step,
                             const char *what)
{
    static float off[4 * W * H], on[4 * W * H];
    const segcast_method methods[] = {SEGCAST_TRC, SEGCAST_SRC_FIXED};
    uint64_t skipped = 0;
    for (size_t m = 0; m < 2; m++) {
        segcast_stats a = SEGCAST_STATS_INIT, b = SEGCAST_STATS_INIT;
        if (render(v, tf, cam, methods[m], isa, 0, step, off, &a) != SEGCAST_OK ||
            render(v, tf, cam, methods[m], isa, 1, step, on, &b) != SEGCAST_OK)
            return 0;
        CHECK(memcmp(off, on, sizeof on) == 0, "%s, %s, %s: skipping changed the image",
              what, m ? "fixed SRC" : "TRC", segcast_isa_name(isa));
        CHECK(a.skipped_samples == 0, "%s: skipped %llu with skipping off", what,
              (unsigned long long)a.skipped_samples);
        if (m == 0) {
            /* TRC takes every lattice point or skips it. */
            CHECK(b.samples + b.skipped_samples == a.samples, "%s, %s: %llu taken + %llu "
                  "skipped != %llu lattice points", what, segcast_isa_name(isa),
                  (unsigned long long)b.samples, (unsigned long long)b.skipped_samples,
                  (unsigned long long)a.samples);
            skipped = b.skipped_samples;
        }
    }
    return skipped;
}

/* --- Tests ------------------------------------------------------------------ */

static void test_exact_and_skipping(void)
{
    segcast_volume *v = ball_volume();
    segcast_tf *tf = NULL;
    segcast_tf_create_preset(ctx, "mri-soft", &tf);
    segcast_camera *cam = oblique_camera(v);
    if (!v || !tf || !cam) return;
    for (size_t i = 0; i < ISA_COUNT; i++) {
        if (!segcast_isa_supported(isas[i])) continue;
        uint64_t skipped = on_off_exact(v, tf, cam, isas[i], 0.5, "ball");
        CHECK(skipped > 10000, "ball, %s: only %llu samples skipped",
              segcast_isa_name(isas[i]), (unsigned long long)skipped);
        on_off_exact(v, tf, cam, isas[i], 0.3, "ball, step 0.3");
        /* Steps longer than a brick: the walk tests each point's brick
         * instead of crossing boxes of bricks (accel.c, walk). */
        CHECK(on_off_exact(v, tf, cam, isas[i], 16.0, "ball, step 16") > 0,
              "ball, step 16, %s: nothing skipped", segcast_isa_name(isas[i]));
    }
    segcast_camera_destroy(cam);
    segcast_tf_release(tf);
    segcast_volume_release(v);
}

static void test_trilinear_footprint(void)
{
    const segcast_dtype types[] = {SEGCAST_UINT16, SEGCAST_FLOAT32};
    for (size_t t = 0; t < 2; t++) {
        segcast_volume *v = sparse_volume(types[t]);
        double hi = types[t] == SEGCAST_FLOAT32 ? 1.0 : 255.0;
        segcast_tf *tf = tf_from(0.0, hi, 0.0); /* opaque as soon as above 0 */
        segcast_camera *cam = oblique_camera(v);
        if (!v || !tf || !cam) return;
        for (size_t i = 0; i < ISA_COUNT; i++) {
            if (!segcast_isa_supported(isas[i])) continue;
            uint64_t skipped = on_off_exact(v, tf, cam, isas[i], 0.25,
                                            t ? "sparse float32 with NaN" : "sparse uint16");
            CHECK(skipped > 0, "sparse: nothing skipped");
        }
        segcast_camera_destroy(cam);
        segcast_tf_release(tf);
        segcast_volume_release(v);
    }
}

/* Adaptive SRC: a skipped run ends the open segment, so the images may
 * differ, but only slightly. */
static void test_adaptive_src_close(void)
{
    static float off[4 * W * H], on[4 * W * H];
    segcast_volume *v = ball_volume();
    segcast_tf *tf = NULL;
    segcast_tf_create_preset(ctx, "mri-soft", &tf);
    segcast_camera *cam = oblique_camera(v);
    if (!v || !tf || !cam) return;
    for (size_t i = 0; i < ISA_COUNT; i++) {
        if (!segcast_isa_supported(isas[i])) continue;
        segcast_stats a = SEGCAST_STATS_INIT, b = SEGCAST_STATS_INIT;
        render(v, tf, cam, SEGCAST_SRC, isas[i], 0, 0.5, off, &a);
        render(v, tf, cam, SEGCAST_SRC, isas[i], 1, 0.5, on, &b);
        double psnr = 0.0, max_error = 1.0;
        segcast_image_compare(off, on, W, H, NULL, &psnr, &max_error);
        CHECK(psnr >= 50.0 && max_error < 0.02, "%s: SRC with skipping %.1f dB, max error "
              "%.4f against without", segcast_isa_name(isas[i]), psnr, max_error);
        CHECK(b.skipped_samples > 10000, "SRC: only %llu skipped",
              (unsigned long long)b.skipped_samples);
    }
    segcast_camera_destroy(cam);
    segcast_tf_release(tf);
    segcast_volume_release(v);
}

/* One context, one volume, the TF (and step) changing between renders:
 * the per-TF table must follow. */
static void test_tf_change_rebuilds(void)
{
    static float ref[4 * W * H], img[4 * W * H];
    segcast_volume *v = ball_volume();
    segcast_tf *all = tf_constant(0.05f), *none = tf_constant(0.0f), *band = NULL;
    segcast_tf_create_preset(ctx, "mri-soft", &band);
    segcast_camera *cam = oblique_camera(v);
    if (!v || !all || !none || !band || !cam) return;
    for (size_t i = 0; i < ISA_COUNT; i++) {
        if (!segcast_isa_supported(isas[i])) continue;
        const segcast_isa isa = isas[i];
        segcast_stats off = SEGCAST_STATS_INIT, on = SEGCAST_STATS_INIT;
        for (int round = 0; round < 2; round++) {
            /* Everything visible: nothing to skip, the same image. */
            render(v, all, cam, SEGCAST_TRC, isa, 0, 0.5, ref, &off);
            render(v, all, cam, SEGCAST_TRC, isa, 1, 0.5, img, &on);
            CHECK(on.skipped_samples == 0 && on.samples == off.samples, "all visible, %s: "
                  "skipped %llu", segcast_isa_name(isa), (unsigned long long)on.skipped_samples);
            CHECK(memcmp(ref, img, sizeof img) == 0, "all visible: image differs");
            /* Nothing visible: every lattice point skipped, the background. */
            render(v, none, cam, SEGCAST_TRC, isa, 1, 0.5, img, &on);
            CHECK(on.samples == 0 && on.skipped_samples == off.samples, "none visible, %s: "
                  "%llu taken, %llu skipped of %llu", segcast_isa_name(isa),
                  (unsigned long long)on.samples, (unsigned long long)on.skipped_samples,
                  (unsigned long long)off.samples);
            int background = 1;
            for (size_t p = 0; p < 4 * W * H; p++) background &= img[p] == 0.0f;
            CHECK(background, "none visible: not the background");
            /* A band, then a band at another step: exact again. */
            CHECK(on_off_exact(v, band, cam, isa, 0.5, "band after none") > 0,
                  "band: nothing skipped");
            CHECK(on_off_exact(v, band, cam, isa, 0.7, "band at step 0.7") > 0,
                  "band at 0.7: nothing skipped");
        }
    }
    segcast_camera_destroy(cam);
    segcast_tf_release(all);
    segcast_tf_release(none);
    segcast_tf_release(band);
    segcast_volume_release(v);
}

/* One context alternating between two volumes. */
static void test_volume_change_rebuilds(void)
{
    segcast_volume *a = ball_volume(), *b = sparse_volume(SEGCAST_UINT16);
    segcast_tf *tf = tf_from(0.0, 255.0, 30.0);
    segcast_camera *ca = oblique_camera(a), *cb = oblique_camera(b);
    if (!a || !b || !tf || !ca || !cb) return;
    for (int round = 0; round < 2; round++) {
        on_off_exact(a, tf, ca, SEGCAST_ISA_SCALAR, 0.5, "ball after sparse");
        on_off_exact(b, tf, cb, SEGCAST_ISA_SCALAR, 0.5, "sparse after ball");
    }
    segcast_camera_destroy(ca);
    segcast_camera_destroy(cb);
    segcast_tf_release(tf);
    segcast_volume_release(a);
    segcast_volume_release(b);
}

/* The six views along the volume's axes (the walk's runs along an axis,
 * accel.c), into cams; 0 when one could not be made. */
static int axis_cameras(const segcast_volume *v, segcast_camera *cams[6])
{
    static const char *const look[6] = {"+x", "-x", "+y", "-y", "+z", "-z"};
    int ok = 1;
    for (int i = 0; i < 6; i++) {
        cams[i] = NULL;
        ok &= segcast_camera_create_looking(ctx, v, look[i], i < 4 ? "+z" : "+y", 0.0,
                                            &cams[i]) == SEGCAST_OK;
    }
    return ok;
}

/* The walk on its own along the rays of cam: sc_accel_next and
 * sc_accel_run_end agree, each lands on the first point at or after k
 * where the walk from that point itself does not move (a walk of many
 * boxes ends where the one-brick lookups say), and every lattice point
 * passed over classifies to alpha 0 (sample.c, compose.h). */
static void walk_checks(segcast_volume *v, segcast_tf *tf, const segcast_camera *cam,
                        const char *what)
{
    segcast_settings s;
    segcast_settings_default(&s);
    sc_render_job job;
    memset(&job, 0, sizeof job);
    job.volume = v;
    job.tf = tf;
    job.camera = cam;
    job.settings = &s;
    job.width = W;
    job.height = H;
    job.dt = 0.37;
    job.view_height = 60.0;
    job.view_width = 60.0 * W / H;
    for (int a = 0; a < 3; a++) {
        job.box_lo[a] = 0.0;
        job.box_hi[a] = (double)(v->dims[a] - 1);
        job.hi_closed[a] = 1;
    }
    CHECK_STATUS(sc_table_build(ctx, tf, job.dt, &job.table), SEGCAST_OK);
    sc_compose_params_init(&job.params, &s, &job.table);
    double ms = 0.0;
    CHECK_STATUS(sc_accel_prepare(ctx, &job, &ms), SEGCAST_OK);
    CHECK(job.accel != NULL, "no skipping prepared");
    CHECK(ms >= 0.0, "setup %g ms", ms);
    if (!job.accel) return;
    uint64_t passed = 0, bad = 0, misplaced = 0;
    for (uint32_t y = 0; y < H; y += 3) {
        for (uint32_t x = 0; x < W; x += 2) {
            sc_ray_span span;
            if (!sc_job_ray(&job, x, y, &span)) continue;
            /* From the last point back: the first point at or after k that
             * is not empty, and the first that is, by single lookups. */
            int64_t visible_after = span.k1 + 1, empty_after = span.k1 + 1;
            for (int64_t k = span.k1; k >= span.k0; k--) {
                int64_t next = sc_accel_next(&job, &span, k);
                if (next == k) visible_after = k;
                else empty_after = k;
                if (next > k && next != visible_after) misplaced++;
                int64_t end = sc_accel_run_end(&job, &span, k);
                if (end > k && end != empty_after) misplaced++;
            }
            for (int64_t k = span.k0; k <= span.k1; k++) {
                int64_t next = sc_accel_next(&job, &span, k);
                int64_t end = sc_accel_run_end(&job, &span, k);
                /* Exactly one of them moves, never backwards or too far. */
                if ((next > k) == (end > k) || next > span.k1 + 1 || end > span.k1 + 1) bad++;
                /* The first point each finds is of the other kind. */
                if (next > k && next <= span.k1 && sc_accel_run_end(&job, &span, next) == next)
                    bad++;
                if (end > k && end <= span.k1 && sc_accel_next(&job, &span, end) == end) bad++;
                if (next > k) {
                    double t = (double)k * job.dt;
                    float rgb[3];
                    float value = sc_sample_trilinear(v, span.origin[0] + t * span.dir[0],
                                                      span.origin[1] + t * span.dir[1],
                                                      span.origin[2] + t * span.dir[2]);
                    if (sc_classify(&job.table, value, rgb) != 0.0f) bad++;
                    passed++;
                }
            }
            CHECK(sc_accel_next(&job, &span, span.k1 + 1) == span.k1 + 1, "past the end");
        }
    }
    CHECK(bad == 0, "%s: %llu inconsistent points", what, (unsigned long long)bad);
    CHECK(misplaced == 0, "%s: %llu walks ended elsewhere than the lookups say", what,
          (unsigned long long)misplaced);
    CHECK(passed > 1000, "%s: only %llu points passed over", what, (unsigned long long)passed);
    sc_table_free(&job.table);
}

static void test_walk(void)
{
    segcast_volume *v = ball_volume();
    segcast_tf *tf = NULL;
    segcast_tf_create_preset(ctx, "mri-soft", &tf);
    segcast_camera *cam = oblique_camera(v), *axes[6];
    if (!v || !tf || !cam || !axis_cameras(v, axes)) return;
    walk_checks(v, tf, cam, "oblique");
    for (int i = 0; i < 6; i++) {
        char what[32];
        snprintf(what, sizeof what, "axis view %d", i);
        walk_checks(v, tf, axes[i], what);
        segcast_camera_destroy(axes[i]);
    }
    segcast_camera_destroy(cam);
    segcast_tf_release(tf);
    segcast_volume_release(v);
}

/* Views along the axes, where the walk crosses runs of bricks along the
 * ray's axis: skipping leaves every ISA's image bit for bit as without. */
static void test_axis_views_exact(void)
{
    segcast_volume *v = ball_volume();
    segcast_tf *tf = NULL;
    segcast_tf_create_preset(ctx, "mri-soft", &tf);
    segcast_camera *axes[6];
    if (!v || !tf || !axis_cameras(v, axes)) return;
    for (int i = 0; i < 6; i++) {
        for (size_t a = 0; a < ISA_COUNT; a++) {
            if (!segcast_isa_supported(isas[a])) continue;
            char what[32];
            snprintf(what, sizeof what, "axis view %d", i);
            uint64_t skipped = on_off_exact(v, tf, axes[i], isas[a], 0.5, what);
            CHECK(skipped > 1000, "%s, %s: only %llu samples skipped", what,
                  segcast_isa_name(isas[a]), (unsigned long long)skipped);
        }
        segcast_camera_destroy(axes[i]);
    }
    segcast_tf_release(tf);
    segcast_volume_release(v);
}

/* Two threads, two contexts, one fresh volume: the grid is built once,
 * under the volume's lock, and both images are right. */
typedef struct shared_job {
    const segcast_volume *v;
    const segcast_tf *tf;
    const segcast_camera *cam;
    float img[4 * W * H];
    segcast_status st;
} shared_job;

static void *render_shared(void *arg)
{
    shared_job *j = arg;
    segcast_context *own = NULL;
    j->st = segcast_context_create(&own);
    if (j->st != SEGCAST_OK) return NULL;
    segcast_settings s;
    segcast_settings_default(&s);
    s.method = SEGCAST_TRC;
    s.threads = 1;
    j->st = segcast_render(own, j->v, j->tf, j->cam, &s, W, H, j->img, 4 * W * H, NULL);
    segcast_context_destroy(own);
    return NULL;
}

static void test_shared_volume(void)
{
    static float ref[4 * W * H];
    static shared_job jobs[2];
    segcast_tf *tf = NULL;
    segcast_tf_create_preset(ctx, "mri-soft", &tf);
    for (int round = 0; round < 3; round++) {
        segcast_volume *v = ball_volume();
        segcast_camera *cam = oblique_camera(v);
        if (!v || !tf || !cam) return;
        pthread_t th[2];
        for (int i = 0; i < 2; i++) {
            jobs[i].v = v;
            jobs[i].tf = tf;
            jobs[i].cam = cam;
            CHECK(pthread_create(&th[i], NULL, render_shared, &jobs[i]) == 0, "thread");
        }
        for (int i = 0; i < 2; i++) pthread_join(th[i], NULL);
        render(v, tf, cam, SEGCAST_TRC, SEGCAST_ISA_AUTO, 0, 0.5, ref, NULL);
        for (int i = 0; i < 2; i++) {
            CHECK(jobs[i].st == SEGCAST_OK, "thread %d: %s", i, segcast_status_name(jobs[i].st));
            CHECK(memcmp(jobs[i].img, ref, sizeof ref) == 0, "thread %d: image differs", i);
        }
        segcast_camera_destroy(cam);
        segcast_volume_release(v);
    }
    segcast_tf_release(tf);
}

int main(void)
{
    if (segcast_context_create(&ctx) != SEGCAST_OK) return 2;
    for (size_t i = 0; i < ISA_COUNT; i++)
        if (!segcast_isa_supported(isas[i]))
            printf("note: %s is not supported here; its cases are left out\n",
                   segcast_isa_name(isas[i]));
    RUN(test_exact_and_skipping);
    RUN(test_trilinear_footprint);
    RUN(test_adaptive_src_close);
    RUN(test_tf_change_rebuilds);
    RUN(test_volume_change_rebuilds);
    RUN(test_walk);
    RUN(test_axis_views_exact);
    RUN(test_shared_volume);
    segcast_context_destroy(ctx);
    return TEST_SUMMARY();
}
