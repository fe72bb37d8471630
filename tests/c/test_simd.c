/* test_simd.c -- every SIMD ISA this machine runs against the scalar
 * renderer: per method (TRC; adaptive SRC with each representative, with
 * G, with M = 1 and with M > 16; fixed SRC, also with n > 16) and per
 * voxel type (uint8, uint16, int16, float32 with NaNs), with and without
 * empty-space skipping, early termination, a background, a region and a
 * perspective camera.  The SIMD kernels work in float32 lanes with
 * positions relative to a per-ray anchor (lib/simd/render_kernel.h), the
 * scalar renderer in double: images must agree within 1e-5 per channel
 * (segcast.h, "Numerics"), the work counters exactly where they do not
 * depend on rounding (rays; samples + skipped samples of TRC and fixed SRC
 * without termination) and within 0.1 % elsewhere.  The position bound of
 * the anchors is checked on the longest ray of a 1024-voxel axis seen from
 * 10^5 voxels away.  Also: the sampling-only tile functions, $SEGCAST_ISA
 * and settings.isa, and unsupported ISAs.  ISAs the machine lacks are
 * skipped with the reason. */
#define SEGCAST_EXPERIMENTAL
#include "check.h"
#include "internal.h"

#include <stdlib.h>
#include <string.h>

#define N 40            /* voxels per side: rays of ~80-120 samples */
#define W 45            /* image: not a multiple of any lane count */
#define H 37

static segcast_context *ctx;

static const segcast_isa simd_isas[] = {SEGCAST_ISA_SSE2, SEGCAST_ISA_AVX2,
                                        SEGCAST_ISA_AVX512};

/* --- Scenes ---------------------------------------------------------------- */

/* A deterministic field in [0, 1]: a soft ball of tissue with ripples and
 * grain in a zero background, so that there is empty space to skip, flat
 * runs for SRC to merge and edges for it to split. */
static double field(int i, int j, int k)
{
    double x = (i - 19.5) / 20.0, y = (j - 18.0) / 20.0, z = (k - 21.0) / 20.0;
    double r2 = x * x + y * y + z * z;
    if (r2 > 0.7) return 0.0;
    unsigned h = (unsigned)i * 73856093u ^ (unsigned)j * 19349663u ^ (unsigned)k * 83492791u;
    double grain = (double)(h % 1000) / 1000.0;
    double v = 0.55 + 0.3 * sin(6.0 * x) * cos(5.0 * y + 2.0 * z) + 0.1 * grain;
    return v < 0.0 ? 0.0 : v > 1.0 ? 1.0 : v;
}

typedef struct scene {
    const char *name;
    segcast_volume *volume;
    segcast_tf *tf;
} scene;

/* A TF over [lo, hi] that is transparent below 30 % of the range, so the
 * background and the ball's rim are skippable. */
static segcast_tf *ramp_tf(double lo, double hi)
{
    double r = hi - lo;
    const double opacity[] = {lo, 0.0, lo + 0.3 * r, 0.0, lo + 0.6 * r, 0.2, hi, 0.6};
    const double color[] = {lo, 0.9, 0.3, 0.2, hi, 0.2, 0.5, 1.0};
    segcast_tf *tf = NULL;
    segcast_status st = segcast_tf_create_points(ctx, opacity, 4, color, 2, lo, hi, 256,
                                                 1.0, &tf);
    CHECK(st == SEGCAST_OK, "tf: %s", segcast_last_error(ctx));
    return tf;
}

static int make_scene(segcast_dtype type, scene *out)
{
    static uint8_t u8[N * N * N];
    static uint16_t u16[N * N * N];
    static int16_t i16[N * N * N];
    static float f32[N * N * N];
    const size_t dims[3] = {N, N - 3, N + 2}; /* not a cube: strides matter */
    const double spacing[3] = {1.0, 1.25, 0.9};
    const void *data = NULL;
    size_t count = dims[0] * dims[1] * dims[2];
    for (size_t n = 0; n < count; n++) {
        int i = (int)(n % dims[0]), j = (int)(n / dims[0] % dims[1]),
            k = (int)(n / dims[0] / dims[1]);
        double f = field(i, j, k);
        u8[n] = (uint8_t)(f * 255.0 + 0.5);
        u16[n] = (uint16_t)(f * 4000.0 + 0.5);
        i16[n] = (int16_t)(f * 2000.0 - 1000.0);
        /* NaN voxels inside the ball: NaN samples are transparent. */
        f32[n] = n % 97 == 5 && f > 0.0 ? NAN : (float)(f * 2.0 - 1.0);
    }
    switch (type) {
    case SEGCAST_UINT8:
        out->name = "uint8";
        data = u8;
        out->tf = NULL;
        segcast_tf_create_preset(ctx, "mri-soft", &out->tf);
        break;
    case SEGCAST_UINT16:
        out->name = "uint16";
        data = u16;
        out->tf = ramp_tf(0.0, 4000.0);
        break;
    case SEGCAST_INT16:
        out->name = "int16";
        data = i16;
        out->tf = ramp_tf(-1000.0, 1000.0);
        break;
    case SEGCAST_FLOAT32:
        out->name = "float32";
        data = f32;
        out->tf = ramp_tf(-1.0, 1.0);
        break;
    }
    out->volume = NULL;
    segcast_status st = segcast_volume_create(ctx, data, type, dims, spacing,
                                              SEGCAST_VOLUME_COPY, &out->volume);
    CHECK(st == SEGCAST_OK && out->tf, "scene %s: %s", out->name, segcast_last_error(ctx));
    return st == SEGCAST_OK && out->tf;
}

static void free_scene(scene *s)
{
    segcast_volume_release(s->volume);
    segcast_tf_release(s->tf);
}

/* An oblique orthographic camera and a perspective one inside the box's
 * reach, so that rays enter through different faces. */
static segcast_camera *camera(int perspective)
{
    const double eye_o[3] = {95.0, -60.0, 70.0}, eye_p[3] = {60.0, 22.0, -35.0};
    const double center[3] = {20.0, 23.0, 19.0}, up[3] = {0.1, 0.2, 1.0};
    segcast_camera *c = NULL;
    if (perspective)
        segcast_camera_create_perspective(ctx, eye_p, center, up, 50.0, &c);
    else
        segcast_camera_create_orthographic(ctx, eye_o, center, up, 70.0, &c);
    CHECK(c != NULL, "camera: %s", segcast_last_error(ctx));
    return c;
}

/* --- Comparison ------------------------------------------------------------ */

typedef struct config {
    const char *name;
    segcast_method method;
    segcast_representative rep;
    uint32_t max_length, fixed_length;
    double gradient_similarity, early_stop, step;
    int skip, region, perspective, background;
    uint32_t clip; /* the first `clip` of clip_planes */
} config;

/* World planes (px, py, pz, nx, ny, nz): one through the ball's centre,
 * oblique to the axes and the views; one cutting its -x side; one with an
 * axis normal (parallel to some rays' faces). */
static const double clip_planes[3][6] = {
    {19.5, 22.5, 18.9, 0.3, -0.5, 0.8},
    {12.0, 0.0, 0.0, 1.0, 0.2, 0.0},
    {0.0, 0.0, 27.0, 0.0, 0.0, -1.0},
};

static const config configs[] = {
    {"trc", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 1, 0, 0, 0, 0},
    {"trc no-skip", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 0, 0, 0, 0, 0},
    {"trc early-stop", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 0.6, 0.5, 1, 0, 0, 1, 0},
    {"trc perspective", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.37, 1, 0, 1, 0, 0},
    {"trc region", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 1, 1, 0, 0, 0},
    {"src last", SEGCAST_SRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 1, 0, 0, 0, 0},
    {"src last no-skip", SEGCAST_SRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 0, 0, 0, 0, 0},
    {"src first", SEGCAST_SRC, SEGCAST_REP_FIRST, 4, 3, -1, 1.0, 0.5, 1, 0, 0, 0, 0},
    {"src mean", SEGCAST_SRC, SEGCAST_REP_MEAN, 5, 3, -1, 1.0, 0.5, 1, 0, 0, 1, 0},
    {"src gradient", SEGCAST_SRC, SEGCAST_REP_LAST, 3, 3, 2.0, 1.0, 0.5, 1, 0, 0, 0, 0},
    {"src gradient mean", SEGCAST_SRC, SEGCAST_REP_MEAN, 6, 3, 0.5, 0.8, 0.5, 0, 0, 1, 0, 0},
    {"src M=1", SEGCAST_SRC, SEGCAST_REP_MEAN, 1, 3, -1, 1.0, 0.5, 1, 0, 0, 0, 0},
    {"src M=40 early-stop", SEGCAST_SRC, SEGCAST_REP_LAST, 40, 3, -1, 0.7, 0.25, 1, 0, 0, 0, 0},
    {"src region", SEGCAST_SRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 1, 1, 1, 0, 0},
    {"fixed n=3", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 1, 0, 0, 0, 0},
    {"fixed n=3 no-skip", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 0, 0, 0, 0, 0},
    {"fixed n=5 early-stop", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 5, -1, 0.5, 0.5, 1, 0, 1, 1, 0},
    {"fixed n=20", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 20, -1, 1.0, 0.1, 1, 0, 0, 0, 0},
    {"fixed region", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 4, -1, 1.0, 0.5, 1, 1, 0, 0, 0},
    {"fixed region perspective no-skip", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 4, -1, 1.0, 0.5,
     0, 1, 1, 0, 0},
    /* Steps of a brick or more: empty points masked in the vector loop. */
    {"trc step 12", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 12.0, 1, 0, 0, 0, 0},
    {"trc step 12 early-stop perspective", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 0.6, 12.0,
     1, 0, 1, 1, 0},
    {"trc step 12 region", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 12.0, 1, 1, 0, 0, 0},
    {"fixed n=2 step 12", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 2, -1, 1.0, 12.0, 1, 0, 0, 0, 0},
    {"src step 12", SEGCAST_SRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 12.0, 1, 0, 0, 0, 0},
    /* Clipping planes: the lanes start on the scalar span's clipped ends. */
    {"trc clip", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 1, 0, 0, 0, 2},
    {"trc clip no-skip", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 0, 0, 0, 0, 3},
    {"trc clip early-stop perspective", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 0.6, 0.37, 1,
     0, 1, 1, 1},
    {"trc clip region", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 1, 1, 0, 0, 3},
    {"trc step 12 clip", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 12.0, 1, 0, 0, 0, 2},
    {"src clip", SEGCAST_SRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 1, 0, 0, 0, 2},
    {"src clip no-skip perspective", SEGCAST_SRC, SEGCAST_REP_MEAN, 4, 3, -1, 1.0, 0.5, 0, 0, 1,
     0, 3},
    {"fixed n=4 clip", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 4, -1, 1.0, 0.5, 1, 0, 0, 0, 2},
    {"fixed n=4 clip no-skip perspective", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 4, -1, 1.0,
     0.5, 0, 0, 1, 0, 3},
};

