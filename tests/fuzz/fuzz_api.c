/* fuzz_api.c -- libFuzzer target for the public API: random volumes,
 * transfer functions, cameras, settings and image sizes, tiny and huge.
 *
 * What counts as a finding (abort, so libFuzzer keeps the input):
 *  - a crash, a sanitizer report, a hang (libFuzzer's -timeout);
 *  - a failed call that leaves an output handle set, or answers with a
 *    value that is not a segcast_status;
 *  - a successful render with a channel that is not finite or not in
 *    [0, 1];
 *  - the scalar renderer giving other bits for another thread count or
 *    tile size (determinism);
 *  - a SIMD ISA answering with another status than the scalar reference, or
 *    a channel farther from it than segcast.h's bound for float32 lanes
 *    (1e-5, plus 2^-23 per sample, plus what 6.2e-5 voxel of position
 *    error can change through the data and the transfer function);
 *  - segcast_composite giving other bits on a second call.
 *
 * The input is read as a stream of choices (take_* below); an exhausted
 * input reads as zeros, so every input is valid and short ones are the
 * default case.  Built with the library (build/fuzz/libsegcast, clang,
 * -fsanitize=fuzzer-no-link,address,undefined) by tests/sanitize.mk;
 * `make fuzz` and `make check-fuzz` run it with the other targets. */
#include "segcast.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#ifndef SIMD_TOLERANCE
#define SIMD_TOLERANCE 1e-5 /* -DSIMD_TOLERANCE=0 asks for the same bits */
#endif
#define MAX_SIDE 24          /* largest image that is really rendered */
#define MAX_VOXEL_SIDE 12

typedef struct input {
    const uint8_t *p;
    size_t left;
} input;

static unsigned take_byte(input *in)
{
    if (!in->left) return 0;
    in->left--;
    return *in->p++;
}

/* A value in 0..n-1. */
static unsigned take_below(input *in, unsigned n)
{
    unsigned v = take_byte(in);
    if (n > 256) v = v << 8 | take_byte(in);
    return n ? v % n : 0;
}

/* A double in [lo, hi] in 256 steps. */
static double take_range(input *in, double lo, double hi)
{
    return lo + (hi - lo) * (double)take_byte(in) / 255.0;
}

static void finding(const char *what, const char *detail)
{
    fprintf(stderr, "fuzz_api: %s: %s\n", what, detail);
    abort();
}

static int is_status(segcast_status st)
{
    return (unsigned)st <= (unsigned)SEGCAST_ERROR_NOT_FOUND;
}

static void check_status(segcast_status st, const char *what)
{
    if (!is_status(st)) finding(what, "not a segcast_status");
}

/* --- Building the objects -------------------------------------------------- */

/* A place in the world for the volume (orientation.c): 0 when the input is
 * exhausted (the identity of 0.1), else a permutation with flips, an
 * oblique rotation (mirrored or not), one disturbed by up to 2e-4 per entry
 * (on either side of the tolerance), or nine arbitrary entries (mostly
 * refused).  Returns 0 for the identity. */
