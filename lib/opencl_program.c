/*
 * opencl_program.c -- the OpenCL program: kernel sources, build options, build and cache (opencl.h lists the files).
 */
#include "opencl.h"

#include <stdio.h>
#include <string.h>
#include <stdlib.h>

/* The kernels of a program (opencl.h). */
const char *const sc_cl_kernel_names[SC_KERNELS] = {
    "sc_render_trc", "sc_render_src", "sc_render_fixed", "sc_render_trc_packet"};



/* --- Program -------------------------------------------------------------- */

/* FNV-1a, 64 bits: tells one program source and option set from another. */
static uint64_t hash_bytes(uint64_t h, const void *data, size_t n)
{
    const unsigned char *p = data;
    for (size_t i = 0; i < n; i++) {
        h ^= p[i];
        h *= 1099511628211ull;
    }
    return h;
}

/* Reads a whole kernel file of $SEGCAST_CL_DIR (development: edit a kernel
 * without rebuilding the library). */
static segcast_status read_kernel_file(segcast_context *ctx, const char *dir,
                                       const char *name, char **out)
{
    *out = NULL;
    char path[4096];
    int n = snprintf(path, sizeof path, "%s/%s", dir, name);
    if (n < 0 || (size_t)n >= sizeof path)
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT, "segcast_render: "
                       "$SEGCAST_CL_DIR: path too long");
    FILE *file = fopen(path, "rb");
    if (!file)
        return sc_fail(ctx, SEGCAST_ERROR_NOT_FOUND, "segcast_render: $SEGCAST_CL_DIR: "
                       "cannot open %s", path);
    char *text = NULL;
    size_t size = 0, cap = 0;
    for (;;) {
        if (size + 4096 + 1 > cap) {
            size_t grown_cap = cap ? 2 * cap : 65536;
            char *grown = sc_malloc(grown_cap);
            if (!grown) {
                sc_free(text);
                fclose(file);
                return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY, "segcast_render: "
                               "$SEGCAST_CL_DIR: %s: out of memory", path);
            }
            if (size) memcpy(grown, text, size);
            sc_free(text);
            text = grown;
            cap = grown_cap;
        }
        size_t got = fread(text + size, 1, 4096, file);
        size += got;
        if (got < 4096) break;
    }
    int failed = ferror(file);
    fclose(file);
    if (failed) {
        sc_free(text);
        return sc_fail(ctx, SEGCAST_ERROR_BACKEND, "segcast_render: $SEGCAST_CL_DIR: "
                       "cannot read %s", path);
    }
    text[size] = '\0';
    *out = text;
    return SEGCAST_OK;
}

/* The OpenCL C type a voxel type is read as. */
static const char *voxel_cl_type(segcast_dtype type)
{
    switch (type) {
    case SEGCAST_UINT8: return "uchar";
    case SEGCAST_UINT16: return "ushort";
    case SEGCAST_INT16: return "short";
    case SEGCAST_FLOAT32: return "float";
    }
    return "uchar";
}

/* The clBuildProgram options of the program for a voxel type on a device
 * with (fp64 = 1) or without doubles.  The only place they are made:
 * sc_opencl_program_options hands the same strings to the nvptx check. */
#define SC_OPTIONS_SIZE 256
static void program_options(segcast_dtype type, int fp64, char *out, size_t size)
{
    /* Without doubles, unsuffixed literals must be float too.  The size of
     * the job struct as packed here, checked by the kernel (kernel/job.h). */
    snprintf(out, size, "-cl-std=CL1.2 -DSC_VOXEL=%s -DSC_FP64=%d -DSC_KJOB_SIZE=%u "
             "-DSC_PACKET=%u%s", voxel_cl_type(type), fp64,
             (unsigned)(fp64 ? sizeof(sc_kjob) : sizeof(sc_kjob_f32)), SC_CL_PACKET,
             fp64 ? "" : " -cl-single-precision-constant");
}

/* Every program get_program can build: each voxel type, with doubles and
 * without.  A new build option belongs in program_options and, when it
 * takes more than one value at run time, in this enumeration. */
int sc_opencl_program_options(unsigned index, char *out, size_t size)
{
    const unsigned types = SEGCAST_FLOAT32 - SEGCAST_UINT8 + 1;
    if (index >= 2 * types) return 0;
    program_options((segcast_dtype)(SEGCAST_UINT8 + index % types), index < types, out, size);
    return 1;
}

const char *sc_opencl_source_name(unsigned index)
{
    for (unsigned i = 0; sc_cl_names[i]; i++)
        if (i == index) return sc_cl_names[i];
    return NULL;
}

const char *sc_opencl_kernel_name(unsigned index, int *per_pixel)
{
    if (index >= SC_KERNELS) return NULL;
    if (per_pixel) *per_pixel = index != SC_KERNEL_TRC_PACKET;
    return sc_cl_kernel_names[index];
}

