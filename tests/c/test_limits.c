/* test_limits.c -- sizes at and past the documented limits either work or
 * fail with a status (never a crash, a hang or a write out of bounds: run
 * under ASan by make check-sanitize).
 *
 * The largest cases need care on a small machine:
 *  - a volume of exactly SEGCAST_MAX_VOXELS (2^34) voxels is borrowed from a
 *    read-only private mapping of /dev/zero, so its 16 GiB are zero pages
 *    that cost no memory; creating it still reads them all (the value
 *    range: 20 to 50 s here), so it runs only with SEGCAST_TEST_HUGE=1 and
 *    never under a sanitizer; past the limit is always tried;
 *  - a 16384 x 16384 float RGBA image is 4 GiB, rendered from a tiny volume
 *    that covers a small part of it, so most rays miss the box. */
#define _DEFAULT_SOURCE 1 /* MAP_NORESERVE */
#include "check.h"
#include "segcast.h"

#include <fcntl.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>

#if defined(__SANITIZE_ADDRESS__)
#define SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SANITIZED 1
#endif
#endif
#ifndef SANITIZED
#define SANITIZED 0
#endif

static segcast_context *ctx;
static segcast_tf *tf;

/* Any status but OK, and the output handle left NULL. */
#define CHECK_VOLUME_FAILS(want, data, type, dims)                                   \
    do {                                                                             \
        segcast_volume *v_ = (segcast_volume *)&v_; /* not NULL: must be reset */    \
        const double sp_[3] = {1, 1, 1};                                             \
        segcast_status s_ = segcast_volume_create(ctx, data, type, dims, sp_,        \
                                                  SEGCAST_VOLUME_BORROW, &v_);        \
        CHECK(s_ == (want), "dims %zu x %zu x %zu: got %s, want %s (%s)", (dims)[0],  \
              (dims)[1], (dims)[2], segcast_status_name(s_), segcast_status_name(want), \
              segcast_last_error(ctx));                                              \
        CHECK(v_ == NULL, "a failed volume_create left *out set");                  \
        if (s_ == SEGCAST_OK && v_) segcast_volume_release(v_);                      \
    } while (0)

static void test_volume_dims_past_the_limits(void)
{
    /* One byte of data: the dims must be rejected before any voxel is read
     * (ASan reports a read past this byte). */
    static const uint8_t byte = 7;
    const size_t big = SEGCAST_MAX_DIM;
    const size_t over_dim[3] = {big + 1, 1, 1};
    const size_t over_dim_z[3] = {1, 1, big + 1};
    const size_t huge[3] = {SIZE_MAX, SIZE_MAX, SIZE_MAX};
    const size_t wraps[3] = {SIZE_MAX / 2 + 2, 2, 1}; /* product wraps to a small number */
    const size_t cube[3] = {big, big, big};           /* 2^48 voxels */
    const size_t over_voxels[3] = {big, big, 5};      /* 5 * 2^32 > 2^34 */
    const size_t zero[3] = {0, 4, 4};
    CHECK_VOLUME_FAILS(SEGCAST_ERROR_LIMIT, &byte, SEGCAST_UINT8, over_dim);
    CHECK_VOLUME_FAILS(SEGCAST_ERROR_LIMIT, &byte, SEGCAST_UINT8, over_dim_z);
    CHECK_VOLUME_FAILS(SEGCAST_ERROR_LIMIT, &byte, SEGCAST_FLOAT32, huge);
    CHECK_VOLUME_FAILS(SEGCAST_ERROR_LIMIT, &byte, SEGCAST_INT16, wraps);
    CHECK_VOLUME_FAILS(SEGCAST_ERROR_LIMIT, &byte, SEGCAST_UINT8, cube);
    CHECK_VOLUME_FAILS(SEGCAST_ERROR_LIMIT, &byte, SEGCAST_FLOAT32, over_voxels);
    CHECK_VOLUME_FAILS(SEGCAST_ERROR_INVALID_ARGUMENT, &byte, SEGCAST_UINT8, zero);
}

