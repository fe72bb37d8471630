/*
 * render.c -- segcast_render: validation, the render job (and its kernel
 * job, kernel/job.h), then the backend (backend.h).
 */
#include "backend.h"
#include "internal.h"

#include <math.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define SC_DEFAULT_TILE 32u
#define SC_PI 3.14159265358979323846

/* --- The kernel job ------------------------------------------------------- */

/* kernel/job.h's enums are segcast.h's. */
SC_STATIC_CHECK(sc_method_values, SC_METHOD_TRC == SEGCAST_TRC &&
                SC_METHOD_SRC == SEGCAST_SRC && SC_METHOD_SRC_FIXED == SEGCAST_SRC_FIXED);
SC_STATIC_CHECK(sc_rep_values, SC_REP_LAST == SEGCAST_REP_LAST &&
                SC_REP_FIRST == SEGCAST_REP_FIRST && SC_REP_MEAN == SEGCAST_REP_MEAN);

SC_STATIC_CHECK(sc_blend_values, SC_BLEND_COMPOSITE == SEGCAST_BLEND_COMPOSITE &&
                SC_BLEND_MIP == SEGCAST_BLEND_MIP && SC_BLEND_MINIP == SEGCAST_BLEND_MINIP &&
                SC_BLEND_AVERAGE == SEGCAST_BLEND_AVERAGE);

void sc_job_kernel_fill(const sc_render_job *job, sc_kjob *k)
{
    const segcast_camera *cam = job->camera;
    const segcast_volume *v = job->volume;
    const sc_compose_params *p = &job->params;
    memset(k, 0, sizeof *k);
    for (int a = 0; a < 3; a++) {
        k->eye[a] = cam->eye[a];
        k->right[a] = cam->right[a];
        k->up[a] = cam->up[a];
        k->dir[a] = cam->dir[a];
        k->spacing[a] = v->spacing[a];
        k->box_lo[a] = job->box_lo[a];
        k->box_hi[a] = job->box_hi[a];
        k->dims[a] = (uint32_t)v->dims[a]; /* <= SEGCAST_MAX_DIM */
        k->hi_closed[a] = job->hi_closed[a] != 0;
    }
    k->view_width = job->view_width;
    k->view_height = job->view_height;
    k->dt = job->dt;
    k->early_stop = p->early_stop;
    k->width = job->width;
    k->height = job->height;
    k->perspective = cam->projection == SEGCAST_PERSPECTIVE;
    k->method = p->method;
    k->max_length = p->max_length;
    k->fixed_length = p->fixed_length;
    k->use_gradient = p->use_gradient;
    k->representative = p->representative;
    k->similarity = p->similarity;
    k->gradient_similarity = p->gradient_similarity;
    for (int c = 0; c < 4; c++) k->background[c] = p->background[c];
    k->table_entries = job->table.entries;
    k->table_lo = job->table.lo;
    k->table_scale = job->table.scale;
    k->table_last = job->table.last;
    /* Shading and clipping (lib/lighting.c, lib/clipping.c), for the
     * kernels' sc_shade_from_kjob and sc_clip_from_kjob. */
    const sc_shade *sh = &job->shade;
    for (int a = 0; a < 3; a++) k->to_light[a] = sh->to_light[a];
    k->ambient = sh->ambient;
    k->diffuse = sh->diffuse;
    k->specular = sh->specular;
    k->specular_power = sh->specular_power;
    k->inv_g_ref = sh->inv_g_ref;
    k->lit = job->lit;
    k->shade = sh->shade;
    k->gradient_opacity = sh->gradient_opacity;
    k->blend = p->blend;
    k->back_to_front = p->back_to_front;
    k->clip_count = job->clip.count;
    for (uint32_t i = 0; i < SC_CLIP_MAX; i++) {
        for (int a = 0; a < 3; a++) k->clip_normal[3 * i + a] = job->clip.normal[i][a];
        k->clip_offset[i] = job->clip.offset[i];
    }
    k->skipping = job->accel != NULL;
    if (job->accel) {
        sc_accel_bricks b;
        sc_accel_get_bricks(job, &b);
        /* The brick grid is the volume's, 1/8 of its dims at most. */
        k->bricks[0] = (uint32_t)b.bricks[0];
        k->bricks[1] = (uint32_t)b.bricks[1];
        k->brick_log2 = b.log2_size;
    }
}

