/*
 * scenes.h -- the standard scenes of docs/scenes.md as data.
 *
 * Every speed figure of the project names one of these scenes, so that
 * figures stay comparable across changes, backends and other renderers.  A
 * scene fixes the volume, the transfer function, the camera and the image
 * size; the steps are the same for all (standard, draft, reference).
 */
#ifndef SEGCAST_SCENES_H
#define SEGCAST_SCENES_H

#include "segcast.h"

#include <stddef.h>
#include <stdint.h>

/* Sample distances in voxels (segcast_settings.step). */
#define SCENE_STEP_STANDARD  0.5
#define SCENE_STEP_DRAFT     1.0
#define SCENE_STEP_REFERENCE (1.0 / 16.0) /* TRC at this step is the reference */

/* The file of the headline scenes (Debian package mricron-data). */
#define SCENE_CH2_PATH       "/usr/share/mricron/templates/ch2.nii.gz"
#define SCENE_CH2BETTER_PATH "/usr/share/mricron/templates/ch2better.nii.gz"

/* What defines a scene.  Exactly one of volume_path and phantom is set. */
typedef struct scene_def {
    const char *name;
    const char *description;
    const char *volume_path;  /* a NIfTI file read with cli_load_volume */
    const char *phantom;      /* a segcast_phantom name */
    size_t phantom_size;      /* voxels per side of the phantom cube */
    const char *tf_preset;    /* segcast_tf_create_preset name */
    const char *look, *up;    /* view direction and view-up as named axes */
    /* Orthographic view height in world units (mm for ch2); 0 = fit the
     * face of the volume facing the camera (a cube here) plus 10 %. */
    double view_height;
    uint32_t width, height;   /* the standard image size */
} scene_def;

/* A scene made ready to render. */
typedef struct scene {
    const scene_def *def;
    segcast_volume *volume;
    segcast_tf *tf;
    segcast_camera *camera;
    uint32_t width, height;   /* the standard size or the caller's override */
    double view_height;       /* the view height used (world units) */
    double load_ms;           /* reading or generating the volume, TF, camera */
} scene;

/* The number of standard scenes and scene i (0 .. count-1). */
size_t scene_count(void);
const scene_def *scene_at(size_t index);
/* The scene of this name; "default" is ch2-anterior when its file exists,
 * else shepp-logan-256.  NULL for an unknown name. */
const scene_def *scene_find(const char *name);
/* Whether the scene's input is here (a phantom always is). */
int scene_available(const scene_def *def);

/* Loads the volume and creates the TF and camera.  width/height 0 keep the
 * scene's standard size; other values give the same view at another
 * resolution.  0 on success; else a message "WHAT: why" in err. */
int scene_open(segcast_context *ctx, const scene_def *def, uint32_t width,
               uint32_t height, scene *out, char *err, size_t errsize);
/* Releases what scene_open created; a zeroed scene is a no-op. */
void scene_close(scene *s);

/* The settings of every scene: the library's defaults on an opaque black
 * background (docs/scenes.md). */
void scene_settings_default(segcast_settings *set);

/* Monotonic wall clock in milliseconds (for load and frame times). */
double scene_clock_ms(void);

#endif /* SEGCAST_SCENES_H */
