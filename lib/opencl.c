/*
 * opencl.c -- the OpenCL backend: TRC, adaptive SRC and fixed SRC as
 * compute kernels (cl/render.cl) that run the scalar CPU path's own code
 * (lib/kernel/: ray geometry, sampling, classification, composition), so
 * that where the device computes IEEE double (cl_khr_fp64) the rays,
 * lattice, samples, composition and work counters are the CPU's bit for
 * bit.  Empty-space skipping too: when the job has an empty-brick table
 * (sc_accel_get_bricks) it is uploaded and the kernels test each lattice
 * point's brick, which skips exactly the CPU's points.
 *
 * The ICD loader is opened at run time (dlopen), so libsegcast has no
 * link-time dependency on libOpenCL; <CL/cl.h> gives types and constants
 * only.  Everything -- the loader handle, its entry points, the device, the
 * compiled programs, the uploaded volume and table -- is per-context state
 * in struct segcast_opencl, created on first use and freed with the
 * context.  There is no global mutable state (dlopen refcounts itself).
 *
 * A render: choose the device (settings.opencl_device, else
 * $SEGCAST_OPENCL_DEVICE, by index or name substring, else the first GPU,
 * else the first CPU device); build the program once per voxel type (its
 * source embedded with the headers inlined, or read from $SEGCAST_CL_DIR
 * with lib/ beside it); upload the volume when its id changes and the
 * corrected table when its content changes; launch the first kernel of a
 * program once on an empty work-group (PoCL compiles it then) -- all of
 * that is setup_ms.  The frame is render_ms: launches of at most
 * SC_BAND_PIXELS pixels (with a progress callback, which is called and may
 * cancel between them, bands sized to take about SC_PROGRESS_BAND_MS
 * each), the image read straight into the caller's buffer, the per-ray
 * counters summed on the host in pixel order.
 *
 * One work-item per pixel; the job (kernel/job.h's sc_kjob) is the first
 * argument, by value.  The volume is a plain buffer in its own type with
 * the shared trilinear interpolation: that reproduces the CPU's float
 * operations, and on PoCL it was also 4.6x faster than a 3D image with
 * CLK_FILTER_LINEAR (ch2, 512 x 512 rays along -y, step 0.5: 1.9 s against
 * 8.7 s, sampling only), which in addition is not exact (its weights are
 * the driver's).
 *
 * Environment, for development and tests: $SEGCAST_CL_DIR (kernel files),
 * $SEGCAST_OPENCL_FP32 (non-empty: the float kernel of devices without
 * doubles, on any device).
 */
#define CL_TARGET_OPENCL_VERSION 120
#include "internal.h"

#include <CL/cl.h>
#include <ctype.h>
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The kernel sources, embedded at build time (tools/embed_cl.c). */
extern const char *const sc_cl_names[];
extern const char *const sc_cl_sources[];

/* --- The entry points taken from the ICD loader ---------------------------- */

#define SC_CL_FUNCTIONS(X)                                                             \
    X(clGetPlatformIDs, cl_int, (cl_uint, cl_platform_id *, cl_uint *))                \
    X(clGetPlatformInfo, cl_int,                                                       \
      (cl_platform_id, cl_platform_info, size_t, void *, size_t *))                    \
    X(clGetDeviceIDs, cl_int,                                                          \
      (cl_platform_id, cl_device_type, cl_uint, cl_device_id *, cl_uint *))            \
    X(clGetDeviceInfo, cl_int, (cl_device_id, cl_device_info, size_t, void *, size_t *)) \
    X(clCreateContext, cl_context,                                                     \
      (const cl_context_properties *, cl_uint, const cl_device_id *,                   \
       void(CL_CALLBACK *)(const char *, const void *, size_t, void *), void *,        \
       cl_int *))                                                                      \
    X(clReleaseContext, cl_int, (cl_context))                                          \
    X(clCreateCommandQueue, cl_command_queue,                                          \
      (cl_context, cl_device_id, cl_command_queue_properties, cl_int *))               \
    X(clReleaseCommandQueue, cl_int, (cl_command_queue))                               \
    X(clCreateProgramWithSource, cl_program,                                           \
      (cl_context, cl_uint, const char **, const size_t *, cl_int *))                  \
    X(clBuildProgram, cl_int,                                                          \
      (cl_program, cl_uint, const cl_device_id *, const char *,                        \
       void(CL_CALLBACK *)(cl_program, void *), void *))                               \
    X(clGetProgramBuildInfo, cl_int,                                                   \
      (cl_program, cl_device_id, cl_program_build_info, size_t, void *, size_t *))     \
    X(clReleaseProgram, cl_int, (cl_program))                                          \
    X(clCreateKernel, cl_kernel, (cl_program, const char *, cl_int *))                 \
    X(clReleaseKernel, cl_int, (cl_kernel))                                            \
    X(clSetKernelArg, cl_int, (cl_kernel, cl_uint, size_t, const void *))              \
    X(clGetKernelWorkGroupInfo, cl_int,                                                \
      (cl_kernel, cl_device_id, cl_kernel_work_group_info, size_t, void *, size_t *))  \
    X(clCreateBuffer, cl_mem, (cl_context, cl_mem_flags, size_t, void *, cl_int *))    \
    X(clReleaseMemObject, cl_int, (cl_mem))                                            \
    X(clEnqueueWriteBuffer, cl_int,                                                    \
      (cl_command_queue, cl_mem, cl_bool, size_t, size_t, const void *, cl_uint,       \
       const cl_event *, cl_event *))                                                  \
    X(clEnqueueReadBuffer, cl_int,                                                     \
      (cl_command_queue, cl_mem, cl_bool, size_t, size_t, void *, cl_uint,             \
       const cl_event *, cl_event *))                                                  \
    X(clEnqueueNDRangeKernel, cl_int,                                                  \
      (cl_command_queue, cl_kernel, cl_uint, const size_t *, const size_t *,           \
       const size_t *, cl_uint, const cl_event *, cl_event *))                         \
    X(clFinish, cl_int, (cl_command_queue))

