/*
 * opencl_upload.c -- OpenCL device buffers: the volume, the table, the empty bricks, the frame (opencl.h lists the files).
 */
#include "opencl.h"

#include <stdio.h>
#include <string.h>

/* --- Uploads ---------------------------------------------------------------- */

/* A device buffer of `bytes`, checked against the device's largest
 * allocation first so that the message says which limit it is. */
segcast_status sc_cl_make_buffer(segcast_context *ctx, struct segcast_opencl *cl,
                                  cl_mem_flags flags, size_t bytes, const char *what,
                                  cl_mem *out)
{
    if (cl->max_alloc && (cl_ulong)bytes > cl->max_alloc)
        return sc_fail(ctx, SEGCAST_ERROR_LIMIT, "segcast_render: opencl: %s of %zu "
                       "bytes: above the device's largest allocation, %llu bytes (%s)",
                       what, bytes, (unsigned long long)cl->max_alloc, cl->device_name);
    cl_int err;
    *out = cl->api.clCreateBuffer(cl->context, flags, bytes ? bytes : 1, NULL, &err);
    if (!*out) {
        char where[96];
        snprintf(where, sizeof where, "clCreateBuffer (%s, %zu bytes)", what, bytes);
        return sc_cl_fail(ctx, err, where);
    }
    return SEGCAST_OK;
}

static segcast_status write_buffer(segcast_context *ctx, struct segcast_opencl *cl,
                                   cl_mem buffer, size_t bytes, const void *data,
                                   const char *what)
{
    cl_int err = cl->api.clEnqueueWriteBuffer(cl->queue, buffer, CL_TRUE, 0, bytes, data,
                                              0, NULL, NULL);
    if (err != CL_SUCCESS) {
        char where[96];
        snprintf(where, sizeof where, "clEnqueueWriteBuffer (%s)", what);
        return sc_cl_fail(ctx, err, where);
    }
    return SEGCAST_OK;
}

/* The voxels, as stored, once per volume (volume ids are never reused). */
segcast_status sc_cl_upload_volume(segcast_context *ctx, struct segcast_opencl *cl,
                                    const segcast_volume *v)
{
    if (cl->volume && cl->volume_id == v->id) return SEGCAST_OK;
    sc_cl_release_mem(cl, &cl->volume);
    cl->volume_id = 0;
    /* segcast_volume_create bounded the voxel count, so this cannot wrap. */
    size_t bytes = v->dims[0] * v->dims[1] * v->dims[2] * segcast_dtype_size(v->type);
    segcast_status st = sc_cl_make_buffer(ctx, cl, CL_MEM_READ_ONLY, bytes, "volume", &cl->volume);
    if (st == SEGCAST_OK) st = write_buffer(ctx, cl, cl->volume, bytes, v->data, "volume");
    if (st != SEGCAST_OK) {
        sc_cl_release_mem(cl, &cl->volume);
        return st;
    }
    cl->volume_id = v->id;
    return SEGCAST_OK;
}

void sc_cl_release_cached(struct segcast_opencl *cl, sc_cl_cached *c)
{
    sc_cl_release_mem(cl, &c->mem);
    sc_free(c->copy);
    c->copy = NULL;
    c->bytes = 0;
}

/* `bytes` of data into *c unless it holds them already: comparing a table
 * costs nothing next to a frame. */
static segcast_status upload_by_content(segcast_context *ctx, struct segcast_opencl *cl,
                                        sc_cl_cached *c, const void *data, size_t bytes,
                                        const char *what)
{
    if (c->mem && c->bytes == bytes && memcmp(c->copy, data, bytes) == 0) return SEGCAST_OK;
    sc_cl_release_cached(cl, c);
    void *copy = sc_malloc(bytes);
    if (!copy)
        return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY, "segcast_render: opencl: %s copy "
                       "of %zu bytes: out of memory", what, bytes);
    memcpy(copy, data, bytes);
    segcast_status st = sc_cl_make_buffer(ctx, cl, CL_MEM_READ_ONLY, bytes, what, &c->mem);
    if (st == SEGCAST_OK) st = write_buffer(ctx, cl, c->mem, bytes, copy, what);
    if (st != SEGCAST_OK) {
        sc_cl_release_mem(cl, &c->mem);
        sc_free(copy);
        return st;
    }
    c->copy = copy;
    c->bytes = bytes;
    return SEGCAST_OK;
}

