/* test_region_faces.c -- the partition promise of settings->region on every
 * backend: two boxes that share a face take, ray for ray, exactly the
 * samples of the whole box between them (none twice, none lost), and their
 * images composited front to back (segcast_composite_over) are the whole
 * image within float rounding (segcast.h, settings->region), for TRC and
 * for fixed SRC on its lattice of segments (whose counts do not add up: a
 * segment across the face takes its one sample in both boxes).
 *
 * The rays are the hard ones: exactly on a shared face, a hair inside and
 * outside it, parallel to each axis (along the face and across it), on the
 * volume's own faces and edges at the same time, and perspective rays
 * through the face's edges and corners.  Every backend this machine has
 * runs them: the scalar renderer, each SIMD ISA the CPU supports, and
 * OpenCL in float (the default) and in double (PoCL in CI; skipped with
 * the reason where there is no platform, unless $CI is set).  Each exact
 * backend's counts must also be the scalar renderer's, since the lattice
 * ends are one definition (lib/kernel/ray.h).
 *
 * The case of issue 14: 8 x 32 x 8 uint8 of value 120, box A [0, 4) and
 * box B [4, 7] along x, orthographic eye (4, -10, 3.5) looking +y, 1 x 1,
 * step 0.5, no skipping: the ray lies on the face x = 4, so B takes all 63
 * samples and A none (OpenCL took 110 between them before). */
#include "check.h"
#include "segcast.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define NX 8
#define NY 32
#define NZ 8

static segcast_context *ctx;

#define OK(expr)                                                                   \
    do {                                                                           \
        segcast_status ok_s_ = (expr);                                             \
        CHECK(ok_s_ == SEGCAST_OK, "%s: %s", segcast_status_name(ok_s_),           \
              segcast_last_error(ctx));                                            \
    } while (0)

/* --- Backends ---------------------------------------------------------------- */

/* exact: images and counts are the scalar renderer's (the CPU paths'
 * lattice ends, OpenCL's double kernels); OpenCL's default float kernels
 * only partition, with float positions of their own. */
typedef struct backend {
    const char *name;
    segcast_backend backend;
    segcast_isa isa;
    int exact;
} backend;

static backend backends[6];
/* The context of the double OpenCL kernels ($SEGCAST_OPENCL_FP64 is read
 * when a context first opens its device). */
static segcast_context *ctx64;
static int backend_count;

static void find_backends(void)
{
    static const segcast_isa isas[4] = {SEGCAST_ISA_SCALAR, SEGCAST_ISA_SSE2,
                                        SEGCAST_ISA_AVX2, SEGCAST_ISA_AVX512};
    for (int i = 0; i < 4; i++) {
        if (!segcast_isa_supported(isas[i])) {
            printf("     (no %s on this CPU)\n", segcast_isa_name(isas[i]));
            continue;
        }
        backends[backend_count++] = (backend){segcast_isa_name(isas[i]),
                                              SEGCAST_BACKEND_CPU, isas[i], 1};
    }
    size_t devices = 0;
    segcast_status st = segcast_opencl_device_count(ctx, &devices);
    if (st == SEGCAST_OK && devices > 0) {
        backends[backend_count++] = (backend){"opencl float", SEGCAST_BACKEND_OPENCL,
                                              SEGCAST_ISA_AUTO, 0};
        backends[backend_count++] = (backend){"opencl fp64", SEGCAST_BACKEND_OPENCL,
                                              SEGCAST_ISA_AUTO, 1};
    } else {
        const char *ci = getenv("CI");
        CHECK(!(ci && ci[0]), "no OpenCL device in CI: %s", segcast_last_error(ctx));
        printf("     (no OpenCL: %s)\n", segcast_last_error(ctx));
    }
}

/* --- Scenes ------------------------------------------------------------------ */

static segcast_volume *constant_volume, *varying_volume;
static segcast_tf *tf;