typedef struct sc_cl_api {
#define SC_CL_MEMBER(name, ret, args) ret(CL_API_CALL *name) args;
    SC_CL_FUNCTIONS(SC_CL_MEMBER)
#undef SC_CL_MEMBER
} sc_cl_api;

/* The work-group: 8 x 8 pixels, neighbours whose rays stay close, so that
 * they read the same voxels (GPU caches) and run similar lengths. */
#define SC_GROUP_SIDE 8u

/* The kernels of a program: one work-item per pixel (cl/render.cl),
 * indexed by segcast_method. */
#define SC_KERNELS 3
static const char *const kernel_names[SC_KERNELS] = {
    "sc_render_trc", "sc_render_src", "sc_render_fixed"};

/* The float variant of kernel/job.h's sc_kjob, for devices (or builds)
 * without doubles: the same fields, sc_real as float. */
#define SC_KIND32_REAL float
#define SC_KIND32_U32 uint32_t
#define SC_KIND32_I32 int32_t
#define SC_KIND32_F32 float
#define SC_KJOB_MEMBER32(kind, name, dims) SC_KIND32_##kind name dims;
typedef struct sc_kjob_f32 {
    SC_KJOB_FIELDS(SC_KJOB_MEMBER32)
} sc_kjob_f32;
#define SC_KJOB_FIELD_SIZE32(kind, name, dims) + sizeof(SC_KIND32_##kind dims)
SC_STATIC_CHECK(sc_kjob_f32_is_packed,
                sizeof(sc_kjob_f32) == (0 SC_KJOB_FIELDS(SC_KJOB_FIELD_SIZE32)));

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

/* One compiled program: per voxel type, since the kernels read the voxels
 * in their stored type (the volume is uploaded as it is). */
typedef struct sc_cl_program {
    cl_program program;
    cl_kernel kernels[SC_KERNELS];
    size_t group[SC_KERNELS][2]; /* work-group size of each kernel */
    int warm[SC_KERNELS];        /* launched once (see sc_opencl_render) */
    uint64_t key; /* hash of source and options: rebuilt when it changes */
} sc_cl_program;

/* The per-ray work counters the kernel writes, in this order. */
enum { RAY_SAMPLES, RAY_GRADIENT_SAMPLES, RAY_TF_LOOKUPS, RAY_COMPOSITES,
       RAY_TERMINATED, RAY_SKIPPED, RAY_COUNTERS };

struct segcast_opencl {
    void *library;            /* dlopen handle of the ICD loader */
    sc_cl_api api;
    /* The chosen device; `selection` is the request that chose it, so a
     * different request re-chooses. */
    int have_device;
    char selection[256];
    cl_platform_id platform;
    cl_device_id device;
    char device_name[128];
    int fp64;                 /* cl_khr_fp64: double composition, exact */
    cl_device_type device_type;
    cl_ulong max_alloc;
    cl_context context;
    cl_command_queue queue;
    sc_cl_program programs[SEGCAST_FLOAT32 + 1]; /* by segcast_dtype */
    /* Uploads, reused while the volume and the table stay the same. */
    uint64_t volume_id;
    cl_mem volume;
    cl_mem table;
    float *table_copy;        /* what `table` holds, to compare content */
    uint32_t table_entries;
    /* The empty-brick table (a 4-byte dummy when the job skips nothing),
     * and its host copy, compared by content like the table. */
    cl_mem empty;
    uint8_t *empty_copy;
    size_t empty_bytes;
    /* Per-frame buffers, grown as needed. */
    cl_mem image;             /* 4 floats per pixel */
    cl_mem counters;          /* RAY_COUNTERS ulongs per pixel */
    size_t pixels;
    cl_ulong *host_counters;  /* their host copy */
    size_t host_counter_pixels;
};

/* --- CL error names ------------------------------------------------------- */

