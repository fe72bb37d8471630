/* test_fault_injection.c -- every allocation the library makes may fail:
 * each failure returns a status (SEGCAST_ERROR_OUT_OF_MEMORY, with a
 * message), leaves no output handle, leaks nothing and leaves the context
 * usable.
 *
 * For each call under test, n = 0, 1, 2, ... : make the n-th allocation of
 * the call fail (sc_alloc_fail_after, lib/alloc.c), run the call, and check
 * the outcome, until the call gets through without reaching its n-th
 * allocation.  Leaks are counted by the allocator itself (sc_alloc_live),
 * and LeakSanitizer checks again at exit.
 *
 * Needs the library built with -DSEGCAST_FAULT_INJECTION, which make
 * check-sanitize does (build/asan); the plain build skips it. */
#include "check.h"
#include "internal.h"

#ifndef SEGCAST_FAULT_INJECTION

int main(void)
{
    (void)check_failures;
    SKIP(test_fault_injection, "library built without -DSEGCAST_FAULT_INJECTION "
                               "(make check-sanitize runs it)");
    return TEST_SUMMARY();
}

#else

#include <stdlib.h>
#include <string.h>

#define IMAGE_W 24
#define IMAGE_H 16
#define IMAGE_FLOATS ((size_t)4 * IMAGE_W * IMAGE_H)
#define MAX_ALLOCATIONS 5000  /* a call making more is reported as a failure */

enum { NX = 12, NY = 10, NZ = 9 };

/* Everything a call may need, made with injection off. */
typedef struct fixture {
    segcast_context *ctx;
    segcast_volume *volume;
    segcast_tf *tf;
    segcast_camera *camera;
    segcast_settings settings;   /* for the render and composite cases */
    float image[IMAGE_FLOATS];
} fixture;

static uint8_t voxels[NX * NY * NZ];
static const double opacity_points[] = {0, 0, 50, 0, 100, 0.10, 200, 0.40, 255, 0.40};
static const double color_points[] = {50, 0.8, 0.4, 0.3, 255, 1.0, 1.0, 0.9};

static int fixture_make(fixture *f, int with_scene)
{
    static const size_t dims[3] = {NX, NY, NZ};
    static const double spacing[3] = {1.0, 0.8, 1.2};
    static const double eye[3] = {-15.0, 25.0, 20.0}, centre[3] = {5.5, 3.6, 4.8},
                        up[3] = {0, 0, 1};
    memset(f, 0, sizeof *f);
    segcast_settings_default(&f->settings);
    if (segcast_context_create(&f->ctx) != SEGCAST_OK) return 0;
    if (!with_scene) return 1;
    return segcast_volume_create(f->ctx, voxels, SEGCAST_UINT8, dims, spacing,
                                 SEGCAST_VOLUME_COPY, &f->volume) == SEGCAST_OK &&
           segcast_tf_create_points(f->ctx, opacity_points, 5, color_points, 2, 0, 255, 256, 1,
                                    &f->tf) == SEGCAST_OK &&
           segcast_camera_create_perspective(f->ctx, eye, centre, up, 45.0, &f->camera) ==
               SEGCAST_OK;
}

static void fixture_free(fixture *f)
{
    segcast_camera_destroy(f->camera);
    segcast_tf_release(f->tf);
    segcast_volume_release(f->volume);
    segcast_context_destroy(f->ctx);
}

/* A call under test: returns its status; a handle it made on success is
 * destroyed by the call itself, and on failure it checks *out == NULL. */
typedef segcast_status (*call_fn)(fixture *f);

#define OUT_MUST_BE_NULL(st, out, what)                                      \
    CHECK((st) == SEGCAST_OK || (out) == NULL, "%s failed (%s) but *out is set", \
          (what), segcast_status_name(st))

static const void *junk = &junk; /* a non-NULL *out that a failure must reset */

static segcast_status call_context_create(fixture *f)
{
    segcast_context *c = (segcast_context *)junk;
    segcast_status st = segcast_context_create(&c);
    (void)f;
    OUT_MUST_BE_NULL(st, c, "context_create");
    if (st == SEGCAST_OK) segcast_context_destroy(c);
    return st;
}

