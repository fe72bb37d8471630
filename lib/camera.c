/*
 * camera.c -- look-at cameras in world coordinates (orthographic,
 * perspective, and the named-world-axis "looking" camera of the standard
 * scenes) and their orthonormal basis.
 *
 * The basis is the one of segcast.h ("Rays"): d = unit(center - eye), u =
 * the unit component of the given up orthogonal to d, r = d x u.  So the
 * standard anterior view, d = -y and u = +z, has its image right at
 * r = (-y) x (+z) = -x.
 */
#include "internal.h"

#include <math.h>
#include <string.h>

/* Below this sine of the angle between up and the view direction, up is
 * taken as parallel: the basis would be dominated by rounding. */
#define SC_MIN_UP_SINE 1e-9

static int all_finite(const double v[3])
{
    return isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]);
}

/* The Euclidean length, scaled first so that squares cannot overflow. */
static double length3(const double v[3])
{
    double m = fmax(fabs(v[0]), fmax(fabs(v[1]), fabs(v[2])));
    if (m == 0.0) return 0.0;
    double x = v[0] / m, y = v[1] / m, z = v[2] / m;
    return m * sqrt(x * x + y * y + z * z);
}

/* Validates eye, center, up and fills the basis of cam; shared by both
 * projections.  fn names the public caller in messages. */
static segcast_status make_basis(segcast_context *ctx, const char *fn,
                                 const double eye[3], const double center[3],
                                 const double up[3], segcast_camera *cam)
{
    if (!eye) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: eye: is NULL", fn);
    if (!center)
        return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: center: is NULL", fn);
    if (!up) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: up: is NULL", fn);
    if (!all_finite(eye) || !all_finite(center) || !all_finite(up))
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                       "%s: eye (%g, %g, %g), center (%g, %g, %g), up (%g, %g, %g): "
                       "must all be finite", fn, eye[0], eye[1], eye[2], center[0],
                       center[1], center[2], up[0], up[1], up[2]);
    double d[3] = {center[0] - eye[0], center[1] - eye[1], center[2] - eye[2]};
    if (!all_finite(d))
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                       "%s: center - eye: overflows (eye and center too far apart)", fn);
    double dlen = length3(d);
    if (dlen == 0.0)
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                       "%s: eye (%g, %g, %g): must differ from center", fn,
                       eye[0], eye[1], eye[2]);
    double ulen = length3(up);
    if (ulen == 0.0)
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT, "%s: up: is the zero vector", fn);
    for (int a = 0; a < 3; a++) d[a] /= dlen;
    double u[3] = {up[0] / ulen, up[1] / ulen, up[2] / ulen};
    double along = u[0] * d[0] + u[1] * d[1] + u[2] * d[2];
    for (int a = 0; a < 3; a++) u[a] -= along * d[a];
    double perp = length3(u); /* the sine of the angle between up and d */
    if (!(perp > SC_MIN_UP_SINE))
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                       "%s: up (%g, %g, %g): is parallel to center - eye", fn,
                       up[0], up[1], up[2]);
    for (int a = 0; a < 3; a++) u[a] /= perp;
    for (int a = 0; a < 3; a++) {
        cam->eye[a] = eye[a];
        cam->center[a] = center[a];
        cam->up_given[a] = up[a];
        cam->dir[a] = d[a];
        cam->up[a] = u[a];
    }
    /* r = d x u: unit, since d and u are orthonormal. */
    cam->right[0] = d[1] * u[2] - d[2] * u[1];
    cam->right[1] = d[2] * u[0] - d[0] * u[2];
    cam->right[2] = d[0] * u[1] - d[1] * u[0];
    return SEGCAST_OK;
}

static segcast_status camera_create(segcast_context *ctx, const char *fn,
                                    segcast_projection projection,
                                    const double eye[3], const double center[3],
                                    const double up[3], double param,
                                    segcast_camera **out)
{
    if (!out) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: out: is NULL", fn);
    *out = NULL;
    segcast_camera cam;
    memset(&cam, 0, sizeof cam);
    segcast_status st = make_basis(ctx, fn, eye, center, up, &cam);
    if (st != SEGCAST_OK) return st;
    if (projection == SEGCAST_ORTHOGRAPHIC) {
        if (!isfinite(param) || !(param > 0.0))
            return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                           "%s: view_height %g: must be finite and > 0", fn, param);
    } else if (!(param > 0.0) || !(param < 180.0)) { /* also rejects NaN */
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                       "%s: fov_degrees %g: must be in (0, 180)", fn, param);
    }
    cam.projection = projection;
    cam.param = param;
    segcast_camera *c = sc_malloc(sizeof *c);
    if (!c) return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY, "%s: camera: out of memory", fn);
    *c = cam;
    sc_clear(ctx);
    *out = c;
    return SEGCAST_OK;
}

