/*
 * internal.h -- what the library's files share and nothing more.
 *
 * Object layouts of the public handles, the per-context error message, the
 * per-render job that every backend (scalar, SIMD, OpenCL) consumes, and the
 * one dispatch point for CPU tile renderers.  Never installed.
 */
#ifndef SEGCAST_INTERNAL_H
#define SEGCAST_INTERNAL_H

#ifndef SEGCAST_BUILDING
#define SEGCAST_BUILDING 1
#endif
#include "segcast.h"

#include "kernel/clip.h"
#include "kernel/shade.h"

#include <pthread.h>
#include <stdarg.h>

/* The code shared with the OpenCL kernels (lib/kernel/types.h lists it).
 * The host composer shades visible samples through render_scalar.c's
 * sc_lit_sample (kernel/compose.h's SC_LIT_SAMPLE hook). */
struct sc_lit_ray;
struct sc_counters;
float sc_lit_sample(const struct sc_lit_ray *lit, int64_t at, float rgb[3], float alpha,
                    struct sc_counters *k);
#define SC_LIT_SAMPLE(lit, at, rgb, alpha, k) sc_lit_sample(lit, at, rgb, alpha, k)
#include "kernel/compose.h"
#include "kernel/job.h"
#include "kernel/ray.h"
#include "kernel/tolerance.h"

#if defined(__GNUC__)
#define SC_PRINTF(a, b) __attribute__((format(printf, a, b)))
#else
#define SC_PRINTF(a, b)
#endif

/* --- Context and errors (context.c) --------------------------------------- */

struct segcast_opencl; /* opencl.c: platform, device, queue, program cache */

struct segcast_context {
    char message[2048];             /* last error, "" after success */
    struct segcast_opencl *opencl;  /* NULL until the OpenCL backend is used */
    struct sc_accel_cache *accel_cache; /* accel.c: the empty-brick table of
                                           the last render; NULL until then */
    /* Set by segcast_sample_benchmark (sample_benchmark.c) around the one
     * segcast_render call it makes, 0 otherwise: the CPU dispatch then
     * hands out the ISA's sampling function instead of its tile renderer,
     * so the microbenchmark runs in the render's own job and tile loop. */
    int sampling_only;
    struct sc_tol_cache *tol_cache; /* tolerance.c: the neighbour slopes of
                                       the last volume; NULL until then */
};

/* Records a formatted message in ctx (when ctx is not NULL) and returns
 * status, so that call sites read `return sc_fail(ctx, ST, "...", ...);`.
 * Messages name the function and argument: "segcast_render: width 0: must be
 * in 1..65536". */
segcast_status sc_fail(segcast_context *ctx, segcast_status status,
                       const char *fmt, ...) SC_PRINTF(3, 4);
/* Clears the message at the start of a successful call. */
void sc_clear(segcast_context *ctx);
/* Frees what a context caches (OpenCL state, the empty-space grid), not the
 * context: the end of a scratch context on the stack, which stands in for
 * a NULL one (segcast.h, "Errors"). */
void sc_context_release(segcast_context *ctx);

/* Every allocation of the library goes through these (alloc.c), so that a
 * test build can make the n-th allocation fail and check that each failure
 * returns SEGCAST_ERROR_OUT_OF_MEMORY and leaks nothing.  sc_calloc and
 * sc_malloc_array check count * size for overflow. */
void *sc_malloc(size_t size);
void *sc_calloc(size_t count, size_t size);
void *sc_malloc_array(size_t count, size_t size);
void sc_free(void *p);
#ifdef SEGCAST_FAULT_INJECTION
/* Test builds only (make check-sanitize): makes the n-th next allocation
 * fail (n = 0: the very next one), once; n < 0 disarms.  Returns the
 * countdown it replaces, so sc_alloc_fail_after(-1) >= 0 after a call means
 * the armed failure was never reached.  sc_alloc_live() counts allocations
 * not yet freed, to prove that failure paths leak nothing. */
long sc_alloc_fail_after(long n);
long sc_alloc_live(void);
#endif

/* Monotonic wall clock in milliseconds. */
double sc_now_ms(void);