/* Shading (lanes_shade.h): the headlight with vtkVolumeProperty's
 * defaults (1); a directional light, a non-integer power and gradient
 * opacity (2); gradient opacity alone (3); ambient 1 (4: the unshaded
 * image).  Then TRC's projections (loop_blend.h), without skipping, so
 * that both renderers take every point. */
typedef struct lit_config {
    config c;
    int shade; /* light_for */
    segcast_blend blend;
} lit_config;

static const lit_config lit_configs[] = {
    {{"trc shade", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 1, 0, 0, 0, 0}, 1, SEGCAST_BLEND_COMPOSITE},
    {{"trc shade no-skip perspective", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.37, 0, 0,
      1, 0, 0}, 1, SEGCAST_BLEND_COMPOSITE},
    {{"trc shade early-stop region", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 0.6, 0.5, 1, 1, 0,
      1, 0}, 2, SEGCAST_BLEND_COMPOSITE},
    {{"trc gradient-opacity clip", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 1, 0, 0, 0,
      2}, 3, SEGCAST_BLEND_COMPOSITE},
    {{"trc shade step 12", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 12.0, 1, 0, 0, 0, 0}, 2, SEGCAST_BLEND_COMPOSITE},
    {{"trc ambient 1", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 1, 0, 1, 0, 0}, 4, SEGCAST_BLEND_COMPOSITE},
    {{"src shade", SEGCAST_SRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 1, 0, 0, 0, 0}, 1, SEGCAST_BLEND_COMPOSITE},
    {{"src shade first perspective", SEGCAST_SRC, SEGCAST_REP_FIRST, 4, 3, -1, 1.0, 0.5, 1, 0, 1,
      0, 0}, 2, SEGCAST_BLEND_COMPOSITE},
    {{"src shade mean no-skip", SEGCAST_SRC, SEGCAST_REP_MEAN, 5, 3, -1, 0.8, 0.5, 0, 0, 0, 1, 0},
     1, SEGCAST_BLEND_COMPOSITE},
    {{"src shade gradient M=40", SEGCAST_SRC, SEGCAST_REP_LAST, 40, 3, 2.0, 0.7, 0.25, 1, 0, 0, 0,
      0}, 2, SEGCAST_BLEND_COMPOSITE},
    {{"src shade M=1 clip", SEGCAST_SRC, SEGCAST_REP_LAST, 1, 3, -1, 1.0, 0.5, 1, 0, 0, 0, 3}, 1, SEGCAST_BLEND_COMPOSITE},
    {{"src gradient-opacity region", SEGCAST_SRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 1, 1, 0,
      0, 0}, 3, SEGCAST_BLEND_COMPOSITE},
    {{"fixed n=3 shade", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 1, 0, 0, 0, 0},
     1, SEGCAST_BLEND_COMPOSITE},
    {{"fixed n=5 shade early-stop perspective", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 5, -1,
      0.5, 0.5, 1, 0, 1, 1, 0}, 2, SEGCAST_BLEND_COMPOSITE},
    {{"fixed n=4 shade clip no-skip", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 4, -1, 1.0, 0.5, 0,
      0, 0, 0, 2}, 3, SEGCAST_BLEND_COMPOSITE},
    {{"trc mip", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 0, 0, 0, 0, 0}, 0,
     SEGCAST_BLEND_MIP},
    {{"trc mip perspective region clip", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.37, 0,
      1, 1, 1, 2}, 0, SEGCAST_BLEND_MIP},
    {{"trc minip", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 0, 0, 1, 0, 0}, 0,
     SEGCAST_BLEND_MINIP},
    {{"trc average", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 0, 0, 0, 0, 0}, 0,
     SEGCAST_BLEND_AVERAGE},
    {{"trc average perspective clip", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.25, 0, 0,
      1, 1, 3}, 0, SEGCAST_BLEND_AVERAGE},
};

/* The lighting of lit_config's `shade`. */
static void light_for(int shade, segcast_settings *s)
{
    if (!shade) return;
    s->shade = shade != 3;
    s->gradient_opacity = shade == 2 || shade == 3;
    if (shade == 2) {
        s->light_directional = 1;
        s->light[0] = 0.4;
        s->light[1] = 0.7;
        s->light[2] = -0.6;
        s->ambient = 0.2;
        s->diffuse = 0.6;
        s->specular = 0.4;
        s->specular_power = 7.5;
    } else if (shade == 4) {
        s->ambient = 1.0;
        s->diffuse = s->specular = 0.0;
    }
}

/* settings.back_to_front of every render below (test_back_to_front_*). */
static int back_to_front;

static void settings_for(const config *c, const scene *sc, segcast_isa isa,
                         segcast_settings *s)
{
    segcast_settings_default(s);
    s->back_to_front = back_to_front;
    s->method = c->method;
    s->representative = c->rep;
    s->max_length = c->max_length;
    s->fixed_length = c->fixed_length;
    s->gradient_similarity = c->gradient_similarity;
    s->early_stop = c->early_stop;
    s->step = c->step;
    s->empty_space_skipping = c->skip;
    s->threads = 2;
    s->tile_size = 16;
    s->isa = isa;
    /* S in data units: 3 of 255 for 8-bit data, the same fraction else. */
    double lo, hi;
    segcast_tf_info(sc->tf, NULL, NULL, &lo, &hi, NULL);
    s->similarity = 3.0 / 255.0 * (hi - lo);
    if (c->gradient_similarity >= 0)
        s->gradient_similarity = c->gradient_similarity / 255.0 * (hi - lo);
    if (c->background) {
        s->background[0] = 0.2f;
        s->background[1] = 0.1f;
        s->background[2] = 0.3f;
        s->background[3] = 0.5f;
    }
    s->clip_plane_count = c->clip;
    for (uint32_t i = 0; i < c->clip; i++) memcpy(s->clip_planes[i], clip_planes[i],
                                                  sizeof clip_planes[i]);
    if (c->region) {
        s->use_region = 1;
        size_t dims[3];
        segcast_volume_info(sc->volume, dims, NULL, NULL, NULL, NULL);
        for (int a = 0; a < 3; a++) {
            s->region_lo[a] = 5 + (size_t)a;
            s->region_hi[a] = a == 1 ? dims[a] - 1 : dims[a] - 9;
        }
    }
}

/* Whether counters a and b agree within rel (relative, at least 2). */
static int near_count(uint64_t a, uint64_t b, double rel)
{
    double d = fabs((double)a - (double)b);
    return d <= 2.0 || d <= rel * (double)(a > b ? a : b);
}

/* The SIMD path's counters against the scalar ones (see the top). */
static void check_stats(const char *what, const config *c, const segcast_stats *sa,
                        const segcast_stats *sb)
{
    CHECK(sa->rays == sb->rays, "%s: rays %llu vs %llu", what,
          (unsigned long long)sa->rays, (unsigned long long)sb->rays);
    if (c->method != SEGCAST_SRC && c->early_stop >= 1.0)
        CHECK(sa->samples + sa->skipped_samples == sb->samples + sb->skipped_samples,
              "%s: samples + skipped %llu vs %llu", what,
              (unsigned long long)(sa->samples + sa->skipped_samples),
              (unsigned long long)(sb->samples + sb->skipped_samples));
    const double rel = 1e-3;
    CHECK(near_count(sa->samples, sb->samples, rel) &&
          near_count(sa->skipped_samples, sb->skipped_samples, rel) &&
          near_count(sa->tf_lookups, sb->tf_lookups, rel) &&
          near_count(sa->composites, sb->composites, rel) &&
          near_count(sa->terminated_rays, sb->terminated_rays, rel) &&
          near_count(sa->gradient_samples, sb->gradient_samples, rel),
          "%s: statistics differ: samples %llu/%llu skipped %llu/%llu lookups %llu/%llu "
          "composites %llu/%llu terminated %llu/%llu gradient %llu/%llu", what,
          (unsigned long long)sa->samples, (unsigned long long)sb->samples,
          (unsigned long long)sa->skipped_samples, (unsigned long long)sb->skipped_samples,
          (unsigned long long)sa->tf_lookups, (unsigned long long)sb->tf_lookups,
          (unsigned long long)sa->composites, (unsigned long long)sb->composites,
          (unsigned long long)sa->terminated_rays, (unsigned long long)sb->terminated_rays,
          (unsigned long long)sa->gradient_samples, (unsigned long long)sb->gradient_samples);
}