segcast_status segcast_camera_create_orthographic(segcast_context *ctx,
    const double eye[3], const double center[3], const double up[3],
    double view_height, segcast_camera **out)
{
    return camera_create(ctx, "segcast_camera_create_orthographic", SEGCAST_ORTHOGRAPHIC,
                         eye, center, up, view_height, out);
}

segcast_status segcast_camera_create_perspective(segcast_context *ctx,
    const double eye[3], const double center[3], const double up[3],
    double fov_degrees, segcast_camera **out)
{
    return camera_create(ctx, "segcast_camera_create_perspective", SEGCAST_PERSPECTIVE,
                         eye, center, up, fov_degrees, out);
}

/* "+x" .. "-z" as a unit vector; 0 for any other string. */
static int parse_axis(const char *name, double v[3])
{
    v[0] = v[1] = v[2] = 0.0;
    if (strlen(name) != 2 || (name[0] != '+' && name[0] != '-')) return 0;
    int axis = name[1] == 'x' ? 0 : name[1] == 'y' ? 1 : name[1] == 'z' ? 2 : -1;
    if (axis < 0) return 0;
    v[axis] = name[0] == '+' ? 1.0 : -1.0;
    return 1;
}

segcast_status segcast_camera_create_looking(segcast_context *ctx,
    const segcast_volume *volume, const char *direction, const char *up,
    double view_height, segcast_camera **out)
{
    static const char fn[] = "segcast_camera_create_looking";
    if (!out) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: out: is NULL", fn);
    *out = NULL;
    if (!volume) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: volume: is NULL", fn);
    if (!direction)
        return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: direction: is NULL", fn);
    if (!up) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: up: is NULL", fn);
    double d[3], u[3];
    if (!parse_axis(direction, d))
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT, "%s: direction \"%.16s\": must "
                       "be one of \"+x\", \"-x\", \"+y\", \"-y\", \"+z\", \"-z\"", fn,
                       direction);
    if (!parse_axis(up, u))
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT, "%s: up \"%.16s\": must be one "
                       "of \"+x\", \"-x\", \"+y\", \"-y\", \"+z\", \"-z\"", fn, up);
    if (d[0] * u[0] + d[1] * u[1] + d[2] * u[2] != 0.0)
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                       "%s: up \"%s\": is parallel to direction \"%s\"", fn, up, direction);
    if (!isfinite(view_height) || !(view_height >= 0.0))
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                       "%s: view_height %g: must be finite and >= 0 (0 = fit the volume)",
                       fn, view_height);
    /* The named axes are world axes; the centre is the box's, moved into
     * the world (exactly 0.5 * extent for o = 0, D = I, as in 0.1). */
    double local_center[3], extent[3], center[3];
    for (int a = 0; a < 3; a++) {
        extent[a] = (double)(volume->dims[a] - 1) * volume->spacing[a];
        local_center[a] = 0.5 * extent[a];
    }
    sc_local_to_world(volume, local_center, center);
    double diagonal = length3(extent);
    /* A volume of zero extent (1 x 1 x 1) still needs a camera: distance
     * and view height 1 then. */
    double distance = diagonal > 0.0 ? diagonal : 1.0;
    if (view_height == 0.0) view_height = distance;
    /* One diagonal from the centre is outside the box, whose farthest
     * point is half a diagonal away. */
    double eye[3];
    for (int a = 0; a < 3; a++) eye[a] = center[a] - distance * d[a];
    return camera_create(ctx, fn, SEGCAST_ORTHOGRAPHIC, eye, center, u, view_height, out);
}

void segcast_camera_destroy(segcast_camera *camera)
{
    sc_free(camera);
}

segcast_status segcast_camera_info(const segcast_camera *camera,
    segcast_projection *projection, double eye[3], double center[3],
    double up[3], double *param)
{
    if (!camera) return SEGCAST_ERROR_NULL_ARGUMENT; /* no context for a message */
    if (projection) *projection = camera->projection;
    for (int a = 0; a < 3; a++) {
        if (eye) eye[a] = camera->eye[a];
        if (center) center[a] = camera->center[a];
        if (up) up[a] = camera->up_given[a];
    }
    if (param) *param = camera->param;
    return SEGCAST_OK;
}