/* Reference counts (atomic, GCC/Clang builtins; fine under -std=c99). */
static inline void sc_ref_inc(int *refs) { __atomic_add_fetch(refs, 1, __ATOMIC_RELAXED); }
static inline int sc_ref_dec(int *refs) { return __atomic_sub_fetch(refs, 1, __ATOMIC_ACQ_REL); }

/* A process-wide unique id for a new volume or TF, so that caches (OpenCL
 * uploads, empty-space tables) can tell objects apart even when an address
 * is reused.  Atomic counter; ids start at 1. */
uint64_t sc_next_id(void);

/* --- Handles -------------------------------------------------------------- */

struct sc_accel; /* empty-space data of a volume (accel.c) */
void sc_accel_free(struct sc_accel *accel);

struct segcast_volume {
    int refs;
    uint64_t id;
    segcast_dtype type;
    size_t dims[3];
    double spacing[3];
    /* Index to world: w = origin + direction * diag(spacing) * index, the
     * direction row-major and orthonormal (orientation.c).  identity: origin
     * 0 and direction I, where world and local frame are one and a render
     * uses the camera as given. */
    double origin[3];
    double direction[9];
    int identity;
    const void *data;   /* the voxels, borrowed or == owned */
    void *owned;        /* NULL when borrowed */
    double min_value, max_value;   /* NaNs ignored; 0, 0 if all NaN */
    /* Built lazily, at most once, by the first render that needs it; the
     * mutex makes that safe when contexts share the volume. */
    pthread_mutex_t accel_lock;
    struct sc_accel *accel;
    uint32_t *gradients;   /* gradients.c, under accel_lock as well */
};

struct segcast_tf {
    int refs;
    uint64_t id;
    size_t entries;
    float *rgba;        /* entries * 4: r, g, b, a (not premultiplied) */
    double lo, hi, unit;
};

struct segcast_camera {
    segcast_projection projection;
    double eye[3], center[3], up_given[3];
    double param;       /* view height or fov in degrees */
    /* Orthonormal basis derived at creation: */
    double dir[3];      /* unit, eye -> center */
    double up[3];       /* unit, orthogonal to dir */
    double right[3];    /* dir x up */
};

/* --- Orientation (orientation.c) ------------------------------------------ */

/* Checks a direction matrix (finite, orthonormal within
 * SEGCAST_DIRECTION_TOLERANCE) and writes the orthonormal matrix the
 * volume keeps: the given one when it is orthonormal to rounding, else its
 * polar factor.  fn names the public caller in messages. */
segcast_status sc_direction_prepare(segcast_context *ctx, const char *fn,
                                    const double direction[9], double out[9]);
/* A point of the volume's local frame (index * spacing) in world
 * coordinates: origin + direction * local. */
void sc_local_to_world(const segcast_volume *v, const double local[3], double world[3]);
/* The world camera moved rigidly into the volume's local frame: points by
 * D^T (p - origin), vectors (dir, up, right, the given up) by D^T. */
void sc_camera_to_local(const segcast_volume *v, const segcast_camera *world,
                        segcast_camera *local);

/* --- Classification (classify.c, inline lookup in compose.h) -------------- */

/* The TF table of one render (sc_table): kernel/classify.h. */
segcast_status sc_table_build(segcast_context *ctx, const segcast_tf *tf,
                              double dt_over_unit, sc_table *out);
void sc_table_free(sc_table *table);
/* The table position of value v, as sc_classify computes it (float),
 * clamped to the table, with NaN sent to `nan_to` so that a caller's bound
 * over a value range (accel.c's empty bricks, tolerance.c's plan) stays
 * conservative. */
float sc_table_position(const sc_table *t, float v, float nan_to);

/* --- Composition (compose.h) ---------------------------------------------- */

/* sc_compose_params and sc_counters: kernel/compose.h. */

void sc_counters_add(sc_counters *into, const sc_counters *add);
void sc_counters_to_stats(const sc_counters *k, segcast_stats *stats);

/* Translates validated public settings into composer parameters. */
void sc_compose_params_init(sc_compose_params *p, const segcast_settings *s,
                            const sc_table *table);
