/* test_orientation.c -- volumes in world space (segcast.h, "World
 * coordinates"): origin and direction are checked, kept orthonormal and
 * queryable; identity volumes render exactly as in 0.1; moving volume and
 * camera together by one rigid motion (oblique rotations, mirrors) leaves the
 * image as it was; voxels stored with permuted or flipped axes and a
 * direction that undoes it render the original image; named cameras name
 * world axes; regions stay in index space; every CPU ISA and OpenCL agree
 * with the scalar path on oblique volumes (all of them consume the camera
 * moved into the volume's frame, job->camera). */
#include "check.h"
#include "golden_scene.h"
#include "internal.h"

#include <float.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846

#define W 40
#define H 36
#define FLOATS ((size_t)4 * W * H)

static segcast_context *ctx;
static segcast_tf *tf;
static uint8_t voxels[NX * NY * NZ]; /* the golden scenes' (golden_scene.h) */
static const size_t dims[3] = {NX, NY, NZ};
static const double spacing[3] = {1.0, 1.1, 1.3};

static segcast_volume *oriented(const uint8_t *data, const size_t d[3], const double s[3],
                                const double origin[3], const double direction[9])
{
    segcast_volume *v = NULL;
    segcast_status st = segcast_volume_create_oriented(ctx, data, SEGCAST_UINT8, d, s, origin,
                                                       direction, SEGCAST_VOLUME_COPY, &v);
    CHECK(st == SEGCAST_OK, "volume: %s", segcast_last_error(ctx));
    return v;
}

static void scalar_settings(segcast_settings *s, segcast_method method)
{
    segcast_settings_default(s);
    s->isa = SEGCAST_ISA_SCALAR;
    s->threads = 1;
    s->method = method;
    /* The exact mode, the default of 0.1 whose images are compared. */
    s->early_stop = 1.0;
}

/* Renders into img (FLOATS); 0 on failure (reported). */
static int render(const segcast_volume *v, const segcast_camera *cam, const segcast_settings *s,
                  float *img, segcast_stats *stats)
{
    if (!v || !cam) return 0;
    segcast_status st = segcast_render(ctx, v, tf, cam, s, W, H, img, FLOATS, stats);
    CHECK(st == SEGCAST_OK, "render: %s", segcast_last_error(ctx));
    return st == SEGCAST_OK;
}

static double max_difference(const float *a, const float *b, double *max_alpha)
{
    double worst = 0.0, alpha = 0.0;
    for (size_t i = 0; i < FLOATS; i++) {
        double d = fabs((double)a[i] - (double)b[i]);
        if (!(d <= worst)) worst = d; /* NaN too */
        if (i % 4 == 3 && a[i] > alpha) alpha = a[i];
    }
    if (max_alpha) *max_alpha = alpha;
    return worst;
}

/* p -> R p + t for points, R v for vectors. */
static void move_point(const double r[9], const double t[3], const double p[3], double out[3])
{
    for (int a = 0; a < 3; a++)
        out[a] = t[a] + r[3 * a] * p[0] + r[3 * a + 1] * p[1] + r[3 * a + 2] * p[2];
}

static void move_vector(const double r[9], const double v[3], double out[3])
{
    static const double zero[3] = {0, 0, 0};
    move_point(r, zero, v, out);
}

/* The rotation by `degrees` about the unit axis (Rodrigues). */
static void rotation(const double axis[3], double degrees, double r[9])
{
    double n = sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]);
    double x = axis[0] / n, y = axis[1] / n, z = axis[2] / n;
    double c = cos(degrees * PI / 180.0), s = sin(degrees * PI / 180.0), k = 1.0 - c;
    double m[9] = {c + x * x * k,     x * y * k - z * s, x * z * k + y * s,
                   y * x * k + z * s, c + y * y * k,     y * z * k - x * s,
                   z * x * k - y * s, z * y * k + x * s, c + z * z * k};
    memcpy(r, m, sizeof m);
}

/* --- Identity volumes: the images of 0.1 ---------------------------------- */

/* FNV-1a of 40 x 36 scalar renders of the named cameras below, taken with
 * segcast 0.1 (commit 2b1fe6d, before volumes had an orientation). */