/* The largest channel difference of two images (NaN counts as infinite). */
static double max_difference(const float *a, const float *b, size_t floats, size_t *where)
{
    double max_diff = 0.0;
    *where = 0;
    for (size_t i = 0; i < floats; i++) {
        double d = fabs((double)a[i] - (double)b[i]);
        if (!(d <= max_diff)) {
            max_diff = d == d ? d : INFINITY;
            *where = i;
        }
    }
    return max_diff;
}

/* Renders config c of scene sc with the scalar renderer and with isa: the
 * images agree within 1e-5 per channel, the statistics as check_stats
 * says. */
static void compare_one(const config *c, int shade, segcast_blend blend, const scene *sc,
                        segcast_isa isa, const segcast_camera *cam)
{
    static float ref[4 * W * H], img[4 * W * H];
    segcast_settings s;
    segcast_stats sa = SEGCAST_STATS_INIT, sb = SEGCAST_STATS_INIT;
    settings_for(c, sc, SEGCAST_ISA_SCALAR, &s);
    light_for(shade, &s);
    s.blend = blend;
    segcast_status st = segcast_render(ctx, sc->volume, sc->tf, cam, &s, W, H, ref,
                                       4 * W * H, &sa);
    CHECK(st == SEGCAST_OK, "%s %s scalar: %s", sc->name, c->name, segcast_last_error(ctx));
    s.isa = isa;
    memset(img, 0xff, sizeof img); /* NaN: every pixel must be written */
    st = segcast_render(ctx, sc->volume, sc->tf, cam, &s, W, H, img, 4 * W * H, &sb);
    CHECK(st == SEGCAST_OK, "%s %s %s: %s", sc->name, c->name, segcast_isa_name(isa),
          segcast_last_error(ctx));
    if (st != SEGCAST_OK) return;
    CHECK(sb.isa == isa, "stats.isa %s, want %s", segcast_isa_name(sb.isa),
          segcast_isa_name(isa));
    size_t at;
    double max_diff = max_difference(ref, img, 4 * W * H, &at);
    CHECK(max_diff <= 1e-5, "%s %s %s: differs from scalar by %.3g (channel %zu: %.9g vs "
          "%.9g)", sc->name, c->name, segcast_isa_name(isa), max_diff, at, (double)ref[at],
          (double)img[at]);
    char what[160];
    snprintf(what, sizeof what, "%s %s %s", sc->name, c->name, segcast_isa_name(isa));
    check_stats(what, c, &sa, &sb);
    /* The scene must exercise what the config names. */
    CHECK(sa.samples > (c->step < 8.0 ? 1000u : 200u), "%s %s: only %llu samples", sc->name,
          c->name, (unsigned long long)sa.samples);
    if (c->skip)
        CHECK(sa.skipped_samples > 0, "%s %s: nothing skipped", sc->name, c->name);
    if (shade)
        CHECK(sa.gradient_samples > 0, "%s %s: nothing shaded", sc->name, c->name);
    if (c->early_stop < 1.0)
        CHECK(sa.terminated_rays > 0, "%s %s: no ray terminated", sc->name, c->name);
    if (c->clip) { /* the planes must cut a tenth of the lattice points away */
        segcast_stats su = SEGCAST_STATS_INIT;
        settings_for(c, sc, SEGCAST_ISA_SCALAR, &s);
        s.clip_plane_count = 0;
        st = segcast_render(ctx, sc->volume, sc->tf, cam, &s, W, H, ref, 4 * W * H, &su);
        CHECK(st == SEGCAST_OK && (double)(su.samples + su.skipped_samples) >
                                      1.1 * (double)(sa.samples + sa.skipped_samples),
              "%s %s: the planes cut nothing away", sc->name, c->name);
    }
}

static void compare_isa(segcast_isa isa)
{
    const segcast_dtype types[] = {SEGCAST_UINT8, SEGCAST_UINT16, SEGCAST_INT16,
                                   SEGCAST_FLOAT32};
    segcast_camera *cams[2] = {camera(0), camera(1)};
    for (size_t t = 0; t < sizeof types / sizeof types[0]; t++) {
        scene sc;
        if (!make_scene(types[t], &sc)) continue;
        for (size_t c = 0; c < sizeof configs / sizeof configs[0]; c++)
            compare_one(&configs[c], 0, SEGCAST_BLEND_COMPOSITE, &sc, isa,
                        cams[configs[c].perspective]);
        for (size_t c = 0; c < sizeof lit_configs / sizeof lit_configs[0]; c++)
            compare_one(&lit_configs[c].c, lit_configs[c].shade, lit_configs[c].blend, &sc, isa,
                        cams[lit_configs[c].c.perspective]);
        free_scene(&sc);
    }
    segcast_camera_destroy(cams[0]);
    segcast_camera_destroy(cams[1]);
}

static void test_sse2_matches_scalar(void) { compare_isa(SEGCAST_ISA_SSE2); }
static void test_avx2_matches_scalar(void) { compare_isa(SEGCAST_ISA_AVX2); }
static void test_avx512_matches_scalar(void) { compare_isa(SEGCAST_ISA_AVX512); }

/* Config c (lit by `shade`) of scene sc on one ISA: the same image, bit
 * for bit, and the same counters, whatever the threads and tiles. */
static void same_across_threads(segcast_isa isa, const scene *sc, const segcast_camera *cam,
                                const config *c, int shade, segcast_blend blend)
{
    static float one[4 * W * H], many[4 * W * H];
    segcast_settings s;
    segcast_stats sa = SEGCAST_STATS_INIT, sb = SEGCAST_STATS_INIT;
    settings_for(c, sc, isa, &s);
    light_for(shade, &s);
    s.blend = blend;
    s.threads = 1;
    s.tile_size = 64;
    segcast_status st = segcast_render(ctx, sc->volume, sc->tf, cam, &s, W, H, one,
                                       4 * W * H, &sa);
    s.threads = 3;
    s.tile_size = 7;
    if (st == SEGCAST_OK)
        st = segcast_render(ctx, sc->volume, sc->tf, cam, &s, W, H, many, 4 * W * H, &sb);
    CHECK(st == SEGCAST_OK, "%s: %s", c->name, segcast_last_error(ctx));
    if (st != SEGCAST_OK) return;
    CHECK(sa.isa == isa && sb.isa == isa, "%s: stats.isa %s", c->name,
          segcast_isa_name(sa.isa));
    CHECK(memcmp(one, many, sizeof one) == 0, "%s %s: 1 thread and 3 threads differ",
          c->name, segcast_isa_name(isa));
    CHECK(sa.samples == sb.samples && sa.skipped_samples == sb.skipped_samples &&
          sa.gradient_samples == sb.gradient_samples,
          "%s: samples %llu vs %llu, gradient samples %llu vs %llu", c->name,
          (unsigned long long)sa.samples, (unsigned long long)sb.samples,
          (unsigned long long)sa.gradient_samples, (unsigned long long)sb.gradient_samples);
}

/* Clipped TRC and fixed SRC on one ISA, the same whatever the threads and
 * tiles (each lane's span is cut on its own, so neighbours cannot change
 * it). */
static void clip_threads_isa(segcast_isa isa)
{
    const config *clipped[2] = {NULL, NULL};
    for (size_t i = 0; i < sizeof configs / sizeof configs[0]; i++) {
        if (!strcmp(configs[i].name, "trc clip")) clipped[0] = &configs[i];
        if (!strcmp(configs[i].name, "fixed n=4 clip")) clipped[1] = &configs[i];
    }
    if (!clipped[0] || !clipped[1]) {
        CHECK(0, "the clipped configs are missing");
        return;
    }
    segcast_camera *cam = camera(1);
    scene sc;
    if (!cam || !make_scene(SEGCAST_UINT16, &sc)) return;
    for (size_t i = 0; i < 2; i++) same_across_threads(isa, &sc, cam, clipped[i], 0, SEGCAST_BLEND_COMPOSITE);
    free_scene(&sc);
    segcast_camera_destroy(cam);
}

static void test_clip_threads_sse2(void) { clip_threads_isa(SEGCAST_ISA_SSE2); }
static void test_clip_threads_avx2(void) { clip_threads_isa(SEGCAST_ISA_AVX2); }
static void test_clip_threads_avx512(void) { clip_threads_isa(SEGCAST_ISA_AVX512); }

/* Shaded renders on one ISA, the same whatever the threads and tiles (a
 * lane's rays' view vectors and gradients depend on its own ray only). */