/* dt / unit for the classification table: the step's, or 1 for the
 * blend modes that classify a reduced value with the TF's own opacity
 * (segcast.h, "Blend modes"). */
double sc_table_exponent(const segcast_settings *s, double dt_over_unit);
/* Validates public settings (shared by render and composite); the caller
 * name goes into the message. */
segcast_status sc_settings_check(segcast_context *ctx, const char *caller,
                                 const segcast_settings *s);
/* The size of the 0.2 settings (the first sized layout): the end of its
 * last field, progress_user, which stays where it is as fields are
 * appended (segcast.h, "How the two public structs grow"). */
#define SC_SETTINGS_SIZE_0_2 (offsetof(segcast_settings, progress_user) + sizeof(void *))
/* Reads the caller's settings, of any size a header had (settings->size),
 * into a full struct *out, the defaults standing in for the fields the
 * caller's header lacked, and validates them (sc_settings_check). */
segcast_status sc_settings_read(segcast_context *ctx, const char *caller,
                                const segcast_settings *given, segcast_settings *out);
/* stats == NULL, or stats->size at least the first sized layout (0.2). */
segcast_status sc_stats_check(segcast_context *ctx, const char *caller,
                              const segcast_stats *stats);
/* Copies *full into the caller's *dst up to dst->size bytes, which it keeps. */
void sc_stats_write(segcast_stats *dst, const segcast_stats *full);

/* --- Progress and cancellation (progress.c) ------------------------------- */

/* The progress state of one render.  Every call of the callback happens in
 * the thread that called segcast_render; `cancelled` is also read by the
 * workers (atomically). */
typedef struct sc_progress {
    segcast_progress_fn fn;  /* NULL: no callback, never cancelled */
    void *user;
    double last_ms;          /* time of the last call */
    int cancelled;           /* set once the callback returned non-zero */
} sc_progress;

/* Starts a render: the call with fraction 0. */
void sc_progress_begin(sc_progress *p, const segcast_settings *s);
/* After a tile (band): calls with done / total (kept below 1) when the
 * interval has passed.  Returns nonzero once the render is cancelled. */
int sc_progress_step(sc_progress *p, uint64_t done, uint64_t total);
/* The image is complete: the call with fraction 1.  Returns nonzero when
 * the render was (or is now) cancelled. */
int sc_progress_end(sc_progress *p);
/* Whether the render is cancelled; from any thread. */
int sc_progress_cancelled(const sc_progress *p);

/* --- Rendering (render.c, camera.c, sample.c) ----------------------------- */

/* One ray (sc_ray_span): kernel/ray.h. */

/* Everything a backend needs for one render, prepared once by
 * segcast_render (render.c) after all validation. */
typedef struct sc_render_job {
    const segcast_volume *volume;
    const segcast_tf *tf;
    const segcast_camera *camera;    /* in the volume's local frame (the
                                        caller's camera moved by D^T), so
                                        every backend works in index space */
    const segcast_settings *settings;
    uint32_t width, height;
    float *rgba;                 /* output, 4 * width * height */
    double dt;                   /* world units */
    sc_table table;
    sc_compose_params params;    /* params.table == &table */
    /* The sampled box in index coordinates, and whether each upper face is
     * closed (the volume's last index) or half-open (an interior face). */
    double box_lo[3], box_hi[3];
    int hi_closed[3];
    double view_height, view_width;
    uint32_t tile_size;
    uint32_t threads;            /* resolved (>= 1) */
    const void *accel;           /* sc_accel_prepare; NULL: no skipping */
    sc_progress *progress;       /* the callback's state (never NULL) */
    /* What the kernels read (kernel/job.h): the fields above in the form
     * the shared ray and composition code takes; sc_job_prepare_kernel. */
    sc_kjob kernel;
    int lit;                     /* shade or gradient opacity: gradients
                                    of visible samples are taken */
    const struct sc_accel *range_grid; /* sc_accel_range_prepare; NULL:
                                    projections take every point */
    sc_shade shade;              /* sc_lighting_setup */
    sc_clip clip;                /* sc_clipping_setup */
    const uint32_t *gradients;   /* sc_gradients_prepare; NULL: none */
    const struct sc_tol_plan *tol; /* the tolerance mode's plan
                                    (sc_tolerance_plan); NULL: off */
} sc_render_job;