static const char *cl_error_name(cl_int e)
{
    switch (e) {
#define N(x) case x: return #x;
    N(CL_SUCCESS) N(CL_DEVICE_NOT_FOUND) N(CL_DEVICE_NOT_AVAILABLE)
    N(CL_COMPILER_NOT_AVAILABLE) N(CL_MEM_OBJECT_ALLOCATION_FAILURE)
    N(CL_OUT_OF_RESOURCES) N(CL_OUT_OF_HOST_MEMORY) N(CL_PROFILING_INFO_NOT_AVAILABLE)
    N(CL_MEM_COPY_OVERLAP) N(CL_IMAGE_FORMAT_MISMATCH) N(CL_IMAGE_FORMAT_NOT_SUPPORTED)
    N(CL_BUILD_PROGRAM_FAILURE) N(CL_MAP_FAILURE) N(CL_MISALIGNED_SUB_BUFFER_OFFSET)
    N(CL_EXEC_STATUS_ERROR_FOR_EVENTS_IN_WAIT_LIST) N(CL_COMPILE_PROGRAM_FAILURE)
    N(CL_LINKER_NOT_AVAILABLE) N(CL_LINK_PROGRAM_FAILURE) N(CL_DEVICE_PARTITION_FAILED)
    N(CL_KERNEL_ARG_INFO_NOT_AVAILABLE) N(CL_INVALID_VALUE) N(CL_INVALID_DEVICE_TYPE)
    N(CL_INVALID_PLATFORM) N(CL_INVALID_DEVICE) N(CL_INVALID_CONTEXT)
    N(CL_INVALID_QUEUE_PROPERTIES) N(CL_INVALID_COMMAND_QUEUE) N(CL_INVALID_HOST_PTR)
    N(CL_INVALID_MEM_OBJECT) N(CL_INVALID_IMAGE_FORMAT_DESCRIPTOR)
    N(CL_INVALID_IMAGE_SIZE) N(CL_INVALID_SAMPLER) N(CL_INVALID_BINARY)
    N(CL_INVALID_BUILD_OPTIONS) N(CL_INVALID_PROGRAM) N(CL_INVALID_PROGRAM_EXECUTABLE)
    N(CL_INVALID_KERNEL_NAME) N(CL_INVALID_KERNEL_DEFINITION) N(CL_INVALID_KERNEL)
    N(CL_INVALID_ARG_INDEX) N(CL_INVALID_ARG_VALUE) N(CL_INVALID_ARG_SIZE)
    N(CL_INVALID_KERNEL_ARGS) N(CL_INVALID_WORK_DIMENSION) N(CL_INVALID_WORK_GROUP_SIZE)
    N(CL_INVALID_WORK_ITEM_SIZE) N(CL_INVALID_GLOBAL_OFFSET) N(CL_INVALID_EVENT_WAIT_LIST)
    N(CL_INVALID_EVENT) N(CL_INVALID_OPERATION) N(CL_INVALID_GL_OBJECT)
    N(CL_INVALID_BUFFER_SIZE) N(CL_INVALID_MIP_LEVEL) N(CL_INVALID_GLOBAL_WORK_SIZE)
    N(CL_INVALID_PROPERTY) N(CL_INVALID_IMAGE_DESCRIPTOR) N(CL_INVALID_COMPILER_OPTIONS)
    N(CL_INVALID_LINKER_OPTIONS) N(CL_INVALID_DEVICE_PARTITION_COUNT)
#undef N
    case -1001: return "CL_PLATFORM_NOT_FOUND_KHR";
    default: return "CL_UNKNOWN_ERROR";
    }
}

/* A failed CL call: SEGCAST_ERROR_BACKEND with the CL error's name, except
 * for the allocation failures, which are what they say. */
static segcast_status cl_fail(segcast_context *ctx, cl_int err, const char *what)
{
    segcast_status st = SEGCAST_ERROR_BACKEND;
    if (err == CL_OUT_OF_HOST_MEMORY) st = SEGCAST_ERROR_OUT_OF_MEMORY;
    return sc_fail(ctx, st, "segcast_render: opencl: %s: %s (%d)", what,
                   cl_error_name(err), (int)err);
}

/* --- Loader --------------------------------------------------------------- */