/* The job's corrected table whenever its content differs from the last
 * upload (a new TF or a new step), channel by channel: the kernels read it
 * with SC_TABLE_PLANAR (kernel/classify.h). */
segcast_status sc_cl_upload_table(segcast_context *ctx, struct segcast_opencl *cl,
                                  const sc_table *t)
{
    const size_t entries = t->entries;
    float *planar = sc_malloc(entries * 4 * sizeof(float));
    if (!planar)
        return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY, "segcast_render: opencl: table "
                       "of %zu entries: out of memory", entries);
    for (size_t e = 0; e < entries; e++)
        for (size_t c = 0; c < 4; c++) planar[c * entries + e] = t->rgba[4 * e + c];
    segcast_status st = upload_by_content(ctx, cl, &cl->table, planar,
                                          entries * 4 * sizeof(float), "table");
    sc_free(planar);
    return st;
}

/* The job's empty-brick table, when it has one (else 4 zero bytes that the
 * kernels do not read), uploaded when its content changes: a new TF or step
 * gives a new table for the same volume.  The grid's sizes travel in the
 * job (sc_kjob.bricks). */
segcast_status sc_cl_upload_empty(segcast_context *ctx, struct segcast_opencl *cl,
                                  const sc_render_job *job)
{
    static const uint8_t none[4] = {0, 0, 0, 0};
    const uint8_t *data = none;
    size_t bytes = sizeof none;
    if (job->accel) {
        sc_accel_bricks bricks;
        sc_accel_get_bricks(job, &bricks);
        if (bricks.bricks[0] > UINT32_MAX || bricks.bricks[1] > UINT32_MAX)
            return sc_fail(ctx, SEGCAST_ERROR_LIMIT, "segcast_render: opencl: brick grid: "
                           "must fit 32 bits");
        data = bricks.empty;
        bytes = bricks.bricks[0] * bricks.bricks[1] * bricks.bricks[2];
    }
    return upload_by_content(ctx, cl, &cl->empty, data, bytes, "empty-brick table");
}

/* The image and counter buffers, grown to the frame. */
segcast_status sc_cl_frame_buffers(segcast_context *ctx, struct segcast_opencl *cl,
                                    size_t pixels)
{
    if (cl->image && cl->counters && cl->pixels >= pixels) return SEGCAST_OK;
    sc_cl_release_mem(cl, &cl->image);
    sc_cl_release_mem(cl, &cl->counters);
    cl->pixels = 0;
    /* pixels <= 2^32, so neither product wraps a 64-bit size_t; on a
     * 32-bit size_t segcast_render already bounded 4 * pixels. */
    if (pixels > SIZE_MAX / (RAY_COUNTERS * sizeof(cl_ulong)))
        return sc_fail(ctx, SEGCAST_ERROR_LIMIT, "segcast_render: opencl: %zu pixels: "
                       "the counter buffer overflows size_t", pixels);
    segcast_status st = sc_cl_make_buffer(ctx, cl, CL_MEM_WRITE_ONLY, pixels * 4 * sizeof(float),
                                    "image", &cl->image);
    if (st == SEGCAST_OK)
        st = sc_cl_make_buffer(ctx, cl, CL_MEM_WRITE_ONLY,
                         pixels * RAY_COUNTERS * sizeof(cl_ulong), "counters",
                         &cl->counters);
    if (st != SEGCAST_OK) {
        sc_cl_release_mem(cl, &cl->image);
        sc_cl_release_mem(cl, &cl->counters);
        return st;
    }
    cl->pixels = pixels;
    return SEGCAST_OK;
}

/* The host copy of the counters, grown to the band. */
segcast_status sc_cl_host_counters(segcast_context *ctx, struct segcast_opencl *cl,
                                    size_t pixels, cl_ulong **out)
{
    if (!cl->host_counters || cl->host_counter_pixels < pixels) {
        sc_free(cl->host_counters);
        cl->host_counter_pixels = 0;
        cl->host_counters = sc_malloc_array(pixels, RAY_COUNTERS * sizeof(cl_ulong));
        if (!cl->host_counters)
            return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY, "segcast_render: opencl: "
                           "counters of %zu pixels: out of memory", pixels);
        cl->host_counter_pixels = pixels;
    }
    *out = cl->host_counters;
    return SEGCAST_OK;
}