static int take_place(input *in, double origin[3], double d[9])
{
    static const int perms[6][3] = {{0, 1, 2}, {1, 0, 2}, {2, 1, 0},
                                    {0, 2, 1}, {1, 2, 0}, {2, 0, 1}};
    unsigned kind = take_below(in, 5);
    if (kind == 0) return 0;
    for (int a = 0; a < 3; a++) origin[a] = take_range(in, -200.0, 200.0);
    memset(d, 0, 9 * sizeof *d);
    if (kind == 1) {
        const int *p = perms[take_below(in, 6)];
        unsigned flips = take_below(in, 8);
        for (int c = 0; c < 3; c++) d[3 * p[c] + c] = flips >> c & 1 ? -1.0 : 1.0;
        return 1;
    }
    if (kind == 4) {
        for (int e = 0; e < 9; e++) d[e] = take_range(in, -1.2, 1.2);
        return 1;
    }
    /* Rodrigues: the rotation by t about the unit axis (x, y, z). */
    double x = take_range(in, -1, 1), y = take_range(in, -1, 1), z = take_range(in, -1, 1);
    double n = sqrt(x * x + y * y + z * z), t = take_range(in, 0.0, 6.2831853);
    if (n == 0.0) z = n = 1.0;
    x /= n, y /= n, z /= n;
    double c = cos(t), s = sin(t), k = 1.0 - c;
    double r[9] = {c + x * x * k,     x * y * k - z * s, x * z * k + y * s,
                   y * x * k + z * s, c + y * y * k,     y * z * k - x * s,
                   z * x * k - y * s, z * y * k + x * s, c + z * z * k};
    int mirror = take_byte(in) & 1;
    for (int e = 0; e < 9; e++) {
        d[e] = mirror && e < 3 ? -r[e] : r[e];
        if (kind == 3) d[e] += 2e-4 * ((double)take_byte(in) - 127.5) / 127.5;
    }
    return 1;
}

static segcast_volume *make_volume(input *in, segcast_context *ctx, void **voxels)
{
    static const segcast_dtype types[] = {SEGCAST_UINT8, SEGCAST_UINT16, SEGCAST_INT16,
                                          SEGCAST_FLOAT32};
    static const double spacings[] = {1.0, 0.5, 1.7, 3.0, 0.25, 0.8, 2.2, 1.0};
    size_t dims[3];
    double spacing[3];
    for (int a = 0; a < 3; a++) dims[a] = 1 + take_below(in, MAX_VOXEL_SIDE);
    for (int a = 0; a < 3; a++) spacing[a] = spacings[take_below(in, 8)];
    segcast_dtype type = types[take_below(in, 4)];
    size_t count = dims[0] * dims[1] * dims[2], bytes = count * segcast_dtype_size(type);
    uint8_t *v = malloc(bytes);
    if (!v) return NULL;
    /* Voxels from the input, then a smooth continuation so that short
     * inputs still have structure. */
    for (size_t i = 0; i < count; i++) {
        unsigned b = in->left ? take_byte(in) : (unsigned)((i * 37) % 256);
        switch (type) {
        case SEGCAST_UINT8: v[i] = (uint8_t)b; break;
        case SEGCAST_UINT16: ((uint16_t *)(void *)v)[i] = (uint16_t)(b * 257u); break;
        case SEGCAST_INT16: ((int16_t *)(void *)v)[i] = (int16_t)((int)b * 200 - 25600); break;
        case SEGCAST_FLOAT32: {
            float f = (float)b;
            if (b == 255) f = NAN;               /* NaN voxels are transparent */
            if (b == 254) f = 1e30f;
            ((float *)(void *)v)[i] = f;
            break;
        }
        }
    }
    segcast_volume *volume = (segcast_volume *)&volume;
    segcast_volume_mode mode = take_byte(in) & 1 ? SEGCAST_VOLUME_BORROW : SEGCAST_VOLUME_COPY;
    double origin[3], direction[9];
    int placed = take_place(in, origin, direction);
    segcast_status st = segcast_volume_create_oriented(ctx, v, type, dims, spacing,
                                                       placed ? origin : NULL,
                                                       placed ? direction : NULL, mode, &volume);
    check_status(st, "volume_create");
    if (st != SEGCAST_OK) {
        if (volume) finding("volume_create", "failed but set *out");
        free(v);
        return NULL;
    }
    if (mode == SEGCAST_VOLUME_COPY) {
        free(v);
        v = NULL;
    }
    *voxels = v;
    return volume;
}

