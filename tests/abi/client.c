/* client.c -- a program of the kind an application would have built
 * against segcast 0.1, for tests/cli/test_abi_gate.py.
 *
 * Compiled twice from this one source: with SEGCAST_HEADER "segcast-0.1.h"
 * (tests/abi, the 0.1 header, linked against a library exporting only the
 * 0.1 symbols @SEGCAST_0) and with "segcast.h" (the current header); both
 * then run against the current library.  It sets every 0.1 field of
 * segcast_settings away from its default, renders and composites, and
 * writes the default settings, the statistics and the image bytes to
 * argv[1]: the two files must be equal, byte for byte. */
#include SEGCAST_HEADER

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define N 48
#define W 40
#define H 32

static int fail(segcast_context *ctx, const char *what)
{
    fprintf(stderr, "client: %s: %s\n", what, segcast_last_error(ctx));
    return 1;
}

static void put_settings(FILE *f, const segcast_settings *s)
{
    fprintf(f, "method %d step %.17g S %.17g M %u G %.17g n %u rep %d stop %.17g\n",
            (int)s->method, s->step, s->similarity, (unsigned)s->max_length,
            s->gradient_similarity, (unsigned)s->fixed_length, (int)s->representative,
            s->early_stop);
    fprintf(f, "bg %.9g %.9g %.9g %.9g threads %u tile %u backend %d isa %d skip %d "
            "device %s region %d\n", s->background[0], s->background[1], s->background[2],
            s->background[3], (unsigned)s->threads, (unsigned)s->tile_size, (int)s->backend,
            (int)s->isa, s->empty_space_skipping, s->opencl_device ? "set" : "NULL",
            s->use_region);
}

static void put_stats(FILE *f, const segcast_stats *st)
{
    /* Everything but the times. */
    fprintf(f, "rays %llu samples %llu gradient %llu skipped %llu lookups %llu composites "
            "%llu terminated %llu backend %d isa %d threads %u device %s\n",
            (unsigned long long)st->rays, (unsigned long long)st->samples,
            (unsigned long long)st->gradient_samples, (unsigned long long)st->skipped_samples,
            (unsigned long long)st->tf_lookups, (unsigned long long)st->composites,
            (unsigned long long)st->terminated_rays, (int)st->backend, (int)st->isa,
            (unsigned)st->threads, st->device);
}

static segcast_stats new_stats(void)
{
#ifdef SEGCAST_STATS_INIT
    segcast_stats st = SEGCAST_STATS_INIT;
#else
    segcast_stats st;
    memset(&st, 0, sizeof st);
#endif
    return st;
}

int main(int argc, char **argv)
{
    if (argc != 2) return 2;
    FILE *f = fopen(argv[1], "wb");
    if (!f) return 2;
    segcast_context *ctx = NULL;
    segcast_volume *vol = NULL;
    segcast_tf *tf = NULL;
    segcast_camera *cam = NULL;
    static uint8_t voxels[N * N * N];
    static float image[4 * W * H];
    size_t dims[3] = {N, N, N};
    double spacing[3] = {1.0, 1.25, 0.75};
    if (segcast_context_create(&ctx) != SEGCAST_OK) return 1;
    if (segcast_phantom(ctx, "shepp-logan", N, voxels, sizeof voxels) != SEGCAST_OK ||
        segcast_volume_create(ctx, voxels, SEGCAST_UINT8, dims, spacing, SEGCAST_VOLUME_COPY,
                              &vol) != SEGCAST_OK ||
        segcast_tf_create_preset(ctx, "shepp-logan", &tf) != SEGCAST_OK ||
        segcast_camera_create_looking(ctx, vol, "-y", "+z", 0.0, &cam) != SEGCAST_OK)
        return fail(ctx, "setup");

    segcast_settings s;
    segcast_settings_default(&s);
    put_settings(f, &s);
    /* From here on the same settings whichever header: the default of
     * early_stop changed in 0.2 (the 0.1 entry point keeps 1). */
    s.early_stop = 1.0;

    /* Every 0.1 field away from its default. */
    segcast_settings all = s;
    all.method = SEGCAST_SRC;
    all.step = 0.7;
    all.similarity = 5.0;
    all.max_length = 4;
    all.gradient_similarity = 20.0;
    all.fixed_length = 5;
    all.representative = SEGCAST_REP_MEAN;
    all.early_stop = 0.97;
    all.background[0] = 0.1f;
    all.background[1] = 0.2f;
    all.background[2] = 0.3f;
    all.background[3] = 0.4f;
    all.threads = 3;
    all.tile_size = 8;
    all.backend = SEGCAST_BACKEND_CPU;
    all.isa = SEGCAST_ISA_SCALAR;
    all.empty_space_skipping = 0;
    all.use_region = 1;
    for (int a = 0; a < 3; a++) {
        all.region_lo[a] = (size_t)(3 + a);
        all.region_hi[a] = (size_t)(40 + a);
    }
    put_settings(f, &all);
    segcast_settings fixed = s;
    fixed.method = SEGCAST_SRC_FIXED;
    fixed.fixed_length = 5;
    const segcast_settings *runs[] = {&s, &all, &fixed};
    for (int r = 0; r < 3; r++) {
        segcast_stats st = new_stats();
        if (segcast_render(ctx, vol, tf, cam, runs[r], W, H, image, 4 * W * H, &st) !=
            SEGCAST_OK)
            return fail(ctx, "render");
        put_stats(f, &st);
        fwrite(image, sizeof image, 1, f);
    }

    /* The composer with the gradient criterion. */
    float samples[3 * 8], gradients[3 * 8], rgba[4 * 3];
    for (int i = 0; i < 3 * 8; i++) {
        samples[i] = (float)((i * 37) % 200);
        gradients[i] = (float)((i * 11) % 30);
    }
    segcast_stats st = new_stats();
    if (segcast_composite(ctx, tf, &all, samples, gradients, 3, 8, rgba, 12, &st) != SEGCAST_OK)
        return fail(ctx, "composite");
    put_stats(f, &st);
    fwrite(rgba, sizeof rgba, 1, f);

    segcast_camera_destroy(cam);
    segcast_tf_release(tf);
    segcast_volume_release(vol);
    segcast_context_destroy(ctx);
    return fclose(f) == 0 ? 0 : 1;
}