/* Renders w x h and checks that every channel is finite and in [0, 1]. */
static segcast_status render_checked(const segcast_volume *volume, const segcast_camera *camera,
                                     const segcast_settings *s, uint32_t w, uint32_t h,
                                     segcast_stats *stats, const char *what)
{
    size_t floats = (size_t)4 * w * h;
    float *rgba = malloc(floats * sizeof *rgba);
    if (!rgba) return SEGCAST_ERROR_OUT_OF_MEMORY;
    segcast_status st = segcast_render(ctx, volume, tf, camera, s, w, h, rgba, floats, stats);
    if (st == SEGCAST_OK) {
        size_t bad = 0;
        for (size_t i = 0; i < floats; i++)
            if (!(rgba[i] >= 0.0f && rgba[i] <= 1.0f)) bad++;
        CHECK(bad == 0, "%s: %zu channels not in [0, 1]", what, bad);
    }
    free(rgba);
    return st;
}

static void test_volume_of_max_dim_along_one_axis(void)
{
    const size_t n = SEGCAST_MAX_DIM;
    const size_t dims[3] = {n, 2, 2};
    const double spacing[3] = {1, 1, 1};
    uint8_t *voxels = malloc(n * 4);
    if (!voxels) {
        CHECK(0, "no memory for the test's voxels");
        return;
    }
    /* A ramp along x, so rays along it cross every opacity. */
    for (size_t i = 0; i < n * 4; i++) voxels[i] = (uint8_t)((i % n) * 256 / n);
    segcast_volume *volume = NULL;
    CHECK_STATUS(segcast_volume_create(ctx, voxels, SEGCAST_UINT8, dims, spacing,
                                       SEGCAST_VOLUME_COPY, &volume), SEGCAST_OK);
    free(voxels);
    if (!volume) return;
    /* Along the long axis: 131072 samples on each ray at step 0.5. */
    segcast_camera *along = NULL, *across = NULL;
    const double centre[3] = {(double)(n - 1) / 2, 0.5, 0.5};
    const double eye_x[3] = {(double)n * 2, 0.5, 0.5};
    const double eye_y[3] = {(double)(n - 1) / 2, -10.0, 0.5};
    const double up[3] = {0, 0, 1};
    CHECK_STATUS(segcast_camera_create_orthographic(ctx, eye_x, centre, up, 0.9, &along),
                 SEGCAST_OK);
    CHECK_STATUS(segcast_camera_create_orthographic(ctx, eye_y, centre, up, 16.0, &across),
                 SEGCAST_OK);
    segcast_settings s;
    segcast_settings_default(&s);
    segcast_stats stats = SEGCAST_STATS_INIT;
    for (int m = 0; m < 3; m++) {
        s.method = (segcast_method)m;
        s.early_stop = 1.0;
        segcast_status st = render_checked(volume, along, &s, 4, 4, &stats, "along x");
        CHECK(st == SEGCAST_OK, "along x, method %d: %s: %s", m, segcast_status_name(st),
              segcast_last_error(ctx));
        if (st == SEGCAST_OK && m == SEGCAST_TRC)
            CHECK(stats.samples + stats.skipped_samples >= (uint64_t)16 * (2 * n - 1) ||
                      stats.terminated_rays > 0,
                  "along x: %llu samples and %llu skipped for 16 rays of %zu lattice points",
                  (unsigned long long)stats.samples,
                  (unsigned long long)stats.skipped_samples, 2 * n - 1);
    }
    /* Across it: one row of 4096 pixels spanning all 65536 voxels. */
    s.method = SEGCAST_SRC;
    CHECK_STATUS(render_checked(volume, across, &s, 4096, 1, &stats, "across x"), SEGCAST_OK);
    CHECK(stats.samples > 0, "across x: no sample taken");
    /* The smallest step over a long ray: 2^13 voxels (a region, to keep the
     * test short) of 1024 lattice points each, no skipping. */
    s.method = SEGCAST_TRC;
    s.step = SEGCAST_MIN_STEP;
    s.empty_space_skipping = 0;
    s.early_stop = 1.0;
    s.use_region = 1;
    s.region_lo[0] = n - 1 - 8192;
    s.region_hi[0] = n - 1;
    s.region_lo[1] = s.region_lo[2] = 0;
    s.region_hi[1] = s.region_hi[2] = 1;
    CHECK_STATUS(render_checked(volume, along, &s, 1, 1, &stats, "min step"), SEGCAST_OK);
    CHECK(stats.samples >= (uint64_t)8192 * 1024, "min step: %llu samples, want 2^23",
          (unsigned long long)stats.samples);
    s.use_region = 0;
    s.step = SEGCAST_MIN_STEP / 2;
    CHECK_STATUS(render_checked(volume, along, &s, 1, 1, NULL, "step below min"),
                 SEGCAST_ERROR_INVALID_ARGUMENT);
    segcast_camera_destroy(along);
    segcast_camera_destroy(across);
    segcast_volume_release(volume);

    /* Long axes of extent 0 elsewhere: a dim of 1 renders the background. */
    const size_t thin[3] = {1, 1, n};
    uint8_t *line = calloc(n, 1);
    volume = NULL;
    if (line) {
        for (size_t i = 0; i < n; i++) line[i] = 200;
        CHECK_STATUS(segcast_volume_create(ctx, line, SEGCAST_UINT8, thin, spacing,
                                           SEGCAST_VOLUME_COPY, &volume), SEGCAST_OK);
        free(line);
    }
    if (volume) {
        segcast_camera *cam = NULL;
        CHECK_STATUS(segcast_camera_create_looking(ctx, volume, "+x", "+z", 0.0, &cam),
                     SEGCAST_OK);
        segcast_settings_default(&s);
        CHECK_STATUS(render_checked(volume, cam, &s, 8, 64, &stats, "1 x 1 x 65536"),
                     SEGCAST_OK);
        CHECK(stats.samples == 0, "a dim of 1 has no extent, but %llu samples were taken",
              (unsigned long long)stats.samples);
        segcast_camera_destroy(cam);
        segcast_volume_release(volume);
    }
}

