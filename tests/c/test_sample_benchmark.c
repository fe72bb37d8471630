/* test_sample_benchmark.c -- segcast_sample_benchmark (segcast.h,
 * experimental), through the public header only, as tools/bench uses it:
 * it takes exactly TRC's lattice points (what an exact TRC render samples
 * plus what it skips), writes each pixel's sum of samples, runs on the
 * threads of settings.threads and reports the ISA that ran (the scalar
 * code for a volume the SIMD code does not take), leaves the context
 * rendering normally afterwards, and refuses what it cannot do with a
 * status and a message. */
#define SEGCAST_EXPERIMENTAL
#include "check.h"
#include "segcast.h"

#include <stdint.h>
#include <string.h>

#define N 24
#define W 37
#define H 29

static segcast_context *ctx;
static segcast_volume *volume; /* N^3 uint8, every voxel VALUE */
static segcast_tf *tf;
static segcast_camera *camera;
static float rgba[4 * W * H];
#define VALUE 120

static void settings_for(segcast_settings *s, segcast_isa isa)
{
    segcast_settings_default(s);
    s->isa = isa;
    s->threads = 2;
    s->tile_size = 16;
}

/* The sums are VALUE times each pixel's sample count: the total gives the
 * samples back, and only channel 0 holds anything. */
static void test_takes_trcs_lattice(void)
{
    for (int i = SEGCAST_ISA_SCALAR; i <= SEGCAST_ISA_AVX512; i++) {
        segcast_isa isa = (segcast_isa)i;
        if (!segcast_isa_supported(isa)) continue;
        segcast_settings s;
        settings_for(&s, isa);
        s.method = SEGCAST_TRC;
        s.early_stop = 1.0;
        segcast_stats trc = SEGCAST_STATS_INIT, smp = SEGCAST_STATS_INIT;
        CHECK_STATUS(segcast_render(ctx, volume, tf, camera, &s, W, H, rgba, 4 * W * H, &trc),
                     SEGCAST_OK);
        /* Another method, skipping and termination: all ignored. */
        s.method = SEGCAST_SRC;
        s.early_stop = 0.5;
        s.empty_space_skipping = 1;
        CHECK_STATUS(segcast_sample_benchmark(ctx, volume, camera, &s, W, H, rgba, 4 * W * H,
                                              &smp), SEGCAST_OK);
        const char *name = segcast_isa_name(isa);
        CHECK(trc.terminated_rays == 0, "%s: exact TRC terminated rays", name);
        CHECK(smp.samples == trc.samples + trc.skipped_samples && smp.samples > 1000,
              "%s: %llu samples, TRC %llu + %llu skipped", name,
              (unsigned long long)smp.samples, (unsigned long long)trc.samples,
              (unsigned long long)trc.skipped_samples);
        CHECK(smp.rays == (uint64_t)W * H && smp.tf_lookups == 0 && smp.composites == 0 &&
              smp.skipped_samples == 0 && smp.terminated_rays == 0,
              "%s: rays %llu, lookups %llu, composites %llu", name,
              (unsigned long long)smp.rays, (unsigned long long)smp.tf_lookups,
              (unsigned long long)smp.composites);
        CHECK(smp.isa == isa && smp.backend == SEGCAST_BACKEND_CPU && smp.threads == 2,
              "%s: stats say %s on %u threads", name, segcast_isa_name(smp.isa), smp.threads);
        double total = 0.0;
        int others = 0;
        for (size_t p = 0; p < (size_t)W * H; p++) {
            total += rgba[4 * p];
            others += rgba[4 * p + 1] != 0.0f || rgba[4 * p + 2] != 0.0f ||
                      rgba[4 * p + 3] != 0.0f;
        }
        CHECK_NEAR(total / VALUE, (double)smp.samples, 1e-3 * (double)smp.samples, name);
        CHECK(others == 0, "%s: %d pixels with other channels set", name, others);
    }
}