static segcast_status volume_create(fixture *f, segcast_dtype type, segcast_volume_mode mode)
{
    static float floats[NX * NY * NZ];
    static uint16_t shorts[NX * NY * NZ];
    const void *data = voxels;
    for (size_t i = 0; i < NX * NY * NZ; i++) {
        floats[i] = (float)voxels[i];
        shorts[i] = (uint16_t)(voxels[i] * 3u);
    }
    if (type == SEGCAST_FLOAT32) data = floats;
    if (type == SEGCAST_UINT16 || type == SEGCAST_INT16) data = shorts;
    const size_t dims[3] = {NX, NY, NZ};
    const double spacing[3] = {1, 1, 1};
    segcast_volume *v = (segcast_volume *)junk;
    segcast_status st = segcast_volume_create(f->ctx, data, type, dims, spacing, mode, &v);
    OUT_MUST_BE_NULL(st, v, "volume_create");
    if (st == SEGCAST_OK) {
        segcast_volume_retain(v);
        segcast_volume_release(v);
        segcast_volume_release(v);
    }
    return st;
}

static segcast_status call_volume_copy_u8(fixture *f)
{
    return volume_create(f, SEGCAST_UINT8, SEGCAST_VOLUME_COPY);
}
static segcast_status call_volume_copy_f32(fixture *f)
{
    return volume_create(f, SEGCAST_FLOAT32, SEGCAST_VOLUME_COPY);
}
static segcast_status call_volume_borrow_i16(fixture *f)
{
    return volume_create(f, SEGCAST_INT16, SEGCAST_VOLUME_BORROW);
}

static segcast_status call_tf_table(fixture *f)
{
    float table[4 * 5] = {0, 0, 0, 0, 1, 0, 0, 0.1f, 0, 1, 0, 0.3f, 0, 0, 1, 0.6f, 1, 1, 1, 1};
    segcast_tf *t = (segcast_tf *)junk;
    segcast_status st = segcast_tf_create_table(f->ctx, table, 5, 0, 255, 1, &t);
    OUT_MUST_BE_NULL(st, t, "tf_create_table");
    segcast_tf_release(st == SEGCAST_OK ? t : NULL);
    return st;
}

static segcast_status call_tf_points(fixture *f)
{
    segcast_tf *t = (segcast_tf *)junk;
    segcast_status st = segcast_tf_create_points(f->ctx, opacity_points, 5, color_points, 2, 0,
                                                 255, 1024, 2.0, &t);
    OUT_MUST_BE_NULL(st, t, "tf_create_points");
    segcast_tf_release(st == SEGCAST_OK ? t : NULL);
    return st;
}

/* Every preset, one after the other, in one call. */
static segcast_status call_tf_presets(fixture *f)
{
    for (size_t i = 0; segcast_tf_preset_name(i); i++) {
        segcast_tf *t = (segcast_tf *)junk;
        segcast_status st = segcast_tf_create_preset(f->ctx, segcast_tf_preset_name(i), &t);
        OUT_MUST_BE_NULL(st, t, segcast_tf_preset_name(i));
        if (st != SEGCAST_OK) return st;
        segcast_tf_release(t);
    }
    return SEGCAST_OK;
}

static segcast_status call_cameras(fixture *f)
{
    static const double eye[3] = {0, -10, 0}, centre[3] = {0, 0, 0}, up[3] = {0, 0, 1};
    segcast_camera *c = (segcast_camera *)junk;
    segcast_status st = segcast_camera_create_orthographic(f->ctx, eye, centre, up, 3, &c);
    OUT_MUST_BE_NULL(st, c, "camera_create_orthographic");
    if (st != SEGCAST_OK) return st;
    segcast_camera_destroy(c);
    c = (segcast_camera *)junk;
    st = segcast_camera_create_perspective(f->ctx, eye, centre, up, 30, &c);
    OUT_MUST_BE_NULL(st, c, "camera_create_perspective");
    if (st != SEGCAST_OK) return st;
    segcast_camera_destroy(c);
    c = (segcast_camera *)junk;
    st = segcast_camera_create_looking(f->ctx, f->volume, "-y", "+z", 0, &c);
    OUT_MUST_BE_NULL(st, c, "camera_create_looking");
    if (st == SEGCAST_OK) segcast_camera_destroy(c);
    return st;
}