/* A read-only mapping of /dev/zero: zero pages that cost no memory. */
static void *map_zeros(size_t bytes)
{
    int fd = open("/dev/zero", O_RDONLY);
    if (fd < 0) return NULL;
    void *p = mmap(NULL, bytes, PROT_READ, MAP_PRIVATE | MAP_NORESERVE, fd, 0);
    close(fd);
    return p == MAP_FAILED ? NULL : p;
}

static void test_volume_of_max_voxels(void)
{
    const size_t n = SEGCAST_MAX_DIM;
    const size_t dims[3] = {n, n, 4}; /* exactly SEGCAST_MAX_VOXELS */
    const double spacing[3] = {1, 1, 1};
    const size_t bytes = (size_t)SEGCAST_MAX_VOXELS;
    CHECK(dims[0] * dims[1] * dims[2] == SEGCAST_MAX_VOXELS, "the case is not at the limit");
    uint8_t *zeros = map_zeros(bytes);
    if (!zeros) {
        printf("     (no 16 GiB mapping of /dev/zero: the 2^34-voxel case was not tried)\n");
        return;
    }
    segcast_volume *volume = NULL;
    segcast_status st = segcast_volume_create(ctx, zeros, SEGCAST_UINT8, dims, spacing,
                                              SEGCAST_VOLUME_BORROW, &volume);
    CHECK(st == SEGCAST_OK, "2^34 voxels, borrowed: %s: %s", segcast_status_name(st),
          segcast_last_error(ctx));
    if (volume) {
        double lo = -1, hi = -1;
        CHECK_STATUS(segcast_volume_info(volume, NULL, NULL, NULL, &lo, &hi), SEGCAST_OK);
        CHECK(lo == 0 && hi == 0, "range %g..%g of zeros", lo, hi);
        /* A few rays through the thin axis; no empty-space grid (it would
         * read the 16 GiB once more). */
        segcast_camera *cam = NULL;
        const double centre[3] = {1000.0, 2000.0, 1.5};
        const double eye[3] = {1000.0, 2000.0, 50.0};
        const double up[3] = {0, 1, 0};
        CHECK_STATUS(segcast_camera_create_orthographic(ctx, eye, centre, up, 16.0, &cam),
                     SEGCAST_OK);
        segcast_settings s;
        segcast_settings_default(&s);
        s.empty_space_skipping = 0;
        segcast_stats stats = SEGCAST_STATS_INIT;
        CHECK_STATUS(render_checked(volume, cam, &s, 16, 16, &stats, "2^34 voxels"),
                     SEGCAST_OK);
        segcast_camera_destroy(cam);
        segcast_volume_release(volume);
    }
    munmap(zeros, bytes);

    /* Copying 64 GiB of float voxels on a machine with less memory: OK or,
     * more likely, OUT_OF_MEMORY; never a crash.  Only where the kernel
     * refuses what it cannot back (overcommit heuristic, mode 0); with
     * overcommit always on, the copy would succeed and fill the memory. */
    FILE *f = fopen("/proc/sys/vm/overcommit_memory", "r");
    int mode = -1;
    if (f) {
        if (fscanf(f, "%d", &mode) != 1) mode = -1;
        fclose(f);
    }
    long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGESIZE);
    const size_t float_bytes = bytes * 4;
    if (mode == 0 && pages > 0 && page > 0 &&
        (double)pages * (double)page < (double)float_bytes / 2) {
        float *fzeros = map_zeros(float_bytes);
        if (fzeros) {
            volume = NULL;
            st = segcast_volume_create(ctx, fzeros, SEGCAST_FLOAT32, dims, spacing,
                                       SEGCAST_VOLUME_COPY, &volume);
            CHECK(st == SEGCAST_ERROR_OUT_OF_MEMORY || st == SEGCAST_OK,
                  "a 64 GiB copy: %s: %s", segcast_status_name(st), segcast_last_error(ctx));
            CHECK(st == SEGCAST_OK || volume == NULL, "failed, but *out was set");
            segcast_volume_release(volume);
            munmap(fzeros, float_bytes);
        }
    } else {
        printf("     (overcommit mode %d or a big machine: the 64 GiB copy was not tried)\n",
               mode);
    }
}

