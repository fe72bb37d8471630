/*
 * backend.h -- the interface of a render backend.  segcast_render
 * (render.c) validates the call and builds the job (rays, table, skipping,
 * progress: sc_render_job), then runs the backend of settings->backend:
 *   prepare       what the backend builds or uploads for this job (the
 *                 OpenCL device, program and buffers); its time is setup
 *                 and it adds it to stats->setup_ms.  NULL: nothing.
 *   render_tiles  the frame: every pixel of job->rgba (the background
 *                 where the progress callback cancelled), and the stats'
 *                 counters, render_ms, backend, isa, threads and device.
 *   release       frees what prepare made for this render alone (caches
 *                 stay with the context); called after every successful
 *                 prepare.  NULL: nothing.
 * Backends: sc_backend_cpu (cpu_pool.c: the thread pool over the tile
 * renderer that the dispatcher chose, dispatch.c) and sc_backend_opencl
 * (opencl_launch.c; opencl.h lists its files).
 */
#ifndef SEGCAST_BACKEND_H
#define SEGCAST_BACKEND_H

#include "internal.h"

/* One render's choice and state on the host side. */
typedef struct sc_backend_run {
    sc_tile_fn tile;    /* CPU: the tile renderer (sc_dispatch_tile_fn) */
    segcast_isa isa;    /* CPU: the ISA it runs (stats.isa) */
} sc_backend_run;

typedef struct sc_backend {
    const char *name;
    segcast_status (*prepare)(segcast_context *ctx, const sc_render_job *job,
                              sc_backend_run *run, segcast_stats *stats);
    segcast_status (*render_tiles)(segcast_context *ctx, const sc_render_job *job,
                                   sc_backend_run *run, segcast_stats *stats);
    void (*release)(segcast_context *ctx, sc_backend_run *run);
} sc_backend;

extern const sc_backend sc_backend_cpu;
extern const sc_backend sc_backend_opencl;

#endif /* SEGCAST_BACKEND_H */