/* Fills job->kernel from the other fields (camera, volume, box, dt, view,
 * image size, params, table, accel): after they are set, before any ray.
 * segcast_render does it. */
void sc_job_prepare_kernel(sc_render_job *job);
/* *out made from the job's other fields, as sc_job_prepare_kernel makes
 * job->kernel. */
void sc_job_kernel_fill(const sc_render_job *job, sc_kjob *out);
/* job->kernel; for a job built by hand without sc_job_prepare_kernel
 * (kernel.width == 0), *scratch filled from its fields. */
const sc_kjob *sc_job_kernel(const sc_render_job *job, sc_kjob *scratch);

/* The lighting of a job (lighting.c): job->lit and job->shade from the
 * settings, the job's camera (in the volume's local frame) and the TF. */
void sc_lighting_setup(sc_render_job *job);
/* The packed central differences of a uint8 volume for the SIMD shading
 * (gradients.c): job->gradients on a lit job of a uint8 volume, built once
 * per volume; NULL where there is none (or no memory for one: the SIMD
 * renderers then take the differences from the voxels).  Adds its time to
 * *setup_ms. */
void sc_gradients_prepare(sc_render_job *job, double *setup_ms);
/* The clipping planes of the settings in the volume's index frame
 * (clipping.c). */
void sc_clipping_setup(const segcast_volume *v, const segcast_settings *s, sc_clip *clip);

/* Sets pixels [x0, x1) x [y0, y1) of job->rgba to the background: what a
 * cancelled render leaves where it did not render. */
void sc_job_fill_background(const sc_render_job *job, uint32_t x0, uint32_t y0,
                            uint32_t x1, uint32_t y1);

/* The span of pixel (x, y): camera ray, box clipping with t >= 0 and the
 * region's half-open faces.  Returns 1 when it has at least one sample. */
int sc_job_ray(const sc_render_job *job, uint32_t x, uint32_t y,
               sc_ray_span *span);

/* Trilinear sample at index coordinates (inside the closed box; positions
 * are clamped to it).  Converts the voxel type to float. */
float sc_sample_trilinear(const segcast_volume *v, double x, double y, double z);
/* Gradient magnitude from central differences of the trilinear field one
 * voxel apart along each axis (clamped to the box), in data units/voxel. */
float sc_gradient_magnitude(const segcast_volume *v, double x, double y, double z);
/* The gradient vector itself, g[a] along index axis a (shading). */
void sc_gradient(const segcast_volume *v, double x, double y, double z, float g[3]);

/* A CPU tile renderer: renders pixels [x0, x1) x [y0, y1) of the job into
 * job->rgba and adds its work to *k.  One per ISA; the scalar one
 * (render_scalar.c) is the reference the others are tested against. */
typedef void (*sc_tile_fn)(const sc_render_job *job, uint32_t x0, uint32_t y0,
                           uint32_t x1, uint32_t y1, sc_counters *k);

void sc_render_tile_scalar(const sc_render_job *job, uint32_t x0, uint32_t y0,
                           uint32_t x1, uint32_t y1, sc_counters *k);

/* The one dispatch point (dispatch.c): resolves settings->isa (AUTO and
 * $SEGCAST_ISA), checks support, and returns the tile function and the
 * ISA used for this volume and these settings (a volume the SIMD renderers
 * do not take, or settings that need the scalar renderer, are rendered by
 * the scalar one, and *used says so: stats.isa names the code that ran).
 * With ctx->sampling_only, the function is that ISA's sampler (below).
 * SEGCAST_ERROR_UNSUPPORTED when the requested ISA cannot run here. */
segcast_status sc_dispatch_tile_fn(segcast_context *ctx, const segcast_settings *settings,
                                   const segcast_volume *volume, sc_tile_fn *fn,
                                   segcast_isa *used);
