/* test_progress.c -- settings.progress: when it is called, from which
 * thread, and what a cancelled render leaves in the image (segcast.h:
 * finished tiles as rendered, every other pixel the background), on the
 * scalar and SIMD tile pool and on OpenCL; and the sized reading of
 * settings and writing of stats (segcast.h, "How the two public structs
 * grow").
 *
 * No timing is asserted.  To cancel after the first tile without a race,
 * the callback sleeps at fraction 0 for longer than the reporting interval,
 * so the call after the calling thread's first tile is due whatever the
 * machine's speed.  Under make check-sanitize, cancelled renders are also
 * checked for leaks. */
#include "check.h"

#include "segcast.h"

#include <pthread.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define SIZE 48
#define W 96
#define H 80
#define TILE 16

static segcast_context *ctx;
static segcast_volume *vol;
static segcast_tf *tf;
static segcast_camera *cam;
static const float bg[4] = {0.25f, 0.125f, 0.0625f, 0.5f};

typedef struct recorder {
    pthread_t caller;
    int calls, wrong_thread, in_call, overlapping, out_of_range, backwards;
    double first, last;
    int cancel_at_call;     /* return 1 at this call (0-based); -1: never */
    int sleep_first;        /* sleep past the interval at fraction 0 */
    int cancel_at_end;      /* return 1 at fraction 1 */
} recorder;

static int record(void *user, double fraction)
{
    recorder *r = user;
    if (__atomic_add_fetch(&r->in_call, 1, __ATOMIC_SEQ_CST) != 1) r->overlapping++;
    if (!pthread_equal(pthread_self(), r->caller)) r->wrong_thread++;
    if (!(fraction >= 0.0 && fraction <= 1.0)) r->out_of_range++;
    if (r->calls == 0) r->first = fraction;
    else if (fraction < r->last) r->backwards++;
    r->last = fraction;
    int cancel = r->calls == r->cancel_at_call || (r->cancel_at_end && fraction == 1.0);
    if (r->calls == 0 && r->sleep_first) {
        struct timespec ts = {0, 4 * SEGCAST_PROGRESS_INTERVAL_MS * 1000000L};
        nanosleep(&ts, NULL);
    }
    r->calls++;
    __atomic_sub_fetch(&r->in_call, 1, __ATOMIC_SEQ_CST);
    return cancel;
}

static void recorder_init(recorder *r, int cancel_at_call, int sleep_first)
{
    memset(r, 0, sizeof *r);
    r->caller = pthread_self();
    r->cancel_at_call = cancel_at_call;
    r->sleep_first = sleep_first;
}

static segcast_settings base_settings(segcast_backend backend, segcast_isa isa, uint32_t threads)
{
    segcast_settings s;
    segcast_settings_default(&s);
    s.method = SEGCAST_SRC;
    s.step = 0.25;
    s.backend = backend;
    s.isa = isa;
    s.threads = threads;
    s.tile_size = TILE;
    memcpy(s.background, bg, sizeof bg);
    return s;
}

static float *new_image(void)
{
    float *img = malloc(sizeof(float) * 4 * W * H);
    for (size_t i = 0; img && i < 4 * W * H; i++) img[i] = -1.0f; /* poison */
    return img;
}

static segcast_status render(const segcast_settings *s, float *img, segcast_stats *stats)
{
    return segcast_render(ctx, vol, tf, cam, s, W, H, img, (size_t)4 * W * H, stats);
}

static int is_background(const float *px)
{
    return px[0] == bg[0] && px[1] == bg[1] && px[2] == bg[2] && px[3] == bg[3];
}

/* Each tile of `got` (tile x tile pixels, rows [0, H)) equals `full`
 * throughout, or is background throughout; counts both kinds. */
static void classify_tiles(const float *got, const float *full, uint32_t tile_w,
                           uint32_t tile_h, int *rendered, int *blank, int *mixed)
{
    *rendered = *blank = *mixed = 0;
    for (uint32_t ty = 0; ty < H; ty += tile_h)
        for (uint32_t tx = 0; tx < W; tx += tile_w) {
            int same = 1, background = 1;
            for (uint32_t y = ty; y < ty + tile_h && y < H; y++)
                for (uint32_t x = tx; x < tx + tile_w && x < W; x++) {
                    size_t i = 4 * ((size_t)y * W + x);
                    if (memcmp(got + i, full + i, 4 * sizeof(float)) != 0) same = 0;
                    if (!is_background(got + i)) background = 0;
                }
            if (same && !background) (*rendered)++;
            else if (background) (*blank)++;
            else (*mixed)++;
        }
}