static void shade_threads_isa(segcast_isa isa)
{
    segcast_camera *cams[2] = {camera(0), camera(1)};
    scene sc;
    if (cams[0] && cams[1] && make_scene(SEGCAST_UINT8, &sc)) {
        for (size_t i = 0; i < sizeof lit_configs / sizeof lit_configs[0]; i++)
            same_across_threads(isa, &sc, cams[lit_configs[i].c.perspective], &lit_configs[i].c,
                                lit_configs[i].shade, lit_configs[i].blend);
        free_scene(&sc);
    }
    segcast_camera_destroy(cams[0]);
    segcast_camera_destroy(cams[1]);
}

static void test_shade_threads_sse2(void) { shade_threads_isa(SEGCAST_ISA_SSE2); }
static void test_shade_threads_avx2(void) { shade_threads_isa(SEGCAST_ISA_AVX2); }
static void test_shade_threads_avx512(void) { shade_threads_isa(SEGCAST_ISA_AVX512); }

/* Shading next to the volume's faces, where the lanes take the scalar
 * renderer's clamped differences instead of their fast form
 * (lanes_shade.h): volumes visible up to their faces, one of them only 3
 * voxels thick (no cell has neighbours on both sides there). */
static void shade_faces_isa(segcast_isa isa)
{
    static const size_t shapes[2][3] = {{14, 11, 13}, {12, 9, 3}};
    static const config faces[] = {
        {"faces trc", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 0, 0, 0, 0, 0},
        {"faces trc perspective", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.37, 0, 0, 1, 0,
         0},
        {"faces src", SEGCAST_SRC, SEGCAST_REP_FIRST, 4, 3, -1, 1.0, 0.5, 0, 0, 0, 0, 0},
        {"faces fixed", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 2, -1, 1.0, 0.2, 0, 0, 0, 0, 0},
    };
    static float f32[14 * 11 * 13];
    static uint8_t u8[14 * 11 * 13];
    for (int shape = 0; shape < 2; shape++) {
        const size_t *dims = shapes[shape];
        for (size_t n = 0; n < dims[0] * dims[1] * dims[2]; n++) {
            double i = (double)(n % dims[0]), j = (double)(n / dims[0] % dims[1]),
                   k = (double)(n / dims[0] / dims[1]);
            double v = 0.6 + 0.25 * sin(0.9 * i + 0.4 * j) * cos(0.7 * k - 0.3 * i) +
                       0.1 * (double)((n * 7) % 11) / 11.0;
            u8[n] = (uint8_t)(v * 255.0 + 0.5);
            f32[n] = (float)(v * 2.0 - 1.0);
        }
        const double center[3] = {0.5 * (double)(dims[0] - 1), 0.5 * (double)(dims[1] - 1),
                                  0.5 * (double)(dims[2] - 1)};
        const double eye_o[3] = {center[0] + 30.0, center[1] - 20.0, center[2] + 25.0};
        const double eye_p[3] = {center[0] + 14.0, center[1] + 9.0, center[2] - 11.0};
        const double up[3] = {0.1, 0.2, 1.0}, spacing[3] = {1.0, 1.25, 0.9};
        segcast_camera *cams[2] = {NULL, NULL};
        segcast_camera_create_orthographic(ctx, eye_o, center, up, 22.0, &cams[0]);
        segcast_camera_create_perspective(ctx, eye_p, center, up, 60.0, &cams[1]);
        for (int t = 0; t < 2; t++) {
            scene sc = {t ? "faces float32" : "faces uint8", NULL,
                        t ? ramp_tf(-1.0, 1.0) : NULL};
            if (!t) segcast_tf_create_preset(ctx, "mri-soft", &sc.tf);
            segcast_status st = segcast_volume_create(ctx, t ? (const void *)f32 : u8,
                                                      t ? SEGCAST_FLOAT32 : SEGCAST_UINT8, dims,
                                                      spacing, SEGCAST_VOLUME_COPY, &sc.volume);
            CHECK(st == SEGCAST_OK && sc.tf && cams[0] && cams[1], "faces scene: %s",
                  segcast_last_error(ctx));
            if (st == SEGCAST_OK && sc.tf && cams[0] && cams[1])
                for (size_t c = 0; c < sizeof faces / sizeof faces[0]; c++)
                    for (int shade = 1; shade <= 2; shade++)
                        compare_one(&faces[c], shade, SEGCAST_BLEND_COMPOSITE, &sc, isa,
                                    cams[faces[c].perspective]);
            free_scene(&sc);
        }
        segcast_camera_destroy(cams[0]);
        segcast_camera_destroy(cams[1]);
    }
}

static void test_shade_faces_sse2(void) { shade_faces_isa(SEGCAST_ISA_SSE2); }
static void test_shade_faces_avx2(void) { shade_faces_isa(SEGCAST_ISA_AVX2); }
static void test_shade_faces_avx512(void) { shade_faces_isa(SEGCAST_ISA_AVX512); }

/* --- Positions on the longest ray ------------------------------------------ */

/* The worst case for float positions: the longest ray a 1024 x 3 x 3 box
 * allows (1023 voxels, 2000 samples, no skipping), from an eye 10^5 voxels
 * away, so that the lattice index reaches 2 10^5 and an absolute float
 * position would be off by up to ulp(10^5) / 2 = 0.004 voxel.  The volume
 * is the ramp v = x; the TF is transparent up to v = 1000, opaque from
 * v = 1001, and its red channel a triangle wave of slope 1 per voxel, so
 * the pixel is made of the two or three samples 1000 voxels into the ray
 * and a position error of e voxel there changes it by about e: the image
 * must agree with the scalar one within 1e-4. */
static void long_ray_isa(segcast_isa isa)
{
    enum { NX = 1024, NY = 3, NZ = 3, LW = 6, LH = 5 };
    static float ramp[NX * NY * NZ];
    for (size_t n = 0; n < NX * NY * NZ; n++) ramp[n] = (float)(n % NX);
    const size_t dims[3] = {NX, NY, NZ};
    const double spacing[3] = {1.0, 1.0, 1.0};
    segcast_volume *vol = NULL;
    CHECK_STATUS(segcast_volume_create(ctx, ramp, SEGCAST_FLOAT32, dims, spacing,
                                       SEGCAST_VOLUME_BORROW, &vol), SEGCAST_OK);
    static double color[4 * NX];
    for (int i = 0; i < NX; i++) {
        color[4 * i] = i;
        color[4 * i + 1] = (double)(i % 2);
        color[4 * i + 2] = 0.5;
        color[4 * i + 3] = 0.25;
    }
    const double opacity[] = {0.0, 0.0, 1000.0, 0.0, 1001.0, 1.0, (double)(NX - 1), 1.0};
    segcast_tf *tf = NULL;
    CHECK_STATUS(segcast_tf_create_points(ctx, opacity, 4, color, NX, 0.0, NX - 1.0, NX,
                                          1.0, &tf), SEGCAST_OK);
    /* Across the box: 1023 voxels along x while y and z change by 1. */
    const double dir[3] = {1023.0, 1.0, 0.5}, center[3] = {511.5, 1.0, 1.0};
    const double up[3] = {0.0, 0.0, 1.0}, far = 1e5 / 1023.0;
    double eye[3];
    for (int a = 0; a < 3; a++) eye[a] = center[a] - far * dir[a];
    segcast_camera *cam = NULL;
    CHECK_STATUS(segcast_camera_create_orthographic(ctx, eye, center, up, 1.0, &cam),
                 SEGCAST_OK);
    static float ref[4 * LW * LH], img[4 * LW * LH];
    segcast_settings s;
    segcast_settings_default(&s);
    s.method = SEGCAST_TRC;
    s.early_stop = 1.0;
    s.step = 0.5;
    s.empty_space_skipping = 0;
    s.isa = SEGCAST_ISA_SCALAR;
    segcast_stats sa = SEGCAST_STATS_INIT, sb = SEGCAST_STATS_INIT;
    CHECK_STATUS(segcast_render(ctx, vol, tf, cam, &s, LW, LH, ref, 4 * LW * LH, &sa),
                 SEGCAST_OK);
    s.isa = isa;
    CHECK_STATUS(segcast_render(ctx, vol, tf, cam, &s, LW, LH, img, 4 * LW * LH, &sb),
                 SEGCAST_OK);
    size_t at;
    double max_diff = max_difference(ref, img, 4 * LW * LH, &at);
    CHECK(max_diff <= 1e-4, "%s: the long ray differs from scalar by %.3g (channel %zu: "
          "%.9g vs %.9g)", segcast_isa_name(isa), max_diff, at, (double)ref[at],
          (double)img[at]);
    /* Every pixel's ray crosses the box up to x = 1001. */
    CHECK(sa.samples >= (uint64_t)LW * LH * 1990 && sa.samples == sb.samples,
          "%s: samples %llu vs %llu", segcast_isa_name(isa), (unsigned long long)sa.samples,
          (unsigned long long)sb.samples);
    segcast_camera_destroy(cam);
    segcast_tf_release(tf);
    segcast_volume_release(vol);
}

static void test_long_ray_sse2(void) { long_ray_isa(SEGCAST_ISA_SSE2); }
static void test_long_ray_avx2(void) { long_ray_isa(SEGCAST_ISA_AVX2); }
static void test_long_ray_avx512(void) { long_ray_isa(SEGCAST_ISA_AVX512); }

