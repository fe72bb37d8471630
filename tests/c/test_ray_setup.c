/* test_ray_setup.c -- the SIMD renderers' batched ray setup (rays_setup,
 * lib/simd/ray_setup.h) gives every ray exactly the span sc_job_ray
 * (kernel/ray.h) gives it: the same hit or miss, the same lattice ends k0 and
 * k1, and the same origin, dir and inv_dir bits.  Random cameras
 * (orthographic and perspective, far away, close, inside the box), random
 * anisotropic spacings, steps from 0.01 to 60 voxels, region boxes with
 * half-open faces, axis-parallel rays, rays grazing a face and lattice
 * points exactly on the faces (closed and half-open). */
#include "check.h"
#include "internal.h"
#include "simd/simd.h"

#include <string.h>

typedef void (*setup_fn)(const sc_render_job *job, const uint32_t x[SC_SETUP_RAYS],
                         const uint32_t y[SC_SETUP_RAYS], sc_ray_span span[SC_SETUP_RAYS],
                         int hit[SC_SETUP_RAYS]);

static const struct {
    segcast_isa isa;
    setup_fn fn;
} isas[] = {
    {SEGCAST_ISA_SSE2, sc_rays_setup_sse2},
    {SEGCAST_ISA_AVX2, sc_rays_setup_avx2},
    {SEGCAST_ISA_AVX512, sc_rays_setup_avx512},
};
#define ISA_COUNT (sizeof isas / sizeof isas[0])

static segcast_context *ctx;
static uint64_t rng = 0x9e3779b97f4a7c15ull;

static uint64_t next_u64(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return rng;
}
static double uniform(double lo, double hi)
{
    return lo + (hi - lo) * (double)(next_u64() >> 11) * 0x1p-53;
}
static uint32_t below(uint32_t n) { return (uint32_t)(next_u64() % n); }

/* One random scene: what the job of segcast_render holds for the geometry. */
typedef struct scene {
    segcast_volume *volume;
    segcast_camera *camera;
    sc_render_job job;
} scene;

/* kind: 0 random, 1 axis-aligned (directions with exact zeros), 2 the eye
 * on a face plane of the box, 3 the eye inside the box. */
static int scene_make(scene *sc, int kind, int perspective)
{
    memset(sc, 0, sizeof *sc);
    double spacing[3];
    size_t dims[3] = {2, 2, 2};
    static const uint8_t voxels[8] = {0};
    for (int a = 0; a < 3; a++) spacing[a] = kind == 4 ? 1.0 : uniform(0.3, 3.0);
    if (segcast_volume_create(ctx, voxels, SEGCAST_UINT8, dims, spacing,
                              SEGCAST_VOLUME_COPY, &sc->volume) != SEGCAST_OK)
        return 0;
    sc_render_job *job = &sc->job;
    double n[3], centre[3], eye[3], up[3] = {0.0, 0.0, 1.0};
    for (int a = 0; a < 3; a++) {
        n[a] = (double)(2 + below(300));
        double lo = 0.0, hi = n[a] - 1.0;
        if (below(3) == 0) { /* a region (a brick of a larger volume) */
            lo = (double)below((uint32_t)(n[a] - 1.0));
            hi = lo + 1.0 + (double)below((uint32_t)(n[a] - 1.0 - lo));
        }
        job->box_lo[a] = lo;
        job->box_hi[a] = hi;
        job->hi_closed[a] = hi == n[a] - 1.0;
        centre[a] = 0.5 * (lo + hi) * spacing[a] + uniform(-5.0, 5.0);
    }
    if (below(20) == 0) job->box_hi[below(3)] = job->box_lo[0] = 0.0; /* flat: no ray */
    double dist = uniform(0.5, 3.0) * n[below(3)] * uniform(1.0, below(4) == 0 ? 300.0 : 2.0);
    for (int a = 0; a < 3; a++) eye[a] = centre[a] + uniform(-1.0, 1.0) * dist;
    if (kind == 1) {
        int axis = (int)below(3);
        for (int a = 0; a < 3; a++) {
            centre[a] = 0.5 * (job->box_lo[a] + job->box_hi[a]) * spacing[a];
            eye[a] = centre[a];
        }
        eye[axis] += (below(2) ? 1.0 : -1.0) * dist;
        for (int a = 0; a < 3; a++) up[a] = a == (axis + 1) % 3;
    } else if (kind == 2) {
        int axis = (int)below(3);
        eye[axis] = (below(2) ? job->box_lo[axis] : job->box_hi[axis]) * spacing[axis];
    } else if (kind == 3) {
        for (int a = 0; a < 3; a++)
            eye[a] = uniform(job->box_lo[a], job->box_hi[a]) * spacing[a];
    } else if (kind == 4) {
        /* Lattice points exactly on the faces: unit spacing, an eye at an
         * integer distance along an axis, steps of 1/4 to 1. */
        int axis = (int)below(3);
        for (int a = 0; a < 3; a++) {
            centre[a] = (double)(int)(0.5 * (job->box_lo[a] + job->box_hi[a]));
            eye[a] = centre[a];
            up[a] = a == (axis + 1) % 3;
        }
        eye[axis] += (below(2) ? 1.0 : -1.0) * (double)(1 + below(400));
    }
    segcast_status st;
    if (perspective) {
        double fov = uniform(5.0, 120.0);
        st = segcast_camera_create_perspective(ctx, eye, centre, up, fov, &sc->camera);
        job->view_height = 2.0 * tan(0.5 * fov * (3.14159265358979323846 / 180.0));
    } else {
        double height = uniform(0.2, 1.5) * dist + 1.0;
        st = segcast_camera_create_orthographic(ctx, eye, centre, up, height, &sc->camera);
        job->view_height = height;
    }
    if (st != SEGCAST_OK) return 0; /* e.g. up parallel to the view: skip */
    job->volume = sc->volume;
    job->camera = sc->camera;
    job->width = 1 + below(700);
    job->height = 1 + below(700);
    job->view_width = job->view_height * (double)job->width / (double)job->height;
    job->dt = exp(uniform(log(0.01), log(60.0))) * fmin(spacing[0], fmin(spacing[1], spacing[2]));
    if (kind == 4) job->dt = 1.0 / (double)(1u << below(3));
    return 1;
}