/* A tiny volume seen small in the middle of the image. */
static segcast_volume *tiny_volume(void)
{
    enum { N = 8 };
    uint8_t v[N * N * N];
    for (int i = 0; i < N * N * N; i++) v[i] = (uint8_t)(100 + (i * 37) % 150);
    const size_t dims[3] = {N, N, N};
    const double spacing[3] = {1, 1, 1};
    segcast_volume *volume = NULL;
    CHECK_STATUS(segcast_volume_create(ctx, v, SEGCAST_UINT8, dims, spacing,
                                       SEGCAST_VOLUME_COPY, &volume), SEGCAST_OK);
    return volume;
}

static void test_image_sizes(void)
{
    segcast_volume *volume = tiny_volume();
    if (!volume) return;
    segcast_camera *cam = NULL;
    const double centre[3] = {3.5, 3.5, 3.5}, eye[3] = {3.5, -20.0, 3.5}, up[3] = {0, 0, 1};
    /* The volume (7 units) covers 1/16 of the view height. */
    CHECK_STATUS(segcast_camera_create_orthographic(ctx, eye, centre, up, 112.0, &cam),
                 SEGCAST_OK);
    segcast_settings s;
    segcast_settings_default(&s);
    float rgba[16] = {0};
    /* Past the limits, with a buffer that is far too small: the render must
     * check before it writes (ASan would see a write past rgba). */
    CHECK_STATUS(segcast_render(ctx, volume, tf, cam, &s, SEGCAST_MAX_IMAGE_DIM + 1, 1, rgba,
                                16, NULL), SEGCAST_ERROR_LIMIT);
    CHECK_STATUS(segcast_render(ctx, volume, tf, cam, &s, 1, SEGCAST_MAX_IMAGE_DIM + 1, rgba,
                                16, NULL), SEGCAST_ERROR_LIMIT);
    CHECK_STATUS(segcast_render(ctx, volume, tf, cam, &s, UINT32_MAX, UINT32_MAX, rgba, 16,
                                NULL), SEGCAST_ERROR_LIMIT);
    CHECK_STATUS(segcast_render(ctx, volume, tf, cam, &s, 0, 1, rgba, 16, NULL),
                 SEGCAST_ERROR_INVALID_ARGUMENT);
    segcast_status st = segcast_render(ctx, volume, tf, cam, &s, SEGCAST_MAX_IMAGE_DIM,
                                       SEGCAST_MAX_IMAGE_DIM, rgba, 16, NULL);
    CHECK(st == SEGCAST_ERROR_INVALID_ARGUMENT || st == SEGCAST_ERROR_LIMIT,
          "65536^2 pixels into 16 floats: %s", segcast_status_name(st));
    st = segcast_render(ctx, volume, tf, cam, &s, 2, 2, rgba, 15, NULL);
    CHECK(st == SEGCAST_ERROR_INVALID_ARGUMENT || st == SEGCAST_ERROR_LIMIT,
          "2 x 2 pixels into 15 floats: %s", segcast_status_name(st));
    /* At the limit along one axis. */
    CHECK_STATUS(render_checked(volume, cam, &s, SEGCAST_MAX_IMAGE_DIM, 1, NULL, "65536 x 1"),
                 SEGCAST_OK);
    CHECK_STATUS(render_checked(volume, cam, &s, 1, SEGCAST_MAX_IMAGE_DIM, NULL, "1 x 65536"),
                 SEGCAST_OK);

    /* 16384 x 16384: 4 GiB of output.  Under a sanitizer (about ten times
     * slower per ray) a 16384 x 512 band keeps the test short; the full
     * image runs in the plain build. */
    const uint32_t w = 16384, h = SANITIZED ? 512 : 16384;
    const size_t floats = (size_t)4 * w * h;
    float *big = malloc(floats * sizeof *big);
    if (!big) {
        printf("     (no memory for a %u x %u image: not tried)\n", (unsigned)w, (unsigned)h);
    } else {
        s.method = SEGCAST_TRC;
        s.background[0] = 0.125f;
        s.background[3] = 0.25f;
        segcast_stats stats = SEGCAST_STATS_INIT;
        double t0 = (double)clock() / CLOCKS_PER_SEC;
        st = segcast_render(ctx, volume, tf, cam, &s, w, h, big, floats, &stats);
        double cpu_s = (double)clock() / CLOCKS_PER_SEC - t0;
        CHECK(st == SEGCAST_OK, "%u x %u: %s: %s", (unsigned)w, (unsigned)h,
              segcast_status_name(st), segcast_last_error(ctx));
        if (st == SEGCAST_OK) {
            printf("     (%u x %u pixels: %.0f ms render, %.1f s CPU, %llu rays)\n", (unsigned)w,
                   (unsigned)h, stats.render_ms, cpu_s, (unsigned long long)stats.rays);
            CHECK(stats.rays == (uint64_t)w * h, "%llu rays", (unsigned long long)stats.rays);
            /* Corners see the background; the middle sees the volume. */
            const size_t corners[4] = {0, (size_t)w - 1, (size_t)w * (h - 1), (size_t)w * h - 1};
            for (int c = 0; c < 4; c++)
                CHECK(big[4 * corners[c]] == 0.125f && big[4 * corners[c] + 3] == 0.25f,
                      "corner %d: %g %g", c, (double)big[4 * corners[c]],
                      (double)big[4 * corners[c] + 3]);
            size_t middle = (size_t)w * (h / 2) + w / 2;
            CHECK(big[4 * middle + 3] > 0.25f, "middle alpha %g", (double)big[4 * middle + 3]);
        }
        free(big);
    }
    segcast_camera_destroy(cam);
    segcast_volume_release(volume);
}