void sc_job_prepare_kernel(sc_render_job *job)
{
    sc_job_kernel_fill(job, &job->kernel);
}

const sc_kjob *sc_job_kernel(const sc_render_job *job, sc_kjob *scratch)
{
    if (job->kernel.width != 0) return &job->kernel;
    sc_job_kernel_fill(job, scratch);
    return scratch;
}

int sc_job_ray(const sc_render_job *job, uint32_t x, uint32_t y, sc_ray_span *span)
{
    sc_kjob scratch;
    return sc_kjob_ray(sc_job_kernel(job, &scratch), x, y, span);
}

void sc_job_fill_background(const sc_render_job *job, uint32_t x0, uint32_t y0,
                            uint32_t x1, uint32_t y1)
{
    for (uint32_t y = y0; y < y1; y++)
        for (uint32_t x = x0; x < x1; x++)
            for (int c = 0; c < 4; c++)
                job->rgba[4 * ((size_t)y * job->width + x) + c] = job->params.background[c];
}

/* --- segcast_render ----------------------------------------------------- */

/* The region of settings, or the whole volume, as the job's box. */
static segcast_status set_box(segcast_context *ctx, const segcast_volume *v,
                              const segcast_settings *s, sc_render_job *job)
{
    for (int a = 0; a < 3; a++) {
        size_t last = v->dims[a] - 1;
        size_t lo = 0, hi = last;
        if (s->use_region) {
            lo = s->region_lo[a];
            hi = s->region_hi[a];
            int ok = last == 0 ? lo == 0 && hi == 0 : lo < hi && hi <= last;
            if (!ok)
                return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT,
                               "segcast_render: settings->region on axis %d [%zu, %zu]: "
                               "must have region_lo < region_hi <= %zu (0, 0 for a "
                               "dimension of 1)", a, lo, hi, last);
        }
        job->box_lo[a] = (double)lo;
        job->box_hi[a] = (double)hi;
        job->hi_closed[a] = hi == last;
    }
    return SEGCAST_OK;
}

static uint32_t online_cores(void)
{
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    if (n < 1) return 1;
    if (n > (long)SEGCAST_MAX_THREADS) return SEGCAST_MAX_THREADS;
    return (uint32_t)n;
}