/* The context's sampling mode lasts for the one call: a render after it
 * composites again, and so does one after a failed benchmark. */
static void test_context_renders_after(void)
{
    segcast_settings s;
    settings_for(&s, SEGCAST_ISA_AUTO);
    segcast_stats st = SEGCAST_STATS_INIT;
    CHECK_STATUS(segcast_sample_benchmark(ctx, volume, camera, &s, W, H, rgba, 4 * W * H, &st),
                 SEGCAST_OK);
    CHECK_STATUS(segcast_sample_benchmark(ctx, volume, camera, &s, 0, H, rgba, 4 * W * H, &st),
                 SEGCAST_ERROR_INVALID_ARGUMENT);
    s.method = SEGCAST_TRC;
    CHECK_STATUS(segcast_render(ctx, volume, tf, camera, &s, W, H, rgba, 4 * W * H, &st),
                 SEGCAST_OK);
    CHECK(st.composites > 0 && st.tf_lookups > 0, "the render after it only sampled");
    float alpha = 0.0f;
    for (size_t p = 0; p < (size_t)W * H; p++)
        if (rgba[4 * p + 3] > alpha) alpha = rgba[4 * p + 3];
    CHECK(alpha > 0.0f && alpha <= 1.0f, "the render after it: max alpha %g", (double)alpha);
}

/* A region and a dimension of 1, as segcast_render has them. */
static void test_region_and_flat_volume(void)
{
    segcast_settings s;
    settings_for(&s, SEGCAST_ISA_AUTO);
    segcast_stats whole = SEGCAST_STATS_INIT, part = SEGCAST_STATS_INIT;
    CHECK_STATUS(segcast_sample_benchmark(ctx, volume, camera, &s, W, H, rgba, 4 * W * H,
                                          &whole), SEGCAST_OK);
    s.use_region = 1;
    for (int a = 0; a < 3; a++) {
        s.region_lo[a] = 4;
        s.region_hi[a] = 12;
    }
    CHECK_STATUS(segcast_sample_benchmark(ctx, volume, camera, &s, W, H, rgba, 4 * W * H,
                                          &part), SEGCAST_OK);
    CHECK(part.samples > 0 && part.samples < whole.samples / 4, "region: %llu of %llu",
          (unsigned long long)part.samples, (unsigned long long)whole.samples);

    static uint8_t flat_voxels[N * N];
    memset(flat_voxels, VALUE, sizeof flat_voxels);
    const size_t dims[3] = {N, N, 1};
    const double spacing[3] = {1, 1, 1};
    segcast_volume *flat = NULL;
    CHECK_STATUS(segcast_volume_create(ctx, flat_voxels, SEGCAST_UINT8, dims, spacing,
                                       SEGCAST_VOLUME_BORROW, &flat), SEGCAST_OK);
    if (!flat) return;
    segcast_camera *cam = NULL;
    CHECK_STATUS(segcast_camera_create_looking(ctx, flat, "-z", "+y", 0.0, &cam), SEGCAST_OK);
    for (int i = SEGCAST_ISA_SCALAR; i <= SEGCAST_ISA_AVX512 && cam; i++) {
        if (!segcast_isa_supported((segcast_isa)i)) continue;
        settings_for(&s, (segcast_isa)i);
        segcast_stats st = SEGCAST_STATS_INIT;
        CHECK_STATUS(segcast_sample_benchmark(ctx, flat, cam, &s, W, H, rgba, 4 * W * H, &st),
                     SEGCAST_OK);
        CHECK(st.isa == SEGCAST_ISA_SCALAR, "a dimension of 1, asked %s: stats say %s",
              segcast_isa_name((segcast_isa)i), segcast_isa_name(st.isa));
    }
    segcast_camera_destroy(cam);
    segcast_volume_release(flat);
}