static const struct {
    const char *direction, *up;
    double height;
    uint64_t checksum;
} views_0_1[] = {
    {"-y", "+z", 0.0, 0x38dbad2ca81b9ab3u},  {"+x", "+z", 0.0, 0xc0eef6018f47d65bu},
    {"-z", "+y", 0.0, 0x73931cc91cd474fau},  {"+y", "-x", 20.0, 0x076eeb14fb3cf32du},
    {"-x", "-y", 0.0, 0x560c6b4279fd765eu},  {"+z", "+x", 0.0, 0x84fd18f9a58cdb74u},
};

static void test_identity_renders_as_in_0_1(void)
{
    static const double identity[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    static const double zero[3] = {0, 0, 0};
    segcast_volume *plain = NULL;
    CHECK_STATUS(segcast_volume_create(ctx, voxels, SEGCAST_UINT8, dims, spacing,
                                       SEGCAST_VOLUME_COPY, &plain), SEGCAST_OK);
    segcast_volume *nulls = oriented(voxels, dims, spacing, NULL, NULL);
    segcast_volume *explicit_identity = oriented(voxels, dims, spacing, zero, identity);
    const segcast_volume *volumes[3] = {plain, nulls, explicit_identity};
    static float img[FLOATS];
    for (size_t i = 0; i < sizeof views_0_1 / sizeof views_0_1[0]; i++) {
        for (int which = 0; which < 3; which++) {
            segcast_camera *cam = NULL;
            CHECK_STATUS(segcast_camera_create_looking(ctx, volumes[which],
                                                       views_0_1[i].direction, views_0_1[i].up,
                                                       views_0_1[i].height, &cam), SEGCAST_OK);
            segcast_settings s;
            scalar_settings(&s, i % 2 ? SEGCAST_TRC : SEGCAST_SRC);
            double alpha = 0.0;
            if (render(volumes[which], cam, &s, img, NULL)) {
                max_difference(img, img, &alpha);
                uint64_t sum = fnv1a64(img, sizeof img);
                CHECK(sum == views_0_1[i].checksum, "volume %d, looking %s up %s: checksum "
                      "0x%016llx, 0.1 gave 0x%016llx", which, views_0_1[i].direction,
                      views_0_1[i].up, (unsigned long long)sum,
                      (unsigned long long)views_0_1[i].checksum);
                CHECK(alpha > 0.3, "looking %s: nothing visible", views_0_1[i].direction);
            }
            segcast_camera_destroy(cam);
        }
    }
    for (int which = 0; which < 3; which++) segcast_volume_release((segcast_volume *)volumes[which]);
}

/* --- Arguments and queries ------------------------------------------------ */

static void check_refused(const double origin[3], const double direction[9],
                          const char *needle, const char *what)
{
    segcast_volume *v = (segcast_volume *)1;
    CHECK_STATUS(segcast_volume_create_oriented(ctx, voxels, SEGCAST_UINT8, dims, spacing,
                                                origin, direction, SEGCAST_VOLUME_COPY, &v),
                 SEGCAST_ERROR_INVALID_ARGUMENT);
    CHECK(v == NULL, "%s: *out not NULL after failure", what);
    const char *msg = segcast_last_error(ctx);
    CHECK(strstr(msg, "segcast_volume_create_oriented: ") == msg && strstr(msg, needle) &&
              !strchr(msg, '\n'),
          "%s: message \"%s\" lacks \"%s\"", what, msg, needle);
}

static void test_arguments(void)
{
    double d[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    d[4] = NAN;
    check_refused(NULL, d, "direction[4] nan: must be finite", "NaN entry");
    d[4] = 1.0;
    d[1] = 1e-3; /* shear */
    check_refused(NULL, d, "must be orthonormal within 0.0001", "shear 1e-3");
    d[1] = 0.0;
    d[8] = 2.0; /* scale belongs in spacing */
    check_refused(NULL, d, "(spacing holds the scale)", "scale 2");
    d[8] = 1.0 + 2e-4; /* |D^T D - I| = 4e-4 */
    check_refused(NULL, d, "max |D^T D - I| is 0.0004", "just beyond the tolerance");
    d[8] = 0.0;
    check_refused(NULL, d, "orthonormal", "singular");
    d[8] = 1.0;
    const double inf_origin[3] = {0, INFINITY, 0};
    check_refused(inf_origin, d, "origin[1] inf: must be finite", "infinite origin");
    /* Finite origin and spacing, but the far corner's world y overflows. */
    const double far[3] = {0, 1.7e308, 0}, huge[3] = {1.0, 1e307, 1.0};
    segcast_volume *v = (segcast_volume *)1;
    CHECK_STATUS(segcast_volume_create_oriented(ctx, voxels, SEGCAST_UINT8, dims, huge, far, d,
                                                SEGCAST_VOLUME_COPY, &v),
                 SEGCAST_ERROR_INVALID_ARGUMENT);
    CHECK(v == NULL && strstr(segcast_last_error(ctx), "the box's world coordinates overflow"),
          "message \"%s\"", segcast_last_error(ctx));
    /* The old checks come first and keep their messages. */
    const size_t zero_dims[3] = {0, 1, 1};
    CHECK_STATUS(segcast_volume_create_oriented(ctx, voxels, SEGCAST_UINT8, zero_dims, spacing,
                                                NULL, NULL, SEGCAST_VOLUME_COPY, &v),
                 SEGCAST_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(segcast_last_error(ctx), "segcast_volume_create_oriented: dims[0] 0"),
          "message \"%s\"", segcast_last_error(ctx));
    CHECK_STATUS(segcast_volume_create_oriented(ctx, voxels, SEGCAST_UINT8, dims, spacing,
                                                NULL, NULL, SEGCAST_VOLUME_COPY, NULL),
                 SEGCAST_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(segcast_volume_orientation(NULL, NULL, NULL), SEGCAST_ERROR_NULL_ARGUMENT);

    /* A mirror (det -1) is a valid direction; origin and direction come back. */
    const double mirror[9] = {0, 1, 0, 1, 0, 0, 0, 0, -1};
    const double origin[3] = {-90.5, 126.25, -72.0};
    v = oriented(voxels, dims, spacing, origin, mirror);
    double o[3], m[9];
    CHECK_STATUS(segcast_volume_orientation(v, o, m), SEGCAST_OK);
    CHECK(memcmp(o, origin, sizeof o) == 0, "origin not kept");
    CHECK(memcmp(m, mirror, sizeof m) == 0, "a permutation with a mirror not kept bit for bit");
    CHECK_STATUS(segcast_volume_orientation(v, NULL, NULL), SEGCAST_OK);
    segcast_volume_release(v);
    v = oriented(voxels, dims, spacing, NULL, NULL);
    CHECK_STATUS(segcast_volume_orientation(v, o, m), SEGCAST_OK);
    CHECK(o[0] == 0 && o[1] == 0 && o[2] == 0 && m[0] == 1 && m[4] == 1 && m[8] == 1 &&
              m[1] == 0 && m[2] == 0 && m[3] == 0 && m[5] == 0 && m[6] == 0 && m[7] == 0,
          "NULL origin and direction are not 0 and I");
    segcast_volume_release(v);
}

/* --- Directions orthonormal only to 1e-5 ----------------------------------- */

static double orthonormality(const double a[9])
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

static double det3(const double a[9])
{
    return a[0] * (a[4] * a[8] - a[5] * a[7]) - a[1] * (a[3] * a[8] - a[5] * a[6]) +
           a[2] * (a[3] * a[7] - a[4] * a[6]);
}

/* The renderer moves cameras with D^T, which is only rigid when D is
 * orthonormal: the volume keeps the nearest orthonormal matrix.  A rotation
 * computed in double is kept bit for bit; one disturbed by 1e-5 (as a
 * float32 NIfTI sform or a printed NRRD matrix is) is repaired to rounding,
 * moves by about 1e-5, keeps its determinant's sign, and renders like the
 * exact rotation within what a 1e-5 move of the geometry can change. */
static void test_nearly_orthonormal_directions(void)
{
    static const double axis[3] = {1.0, 2.0, 0.5};
    double r[9];
    rotation(axis, 30.0, r);
    segcast_volume *exact = oriented(voxels, dims, spacing, NULL, r);
    double kept[9];
    if (exact) {
        segcast_volume_orientation(exact, NULL, kept);
        CHECK(memcmp(kept, r, sizeof kept) == 0,
              "a rotation orthonormal to rounding (%.3g) was changed", orthonormality(r));
    }
    /* Disturb every entry by up to 1e-5, and a mirror of it too. */
    for (int mirrored = 0; mirrored < 2; mirrored++) {
        double given[9], exact_m[9];
        for (int e = 0; e < 9; e++) {
            exact_m[e] = mirrored && e % 3 == 1 ? -r[e] : r[e];
            given[e] = exact_m[e] + 1e-5 * (double)((e * 7) % 5 - 2) / 2.0;
        }
        CHECK(orthonormality(given) > 5e-6, "the disturbance is too small: %.3g",
              orthonormality(given));
        segcast_volume *v = oriented(voxels, dims, spacing, NULL, given);
        if (!v) continue;
        segcast_volume_orientation(v, NULL, kept);
        double moved = 0.0;
        for (int e = 0; e < 9; e++) moved = fmax(moved, fabs(kept[e] - given[e]));
        CHECK(orthonormality(kept) <= 8.0 * DBL_EPSILON, "mirror %d: kept matrix is "
              "orthonormal only to %.3g", mirrored, orthonormality(kept));
        CHECK(moved <= 2e-5, "mirror %d: the matrix moved by %.3g", mirrored, moved);
        CHECK((det3(kept) > 0) == !mirrored, "mirror %d: det %g", mirrored, det3(kept));

        /* Rendered with the camera moved by the exact matrix: the image is
         * close to the exact volume's.  A 1e-5 turn moves the sample points
         * by at most 1e-5 * 40 = 4e-4 voxels, so values by 0.1 of 255 at the
         * sharpest edge (the shell, 118 to ~40 within a voxel), and colour
         * by about 1e-3 (measured: 6e-5); a transform that ignored the
         * direction errs by more than 0.3. */
        segcast_volume *ref = oriented(voxels, dims, spacing, NULL, exact_m);
        segcast_camera *cam = NULL;
        CHECK_STATUS(segcast_camera_create_looking(ctx, ref, "-y", "+z", 0.0, &cam), SEGCAST_OK);
        segcast_settings s;
        scalar_settings(&s, SEGCAST_TRC);
        static float a[FLOATS], b[FLOATS];
        if (render(ref, cam, &s, a, NULL) && render(v, cam, &s, b, NULL)) {
            double alpha, d = max_difference(a, b, &alpha);
            CHECK(d <= 1e-3, "mirror %d: images differ by %g", mirrored, d);
            CHECK(alpha > 0.3, "mirror %d: nothing visible", mirrored);
        }
        segcast_camera_destroy(cam);
        segcast_volume_release(ref);
        segcast_volume_release(v);
    }
    segcast_volume_release(exact);
}

/* --- Rigid motions: oblique rotations and mirrors --------------------------- */

/* Volume and camera moved by the same rigid motion (R, t) see what the
 * identity volume sees through the original camera, mirrored left to right
 * when R is a mirror (cameras stay right-handed: right = d x u, so a mirror
 * of the whole scene mirrors the picture).  The transform back is
 * D^T (p - t), so positions agree to rounding of a few ulps of the
 * coordinates; trilinear weights are float32 (24 bits), so almost every
 * sample value is identical and the image agrees to float rounding
 * (measured here: bit-identical, with equal sample counts). */
static void check_motion(const double r[9], const double t[3], segcast_projection projection,
                         segcast_method method, const char *what)
{
    static const double eye[3] = {-14.0, 47.0, 25.0}, center[3] = {11.5, 10.45, 11.05};
    static const double up[3] = {0.1, 0.2, 1.0};
    double eye2[3], center2[3], up2[3];
    move_point(r, t, eye, eye2);
    move_point(r, t, center, center2);
    move_vector(r, up, up2);
    segcast_camera *cam = NULL, *cam2 = NULL;
    if (projection == SEGCAST_PERSPECTIVE) {
        segcast_camera_create_perspective(ctx, eye, center, up, 38.0, &cam);
        segcast_camera_create_perspective(ctx, eye2, center2, up2, 38.0, &cam2);
    } else {
        segcast_camera_create_orthographic(ctx, eye, center, up, 30.0, &cam);
        segcast_camera_create_orthographic(ctx, eye2, center2, up2, 30.0, &cam2);
    }
    segcast_volume *plain = oriented(voxels, dims, spacing, NULL, NULL);
    segcast_volume *moved = oriented(voxels, dims, spacing, t, r);
    segcast_settings s;
    scalar_settings(&s, method);
    static float a[FLOATS], b[FLOATS], c[FLOATS];
    segcast_stats sa = SEGCAST_STATS_INIT, sb = SEGCAST_STATS_INIT;
    if (render(plain, cam, &s, a, &sa) && render(moved, cam2, &s, b, &sb)) {
        if (det3(r) < 0) /* compare with a mirrored left to right */
            for (int y = 0; y < H; y++)
                for (int x = 0; x < W / 2; x++)
                    for (int ch = 0; ch < 4; ch++) {
                        float *p = &a[4 * (y * W + x) + ch], *q = &a[4 * (y * W + W - 1 - x) + ch];
                        float keep = *p;
                        *p = *q;
                        *q = keep;
                    }
        double alpha, d = max_difference(a, b, &alpha);
        CHECK(d <= 1e-6, "%s: moved volume and camera differ by %g", what, d);
        CHECK(alpha > 0.3, "%s: nothing visible", what);
        /* A lattice point on a face may fall on either side of it. */
        CHECK(llabs((long long)sa.samples - (long long)sb.samples) <= (long long)(sa.rays / 50),
              "%s: samples %llu vs %llu", what, (unsigned long long)sa.samples,
              (unsigned long long)sb.samples);
        /* The test can fail: the moved volume seen by the unmoved camera
         * is another picture. */
        if (render(moved, cam, &s, c, NULL))
            CHECK(max_difference(a, c, NULL) > 0.1, "%s: the motion changes nothing", what);
    }
    segcast_volume_release(plain);
    segcast_volume_release(moved);
    segcast_camera_destroy(cam);
    segcast_camera_destroy(cam2);
}

static void test_oblique_rigid_motions(void)
{
    double r[9];
    static const double z_axis[3] = {0, 0, 1}, tilted[3] = {1.0, -2.0, 0.7};
    static const double t[3] = {-35.25, 12.5, 101.0};
    rotation(z_axis, 30.0, r);
    check_motion(r, t, SEGCAST_ORTHOGRAPHIC, SEGCAST_TRC, "30 degrees about z, ortho TRC");
    check_motion(r, t, SEGCAST_PERSPECTIVE, SEGCAST_SRC, "30 degrees about z, persp SRC");
    rotation(tilted, 30.0, r);
    check_motion(r, t, SEGCAST_PERSPECTIVE, SEGCAST_TRC, "30 degrees about (1,-2,0.7), TRC");
    check_motion(r, t, SEGCAST_ORTHOGRAPHIC, SEGCAST_SRC_FIXED, "30 degrees tilted, fixed");
    /* A mirror: the same rotation after negating world x. */
    for (int c = 0; c < 3; c++) r[c] = -r[c];
    check_motion(r, t, SEGCAST_ORTHOGRAPHIC, SEGCAST_TRC, "rotation with a mirror, TRC");
    check_motion(r, t, SEGCAST_PERSPECTIVE, SEGCAST_SRC, "rotation with a mirror, SRC");
}

/* --- Stored with permuted or flipped axes ----------------------------------- */

/* The voxels re-stored so that new index axis c runs along old axis
 * perm[c], reversed where flip[c]: new (i0, i1, i2) holds old voxel q with
 * q[perm[c]] = flip[c] ? n - 1 - i_c : i_c.  With direction column c =
 * sign * e_perm[c] and an origin at the old position of new voxel 0, the
 * volume covers the same world points with the same values. */
static segcast_volume *restored(const int perm[3], const int flip[3])
{
    size_t nd[3];
    double ns[3], d[9] = {0}, o[3] = {0, 0, 0};
    for (int c = 0; c < 3; c++) {
        nd[c] = dims[perm[c]];
        ns[c] = spacing[perm[c]];
        d[3 * perm[c] + c] = flip[c] ? -1.0 : 1.0;
        if (flip[c]) o[perm[c]] = (double)(dims[perm[c]] - 1) * spacing[perm[c]];
    }
    uint8_t *data = malloc(sizeof voxels);
    if (!data) return NULL;
    for (size_t i2 = 0; i2 < nd[2]; i2++)
        for (size_t i1 = 0; i1 < nd[1]; i1++)
            for (size_t i0 = 0; i0 < nd[0]; i0++) {
                size_t in[3] = {i0, i1, i2}, q[3];
                for (int c = 0; c < 3; c++)
                    q[perm[c]] = flip[c] ? nd[c] - 1 - in[c] : in[c];
                data[i0 + nd[0] * (i1 + nd[1] * i2)] = voxels[q[0] + NX * (q[1] + NY * q[2])];
            }
    segcast_volume *v = oriented(data, nd, ns, o, d);
    free(data);
    return v;
}

/* Permutations alone: every position is the same number, axis by axis
 * (D^T moves coordinates exactly, skipping zero entries); what differs is
 * the order of the trilinear lerps (x, then y, then z in storage order),
 * so images agree to float rounding, not bit for bit.  Flips also round
 * the mirrored positions (n - 1) s - p and the weights 1 - w.  Measured:
 * at most 1.2e-7 (two float32 ulps of 1); the bound is four. */
static void test_permuted_and_flipped_storage(void)
{
    static const int perms[6][3] = {{0, 1, 2}, {1, 0, 2}, {2, 1, 0},
                                    {0, 2, 1}, {1, 2, 0}, {2, 0, 1}};
    static const int flips[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 1}, {1, 1, 1}};
    static const char *const views[3][2] = {{"-y", "+z"}, {"+x", "+z"}, {"-z", "-y"}};
    segcast_volume *plain = oriented(voxels, dims, spacing, NULL, NULL);
    static float a[FLOATS], b[FLOATS];
    int bit_identical = 0, compared = 0;
    for (int p = 0; p < 6; p++)
        for (int f = 0; f < 4; f++) {
            segcast_volume *v = restored(perms[p], flips[f]);
            if (!v) continue;
            for (int view = 0; view < 3; view++) {
                segcast_camera *ca = NULL, *cb = NULL;
                segcast_camera_create_looking(ctx, plain, views[view][0], views[view][1], 0.0,
                                              &ca);
                segcast_camera_create_looking(ctx, v, views[view][0], views[view][1], 0.0,
                                              &cb);
                /* Same world box: the named cameras coincide. */
                double ea[3], eb[3];
                segcast_camera_info(ca, NULL, ea, NULL, NULL, NULL);
                segcast_camera_info(cb, NULL, eb, NULL, NULL, NULL);
                CHECK(fabs(ea[0] - eb[0]) + fabs(ea[1] - eb[1]) + fabs(ea[2] - eb[2]) <= 1e-12,
                      "perm %d flip %d: eyes differ", p, f);
                segcast_settings s;
                scalar_settings(&s, view == 1 ? SEGCAST_TRC : SEGCAST_SRC);
                if (render(plain, ca, &s, a, NULL) && render(v, cb, &s, b, NULL)) {
                    double alpha, d = max_difference(a, b, &alpha);
                    compared++;
                    bit_identical += memcmp(a, b, sizeof a) == 0;
                    CHECK(d <= 4.0 * FLT_EPSILON, "perm (%d %d %d) flip (%d %d %d) looking %s: differ by %g",
                          perms[p][0], perms[p][1], perms[p][2], flips[f][0], flips[f][1],
                          flips[f][2], views[view][0], d);
                    CHECK(alpha > 0.3, "nothing visible");
                    if (p == 0 && f == 0)
                        CHECK(memcmp(a, b, sizeof a) == 0, "identity re-stored: not bit-equal");
                }
                segcast_camera_destroy(ca);
                segcast_camera_destroy(cb);
            }
            segcast_volume_release(v);
        }
    printf("     %d of %d permuted/flipped renders bit-identical\n", bit_identical, compared);
    segcast_volume_release(plain);
}

/* --- Named cameras name world axes ------------------------------------------ */

/* A blob at high world x, stored with x and z swapped and x reversed:
 * looking along world -y with +z up still shows it on the image's left
 * (right = d x u = -x), and the camera is centred on the world box. */
static void test_looking_names_world_axes(void)
{
    enum { N = 16 };
    static uint8_t blob[N * N * N];
    /* In storage: index axis 0 is world z, axis 2 is world -x. */
    for (int k = 1; k <= 4; k++) /* small k = high world x */
        for (int j = 5; j <= 10; j++)
            for (int i = 5; i <= 10; i++) blob[i + N * (j + N * k)] = 220;
    const size_t d3[3] = {N, N, N};
    const double s3[3] = {1.0, 1.0, 1.0};
    const double dir[9] = {0, 0, -1, 0, 1, 0, 1, 0, 0};
    const double origin[3] = {100.0, -20.0, 7.0};
    segcast_volume *v = oriented(blob, d3, s3, origin, dir);
    segcast_camera *cam = NULL;
    CHECK_STATUS(segcast_camera_create_looking(ctx, v, "-y", "+z", 0.0, &cam), SEGCAST_OK);
    if (!v || !cam) return;
    double center[3];
    segcast_camera_info(cam, NULL, NULL, center, NULL, NULL);
    /* World box: x in [100 - 15, 100], y in [-20, -5], z in [7, 22]. */
    CHECK(center[0] == 92.5 && center[1] == -12.5 && center[2] == 14.5,
          "centre (%g, %g, %g)", center[0], center[1], center[2]);
    segcast_settings s;
    scalar_settings(&s, SEGCAST_TRC);
    static float img[FLOATS];
    if (render(v, cam, &s, img, NULL)) {
        double sum = 0, sx = 0;
        for (int y = 0; y < H; y++)
            for (int x = 0; x < W; x++) {
                sum += img[4 * (y * W + x) + 3];
                sx += img[4 * (y * W + x) + 3] * x;
            }
        CHECK(sum > 1, "the blob is not visible");
        if (sum > 0) CHECK(sx / sum < 0.4 * W, "high world x at column %g: not on the left",
                           sx / sum);
    }
    segcast_camera_destroy(cam);
    segcast_volume_release(v);
}

/* --- Regions stay in index space ------------------------------------------- */

static void over(const float *front, const float *back, float *dst)
{
    for (size_t i = 0; i < FLOATS; i += 4)
        for (int c = 0; c < 4; c++) dst[i + c] = front[i + c] + (1.0f - front[i + 3]) * back[i + c];
}

static void test_regions_in_index_space(void)
{
    double r[9];
    static const double axis[3] = {0.3, 1.0, -0.4}, t[3] = {4.0, -2.0, 9.0};
    rotation(axis, 30.0, r);
    segcast_volume *v = oriented(voxels, dims, spacing, t, r);
    segcast_camera *cam = NULL;
    segcast_camera_create_looking(ctx, v, "+x", "+z", 0.0, &cam);
    segcast_settings s;
    scalar_settings(&s, SEGCAST_TRC);
    static float whole[FLOATS], lower[FLOATS], upper[FLOATS], sum[FLOATS];
    segcast_stats sw = SEGCAST_STATS_INIT, sl = SEGCAST_STATS_INIT, su = SEGCAST_STATS_INIT;
    int ok = render(v, cam, &s, whole, &sw);
    s.use_region = 1;
    for (int a = 0; a < 3; a++) {
        s.region_lo[a] = 0;
        s.region_hi[a] = dims[a] - 1;
    }
    s.region_hi[0] = 11;
    ok = ok && render(v, cam, &s, lower, &sl);
    s.region_lo[0] = 11;
    s.region_hi[0] = dims[0] - 1;
    ok = ok && render(v, cam, &s, upper, &su);
    if (ok) {
        CHECK(sl.samples + su.samples == sw.samples, "samples %llu + %llu != %llu",
              (unsigned long long)sl.samples, (unsigned long long)su.samples,
              (unsigned long long)sw.samples);
        CHECK(sl.samples > 0 && su.samples > 0, "an empty half");
        /* Looking along world +x, index axis 0 runs along world
         * (r[0], r[3], r[6]): its low half is in front when r[0] > 0. */
        if (r[0] > 0) over(lower, upper, sum);
        else over(upper, lower, sum);
        double alpha, d = max_difference(whole, sum, &alpha);
        CHECK(d <= 1e-6, "halves over each other differ from the whole by %g", d);
        CHECK(alpha > 0.3, "nothing visible");
    }
    segcast_camera_destroy(cam);
    segcast_volume_release(v);
}

/* --- Every backend consumes the moved camera -------------------------------- */

static void test_backends_agree_on_oblique(void)
{
    double r[9];
    static const double axis[3] = {1.0, 1.0, 0.2}, t[3] = {-3.0, 8.0, 1.5};
    rotation(axis, 30.0, r);
    for (int c = 0; c < 3; c++) r[3 + c] = -r[3 + c]; /* a mirror too */
    segcast_volume *v = oriented(voxels, dims, spacing, t, r);
    static const double eye[3] = {40.0, -30.0, 20.0}, up[3] = {0, 0, 1};
    double center[3];
    static const double mid[3] = {11.5, 10.45, 11.05};
    move_point(r, t, mid, center);
    segcast_camera *cam = NULL;
    segcast_camera_create_perspective(ctx, eye, center, up, 40.0, &cam);
    static const segcast_method methods[3] = {SEGCAST_TRC, SEGCAST_SRC, SEGCAST_SRC_FIXED};
    static float ref[FLOATS], img[FLOATS];
    for (int m = 0; m < 3; m++) {
        segcast_settings s;
        scalar_settings(&s, methods[m]);
        segcast_stats sref = SEGCAST_STATS_INIT;
        if (!render(v, cam, &s, ref, &sref)) continue;
        CHECK(sref.samples > 1000, "method %d: few samples (%llu)", m,
              (unsigned long long)sref.samples);
        for (segcast_isa isa = SEGCAST_ISA_SSE2; isa <= SEGCAST_ISA_AVX512; isa++) {
            if (!segcast_isa_supported(isa)) continue;
            s.isa = isa;
            s.threads = 2;
            /* The SIMD kernels' own bound against scalar (test_simd.c):
             * the same on oblique and mirrored volumes. */
            if (render(v, cam, &s, img, NULL)) {
                double d = max_difference(ref, img, NULL);
                CHECK(d <= 1e-5, "method %d: %s differs from scalar by %g", m,
                      segcast_isa_name(isa), d);
            }
        }
        size_t devices = 0;
        if (segcast_opencl_device_count(ctx, &devices) == SEGCAST_OK && devices > 0 &&
            !getenv("SEGCAST_OPENCL_FP32")) {
            s.backend = SEGCAST_BACKEND_OPENCL;
            segcast_status st = segcast_render(ctx, v, tf, cam, &s, W, H, img, FLOATS, NULL);
            CHECK(st == SEGCAST_OK, "opencl: %s", segcast_last_error(ctx));
            /* With cl_khr_fp64 the kernels are bit-exact with scalar; a
             * device without it (float positions) is only close. */
            if (st == SEGCAST_OK) {
                double d = max_difference(ref, img, NULL);
                CHECK(d <= 1e-3, "method %d: OpenCL differs from scalar by %g", m, d);
            }
        }
    }
    segcast_camera_destroy(cam);
    segcast_volume_release(v);
}

int main(void)
{
    make_voxels(voxels);
    if (segcast_context_create(&ctx) != SEGCAST_OK ||
        segcast_tf_create_preset(ctx, "mri-soft", &tf) != SEGCAST_OK) {
        printf("setup failed: %s\n", segcast_last_error(ctx));
        return 1;
    }
    RUN(test_identity_renders_as_in_0_1);
    RUN(test_arguments);
    RUN(test_nearly_orthonormal_directions);
    RUN(test_oblique_rigid_motions);
    RUN(test_permuted_and_flipped_storage);
    RUN(test_looking_names_world_axes);
    RUN(test_regions_in_index_space);
    RUN(test_backends_agree_on_oblique);
    segcast_tf_release(tf);
    segcast_context_destroy(ctx);
    return TEST_SUMMARY();
}
