/* test_concurrency.c -- many contexts rendering at once from one shared,
 * read-only volume and transfer function give the single-threaded bits, on
 * every backend; reference counting keeps a shared volume alive for the
 * holders that still use it.
 *
 * Run under ASan (make check-sanitize) a use after free of a shared handle
 * is caught, not just a wrong pixel.
 *
 * `test_concurrency --once` renders one image per backend and nothing else:
 * the short program that make check-valgrind runs under valgrind. */
#include "check.h"
#include "internal.h" /* the reference counts themselves */

#include <pthread.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define WORKERS 8
#define IMAGE_W 64
#define IMAGE_H 48
#define REPEATS 2

/* --- A small scene, integer-generated so its voxels are the same anywhere --- */

enum { NX = 40, NY = 36, NZ = 32 };

/* A bright ball with a dimmer shell and a little texture: smooth regions for
 * SRC to merge, edges for it to split, and empty space to skip. */
static void make_voxels(uint8_t *v)
{
    for (int k = 0; k < NZ; k++)
        for (int j = 0; j < NY; j++)
            for (int i = 0; i < NX; i++) {
                int x = 2 * i - NX, y = 2 * j - NY, z = 2 * k - NZ;
                int r2 = x * x + y * y + z * z;
                int value = 255 - r2 * 255 / 1100;
                if (value < 0) value = 0;
                if (r2 > 500 && r2 < 700) value = 120;
                value += ((i ^ j ^ k) & 7) * 3;
                v[i + NX * (j + NY * k)] = (uint8_t)(value > 255 ? 255 : value);
            }
}

static segcast_volume *make_volume(segcast_context *ctx)
{
    static const size_t dims[3] = {NX, NY, NZ};
    static const double spacing[3] = {1.0, 1.25, 0.9};
    uint8_t *voxels = malloc((size_t)NX * NY * NZ);
    segcast_volume *volume = NULL;
    if (!voxels) return NULL;
    make_voxels(voxels);
    /* COPY: the buffer goes right away, the volume owns its voxels. */
    segcast_status st = segcast_volume_create(ctx, voxels, SEGCAST_UINT8, dims, spacing,
                                              SEGCAST_VOLUME_COPY, &volume);
    free(voxels);
    CHECK(st == SEGCAST_OK, "volume_create: %s: %s", segcast_status_name(st),
          segcast_last_error(ctx));
    return volume;
}

/* The standard scenes' mri-soft, given as control points (docs/scenes.md). */
static segcast_tf *make_tf(segcast_context *ctx)
{
    static const double opacity[] = {0, 0, 50, 0, 100, 0.10, 200, 0.40, 255, 0.40};
    static const double color[] = {50, 0.8, 0.4, 0.3, 255, 1.0, 1.0, 0.9};
    segcast_tf *tf = NULL;
    segcast_status st = segcast_tf_create_points(ctx, opacity, 5, color, 2, 0.0, 255.0,
                                                 256, 1.0, &tf);
    CHECK(st == SEGCAST_OK, "tf_create_points: %s: %s", segcast_status_name(st),
          segcast_last_error(ctx));
    return tf;
}

static segcast_camera *make_camera(segcast_context *ctx)
{
    static const double eye[3] = {-30.0, 70.0, 40.0};
    static const double center[3] = {19.5, 21.875, 13.95};
    static const double up[3] = {0.0, 0.0, 1.0};
    segcast_camera *camera = NULL;
    segcast_status st = segcast_camera_create_perspective(ctx, eye, center, up, 40.0, &camera);
    CHECK(st == SEGCAST_OK, "camera: %s: %s", segcast_status_name(st), segcast_last_error(ctx));
    return camera;
}

/* --- What is rendered: every backend, ISA and method worth telling apart --- */

typedef struct job_kind {
    char name[48];
    segcast_backend backend;
    segcast_isa isa;
    segcast_method method;
    double gradient_similarity;
} job_kind;

static job_kind kinds[16];
static size_t kind_count;