static segcast_volume *make_volume(int varying)
{
    static uint8_t v[NX * NY * NZ];
    for (int z = 0; z < NZ; z++)
        for (int y = 0; y < NY; y++)
            for (int x = 0; x < NX; x++)
                v[x + NX * (y + NY * z)] =
                    varying ? (uint8_t)(20 + (37 * x + 11 * y + 5 * z) % 200) : 120;
    const size_t dims[3] = {NX, NY, NZ};
    const double spacing[3] = {1.0, 1.0, 1.0};
    segcast_volume *out = NULL;
    OK(segcast_volume_create(ctx, v, SEGCAST_UINT8, dims, spacing, SEGCAST_VOLUME_COPY, &out));
    return out;
}

static const size_t last[3] = {NX - 1, NY - 1, NZ - 1};

/* A view: one ray (1 x 1) or a fan of them, and which of the two boxes of
 * a face on `axis` is in front along it. */
typedef struct view {
    char what[160];
    segcast_camera *camera;
    uint32_t width, height;
    int a_in_front;
} view;

static void ortho_ray(view *v, const double origin[3], int along, double sign)
{
    double eye[3], center[3], up[3] = {0.0, 0.0, 0.0};
    for (int a = 0; a < 3; a++) eye[a] = center[a] = origin[a];
    /* The eye outside the volume (a 1 x 1 ray starts at the eye). */
    eye[along] -= sign * 40.0;
    center[along] += sign * 1.0;
    up[along == 2 ? 0 : 2] = 1.0;
    v->camera = NULL;
    OK(segcast_camera_create_orthographic(ctx, eye, center, up, 1.0, &v->camera));
    v->width = v->height = 1;
}

static void perspective(view *v, const double eye[3], const double center[3],
                        uint32_t width, uint32_t height, double fov)
{
    double d[3], up[3] = {0.0, 0.0, 1.0};
    for (int a = 0; a < 3; a++) d[a] = center[a] - eye[a];
    /* Any up that is not along the view. */
    if (fabs(d[0]) < 1e-9 && fabs(d[1]) < 1e-9) {
        up[2] = 0.0;
        up[1] = 1.0;
    }
    v->camera = NULL;
    OK(segcast_camera_create_perspective(ctx, eye, center, up, fov, &v->camera));
    v->width = width;
    v->height = height;
}

/* --- The check ---------------------------------------------------------------- */

typedef struct result {
    float *rgba;
    segcast_stats stats;
} result;

/* TRC, or fixed SRC on its lattice of segments (n = 4), whose images also
 * partition (segcast.h); adaptive SRC's segments end at faces. */
static segcast_method method = SEGCAST_TRC;

static int render(const backend *be, segcast_volume *vol, const view *v, int skipping,
                  const size_t *lo, const size_t *hi, result *out)
{
    segcast_settings s;
    segcast_settings_default(&s);
    s.backend = be->backend;
    s.isa = be->isa;
    s.method = method;
    s.fixed_length = 4;
    s.step = 0.5;
    s.threads = 1;
    s.early_stop = 1.0;
    s.empty_space_skipping = skipping;
    if (lo) {
        s.use_region = 1;
        memcpy(s.region_lo, lo, sizeof s.region_lo);
        memcpy(s.region_hi, hi, sizeof s.region_hi);
    }
    size_t n = 4 * (size_t)v->width * v->height;
    out->rgba = malloc(n * sizeof *out->rgba);
    segcast_stats init = SEGCAST_STATS_INIT;
    out->stats = init;
    if (!out->rgba) return 0;
    const int fp64 = be->backend == SEGCAST_BACKEND_OPENCL && be->exact;
    segcast_context *c = fp64 ? ctx64 : ctx;
    if (fp64) setenv("SEGCAST_OPENCL_FP64", "1", 1);
    segcast_status st = segcast_render(c, vol, tf, v->camera, &s, v->width, v->height,
                                       out->rgba, n, &out->stats);
    if (fp64) unsetenv("SEGCAST_OPENCL_FP64");
    CHECK(st == SEGCAST_OK, "%s: %s: %s", be->name, segcast_status_name(st),
          segcast_last_error(c));
    return st == SEGCAST_OK;
}