/* --- CPU ------------------------------------------------------------------ */

static void calls_from_the_caller_in_order(segcast_isa isa, uint32_t threads)
{
    segcast_settings plain = base_settings(SEGCAST_BACKEND_CPU, isa, threads);
    float *want = new_image(), *got = new_image();
    CHECK_STATUS(render(&plain, want, NULL), SEGCAST_OK);

    recorder r;
    recorder_init(&r, -1, 1);
    segcast_settings s = plain;
    s.progress = record;
    s.progress_user = &r;
    segcast_stats stats = SEGCAST_STATS_INIT;
    CHECK_STATUS(render(&s, got, &stats), SEGCAST_OK);
    CHECK(memcmp(want, got, sizeof(float) * 4 * W * H) == 0,
          "isa %d threads %u: the callback changed the image", (int)isa, (unsigned)threads);
    /* 0 first, then (after the sleep) at least one tile report, then 1. */
    CHECK(r.calls >= 3, "calls %d", r.calls);
    CHECK(r.first == 0.0 && r.last == 1.0, "first %g last %g", r.first, r.last);
    CHECK(r.wrong_thread == 0, "%d calls from a worker thread", r.wrong_thread);
    CHECK(r.overlapping == 0 && r.out_of_range == 0 && r.backwards == 0,
          "overlapping %d, out of [0, 1] %d, backwards %d", r.overlapping, r.out_of_range,
          r.backwards);
    CHECK(stats.rays == (uint64_t)W * H, "stats written: rays %llu",
          (unsigned long long)stats.rays);
    free(want);
    free(got);
}

static void test_progress_calls(void)
{
    calls_from_the_caller_in_order(SEGCAST_ISA_SCALAR, 1);
    calls_from_the_caller_in_order(SEGCAST_ISA_SCALAR, 4);
    calls_from_the_caller_in_order(SEGCAST_ISA_AUTO, 3);
}

static void cancel_after_first_tile(segcast_isa isa, uint32_t threads)
{
    segcast_settings plain = base_settings(SEGCAST_BACKEND_CPU, isa, threads);
    float *full = new_image(), *got = new_image();
    CHECK_STATUS(render(&plain, full, NULL), SEGCAST_OK);

    recorder r;
    recorder_init(&r, 1, 1);
    segcast_settings s = plain;
    s.progress = record;
    s.progress_user = &r;
    segcast_stats stats = SEGCAST_STATS_INIT;
    stats.rays = 12345;
    CHECK_STATUS(render(&s, got, &stats), SEGCAST_ERROR_CANCELLED);
    CHECK(strstr(segcast_last_error(ctx), "cancelled") != NULL, "message: %s",
          segcast_last_error(ctx));
    CHECK(r.calls == 2, "no call after the cancelling one: %d calls", r.calls);
    /* One thread renders its first tile after the sleep and reports: the
     * cancel comes mid-render.  With workers, a loaded machine may let them
     * finish every tile while the caller sleeps, so that the second call is
     * the final one: the image must still be defined (below). */
    if (threads == 1) CHECK(r.last > 0.0 && r.last < 1.0, "cancelled at %g", r.last);
    CHECK(stats.rays == 12345, "stats are not written after a cancel");
    int rendered, blank, mixed;
    int tiles = ((W + TILE - 1) / TILE) * ((H + TILE - 1) / TILE);
    classify_tiles(full, full, TILE, TILE, &rendered, &blank, &mixed);
    CHECK(rendered == tiles, "the scene leaves no tile background by itself");
    classify_tiles(got, full, TILE, TILE, &rendered, &blank, &mixed);
    CHECK(mixed == 0, "isa %d threads %u: %d tiles neither rendered nor background",
          (int)isa, (unsigned)threads, mixed);
    CHECK(rendered >= 1 && rendered + blank == tiles,
          "rendered %d, background %d of %d tiles", rendered, blank, tiles);
    if (threads == 1)
        CHECK(rendered == 1, "one thread cancelled after its first tile: %d rendered",
              rendered);
    free(full);
    free(got);
}

static void test_cancel_mid_render(void)
{
    cancel_after_first_tile(SEGCAST_ISA_SCALAR, 1);
    cancel_after_first_tile(SEGCAST_ISA_SCALAR, 4);
    cancel_after_first_tile(SEGCAST_ISA_AUTO, 1);
    cancel_after_first_tile(SEGCAST_ISA_AUTO, 3);
}