static segcast_tf *make_tf(input *in, segcast_context *ctx, const segcast_volume *volume)
{
    segcast_tf *tf = (segcast_tf *)&tf;
    segcast_status st;
    double vmin = 0, vmax = 0;
    segcast_volume_info(volume, NULL, NULL, NULL, &vmin, &vmax);
    unsigned kind = take_below(in, 4);
    if (kind == 0) {
        const char *name = segcast_tf_preset_name(take_below(in, 4));
        st = segcast_tf_create_preset(ctx, name ? name : "no-such-preset", &tf);
    } else if (kind == 1) {
        /* Control points over the volume's range. */
        double op[2 * 4], co[4 * 3];
        size_t nop = 1 + take_below(in, 4), nco = 1 + take_below(in, 3);
        double span = vmax > vmin ? vmax - vmin : 1.0;
        for (size_t i = 0; i < nop; i++) {
            op[2 * i] = vmin + span * ((double)i + take_range(in, 0, 0.9)) / (double)nop;
            op[2 * i + 1] = take_range(in, 0, 1);
        }
        for (size_t i = 0; i < nco; i++) {
            co[4 * i] = vmin + span * ((double)i + take_range(in, 0, 0.9)) / (double)nco;
            for (int c = 1; c < 4; c++) co[4 * i + c] = take_range(in, 0, 1);
        }
        st = segcast_tf_create_points(ctx, op, nop, co, nco, vmin - take_range(in, 0, 10),
                                      vmax + take_range(in, 0.01, 10), 2 + take_below(in, 300),
                                      take_range(in, 0.1, 4), &tf);
    } else {
        /* A table from the input; sometimes out of range, to test the
         * validation. */
        float rgba[4 * 16];
        size_t k = 2 + take_below(in, 15);
        for (size_t i = 0; i < 4 * k; i++) rgba[i] = (float)take_range(in, 0, 1);
        if (take_byte(in) == 255) rgba[take_below(in, (unsigned)(4 * k))] = 2.0f;
        double lo = vmin + take_range(in, -20, 20), hi = vmax + take_range(in, -20, 20);
        st = segcast_tf_create_table(ctx, rgba, k, lo, hi, take_range(in, 0.05, 3), &tf);
    }
    check_status(st, "tf_create");
    if (st != SEGCAST_OK) {
        if (tf) finding("tf_create", "failed but set *out");
        return NULL;
    }
    return tf;
}