/* The build log, cut to what the context message can hold. */
static void append_build_log(struct segcast_opencl *cl, cl_program program,
                             char *log, size_t size)
{
    size_t n = 0;
    log[0] = '\0';
    if (cl->api.clGetProgramBuildInfo(program, cl->device, CL_PROGRAM_BUILD_LOG, 0, NULL,
                                      &n) != CL_SUCCESS || n == 0)
        return;
    char *full = sc_malloc(n + 1);
    if (!full) return;
    if (cl->api.clGetProgramBuildInfo(program, cl->device, CL_PROGRAM_BUILD_LOG, n, full,
                                      NULL) == CL_SUCCESS) {
        full[n] = '\0';
        snprintf(log, size, "%s", full);
    }
    sc_free(full);
}

/* The program for this voxel type, built on first use (PoCL compiles with
 * LLVM: seconds) and kept while its source and options stay the same. */
segcast_status sc_cl_get_program(segcast_context *ctx, struct segcast_opencl *cl,
                                  segcast_dtype type, sc_cl_program **out)
{
    *out = NULL;
    const char *dir = getenv("SEGCAST_CL_DIR");
    if (dir && !dir[0]) dir = NULL;
    size_t count = 0;
    while (sc_cl_names[count]) count++;
    if (count == 0)
        return sc_fail(ctx, SEGCAST_ERROR_UNSUPPORTED, "segcast_render: opencl: this "
                       "library was built without kernels (cl/ was empty)");
    const char **sources = sc_calloc(count, sizeof *sources);
    char **loaded = sc_calloc(count, sizeof *loaded);
    segcast_status st = SEGCAST_OK;
    if (!sources || !loaded)
        st = sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY, "segcast_render: opencl: kernel "
                     "sources: out of memory");
    for (size_t i = 0; i < count && st == SEGCAST_OK; i++) {
        if (dir) {
            st = read_kernel_file(ctx, dir, sc_cl_names[i], &loaded[i]);
            sources[i] = loaded[i];
        } else {
            sources[i] = sc_cl_sources[i];
        }
    }

    char options[SC_OPTIONS_SIZE + 4096 + 16];
    program_options(type, cl->fp64, options, SC_OPTIONS_SIZE);
    /* Kernel files from a folder include lib/kernel/ from beside it (the
     * source tree's layout: cl/ next to lib/). */
    if (dir && st == SEGCAST_OK) {
        size_t used = strlen(options);
        int n = snprintf(options + used, sizeof options - used, " -I %s/../lib", dir);
        if (n < 0 || (size_t)n >= sizeof options - used)
            st = sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT, "segcast_render: "
                         "$SEGCAST_CL_DIR: path too long");
    }
    uint64_t key = 14695981039346656037ull;
    for (size_t i = 0; i < count && st == SEGCAST_OK; i++)
        key = hash_bytes(key, sources[i], strlen(sources[i]) + 1);
    key = hash_bytes(key, options, strlen(options));

    sc_cl_program *p = &cl->programs[type];
    if (st == SEGCAST_OK && !(p->program && p->key == key)) {
        sc_cl_release_program(cl, p);
        cl_int err;
        cl_program program = cl->api.clCreateProgramWithSource(
            cl->context, (cl_uint)count, sources, NULL, &err);
        if (!program) {
            st = sc_cl_fail(ctx, err, "clCreateProgramWithSource");
        } else {
            err = cl->api.clBuildProgram(program, 1, &cl->device, options, NULL, NULL);
            if (err != CL_SUCCESS) {
                char log[1536];
                append_build_log(cl, program, log, sizeof log);
                st = sc_fail(ctx, SEGCAST_ERROR_BACKEND, "segcast_render: opencl: "
                             "clBuildProgram: %s (%d), options \"%s\"; build log:\n%s",
                             sc_cl_error_name(err), (int)err, options, log);
                cl->api.clReleaseProgram(program);
            } else {
                p->program = program;
                for (int m = 0; m < SC_KERNELS && st == SEGCAST_OK; m++) {
                    p->kernels[m] = cl->api.clCreateKernel(program, sc_cl_kernel_names[m], &err);
                    if (!p->kernels[m]) {
                        st = sc_cl_fail(ctx, err, sc_cl_kernel_names[m]);
                        break;
                    }
                    /* 8 x 8 unless the device cannot run that many at once
                     * (never seen: OpenCL devices allow 64 or more).  The
                     * packet kernel: one work-item a group, whose arrays
                     * then stay in the first-level cache (PoCL keeps a copy
                     * per work-item of a group; on ch2-anterior 1 x 1 took
                     * 965 CPU ms a render, 4 x 1 1026, 8 x 8 1067). */
                    size_t most = 0;
                    cl->api.clGetKernelWorkGroupInfo(p->kernels[m], cl->device,
                                                     CL_KERNEL_WORK_GROUP_SIZE,
                                                     sizeof most, &most, NULL);
                    size_t side = most >= SC_GROUP_SIDE * SC_GROUP_SIDE ? SC_GROUP_SIDE : 1;
                    if (m == SC_KERNEL_TRC_PACKET) side = 1;
                    p->group[m][0] = p->group[m][1] = side;
                }
                if (st == SEGCAST_OK) p->key = key;
                else sc_cl_release_program(cl, p);
            }
        }
    }
    for (size_t i = 0; loaded && i < count; i++) sc_free(loaded[i]);
    sc_free(loaded);
    sc_free(sources);
    if (st == SEGCAST_OK) *out = p;
    return st;
}
