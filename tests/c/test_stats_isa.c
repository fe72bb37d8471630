/* test_stats_isa.c -- stats.isa names the renderer that ran.  The SIMD
 * renderers gather with 32-bit element offsets and hand volumes of more
 * than 2^31 - 8 voxels (and volumes with a dimension of 1, where there is
 * nothing to sample) to the scalar renderer; the statistics then say
 * "scalar", not the ISA that was asked for.
 *
 * The large case is real: a borrowed read-only private mapping of
 * /dev/zero of 2048 x 1024 x 1025 uint8 voxels (2^31 + 2^21), zero pages
 * that cost no memory, rendered at a few pixels without empty-space
 * skipping; creating it reads every page once (the value range, a few
 * seconds).  The boundary itself is checked on sc_simd_takes_volume. */
#define _DEFAULT_SOURCE 1 /* MAP_NORESERVE */
#include "check.h"
#include "internal.h"
#include "segcast.h"

#include <fcntl.h>
#include <stdint.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

static segcast_context *ctx;
static segcast_tf *tf;

/* The best SIMD ISA of this machine, or SCALAR when there is none. */
static segcast_isa best_simd(void)
{
    segcast_isa best = SEGCAST_ISA_SCALAR;
    for (int i = SEGCAST_ISA_SSE2; i <= SEGCAST_ISA_AVX512; i++)
        if (segcast_isa_supported((segcast_isa)i)) best = (segcast_isa)i;
    return best;
}

/* Renders w x h pixels of `volume` asking for `isa`; the ISA stats report
 * (AUTO on failure). */
static segcast_isa rendered_isa(const segcast_volume *volume, segcast_isa isa, int skip)
{
    segcast_camera *cam = NULL;
    CHECK_STATUS(segcast_camera_create_looking(ctx, volume, "-z", "+y", 0.0, &cam), SEGCAST_OK);
    if (!cam) return SEGCAST_ISA_AUTO;
    segcast_settings s;
    segcast_settings_default(&s);
    s.method = SEGCAST_TRC;
    s.isa = isa;
    s.step = 8.0;
    s.threads = 1;
    s.empty_space_skipping = skip;
    float rgba[4 * 2 * 2];
    segcast_stats st = SEGCAST_STATS_INIT;
    segcast_status status = segcast_render(ctx, volume, tf, cam, &s, 2, 2, rgba, 16, &st);
    CHECK(status == SEGCAST_OK, "render: %s: %s", segcast_status_name(status),
          segcast_last_error(ctx));
    CHECK(st.rays == 4, "%llu rays", (unsigned long long)st.rays);
    segcast_camera_destroy(cam);
    return status == SEGCAST_OK ? st.isa : SEGCAST_ISA_AUTO;
}

static void test_threshold(void)
{
    const size_t small[3] = {64, 64, 64}, flat[3] = {64, 64, 1};
    /* 2^31 - 8 = 8 * 16383 * 16385, the first count that does not fit. */
    const size_t below[3] = {8, 16383, 16384}, at[3] = {8, 16383, 16385};
    const size_t over[3] = {2048, 1024, 1025}; /* 2^31 + 2^21 */
    const size_t max[3] = {65536, 65536, 65536};
    CHECK(sc_simd_takes_volume(small), "64^3");
    CHECK(!sc_simd_takes_volume(flat), "a dimension of 1");
    CHECK(sc_simd_takes_volume(below), "2^31 - 8 - 8 * 16383 voxels");
    CHECK(!sc_simd_takes_volume(at), "2^31 - 8 voxels");
    CHECK(!sc_simd_takes_volume(over), "2^31 + 2^21 voxels");
    CHECK(!sc_simd_takes_volume(max), "2^48 voxels");
}