/* Opens the ICD loader and takes every entry point this file uses. */
static segcast_status load_library(segcast_context *ctx, struct segcast_opencl *cl,
                                   const char *caller)
{
    if (cl->library) return SEGCAST_OK;
    static const char *const names[] = {"libOpenCL.so.1", "libOpenCL.so"};
    const char *why = "not found";
    void *lib = NULL;
    for (size_t i = 0; i < sizeof names / sizeof names[0] && !lib; i++) {
        lib = dlopen(names[i], RTLD_NOW | RTLD_LOCAL);
        if (!lib) {
            const char *e = dlerror();
            if (e) why = e;
        }
    }
    if (!lib)
        return sc_fail(ctx, SEGCAST_ERROR_UNSUPPORTED, "%s: opencl: no OpenCL ICD loader "
                       "(libOpenCL.so.1 or libOpenCL.so): %s", caller, why);
    sc_cl_api api;
    void *sym;
#define SC_CL_LOAD(name, ret, args)                                                  \
    sym = dlsym(lib, #name);                                                         \
    if (!sym) {                                                                      \
        dlclose(lib);                                                                \
        return sc_fail(ctx, SEGCAST_ERROR_UNSUPPORTED, "%s: opencl: the ICD loader " \
                       "lacks %s (OpenCL 1.2 is required)", caller, #name);          \
    }                                                                                \
    /* ISO C has no cast from void * to a function pointer; POSIX makes the  \
     * representations equal, so the bytes are copied. */                           \
    memcpy(&api.name, &sym, sizeof api.name);
    SC_CL_FUNCTIONS(SC_CL_LOAD)
#undef SC_CL_LOAD
    cl->library = lib;
    cl->api = api;
    return SEGCAST_OK;
}

static segcast_status state_get(segcast_context *ctx, const char *caller,
                                struct segcast_opencl **out)
{
    *out = NULL;
    if (!ctx->opencl) {
        struct segcast_opencl *cl = sc_calloc(1, sizeof *cl);
        if (!cl)
            return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY, "%s: opencl: state: out of "
                           "memory", caller);
        ctx->opencl = cl;
    }
    segcast_status st = load_library(ctx, ctx->opencl, caller);
    if (st != SEGCAST_OK) return st;
    *out = ctx->opencl;
    return SEGCAST_OK;
}

/* --- Devices -------------------------------------------------------------- */

/* One device of the flat list: every platform's devices in the order the
 * loader gives them.  Indices of segcast_opencl_device_name and of
 * $SEGCAST_OPENCL_DEVICE count in this list. */
typedef struct sc_cl_device {
    cl_platform_id platform;
    cl_device_id device;
    cl_device_type type;
    char name[128]; /* "platform: device" */
} sc_cl_device;

/* Trims trailing blanks, which some drivers pad their names with. */
static void trim_right(char *s)
{
    size_t n = strlen(s);
    while (n > 0 && isspace((unsigned char)s[n - 1])) s[--n] = '\0';
}

static segcast_status list_devices(segcast_context *ctx, struct segcast_opencl *cl,
                                   const char *caller, sc_cl_device **out,
                                   size_t *count)
{
    const sc_cl_api *f = &cl->api;
    *out = NULL;
    *count = 0;
    cl_uint nplatforms = 0;
    cl_int err = f->clGetPlatformIDs(0, NULL, &nplatforms);
    /* The ICD loader answers CL_PLATFORM_NOT_FOUND_KHR when no driver is
     * installed: that is "unsupported here", not a failure. */
    if (err == -1001 || (err == CL_SUCCESS && nplatforms == 0))
        return sc_fail(ctx, SEGCAST_ERROR_UNSUPPORTED, "%s: opencl: no OpenCL platform "
                       "is installed (the ICD loader found no driver; e.g. the "
                       "Debian package pocl-opencl-icd provides one)", caller);
    if (err != CL_SUCCESS)
        return sc_fail(ctx, SEGCAST_ERROR_BACKEND, "%s: opencl: clGetPlatformIDs: %s (%d)",
                       caller, cl_error_name(err), (int)err);
    cl_platform_id *platforms = sc_malloc_array(nplatforms, sizeof *platforms);
    if (!platforms)
        return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY, "%s: opencl: platform list: out "
                       "of memory", caller);
    err = f->clGetPlatformIDs(nplatforms, platforms, NULL);
    if (err != CL_SUCCESS) {
        sc_free(platforms);
        return sc_fail(ctx, SEGCAST_ERROR_BACKEND, "%s: opencl: clGetPlatformIDs: %s (%d)",
                       caller, cl_error_name(err), (int)err);
    }
    sc_cl_device *list = NULL;
    size_t n = 0;
    segcast_status st = SEGCAST_OK;
    for (cl_uint p = 0; p < nplatforms && st == SEGCAST_OK; p++) {
        cl_uint ndev = 0;
        err = f->clGetDeviceIDs(platforms[p], CL_DEVICE_TYPE_ALL, 0, NULL, &ndev);
        if (err == CL_DEVICE_NOT_FOUND || ndev == 0) continue; /* an empty platform */
        if (err != CL_SUCCESS) {
            st = sc_fail(ctx, SEGCAST_ERROR_BACKEND, "%s: opencl: clGetDeviceIDs: %s (%d)",
                         caller, cl_error_name(err), (int)err);
            break;
        }
        cl_device_id *ids = sc_malloc_array(ndev, sizeof *ids);
        sc_cl_device *grown = ids ? sc_malloc_array(n + ndev, sizeof *grown) : NULL;
        if (!grown) {
            sc_free(ids);
            st = sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY, "%s: opencl: device list: out "
                         "of memory", caller);
            break;
        }
        if (n) memcpy(grown, list, n * sizeof *list);
        sc_free(list);
        list = grown;
        err = f->clGetDeviceIDs(platforms[p], CL_DEVICE_TYPE_ALL, ndev, ids, NULL);
        if (err != CL_SUCCESS) {
            sc_free(ids);
            st = sc_fail(ctx, SEGCAST_ERROR_BACKEND, "%s: opencl: clGetDeviceIDs: %s (%d)",
                         caller, cl_error_name(err), (int)err);
            break;
        }
        char pname[64] = "", dname[128] = "";
        f->clGetPlatformInfo(platforms[p], CL_PLATFORM_NAME, sizeof pname - 1, pname, NULL);
        pname[sizeof pname - 1] = '\0';
        trim_right(pname);
        for (cl_uint d = 0; d < ndev; d++) {
            sc_cl_device *e = &list[n++];
            e->platform = platforms[p];
            e->device = ids[d];
            e->type = 0;
            f->clGetDeviceInfo(ids[d], CL_DEVICE_TYPE, sizeof e->type, &e->type, NULL);
            memset(dname, 0, sizeof dname);
            f->clGetDeviceInfo(ids[d], CL_DEVICE_NAME, sizeof dname - 1, dname, NULL);
            trim_right(dname);
            /* 60 + 2 + 64 characters at most: within stats.device's 128. */
            snprintf(e->name, sizeof e->name, "%.60s: %.64s", pname, dname);
        }
        sc_free(ids);
    }
    sc_free(platforms);
    if (st != SEGCAST_OK) {
        sc_free(list);
        return st;
    }
    if (n == 0) {
        sc_free(list);
        return sc_fail(ctx, SEGCAST_ERROR_UNSUPPORTED, "%s: opencl: the OpenCL platforms "
                       "have no device", caller);
    }
    *out = list;
    *count = n;
    return SEGCAST_OK;
}

/* Case-insensitive substring test. */
static int contains_nocase(const char *hay, const char *needle)
{
    size_t nh = strlen(hay), nn = strlen(needle);
    for (size_t i = 0; i + nn <= nh; i++) {
        size_t j = 0;
        while (j < nn && tolower((unsigned char)hay[i + j]) ==
                             tolower((unsigned char)needle[j]))
            j++;
        if (j == nn) return 1;
    }
    return 0;
}

/* The request's device: an index if it is all digits, else the first
 * device whose "platform: device" contains it (ignoring case); an empty
 * request takes the first GPU, else the first CPU, else the first device. */
