/*
 * cpu_pool.c -- the CPU backend (backend.h): a pool of job->threads threads
 * (the caller one of them) that take tiles of tile_size^2 pixels in turn
 * and render each with the tile renderer the dispatcher chose (dispatch.c:
 * scalar or a SIMD ISA).  Work counters are kept per tile and summed in
 * tile order, so that statistics, like images, do not depend on which
 * thread rendered which tile.
 */
#include "backend.h"
#include "internal.h"

#include <string.h>
#include <time.h>

typedef struct sc_tile_work {
    const sc_render_job *job;
    sc_tile_fn fn;
    uint32_t tiles_x;
    size_t tile_count;
    size_t next;             /* atomic: the next tile to hand out */
    size_t done;             /* atomic: tiles finished */
    int stop;                /* atomic: a thread failed to start */
    sc_counters *counters;   /* one per tile, summed in tile order */
} sc_tile_work;

static void tile_rect(const sc_tile_work *w, size_t t, uint32_t r[4])
{
    const sc_render_job *job = w->job;
    const uint32_t ts = job->tile_size;
    r[0] = (uint32_t)(t % w->tiles_x) * ts;
    r[1] = (uint32_t)(t / w->tiles_x) * ts;
    r[2] = job->width - r[0] > ts ? r[0] + ts : job->width;
    r[3] = job->height - r[1] > ts ? r[1] + ts : job->height;
}

/* Takes tiles until none is left or the render stops.  A tile once taken
 * is always finished, so after the join the tiles [0, next) are rendered
 * and the others untouched.  Only the calling thread (caller != 0) reports
 * progress. */
static void run_tiles(sc_tile_work *w, int caller)
{
    const sc_render_job *job = w->job;
    for (;;) {
        if (__atomic_load_n(&w->stop, __ATOMIC_RELAXED) ||
            sc_progress_cancelled(job->progress))
            return;
        size_t t = __atomic_fetch_add(&w->next, 1, __ATOMIC_RELAXED);
        if (t >= w->tile_count) return;
        uint32_t r[4];
        tile_rect(w, t, r);
        w->fn(job, r[0], r[1], r[2], r[3], &w->counters[t]);
        size_t done = __atomic_add_fetch(&w->done, 1, __ATOMIC_RELAXED);
        if (caller) sc_progress_step(job->progress, done, w->tile_count);
    }
}

/* The calling thread has no tile left to take: it keeps reporting (and so
 * may still cancel) while the workers finish theirs, which with few large
 * tiles, or a caller that got none, may take a while. */
static void report_until_done(sc_tile_work *w)
{
    const struct timespec pause = {0, 1000000L};
    for (;;) {
        size_t taken = __atomic_load_n(&w->next, __ATOMIC_RELAXED);
        if (taken > w->tile_count) taken = w->tile_count;
        size_t done = __atomic_load_n(&w->done, __ATOMIC_RELAXED);
        if (done >= taken) return;
        sc_progress_step(w->job->progress, done, w->tile_count);
        nanosleep(&pause, NULL);
    }
}

static void *tile_thread(void *arg)
{
    run_tiles(arg, 0);
    return NULL;
}

/* Renders every tile with job->threads threads (the caller being one of
 * them) and sums the work counters into *total. */
static segcast_status run_pool(segcast_context *ctx, const sc_render_job *job,
                                   sc_tile_fn fn, sc_counters *total)
{
    static const char fn_name[] = "segcast_render";
    sc_tile_work w;
    memset(&w, 0, sizeof w);
    w.job = job;
    w.fn = fn;
    w.tiles_x = (job->width + job->tile_size - 1) / job->tile_size;
    uint32_t tiles_y = (job->height + job->tile_size - 1) / job->tile_size;
    uint64_t count = (uint64_t)w.tiles_x * tiles_y;
    if (count > SIZE_MAX)
        return sc_fail(ctx, SEGCAST_ERROR_LIMIT, "%s: %llu tiles: too many for size_t",
                       fn_name, (unsigned long long)count);
    w.tile_count = (size_t)count;
    w.counters = sc_calloc(w.tile_count, sizeof *w.counters);
    if (!w.counters)
        return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY, "%s: counters of %zu tiles: out of "
                       "memory", fn_name, w.tile_count);

    pthread_t threads[SEGCAST_MAX_THREADS];
    uint32_t started = 0;
    int create_error = 0;
    for (uint32_t i = 1; i < job->threads; i++) {
        create_error = pthread_create(&threads[started], NULL, tile_thread, &w);
        if (create_error != 0) {
            __atomic_store_n(&w.stop, 1, __ATOMIC_RELAXED);
            break;
        }
        started++;
    }
    if (create_error == 0) {
        run_tiles(&w, 1);
        if (job->progress->fn && started > 0) report_until_done(&w);
    }
    for (uint32_t i = 0; i < started; i++) pthread_join(threads[i], NULL);
    if (create_error == 0 && sc_progress_cancelled(job->progress)) {
        /* The tiles never taken get the background (segcast.h). */
        size_t rendered = w.next < w.tile_count ? w.next : w.tile_count;
        for (size_t t = rendered; t < w.tile_count; t++) {
            uint32_t r[4];
            tile_rect(&w, t, r);
            sc_job_fill_background(job, r[0], r[1], r[2], r[3]);
        }
    }
    if (create_error != 0) {
        sc_free(w.counters);
        return sc_fail(ctx, SEGCAST_ERROR_THREAD, "%s: thread %u of %u: pthread_create "
                       "failed (error %d)", fn_name, started + 1, (unsigned)job->threads,
                       create_error);
    }
    /* Integer sums in a fixed order: the same whoever rendered which tile. */
    memset(total, 0, sizeof *total);
    for (size_t t = 0; t < w.tile_count; t++) sc_counters_add(total, &w.counters[t]);
    sc_free(w.counters);
    return SEGCAST_OK;
}

static segcast_status cpu_render_tiles(segcast_context *ctx, const sc_render_job *job,
                                       sc_backend_run *run, segcast_stats *stats)
{
    sc_counters total;
    double start = sc_now_ms();
    segcast_status st = run_pool(ctx, job, run->tile, &total);
    stats->render_ms = sc_now_ms() - start;
    if (st != SEGCAST_OK) return st;
    sc_counters_to_stats(&total, stats);
    stats->backend = SEGCAST_BACKEND_CPU;
    stats->isa = run->isa;
    stats->threads = job->threads;
    strcpy(stats->device, "cpu");
    return SEGCAST_OK;
}

const sc_backend sc_backend_cpu = {"cpu", NULL, cpu_render_tiles, NULL};