static void add_kind(segcast_backend backend, segcast_isa isa, segcast_method method,
                     double g)
{
    static const char *const methods[] = {"trc", "src", "src-fixed"};
    job_kind *k = &kinds[kind_count++];
    snprintf(k->name, sizeof k->name, "%s/%s/%s%s",
             backend == SEGCAST_BACKEND_OPENCL ? "opencl" : "cpu",
             backend == SEGCAST_BACKEND_OPENCL ? "-" : segcast_isa_name(isa),
             methods[method], g >= 0 ? "+G" : "");
    k->backend = backend;
    k->isa = isa;
    k->method = method;
    k->gradient_similarity = g;
}

static int opencl_available(void)
{
    segcast_context *ctx = NULL;
    size_t count = 0;
    if (segcast_context_create(&ctx) != SEGCAST_OK) return 0;
    segcast_status st = segcast_opencl_device_count(ctx, &count);
    segcast_context_destroy(ctx);
    return st == SEGCAST_OK && count > 0;
}

/* Supported by the CPU and built into the library: a one-pixel render of an
 * empty scene does not answer UNSUPPORTED. */
static int isa_renders(segcast_isa isa)
{
    static const size_t dims[3] = {2, 2, 2};
    static const double spacing[3] = {1, 1, 1}, eye[3] = {0.5, -5, 0.5},
                        centre[3] = {0.5, 0.5, 0.5}, up[3] = {0, 0, 1};
    static const uint8_t voxels[8] = {0};
    static const float table[8] = {0, 0, 0, 0, 1, 1, 1, 1};
    if (!segcast_isa_supported(isa)) return 0;
    segcast_context *ctx = NULL;
    segcast_volume *volume = NULL;
    segcast_tf *tf = NULL;
    segcast_camera *camera = NULL;
    segcast_settings s;
    segcast_settings_default(&s);
    s.isa = isa;
    float rgba[4];
    segcast_status st = segcast_context_create(&ctx);
    if (st == SEGCAST_OK)
        st = segcast_volume_create(ctx, voxels, SEGCAST_UINT8, dims, spacing,
                                   SEGCAST_VOLUME_BORROW, &volume);
    if (st == SEGCAST_OK) st = segcast_tf_create_table(ctx, table, 2, 0, 255, 1, &tf);
    if (st == SEGCAST_OK)
        st = segcast_camera_create_orthographic(ctx, eye, centre, up, 1, &camera);
    if (st == SEGCAST_OK)
        st = segcast_render(ctx, volume, tf, camera, &s, 1, 1, rgba, 4, NULL);
    if (st == SEGCAST_ERROR_UNSUPPORTED)
        printf("     (%s: the CPU has it, this library does not: %s)\n", segcast_isa_name(isa),
               segcast_last_error(ctx));
    segcast_camera_destroy(camera);
    segcast_tf_release(tf);
    segcast_volume_release(volume);
    segcast_context_destroy(ctx);
    return st != SEGCAST_ERROR_UNSUPPORTED;
}

static void list_kinds(int with_opencl)
{
    static const segcast_isa isas[] = {SEGCAST_ISA_SCALAR, SEGCAST_ISA_SSE2,
                                       SEGCAST_ISA_AVX2, SEGCAST_ISA_AVX512};
    kind_count = 0;
    for (size_t i = 0; i < sizeof isas / sizeof isas[0]; i++) {
        if (!isa_renders(isas[i])) continue;
        add_kind(SEGCAST_BACKEND_CPU, isas[i], SEGCAST_TRC, -1.0);
        add_kind(SEGCAST_BACKEND_CPU, isas[i], SEGCAST_SRC, -1.0);
    }
    add_kind(SEGCAST_BACKEND_CPU, SEGCAST_ISA_SCALAR, SEGCAST_SRC, 2.0);
    add_kind(SEGCAST_BACKEND_CPU, SEGCAST_ISA_SCALAR, SEGCAST_SRC_FIXED, -1.0);
    if (with_opencl) {
        add_kind(SEGCAST_BACKEND_OPENCL, SEGCAST_ISA_AUTO, SEGCAST_TRC, -1.0);
        add_kind(SEGCAST_BACKEND_OPENCL, SEGCAST_ISA_AUTO, SEGCAST_SRC_FIXED, -1.0);
    }
}

