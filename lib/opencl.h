/*
 * opencl.h -- what the OpenCL backend's files share (never installed):
 * the ICD loader's entry points, the per-context state (struct
 * segcast_opencl), and each file's entry points.  The files, by concern:
 *   opencl_loader.c   the ICD loader (dlopen), CL error names and messages
 *   opencl_device.c   platforms and devices: listing, choice, the context
 *                     and queue, the public device queries
 *   opencl_program.c  the program: sources (embedded or $SEGCAST_CL_DIR),
 *                     build options, build and cache, the nvptx helpers
 *   opencl_upload.c   device buffers: volume, table, empty bricks, frame
 *   opencl_launch.c   the backend (backend.h): job packing, kernel
 *                     arguments, warm-up, band launches, counters, stats
 *
 * The backend: TRC, adaptive SRC and fixed SRC as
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
 * Precision: float by default; $SEGCAST_OPENCL_FP64 (non-empty) takes
 * the double kernel on devices with cl_khr_fp64, the exact one.
 * Environment, for development and tests: $SEGCAST_CL_DIR (kernel files),
 * $SEGCAST_OPENCL_FP32 (non-empty: float even with $SEGCAST_OPENCL_FP64).
 */
#ifndef SEGCAST_OPENCL_H
#define SEGCAST_OPENCL_H

#define CL_TARGET_OPENCL_VERSION 120
#include "backend.h"
#include "internal.h"

#include <CL/cl.h>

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
 * indexed by segcast_method, then TRC for CPU devices, one work-item per
 * packet of SC_CL_PACKET pixels along a row (sc_cl_packet_job says when). */
#define SC_KERNELS 4
#define SC_KERNEL_TRC_PACKET 3
#define SC_CL_PACKET 4u
extern const char *const sc_cl_kernel_names[SC_KERNELS];

/* One compiled program: per voxel type, since the kernels read the voxels
 * in their stored type (the volume is uploaded as it is). */
typedef struct sc_cl_program {
    cl_program program;
    cl_kernel kernels[SC_KERNELS];
    size_t group[SC_KERNELS][2]; /* work-group size of each kernel */
    int warm[SC_KERNELS];        /* launched once (opencl_prepare) */
    uint64_t key; /* hash of source and options: rebuilt when it changes */
} sc_cl_program;

/* The per-ray work counters the kernel writes, in this order. */
enum { RAY_SAMPLES, RAY_GRADIENT_SAMPLES, RAY_TF_LOOKUPS, RAY_COMPOSITES,
       RAY_TERMINATED, RAY_SKIPPED, RAY_COUNTERS };

/* A buffer whose host copy tells whether new content differs. */
typedef struct sc_cl_cached {
    cl_mem mem;
    void *copy;
    size_t bytes;
} sc_cl_cached;

/* What prepare leaves for render_tiles (opencl_launch.c): one render's
 * kernel, its arguments set but the band's row offset, and the bands. */
typedef struct sc_cl_launch {
    cl_kernel kernel;
    cl_uint band_arg;         /* the index of the y_offset argument */
    size_t gx, gy;            /* work-group */
    uint32_t max_rows;        /* rows of the largest band */
    uint32_t band_rows;       /* rows of the first band */
    cl_ulong *counts;         /* the host copy of the counters */
    uint32_t per_item;        /* pixels of a work-item: 1, or SC_CL_PACKET */
} sc_cl_launch;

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
    /* The corrected TF table and the empty-brick table (a 4-byte dummy
     * when the job skips nothing), uploaded when their content changes. */
    sc_cl_cached table;
    sc_cl_cached empty;
    /* Per-frame buffers, grown as needed. */
    cl_mem image;             /* 4 floats per pixel */
    cl_mem counters;          /* RAY_COUNTERS ulongs per pixel */
    size_t pixels;
    cl_ulong *host_counters;  /* their host copy */
    size_t host_counter_pixels;
    sc_cl_launch launch;      /* the render in progress */
};
/* One device of the flat list: every platform's devices in the order the
 * loader gives them.  Indices of segcast_opencl_device_name and of
 * $SEGCAST_OPENCL_DEVICE count in this list. */
typedef struct sc_cl_device {
    cl_platform_id platform;
    cl_device_id device;
    cl_device_type type;
    char name[128]; /* "platform: device" */
} sc_cl_device;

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

/* opencl_loader.c */
const char *sc_cl_error_name(cl_int e);
/* A failed CL call: SEGCAST_ERROR_BACKEND with the CL error's name, except
 * for the allocation failures, which are what they say. */
segcast_status sc_cl_fail(segcast_context *ctx, cl_int err, const char *what);
/* The context's OpenCL state, created and its loader opened on first use. */
segcast_status sc_cl_state_get(segcast_context *ctx, const char *caller,
                               struct segcast_opencl **out);

/* opencl_device.c */
segcast_status sc_cl_list_devices(segcast_context *ctx, struct segcast_opencl *cl,
                                  const char *caller, sc_cl_device **out, size_t *count);
/* Makes the device of this request current (settings.opencl_device, else
 * $SEGCAST_OPENCL_DEVICE, else the first GPU, else the first CPU). */
segcast_status sc_cl_open_device(segcast_context *ctx, struct segcast_opencl *cl,
                                 const char *requested);
void sc_cl_release_mem(struct segcast_opencl *cl, cl_mem *m);
void sc_cl_release_program(struct segcast_opencl *cl, sc_cl_program *p);

/* opencl_program.c: the program for a voxel type, built on first use. */
segcast_status sc_cl_get_program(segcast_context *ctx, struct segcast_opencl *cl,
                                 segcast_dtype type, sc_cl_program **out);

/* opencl_upload.c */
segcast_status sc_cl_make_buffer(segcast_context *ctx, struct segcast_opencl *cl,
                                 cl_mem_flags flags, size_t bytes, const char *what,
                                 cl_mem *out);
segcast_status sc_cl_upload_volume(segcast_context *ctx, struct segcast_opencl *cl,
                                   const segcast_volume *v);
segcast_status sc_cl_upload_table(segcast_context *ctx, struct segcast_opencl *cl,
                                  const sc_table *t);
segcast_status sc_cl_upload_empty(segcast_context *ctx, struct segcast_opencl *cl,
                                  const sc_render_job *job);
void sc_cl_release_cached(struct segcast_opencl *cl, sc_cl_cached *c);
segcast_status sc_cl_frame_buffers(segcast_context *ctx, struct segcast_opencl *cl,
                                   size_t pixels);
segcast_status sc_cl_host_counters(segcast_context *ctx, struct segcast_opencl *cl,
                                   size_t pixels, cl_ulong **out);

#endif /* SEGCAST_OPENCL_H */