static segcast_status call_phantoms(fixture *f)
{
    static uint8_t out[16 * 16 * 16];
    for (size_t i = 0; segcast_phantom_name(i); i++) {
        segcast_status st = segcast_phantom(f->ctx, segcast_phantom_name(i), 16, out, sizeof out);
        if (st != SEGCAST_OK) return st;
    }
    return SEGCAST_OK;
}

static segcast_status call_render(fixture *f)
{
    return segcast_render(f->ctx, f->volume, f->tf, f->camera, &f->settings, IMAGE_W, IMAGE_H,
                          f->image, IMAGE_FLOATS, NULL);
}

/* An oblique, mirrored volume (orientation.c) made and rendered in one
 * call: its creation and its render fail cleanly like the identity's. */
static segcast_status call_render_oriented(fixture *f)
{
    static const size_t dims[3] = {NX, NY, NZ};
    static const double spacing[3] = {1.0, 0.8, 1.2}, origin[3] = {3.0, -2.0, 1.5};
    /* 30 degrees about z, then y negated: det -1, orthonormal only to
     * about 1e-5 (printed to five digits), so the polar factor is taken. */
    static const double direction[9] = {0.86603, -0.5, 0, -0.5, -0.86603, 0, 0, 0, 1};
    segcast_volume *v = (segcast_volume *)junk;
    segcast_status st = segcast_volume_create_oriented(f->ctx, voxels, SEGCAST_UINT8, dims,
                                                       spacing, origin, direction,
                                                       SEGCAST_VOLUME_COPY, &v);
    OUT_MUST_BE_NULL(st, v, "volume_create_oriented");
    if (st != SEGCAST_OK) return st;
    st = segcast_render(f->ctx, v, f->tf, f->camera, &f->settings, IMAGE_W, IMAGE_H, f->image,
                        IMAGE_FLOATS, NULL);
    segcast_volume_release(v);
    return st;
}

/* Two renders in one context: the second may reuse what the first cached,
 * or rebuild it when the step changed. */
static segcast_status call_render_twice(fixture *f)
{
    segcast_status st = call_render(f);
    if (st != SEGCAST_OK) return st;
    double step = f->settings.step;
    f->settings.step = step * 1.5;
    st = call_render(f);
    f->settings.step = step;
    if (st != SEGCAST_OK) return st;
    return call_render(f);
}

enum { RAYS = 6, SAMPLES = 40 };

static segcast_status call_composite(fixture *f)
{
    float samples[RAYS * SAMPLES], gradients[RAYS * SAMPLES];
    for (int i = 0; i < RAYS * SAMPLES; i++) {
        samples[i] = (float)((i * 29) % 256);
        gradients[i] = (float)(i % 7);
    }
    return segcast_composite(f->ctx, f->tf, &f->settings, samples, gradients, RAYS, SAMPLES,
                             f->image, 4 * RAYS, NULL);
}

static segcast_status call_opencl_devices(fixture *f)
{
    size_t count = 0;
    char name[256];
    segcast_status st = segcast_opencl_device_count(f->ctx, &count);
    if (st == SEGCAST_OK && count > 0) st = segcast_opencl_device_name(f->ctx, 0, name,
                                                                        sizeof name);
    return st;
}

/* --- The sweep --------------------------------------------------------------- */

typedef void (*settings_fn)(segcast_settings *s);

/* What the call gives without any failure (image floats), to compare with. */
static float expected[IMAGE_FLOATS];

static int run_clean(call_fn call, int with_scene, settings_fn setup, segcast_status *st)
{
    fixture *f = malloc(sizeof *f);
    if (!f) return 0;
    int ok = fixture_make(f, with_scene);
    if (ok) {
        if (setup) setup(&f->settings);
        *st = call(f);
        memcpy(expected, f->image, sizeof expected);
    }
    fixture_free(f);
    free(f);
    return ok;
}

/* Runs `call` with its n-th allocation failing, for every n it reaches.
 * compares: the call writes f->image, which must then match the clean run
 * whenever it reports success. */