/* --- The sampling-only tile functions ---------------------------------------- */

/* Through segcast_sample_benchmark (segcast.h, experimental), which runs
 * them in segcast_render's own job and tile loop: uneven tiles (29 pixels)
 * and two threads, against the scalar sampler. */
static void sample_isa(segcast_isa isa)
{
    scene sc;
    if (!make_scene(SEGCAST_INT16, &sc)) return;
    segcast_camera *cam = camera(1);
    segcast_settings s;
    segcast_settings_default(&s);
    s.tile_size = 29;
    s.threads = 2;
    static float ref[4 * W * H], img[4 * W * H];
    segcast_stats ka = SEGCAST_STATS_INIT, kb = SEGCAST_STATS_INIT;
    s.isa = SEGCAST_ISA_SCALAR;
    CHECK_STATUS(segcast_sample_benchmark(ctx, sc.volume, cam, &s, W, H, ref, 4 * W * H, &ka),
                 SEGCAST_OK);
    s.isa = isa;
    CHECK_STATUS(segcast_sample_benchmark(ctx, sc.volume, cam, &s, W, H, img, 4 * W * H, &kb),
                 SEGCAST_OK);
    CHECK(kb.isa == isa && ka.isa == SEGCAST_ISA_SCALAR, "used %s", segcast_isa_name(kb.isa));
    /* Sums of ~100 samples in float, of slightly different positions. */
    double worst = 0.0;
    for (size_t i = 0; i < 4 * W * H; i++) {
        double d = fabs((double)ref[i] - (double)img[i]) / (1.0 + fabs((double)ref[i]));
        if (!(d <= worst)) worst = d == d ? d : INFINITY;
    }
    CHECK(worst <= 1e-5, "%s: sums differ from scalar by %.3g (relative)",
          segcast_isa_name(isa), worst);
    CHECK(ka.samples == kb.samples && ka.rays == kb.rays && ka.samples > 10000,
          "%s: samples %llu vs %llu, rays %llu vs %llu", segcast_isa_name(isa),
          (unsigned long long)ka.samples, (unsigned long long)kb.samples,
          (unsigned long long)ka.rays, (unsigned long long)kb.rays);
    CHECK(kb.tf_lookups == 0 && kb.composites == 0 && kb.skipped_samples == 0,
          "%s: the sampler classified or skipped", segcast_isa_name(isa));
    segcast_camera_destroy(cam);
    free_scene(&sc);
}

static void test_sample_fn_sse2(void) { sample_isa(SEGCAST_ISA_SSE2); }
static void test_sample_fn_avx2(void) { sample_isa(SEGCAST_ISA_AVX2); }
static void test_sample_fn_avx512(void) { sample_isa(SEGCAST_ISA_AVX512); }

/* --- Choosing the ISA -------------------------------------------------------- */

static segcast_status render_isa(segcast_isa isa, segcast_stats *stats)
{
    static float img[4 * 8 * 8];
    scene sc;
    if (!make_scene(SEGCAST_UINT8, &sc)) return SEGCAST_ERROR_BACKEND;
    segcast_camera *cam = camera(0);
    segcast_settings s;
    segcast_settings_default(&s);
    s.isa = isa;
    segcast_status st = segcast_render(ctx, sc.volume, sc.tf, cam, &s, 8, 8, img,
                                       sizeof img / sizeof img[0], stats);
    segcast_camera_destroy(cam);
    free_scene(&sc);
    return st;
}

/* $SEGCAST_ISA overrides AUTO, and only AUTO. */
static void test_environment_override(void)
{
    segcast_stats st = SEGCAST_STATS_INIT;
    for (int i = SEGCAST_ISA_SCALAR; i <= SEGCAST_ISA_AVX512; i++) {
        segcast_isa isa = (segcast_isa)i;
        if (!segcast_isa_supported(isa)) continue;
        setenv("SEGCAST_ISA", segcast_isa_name(isa), 1);
        CHECK_STATUS(render_isa(SEGCAST_ISA_AUTO, &st), SEGCAST_OK);
        CHECK(st.isa == isa, "SEGCAST_ISA=%s: stats.isa %s", segcast_isa_name(isa),
              segcast_isa_name(st.isa));
        CHECK(segcast_isa_best() == isa, "segcast_isa_best %s",
              segcast_isa_name(segcast_isa_best()));
        /* An explicit setting wins over the environment. */
        CHECK_STATUS(render_isa(SEGCAST_ISA_SCALAR, &st), SEGCAST_OK);
        CHECK(st.isa == SEGCAST_ISA_SCALAR, "explicit scalar: stats.isa %s",
              segcast_isa_name(st.isa));
    }
    setenv("SEGCAST_ISA", "avx9000", 1);
    CHECK_STATUS(render_isa(SEGCAST_ISA_AUTO, &st), SEGCAST_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(segcast_last_error(ctx), "SEGCAST_ISA") != NULL, "message: %s",
          segcast_last_error(ctx));
    unsetenv("SEGCAST_ISA");
    /* AUTO picks the best ISA the CPU and OS run. */
    CHECK_STATUS(render_isa(SEGCAST_ISA_AUTO, &st), SEGCAST_OK);
    segcast_isa best = SEGCAST_ISA_SCALAR;
    for (size_t i = 0; i < sizeof simd_isas / sizeof simd_isas[0]; i++)
        if (segcast_isa_supported(simd_isas[i])) best = simd_isas[i];
    CHECK(st.isa == best, "AUTO: stats.isa %s, want %s", segcast_isa_name(st.isa),
          segcast_isa_name(best));
}

/* settings.isa chooses the renderer and stats.isa reports it. */
static void test_settings_isa(void)
{
    segcast_stats st = SEGCAST_STATS_INIT;
    for (int i = SEGCAST_ISA_SCALAR; i <= SEGCAST_ISA_AVX512; i++) {
        segcast_isa isa = (segcast_isa)i;
        if (!segcast_isa_supported(isa)) continue;
        CHECK_STATUS(render_isa(isa, &st), SEGCAST_OK);
        CHECK(st.isa == isa, "settings.isa %s: stats.isa %s", segcast_isa_name(isa),
              segcast_isa_name(st.isa));
    }
    CHECK_STATUS(render_isa((segcast_isa)99, &st), SEGCAST_ERROR_INVALID_ARGUMENT);
}

/* An ISA the CPU or OS cannot run is refused, never run. */
static void test_unsupported_isa(void)
{
    segcast_stats st = SEGCAST_STATS_INIT;
    for (size_t i = 0; i < sizeof simd_isas / sizeof simd_isas[0]; i++) {
        if (segcast_isa_supported(simd_isas[i])) continue;
        CHECK_STATUS(render_isa(simd_isas[i], &st), SEGCAST_ERROR_UNSUPPORTED);
        CHECK(strstr(segcast_last_error(ctx), segcast_isa_name(simd_isas[i])) != NULL,
              "message: %s", segcast_last_error(ctx));
    }
}

/* Back to front (eq. 3) on the SIMD renderers: TRC, unlit and shaded,
 * skipping (the masked loop) or not, orthographic and perspective, regions,
 * clipping planes, steps of a brick or more.  No early-stop configs: back
 * to front never terminates early. */
static const lit_config btf_configs[] = {
    {{"btf trc", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 1, 0, 0, 0, 0}, 0, SEGCAST_BLEND_COMPOSITE},
    {{"btf trc no-skip", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 0, 0, 0, 1, 0}, 0, SEGCAST_BLEND_COMPOSITE},
    {{"btf trc perspective", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.37, 1, 0, 1, 0, 0}, 0, SEGCAST_BLEND_COMPOSITE},
    {{"btf trc region", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 1, 1, 0, 0, 0}, 0, SEGCAST_BLEND_COMPOSITE},
    {{"btf trc step 12", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 12.0, 1, 0, 1, 0, 0}, 0, SEGCAST_BLEND_COMPOSITE},
    {{"btf trc clip", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 1, 0, 0, 0, 2}, 0, SEGCAST_BLEND_COMPOSITE},
    {{"btf trc clip no-skip perspective", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.37, 0,
      0, 1, 1, 3}, 0, SEGCAST_BLEND_COMPOSITE},
    {{"btf trc shade", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 1, 0, 0, 0, 0}, 1, SEGCAST_BLEND_COMPOSITE},
    {{"btf trc shade perspective region", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 1,
      1, 1, 0, 0}, 2, SEGCAST_BLEND_COMPOSITE},
    {{"btf trc gradient-opacity clip", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 0, 0,
      0, 0, 2}, 3, SEGCAST_BLEND_COMPOSITE},
};

/* Config c back to front on isa against front to back on isa: equal
 * within float rounding, that of the sums in the other order and of the
 * positions (the lanes reach a point from an anchor at the other end, so
 * its float position differs within the bound of render_kernel.h): the
 * 1e-5 of the SIMD paths; and no ray terminates. */