static void scene_free(scene *sc)
{
    segcast_camera_destroy(sc->camera);
    segcast_volume_release(sc->volume);
}

/* Compares the batched spans of `batches` batches of pixels with
 * sc_job_ray's; returns the rays that hit. */
static uint64_t compare(setup_fn fn, const sc_render_job *job, int batches, const char *what,
                        uint64_t *bad)
{
    uint64_t hits = 0;
    for (int b = 0; b < batches; b++) {
        uint32_t x[SC_SETUP_RAYS], y[SC_SETUP_RAYS];
        sc_ray_span got[SC_SETUP_RAYS];
        int hit[SC_SETUP_RAYS];
        /* A run of a row, as the renderers take them, or scattered pixels. */
        uint32_t x0 = below(job->width), y0 = below(job->height);
        for (int l = 0; l < SC_SETUP_RAYS; l++) {
            x[l] = b % 2 ? below(job->width) : (x0 + (uint32_t)l) % job->width;
            y[l] = b % 2 ? below(job->height) : y0;
        }
        fn(job, x, y, got, hit);
        for (int l = 0; l < SC_SETUP_RAYS; l++) {
            sc_ray_span want;
            int want_hit = sc_job_ray(job, x[l], y[l], &want);
            int same = hit[l] == want_hit;
            if (same && want_hit)
                same = got[l].k0 == want.k0 && got[l].k1 == want.k1 &&
                       memcmp(got[l].origin, want.origin, sizeof want.origin) == 0 &&
                       memcmp(got[l].dir, want.dir, sizeof want.dir) == 0 &&
                       memcmp(got[l].inv_dir, want.inv_dir, sizeof want.inv_dir) == 0;
            hits += (uint64_t)want_hit;
            if (!same && (*bad)++ < 5)
                CHECK(same, "%s: pixel (%u, %u) of %ux%u: hit %d k [%lld, %lld], sc_job_ray "
                      "hit %d k [%lld, %lld]", what, (unsigned)x[l], (unsigned)y[l],
                      (unsigned)job->width, (unsigned)job->height, hit[l],
                      (long long)got[l].k0, (long long)got[l].k1, want_hit,
                      (long long)want.k0, (long long)want.k1);
        }
    }
    return hits;
}

static void test_same_spans_as_sc_job_ray(void)
{
    static const char *kinds[] = {"random", "axis-aligned", "eye on a face", "eye inside",
                                  "points on the faces"};
    uint64_t bad = 0, hits[ISA_COUNT] = {0}, scenes = 0;
    for (int round = 0; round < 600; round++) {
        int kind = round % 5, perspective = round / 5 % 2;
        scene sc;
        if (!scene_make(&sc, kind, perspective)) {
            scene_free(&sc);
            continue;
        }
        scenes++;
        for (size_t i = 0; i < ISA_COUNT; i++) {
            if (!segcast_isa_supported(isas[i].isa)) continue;
            char what[96];
            snprintf(what, sizeof what, "%s, %s, %s, dt %g", segcast_isa_name(isas[i].isa),
                     perspective ? "perspective" : "orthographic", kinds[kind], sc.job.dt);
            uint64_t r = rng;
            hits[i] += compare(isas[i].fn, &sc.job, 40, what, &bad);
            if (i + 1 < ISA_COUNT) rng = r; /* the same pixels on every ISA */
        }
        scene_free(&sc);
    }
    CHECK(bad == 0, "%llu rays differ", (unsigned long long)bad);
    CHECK(scenes > 500, "only %llu scenes", (unsigned long long)scenes);
    for (size_t i = 0; i < ISA_COUNT; i++)
        if (segcast_isa_supported(isas[i].isa))
            CHECK(hits[i] > 50000, "%s: only %llu rays hit", segcast_isa_name(isas[i].isa),
                  (unsigned long long)hits[i]);
}

int main(void)
{
    if (segcast_context_create(&ctx) != SEGCAST_OK) return 2;
    for (size_t i = 0; i < ISA_COUNT; i++)
        if (!segcast_isa_supported(isas[i].isa))
            printf("note: %s is not supported here; its cases are left out\n",
                   segcast_isa_name(isas[i].isa));
    RUN(test_same_spans_as_sc_job_ray);
    segcast_context_destroy(ctx);
    return TEST_SUMMARY();
}