static void sweep(const char *name, call_fn call, int with_scene, settings_fn setup,
                  int compares)
{
    segcast_status clean = SEGCAST_OK;
    if (!run_clean(call, with_scene, setup, &clean)) {
        CHECK(0, "%s: the fixture could not be made", name);
        return;
    }
    CHECK(clean == SEGCAST_OK, "%s without injected failures: %s", name,
          segcast_status_name(clean));
    if (clean != SEGCAST_OK) return;
    fixture *f = malloc(sizeof *f);
    if (!f) return;
    long n;
    int problems = 0;
    for (n = 0; n < MAX_ALLOCATIONS && problems < 3; n++) {
        long live_before = sc_alloc_live();
        if (!fixture_make(f, with_scene)) {
            CHECK(0, "%s: the fixture could not be made", name);
            fixture_free(f);
            break;
        }
        if (setup) setup(&f->settings);
        int before = check_failures;
        sc_alloc_fail_after(n);
        segcast_status st = call(f);
        int reached = sc_alloc_fail_after(-1) < 0;
        if (st != SEGCAST_OK) {
            CHECK(reached, "%s: %s with no allocation failing (n = %ld)", name,
                  segcast_status_name(st), n);
            CHECK(st == SEGCAST_ERROR_OUT_OF_MEMORY, "%s: allocation %ld failed: got %s (%s)",
                  name, n, segcast_status_name(st), segcast_last_error(f->ctx));
            /* context_create has no context to leave a message in. */
            CHECK(call == call_context_create || segcast_last_error(f->ctx)[0] != '\0',
                  "%s: allocation %ld failed: no message", name, n);
            /* The context stays usable: the same call now succeeds. */
            st = call(f);
            CHECK(st == SEGCAST_OK, "%s: after allocation %ld failed, the retry got %s (%s)",
                  name, n, segcast_status_name(st), segcast_last_error(f->ctx));
        }
        /* A success despite a failed allocation (a fallback) must still be
         * right. */
        if (st == SEGCAST_OK && compares)
            CHECK(memcmp(f->image, expected, sizeof expected) == 0,
                  "%s: allocation %ld failed: the call succeeded with other pixels", name, n);
        fixture_free(f);
        long leaked = sc_alloc_live() - live_before;
        CHECK(leaked == 0, "%s: allocation %ld failed: %ld allocations leaked", name, n, leaked);
        if (check_failures != before) problems++;
        if (!reached) break;
    }
    CHECK(n < MAX_ALLOCATIONS, "%s: still allocating after %d allocations", name,
          MAX_ALLOCATIONS);
    printf("     %-36s %ld allocation%s, each failure tried\n", name, n, n == 1 ? "" : "s");
    free(f);
}

/* --- Render settings of the cases ----------------------------------------- */

static void scalar_trc(segcast_settings *s) { s->method = SEGCAST_TRC; s->isa = SEGCAST_ISA_SCALAR; s->threads = 1; }
static void scalar_src(segcast_settings *s) { s->isa = SEGCAST_ISA_SCALAR; s->threads = 1; }
static void scalar_src_gradient(segcast_settings *s)
{
    s->isa = SEGCAST_ISA_SCALAR;
    s->threads = 1;
    s->gradient_similarity = 2.0;
    s->representative = SEGCAST_REP_MEAN;
}
static void scalar_fixed_region(segcast_settings *s)
{
    s->method = SEGCAST_SRC_FIXED;
    s->isa = SEGCAST_ISA_SCALAR;
    s->threads = 1;
    s->use_region = 1;
    s->region_lo[0] = 2; s->region_hi[0] = NX - 1;
    s->region_lo[1] = 0; s->region_hi[1] = 5;
    s->region_lo[2] = 1; s->region_hi[2] = NZ - 1;
}
static void no_skipping(segcast_settings *s) { s->empty_space_skipping = 0; s->threads = 1; }
static void three_threads(segcast_settings *s) { s->threads = 3; s->tile_size = 8; }
static void best_isa(segcast_settings *s) { s->isa = segcast_isa_best(); s->threads = 2; }
static void opencl(segcast_settings *s) { s->backend = SEGCAST_BACKEND_OPENCL; }
static void opencl_src(segcast_settings *s) { s->backend = SEGCAST_BACKEND_OPENCL; s->method = SEGCAST_SRC; }
static void composite_src_gradient(segcast_settings *s) { s->gradient_similarity = 1.0; }
static void composite_fixed(segcast_settings *s) { s->method = SEGCAST_SRC_FIXED; }

