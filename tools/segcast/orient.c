/*
 * orient.c -- the orientation of a voxel grid as the readers hand it on:
 * from a file's axis vectors to spacing and an orthonormal direction
 * (what segcast_volume_create_oriented accepts), and its three-letter code.
 *
 * Files store axis vectors in float or as decimal text, so an orthogonal
 * grid arrives orthogonal only to about 1e-7; the library wants the
 * direction orthonormal to 1e-4.  The polar decomposition gives the
 * rotation (or mirror) nearest to the normalised columns: it returns an
 * orthonormal direction unchanged (identity, flips and permutations stay
 * exact, so files that were drawn before are drawn bit for bit as before)
 * and is the least change to a sheared one (as nifti_clib's
 * nifti_mat44_to_quatern treats a sheared sform).
 */
#include "reader.h"

#include <math.h>
#include <string.h>

void cli_grid_identity(cli_volume_data *v)
{
    memset(v->origin, 0, sizeof v->origin);
    memset(v->direction, 0, sizeof v->direction);
    v->direction[0] = v->direction[4] = v->direction[8] = 1.0;
}

static double det3(const double m[9])
{
    return m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) +
           m[2] * (m[3] * m[7] - m[4] * m[6]);
}

/* The inverse transpose of m (det d != 0): the cofactor matrix over d. */
static void inverse_transpose(const double m[9], double d, double out[9])
{
    out[0] = (m[4] * m[8] - m[5] * m[7]) / d;
    out[1] = (m[5] * m[6] - m[3] * m[8]) / d;
    out[2] = (m[3] * m[7] - m[4] * m[6]) / d;
    out[3] = (m[2] * m[7] - m[1] * m[8]) / d;
    out[4] = (m[0] * m[8] - m[2] * m[6]) / d;
    out[5] = (m[1] * m[6] - m[0] * m[7]) / d;
    out[6] = (m[1] * m[5] - m[2] * m[4]) / d;
    out[7] = (m[2] * m[3] - m[0] * m[5]) / d;
    out[8] = (m[0] * m[4] - m[1] * m[3]) / d;
}

/* max |Q^T Q - I| */
static double orthogonality_error(const double q[9])
{
    double worst = 0.0;
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++) {
            double dot = 0.0;
            for (int r = 0; r < 3; r++) dot += q[3 * r + a] * q[3 * r + b];
            double e = fabs(dot - (a == b ? 1.0 : 0.0));
            if (e > worst) worst = e;
        }
    return worst;
}

int cli_grid_from_axes(const double m[9], double spacing[3], double direction[9],
                       int *sheared)
{
    double q[9];
    for (int c = 0; c < 3; c++) {
        double len2 = 0.0;
        for (int r = 0; r < 3; r++) len2 += m[3 * r + c] * m[3 * r + c];
        double len = sqrt(len2);
        if (!(len > 0.0) || !isfinite(len)) return -1;
        spacing[c] = len;
        for (int r = 0; r < 3; r++) q[3 * r + c] = m[3 * r + c] / len;
    }
    /* Unit columns: |det| is 1 when orthogonal, 0 when dependent. */
    if (!(fabs(det3(q)) > 1e-6)) return -1;
    *sheared = orthogonality_error(q) > 1e-4;
    /* Q <- (Q + Q^-T) / 2 converges quadratically to the polar factor; an
     * orthonormal Q is its own fixed point. */
    for (int it = 0; it < 100 && orthogonality_error(q) > 1e-15; it++) {
        double inv[9];
        inverse_transpose(q, det3(q), inv);
        for (int i = 0; i < 9; i++) q[i] = 0.5 * (q[i] + inv[i]);
    }
    memcpy(direction, q, sizeof q);
    return 0;
}

void cli_axis_codes(const double direction[9], char code[4])
{
    static const char pos[3] = {'R', 'A', 'S'}, neg[3] = {'L', 'P', 'I'};
    int row_used[3] = {0, 0, 0}, col_done[3] = {0, 0, 0};
    /* Greedy, largest component first: each index axis gets its own world
     * axis even for an oblique grid (ties: the lower index). */
    for (int n = 0; n < 3; n++) {
        int br = -1, bc = -1;
        double best = -1.0;
        for (int c = 0; c < 3; c++) {
            if (col_done[c]) continue;
            for (int r = 0; r < 3; r++) {
                if (row_used[r]) continue;
                double v = fabs(direction[3 * r + c]);
                if (v > best + 1e-12) {
                    best = v;
                    br = r;
                    bc = c;
                }
            }
        }
        row_used[br] = col_done[bc] = 1;
        code[bc] = direction[3 * br + bc] >= 0.0 ? pos[br] : neg[br];
    }
    code[3] = '\0';
}