/* The largest A-over-B difference seen, of float [0] and exact [1]
 * backends. */
static double worst_seen[2];

/* Samples a ray looked at: taken, or passed over as empty space. */
static uint64_t visited(const segcast_stats *s) { return s->samples + s->skipped_samples; }

/* The whole volume against boxes A = [.., face) and B = [face, ..] on
 * `axis`, on every backend; with want_b >= 0 (a single ray), B must also
 * take exactly that many samples.  Returns the samples of the whole. */
static uint64_t check_face(segcast_volume *vol, const view *v, int axis, size_t face,
                           int skipping, long long want_b)
{
    size_t a_lo[3] = {0, 0, 0}, a_hi[3], b_lo[3] = {0, 0, 0}, b_hi[3];
    memcpy(a_hi, last, sizeof a_hi);
    memcpy(b_hi, last, sizeof b_hi);
    a_hi[axis] = face;
    b_lo[axis] = face;
    uint64_t scalar_counts[3] = {0, 0, 0};
    for (int b = 0; b < backend_count; b++) {
        const backend *be = &backends[b];
        result whole, ra, rb;
        int ok = render(be, vol, v, skipping, NULL, NULL, &whole);
        ok &= render(be, vol, v, skipping, a_lo, a_hi, &ra);
        ok &= render(be, vol, v, skipping, b_lo, b_hi, &rb);
        if (ok) {
            uint64_t w = visited(&whole.stats), na = visited(&ra.stats),
                     nb = visited(&rb.stats);
            /* Fixed SRC: a segment across the face takes its representative
             * in both boxes, so only TRC's counts add up. */
            CHECK(method != SEGCAST_TRC || na + nb == w,
                  "%s, %s: A %llu + B %llu samples != whole %llu", v->what,
                  be->name, (unsigned long long)na, (unsigned long long)nb,
                  (unsigned long long)w);
            if (!skipping && method == SEGCAST_TRC)
                CHECK(ra.stats.samples + rb.stats.samples == whole.stats.samples,
                      "%s, %s: taken samples do not partition", v->what, be->name);
            CHECK(want_b < 0 || method != SEGCAST_TRC || nb == (uint64_t)want_b, "%s, %s: B took %llu, want %lld",
                  v->what, be->name, (unsigned long long)nb, want_b);
            const uint64_t counts[3] = {w, na, nb};
            if (b == 0) memcpy(scalar_counts, counts, sizeof counts);
            for (int i = 0; i < 3 && be->exact; i++)
                CHECK(counts[i] == scalar_counts[i],
                      "%s, %s: %s %llu samples, scalar %llu", v->what, be->name,
                      i == 0 ? "whole" : i == 1 ? "A" : "B", (unsigned long long)counts[i],
                      (unsigned long long)scalar_counts[i]);
            /* Front to back over a transparent start. */
            size_t n = 4 * (size_t)v->width * v->height;
            float *sum = calloc(n, sizeof *sum);
            segcast_image_part parts[2] = {{ra.rgba, 0, 0, v->width, v->height},
                                           {rb.rgba, 0, 0, v->width, v->height}};
            if (!v->a_in_front) {
                segcast_image_part t = parts[0];
                parts[0] = parts[1];
                parts[1] = t;
            }
            if (sum) {
                OK(segcast_composite_over(ctx, sum, n, 0, 0, v->width, v->height, parts, 2));
                double worst = 0.0;
                for (size_t i = 0; i < n; i++) {
                    double d = fabs((double)sum[i] - (double)whole.rgba[i]);
                    if (d > worst) worst = d;
                }
                /* Each image is the composition rounded to float once, the
                 * over a few float operations more (OpenCL's float kernels
                 * too: these rays are short). */
                CHECK(worst <= 2e-6, "%s, %s: A over B differs from the whole by %.3g",
                      v->what, be->name, worst);
                if (worst > worst_seen[be->exact]) worst_seen[be->exact] = worst;
            }
            free(sum);
        }
        free(whole.rgba);
        free(ra.rgba);
        free(rb.rgba);
    }
    return scalar_counts[0];
}