/* Whether the SIMD renderers take a volume of these dims: their gathers
 * use 32-bit element offsets, so more than 2^31 - 8 voxels do not fit, and
 * a dimension of 1 leaves no sample to take.  The SIMD tile functions hand
 * any other volume to the scalar renderer themselves. */
int sc_simd_takes_volume(const size_t dims[3]);

/* --- The tolerance mode (tolerance.c) ------------------------------------ */

/* The plan of one render: per brick of the min/max grid what the march
 * does there (kernel/tolerance.h), bricks == NULL for a flat volume. */
typedef struct sc_tol_plan {
    sc_tol_brick *bricks;
    size_t count;
    sc_tol_params params;
    sc_table tables[SC_TOL_CLASSES]; /* [0]: the job's (not owned) */
    /* The job's table with log2(1 - alpha) in place of alpha, for the
     * SIMD lanes (lib/simd/loop_tolerance.h); NULL for the scalar ISA. */
    float *log_rgba;
} sc_tol_plan;
/* The settings the tolerance chooses, before the table is built: with
 * tolerance 0 TRC at the given step with early_stop 1; with tolerance > 0
 * TRC's lattice at the planner's step and the early termination of the
 * tolerance's termination share (segcast.h, "Tolerance mode"). */
void sc_tolerance_settings(const segcast_tf *tf, segcast_settings *s);
/* The plan for a job in the tolerance mode (job->table and
 * job->range_grid prepared), with the SIMD lanes' table when `simd`; adds
 * its time to *setup_ms.  Free it with
 * sc_tolerance_plan_free. */
segcast_status sc_tolerance_plan(segcast_context *ctx, sc_render_job *job, int simd,
                                 sc_tol_plan *plan, double *setup_ms);
void sc_tolerance_plan_free(sc_tol_plan *plan);
/* One raster pass (dir +1 forward, -1 backward, x fastest) of accel.c's
 * chessboard distance transform over n bricks: d[b] = min(d[b], 1 + d of
 * its 13 neighbours visited before it), capped at 255. */
void sc_chessboard_pass(const size_t n[3], uint8_t *d, int dir);
/* Frees a context's cache (segcast_context_destroy); NULL is a no-op. */
struct sc_tol_cache;
void sc_tolerance_cache_free(struct sc_tol_cache *cache);

/* --- Empty-space skipping (accel.c) -------------------------------------- */

/* Per render: sets job->accel to the data that sc_accel_next needs (a
 * min/max brick grid of the volume, built once per volume under
 * accel_lock, and which bricks the job's table maps to zero opacity), or
 * leaves it NULL when skipping is off or cannot pay.  Adds its time to
 * *setup_ms.  The per-render part is owned by the context (cached while the
 * volume, TF and step stay the same) and freed with it. */
segcast_status sc_accel_prepare(segcast_context *ctx, sc_render_job *job,
                                double *setup_ms);
/* The first lattice index >= k of this span whose sample may be visible,
 * k1 + 1 when none is: every lattice point in [k, result) lies in a brick
 * whose values all classify to alpha = 0.  Backends use it as follows:
 *   TRC: jump to the result (exact: those samples composite nothing);
 *   fixed SRC: a segment whose representative (fixed_lattice.h: max(j n,
 *     kv), which for a region's first segment may lie before k0) is at a
 *     point < the result composites nothing; from a lattice start j n,
 *     jump to the first start >= the result (exact: the skipped segments'
 *     single samples are transparent);
 *   adaptive SRC: when the result is > k, close the open segment first,
 *     then jump (a skipped run ends a segment, as a change of value would).
 * The skipped lattice points are counted in skipped_samples. */
int64_t sc_accel_next(const sc_render_job *job, const sc_ray_span *span,
                      int64_t k);
/* The other half of the walk, for renderers that check a bound per sample
 * instead of calling sc_accel_next at each one: the first lattice index >=
 * k of this span that lies in a skippable brick, k1 + 1 when none does.
 * Every lattice point in [k, result) may be visible; job->accel != NULL. */
int64_t sc_accel_run_end(const sc_render_job *job, const sc_ray_span *span,
                         int64_t k);
