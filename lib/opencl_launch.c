/*
 * opencl_launch.c -- the OpenCL backend's render: job packing, kernel arguments, launches, counters (opencl.h lists the files).
 */
#include "opencl.h"

#include <stdio.h>
#include <string.h>

/* n values of a field: reals rounded to float, the others copied. */
static void narrow_REAL(void *to, const void *from, size_t n)
{
    for (size_t i = 0; i < n; i++) ((float *)to)[i] = (float)((const double *)from)[i];
}
static void narrow_copy(void *to, const void *from, size_t n) { memcpy(to, from, 4 * n); }
#define narrow_U32 narrow_copy
#define narrow_I32 narrow_copy
#define narrow_F32 narrow_copy

static void kjob_narrow(const sc_kjob *in, sc_kjob_f32 *out)
{
#define SC_KJOB_NARROW(kind, name, dims)                                         \
    narrow_##kind((void *)&out->name, (const void *)&in->name,                  \
                  sizeof in->name / sizeof(SC_KIND_##kind));
    SC_KJOB_FIELDS(SC_KJOB_NARROW)
#undef SC_KJOB_NARROW
}

/* --- Render ------------------------------------------------------------------ */

/* Kernel arguments in the order of SC_KERNEL (cl/render.cl); the first
 * failure is kept with its index. */
typedef struct sc_args {
    const struct segcast_opencl *cl;
    cl_kernel kernel;
    cl_uint next;
    cl_int err;
    cl_uint failed;
} sc_args;

static void arg(sc_args *a, size_t size, const void *value)
{
    if (a->err == CL_SUCCESS) {
        a->err = a->cl->api.clSetKernelArg(a->kernel, a->next, size, value);
        if (a->err != CL_SUCCESS) a->failed = a->next;
    }
    a->next++;
}

/* Sets every argument but the last three (y_offset, image, counters): the
 * job, in the precision the program was built for, and the buffers. */
static void set_job_args(sc_args *a, const sc_render_job *job)
{
    const struct segcast_opencl *cl = a->cl;
    if (cl->fp64) {
        arg(a, sizeof job->kernel, &job->kernel);
    } else {
        sc_kjob_f32 narrow;
        kjob_narrow(&job->kernel, &narrow);
        arg(a, sizeof narrow, &narrow);
    }
    arg(a, sizeof(cl_mem), &cl->volume);
    arg(a, sizeof(cl_mem), &cl->table.mem);
    arg(a, sizeof(cl_mem), &cl->empty.mem);
}

/* Pixels per launch at most: bounds the frame buffers (48 bytes of
 * counters and 16 of colour per pixel) and the time of one launch, which
 * display GPUs limit with a watchdog. */
#define SC_BAND_PIXELS ((size_t)1 << 21)
/* With a progress callback, the rows of the next band are chosen from the
 * time the last band took, so that one band (the granularity of a cancel)
 * takes about this long whatever the device and step, while a launch still
 * costs little next to it; the first band is SC_PROGRESS_FIRST_PIXELS.
 * Banding changes no pixel. */
#define SC_PROGRESS_BAND_MS 20.0
#define SC_PROGRESS_FIRST_PIXELS ((size_t)1 << 12)

/* A band height near `rows`: a multiple of the work-group's rows, at least
 * one group, at most max_rows. */
static uint32_t band_rows_for(double rows, size_t gy, uint32_t max_rows)
{
    if (!(rows < (double)max_rows)) return max_rows;
    uint32_t r = (uint32_t)rows;
    r -= r % (uint32_t)gy;
    if (r < gy) r = (uint32_t)gy;
    return r < max_rows ? r : max_rows;
}

/* The kernel of the job: TRC on a CPU device with the plain composite
 * (front to back, unlit: what the packet kernel does) casts packets of rays
 * (cl/render.cl, "Packets of rays"); everything else one ray a work-item. */
static int kernel_index(const struct segcast_opencl *cl, const sc_render_job *job)
{
    const sc_kjob *k = &job->kernel;
    if ((cl->device_type & CL_DEVICE_TYPE_CPU) && job->params.method == SEGCAST_TRC &&
        k->blend == SC_BLEND_COMPOSITE && !k->back_to_front && !k->lit)
        return SC_KERNEL_TRC_PACKET;
    return (int)job->params.method;
}

/* backend.h's prepare: the device, the program, the uploads, the frame
 * buffers, the kernel's arguments and its first launch, into cl->launch;
 * its time is setup. */
static segcast_status opencl_prepare(segcast_context *ctx, const sc_render_job *job,
                                     sc_backend_run *run, segcast_stats *stats)
{
    (void)run;
    double setup_start = sc_now_ms();
    struct segcast_opencl *cl;
    segcast_status st = sc_cl_state_get(ctx, "segcast_render", &cl);
    if (st != SEGCAST_OK) return st;
    st = sc_cl_open_device(ctx, cl, job->settings->opencl_device);
    if (st != SEGCAST_OK) return st;
    if (job->volume->dims[0] > UINT32_MAX || job->volume->dims[1] > UINT32_MAX ||
        job->volume->dims[2] > UINT32_MAX)
        return sc_fail(ctx, SEGCAST_ERROR_LIMIT, "segcast_render: opencl: volume dims: "
                       "must fit 32 bits");
    sc_cl_program *program;
    st = sc_cl_get_program(ctx, cl, job->volume->type, &program);
    if (st == SEGCAST_OK) st = sc_cl_upload_volume(ctx, cl, job->volume);
    if (st == SEGCAST_OK) st = sc_cl_upload_table(ctx, cl, &job->table);
    if (st == SEGCAST_OK) st = sc_cl_upload_empty(ctx, cl, job);

    const int method = st == SEGCAST_OK ? kernel_index(cl, job) : 0;
    const size_t gx = st == SEGCAST_OK ? program->group[method][0] : 1;
    const size_t gy = st == SEGCAST_OK ? program->group[method][1] : 1;
    const uint32_t width = job->width, height = job->height;
    uint32_t max_rows = (uint32_t)(SC_BAND_PIXELS / width);
    max_rows -= max_rows % (uint32_t)gy;
    if (max_rows < gy) max_rows = (uint32_t)gy;
    if (max_rows > height) max_rows = height;
    size_t band_pixels = (size_t)max_rows * width;
    uint32_t band_rows = max_rows;
    if (job->progress->fn)
        band_rows = band_rows_for((double)SC_PROGRESS_FIRST_PIXELS / width, gy, max_rows);
    if (st == SEGCAST_OK) st = sc_cl_frame_buffers(ctx, cl, band_pixels);
    cl_ulong *counts = NULL;
    if (st == SEGCAST_OK) st = sc_cl_host_counters(ctx, cl, band_pixels, &counts);
    if (st != SEGCAST_OK) return st;

    cl_kernel kernel = program->kernels[method];
    sc_args a = {cl, kernel, 0, CL_SUCCESS, 0};
    set_job_args(&a, job);
    const cl_uint band_arg = a.next;
    cl_uint no_offset = 0;
    arg(&a, sizeof no_offset, &no_offset);
    arg(&a, sizeof(cl_mem), &cl->image);
    arg(&a, sizeof(cl_mem), &cl->counters);
    if (a.err != CL_SUCCESS) {
        char where[64];
        snprintf(where, sizeof where, "clSetKernelArg %u", (unsigned)a.failed);
        return sc_cl_fail(ctx, a.err, where);
    }
    if (!program->warm[method]) {
        const size_t local[2] = {gx, gy};
        /* PoCL compiles the work-group function of a kernel at its first
         * launch (a second or so).  One work-group whose rows all lie below
         * the image does nothing else, and moves that into setup_ms. */
        cl_uint below = height;
        cl_int err = cl->api.clSetKernelArg(kernel, band_arg, sizeof below, &below);
        if (err == CL_SUCCESS)
            err = cl->api.clEnqueueNDRangeKernel(cl->queue, kernel, 2, NULL, local, local,
                                                 0, NULL, NULL);
        if (err == CL_SUCCESS) err = cl->api.clFinish(cl->queue);
        if (err != CL_SUCCESS) return sc_cl_fail(ctx, err, "first launch");
        program->warm[method] = 1;
    }
    stats->setup_ms += sc_now_ms() - setup_start;
    const uint32_t per_item = method == SC_KERNEL_TRC_PACKET ? SC_CL_PACKET : 1;
    sc_cl_launch l = {kernel, band_arg, gx, gy, max_rows, band_rows, counts, per_item};
    cl->launch = l;
    return SEGCAST_OK;
}

/* backend.h's render_tiles: one launch per band of rows, its colour read
 * straight into the caller's image, its counters summed in pixel order. */
static segcast_status opencl_render_tiles(segcast_context *ctx, const sc_render_job *job,
                                          sc_backend_run *run, segcast_stats *stats)
{
    (void)run;
    struct segcast_opencl *cl = ctx->opencl;
    const sc_cl_launch *l = &cl->launch;
    const uint32_t width = job->width, height = job->height;
    const size_t gx = l->gx, gy = l->gy, local[2] = {gx, gy};
    uint32_t band_rows = l->band_rows;
    cl_kernel kernel = l->kernel;
    cl_ulong *counts = l->counts;
    segcast_status st = SEGCAST_OK;
    double render_start = sc_now_ms();
    sc_counters total;
    memset(&total, 0, sizeof total);
    total.rays = (uint64_t)width * height;
    for (uint32_t y0 = 0, rows = 0; y0 < height && st == SEGCAST_OK; y0 += rows) {
        rows = height - y0 < band_rows ? height - y0 : band_rows;
        double band_start = sc_now_ms();
        size_t pixels = (size_t)rows * width;
        const size_t items = (width + l->per_item - 1) / l->per_item;
        const size_t global[2] = {(items + gx - 1) / gx * gx, (rows + gy - 1) / gy * gy};
        cl_uint offset = y0;
        cl_int err = cl->api.clSetKernelArg(kernel, l->band_arg, sizeof offset, &offset);
        const char *what = "clSetKernelArg (y_offset)";
        if (err == CL_SUCCESS) {
            err = cl->api.clEnqueueNDRangeKernel(cl->queue, kernel, 2, NULL, global, local, 0,
                                                 NULL, NULL);
            what = "clEnqueueNDRangeKernel";
        }
        if (err == CL_SUCCESS) {
            err = cl->api.clEnqueueReadBuffer(cl->queue, cl->image, CL_FALSE, 0,
                                              pixels * 4 * sizeof(float),
                                              job->rgba + 4 * (size_t)y0 * width, 0, NULL,
                                              NULL);
            what = "clEnqueueReadBuffer (image)";
        }
        if (err == CL_SUCCESS) {
            /* A kernel that failed on the device reports here, at the first
             * blocking call after it. */
            err = cl->api.clEnqueueReadBuffer(cl->queue, cl->counters, CL_TRUE, 0,
                                              pixels * RAY_COUNTERS * sizeof(cl_ulong),
                                              counts, 0, NULL, NULL);
            what = "kernel run or clEnqueueReadBuffer (counters)";
        }
        if (err != CL_SUCCESS) {
            /* Nothing may still write into the caller's image after the
             * return. */
            cl->api.clFinish(cl->queue);
            st = sc_cl_fail(ctx, err, what);
            break;
        }
        for (size_t i = 0; i < pixels; i++) {
            const cl_ulong *c = counts + RAY_COUNTERS * i;
            total.samples += c[RAY_SAMPLES];
            total.gradient_samples += c[RAY_GRADIENT_SAMPLES];
            total.tf_lookups += c[RAY_TF_LOOKUPS];
            total.composites += c[RAY_COMPOSITES];
            total.terminated_rays += c[RAY_TERMINATED];
            total.skipped_samples += c[RAY_SKIPPED];
        }
        /* Cancellation between bands: the one in flight has been read. */
        if (sc_progress_step(job->progress, y0 + rows, height)) {
            sc_job_fill_background(job, 0, y0 + rows, width, height);
            break;
        }
        if (job->progress->fn) {
            double ms = sc_now_ms() - band_start;
            double scale = ms > 0.0 ? SC_PROGRESS_BAND_MS / ms : 2.0;
            if (scale > 2.0) scale = 2.0; /* grow gently: the next band may be denser */
            band_rows = band_rows_for((double)rows * scale, gy, l->max_rows);
        }
    }
    if (st != SEGCAST_OK) return st;
    sc_counters_to_stats(&total, stats);
    stats->render_ms = sc_now_ms() - render_start;
    stats->backend = SEGCAST_BACKEND_OPENCL;
    stats->isa = SEGCAST_ISA_SCALAR;
    stats->threads = 0;
    snprintf(stats->device, sizeof stats->device, "%s", cl->device_name);
    return SEGCAST_OK;
}

const sc_backend sc_backend_opencl = {"opencl", opencl_prepare, opencl_render_tiles, NULL};