static void kind_settings(const job_kind *k, uint32_t threads, segcast_settings *s)
{
    segcast_settings_default(s);
    s->backend = k->backend;
    s->isa = k->isa;
    s->method = k->method;
    s->gradient_similarity = k->gradient_similarity;
    s->threads = threads;
    s->background[2] = 0.25f;
    s->background[3] = 0.5f;
}

#define IMAGE_FLOATS ((size_t)4 * IMAGE_W * IMAGE_H)

/* Reference images, rendered one at a time with one thread each. */
static float *reference[16];

/* 1 when a and b have the same bits; else describes the first difference. */
static int same_bits(const float *a, const float *b, size_t floats, char *why, size_t size)
{
    if (memcmp(a, b, floats * sizeof *a) == 0) return 1;
    for (size_t i = 0; i < floats; i++)
        if (memcmp(&a[i], &b[i], sizeof a[i]) != 0) {
            size_t pixel = i / 4;
            snprintf(why, size, "pixel (%zu, %zu) channel %zu: %.9g vs %.9g",
                     pixel % IMAGE_W, pixel / IMAGE_W, i % 4, (double)a[i], (double)b[i]);
            break;
        }
    return 0;
}

static int render_kind(segcast_context *ctx, const segcast_volume *volume,
                       const segcast_tf *tf, const segcast_camera *camera,
                       const job_kind *k, uint32_t threads, float *out)
{
    segcast_settings s;
    kind_settings(k, threads, &s);
    segcast_status st = segcast_render(ctx, volume, tf, camera, &s, IMAGE_W, IMAGE_H, out,
                                       IMAGE_FLOATS, NULL);
    CHECK(st == SEGCAST_OK, "%s: %s: %s", k->name, segcast_status_name(st),
          segcast_last_error(ctx));
    return st == SEGCAST_OK;
}

static int make_references(void)
{
    segcast_context *ctx = NULL;
    CHECK_STATUS(segcast_context_create(&ctx), SEGCAST_OK);
    if (!ctx) return 0;
    segcast_volume *volume = make_volume(ctx);
    segcast_tf *tf = make_tf(ctx);
    segcast_camera *camera = make_camera(ctx);
    int ok = volume && tf && camera;
    for (size_t i = 0; ok && i < kind_count; i++) {
        reference[i] = malloc(IMAGE_FLOATS * sizeof(float));
        ok = reference[i] && render_kind(ctx, volume, tf, camera, &kinds[i], 1, reference[i]);
    }
    segcast_camera_destroy(camera);
    segcast_tf_release(tf);
    segcast_volume_release(volume);
    segcast_context_destroy(ctx);
    return ok;
}

static int references_ok;

static void test_single_threaded_references(void)
{
    references_ok = make_references();
    CHECK(references_ok, "the single-threaded references did not render");
}

static void free_references(void)
{
    for (size_t i = 0; i < kind_count; i++) {
        free(reference[i]);
        reference[i] = NULL;
    }
}

/* --- Eight contexts at once ------------------------------------------------- */

typedef struct worker {
    int index;
    const segcast_volume *volume;  /* shared, read-only */
    const segcast_tf *tf;          /* shared, read-only */
    const segcast_camera *camera;  /* shared, read-only */
    pthread_barrier_t *start;
    int renders, mismatches, failures;
    char first_problem[256];
} worker;

static void *worker_main(void *arg)
{
    worker *w = arg;
    segcast_context *ctx = NULL;
    float *image = malloc(IMAGE_FLOATS * sizeof(float));
    if (segcast_context_create(&ctx) != SEGCAST_OK || !image) {
        w->failures++;
        snprintf(w->first_problem, sizeof w->first_problem, "no context or image");
    }
    /* Everyone starts together, so the first renders (and the volume's lazily
     * built empty-space grid) really overlap. */
    pthread_barrier_wait(w->start);
    for (int r = 0; ctx && image && r < REPEATS; r++) {
        for (size_t n = 0; n < kind_count; n++) {
            /* Each worker walks the kinds in its own order and with its own
             * thread count, so different code runs side by side. */
            size_t i = (n + (size_t)w->index) % kind_count;
            segcast_settings s;
            kind_settings(&kinds[i], 1 + (uint32_t)((w->index + r) % 3), &s);
            segcast_status st = segcast_render(ctx, w->volume, w->tf, w->camera, &s,
                                               IMAGE_W, IMAGE_H, image, IMAGE_FLOATS, NULL);
            char why[160];
            w->renders++;
            if (st != SEGCAST_OK) {
                if (!w->failures++)
                    snprintf(w->first_problem, sizeof w->first_problem, "%s: %s: %s",
                             kinds[i].name, segcast_status_name(st), segcast_last_error(ctx));
            } else if (!same_bits(image, reference[i], IMAGE_FLOATS, why, sizeof why)) {
                if (!w->mismatches++ && !w->failures)
                    snprintf(w->first_problem, sizeof w->first_problem,
                             "%s with %u threads differs from the single-threaded "
                             "render at %s", kinds[i].name, (unsigned)s.threads, why);
            }
        }
    }
    free(image);
    segcast_context_destroy(ctx);
    return NULL;
}

