/*
 * scenes.c -- the table of standard scenes (docs/scenes.md).
 *
 * Camera of every scene: orthographic, centred on the volume centre
 * ((nx-1)/2, (ny-1)/2, (nz-1)/2) * spacing in world coordinates, looking
 * along a named axis (segcast_camera_create_looking: the eye one box
 * diagonal from the centre), so that `segcast render --look L --up U
 * --view-height H` gives the very same image.
 *
 * ch2 scenes (docs/scenes.md): along -y with view-up +z, so the image's right
 * is -x and row 0 the top; view height 192 mm (VTK's parallel scale 96).
 * Phantoms (our choice): the same anterior view (-y, up +z), with the view
 * height fitting the cube's face plus 10 %, so that the whole phantom is
 * seen and nothing touches the border.  For the Shepp-Logan head z is the
 * long axis, so this is a coronal projection; Marschner-Lobb's rippled
 * surface (its preset: a soft step at the 0.5 isovalue) is seen edge-on,
 * where reconstruction and sampling-rate errors show in the ripples (seen
 * from above, -z, without shading it would be a flat colour).
 */
#include "scenes.h"
#include "cli.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

static const scene_def standard_scenes[] = {
    {"ch2-anterior", "Colin27 T1 MRI 181x217x181 uint8 1 mm, mri-soft",
     SCENE_CH2_PATH, NULL, 0, "mri-soft", "-y", "+z", 192.0, 512, 512},
    {"ch2better-anterior", "Colin27 T1 MRI 301x370x316 uint8 0.5 mm, mri-soft",
     SCENE_CH2BETTER_PATH, NULL, 0, "mri-soft", "-y", "+z", 192.0, 1024, 1024},
    {"shepp-logan-256", "3D Shepp-Logan head phantom 256^3 uint8",
     NULL, "shepp-logan", 256, "shepp-logan", "-y", "+z", 0.0, 512, 512},
    {"marschner-lobb-128", "Marschner-Lobb signal (alpha 0.25, f_M 6) 128^3 uint8",
     NULL, "marschner-lobb", 128, "marschner-lobb", "-y", "+z", 0.0, 512, 512},
    {"noise-256", "smooth value noise of little coherence 256^3 uint8",
     NULL, "noise", 256, "noise", "-y", "+z", 0.0, 512, 512},
};

#define SCENE_COUNT (sizeof standard_scenes / sizeof standard_scenes[0])

double scene_clock_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e3 + (double)ts.tv_nsec * 1e-6;
}

void scene_settings_default(segcast_settings *set)
{
    segcast_settings_default(set);
    /* Opaque black leaves RGB (and so every error figure) as over a
     * transparent background, and makes the PNGs look like the scenes'
     * definition, and like VTK's window. */
    set->background[0] = set->background[1] = set->background[2] = 0.0f;
    set->background[3] = 1.0f;
}

size_t scene_count(void) { return SCENE_COUNT; }

const scene_def *scene_at(size_t index)
{
    return index < SCENE_COUNT ? &standard_scenes[index] : NULL;
}

int scene_available(const scene_def *def)
{
    return def->volume_path == NULL || access(def->volume_path, R_OK) == 0;
}

const scene_def *scene_find(const char *name)
{
    if (strcmp(name, "default") == 0) {
        const scene_def *ch2 = scene_find("ch2-anterior");
        return scene_available(ch2) ? ch2 : scene_find("shepp-logan-256");
    }
    for (size_t i = 0; i < SCENE_COUNT; i++)
        if (strcmp(standard_scenes[i].name, name) == 0) return &standard_scenes[i];
    return NULL;
}

/* A phantom volume: generated into a buffer the volume copies. */
static int open_phantom(segcast_context *ctx, const scene_def *def,
                        segcast_volume **out, char *err, size_t errsize)
{
    size_t n = def->phantom_size;
    size_t bytes = n * n * n;
    uint8_t *voxels = malloc(bytes);
    if (!voxels) {
        snprintf(err, errsize, "%s: out of memory for %zu voxels", def->name, bytes);
        return -1;
    }
    size_t dims[3] = {n, n, n};
    double spacing[3] = {1.0, 1.0, 1.0};
    segcast_status st = segcast_phantom(ctx, def->phantom, n, voxels, bytes);
    if (st == SEGCAST_OK)
        st = segcast_volume_create(ctx, voxels, SEGCAST_UINT8, dims, spacing,
                                   SEGCAST_VOLUME_COPY, out);
    free(voxels);
    if (st != SEGCAST_OK) {
        snprintf(err, errsize, "%s: %s", def->name, segcast_last_error(ctx));
        return -1;
    }
    return 0;
}

int scene_open(segcast_context *ctx, const scene_def *def, uint32_t width,
               uint32_t height, scene *out, char *err, size_t errsize)
{
    memset(out, 0, sizeof *out);
    out->def = def;
    out->width = width ? width : def->width;
    out->height = height ? height : def->height;
    double t0 = scene_clock_ms();

    if (def->volume_path) {
        char why[512];
        if (cli_load_volume(ctx, def->volume_path, &out->volume, why, sizeof why) != 0) {
            snprintf(err, errsize, "%s: %s", def->name, why);
            return -1;
        }
    } else if (open_phantom(ctx, def, &out->volume, err, errsize) != 0) {
        return -1;
    }

    segcast_status st = segcast_tf_create_preset(ctx, def->tf_preset, &out->tf);
    if (st == SEGCAST_OK) {
        out->view_height = def->view_height;
        if (out->view_height <= 0.0) {
            /* Fit the largest extent of the volume (the face of the cube
             * the camera sees), plus a 10 % margin. */
            size_t dims[3];
            double spacing[3], extent = 0.0;
            segcast_volume_info(out->volume, dims, spacing, NULL, NULL, NULL);
            for (int a = 0; a < 3; a++) {
                double e = (double)(dims[a] - 1) * spacing[a];
                if (e > extent) extent = e;
            }
            out->view_height = 1.1 * extent;
        }
        st = segcast_camera_create_looking(ctx, out->volume, def->look, def->up,
                                           out->view_height, &out->camera);
    }
    if (st != SEGCAST_OK) {
        snprintf(err, errsize, "%s: %s", def->name, segcast_last_error(ctx));
        scene_close(out);
        return -1;
    }
    out->load_ms = scene_clock_ms() - t0;
    return 0;
}

void scene_close(scene *s)
{
    segcast_camera_destroy(s->camera);
    segcast_tf_release(s->tf);
    segcast_volume_release(s->volume);
    s->camera = NULL;
    s->tf = NULL;
    s->volume = NULL;
}