/* Projections (MIP, MinIP): job->range_grid from the volume's min/max
 * brick grid (built once per volume), NULL for a flat volume.  Then
 * sc_accel_brick_last gives, for lattice point k of the span, the last
 * lattice point (<= k1) in k's brick and the brick's value range, widened
 * to bound every trilinear sample in it (NaN voxels ignored; +inf, -inf
 * for a brick of NaN alone).  A brick whose maximum is at most a ray's
 * running maximum cannot change a MIP (segcast.h, "Blend modes"). */
segcast_status sc_accel_range_prepare(segcast_context *ctx, sc_render_job *job,
                                      double *setup_ms);
int64_t sc_accel_brick_last(const sc_render_job *job, const sc_ray_span *span, int64_t k,
                            float range[2]);
/* The grid itself, for the tolerance mode's planner (tolerance.c): brick
 * (bx, by, bz) at bx + bricks[0] (by + bricks[1] bz) covers the cells
 * [b << log2_size, (b + 1) << log2_size) per axis; range[2 i], range[2 i +
 * 1] are its unpadded min and max (+inf, -inf: NaN alone).
 * job->range_grid != NULL. */
typedef struct sc_accel_ranges {
    size_t bricks[3], count;
    const float *range;
    unsigned log2_size;
} sc_accel_ranges;
void sc_accel_range_grid(const sc_render_job *job, sc_accel_ranges *out);
/* Frees a context's cache (segcast_context_destroy); NULL is a no-op. */
struct sc_accel_cache;
void sc_accel_cache_free(struct sc_accel_cache *cache);
/* The brick table of a job with job->accel != NULL, for vector renderers
 * that test each sample's brick themselves: the sample whose cell (the
 * lower voxel of sample.c's axis_cell) is (i, j, k) lies in brick
 * (i >> log2_size, j >> log2_size, k >> log2_size), skippable when
 * empty[bx + bricks[0] * (by + bricks[1] * bz)] != 0.  reach[] at the same
 * index: every brick at chessboard distance below it (in bricks) is of the
 * same kind (empty or not).  Three bytes past each table's end are readable
 * (32-bit gathers), and zero. */
typedef struct sc_accel_bricks {
    const uint8_t *empty;
    const uint8_t *reach;
    /* 6 per brick, [6 b + 2 axis + (down the axis)]: the bricks of its
     * kind in a row from it along that axis direction, itself included;
     * 3 readable bytes past the end. */
    const uint8_t *run;
    size_t bricks[3];
    unsigned log2_size;
} sc_accel_bricks;
void sc_accel_get_bricks(const sc_render_job *job, sc_accel_bricks *out);

/* --- Sampling microbenchmark (per ISA, beside the tile renderers) ---------- */

/* A tile function (sc_tile_fn) that takes exactly the samples TRC would
 * take on these pixels (same rays, same lattice, no classification, no
 * composition, no skipping, no early termination) and writes their sum per
 * pixel to rgba[4 * pixel] (the other channels 0), so the work cannot be
 * optimised away.  One per ISA, each beside its tile renderer; reached only
 * through segcast_sample_benchmark (segcast.h, experimental). */
void sc_sample_tile_scalar(const sc_render_job *job, uint32_t x0, uint32_t y0,
                           uint32_t x1, uint32_t y1, sc_counters *k);

/* --- OpenCL (opencl_*.c) ---------------------------------------------------- */

/* The OpenCL backend is sc_backend_opencl (backend.h, opencl.h). */
/* Frees the context's OpenCL state (called by segcast_context_destroy). */
void sc_opencl_context_free(struct segcast_opencl *cl);
/* What the backend compiles, for the nvptx check (tests/gpu): option set
 * `index` (0, 1, ... as clBuildProgram gets it) into out, returning 1, or
 * 0 past the last; the kernel sources' file names in program order (NULL
 * past the last); the kernel names (NULL past the last), *per_pixel 1 for
 * the one-work-item-per-pixel kernels that GPUs run. */
int sc_opencl_program_options(unsigned index, char *out, size_t size);
const char *sc_opencl_source_name(unsigned index);
const char *sc_opencl_kernel_name(unsigned index, int *per_pixel);

#endif /* SEGCAST_INTERNAL_H */