static void test_eight_contexts_share_one_volume(void)
{
    segcast_context *ctx = NULL;
    CHECK_STATUS(segcast_context_create(&ctx), SEGCAST_OK);
    if (!ctx) return;
    /* A fresh volume, not the references' one: its empty-space grid is built
     * by whichever worker gets there first, while the others wait. */
    segcast_volume *volume = make_volume(ctx);
    segcast_tf *tf = make_tf(ctx);
    segcast_camera *camera = make_camera(ctx);
    worker workers[WORKERS];
    pthread_t ids[WORKERS];
    pthread_barrier_t start;
    int started = 0;
    if (volume && tf && camera && pthread_barrier_init(&start, NULL, WORKERS) == 0) {
        memset(workers, 0, sizeof workers);
        for (int i = 0; i < WORKERS; i++) {
            workers[i].index = i;
            workers[i].volume = volume;
            workers[i].tf = tf;
            workers[i].camera = camera;
            workers[i].start = &start;
        }
        for (started = 0; started < WORKERS; started++)
            if (pthread_create(&ids[started], NULL, worker_main, &workers[started]) != 0) break;
        /* A worker that could not start leaves the others at the barrier. */
        CHECK(started == WORKERS, "only %d of %d threads started", started, WORKERS);
        if (started == WORKERS) {
            int renders = 0;
            for (int i = 0; i < WORKERS; i++) {
                pthread_join(ids[i], NULL);
                renders += workers[i].renders;
                CHECK(workers[i].failures == 0 && workers[i].mismatches == 0,
                      "worker %d: %d failed and %d differing renders of %d; first: %s", i,
                      workers[i].failures, workers[i].mismatches, workers[i].renders,
                      workers[i].first_problem);
            }
            CHECK(renders == WORKERS * REPEATS * (int)kind_count, "%d renders", renders);
        }
        pthread_barrier_destroy(&start);
    }
    segcast_camera_destroy(camera);
    segcast_tf_release(tf);
    segcast_volume_release(volume);
    segcast_context_destroy(ctx);
}

/* --- Reference counting ------------------------------------------------------- */

typedef struct holder {
    segcast_volume *volume;   /* a reference this thread owns */
    segcast_tf *tf;           /* likewise */
    const segcast_camera *camera;
    const job_kind *kind;
    const float *expected;
    pthread_mutex_t *lock;
    pthread_cond_t *released_cond;
    int *creator_released;    /* set once the creator dropped its references */
    int wait_for_creator;
    int ok;
    char problem[256];
} holder;

static void *holder_main(void *arg)
{
    holder *h = arg;
    if (h->wait_for_creator) {
        pthread_mutex_lock(h->lock);
        while (!*h->creator_released) pthread_cond_wait(h->released_cond, h->lock);
        pthread_mutex_unlock(h->lock);
    }
    segcast_context *ctx = NULL;
    float *image = malloc(IMAGE_FLOATS * sizeof(float));
    h->ok = 0;
    if (segcast_context_create(&ctx) == SEGCAST_OK && image) {
        h->ok = 1;
        for (int r = 0; r < 3 && h->ok; r++) {
            segcast_settings s;
            kind_settings(h->kind, 2, &s);
            segcast_status st = segcast_render(ctx, h->volume, h->tf, h->camera, &s, IMAGE_W,
                                               IMAGE_H, image, IMAGE_FLOATS, NULL);
            char why[160] = "";
            if (st != SEGCAST_OK) {
                snprintf(h->problem, sizeof h->problem, "%s: %s", segcast_status_name(st),
                         segcast_last_error(ctx));
                h->ok = 0;
            } else if (!same_bits(image, h->expected, IMAGE_FLOATS, why, sizeof why)) {
                snprintf(h->problem, sizeof h->problem, "differs at %s", why);
                h->ok = 0;
            }
        }
    }
    free(image);
    segcast_context_destroy(ctx);
    /* This thread's references go last or not, in whatever order the
     * threads finish: the last release frees. */
    segcast_tf_release(h->tf);
    segcast_volume_release(h->volume);
    return NULL;
}