static segcast_status pick_device(segcast_context *ctx, const sc_cl_device *list,
                                  size_t n, const char *request, const char *source,
                                  size_t *chosen)
{
    if (!request[0]) {
        static const cl_device_type order[2] = {CL_DEVICE_TYPE_GPU, CL_DEVICE_TYPE_CPU};
        for (int o = 0; o < 2; o++)
            for (size_t i = 0; i < n; i++)
                if (list[i].type & order[o]) {
                    *chosen = i;
                    return SEGCAST_OK;
                }
        *chosen = 0;
        return SEGCAST_OK;
    }
    size_t digits = strspn(request, "0123456789");
    if (request[digits] == '\0') {
        unsigned long long index = strtoull(request, NULL, 10);
        if (digits > 18 || index >= n)
            return sc_fail(ctx, SEGCAST_ERROR_NOT_FOUND, "segcast_render: %s \"%.32s\": "
                           "no such OpenCL device index (there are %zu)", source,
                           request, n);
        *chosen = (size_t)index;
        return SEGCAST_OK;
    }
    for (size_t i = 0; i < n; i++)
        if (contains_nocase(list[i].name, request)) {
            *chosen = i;
            return SEGCAST_OK;
        }
    return sc_fail(ctx, SEGCAST_ERROR_NOT_FOUND, "segcast_render: %s \"%.64s\": no OpenCL "
                   "device name contains it (%zu devices; device 0 is \"%s\")", source,
                   request, n, list[0].name);
}

/* --- Device state --------------------------------------------------------- */

static void release_mem(struct segcast_opencl *cl, cl_mem *m)
{
    if (*m) cl->api.clReleaseMemObject(*m);
    *m = NULL;
}

static void release_program(struct segcast_opencl *cl, sc_cl_program *p)
{
    for (int m = 0; m < SC_KERNELS; m++) {
        if (p->kernels[m]) cl->api.clReleaseKernel(p->kernels[m]);
        p->kernels[m] = NULL;
    }
    if (p->program) cl->api.clReleaseProgram(p->program);
    p->program = NULL;
    p->key = 0;
    for (int m = 0; m < SC_KERNELS; m++) p->warm[m] = 0;
}

/* Releases everything that belongs to the chosen device. */
static void release_device(struct segcast_opencl *cl)
{
    if (!cl->have_device) return;
    for (size_t t = 0; t < sizeof cl->programs / sizeof cl->programs[0]; t++)
        release_program(cl, &cl->programs[t]);
    release_mem(cl, &cl->volume);
    release_mem(cl, &cl->table);
    release_mem(cl, &cl->empty);
    sc_free(cl->empty_copy);
    cl->empty_copy = NULL;
    cl->empty_bytes = 0;
    release_mem(cl, &cl->image);
    release_mem(cl, &cl->counters);
    sc_free(cl->host_counters);
    cl->host_counters = NULL;
    cl->host_counter_pixels = 0;
    sc_free(cl->table_copy);
    cl->table_copy = NULL;
    cl->table_entries = 0;
    cl->volume_id = 0;
    cl->pixels = 0;
    if (cl->queue) cl->api.clReleaseCommandQueue(cl->queue);
    if (cl->context) cl->api.clReleaseContext(cl->context);
    cl->queue = NULL;
    cl->context = NULL;
    cl->have_device = 0;
    cl->selection[0] = '\0';
}

void sc_opencl_context_free(struct segcast_opencl *cl)
{
    if (!cl) return;
    release_device(cl);
    if (cl->library) dlclose(cl->library);
    sc_free(cl);
}

/* Whether the device lists an extension (space-separated names): 1 or 0,
 * and -1 when the list could not be allocated (which must not pass for
 * "no", or a device with doubles would silently get the float kernel). */
static int has_extension(const sc_cl_api *f, cl_device_id device, const char *name)
{
    size_t size = 0;
    if (f->clGetDeviceInfo(device, CL_DEVICE_EXTENSIONS, 0, NULL, &size) != CL_SUCCESS ||
        size == 0)
        return 0;
    char *list = sc_malloc(size + 1);
    if (!list) return -1;
    int found = 0;
    if (f->clGetDeviceInfo(device, CL_DEVICE_EXTENSIONS, size, list, NULL) == CL_SUCCESS) {
        list[size] = '\0';
        size_t n = strlen(name);
        for (const char *s = list; (s = strstr(s, name)) != NULL; s += n)
            if ((s == list || s[-1] == ' ') && (s[n] == ' ' || s[n] == '\0')) {
                found = 1;
                break;
            }
    }
    sc_free(list);
    return found;
}

/* Makes the device of this request current: nothing to do when the same
 * request chose it before; else the old device's state goes and the new
 * one gets a context and an in-order queue. */