static void btf_against_ftb(const config *c, int shade, const scene *sc, segcast_isa isa,
                            const segcast_camera *cam)
{
    static float ftb[4 * W * H], btf[4 * W * H];
    segcast_settings s;
    segcast_stats sa = SEGCAST_STATS_INIT, sb = SEGCAST_STATS_INIT;
    back_to_front = 0;
    settings_for(c, sc, isa, &s);
    light_for(shade, &s);
    segcast_status st = segcast_render(ctx, sc->volume, sc->tf, cam, &s, W, H, ftb,
                                       4 * W * H, &sa);
    s.back_to_front = back_to_front = 1;
    if (st == SEGCAST_OK)
        st = segcast_render(ctx, sc->volume, sc->tf, cam, &s, W, H, btf, 4 * W * H, &sb);
    CHECK(st == SEGCAST_OK, "%s %s: %s", sc->name, c->name, segcast_last_error(ctx));
    if (st != SEGCAST_OK) return;
    size_t at;
    double max_diff = max_difference(ftb, btf, 4 * W * H, &at);
    CHECK(max_diff <= 1e-5, "%s %s %s: back to front differs from front to back by %.3g "
          "(channel %zu: %.9g vs %.9g)", sc->name, c->name, segcast_isa_name(isa), max_diff,
          at, (double)ftb[at], (double)btf[at]);
    CHECK(sb.isa == isa && sb.terminated_rays == 0, "%s %s: stats.isa %s, %llu rays "
          "terminated", sc->name, c->name, segcast_isa_name(sb.isa),
          (unsigned long long)sb.terminated_rays);
    CHECK(sa.samples + sa.skipped_samples == sb.samples + sb.skipped_samples,
          "%s %s: samples + skipped %llu vs %llu", sc->name, c->name,
          (unsigned long long)(sa.samples + sa.skipped_samples),
          (unsigned long long)(sb.samples + sb.skipped_samples));
}

/* Back to front on isa: the scalar renderer's image within 1e-5 on every
 * dtype, front to back's within float rounding, bit for bit the same
 * whatever the threads and tiles. */
static void back_to_front_list(segcast_isa isa, const lit_config *list, size_t n)
{
    const segcast_dtype types[] = {SEGCAST_UINT8, SEGCAST_UINT16, SEGCAST_INT16,
                                   SEGCAST_FLOAT32};
    segcast_camera *cams[2] = {camera(0), camera(1)};
    for (size_t t = 0; t < sizeof types / sizeof types[0]; t++) {
        scene sc;
        if (!cams[0] || !cams[1] || !make_scene(types[t], &sc)) continue;
        for (size_t c = 0; c < n; c++) {
            const lit_config *lc = &list[c];
            back_to_front = 1;
            compare_one(&lc->c, lc->shade, lc->blend, &sc, isa, cams[lc->c.perspective]);
            btf_against_ftb(&lc->c, lc->shade, &sc, isa, cams[lc->c.perspective]);
            if (types[t] == SEGCAST_UINT16)
                same_across_threads(isa, &sc, cams[lc->c.perspective], &lc->c, lc->shade,
                                    lc->blend);
        }
        back_to_front = 0;
        free_scene(&sc);
    }
    segcast_camera_destroy(cams[0]);
    segcast_camera_destroy(cams[1]);
}

static void back_to_front_isa(segcast_isa isa)
{
    back_to_front_list(isa, btf_configs, sizeof btf_configs / sizeof btf_configs[0]);
}

static void test_back_to_front_sse2(void) { back_to_front_isa(SEGCAST_ISA_SSE2); }
static void test_back_to_front_avx2(void) { back_to_front_isa(SEGCAST_ISA_AVX2); }
static void test_back_to_front_avx512(void) { back_to_front_isa(SEGCAST_ISA_AVX512); }

/* Runs fn when the machine runs isa, else counts it skipped with why. */
#define RUN_ON(isa, fn)                                                      \
    do {                                                                     \
        if (segcast_isa_supported(isa)) {                                    \
            RUN(fn);                                                         \
        } else {                                                             \
            char why_[80];                                                   \
            snprintf(why_, sizeof why_, "this CPU or OS cannot run %s",      \
                     segcast_isa_name(isa));                                 \
            SKIP(fn, why_);                                                  \
        }                                                                    \
    } while (0)

/* --- MIP and MinIP skipping (loop_blend.h) -------------------------------- */

/* TRC's MIP and MinIP on one ISA with the range grid's skipping, on every
 * voxel type (NaN voxels in float32), both cameras, a region and clipping
 * planes: the image is bit for bit the one without skipping (only points
 * that cannot change the extreme are left out), points are skipped, every
 * lattice point is counted once as taken or skipped, the image agrees with
 * the scalar renderer's within 1e-5, and it is the same, counters too,
 * whatever the threads and tiles. */
static void mip_skip_isa(segcast_isa isa)
{
    static const config skip_configs[] = {
        {"trc mip skip", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 1, 0, 0, 0, 0},
        {"trc mip skip perspective region clip", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0,
         0.37, 1, 1, 1, 1, 2},
    };
    static const segcast_blend blends[] = {SEGCAST_BLEND_MIP, SEGCAST_BLEND_MINIP};
    static const segcast_dtype types[] = {SEGCAST_UINT8, SEGCAST_UINT16, SEGCAST_INT16,
                                          SEGCAST_FLOAT32};
    static float on[4 * W * H], off[4 * W * H], ref[4 * W * H];
    segcast_camera *cams[2] = {camera(0), camera(1)};
    for (size_t t = 0; cams[0] && cams[1] && t < sizeof types / sizeof types[0]; t++) {
        scene sc;
        if (!make_scene(types[t], &sc)) continue;
        for (size_t c = 0; c < sizeof skip_configs / sizeof skip_configs[0]; c++)
            for (size_t b = 0; b < 2; b++) {
                const config *cf = &skip_configs[c];
                const segcast_camera *cam = cams[cf->perspective];
                segcast_settings s;
                segcast_stats sa = SEGCAST_STATS_INIT, sb = SEGCAST_STATS_INIT,
                              sr = SEGCAST_STATS_INIT;
                settings_for(cf, &sc, isa, &s);
                s.blend = blends[b];
                segcast_status st =
                    segcast_render(ctx, sc.volume, sc.tf, cam, &s, W, H, on, 4 * W * H, &sa);
                s.empty_space_skipping = 0;
                if (st == SEGCAST_OK)
                    st = segcast_render(ctx, sc.volume, sc.tf, cam, &s, W, H, off, 4 * W * H,
                                        &sb);
                s.empty_space_skipping = 1;
                s.isa = SEGCAST_ISA_SCALAR;
                if (st == SEGCAST_OK)
                    st = segcast_render(ctx, sc.volume, sc.tf, cam, &s, W, H, ref, 4 * W * H,
                                        &sr);
                CHECK(st == SEGCAST_OK, "%s %s %s: %s", sc.name, cf->name,
                      segcast_isa_name(isa), segcast_last_error(ctx));
                if (st != SEGCAST_OK) continue;
                const char *what = blends[b] == SEGCAST_BLEND_MIP ? "mip" : "minip";
                CHECK(sa.isa == isa, "%s: stats.isa %s", cf->name, segcast_isa_name(sa.isa));
                CHECK(memcmp(on, off, sizeof on) == 0, "%s %s %s %s: skipping changes the image",
                      sc.name, cf->name, what, segcast_isa_name(isa));
                /* The whole ball skips a tenth at least; the small region
                 * with planes, something. */
                CHECK(sa.skipped_samples > 0 && (c > 0 || sa.skipped_samples > sa.samples / 10),
                      "%s %s %s %s: skipped %llu of %llu", sc.name, cf->name, what,
                      segcast_isa_name(isa), (unsigned long long)sa.skipped_samples,
                      (unsigned long long)(sa.samples + sa.skipped_samples));
                CHECK(sb.skipped_samples == 0 &&
                          sa.samples + sa.skipped_samples == sb.samples &&
                          sb.samples == sr.samples + sr.skipped_samples,
                      "%s %s %s %s: lattice points %llu + %llu, %llu without skipping, %llu "
                      "scalar", sc.name, cf->name, what, segcast_isa_name(isa),
                      (unsigned long long)sa.samples, (unsigned long long)sa.skipped_samples,
                      (unsigned long long)sb.samples,
                      (unsigned long long)(sr.samples + sr.skipped_samples));
                size_t at;
                double diff = max_difference(ref, on, 4 * W * H, &at);
                CHECK(diff <= 1e-5, "%s %s %s %s: differs from scalar by %.3g", sc.name,
                      cf->name, what, segcast_isa_name(isa), diff);
                same_across_threads(isa, &sc, cam, cf, 0, blends[b]);
            }
        free_scene(&sc);
    }
    segcast_camera_destroy(cams[0]);
    segcast_camera_destroy(cams[1]);
}

static void test_mip_skip_sse2(void) { mip_skip_isa(SEGCAST_ISA_SSE2); }
static void test_mip_skip_avx2(void) { mip_skip_isa(SEGCAST_ISA_AVX2); }
static void test_mip_skip_avx512(void) { mip_skip_isa(SEGCAST_ISA_AVX512); }

/* Coarse steps (a brick or more), TRC front to back: the lanes take the
 * tile's rays in groups (lanes_rays.h, lanes_take_group).  A long thin
 * volume seen nearly end on, orthographic and in perspective, and wider
 * than the image's middle: rays of very different lengths (some cross the
 * whole 900 voxels, some leave through a side after a few points), empty
 * rays, and rays that pass many anchors (R |dt dir| <= 256 voxels) and so
 * leave the group's loop for a new anchor.  Each within 1e-5 of the
 * scalar renderer, with its counters, and bit for bit the same across
 * threads and tiles. */