static void test_small_volume_keeps_its_isa(void)
{
    static uint8_t voxels[16 * 16 * 16];
    for (size_t i = 0; i < sizeof voxels; i++) voxels[i] = (uint8_t)(i * 7);
    const size_t dims[3] = {16, 16, 16};
    const double spacing[3] = {1, 1, 1};
    segcast_volume *v = NULL;
    CHECK_STATUS(segcast_volume_create(ctx, voxels, SEGCAST_UINT8, dims, spacing,
                                       SEGCAST_VOLUME_BORROW, &v), SEGCAST_OK);
    if (!v) return;
    segcast_isa simd = best_simd();
    segcast_isa got = rendered_isa(v, simd, 1);
    CHECK(got == simd, "asked %s, stats %s", segcast_isa_name(simd), segcast_isa_name(got));
    segcast_volume_release(v);
}

static void test_flat_volume_reports_scalar(void)
{
    static uint8_t voxels[16 * 16];
    memset(voxels, 120, sizeof voxels);
    const size_t dims[3] = {16, 16, 1};
    const double spacing[3] = {1, 1, 1};
    segcast_volume *v = NULL;
    CHECK_STATUS(segcast_volume_create(ctx, voxels, SEGCAST_UINT8, dims, spacing,
                                       SEGCAST_VOLUME_BORROW, &v), SEGCAST_OK);
    if (!v) return;
    for (int i = SEGCAST_ISA_SCALAR; i <= SEGCAST_ISA_AVX512; i++) {
        if (!segcast_isa_supported((segcast_isa)i)) continue;
        segcast_isa got = rendered_isa(v, (segcast_isa)i, 1);
        CHECK(got == SEGCAST_ISA_SCALAR, "asked %s, stats %s", segcast_isa_name((segcast_isa)i),
              segcast_isa_name(got));
    }
    /* AUTO too. */
    segcast_isa got = rendered_isa(v, SEGCAST_ISA_AUTO, 1);
    CHECK(got == SEGCAST_ISA_SCALAR, "auto: stats %s", segcast_isa_name(got));
    segcast_volume_release(v);
}

static void test_large_volume_reports_scalar(void)
{
    const size_t dims[3] = {2048, 1024, 1025};
    const size_t bytes = dims[0] * dims[1] * dims[2];
    int fd = open("/dev/zero", O_RDONLY);
    void *zeros = fd < 0 ? MAP_FAILED
                         : mmap(NULL, bytes, PROT_READ, MAP_PRIVATE | MAP_NORESERVE, fd, 0);
    if (fd >= 0) close(fd);
    if (zeros == MAP_FAILED) {
        printf("     (no 2 GiB mapping of /dev/zero: the large case was not tried)\n");
        return;
    }
    const double spacing[3] = {1, 1, 1};
    segcast_volume *v = NULL;
    CHECK_STATUS(segcast_volume_create(ctx, zeros, SEGCAST_UINT8, dims, spacing,
                                       SEGCAST_VOLUME_BORROW, &v), SEGCAST_OK);
    if (v) {
        segcast_isa simd = best_simd();
        segcast_isa got = rendered_isa(v, simd, 0);
        CHECK(got == SEGCAST_ISA_SCALAR, "asked %s for 2^31 + 2^21 voxels, stats %s",
              segcast_isa_name(simd), segcast_isa_name(got));
        segcast_volume_release(v);
    }
    munmap(zeros, bytes);
}

int main(void)
{
    if (segcast_context_create(&ctx) != SEGCAST_OK) return 1;
    if (segcast_tf_create_preset(ctx, "mri-soft", &tf) != SEGCAST_OK) return 1;
    RUN(test_threshold);
    RUN(test_small_volume_keeps_its_isa);
    RUN(test_flat_volume_reports_scalar);
    if (best_simd() == SEGCAST_ISA_SCALAR)
        SKIP(test_large_volume_reports_scalar, "no SIMD ISA on this CPU");
    else
        RUN(test_large_volume_reports_scalar);
    segcast_tf_release(tf);
    segcast_context_destroy(ctx);
    return TEST_SUMMARY();
}