static void test_tf_entries_limit(void)
{
    const size_t max = SEGCAST_MAX_TF_ENTRIES;
    float *table = calloc((max + 1) * 4, sizeof(float));
    if (!table) {
        CHECK(0, "no memory for the test's table");
        return;
    }
    for (size_t k = 0; k <= max; k++) {
        table[4 * k + 0] = 1.0f;
        table[4 * k + 3] = k > max / 2 ? 0.3f : 0.0f;
    }
    segcast_tf *t = (segcast_tf *)&t;
    CHECK_STATUS(segcast_tf_create_table(ctx, table, max + 1, 0, 255, 1, &t),
                 SEGCAST_ERROR_LIMIT);
    CHECK(t == NULL, "failed, but *out was set");
    t = NULL;
    CHECK_STATUS(segcast_tf_create_table(ctx, table, max, 0, 255, 1, &t), SEGCAST_OK);
    const double op[] = {0, 0, 255, 1}, co[] = {0, 1, 1, 1};
    segcast_tf *p = (segcast_tf *)&p;
    CHECK_STATUS(segcast_tf_create_points(ctx, op, 2, co, 1, 0, 255, max + 1, 1, &p),
                 SEGCAST_ERROR_LIMIT);
    CHECK(p == NULL, "failed, but *out was set");
    free(table);
    segcast_volume *volume = tiny_volume();
    if (t && volume) {
        /* A render classifies with all 2^20 entries. */
        segcast_camera *cam = NULL;
        CHECK_STATUS(segcast_camera_create_looking(ctx, volume, "-y", "+z", 0, &cam),
                     SEGCAST_OK);
        segcast_settings s;
        segcast_settings_default(&s);
        float rgba[4 * 8 * 8];
        CHECK_STATUS(segcast_render(ctx, volume, t, cam, &s, 8, 8, rgba, sizeof rgba / 4, NULL),
                     SEGCAST_OK);
        segcast_camera_destroy(cam);
    }
    segcast_volume_release(volume);
    segcast_tf_release(t);
}