/* holders threads hold references; the creator drops its own either before
 * they start rendering (wait = 1) or while they render (wait = 0). */
static void run_holders(int holders, int wait_for_creator)
{
    segcast_context *ctx = NULL;
    CHECK_STATUS(segcast_context_create(&ctx), SEGCAST_OK);
    if (!ctx) return;
    segcast_volume *volume = make_volume(ctx);
    segcast_tf *tf = make_tf(ctx);
    segcast_camera *camera = make_camera(ctx);
    if (!volume || !tf || !camera) {
        segcast_camera_destroy(camera);
        segcast_tf_release(tf);
        segcast_volume_release(volume);
        segcast_context_destroy(ctx);
        return;
    }
    /* kinds[1] is cpu/scalar/src: SRC with empty-space skipping, which also
     * builds and reads the volume's lazily made grid. */
    const job_kind *kind = &kinds[1];
    pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
    pthread_cond_t released_cond = PTHREAD_COND_INITIALIZER;
    int creator_released = 0;
    holder h[WORKERS];
    pthread_t ids[WORKERS];
    int started = 0;
    for (int i = 0; i < holders; i++) {
        /* References are taken by the creator, before it lets go: a handle
         * must be retained by someone who still holds it. */
        segcast_volume_retain(volume);
        segcast_tf_retain(tf);
        memset(&h[i], 0, sizeof h[i]);
        h[i].volume = volume;
        h[i].tf = tf;
        h[i].camera = camera;
        h[i].kind = kind;
        h[i].expected = reference[1];
        h[i].lock = &lock;
        h[i].released_cond = &released_cond;
        h[i].creator_released = &creator_released;
        h[i].wait_for_creator = wait_for_creator;
    }
    for (started = 0; started < holders; started++)
        if (pthread_create(&ids[started], NULL, holder_main, &h[started]) != 0) break;
    CHECK(started == holders, "only %d of %d threads started", started, holders);
    /* The creator is done with both: from here only the holders keep them. */
    segcast_tf_release(tf);
    segcast_volume_release(volume);
    pthread_mutex_lock(&lock);
    creator_released = 1;
    pthread_cond_broadcast(&released_cond);
    pthread_mutex_unlock(&lock);
    for (int i = 0; i < started; i++) {
        pthread_join(ids[i], NULL);
        CHECK(h[i].ok, "holder %d of %d (creator released %s): %s", i, holders,
              wait_for_creator ? "first" : "meanwhile", h[i].problem);
    }
    /* Threads that never started still own their references. */
    for (int i = started; i < holders; i++) {
        segcast_tf_release(tf);
        segcast_volume_release(volume);
    }
    segcast_camera_destroy(camera);
    segcast_context_destroy(ctx);
}

static void test_volume_released_by_creator_still_renders(void)
{
    run_holders(1, 1);
}

static void test_eight_holders_release_while_rendering(void)
{
    run_holders(WORKERS, 0);
}

/* --- Retain and release from many threads at once ---------------------------- */

typedef struct churn {
    segcast_volume *volume;
    segcast_tf *tf;
} churn;

static void *churn_main(void *arg)
{
    churn *c = arg;
    /* Each thread owns one reference of each on entry; it takes and drops
     * many more, so a non-atomic count would lose some. */
    for (int i = 0; i < 20000; i++) {
        segcast_volume_retain(c->volume);
        segcast_tf_retain(c->tf);
        segcast_volume_release(c->volume);
        segcast_tf_release(c->tf);
    }
    segcast_volume_release(c->volume);
    segcast_tf_release(c->tf);
    return NULL;
}