static segcast_status open_device(segcast_context *ctx, struct segcast_opencl *cl,
                                  const char *requested)
{
    const char *source = "settings->opencl_device";
    const char *request = requested;
    if (!request) {
        request = getenv("SEGCAST_OPENCL_DEVICE");
        source = "$SEGCAST_OPENCL_DEVICE";
    }
    if (!request) request = "";
    if (strlen(request) >= sizeof cl->selection)
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT, "segcast_render: %s: longer "
                       "than %zu characters", source, sizeof cl->selection - 1);
    if (cl->have_device && strcmp(cl->selection, request) == 0) return SEGCAST_OK;

    sc_cl_device *list;
    size_t n, chosen = 0;
    segcast_status st = list_devices(ctx, cl, "segcast_render", &list, &n);
    if (st != SEGCAST_OK) return st;
    st = pick_device(ctx, list, n, request, source, &chosen);
    if (st != SEGCAST_OK) {
        sc_free(list);
        return st;
    }
    /* Another request for the same device ("0" and its name) keeps the
     * compiled programs and uploads. */
    if (cl->have_device && list[chosen].device == cl->device) {
        sc_free(list);
        memcpy(cl->selection, request, strlen(request) + 1);
        return SEGCAST_OK;
    }
    release_device(cl);
    const sc_cl_api *f = &cl->api;
    cl->platform = list[chosen].platform;
    cl->device = list[chosen].device;
    cl->device_type = list[chosen].type;
    memcpy(cl->device_name, list[chosen].name, sizeof cl->device_name);
    sc_free(list);

    /* $SEGCAST_OPENCL_FP32 (non-empty) takes the float kernel even where
     * the device has doubles: the path of devices without cl_khr_fp64,
     * tested on PoCL. */
    const char *fp32 = getenv("SEGCAST_OPENCL_FP32");
    int fp64 = has_extension(f, cl->device, "cl_khr_fp64");
    if (fp64 < 0)
        return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY, "segcast_render: the OpenCL "
                       "device's extension list: out of memory");
    cl->fp64 = fp64 && !(fp32 && fp32[0]);
    cl->max_alloc = 0;
    f->clGetDeviceInfo(cl->device, CL_DEVICE_MAX_MEM_ALLOC_SIZE, sizeof cl->max_alloc,
                       &cl->max_alloc, NULL);
    cl_int err;
    cl_context_properties props[3] = {CL_CONTEXT_PLATFORM,
                                      (cl_context_properties)cl->platform, 0};
    cl->context = f->clCreateContext(props, 1, &cl->device, NULL, NULL, &err);
    if (!cl->context) return cl_fail(ctx, err, "clCreateContext");
    cl->queue = f->clCreateCommandQueue(cl->context, cl->device, 0, &err);
    if (!cl->queue) {
        f->clReleaseContext(cl->context);
        cl->context = NULL;
        return cl_fail(ctx, err, "clCreateCommandQueue");
    }
    cl->have_device = 1;
    memcpy(cl->selection, request, strlen(request) + 1);
    return SEGCAST_OK;
}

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
    snprintf(out, size, "-cl-std=CL1.2 -DSC_VOXEL=%s -DSC_FP64=%d -DSC_KJOB_SIZE=%u%s",
             voxel_cl_type(type), fp64,
             (unsigned)(fp64 ? sizeof(sc_kjob) : sizeof(sc_kjob_f32)),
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
    if (per_pixel) *per_pixel = 1;
    return kernel_names[index];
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
static segcast_status get_program(segcast_context *ctx, struct segcast_opencl *cl,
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
        release_program(cl, p);
        cl_int err;
        cl_program program = cl->api.clCreateProgramWithSource(
            cl->context, (cl_uint)count, sources, NULL, &err);
        if (!program) {
            st = cl_fail(ctx, err, "clCreateProgramWithSource");
        } else {
            err = cl->api.clBuildProgram(program, 1, &cl->device, options, NULL, NULL);
            if (err != CL_SUCCESS) {
                char log[1536];
                append_build_log(cl, program, log, sizeof log);
                st = sc_fail(ctx, SEGCAST_ERROR_BACKEND, "segcast_render: opencl: "
                             "clBuildProgram: %s (%d), options \"%s\"; build log:\n%s",
                             cl_error_name(err), (int)err, options, log);
                cl->api.clReleaseProgram(program);
            } else {
                p->program = program;
                for (int m = 0; m < SC_KERNELS && st == SEGCAST_OK; m++) {
                    p->kernels[m] = cl->api.clCreateKernel(program, kernel_names[m], &err);
                    if (!p->kernels[m]) {
                        st = cl_fail(ctx, err, kernel_names[m]);
                        break;
                    }
                    /* 8 x 8 unless the device cannot run that many at once
                     * (never seen: OpenCL devices allow 64 or more). */
                    size_t most = 0;
                    cl->api.clGetKernelWorkGroupInfo(p->kernels[m], cl->device,
                                                     CL_KERNEL_WORK_GROUP_SIZE,
                                                     sizeof most, &most, NULL);
                    size_t side = most >= SC_GROUP_SIDE * SC_GROUP_SIDE ? SC_GROUP_SIDE : 1;
                    p->group[m][0] = p->group[m][1] = side;
                }
                if (st == SEGCAST_OK) p->key = key;
                else release_program(cl, p);
            }
        }
    }
    for (size_t i = 0; loaded && i < count; i++) sc_free(loaded[i]);
    sc_free(loaded);
    sc_free(sources);
    if (st == SEGCAST_OK) *out = p;
    return st;
}

/* --- Uploads ---------------------------------------------------------------- */

/* A device buffer of `bytes`, checked against the device's largest
 * allocation first so that the message says which limit it is. */
static segcast_status make_buffer(segcast_context *ctx, struct segcast_opencl *cl,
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
        return cl_fail(ctx, err, where);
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
        return cl_fail(ctx, err, where);
    }
    return SEGCAST_OK;
}

/* The voxels, as stored, once per volume (volume ids are never reused). */
static segcast_status upload_volume(segcast_context *ctx, struct segcast_opencl *cl,
                                    const segcast_volume *v)
{
    if (cl->volume && cl->volume_id == v->id) return SEGCAST_OK;
    release_mem(cl, &cl->volume);
    cl->volume_id = 0;
    /* segcast_volume_create bounded the voxel count, so this cannot wrap. */
    size_t bytes = v->dims[0] * v->dims[1] * v->dims[2] * segcast_dtype_size(v->type);
    segcast_status st = make_buffer(ctx, cl, CL_MEM_READ_ONLY, bytes, "volume", &cl->volume);
    if (st == SEGCAST_OK) st = write_buffer(ctx, cl, cl->volume, bytes, v->data, "volume");
    if (st != SEGCAST_OK) {
        release_mem(cl, &cl->volume);
        return st;
    }
    cl->volume_id = v->id;
    return SEGCAST_OK;
}