static void test_thread_and_tile_limits(void)
{
    segcast_volume *volume = tiny_volume();
    segcast_camera *cam = NULL;
    if (!volume) return;
    CHECK_STATUS(segcast_camera_create_looking(ctx, volume, "-y", "+z", 0, &cam), SEGCAST_OK);
    segcast_settings s;
    segcast_settings_default(&s);
    s.threads = SEGCAST_MAX_THREADS; /* more threads than tiles, too */
    CHECK_STATUS(render_checked(volume, cam, &s, 40, 30, NULL, "256 threads"), SEGCAST_OK);
    s.threads = SEGCAST_MAX_THREADS + 1;
    CHECK_STATUS(render_checked(volume, cam, &s, 4, 4, NULL, "257 threads"),
                 SEGCAST_ERROR_LIMIT);
    s.threads = UINT32_MAX;
    CHECK_STATUS(render_checked(volume, cam, &s, 4, 4, NULL, "2^32-1 threads"),
                 SEGCAST_ERROR_LIMIT);
    s.threads = 2;
    s.tile_size = SEGCAST_MAX_IMAGE_DIM;
    CHECK_STATUS(render_checked(volume, cam, &s, 40, 30, NULL, "one tile"), SEGCAST_OK);
    s.tile_size = 1;
    CHECK_STATUS(render_checked(volume, cam, &s, 40, 30, NULL, "tiles of one pixel"),
                 SEGCAST_OK);
    s.tile_size = SEGCAST_MAX_IMAGE_DIM + 1;
    CHECK_STATUS(render_checked(volume, cam, &s, 4, 4, NULL, "tile 65537"),
                 SEGCAST_ERROR_LIMIT);
    /* Segment lengths far beyond any ray. */
    s.tile_size = 0;
    s.method = SEGCAST_SRC;
    s.max_length = UINT32_MAX;
    s.similarity = 1e30;
    CHECK_STATUS(render_checked(volume, cam, &s, 8, 8, NULL, "M = 2^32-1"), SEGCAST_OK);
    s.method = SEGCAST_SRC_FIXED;
    s.fixed_length = UINT32_MAX;
    CHECK_STATUS(render_checked(volume, cam, &s, 8, 8, NULL, "n = 2^32-1"), SEGCAST_OK);
    segcast_camera_destroy(cam);
    segcast_volume_release(volume);
}

static void test_composite_sizes(void)
{
    segcast_settings s;
    segcast_settings_default(&s);
    float samples[8] = {0, 60, 120, 180, 240, 250, 255, 10};
    float rgba[8];
    /* rays * samples_per_ray overflows size_t: no read may follow. */
    segcast_status st = segcast_composite(ctx, tf, &s, samples, NULL, SIZE_MAX / 4 + 1, 8, rgba,
                                          8, NULL);
    CHECK(st == SEGCAST_ERROR_LIMIT || st == SEGCAST_ERROR_INVALID_ARGUMENT,
          "2^62 rays of 8: %s", segcast_status_name(st));
    st = segcast_composite(ctx, tf, &s, samples, NULL, 2, SIZE_MAX / 2 + 1, rgba, 8, NULL);
    CHECK(st == SEGCAST_ERROR_LIMIT || st == SEGCAST_ERROR_INVALID_ARGUMENT,
          "2 rays of 2^63: %s", segcast_status_name(st));
    st = segcast_composite(ctx, tf, &s, samples, NULL, 3, 2, rgba, 8, NULL);
    CHECK(st == SEGCAST_ERROR_INVALID_ARGUMENT || st == SEGCAST_ERROR_LIMIT,
          "3 rays into 8 floats: %s", segcast_status_name(st));
    CHECK_STATUS(segcast_composite(ctx, tf, &s, samples, NULL, 2, 4, rgba, 8, NULL),
                 SEGCAST_OK);
    /* A long ray: a million samples, and the segment lengths of S = inf. */
    const size_t n = (size_t)1 << 20;
    float *ray = malloc(n * sizeof *ray);
    if (ray) {
        for (size_t i = 0; i < n; i++) ray[i] = (float)(i % 256);
        s.similarity = 1e30;
        s.max_length = UINT32_MAX;
        CHECK_STATUS(segcast_composite(ctx, tf, &s, ray, NULL, 1, n, rgba, 4, NULL),
                     SEGCAST_OK);
        CHECK(rgba[3] >= 0.0f && rgba[3] <= 1.0f, "alpha %g", (double)rgba[3]);
        free(ray);
    }
}