static void test_cancel_at_start_and_end(void)
{
    segcast_settings s = base_settings(SEGCAST_BACKEND_CPU, SEGCAST_ISA_AUTO, 2);
    recorder r;
    recorder_init(&r, 0, 0);
    s.progress = record;
    s.progress_user = &r;
    float *got = new_image();
    CHECK_STATUS(render(&s, got, NULL), SEGCAST_ERROR_CANCELLED);
    CHECK(r.calls == 1 && r.first == 0.0, "one call, at 0: %d", r.calls);
    int all_background = 1;
    for (size_t p = 0; p < (size_t)W * H; p++) all_background &= is_background(got + 4 * p);
    CHECK(all_background, "cancelled at the start: the whole image is the background");

    /* Cancelling at 1: the image is complete, the status still says so. */
    segcast_settings plain = base_settings(SEGCAST_BACKEND_CPU, SEGCAST_ISA_AUTO, 2);
    float *full = new_image();
    CHECK_STATUS(render(&plain, full, NULL), SEGCAST_OK);
    recorder last;
    recorder_init(&last, -1, 0);
    last.cancel_at_end = 1;
    s.progress_user = &last;
    CHECK_STATUS(render(&s, got, NULL), SEGCAST_ERROR_CANCELLED);
    CHECK(last.last == 1.0, "cancelled by the final call (%g)", last.last);
    CHECK(memcmp(full, got, sizeof(float) * 4 * W * H) == 0, "complete image");
    /* The context still renders normally afterwards. */
    CHECK_STATUS(render(&plain, got, NULL), SEGCAST_OK);
    CHECK(segcast_last_error(ctx)[0] == '\0', "message cleared");
    free(full);
    free(got);
}

/* --- OpenCL: cancellation between bands ------------------------------------ */

static void test_cancel_opencl(void)
{
    segcast_settings plain = base_settings(SEGCAST_BACKEND_OPENCL, SEGCAST_ISA_AUTO, 0);
    float *full = new_image(), *got = new_image();
    CHECK_STATUS(render(&plain, full, NULL), SEGCAST_OK);

    recorder r;
    recorder_init(&r, -1, 1);
    segcast_settings s = plain;
    s.progress = record;
    s.progress_user = &r;
    CHECK_STATUS(render(&s, got, NULL), SEGCAST_OK);
    CHECK(memcmp(full, got, sizeof(float) * 4 * W * H) == 0, "banding changed the image");
    CHECK(r.first == 0.0 && r.last == 1.0 && r.wrong_thread == 0 && r.backwards == 0,
          "opencl calls: first %g last %g wrong thread %d", r.first, r.last, r.wrong_thread);

    /* A width that makes 2^16-pixel bands of few rows: cancelling after the
     * first band leaves rows below it as the background. */
    free(full);
    free(got);
    enum { CW = 4096, CH = 64 };
    full = malloc(sizeof(float) * 4 * CW * CH);
    got = malloc(sizeof(float) * 4 * CW * CH);
    CHECK_STATUS(segcast_render(ctx, vol, tf, cam, &plain, CW, CH, full,
                                (size_t)4 * CW * CH, NULL), SEGCAST_OK);
    recorder_init(&r, 1, 1);
    for (size_t i = 0; i < (size_t)4 * CW * CH; i++) got[i] = -1.0f;
    CHECK_STATUS(segcast_render(ctx, vol, tf, cam, &s, CW, CH, got, (size_t)4 * CW * CH,
                                NULL), SEGCAST_ERROR_CANCELLED);
    CHECK(r.last > 0.0 && r.last < 1.0, "cancelled at %g", r.last);
    uint32_t first_blank = CH;
    int bad = 0;
    for (uint32_t y = 0; y < CH; y++) {
        int same = memcmp(got + 4 * (size_t)y * CW, full + 4 * (size_t)y * CW,
                          sizeof(float) * 4 * CW) == 0;
        int blank = 1;
        for (uint32_t x = 0; x < CW; x++) blank &= is_background(got + 4 * ((size_t)y * CW + x));
        if (blank && first_blank == CH) first_blank = y;
        if (y < first_blank ? !same : !blank) bad++;
    }
    CHECK(bad == 0, "%d rows neither rendered (above) nor background (below)", bad);
    CHECK(first_blank > 0 && first_blank < CH, "rendered rows %u of %u", first_blank, CH);
    free(full);
    free(got);
}