/* The job's corrected table whenever its content differs from the last
 * upload (a new TF or a new step): comparing K entries costs nothing next
 * to a frame. */
static segcast_status upload_table(segcast_context *ctx, struct segcast_opencl *cl,
                                   const sc_table *t)
{
    size_t bytes = (size_t)t->entries * 4 * sizeof(float);
    if (cl->table && cl->table_entries == t->entries &&
        memcmp(cl->table_copy, t->rgba, bytes) == 0)
        return SEGCAST_OK;
    release_mem(cl, &cl->table);
    sc_free(cl->table_copy);
    cl->table_copy = NULL;
    cl->table_entries = 0;
    float *copy = sc_malloc(bytes);
    if (!copy)
        return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY, "segcast_render: opencl: table "
                       "copy of %u entries: out of memory", (unsigned)t->entries);
    memcpy(copy, t->rgba, bytes);
    segcast_status st = make_buffer(ctx, cl, CL_MEM_READ_ONLY, bytes, "table", &cl->table);
    if (st == SEGCAST_OK) st = write_buffer(ctx, cl, cl->table, bytes, copy, "table");
    if (st != SEGCAST_OK) {
        release_mem(cl, &cl->table);
        sc_free(copy);
        return st;
    }
    cl->table_copy = copy;
    cl->table_entries = t->entries;
    return SEGCAST_OK;
}

/* The job's empty-brick table, when it has one (else 4 zero bytes that the
 * kernels do not read), uploaded when its content changes: a new TF or step
 * gives a new table for the same volume. */
static segcast_status upload_empty(segcast_context *ctx, struct segcast_opencl *cl,
                                   const sc_render_job *job, sc_accel_bricks *bricks)
{
    static const uint8_t none[4] = {0, 0, 0, 0};
    memset(bricks, 0, sizeof *bricks);
    const uint8_t *data = none;
    size_t bytes = sizeof none;
    if (job->accel) {
        sc_accel_get_bricks(job, bricks);
        if (bricks->bricks[0] > UINT32_MAX || bricks->bricks[1] > UINT32_MAX)
            return sc_fail(ctx, SEGCAST_ERROR_LIMIT, "segcast_render: opencl: brick grid: "
                           "must fit 32 bits");
        data = bricks->empty;
        bytes = bricks->bricks[0] * bricks->bricks[1] * bricks->bricks[2];
    }
    if (cl->empty && cl->empty_bytes == bytes && memcmp(cl->empty_copy, data, bytes) == 0)
        return SEGCAST_OK;
    release_mem(cl, &cl->empty);
    sc_free(cl->empty_copy);
    cl->empty_copy = NULL;
    cl->empty_bytes = 0;
    uint8_t *copy = sc_malloc(bytes);
    if (!copy)
        return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY, "segcast_render: opencl: "
                       "empty-brick table of %zu bricks: out of memory", bytes);
    memcpy(copy, data, bytes);
    segcast_status st = make_buffer(ctx, cl, CL_MEM_READ_ONLY, bytes, "empty-brick table",
                                    &cl->empty);
    if (st == SEGCAST_OK)
        st = write_buffer(ctx, cl, cl->empty, bytes, copy, "empty-brick table");
    if (st != SEGCAST_OK) {
        release_mem(cl, &cl->empty);
        sc_free(copy);
        return st;
    }
    cl->empty_copy = copy;
    cl->empty_bytes = bytes;
    return SEGCAST_OK;
}