static void test_handles(void)
{
    sweep("context_create", call_context_create, 0, NULL, 0);
    sweep("volume_create copy uint8", call_volume_copy_u8, 0, NULL, 0);
    sweep("volume_create copy float32", call_volume_copy_f32, 0, NULL, 0);
    sweep("volume_create borrow int16", call_volume_borrow_i16, 0, NULL, 0);
    sweep("tf_create_table", call_tf_table, 0, NULL, 0);
    sweep("tf_create_points", call_tf_points, 0, NULL, 0);
    sweep("tf_create_preset (all)", call_tf_presets, 0, NULL, 0);
    sweep("camera_create (all three)", call_cameras, 1, NULL, 0);
    sweep("phantom (all, 16^3)", call_phantoms, 0, NULL, 0);
}

static void test_cpu_render(void)
{
    sweep("render scalar trc", call_render, 1, scalar_trc, 1);
    sweep("render scalar src", call_render, 1, scalar_src, 1);
    sweep("render scalar src +G mean", call_render, 1, scalar_src_gradient, 1);
    sweep("render scalar fixed region", call_render, 1, scalar_fixed_region, 1);
    sweep("render no empty-space skipping", call_render, 1, no_skipping, 1);
    sweep("render 3 threads, tile 8", call_render, 1, three_threads, 1);
    sweep("render best ISA", call_render, 1, best_isa, 1);
    sweep("render twice, new step between", call_render_twice, 1, scalar_src, 1);
    sweep("volume_create_oriented and render", call_render_oriented, 1, scalar_src, 1);
}

static void test_composite(void)
{
    sweep("composite src", call_composite, 1, NULL, 1);
    sweep("composite src +G", call_composite, 1, composite_src_gradient, 1);
    sweep("composite fixed", call_composite, 1, composite_fixed, 1);
}

static void test_opencl(void)
{
    sweep("opencl_device_count, _name", call_opencl_devices, 0, NULL, 0);
    sweep("render opencl trc", call_render, 1, opencl, 1);
    sweep("render opencl src", call_render, 1, opencl_src, 1);
}

static int opencl_available(void)
{
    segcast_context *ctx = NULL;
    size_t count = 0;
    if (segcast_context_create(&ctx) != SEGCAST_OK) return 0;
    segcast_status st = segcast_opencl_device_count(ctx, &count);
    segcast_context_destroy(ctx);
    return st == SEGCAST_OK && count > 0;
}

static void test_injection_hook(void)
{
    /* The hook itself: the n-th allocation fails once, then all succeed. */
    long live = sc_alloc_live();
    sc_alloc_fail_after(2);
    void *a = sc_malloc(8), *b = sc_calloc(2, 8), *c = sc_malloc_array(3, 8), *d = sc_malloc(8);
    long left = sc_alloc_fail_after(-1);
    CHECK(a && b && !c && d, "third allocation should fail: %p %p %p %p", a, b, c, d);
    CHECK(left == -1, "fired, so the countdown is off: %ld", left);
    CHECK(sc_alloc_live() == live + 3, "live %ld, want %ld", sc_alloc_live(), live + 3);
    sc_free(a);
    sc_free(b);
    sc_free(c);
    sc_free(d);
    CHECK(sc_alloc_live() == live, "live %ld after freeing, want %ld", sc_alloc_live(), live);
    sc_alloc_fail_after(5);
    CHECK(sc_alloc_fail_after(-1) == 5, "an unreached failure is reported as such");
}

int main(void)
{
    for (int k = 0; k < NZ; k++)
        for (int j = 0; j < NY; j++)
            for (int i = 0; i < NX; i++)
                voxels[i + NX * (j + NY * k)] =
                    (uint8_t)((i * 19 + j * 11 + k * 23) % 200 + (i > 3 && i < 9 ? 55 : 0));
    RUN(test_injection_hook);
    RUN(test_handles);
    RUN(test_cpu_render);
    RUN(test_composite);
    if (opencl_available())
        RUN(test_opencl);
    else
        SKIP(test_opencl, "no OpenCL device");
    return TEST_SUMMARY();
}

#endif /* SEGCAST_FAULT_INJECTION */
