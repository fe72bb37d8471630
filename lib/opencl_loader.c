/*
 * opencl_loader.c -- the OpenCL ICD loader, opened at run time, and CL errors (opencl.h lists the files).
 */
#include "opencl.h"

#include <stdio.h>
#include <string.h>
#include <dlfcn.h>

/* --- CL error names ------------------------------------------------------- */

const char *sc_cl_error_name(cl_int e)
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
segcast_status sc_cl_fail(segcast_context *ctx, cl_int err, const char *what)
{
    segcast_status st = SEGCAST_ERROR_BACKEND;
    if (err == CL_OUT_OF_HOST_MEMORY) st = SEGCAST_ERROR_OUT_OF_MEMORY;
    return sc_fail(ctx, st, "segcast_render: opencl: %s: %s (%d)", what,
                   sc_cl_error_name(err), (int)err);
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

segcast_status sc_cl_state_get(segcast_context *ctx, const char *caller,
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