static void coarse_groups_isa(segcast_isa isa)
{
    enum { LX = 9, LY = 11, LZ = 900 };
    static uint8_t v[LX * LY * LZ];
    for (int k = 0; k < LZ; k++)
        for (int j = 0; j < LY; j++)
            for (int i = 0; i < LX; i++) /* faint slabs 20 voxels thick, empty between */
                v[(k * LY + j) * LX + i] =
                    k % 128 < 20 ? (uint8_t)(51 + (i * 7 + j * 13 + k) % 14) : 0;
    const size_t dims[3] = {LX, LY, LZ};
    const double spacing[3] = {1.0, 1.0, 1.0};
    scene sc = {"long uint8", NULL, NULL};
    segcast_status st = segcast_volume_create(ctx, v, SEGCAST_UINT8, dims, spacing,
                                              SEGCAST_VOLUME_COPY, &sc.volume);
    if (st == SEGCAST_OK) st = segcast_tf_create_preset(ctx, "mri-soft", &sc.tf);
    CHECK(st == SEGCAST_OK, "long scene: %s", segcast_last_error(ctx));
    segcast_camera *cams[2] = {NULL, NULL};
    const double eye_o[3] = {14.0, 9.0, 1400.0}, eye_p[3] = {4.0, 5.0, 1100.0};
    const double center[3] = {4.0, 5.0, 450.0}, up[3] = {0.0, 1.0, 0.0};
    if (st == SEGCAST_OK)
        st = segcast_camera_create_orthographic(ctx, eye_o, center, up, 16.0, &cams[0]);
    if (st == SEGCAST_OK)
        st = segcast_camera_create_perspective(ctx, eye_p, center, up, 1.2, &cams[1]);
    CHECK(st == SEGCAST_OK, "long scene cameras: %s", segcast_last_error(ctx));
    static const config groups[] = {
        {"groups step 8", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 8.0, 1, 0, 0, 0, 0},
        {"groups step 8 early-stop", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 0.6, 8.0, 1, 0,
         0, 0, 0},
        {"groups step 11 early-stop background", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 0.5,
         11.0, 1, 0, 0, 1, 0},
        {"groups step 8 perspective", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 8.0, 1, 0,
         1, 0, 0},
        {"groups step 16 early-stop perspective", SEGCAST_TRC, SEGCAST_REP_LAST, 3, 3, -1, 0.6,
         16.0, 1, 0, 1, 0, 0},
    };
    for (size_t c = 0; st == SEGCAST_OK && c < sizeof groups / sizeof groups[0]; c++) {
        const segcast_camera *cam = cams[groups[c].perspective];
        compare_one(&groups[c], 0, SEGCAST_BLEND_COMPOSITE, &sc, isa, cam);
        same_across_threads(isa, &sc, cam, &groups[c], 0, SEGCAST_BLEND_COMPOSITE);
    }
    segcast_camera_destroy(cams[0]);
    segcast_camera_destroy(cams[1]);
    free_scene(&sc);
}

static void test_coarse_groups_sse2(void) { coarse_groups_isa(SEGCAST_ISA_SSE2); }
static void test_coarse_groups_avx2(void) { coarse_groups_isa(SEGCAST_ISA_AVX2); }
static void test_coarse_groups_avx512(void) { coarse_groups_isa(SEGCAST_ISA_AVX512); }
/* --- Back to front with fixed SRC (eq. 10, lanes_rays.h) ------------------ */

/* The lanes step the segment starts from the last one down to the second
 * and put the first segment (which may start before k0 or take the
 * volume's entry as representative: regions, planes) in front: segment
 * lengths n, a last one cut at k1, skipped segments (the walk and the
 * masked loop at steps of a brick), shading at the representatives. */
static const lit_config btf_fixed_configs[] = {
    {{"btf fixed n=3", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 1, 0, 0, 0, 0},
     0, SEGCAST_BLEND_COMPOSITE},
    {{"btf fixed n=3 no-skip", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 0, 0, 0,
      1, 0}, 0, SEGCAST_BLEND_COMPOSITE},
    {{"btf fixed n=5 perspective", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 5, -1, 1.0, 0.5, 1, 0,
      1, 0, 0}, 0, SEGCAST_BLEND_COMPOSITE},
    {{"btf fixed n=20", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 20, -1, 1.0, 0.1, 1, 0, 0, 0, 0},
     0, SEGCAST_BLEND_COMPOSITE},
    {{"btf fixed n=4 region", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 4, -1, 1.0, 0.5, 1, 1, 0,
      0, 0}, 0, SEGCAST_BLEND_COMPOSITE},
    {{"btf fixed n=4 region perspective no-skip", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 4, -1,
      1.0, 0.5, 0, 1, 1, 0, 0}, 0, SEGCAST_BLEND_COMPOSITE},
    {{"btf fixed n=2 step 12", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 2, -1, 1.0, 12.0, 1, 0, 0,
      0, 0}, 0, SEGCAST_BLEND_COMPOSITE},
    {{"btf fixed n=4 clip", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 4, -1, 1.0, 0.5, 1, 0, 0, 0,
      2}, 0, SEGCAST_BLEND_COMPOSITE},
    {{"btf fixed n=4 clip region no-skip perspective", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 4,
      -1, 1.0, 0.37, 0, 1, 1, 1, 3}, 0, SEGCAST_BLEND_COMPOSITE},
    {{"btf fixed n=3 shade", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 1, 0, 0, 0,
      0}, 1, SEGCAST_BLEND_COMPOSITE},
    {{"btf fixed n=5 shade perspective region", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 5, -1,
      1.0, 0.5, 1, 1, 1, 0, 0}, 2, SEGCAST_BLEND_COMPOSITE},
    {{"btf fixed n=4 gradient-opacity clip no-skip", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 4,
      -1, 1.0, 0.5, 0, 0, 0, 0, 2}, 3, SEGCAST_BLEND_COMPOSITE},
};

static void btf_fixed_isa(segcast_isa isa)
{
    back_to_front_list(isa, btf_fixed_configs,
                       sizeof btf_fixed_configs / sizeof btf_fixed_configs[0]);
}

static void test_btf_fixed_sse2(void) { btf_fixed_isa(SEGCAST_ISA_SSE2); }
static void test_btf_fixed_avx2(void) { btf_fixed_isa(SEGCAST_ISA_AVX2); }
static void test_btf_fixed_avx512(void) { btf_fixed_isa(SEGCAST_ISA_AVX512); }

/* --- Back to front with adaptive SRC (eq. 10, loop_src_blocks.h) --------- */

/* Segments found front to back as on the scalar renderer, each ray's
 * groups of 16 composited from the last to the first and put behind the
 * lane's composite (bit identity across tiles: the groups are the ray's
 * own); segments closed by skipped runs (settle) and open at the
 * ray's end (lane_output) go through kernel/blend.h's accumulator: every
 * representative, M = 1 and long segments, the G criterion, regions,
 * planes, coarse steps, shading at the representative. */
static const lit_config btf_src_configs[] = {
    {{"btf src last", SEGCAST_SRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 1, 0, 0, 0, 0}, 0,
     SEGCAST_BLEND_COMPOSITE},
    {{"btf src last no-skip", SEGCAST_SRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 0, 0, 0, 1, 0},
     0, SEGCAST_BLEND_COMPOSITE},
    {{"btf src first perspective", SEGCAST_SRC, SEGCAST_REP_FIRST, 4, 3, -1, 1.0, 0.5, 1, 0, 1, 0,
      0}, 0, SEGCAST_BLEND_COMPOSITE},
    {{"btf src mean", SEGCAST_SRC, SEGCAST_REP_MEAN, 5, 3, -1, 1.0, 0.5, 1, 0, 0, 0, 0}, 0,
     SEGCAST_BLEND_COMPOSITE},
    {{"btf src gradient", SEGCAST_SRC, SEGCAST_REP_LAST, 3, 3, 2.0, 1.0, 0.5, 1, 0, 0, 0, 0}, 0,
     SEGCAST_BLEND_COMPOSITE},
    {{"btf src M=1", SEGCAST_SRC, SEGCAST_REP_MEAN, 1, 3, -1, 1.0, 0.5, 1, 0, 0, 0, 0}, 0,
     SEGCAST_BLEND_COMPOSITE},
    {{"btf src M=40", SEGCAST_SRC, SEGCAST_REP_LAST, 40, 3, -1, 1.0, 0.25, 1, 0, 0, 0, 0}, 0,
     SEGCAST_BLEND_COMPOSITE},
    {{"btf src region perspective", SEGCAST_SRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 1, 1, 1, 0,
      0}, 0, SEGCAST_BLEND_COMPOSITE},
    {{"btf src step 12", SEGCAST_SRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 12.0, 1, 0, 0, 0, 0}, 0,
     SEGCAST_BLEND_COMPOSITE},
    {{"btf src clip", SEGCAST_SRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 1, 0, 0, 0, 2}, 0,
     SEGCAST_BLEND_COMPOSITE},
    {{"btf src mean clip no-skip perspective", SEGCAST_SRC, SEGCAST_REP_MEAN, 4, 3, -1, 1.0, 0.5,
      0, 0, 1, 1, 3}, 0, SEGCAST_BLEND_COMPOSITE},
    {{"btf src shade", SEGCAST_SRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 1, 0, 0, 0, 0}, 1,
     SEGCAST_BLEND_COMPOSITE},
    {{"btf src shade first perspective region", SEGCAST_SRC, SEGCAST_REP_FIRST, 4, 3, -1, 1.0,
      0.5, 1, 1, 1, 0, 0}, 2, SEGCAST_BLEND_COMPOSITE},
    {{"btf src gradient-opacity mean clip", SEGCAST_SRC, SEGCAST_REP_MEAN, 5, 3, 2.0, 1.0, 0.5, 1,
      0, 0, 0, 2}, 3, SEGCAST_BLEND_COMPOSITE},
};