/* --- The cases ------------------------------------------------------------------ */

static const size_t faces[3] = {4, 16, 4};

static void test_issue_case(void)
{
    view v;
    const double eye[3] = {4.0, -10.0, 3.5}, center[3] = {4.0, 0.0, 3.5},
                 up[3] = {0.0, 0.0, 1.0};
    v.camera = NULL;
    OK(segcast_camera_create_orthographic(ctx, eye, center, up, 1.0, &v.camera));
    v.width = v.height = 1;
    snprintf(v.what, sizeof v.what, "issue 14: ray on x = 4 along +y");
    v.a_in_front = 1;
    if (v.camera) check_face(constant_volume, &v, 0, 4, 0, 63);
    segcast_camera_destroy(v.camera);
}

/* Orthographic single rays: for each face axis, parallel to each axis,
 * at offsets on, inside and outside the face, at heights in the volume,
 * on its lower face and on its upper face (edges of the shared face). */
static void test_axis_rays(void)
{
    const double hair[5] = {0.0, -1e-9, 1e-9, -0.25, 0.25};
    for (int axis = 0; axis < 3; axis++) {
        for (int along = 0; along < 3; along++) {
            if (along == axis) continue;
            int third = 3 - axis - along;
            const double heights[3] = {0.0, 2.5, (double)last[third]};
            for (int h = 0; h < 3; h++) {
                for (int o = 0; o < 5; o++) {
                    for (int sign = -1; sign <= 1; sign += 2) {
                        view v;
                        double origin[3];
                        origin[axis] = (double)faces[axis] + hair[o];
                        origin[third] = heights[h];
                        origin[along] = 0.5 * (double)last[along];
                        ortho_ray(&v, origin, along, sign);
                        snprintf(v.what, sizeof v.what, "face %c = %zu + %g, ray along "
                                 "%c%c at %c = %g", "xyz"[axis], faces[axis], hair[o],
                                 sign > 0 ? '+' : '-', "xyz"[along], "xyz"[third],
                                 heights[h]);
                        v.a_in_front = 1; /* one of the parts is empty */
                        if (!v.camera) continue;
                        for (int skipping = 0; skipping <= 1; skipping++) {
                            uint64_t w = check_face(varying_volume, &v, axis, faces[axis],
                                                    skipping, -1);
                            CHECK(w > 0, "%s: no sample at all", v.what);
                        }
                        segcast_camera_destroy(v.camera);
                    }
                }
            }
        }
    }
}

/* Rays across the face (parallel to its normal), through the volume, on
 * its faces and along its edges. */
static void test_across_rays(void)
{
    const double at[4] = {0.0, 1.5, 3.0, -1.0 /* the last index */};
    for (int axis = 0; axis < 3; axis++) {
        int u = (axis + 1) % 3, w = (axis + 2) % 3;
        for (int i = 0; i < 4; i++) {
            for (int j = 0; j < 4; j++) {
                for (int sign = -1; sign <= 1; sign += 2) {
                    view v;
                    double origin[3];
                    origin[axis] = 0.5 * (double)last[axis];
                    origin[u] = at[i] < 0 ? (double)last[u] : at[i];
                    origin[w] = at[j] < 0 ? (double)last[w] : at[j];
                    ortho_ray(&v, origin, axis, sign);
                    snprintf(v.what, sizeof v.what, "face %c = %zu, ray along %c%c at "
                             "(%g, %g)", "xyz"[axis], faces[axis], sign > 0 ? '+' : '-',
                             "xyz"[axis], origin[u], origin[w]);
                    v.a_in_front = sign > 0;
                    if (!v.camera) continue;
                    for (int skipping = 0; skipping <= 1; skipping++)
                        check_face(varying_volume, &v, axis, faces[axis], skipping, -1);
                    segcast_camera_destroy(v.camera);
                }
            }
        }
    }
}