/* Extreme but finite geometry (lattice indices past 2^63, spacings of
 * 1e-30): cameras OK or INVALID_ARGUMENT, renders OK, INVALID_ARGUMENT or
 * LIMIT, pixels in [0, 1], no undefined conversion (UBSan). */
static void test_extreme_geometry(void)
{
    static const double spacings[][3] = {{1e-30, 1e-30, 1e-30}, {1e30, 1e30, 1e30},
                                         {1e-3, 1.0, 1e3}};
    static const double params[] = {1e-300, 1e-9, 1.0, 1e9, 1e300};
    static const double fovs[] = {1e-9, 0.5, 90.0, 179.999999};
    enum { N = 4 };
    uint8_t v[N * N * N];
    for (int i = 0; i < N * N * N; i++) v[i] = (uint8_t)(i * 4);
    const size_t dims[3] = {N, N, N};
    segcast_settings s;
    segcast_settings_default(&s);
    for (size_t a = 0; a < sizeof spacings / sizeof spacings[0]; a++) {
        segcast_volume *volume = NULL;
        segcast_status st = segcast_volume_create(ctx, v, SEGCAST_UINT8, dims, spacings[a],
                                                  SEGCAST_VOLUME_COPY, &volume);
        CHECK(st == SEGCAST_OK || st == SEGCAST_ERROR_INVALID_ARGUMENT, "spacing %g: %s",
              spacings[a][0], segcast_status_name(st));
        if (!volume) continue;
        const double sx = spacings[a][0];
        const double centre[3] = {1.5 * sx, 1.5 * spacings[a][1], 1.5 * spacings[a][2]};
        const double eyes[][3] = {{centre[0], centre[1] - 1e300, centre[2]},
                                  {centre[0] + sx, centre[1] - 3 * spacings[a][1], centre[2]},
                                  {centre[0], centre[1], centre[2] + 1e-300}};
        const double up[3] = {0.0, 1e-300, 1.0};
        for (size_t e = 0; e < 3; e++) {
            for (size_t p = 0; p < sizeof params / sizeof params[0]; p++) {
                segcast_camera *cam = NULL;
                st = segcast_camera_create_orthographic(ctx, eyes[e], centre, up, params[p],
                                                        &cam);
                CHECK(st == SEGCAST_OK || st == SEGCAST_ERROR_INVALID_ARGUMENT,
                      "ortho %zu %g: %s", e, params[p], segcast_status_name(st));
                if (cam) {
                    st = render_checked(volume, cam, &s, 5, 3, NULL, "extreme ortho");
                    CHECK(st == SEGCAST_OK || st == SEGCAST_ERROR_INVALID_ARGUMENT ||
                              st == SEGCAST_ERROR_LIMIT,
                          "render ortho eye %zu, height %g, spacing %g: %s: %s", e, params[p],
                          sx, segcast_status_name(st), segcast_last_error(ctx));
                }
                segcast_camera_destroy(cam);
            }
            for (size_t f = 0; f < sizeof fovs / sizeof fovs[0]; f++) {
                segcast_camera *cam = NULL;
                st = segcast_camera_create_perspective(ctx, eyes[e], centre, up, fovs[f], &cam);
                CHECK(st == SEGCAST_OK || st == SEGCAST_ERROR_INVALID_ARGUMENT,
                      "persp %zu %g: %s", e, fovs[f], segcast_status_name(st));
                if (cam) {
                    st = render_checked(volume, cam, &s, 5, 3, NULL, "extreme perspective");
                    CHECK(st == SEGCAST_OK || st == SEGCAST_ERROR_INVALID_ARGUMENT ||
                              st == SEGCAST_ERROR_LIMIT,
                          "render persp eye %zu, fov %g, spacing %g: %s: %s", e, fovs[f], sx,
                          segcast_status_name(st), segcast_last_error(ctx));
                }
                segcast_camera_destroy(cam);
            }
        }
        segcast_volume_release(volume);
    }
}

