/*
 * opencl_device.c -- OpenCL platforms and devices: the list, the choice, the context and queue, the public device queries (opencl.h lists the files).
 */
#include "opencl.h"

#include <stdio.h>
#include <string.h>
#include <ctype.h>
#include <dlfcn.h>
#include <stdlib.h>

/* --- Devices -------------------------------------------------------------- */


/* Trims trailing blanks, which some drivers pad their names with. */
static void trim_right(char *s)
{
    size_t n = strlen(s);
    while (n > 0 && isspace((unsigned char)s[n - 1])) s[--n] = '\0';
}

segcast_status sc_cl_list_devices(segcast_context *ctx, struct segcast_opencl *cl,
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
                       caller, sc_cl_error_name(err), (int)err);
    cl_platform_id *platforms = sc_malloc_array(nplatforms, sizeof *platforms);
    if (!platforms)
        return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY, "%s: opencl: platform list: out "
                       "of memory", caller);
    err = f->clGetPlatformIDs(nplatforms, platforms, NULL);
    if (err != CL_SUCCESS) {
        sc_free(platforms);
        return sc_fail(ctx, SEGCAST_ERROR_BACKEND, "%s: opencl: clGetPlatformIDs: %s (%d)",
                       caller, sc_cl_error_name(err), (int)err);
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
                         caller, sc_cl_error_name(err), (int)err);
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
                         caller, sc_cl_error_name(err), (int)err);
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

void sc_cl_release_mem(struct segcast_opencl *cl, cl_mem *m)
{
    if (*m) cl->api.clReleaseMemObject(*m);
    *m = NULL;
}

void sc_cl_release_program(struct segcast_opencl *cl, sc_cl_program *p)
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
        sc_cl_release_program(cl, &cl->programs[t]);
    sc_cl_release_mem(cl, &cl->volume);
    sc_cl_release_cached(cl, &cl->table);
    sc_cl_release_cached(cl, &cl->empty);
    sc_cl_release_mem(cl, &cl->image);
    sc_cl_release_mem(cl, &cl->counters);
    sc_free(cl->host_counters);
    cl->host_counters = NULL;
    cl->host_counter_pixels = 0;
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
segcast_status sc_cl_open_device(segcast_context *ctx, struct segcast_opencl *cl,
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
    segcast_status st = sc_cl_list_devices(ctx, cl, "segcast_render", &list, &n);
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

    /* Float by default: GPUs run doubles at a fraction of the float rate,
     * and PoCL's float kernel is about 2.5x faster than its double one.
     * $SEGCAST_OPENCL_FP64 (non-empty) takes the double kernel where the
     * device has cl_khr_fp64: the scalar oracle bit for bit.
     * $SEGCAST_OPENCL_FP32 (non-empty) forces float even then. */
    const char *fp64_env = getenv("SEGCAST_OPENCL_FP64");
    const char *fp32 = getenv("SEGCAST_OPENCL_FP32");
    int fp64 = has_extension(f, cl->device, "cl_khr_fp64");
    if (fp64 < 0)
        return sc_fail(ctx, SEGCAST_ERROR_OUT_OF_MEMORY, "segcast_render: the OpenCL "
                       "device's extension list: out of memory");
    cl->fp64 = fp64 && fp64_env && fp64_env[0] && !(fp32 && fp32[0]);
    cl->max_alloc = 0;
    f->clGetDeviceInfo(cl->device, CL_DEVICE_MAX_MEM_ALLOC_SIZE, sizeof cl->max_alloc,
                       &cl->max_alloc, NULL);
    cl_int err;
    cl_context_properties props[3] = {CL_CONTEXT_PLATFORM,
                                      (cl_context_properties)cl->platform, 0};
    cl->context = f->clCreateContext(props, 1, &cl->device, NULL, NULL, &err);
    if (!cl->context) return sc_cl_fail(ctx, err, "clCreateContext");
    cl->queue = f->clCreateCommandQueue(cl->context, cl->device, 0, &err);
    if (!cl->queue) {
        f->clReleaseContext(cl->context);
        cl->context = NULL;
        return sc_cl_fail(ctx, err, "clCreateCommandQueue");
    }
    cl->have_device = 1;
    memcpy(cl->selection, request, strlen(request) + 1);
    return SEGCAST_OK;
}

/* --- Device queries ---------------------------------------------------------- */

/* A context for the queries when the caller gave none: the state lives
 * only for the call. */
static segcast_status with_devices(segcast_context *ctx, const char *caller,
                                   sc_cl_device **list, size_t *count)
{
    *list = NULL;
    *count = 0;
    segcast_context scratch;
    memset(&scratch, 0, sizeof scratch);
    segcast_context *use = ctx ? ctx : &scratch;
    struct segcast_opencl *cl;
    segcast_status st = sc_cl_state_get(use, caller, &cl);
    if (st == SEGCAST_OK) st = sc_cl_list_devices(use, cl, caller, list, count);
    sc_context_release(&scratch);
    return st;
}

segcast_status segcast_opencl_device_count(segcast_context *ctx, size_t *count)
{
    static const char fn[] = "segcast_opencl_device_count";
    if (!count) return sc_fail(ctx, SEGCAST_ERROR_NULL_ARGUMENT, "%s: count: is NULL", fn);
    *count = 0;
    sc_cl_device *list;
    size_t n;
    segcast_status st = with_devices(ctx, fn, &list, &n);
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
    sc_cl_device *list;
    size_t n;
    segcast_status st = with_devices(ctx, fn, &list, &n);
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
