/*
 * shade.h -- gradient shading of one classified sample: Blinn-Phong with
 * vtkVolumeProperty's parameters, two-sided (normals flipped towards the
 * viewer), and the optional gradient-opacity factor (segcast.h, "Shading").
 *
 * C99 that OpenCL C also compiles (kernel/types.h): no libc but the math
 * functions both have, no pointers but to the caller's private values.  The
 * caller takes the gradient (central differences of the trilinear field, in
 * data units per voxel along the index axes) only for samples of non-zero
 * opacity, and hands it here with the ray's view vectors.
 */
#ifndef SC_KERNEL_SHADE_H
#define SC_KERNEL_SHADE_H

#include "kernel/job.h"

/* The lighting of one render, in the volume's frame (host: lib/lighting.c). */
typedef struct sc_shade {
    int shade;                /* Blinn-Phong on */
    int gradient_opacity;     /* opacity times min(1, |g| / g_ref) */
    sc_real ambient, diffuse, specular, specular_power;
    sc_real to_light[3];      /* L, unit, towards the light (the headlight:
                                 -d of the camera, the same for every ray) */
    sc_real inv_spacing[3];   /* index-axis gradient to world units */
    sc_real inv_g_ref;        /* 1 / g_ref, g_ref = (hi - lo) / 2 of the TF */
} sc_shade;

/* The lighting of a job as the kernels get it (kernel/job.h): the host
 * copies its sc_shade into these fields (render.c). */
SC_KINLINE void sc_shade_from_kjob(const sc_kjob *job, sc_shade *s)
{
    s->shade = job->shade;
    s->gradient_opacity = job->gradient_opacity;
    s->ambient = job->ambient;
    s->diffuse = job->diffuse;
    s->specular = job->specular;
    s->specular_power = job->specular_power;
    for (int a = 0; a < 3; a++) {
        s->to_light[a] = job->to_light[a];
        s->inv_spacing[a] = 1.0 / job->spacing[a];
    }
    s->inv_g_ref = job->inv_g_ref;
}

/* The vectors of one ray: V towards the eye and the half vector H. */
typedef struct sc_shade_ray {
    sc_real to_eye[3];
    sc_real halfway[3]; /* "half" is a type in OpenCL C */
} sc_shade_ray;

/* dir: the ray's unit direction in the volume's frame (not divided by the
 * spacing).  H = normalize(L + V), zero where L = -V (no highlight). */
SC_KINLINE void sc_shade_ray_setup(const sc_shade *s, const sc_real dir[3],
                                      sc_shade_ray *r)
{
    sc_real len2 = 0;
    for (int a = 0; a < 3; a++) {
        r->to_eye[a] = -dir[a];
        r->halfway[a] = s->to_light[a] + r->to_eye[a];
        len2 += r->halfway[a] * r->halfway[a];
    }
    sc_real inv = len2 > 0 ? 1 / sqrt(len2) : 0;
    for (int a = 0; a < 3; a++) r->halfway[a] *= inv;
}

/* Shades one sample of colour rgb (not premultiplied) and opacity alpha > 0
 * with gradient g (data units per voxel, index axes); returns the opacity,
 * rgb replaced by the lit colour:
 *   rgb' = min(1, (k_a + k_d max(N.L, 0)) rgb + k_s max(N.H, 0)^p),
 * the specular term only where N.L > 0, N flipped so that N.V >= 0. */
SC_KINLINE float sc_shade_sample(const sc_shade *s, const sc_shade_ray *r,
                                    const float g[3], float rgb[3], float alpha)
{
    if (s->gradient_opacity) {
        sc_real m = sqrt((sc_real)g[0] * g[0] + (sc_real)g[1] * g[1] +
                         (sc_real)g[2] * g[2]) * s->inv_g_ref;
        if (m < 1) alpha = (float)(alpha * m);
    }
    if (!s->shade) return alpha;
    sc_real n[3], len2 = 0, n_v = 0;
    for (int a = 0; a < 3; a++) {
        n[a] = (sc_real)g[a] * s->inv_spacing[a];
        len2 += n[a] * n[a];
        n_v += n[a] * r->to_eye[a];
    }
    sc_real diffuse = 0, specular = 0;
    if (len2 > 0) {
        /* Two-sided: the normal faces the viewer. */
        sc_real inv = (n_v < 0 ? -1 : 1) / sqrt(len2);
        sc_real n_l = 0, n_h = 0;
        for (int a = 0; a < 3; a++) {
            n_l += n[a] * inv * s->to_light[a];
            n_h += n[a] * inv * r->halfway[a];
        }
        if (n_l > 0) {
            diffuse = n_l;
            if (n_h > 0) specular = pow(n_h, s->specular_power);
        }
    }
    sc_real lit = s->ambient + s->diffuse * diffuse, add = s->specular * specular;
    for (int c = 0; c < 3; c++) {
        sc_real x = lit * rgb[c] + add;
        rgb[c] = x < 1 ? (float)x : 1.0f;
    }
    return alpha;
}

#endif /* SC_KERNEL_SHADE_H */
