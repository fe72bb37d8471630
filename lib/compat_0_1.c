/*
 * compat_0_1.c -- the entry points that programs built against the 0.1
 * header bind to (segcast_settings_default, segcast_render and
 * segcast_composite @SEGCAST_0, lib/segcast.map).
 *
 * The 0.1 segcast_settings and segcast_stats had no size field; their
 * layouts are frozen here, copied from tests/abi/segcast-0.1.h (the
 * tests compare the two member by member, and run a program built with
 * that header against this library).  Each entry point translates to the
 * current structs and calls the current function, so 0.1 programs get
 * exactly the current renderer: the same image bit for bit.
 */
#include "internal.h"

#include <string.h>

typedef struct sc_settings_0_1 {
    segcast_method method;
    double step;
    double similarity;
    uint32_t max_length;
    double gradient_similarity;
    uint32_t fixed_length;
    segcast_representative representative;
    double early_stop;
    float background[4];
    uint32_t threads;
    uint32_t tile_size;
    segcast_backend backend;
    segcast_isa isa;
    int empty_space_skipping;
    const char *opencl_device;
    int use_region;
    size_t region_lo[3];
    size_t region_hi[3];
} sc_settings_0_1;

typedef struct sc_stats_0_1 {
    uint64_t rays;
    uint64_t samples;
    uint64_t gradient_samples;
    uint64_t skipped_samples;
    uint64_t tf_lookups;
    uint64_t composites;
    uint64_t terminated_rays;
    double render_ms;
    double setup_ms;
    segcast_backend backend;
    segcast_isa isa;
    uint32_t threads;
    char device[128];
} sc_stats_0_1;

/* The compat symbols carry the old version; the linker script exports
 * them (segcast_* in SEGCAST_0) while these C names stay local.  The
 * static library has them too, harmlessly: nothing refers to them. */
#define SC_COMPAT(internal, public) __asm__(".symver " #internal ", " #public "@SEGCAST_0")
SC_COMPAT(sc_settings_default_0_1, segcast_settings_default);
SC_COMPAT(sc_render_0_1, segcast_render);
SC_COMPAT(sc_composite_0_1, segcast_composite);

SEGCAST_API void sc_settings_default_0_1(sc_settings_0_1 *old);
SEGCAST_API segcast_status sc_render_0_1(segcast_context *ctx,
    const segcast_volume *volume, const segcast_tf *tf,
    const segcast_camera *camera, const sc_settings_0_1 *settings,
    uint32_t width, uint32_t height, float *rgba, size_t rgba_floats,
    sc_stats_0_1 *stats);
SEGCAST_API segcast_status sc_composite_0_1(segcast_context *ctx,
    const segcast_tf *tf, const sc_settings_0_1 *settings,
    const float *samples, const float *gradients, size_t rays,
    size_t samples_per_ray, float *rgba, size_t rgba_floats, sc_stats_0_1 *stats);

static void settings_to_0_1(const segcast_settings *s, sc_settings_0_1 *old)
{
    old->method = s->method;
    old->step = s->step;
    old->similarity = s->similarity;
    old->max_length = s->max_length;
    old->gradient_similarity = s->gradient_similarity;
    old->fixed_length = s->fixed_length;
    old->representative = s->representative;
    old->early_stop = s->early_stop;
    memcpy(old->background, s->background, sizeof old->background);
    old->threads = s->threads;
    old->tile_size = s->tile_size;
    old->backend = s->backend;
    old->isa = s->isa;
    old->empty_space_skipping = s->empty_space_skipping;
    old->opencl_device = s->opencl_device;
    old->use_region = s->use_region;
    memcpy(old->region_lo, s->region_lo, sizeof old->region_lo);
    memcpy(old->region_hi, s->region_hi, sizeof old->region_hi);
}

/* The 0.1 fields; the newer ones keep their defaults (no progress). */
static void settings_from_0_1(const sc_settings_0_1 *old, segcast_settings *s)
{
    segcast_settings_default(s);
    s->method = old->method;
    s->step = old->step;
    s->similarity = old->similarity;
    s->max_length = old->max_length;
    s->gradient_similarity = old->gradient_similarity;
    s->fixed_length = old->fixed_length;
    s->representative = old->representative;
    s->early_stop = old->early_stop;
    memcpy(s->background, old->background, sizeof s->background);
    s->threads = old->threads;
    s->tile_size = old->tile_size;
    s->backend = old->backend;
    s->isa = old->isa;
    s->empty_space_skipping = old->empty_space_skipping;
    s->opencl_device = old->opencl_device;
    s->use_region = old->use_region;
    memcpy(s->region_lo, old->region_lo, sizeof s->region_lo);
    memcpy(s->region_hi, old->region_hi, sizeof s->region_hi);
}

static void stats_to_0_1(const segcast_stats *k, sc_stats_0_1 *old)
{
    old->rays = k->rays;
    old->samples = k->samples;
    old->gradient_samples = k->gradient_samples;
    old->skipped_samples = k->skipped_samples;
    old->tf_lookups = k->tf_lookups;
    old->composites = k->composites;
    old->terminated_rays = k->terminated_rays;
    old->render_ms = k->render_ms;
    old->setup_ms = k->setup_ms;
    old->backend = k->backend;
    old->isa = k->isa;
    old->threads = k->threads;
    memcpy(old->device, k->device, sizeof old->device);
}

void sc_settings_default_0_1(sc_settings_0_1 *old)
{
    if (!old) return;
    segcast_settings s;
    segcast_settings_default(&s);
    memset(old, 0, sizeof *old);
    settings_to_0_1(&s, old);
    /* 0.1's default: 0.2 made it 1 - 2^-9 (an error bound), which changes
     * pixels; a 0.1 program keeps rendering what it rendered. */
    old->early_stop = 1.0;
}

segcast_status sc_render_0_1(segcast_context *ctx,
    const segcast_volume *volume, const segcast_tf *tf,
    const segcast_camera *camera, const sc_settings_0_1 *settings,
    uint32_t width, uint32_t height, float *rgba, size_t rgba_floats,
    sc_stats_0_1 *stats)
{
    segcast_settings s;
    if (settings) settings_from_0_1(settings, &s);
    segcast_stats k = SEGCAST_STATS_INIT;
    segcast_status st = segcast_render(ctx, volume, tf, camera, settings ? &s : NULL, width,
                                       height, rgba, rgba_floats, stats ? &k : NULL);
    if (st == SEGCAST_OK && stats) stats_to_0_1(&k, stats);
    return st;
}

segcast_status sc_composite_0_1(segcast_context *ctx,
    const segcast_tf *tf, const sc_settings_0_1 *settings,
    const float *samples, const float *gradients, size_t rays,
    size_t samples_per_ray, float *rgba, size_t rgba_floats, sc_stats_0_1 *stats)
{
    segcast_settings s;
    if (settings) settings_from_0_1(settings, &s);
    segcast_stats k = SEGCAST_STATS_INIT;
    segcast_status st = segcast_composite(ctx, tf, settings ? &s : NULL, samples, gradients,
                                          rays, samples_per_ray, rgba, rgba_floats,
                                          stats ? &k : NULL);
    if (st == SEGCAST_OK && stats) stats_to_0_1(&k, stats);
    return st;
}