static segcast_camera *make_camera(input *in, segcast_context *ctx, const segcast_volume *volume)
{
    static const char *const axes[] = {"+x", "-x", "+y", "-y", "+z", "-z", "up", ""};
    segcast_camera *camera = (segcast_camera *)&camera;
    segcast_status st;
    size_t dims[3] = {1, 1, 1};
    double spacing[3] = {1, 1, 1};
    segcast_volume_info(volume, dims, spacing, NULL, NULL, NULL);
    double centre[3], eye[3], up[3];
    for (int a = 0; a < 3; a++) {
        double extent = (double)(dims[a] - 1) * spacing[a];
        centre[a] = extent * take_range(in, 0, 1);
        eye[a] = extent * take_range(in, -3, 4);
        up[a] = take_range(in, -1, 1);
    }
    /* Chosen in the volume's frame, then put in the world, so that cameras
     * see oblique volumes as often as the others. */
    double origin[3] = {0, 0, 0}, d[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    segcast_volume_orientation(volume, origin, d);
    double local[3][3];
    memcpy(local[0], centre, sizeof centre);
    memcpy(local[1], eye, sizeof eye);
    memcpy(local[2], up, sizeof up);
    for (int r = 0; r < 3; r++) {
        centre[r] = origin[r];
        eye[r] = origin[r];
        up[r] = 0.0;
        for (int c = 0; c < 3; c++) {
            centre[r] += d[3 * r + c] * local[0][c];
            eye[r] += d[3 * r + c] * local[1][c];
            up[r] += d[3 * r + c] * local[2][c];
        }
    }
    unsigned kind = take_below(in, 3);
    if (kind == 0)
        st = segcast_camera_create_looking(ctx, volume, axes[take_below(in, 8)],
                                           axes[take_below(in, 8)], take_range(in, 0, 50),
                                           &camera);
    else if (kind == 1)
        st = segcast_camera_create_orthographic(ctx, eye, centre, up, take_range(in, 0, 60),
                                                &camera);
    else
        st = segcast_camera_create_perspective(ctx, eye, centre, up, take_range(in, 0, 180),
                                               &camera);
    check_status(st, "camera_create");
    if (st != SEGCAST_OK) {
        if (camera) finding("camera_create", "failed but set *out");
        return NULL;
    }
    return camera;
}

static void make_settings(input *in, segcast_settings *s, const segcast_volume *volume)
{
    static const double steps[] = {0.5, 1.0, 0.25, 0.37, 2.0, 0.1, SEGCAST_MIN_STEP, 0.0};
    segcast_settings_default(s);
    if (take_byte(in) == 255) s->method = (segcast_method)take_byte(in); /* often invalid */
    else s->method = (segcast_method)take_below(in, 3);
    s->step = steps[take_below(in, 8)];
    s->similarity = take_range(in, 0, 12);
    s->max_length = take_byte(in) == 255 ? UINT32_MAX : 1 + take_below(in, 8);
    s->gradient_similarity = take_byte(in) & 1 ? take_range(in, 0, 6) : -1.0;
    s->fixed_length = take_byte(in) == 255 ? UINT32_MAX : 1 + take_below(in, 8);
    s->representative = (segcast_representative)take_below(in, 3);
    s->early_stop = take_byte(in) & 1 ? take_range(in, 0.3, 1) : 1.0;
    for (int c = 0; c < 4; c++) s->background[c] = take_byte(in) & 1 ? (float)take_range(in, 0, 1) : 0.0f;
    s->threads = 1 + take_below(in, 3);
    s->tile_size = take_below(in, 40);
    s->empty_space_skipping = take_byte(in) & 1;
    if (take_byte(in) & 1) {
        /* A region, valid or not. */
        size_t dims[3] = {1, 1, 1};
        segcast_volume_info(volume, dims, NULL, NULL, NULL, NULL);
        s->use_region = 1;
        for (int a = 0; a < 3; a++) {
            s->region_lo[a] = take_below(in, (unsigned)dims[a] + 1);
            s->region_hi[a] = take_below(in, (unsigned)dims[a] + 1);
        }
    }
}

/* --- Rendering and comparing ---------------------------------------------- */

static void check_pixels(const float *rgba, size_t floats, const char *what)
{
    for (size_t i = 0; i < floats; i++)
        if (!(rgba[i] >= -1e-6f && rgba[i] <= 1.0f + 1e-6f)) {
            char detail[96];
            snprintf(detail, sizeof detail, "channel %zu is %g", i, (double)rgba[i]);
            finding(what, detail);
        }
}

static void fuzz_render(input *in)
{
    segcast_context *ctx = NULL;
    if (segcast_context_create(&ctx) != SEGCAST_OK) return;
    void *voxels = NULL;
    segcast_volume *volume = make_volume(in, ctx, &voxels);
    segcast_tf *tf = volume ? make_tf(in, ctx, volume) : NULL;
    segcast_camera *camera = tf ? make_camera(in, ctx, volume) : NULL;
    if (!camera) goto done;
    segcast_settings s;
    make_settings(in, &s, volume);

    uint32_t w = 1 + take_below(in, MAX_SIDE), h = 1 + take_below(in, MAX_SIDE);
    unsigned odd = take_byte(in);
    /* Keep an execution short: fewer rays when each has many samples (the
     * minimum step, fine spacing), which is slow, not wrong. */
    size_t dims[3] = {1, 1, 1};
    double spacing[3] = {1, 1, 1};
    segcast_volume_info(volume, dims, spacing, NULL, NULL, NULL);
    double diagonal = 0, finest = spacing[0];
    for (int a = 0; a < 3; a++) {
        double e = (double)(dims[a] - 1) * spacing[a];
        diagonal += e * e;
        if (spacing[a] < finest) finest = spacing[a];
    }
    double per_ray = sqrt(diagonal) / (s.step > 0 ? s.step * finest : 1.0) + 1.0;
    while ((double)w * h * per_ray > 3e5 && w * h > 1) {
        w = (w + 1) / 2;
        h = (h + 1) / 2;
    }
    /* Huge or empty sizes, with a buffer of the real size: the status path,
     * which must not write past the buffer. */
    uint32_t cw = w, ch = h;
    if (odd == 255) cw = SEGCAST_MAX_IMAGE_DIM + take_below(in, 3);
    if (odd == 254) ch = 0;
    if (odd == 253) {
        cw = SEGCAST_MAX_IMAGE_DIM;
        ch = SEGCAST_MAX_IMAGE_DIM;
    }
    size_t floats = (size_t)4 * w * h;
    size_t claimed = odd == 252 ? floats - 1 : floats;
    float *ref = malloc(floats * sizeof *ref), *other = malloc(floats * sizeof *other);
    if (!ref || !other) goto done_images;

    s.isa = SEGCAST_ISA_SCALAR;
    segcast_status st = segcast_render(ctx, volume, tf, camera, &s, cw, ch, ref, claimed, NULL);
    check_status(st, "render scalar");
    if (st == SEGCAST_OK) {
        check_pixels(ref, floats, "render scalar");
        /* Determinism: other threads and tiles, same bits. */
        segcast_settings t = s;
        t.threads = s.threads % 3 + 1;
        t.tile_size = (s.tile_size + 7) % 40;
        segcast_status st2 = segcast_render(ctx, volume, tf, camera, &t, cw, ch, other,
                                            claimed, NULL);
        if (st2 != SEGCAST_OK) finding("render scalar", "fails with other threads/tiles");
        if (memcmp(ref, other, floats * sizeof *ref) != 0)
            finding("render scalar", "other bits with other threads or tiles");
    }
    /* Every SIMD ISA against the scalar reference, within segcast.h's
     * bound for float32 lanes: SIMD_TOLERANCE plus 2^-23 per sample a ray
     * can composite (float accumulation; the box diagonal over dt). */
    double tolerance = SIMD_TOLERANCE;
    if (SIMD_TOLERANCE > 0) {
        size_t d[3] = {1, 1, 1};
        double sp[3] = {1, 1, 1}, diag = 0.0;
        segcast_volume_info(volume, d, sp, NULL, NULL, NULL);
        double min_sp = fmin(sp[0], fmin(sp[1], sp[2]));
        for (int a = 0; a < 3; a++) diag += pow((double)(d[a] - 1) * sp[a], 2.0);
        if (s.step > 0.0 && min_sp > 0.0) {
            double samples = sqrt(diag) / (s.step * min_sp) + 2.0;
            tolerance += 0x1p-23 * samples;
            /* Positions: each SIMD sample lies within 6.2e-5 voxel of the
             * scalar one (segcast.h), so its value within sqrt(3) * 6.2e-5
             * times the largest voxel difference, and its classification
             * within that times the steepest slope of the table (opacity
             * corrected for the longest segment, premultiplied colour).
             * Each sample moves a channel by at most its dc + dalpha. */
            const float *rgba;
            size_t entries;
            double lo, hi, unit, vmin = 0.0, vmax = 0.0;
            segcast_tf_info(tf, &rgba, &entries, &lo, &hi, &unit);
            segcast_volume_info(volume, NULL, NULL, NULL, &vmin, &vmax);
            double run = s.method == SEGCAST_SRC_FIXED ? s.fixed_length
                       : s.method == SEGCAST_SRC ? s.max_length : 1.0;
            double q = run * s.step * min_sp / unit, slope = 0.0;
            for (size_t k = 0; k + 1 < entries; k++) {
                double a0 = 1.0 - pow(1.0 - rgba[4 * k + 3], q);
                double a1 = 1.0 - pow(1.0 - rgba[4 * k + 7], q);
                double d = fabs(a1 - a0);
                for (int c = 0; c < 3; c++)
                    d = fmax(d, fabs(rgba[4 * k + 4 + c] * a1 - rgba[4 * k + c] * a0));
                slope = fmax(slope, d);
            }
            slope *= (double)(entries - 1) / (hi - lo);
            tolerance += 2.0 * samples * slope * sqrt(3.0) * 6.2e-5 * (vmax - vmin);
        }
    }
    for (segcast_isa isa = SEGCAST_ISA_SSE2; isa <= SEGCAST_ISA_AVX512; isa++) {
        if (!segcast_isa_supported(isa)) continue;
        s.isa = isa;
        segcast_status sst = segcast_render(ctx, volume, tf, camera, &s, cw, ch, other, claimed,
                                            NULL);
        check_status(sst, "render simd");
        if (sst == SEGCAST_ERROR_UNSUPPORTED && st == SEGCAST_OK) continue; /* not built */
        if (sst != st) {
            char detail[160];
            snprintf(detail, sizeof detail, "%s answers %s, scalar %s", segcast_isa_name(isa),
                     segcast_status_name(sst), segcast_status_name(st));
            finding("render simd", detail);
        }
        if (st != SEGCAST_OK) continue;
        for (size_t i = 0; i < floats; i++)
            if (!(fabs((double)other[i] - (double)ref[i]) <= tolerance)) {
                char detail[192];
                snprintf(detail, sizeof detail, "%s: pixel (%zu, %zu) channel %zu: %.9g, "
                         "scalar %.9g", segcast_isa_name(isa), i / 4 % w, i / 4 / w, i % 4,
                         (double)other[i], (double)ref[i]);
                finding("render simd", detail);
            }
    }
done_images:
    free(ref);
    free(other);
done:
    segcast_camera_destroy(camera);
    segcast_tf_release(tf);
    segcast_volume_release(volume);
    free(voxels);
    segcast_context_destroy(ctx);
}

static void fuzz_composite(input *in)
{
    segcast_context *ctx = NULL;
    if (segcast_context_create(&ctx) != SEGCAST_OK) return;
    float rgba[4 * 16];
    size_t k = 2 + take_below(in, 15);
    for (size_t i = 0; i < 4 * k; i++) rgba[i] = (float)take_range(in, 0, 1);
    segcast_tf *tf = NULL;
    segcast_status st = segcast_tf_create_table(ctx, rgba, k, take_range(in, -10, 50),
                                                take_range(in, 60, 300), take_range(in, 0.1, 3),
                                                &tf);
    if (st == SEGCAST_OK) {
        /* A dummy volume only feeds make_settings' region (ignored here). */
        segcast_settings s;
        make_settings(in, &s, NULL);
        size_t rays = 1 + take_below(in, 8), per_ray = take_below(in, 64);
        size_t n = rays * per_ray ? rays * per_ray : 1;
        float *samples = malloc(n * sizeof *samples), *grads = malloc(n * sizeof *grads);
        float *out1 = malloc(4 * rays * sizeof *out1), *out2 = malloc(4 * rays * sizeof *out2);
        if (samples && grads && out1 && out2) {
            for (size_t i = 0; i < n; i++) {
                unsigned b = take_byte(in);
                samples[i] = b == 255 ? NAN : b == 254 ? -INFINITY : (float)b * 1.2f - 20.0f;
                grads[i] = (float)take_byte(in) / 16.0f;
            }
            const float *g = take_byte(in) & 1 ? grads : NULL;
            st = segcast_composite(ctx, tf, &s, samples, g, rays, per_ray, out1, 4 * rays, NULL);
            check_status(st, "composite");
            if (st == SEGCAST_OK) {
                check_pixels(out1, 4 * rays, "composite");
                if (segcast_composite(ctx, tf, &s, samples, g, rays, per_ray, out2, 4 * rays,
                                      NULL) != SEGCAST_OK ||
                    memcmp(out1, out2, 4 * rays * sizeof *out1) != 0)
                    finding("composite", "a second call gives other bits");
            }
        }
        free(samples);
        free(grads);
        free(out1);
        free(out2);
    }
    segcast_tf_release(tf);
    segcast_context_destroy(ctx);
}

/* NULL and nonsense arguments: statuses, never crashes. */
static void fuzz_misuse(input *in)
{
    segcast_context *ctx = NULL;
    if (segcast_context_create(&ctx) != SEGCAST_OK) return;
    unsigned mask = take_byte(in) | take_byte(in) << 8;
    segcast_context *c = mask & 1 ? NULL : ctx;
    /* 8 voxels of any type: 32 bytes, so a valid type never reads past it. */
    static const uint8_t voxels[32] = {0, 50, 100, 150, 200, 250, 30, 90, 7, 66};
    const size_t dims[3] = {2, 2, 2};
    const double spacing[3] = {1, 1, 1};
    segcast_volume *volume = NULL;
    segcast_tf *tf = NULL;
    segcast_camera *camera = NULL;
    check_status(segcast_volume_create(c, mask & 2 ? NULL : voxels,
                                       (segcast_dtype)take_below(in, 7), mask & 4 ? NULL : dims,
                                       mask & 8 ? NULL : spacing,
                                       (segcast_volume_mode)take_below(in, 3), &volume),
                 "volume_create");
    check_status(segcast_tf_create_preset(c, mask & 16 ? NULL : "mri-soft", &tf),
                 "tf_create_preset");
    const double eye[3] = {0.5, -4, 0.5}, centre[3] = {0.5, 0.5, 0.5}, up[3] = {0, 0, 1};
    check_status(segcast_camera_create_orthographic(c, mask & 32 ? NULL : eye, centre,
                                                    mask & 64 ? NULL : up, 2, &camera),
                 "camera_create");
    segcast_settings s;
    make_settings(in, &s, volume);
    float rgba[4 * 4];
    segcast_stats stats = SEGCAST_STATS_INIT;
    check_status(segcast_render(c, mask & 128 ? NULL : volume, tf, camera,
                                mask & 256 ? NULL : &s, 2, 2, mask & 512 ? NULL : rgba,
                                16, mask & 1024 ? NULL : &stats), "render");
    check_status(segcast_composite(c, tf, mask & 256 ? NULL : &s, mask & 2048 ? NULL : rgba,
                                   NULL, 1, 4, rgba, 4, NULL), "composite");
    check_status(segcast_volume_info(mask & 128 ? NULL : volume, NULL, NULL, NULL, NULL, NULL),
                 "volume_info");
    check_status(segcast_tf_info(tf, NULL, NULL, NULL, NULL, NULL), "tf_info");
    check_status(segcast_camera_info(camera, NULL, NULL, NULL, NULL, NULL), "camera_info");
    check_status(segcast_image_compare(rgba, mask & 4096 ? NULL : rgba, 2, 2, NULL, NULL, NULL),
                 "image_compare");
    uint8_t phantom[8];
    check_status(segcast_phantom(c, mask & 8192 ? NULL : "noise", take_below(in, 4), phantom,
                                 sizeof phantom), "phantom");
    (void)segcast_last_error(c);
    (void)segcast_status_name((segcast_status)take_byte(in));
    (void)segcast_isa_name((segcast_isa)take_byte(in));
    (void)segcast_isa_supported((segcast_isa)take_byte(in));
    (void)segcast_segment_weight(take_range(in, -1, 2), take_range(in, -5, 1e6));
    (void)segcast_segment_weightf((float)take_range(in, -1, 2), (float)take_range(in, -5, 1e6));
    segcast_camera_destroy(camera);
    segcast_tf_release(tf);
    segcast_volume_release(volume);
    segcast_context_destroy(ctx);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    input in = {data, size};
    switch (take_below(&in, 8)) {
    case 6: fuzz_composite(&in); break;
    case 7: fuzz_misuse(&in); break;
    default: fuzz_render(&in); break;
    }
    return 0;
}
