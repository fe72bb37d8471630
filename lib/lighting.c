/*
 * lighting.c -- the lighting of one render (segcast.h, "Shading"): the
 * settings' Blinn-Phong parameters and light moved into the volume's frame,
 * where every backend works, for lib/kernel/shade.h.
 */
#include "internal.h"

#include <math.h>
#include <string.h>

void sc_lighting_setup(sc_render_job *job)
{
    const segcast_settings *s = job->settings;
    const segcast_volume *v = job->volume;
    sc_shade *sh = &job->shade;
    memset(sh, 0, sizeof *sh);
    sh->shade = s->shade != 0;
    sh->gradient_opacity = s->gradient_opacity != 0;
    job->lit = sh->shade || sh->gradient_opacity;
    sh->ambient = s->ambient;
    sh->diffuse = s->diffuse;
    sh->specular = s->specular;
    sh->specular_power = s->specular_power;
    /* The direction the light travels, in the volume's frame: the
     * headlight travels with the (local) camera; a world direction turns
     * with D^T, as the camera did (orientation.c). */
    double travel[3], len2 = 0.0;
    for (int a = 0; a < 3; a++) {
        if (!s->light_directional) {
            travel[a] = job->camera->dir[a];
        } else {
            travel[a] = 0.0;
            for (int r = 0; r < 3; r++) travel[a] += v->direction[3 * r + a] * s->light[r];
        }
        len2 += travel[a] * travel[a];
    }
    double len = sqrt(len2); /* > 0: validated (settings.c) */
    for (int a = 0; a < 3; a++) {
        sh->to_light[a] = -travel[a] / len;
        sh->inv_spacing[a] = 1.0 / v->spacing[a];
    }
    /* g_ref = (hi - lo) / 2: the central difference of a jump across the
     * whole TF domain between neighbouring voxels. */
    sh->inv_g_ref = 2.0 / (job->tf->hi - job->tf->lo);
}