segcast_status segcast_render(segcast_context *ctx,
    const segcast_volume *volume, const segcast_tf *tf,
    const segcast_camera *camera, const segcast_settings *settings,
    uint32_t width, uint32_t height, float *rgba, size_t rgba_floats,
    segcast_stats *stats)
{
    static const char fn[] = "segcast_render";
    if (!ctx) {
        /* segcast.h, "Errors": without a context the render keeps its
         * caches (empty-space grid, OpenCL state) for this call only. */
        segcast_context scratch;
        memset(&scratch, 0, sizeof scratch);
        segcast_status st = segcast_render(&scratch, volume, tf, camera, settings, width,
                                           height, rgba, rgba_floats, stats);
        sc_context_release(&scratch);
        return st;
    }
    if (!volume) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: volume: is NULL", fn);
    if (!tf) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: tf: is NULL", fn);
    if (!camera) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: camera: is NULL", fn);
    if (!settings)
        return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: settings: is NULL", fn);
    if (!rgba) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: rgba: is NULL", fn);
    if (width == 0 || height == 0)
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT, "%s: %s 0: must be in 1..%u",
                       fn, width == 0 ? "width" : "height", SEGCAST_MAX_IMAGE_DIM);
    if (width > SEGCAST_MAX_IMAGE_DIM || height > SEGCAST_MAX_IMAGE_DIM)
        return sc_fail(ctx, SEGCAST_ERROR_LIMIT, "%s: %s %u: must be in 1..%u", fn,
                       width > SEGCAST_MAX_IMAGE_DIM ? "width" : "height",
                       (unsigned)(width > SEGCAST_MAX_IMAGE_DIM ? width : height),
                       SEGCAST_MAX_IMAGE_DIM);
    uint64_t need = 4 * (uint64_t)width * height;
    if (need > SIZE_MAX)
        return sc_fail(ctx, SEGCAST_ERROR_LIMIT, "%s: %u x %u pixels: the image size "
                       "overflows size_t", fn, (unsigned)width, (unsigned)height);
    if (rgba_floats < need)
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT, "%s: rgba_floats %zu: must be "
                       ">= 4 * %u * %u = %llu", fn, rgba_floats, (unsigned)width,
                       (unsigned)height, (unsigned long long)need);
    /* From here on, the caller's settings as this library's full struct. */
    segcast_settings full;
    segcast_status st = sc_settings_read(ctx, fn, settings, &full);
    if (st != SEGCAST_OK) return st;
    /* A tolerance chooses the method, step and termination itself. */
    sc_tolerance_settings(tf, &full);
    settings = &full;
    st = sc_stats_check(ctx, fn, stats);
    if (st != SEGCAST_OK) return st;

    sc_render_job job;
    memset(&job, 0, sizeof job);
    st = set_box(ctx, volume, settings, &job);
    if (st != SEGCAST_OK) return st;

    /* The CPU's tile renderer first: an ISA this machine cannot run is an
     * error before any work. */
    sc_backend_run run = {NULL, SEGCAST_ISA_SCALAR};
    if (settings->backend == SEGCAST_BACKEND_CPU) {
        st = sc_dispatch_tile_fn(ctx, settings, volume, &run.tile, &run.isa);
        if (st != SEGCAST_OK) return st;
    }

    /* Every backend works in the volume's local frame: the camera moves
     * there rigidly (segcast.h, "World coordinates"), so t, the lattice
     * t_k = k dt and the opacity per world unit stay the world ray's. */
    segcast_camera local_camera;
    if (!volume->identity) {
        sc_camera_to_local(volume, camera, &local_camera);
        camera = &local_camera;
    }
    job.volume = volume;
    job.tf = tf;
    job.camera = camera;
    job.settings = settings;
    job.width = width;
    job.height = height;
    job.rgba = rgba;
    double min_spacing = fmin(volume->spacing[0], fmin(volume->spacing[1], volume->spacing[2]));
    job.dt = settings->step * min_spacing;
    {
        /* No ray can take more samples than the box diagonal holds steps:
         * refuse up front what would otherwise look like a hang. */
        double diag = 0.0;
        for (int a = 0; a < 3; a++) {
            double e = (job.box_hi[a] - job.box_lo[a]) * volume->spacing[a];
            diag += e * e;
        }
        diag = sqrt(diag);
        if (!(diag / job.dt <= (double)SEGCAST_MAX_RAY_SAMPLES))
            return sc_fail(ctx, SEGCAST_ERROR_LIMIT, "%s: step %g: a ray through the box "
                           "(diagonal %g world units, dt %g) could take %.3g samples, more "
                           "than SEGCAST_MAX_RAY_SAMPLES (%u)", fn, settings->step, diag,
                           job.dt, diag / job.dt, (unsigned)SEGCAST_MAX_RAY_SAMPLES);
    }
    if (camera->projection == SEGCAST_ORTHOGRAPHIC) {
        job.view_height = camera->param;
    } else {
        /* The image plane at distance 1 (segcast.h, "Rays"). */
        job.view_height = 2.0 * tan(0.5 * camera->param * (SC_PI / 180.0));
    }
    job.view_width = job.view_height * (double)width / (double)height;
    job.tile_size = settings->tile_size ? settings->tile_size : SC_DEFAULT_TILE;
    uint32_t tiles_x = (width + job.tile_size - 1) / job.tile_size;
    uint32_t tiles_y = (height + job.tile_size - 1) / job.tile_size;
    uint64_t tiles = (uint64_t)tiles_x * tiles_y;
    job.threads = settings->threads ? settings->threads : online_cores();
    if (job.threads > tiles) job.threads = (uint32_t)tiles;

    double setup_start = sc_now_ms();
    st = sc_table_build(ctx, tf, sc_table_exponent(settings, job.dt / tf->unit), &job.table);
    if (st != SEGCAST_OK) return st;
    double setup_ms = sc_now_ms() - setup_start;
    sc_compose_params_init(&job.params, settings, &job.table);
    sc_lighting_setup(&job);
    sc_clipping_setup(volume, settings, &job.clip);
    job.accel = NULL;
    /* The empty bricks of the TF say nothing about a maximum, minimum or
     * mean (segcast.h, "Blend modes"): TRC's MIP and MinIP skip by the
     * bricks' value ranges instead, the others take every point. */
    if (settings->empty_space_skipping && settings->method == SEGCAST_TRC &&
        (settings->blend == SEGCAST_BLEND_MIP || settings->blend == SEGCAST_BLEND_MINIP)) {
        st = sc_accel_range_prepare(ctx, &job, &setup_ms);
        if (st != SEGCAST_OK) {
            sc_table_free(&job.table);
            return st;
        }
    }
    sc_tol_plan plan;
    memset(&plan, 0, sizeof plan);
    if (settings->tolerance > 0.0) {
        /* The tolerance mode skips and segments by its own plan of the
         * min/max grid's bricks. */
        st = sc_accel_range_prepare(ctx, &job, &setup_ms);
        if (st == SEGCAST_OK) st = sc_tolerance_plan(ctx, &job, run.isa != SEGCAST_ISA_SCALAR,
                                                  &plan, &setup_ms);
        if (st != SEGCAST_OK) {
            sc_tolerance_plan_free(&plan);
            sc_table_free(&job.table);
            return st;
        }
        if (plan.bricks) job.tol = &plan;
    } else if (settings->empty_space_skipping && settings->blend == SEGCAST_BLEND_COMPOSITE) {
        st = sc_accel_prepare(ctx, &job, &setup_ms);
        if (st != SEGCAST_OK) {
            sc_table_free(&job.table);
            return st;
        }
    }
    /* Only the SIMD renderers read the packed gradients. */
    if (run.isa != SEGCAST_ISA_SCALAR) sc_gradients_prepare(&job, &setup_ms);
    sc_job_prepare_kernel(&job);

    segcast_stats result;
    memset(&result, 0, sizeof result);
    result.setup_ms = setup_ms;
    sc_progress progress;
    job.progress = &progress;
    sc_progress_begin(&progress, settings);
    if (sc_progress_cancelled(&progress)) {
        sc_job_fill_background(&job, 0, 0, width, height);
    } else {
        const sc_backend *backend = settings->backend == SEGCAST_BACKEND_OPENCL
                                        ? &sc_backend_opencl : &sc_backend_cpu;
        st = backend->prepare ? backend->prepare(ctx, &job, &run, &result) : SEGCAST_OK;
        if (st == SEGCAST_OK) {
            st = backend->render_tiles(ctx, &job, &run, &result);
            if (backend->release) backend->release(ctx, &run);
        }
    }
    sc_table_free(&job.table);
    sc_tolerance_plan_free(&plan);
    if (st != SEGCAST_OK) return st;
    result.tolerance = settings->tolerance;
    result.step = settings->step;
    result.termination = 1.0 - settings->early_stop;
    if (sc_progress_end(&progress))
        return sc_fail(ctx, SEGCAST_ERROR_CANCELLED, "%s: cancelled by settings->progress",
                       fn);
    if (stats) sc_stats_write(stats, &result);
    sc_clear(ctx);
    return SEGCAST_OK;
}