/* --- Sized structs ---------------------------------------------------------- */

static void test_sized_structs(void)
{
    segcast_settings s = base_settings(SEGCAST_BACKEND_CPU, SEGCAST_ISA_AUTO, 1);
    CHECK(s.size == sizeof s, "segcast_settings_default sets size: %zu", s.size);
    float *img = new_image();
    segcast_settings bad = s;
    bad.size = 0;
    CHECK_STATUS(render(&bad, img, NULL), SEGCAST_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(segcast_last_error(ctx), "settings->size 0") != NULL, "%s",
          segcast_last_error(ctx));
    /* Shorter than the first sized layout (0.2, which ends with
     * progress_user); a 0.2-sized struct itself is read with defaults. */
    bad.size = offsetof(segcast_settings, progress_user);
    CHECK_STATUS(render(&bad, img, NULL), SEGCAST_ERROR_INVALID_ARGUMENT);
    bad.size = offsetof(segcast_settings, progress_user) + sizeof(void *);
    CHECK_STATUS(render(&bad, img, NULL), SEGCAST_OK);

    /* A newer header's larger struct: accepted while its unknown tail is 0. */
    struct { segcast_settings s; uint64_t newer[2]; } big;
    memset(&big, 0, sizeof big);
    big.s = s;
    big.s.size = sizeof big;
    CHECK_STATUS(render(&big.s, img, NULL), SEGCAST_OK);
    big.newer[1] = 1;
    CHECK_STATUS(render(&big.s, img, NULL), SEGCAST_ERROR_INVALID_ARGUMENT);

    segcast_stats st = SEGCAST_STATS_INIT;
    CHECK(st.size == sizeof st && st.rays == 0, "SEGCAST_STATS_INIT");
    st.size = 0;
    CHECK_STATUS(render(&s, img, &st), SEGCAST_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(segcast_last_error(ctx), "SEGCAST_STATS_INIT") != NULL, "%s",
          segcast_last_error(ctx));
    CHECK(st.rays == 0, "not written on error");
    /* Written up to its size and not a byte further. */
    struct { segcast_stats st; unsigned char after[32]; } guard;
    memset(&guard, 0xa5, sizeof guard);
    guard.st.size = sizeof guard.st;
    CHECK_STATUS(render(&s, img, &guard.st), SEGCAST_OK);
    int untouched = 1;
    for (size_t i = 0; i < sizeof guard.after; i++) untouched &= guard.after[i] == 0xa5;
    CHECK(untouched && guard.st.size == sizeof guard.st && guard.st.rays == (uint64_t)W * H,
          "stats written within their size");
    free(img);
}

int main(void)
{
    size_t dims[3] = {SIZE, SIZE, SIZE};
    double spacing[3] = {1, 1, 1};
    uint8_t *voxels = malloc(SIZE * SIZE * SIZE);
    if (segcast_context_create(&ctx) != SEGCAST_OK || !voxels ||
        segcast_phantom(ctx, "noise", SIZE, voxels, SIZE * SIZE * SIZE) != SEGCAST_OK ||
        segcast_volume_create(ctx, voxels, SEGCAST_UINT8, dims, spacing, SEGCAST_VOLUME_COPY,
                              &vol) != SEGCAST_OK ||
        segcast_tf_create_preset(ctx, "noise", &tf) != SEGCAST_OK ||
        segcast_camera_create_looking(ctx, vol, "-y", "+z", 0.5 * SIZE, &cam) != SEGCAST_OK) {
        fprintf(stderr, "setup failed: %s\n", segcast_last_error(ctx));
        return 1;
    }
    free(voxels);
    /* The camera sees the noise volume in every pixel, so no tile of the
     * full image is the background by itself. */
    RUN(test_progress_calls);
    RUN(test_cancel_mid_render);
    RUN(test_cancel_at_start_and_end);
    size_t devices = 0;
    if (segcast_opencl_device_count(ctx, &devices) == SEGCAST_OK && devices > 0)
        RUN(test_cancel_opencl);
    else
        SKIP(test_cancel_opencl, "no OpenCL device");
    RUN(test_sized_structs);
    segcast_camera_destroy(cam);
    segcast_tf_release(tf);
    segcast_volume_release(vol);
    segcast_context_destroy(ctx);
    return TEST_SUMMARY();
}