static void test_errors(void)
{
    segcast_settings s;
    settings_for(&s, SEGCAST_ISA_AUTO);
    segcast_stats st = SEGCAST_STATS_INIT;
    CHECK_STATUS(segcast_sample_benchmark(ctx, volume, camera, NULL, W, H, rgba, 4 * W * H,
                                          &st), SEGCAST_ERROR_NULL_ARGUMENT);
    CHECK(strstr(segcast_last_error(ctx), "segcast_sample_benchmark: settings") != NULL,
          "message: %s", segcast_last_error(ctx));
    CHECK_STATUS(segcast_sample_benchmark(ctx, NULL, camera, &s, W, H, rgba, 4 * W * H, &st),
                 SEGCAST_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(segcast_sample_benchmark(ctx, volume, NULL, &s, W, H, rgba, 4 * W * H, &st),
                 SEGCAST_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(segcast_sample_benchmark(ctx, volume, camera, &s, W, H, NULL, 4 * W * H, &st),
                 SEGCAST_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(segcast_sample_benchmark(ctx, volume, camera, &s, W, H, rgba, 4 * W * H - 1,
                                          &st), SEGCAST_ERROR_INVALID_ARGUMENT);
    s.step = 0.0;
    CHECK_STATUS(segcast_sample_benchmark(ctx, volume, camera, &s, W, H, rgba, 4 * W * H, &st),
                 SEGCAST_ERROR_INVALID_ARGUMENT);
    settings_for(&s, SEGCAST_ISA_AUTO);
    s.backend = SEGCAST_BACKEND_OPENCL;
    CHECK_STATUS(segcast_sample_benchmark(ctx, volume, camera, &s, W, H, rgba, 4 * W * H, &st),
                 SEGCAST_ERROR_UNSUPPORTED);
    CHECK(strstr(segcast_last_error(ctx), "CPU backend only") != NULL, "message: %s",
          segcast_last_error(ctx));
    /* Without a context: the same work, no message. */
    settings_for(&s, SEGCAST_ISA_AUTO);
    segcast_stats a = SEGCAST_STATS_INIT, b = SEGCAST_STATS_INIT;
    CHECK_STATUS(segcast_sample_benchmark(ctx, volume, camera, &s, W, H, rgba, 4 * W * H, &a),
                 SEGCAST_OK);
    CHECK_STATUS(segcast_sample_benchmark(NULL, volume, camera, &s, W, H, rgba, 4 * W * H, &b),
                 SEGCAST_OK);
    CHECK(a.samples == b.samples && a.isa == b.isa, "NULL context: %llu vs %llu samples",
          (unsigned long long)a.samples, (unsigned long long)b.samples);
}

int main(void)
{
    static uint8_t voxels[N * N * N];
    memset(voxels, VALUE, sizeof voxels);
    const size_t dims[3] = {N, N, N};
    const double spacing[3] = {1, 1, 1};
    if (segcast_context_create(&ctx) != SEGCAST_OK ||
        segcast_volume_create(ctx, voxels, SEGCAST_UINT8, dims, spacing,
                              SEGCAST_VOLUME_BORROW, &volume) != SEGCAST_OK ||
        segcast_tf_create_preset(ctx, "mri-soft", &tf) != SEGCAST_OK)
        return 1;
    /* A perspective view from a corner: rays of every length, some miss. */
    const double eye[3] = {-20.0, -30.0, 45.0}, center[3] = {11.5, 11.5, 11.5};
    const double up[3] = {0.0, 0.0, 1.0};
    if (segcast_camera_create_perspective(ctx, eye, center, up, 40.0, &camera) != SEGCAST_OK)
        return 1;
    RUN(test_takes_trcs_lattice);
    RUN(test_context_renders_after);
    RUN(test_region_and_flat_volume);
    RUN(test_errors);
    segcast_camera_destroy(camera);
    segcast_tf_release(tf);
    segcast_volume_release(volume);
    segcast_context_destroy(ctx);
    return TEST_SUMMARY();
}