/* The image and counter buffers, grown to the frame. */
static segcast_status frame_buffers(segcast_context *ctx, struct segcast_opencl *cl,
                                    size_t pixels)
{
    if (cl->image && cl->counters && cl->pixels >= pixels) return SEGCAST_OK;
    release_mem(cl, &cl->image);
    release_mem(cl, &cl->counters);
    cl->pixels = 0;
    /* pixels <= 2^32, so neither product wraps a 64-bit size_t; on a
     * 32-bit size_t segcast_render already bounded 4 * pixels. */
    if (pixels > SIZE_MAX / (RAY_COUNTERS * sizeof(cl_ulong)))
        return sc_fail(ctx, SEGCAST_ERROR_LIMIT, "segcast_render: opencl: %zu pixels: "
                       "the counter buffer overflows size_t", pixels);
    segcast_status st = make_buffer(ctx, cl, CL_MEM_WRITE_ONLY, pixels * 4 * sizeof(float),
                                    "image", &cl->image);
    if (st == SEGCAST_OK)
        st = make_buffer(ctx, cl, CL_MEM_WRITE_ONLY,
                         pixels * RAY_COUNTERS * sizeof(cl_ulong), "counters",
                         &cl->counters);
    if (st != SEGCAST_OK) {
        release_mem(cl, &cl->image);
        release_mem(cl, &cl->counters);
        return st;
    }
    cl->pixels = pixels;
    return SEGCAST_OK;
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
    arg(a, sizeof(cl_mem), &cl->table);
    arg(a, sizeof(cl_mem), &cl->empty);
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

/* The host copy of the counters, grown to the band. */
static segcast_status host_counters(segcast_context *ctx, struct segcast_opencl *cl,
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

segcast_status sc_opencl_render(segcast_context *ctx, const sc_render_job *job,
                                segcast_stats *stats)
{
    double setup_start = sc_now_ms();
    struct segcast_opencl *cl;
    segcast_status st = state_get(ctx, "segcast_render", &cl);
    if (st != SEGCAST_OK) return st;
    st = open_device(ctx, cl, job->settings->opencl_device);
    if (st != SEGCAST_OK) return st;
    if (job->volume->dims[0] > UINT32_MAX || job->volume->dims[1] > UINT32_MAX ||
        job->volume->dims[2] > UINT32_MAX)
        return sc_fail(ctx, SEGCAST_ERROR_LIMIT, "segcast_render: opencl: volume dims: "
                       "must fit 32 bits");
    sc_cl_program *program;
    st = get_program(ctx, cl, job->volume->type, &program);
    if (st == SEGCAST_OK) st = upload_volume(ctx, cl, job->volume);
    if (st == SEGCAST_OK) st = upload_table(ctx, cl, &job->table);
    sc_accel_bricks bricks;
    if (st == SEGCAST_OK) st = upload_empty(ctx, cl, job, &bricks);

    const int method = (int)job->params.method;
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
    if (st == SEGCAST_OK) st = frame_buffers(ctx, cl, band_pixels);
    cl_ulong *counts = NULL;
    if (st == SEGCAST_OK) st = host_counters(ctx, cl, band_pixels, &counts);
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
        return cl_fail(ctx, a.err, where);
    }
    const size_t local[2] = {gx, gy};
    if (!program->warm[method]) {
        /* PoCL compiles the work-group function of a kernel at its first
         * launch (a second or so).  One work-group whose rows all lie below
         * the image does nothing else, and moves that into setup_ms. */
        cl_uint below = height;
        cl_int err = cl->api.clSetKernelArg(kernel, band_arg, sizeof below, &below);
        if (err == CL_SUCCESS)
            err = cl->api.clEnqueueNDRangeKernel(cl->queue, kernel, 2, NULL, local, local,
                                                 0, NULL, NULL);
        if (err == CL_SUCCESS) err = cl->api.clFinish(cl->queue);
        if (err != CL_SUCCESS) return cl_fail(ctx, err, "first launch");
        program->warm[method] = 1;
    }
    stats->setup_ms += sc_now_ms() - setup_start;

    /* The frame: one launch per band, its colour read straight into the
     * caller's image, its counters summed in pixel order. */
    double render_start = sc_now_ms();
    sc_counters total;
    memset(&total, 0, sizeof total);
    total.rays = (uint64_t)width * height;
    for (uint32_t y0 = 0, rows = 0; y0 < height && st == SEGCAST_OK; y0 += rows) {
        rows = height - y0 < band_rows ? height - y0 : band_rows;
        double band_start = sc_now_ms();
        size_t pixels = (size_t)rows * width;
        const size_t global[2] = {(width + gx - 1) / gx * gx, (rows + gy - 1) / gy * gy};
        cl_uint offset = y0;
        cl_int err = cl->api.clSetKernelArg(kernel, band_arg, sizeof offset, &offset);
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
            st = cl_fail(ctx, err, what);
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
            band_rows = band_rows_for((double)rows * scale, gy, max_rows);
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

/* --- Device queries ---------------------------------------------------------- */

/* A context for the queries when the caller gave none: the state lives
 * only for the call. */
static segcast_status with_devices(segcast_context *ctx, const char *caller,
                                   sc_cl_device **list, size_t *count,
                                   segcast_context *scratch)
{
    segcast_context *use = ctx ? ctx : scratch;
    struct segcast_opencl *cl;
    segcast_status st = state_get(use, caller, &cl);
    if (st != SEGCAST_OK) return st;
    return list_devices(use, cl, caller, list, count);
}

segcast_status segcast_opencl_device_count(segcast_context *ctx, size_t *count)
{
    static const char fn[] = "segcast_opencl_device_count";
    if (!count) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: count: is NULL", fn);
    *count = 0;
    segcast_context scratch;
    memset(&scratch, 0, sizeof scratch);
    sc_cl_device *list = NULL;
    size_t n = 0;
    segcast_status st = with_devices(ctx, fn, &list, &n, &scratch);
    sc_context_release(&scratch);
    sc_free(list);
    if (st != SEGCAST_OK) return st;
    *count = n;
    sc_clear(ctx);
    return SEGCAST_OK;
}

segcast_status segcast_opencl_device_name(segcast_context *ctx, size_t index,
                                          char *name, size_t size)
{
    static const char fn[] = "segcast_opencl_device_name";
    if (!name) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: name: is NULL", fn);
    if (size == 0)
        return sc_fail(ctx, SEGCAST_ERROR_INVALID_ARGUMENT, "%s: size 0: must be >= 1 "
                       "(room for the terminating NUL)", fn);
    name[0] = '\0';
    segcast_context scratch;
    memset(&scratch, 0, sizeof scratch);
    sc_cl_device *list = NULL;
    size_t n = 0;
    segcast_status st = with_devices(ctx, fn, &list, &n, &scratch);
    sc_context_release(&scratch);
    if (st == SEGCAST_OK && index >= n)
        st = sc_fail(ctx, SEGCAST_ERROR_NOT_FOUND, "%s: index %zu: there are %zu OpenCL "
                     "devices", fn, index, n);
    if (st == SEGCAST_OK) {
        snprintf(name, size, "%s", list[index].name);
        sc_clear(ctx);
    }
    sc_free(list);
    return st;
}