/* A box whose diagonal holds more than SEGCAST_MAX_RAY_SAMPLES steps is
 * refused up front with LIMIT (it would otherwise run for hours); the unit
 * cube at the smallest step renders. */
static void test_ray_sample_limit(void)
{
    uint8_t v[2 * 2 * 2] = {0};
    const size_t dims[3] = {2, 2, 2};
    const double spacing_far[3] = {1e-6, 1.0, 1e6};  /* diagonal 1e6, dt 5e-7 */
    const double spacing_ok[3] = {1.0, 1.0, 1.0};
    segcast_settings s;
    segcast_settings_default(&s);
    float rgba[4 * 2 * 2];
    for (int which = 0; which < 2; which++) {
        segcast_volume *volume = NULL;
        segcast_camera *cam = NULL;
        CHECK_STATUS(segcast_volume_create(ctx, v, SEGCAST_UINT8, dims,
                                           which ? spacing_ok : spacing_far,
                                           SEGCAST_VOLUME_COPY, &volume), SEGCAST_OK);
        CHECK_STATUS(segcast_camera_create_looking(ctx, volume, "-y", "+z", 0.0, &cam),
                     SEGCAST_OK);
        s.step = which ? SEGCAST_MIN_STEP : 0.5;
        segcast_status st = segcast_render(ctx, volume, tf, cam, &s, 2, 2, rgba, 16, NULL);
        if (which) {
            CHECK(st == SEGCAST_OK, "unit cube at step %g: %s: %s", s.step,
                  segcast_status_name(st), segcast_last_error(ctx));
        } else {
            CHECK(st == SEGCAST_ERROR_LIMIT, "spacing (1e-6, 1, 1e6): %s",
                  segcast_status_name(st));
            CHECK(strstr(segcast_last_error(ctx), "SEGCAST_MAX_RAY_SAMPLES") != NULL,
                  "message: %s", segcast_last_error(ctx));
        }
        segcast_camera_destroy(cam);
        segcast_volume_release(volume);
    }
}

int main(void)
{
    static const double opacity[] = {0, 0, 50, 0, 100, 0.10, 200, 0.40, 255, 0.40};
    static const double color[] = {50, 0.8, 0.4, 0.3, 255, 1.0, 1.0, 0.9};
    if (segcast_context_create(&ctx) != SEGCAST_OK ||
        segcast_tf_create_points(ctx, opacity, 5, color, 2, 0, 255, 256, 1, &tf) != SEGCAST_OK) {
        printf("FAIL set-up: %s\n0 passed, 1 failed, 0 skipped\n", segcast_last_error(ctx));
        segcast_context_destroy(ctx);
        return 1;
    }
    RUN(test_volume_dims_past_the_limits);
    RUN(test_volume_of_max_dim_along_one_axis);
    const char *huge = getenv("SEGCAST_TEST_HUGE");
    if (SANITIZED || !huge || strcmp(huge, "1") != 0)
        SKIP(test_volume_of_max_voxels, "reads 16 GiB of zero pages (20-50 s): "
                                        "SEGCAST_TEST_HUGE=1 in a plain build runs it");
    else
        RUN(test_volume_of_max_voxels);
    RUN(test_image_sizes);
    RUN(test_tf_entries_limit);
    RUN(test_thread_and_tile_limits);
    RUN(test_composite_sizes);
    RUN(test_extreme_geometry);
    RUN(test_ray_sample_limit);
    segcast_tf_release(tf);
    segcast_context_destroy(ctx);
    return TEST_SUMMARY();
}
