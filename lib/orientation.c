/*
 * orientation.c -- a volume's place in the world: the check and polar
 * factor of its direction matrix, and the rigid moves between the world and
 * the volume's local frame l = D^T (w - o) that the renderer and the named
 * cameras use (segcast.h, "World coordinates").
 *
 * Matrices are row-major 3x3, m[3 * r + c]; column c of a direction matrix
 * is the world direction of index axis c.
 */
#include "internal.h"

#include <float.h>
#include <math.h>
#include <string.h>

/* What "orthonormal to rounding" means: max |D^T D - I| within a few ulps
 * of 1.  Such a D is kept as given. */
#define SC_ORTHONORMAL_ROUNDING (8.0 * DBL_EPSILON)

/* max |A^T A - I| over the nine entries. */
static double orthonormality_error(const double a[9])
{
    double worst = 0.0;
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            double dot = a[r] * a[c] + a[3 + r] * a[3 + c] + a[6 + r] * a[6 + c];
            double e = fabs(dot - (r == c ? 1.0 : 0.0));
            if (e > worst) worst = e;
        }
    return worst;
}

/* One Newton-Schulz step towards the polar factor, X <- X (3I - X^T X) / 2.
 * It converges quadratically when max |X^T X - I| is well below 1 (here
 * <= 1e-4: three steps reach rounding) and keeps the sign of det X: a
 * rotation stays a rotation, a mirror a mirror.  Its limit is the polar
 * factor, the orthonormal matrix nearest to X (Higham, "Functions of
 * Matrices", 2008, section 8.3). */
static void newton_schulz_step(double x[9])
{
    double m[9], y[9];
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            double dot = x[r] * x[c] + x[3 + r] * x[3 + c] + x[6 + r] * x[6 + c];
            m[3 * r + c] = (r == c ? 3.0 : 0.0) - dot;
        }
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            y[3 * r + c] = (x[3 * r] * m[c] + x[3 * r + 1] * m[3 + c] +
                            x[3 * r + 2] * m[6 + c]) * 0.5;
    memcpy(x, y, sizeof y);
}

segcast_status sc_direction_prepare(segcast_context *ctx, const char *fn,
                                    const double direction[9], double out[9])
{
    for (int e = 0; e < 9; e++)
        if (!isfinite(direction[e]))
            return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                           "%s: direction[%d] %g: must be finite", fn, e, direction[e]);
    double error = orthonormality_error(direction);
    if (!(error <= SEGCAST_DIRECTION_TOLERANCE))
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                       "%s: direction (%g %g %g; %g %g %g; %g %g %g): must be orthonormal "
                       "within %g (max |D^T D - I| is %.3g): a rotation, possibly with a "
                       "mirror, without scale or shear (spacing holds the scale)", fn,
                       direction[0], direction[1], direction[2], direction[3], direction[4],
                       direction[5], direction[6], direction[7], direction[8],
                       SEGCAST_DIRECTION_TOLERANCE, error);
    memcpy(out, direction, 9 * sizeof *out);
    /* From 1e-4, quadratic convergence passes 1e-8 and 1e-16: three steps;
     * six bound the loop whatever rounding does near the end. */
    for (int step = 0; step < 6 && orthonormality_error(out) > SC_ORTHONORMAL_ROUNDING; step++)
        newton_schulz_step(out);
    return SEGCAST_OK;
}

/* l = D^T v, skipping zero entries so that permutations and flips move
 * coordinates exactly (no 0 * x terms, no signed zeros from them). */
static void transpose_times(const double d[9], const double v[3], double l[3])
{
    for (int r = 0; r < 3; r++) {
        double sum = 0.0;
        int any = 0;
        for (int c = 0; c < 3; c++) {
            double m = d[3 * c + r];
            if (m == 0.0) continue;
            sum = any ? sum + m * v[c] : m * v[c];
            any = 1;
        }
        l[r] = sum;
    }
}

void sc_local_to_world(const segcast_volume *v, const double local[3], double world[3])
{
    for (int r = 0; r < 3; r++) {
        double sum = v->origin[r];
        for (int c = 0; c < 3; c++) {
            double m = v->direction[3 * r + c];
            if (m != 0.0) sum += m * local[c];
        }
        world[r] = sum;
    }
}

void sc_camera_to_local(const segcast_volume *v, const segcast_camera *world,
                        segcast_camera *local)
{
    *local = *world;
    double rel[3];
    for (int a = 0; a < 3; a++) rel[a] = world->eye[a] - v->origin[a];
    transpose_times(v->direction, rel, local->eye);
    for (int a = 0; a < 3; a++) rel[a] = world->center[a] - v->origin[a];
    transpose_times(v->direction, rel, local->center);
    transpose_times(v->direction, world->up_given, local->up_given);
    /* The basis is moved, not rebuilt from dir and up: with a mirror the
     * local basis is left-handed, right' = D^T right = -(dir' x up'), and
     * that is what keeps the world's image. */
    transpose_times(v->direction, world->dir, local->dir);
    transpose_times(v->direction, world->up, local->up);
    transpose_times(v->direction, world->right, local->right);
}