static void btf_src_isa(segcast_isa isa)
{
    back_to_front_list(isa, btf_src_configs, sizeof btf_src_configs / sizeof btf_src_configs[0]);
}

static void test_btf_src_sse2(void) { btf_src_isa(SEGCAST_ISA_SSE2); }
static void test_btf_src_avx2(void) { btf_src_isa(SEGCAST_ISA_AVX2); }
static void test_btf_src_avx512(void) { btf_src_isa(SEGCAST_ISA_AVX512); }

/* --- Projections with fixed and adaptive SRC (loop_blend.h) -------------- */

/* MIP, MinIP and average intensity of fixed SRC (the segment starts, the
 * first segment's representative; a segment of n counts n times) and of
 * adaptive SRC (every representative; the segments as composition finds
 * them), on every dtype (NaN voxels in float32), both cameras, regions,
 * planes: within 1e-5 of the scalar renderer, bit for bit the same
 * whatever the threads and tiles.  Neither method skips a projection. */
static const lit_config blend_src_configs[] = {
    {{"fixed n=3 mip", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 0, 0, 0, 0, 0}, 0,
     SEGCAST_BLEND_MIP},
    {{"fixed n=5 minip perspective", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 5, -1, 1.0, 0.5, 0,
      0, 1, 0, 0}, 0, SEGCAST_BLEND_MINIP},
    {{"fixed n=4 average region clip", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 4, -1, 1.0, 0.5, 0,
      1, 0, 1, 2}, 0, SEGCAST_BLEND_AVERAGE},
    {{"fixed n=20 average", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 20, -1, 1.0, 0.1, 0, 0, 0, 0,
      0}, 0, SEGCAST_BLEND_AVERAGE},
    {{"fixed n=4 mip region perspective clip", SEGCAST_SRC_FIXED, SEGCAST_REP_LAST, 3, 4, -1, 1.0,
      0.37, 0, 1, 1, 0, 3}, 0, SEGCAST_BLEND_MIP},
    {{"src last mip", SEGCAST_SRC, SEGCAST_REP_LAST, 3, 3, -1, 1.0, 0.5, 0, 0, 0, 0, 0}, 0,
     SEGCAST_BLEND_MIP},
    {{"src mean minip perspective", SEGCAST_SRC, SEGCAST_REP_MEAN, 5, 3, -1, 1.0, 0.5, 0, 0, 1, 0,
      0}, 0, SEGCAST_BLEND_MINIP},
    {{"src first average", SEGCAST_SRC, SEGCAST_REP_FIRST, 4, 3, -1, 1.0, 0.5, 0, 0, 0, 1, 0}, 0,
     SEGCAST_BLEND_AVERAGE},
    {{"src M=40 average", SEGCAST_SRC, SEGCAST_REP_LAST, 40, 3, -1, 1.0, 0.25, 0, 0, 0, 0, 0}, 0,
     SEGCAST_BLEND_AVERAGE},
    {{"src M=1 average perspective", SEGCAST_SRC, SEGCAST_REP_MEAN, 1, 3, -1, 1.0, 0.5, 0, 0, 1,
      0, 0}, 0, SEGCAST_BLEND_AVERAGE},
    {{"src gradient mean mip region clip", SEGCAST_SRC, SEGCAST_REP_MEAN, 6, 3, 0.5, 1.0, 0.5, 0,
      1, 0, 0, 2}, 0, SEGCAST_BLEND_MIP},
};

static void blend_src_isa(segcast_isa isa)
{
    const segcast_dtype types[] = {SEGCAST_UINT8, SEGCAST_UINT16, SEGCAST_INT16,
                                   SEGCAST_FLOAT32};
    const size_t n = sizeof blend_src_configs / sizeof blend_src_configs[0];
    segcast_camera *cams[2] = {camera(0), camera(1)};
    for (size_t t = 0; cams[0] && cams[1] && t < sizeof types / sizeof types[0]; t++) {
        scene sc;
        if (!make_scene(types[t], &sc)) continue;
        for (size_t c = 0; c < n; c++) {
            const lit_config *lc = &blend_src_configs[c];
            const segcast_camera *cam = cams[lc->c.perspective];
            compare_one(&lc->c, 0, lc->blend, &sc, isa, cam);
            same_across_threads(isa, &sc, cam, &lc->c, 0, lc->blend);
        }
        free_scene(&sc);
    }
    segcast_camera_destroy(cams[0]);
    segcast_camera_destroy(cams[1]);
}

static void test_blend_src_sse2(void) { blend_src_isa(SEGCAST_ISA_SSE2); }
static void test_blend_src_avx2(void) { blend_src_isa(SEGCAST_ISA_AVX2); }
static void test_blend_src_avx512(void) { blend_src_isa(SEGCAST_ISA_AVX512); }

int main(void)
{
    unsetenv("SEGCAST_ISA");
    if (segcast_context_create(&ctx) != SEGCAST_OK) return 2;
    RUN_ON(SEGCAST_ISA_SSE2, test_sse2_matches_scalar);
    RUN_ON(SEGCAST_ISA_AVX2, test_avx2_matches_scalar);
    RUN_ON(SEGCAST_ISA_AVX512, test_avx512_matches_scalar);
    RUN_ON(SEGCAST_ISA_SSE2, test_clip_threads_sse2);
    RUN_ON(SEGCAST_ISA_AVX2, test_clip_threads_avx2);
    RUN_ON(SEGCAST_ISA_AVX512, test_clip_threads_avx512);
    RUN_ON(SEGCAST_ISA_SSE2, test_shade_threads_sse2);
    RUN_ON(SEGCAST_ISA_AVX2, test_shade_threads_avx2);
    RUN_ON(SEGCAST_ISA_AVX512, test_shade_threads_avx512);
    RUN_ON(SEGCAST_ISA_SSE2, test_shade_faces_sse2);
    RUN_ON(SEGCAST_ISA_AVX2, test_shade_faces_avx2);
    RUN_ON(SEGCAST_ISA_AVX512, test_shade_faces_avx512);
    RUN_ON(SEGCAST_ISA_SSE2, test_long_ray_sse2);
    RUN_ON(SEGCAST_ISA_AVX2, test_long_ray_avx2);
    RUN_ON(SEGCAST_ISA_AVX512, test_long_ray_avx512);
    RUN_ON(SEGCAST_ISA_SSE2, test_sample_fn_sse2);
    RUN_ON(SEGCAST_ISA_AVX2, test_sample_fn_avx2);
    RUN_ON(SEGCAST_ISA_AVX512, test_sample_fn_avx512);
    RUN_ON(SEGCAST_ISA_SSE2, test_mip_skip_sse2);
    RUN_ON(SEGCAST_ISA_AVX2, test_mip_skip_avx2);
    RUN_ON(SEGCAST_ISA_AVX512, test_mip_skip_avx512);
    RUN_ON(SEGCAST_ISA_SSE2, test_back_to_front_sse2);
    RUN_ON(SEGCAST_ISA_AVX2, test_back_to_front_avx2);
    RUN_ON(SEGCAST_ISA_AVX512, test_back_to_front_avx512);
    RUN_ON(SEGCAST_ISA_SSE2, test_coarse_groups_sse2);
    RUN_ON(SEGCAST_ISA_AVX2, test_coarse_groups_avx2);
    RUN_ON(SEGCAST_ISA_AVX512, test_coarse_groups_avx512);
    RUN_ON(SEGCAST_ISA_SSE2, test_btf_fixed_sse2);
    RUN_ON(SEGCAST_ISA_AVX2, test_btf_fixed_avx2);
    RUN_ON(SEGCAST_ISA_AVX512, test_btf_fixed_avx512);
    RUN_ON(SEGCAST_ISA_SSE2, test_btf_src_sse2);
    RUN_ON(SEGCAST_ISA_AVX2, test_btf_src_avx2);
    RUN_ON(SEGCAST_ISA_AVX512, test_btf_src_avx512);
    RUN_ON(SEGCAST_ISA_SSE2, test_blend_src_sse2);
    RUN_ON(SEGCAST_ISA_AVX2, test_blend_src_avx2);
    RUN_ON(SEGCAST_ISA_AVX512, test_blend_src_avx512);
    RUN(test_environment_override);
    RUN(test_settings_isa);
    int all = 1;
    for (size_t i = 0; i < sizeof simd_isas / sizeof simd_isas[0]; i++)
        all &= segcast_isa_supported(simd_isas[i]);
    if (all) SKIP(test_unsupported_isa, "every ISA is supported here: none to refuse");
    else RUN(test_unsupported_isa);
    segcast_context_destroy(ctx);
    return TEST_SUMMARY();
}