static void test_reference_counts_are_atomic(void)
{
    segcast_context *ctx = NULL;
    CHECK_STATUS(segcast_context_create(&ctx), SEGCAST_OK);
    if (!ctx) return;
    segcast_volume *volume = make_volume(ctx);
    segcast_tf *tf = make_tf(ctx);
    segcast_camera *camera = make_camera(ctx);
    if (volume && tf && camera) {
        churn c = {volume, tf};
        pthread_t ids[WORKERS];
        int started;
        for (started = 0; started < WORKERS; started++) {
            segcast_volume_retain(volume);
            segcast_tf_retain(tf);
            if (pthread_create(&ids[started], NULL, churn_main, &c) != 0) {
                segcast_volume_release(volume);
                segcast_tf_release(tf);
                break;
            }
        }
        CHECK(started == WORKERS, "only %d of %d threads started", started, WORKERS);
        for (int i = 0; i < started; i++) pthread_join(ids[i], NULL);
        CHECK(volume->refs == 1 && tf->refs == 1,
              "after %d threads x 20000 retain/release pairs: volume refs %d, tf refs %d, "
              "want 1 and 1", started, volume->refs, tf->refs);
        /* The creator's reference is the only one left: the volume still
         * renders what it rendered before (a lost increment would have freed
         * it, which ASan reports here). */
        float *image = malloc(IMAGE_FLOATS * sizeof(float));
        if (image && render_kind(ctx, volume, tf, camera, &kinds[0], 1, image)) {
            char why[160] = "";
            CHECK(same_bits(image, reference[0], IMAGE_FLOATS, why, sizeof why),
                  "after the churn: %s", why);
        }
        free(image);
    }
    segcast_camera_destroy(camera);
    segcast_tf_release(tf);
    segcast_volume_release(volume);
    segcast_context_destroy(ctx);
}

/* --- One render per backend (for valgrind) ------------------------------------ */

static int render_once_per_backend(void)
{
    segcast_context *ctx = NULL;
    if (segcast_context_create(&ctx) != SEGCAST_OK) return 1;
    segcast_volume *volume = make_volume(ctx);
    segcast_tf *tf = make_tf(ctx);
    segcast_camera *camera = make_camera(ctx);
    float *image = malloc(IMAGE_FLOATS * sizeof(float));
    int failed = !volume || !tf || !camera || !image;
    for (int b = 0; !failed && b < 2; b++) {
        segcast_settings s;
        segcast_settings_default(&s);
        s.backend = b ? SEGCAST_BACKEND_OPENCL : SEGCAST_BACKEND_CPU;
        s.threads = 2;
        segcast_status st = segcast_render(ctx, volume, tf, camera, &s, IMAGE_W, IMAGE_H,
                                           image, IMAGE_FLOATS, NULL);
        printf("%s: %s%s%s\n", b ? "opencl" : "cpu", segcast_status_name(st),
               st == SEGCAST_OK ? "" : ": ", segcast_last_error(ctx));
        /* No OpenCL platform is not a failure of the library. */
        failed = st != SEGCAST_OK && !(b && st == SEGCAST_ERROR_UNSUPPORTED);
    }
    free(image);
    segcast_camera_destroy(camera);
    segcast_tf_release(tf);
    segcast_volume_release(volume);
    segcast_context_destroy(ctx);
    return failed;
}

int main(int argc, char **argv)
{
    if (argc > 1 && strcmp(argv[1], "--once") == 0) return render_once_per_backend();
    int with_opencl = opencl_available();
    list_kinds(with_opencl);
    if (!with_opencl)
        SKIP(opencl_kinds, "no OpenCL device: only the CPU backend is rendered concurrently");
    RUN(test_single_threaded_references);
    if (!references_ok) {
        free_references();
        return TEST_SUMMARY();
    }
    RUN(test_eight_contexts_share_one_volume);
    RUN(test_volume_released_by_creator_still_renders);
    RUN(test_eight_holders_release_while_rendering);
    RUN(test_reference_counts_are_atomic);
    free_references();
    return TEST_SUMMARY();
}