/* Perspective rays aimed at the shared face's corners and edge points (the
 * face meets the volume's faces there), from eyes on both sides, and a fan
 * of rays over the face from an oblique eye. */
static void test_perspective_edges(void)
{
    for (int axis = 0; axis < 3; axis++) {
        int u = (axis + 1) % 3, w = (axis + 2) % 3;
        const double f = (double)faces[axis];
        const double targets[6][2] = {{0, 0}, {1, 1}, {0, 1}, {1, 0}, {0.5, 0}, {0, 0.5}};
        for (int t = 0; t < 6; t++) {
            for (int side = -1; side <= 1; side += 2) {
                double center[3], eye[3];
                center[axis] = f;
                center[u] = targets[t][0] * (double)last[u];
                center[w] = targets[t][1] * (double)last[w];
                /* From outside the box, on the side of box A (side < 0) or
                 * B, through the target point and into the volume. */
                eye[axis] = f + side * 9.0;
                eye[u] = center[u] < 0.5 * (double)last[u] ? center[u] - 7.0 : center[u] + 7.0;
                eye[w] = center[w] < 0.5 * (double)last[w] ? center[w] - 5.0 : center[w] + 5.0;
                /* Rays in the plane of a volume face (an edge of the shared
                 * face): eye in that plane, on the volume's side. */
                if (targets[t][0] == 0.5) eye[u] = center[u];
                if (targets[t][1] == 0.5) eye[w] = center[w];
                for (int fan = 0; fan <= 1; fan++) {
                    view v;
                    if (fan) perspective(&v, eye, center, 13, 9, 40.0);
                    else perspective(&v, eye, center, 1, 1, 30.0);
                    snprintf(v.what, sizeof v.what, "face %c = %g, perspective %ux%u from "
                             "(%g, %g, %g) at (%g, %g, %g)", "xyz"[axis], f, v.width,
                             v.height, eye[0], eye[1], eye[2], center[0], center[1],
                             center[2]);
                    v.a_in_front = side < 0;
                    if (!v.camera) continue;
                    for (int skipping = 0; skipping <= 1; skipping++)
                        check_face(varying_volume, &v, axis, faces[axis], skipping, -1);
                    segcast_camera_destroy(v.camera);
                }
            }
        }
    }
}

int main(void)
{
    OK(segcast_context_create(&ctx));
    OK(segcast_context_create(&ctx64));
    if (!ctx || !ctx64) return 1;
    find_backends();
    constant_volume = make_volume(0);
    varying_volume = make_volume(1);
    /* Opacity rising with the value, transparent below 40 (so that
     * skipping has bricks to pass in the varying volume). */
    static const float table[16] = {0.0f, 0.0f, 0.0f, 0.0f,  0.9f, 0.3f, 0.1f, 0.02f,
                                    0.2f, 0.8f, 0.4f, 0.06f, 0.1f, 0.3f, 1.0f, 0.1f};
    OK(segcast_tf_create_table(ctx, table, 4, 40.0, 240.0, 1.0, &tf));
    if (constant_volume && varying_volume && tf) {
        for (int m = 0; m < 2; m++) {
            method = m ? SEGCAST_SRC_FIXED : SEGCAST_TRC;
            printf("     %s:\n", m ? "fixed SRC, n 4" : "TRC");
            RUN(test_issue_case);
            RUN(test_axis_rays);
            RUN(test_across_rays);
            RUN(test_perspective_edges);
        }
    }
    segcast_volume_release(constant_volume);
    segcast_volume_release(varying_volume);
    segcast_tf_release(tf);
    printf("     largest A over B - whole: %.3g exact backends, %.3g float OpenCL\n",
           worst_seen[1], worst_seen[0]);
    segcast_context_destroy(ctx64);
    segcast_context_destroy(ctx);
    return TEST_SUMMARY();
}
