/*
 * segcast.h -- small, fast and exact volume ray casting (TRC and SRC).
 *
 * This header is the reference documentation of the library.
 *
 * segcast renders a 3D scalar volume by direct volume rendering (emission and
 * absorption; gradient shading, projections and clipping planes since 0.3,
 * see "Shading" after segcast_settings) with two algorithms of Zhang, Sun
 * and Zhang, "Ray casting algorithm using segment composition", Journal of
 * Image and Graphics 12(8), 2007 ("the paper"; equation numbers below are
 * the paper's):
 *
 *   TRC  traditional resample-based ray casting: every sample along a ray is
 *        classified by the transfer function and composited front to back
 *        (eq. 2).
 *   SRC  segment-based ray casting: consecutive similar samples are merged
 *        into one segment of n samples that is composited once, in closed
 *        form, with the segment weight W(A, n) = sum_{k<n} (1-A)^k and
 *        (1-A)^n = 1 - A*W (eq. 7-9).  Adaptive SRC scans the samples with a
 *        similarity S, a maximum length M and optionally a gradient
 *        similarity G; fixed-length SRC takes ONE sample per segment of n.
 *
 * ---------------------------------------------------------------------------
 * Conventions (read these once; every function below relies on them)
 * ---------------------------------------------------------------------------
 *
 * Memory layout.  A volume of dims (nx, ny, nz) stores voxel (i, j, k) at
 *   data[i + nx * (j + ny * k)]          (x fastest, then y, then z).
 * This is exactly the memory of a C-ordered numpy array of shape (nz, ny, nx),
 * i.e. numpy's (z, y, x) indexing; the Python bindings rely on that.
 *
 * World coordinates.  A volume has a spacing (sx, sy, sz), an origin o and
 * a direction matrix D (the ITK and VTK 9 vtkImageData model; see
 * segcast_volume_create_oriented).  Voxel (i, j, k) has its centre at
 *   w = o + D * (i * sx, j * sy, k * sz),
 * where column c of D is the unit world direction of index axis c.  The
 * volume box spans the first to the last voxel centre; in the volume's
 * local frame l = D^T (w - o) it is
 *   [0, (nx-1) sx] x [0, (ny-1) sy] x [0, (nz-1) sz].
 * segcast_volume_create gives o = 0 and D = I, so that world and local
 * frame coincide (the convention of segcast 0.1).  A dimension of 1 has
 * zero extent: no ray has a positive path length inside it, and such a
 * volume renders as the background (rays are counted, no sample is taken).
 *
 * Cameras are in world coordinates.  A render moves the camera rigidly into
 * the volume's local frame (eye' = D^T (eye - o), each basis vector v' =
 * D^T v), so a ray's parameter t, the sample lattice below and opacity per
 * world unit are those of the world ray; only rounding differs.  D is
 * stored orthonormal (see segcast_volume_create_oriented), which is what
 * makes that move rigid.  With D a mirror (det -1) the local basis is
 * left-handed, and the image is still the world's: nothing is flipped.
 * World axes have no anatomical meaning for the library; a reader decides
 * it.  The segcast command and the Python bindings' from_nibabel/from_nrrd
 * use RAS (+x the subject's right, +y anterior, +z superior; NIfTI as
 * stored, NRRD's left-posterior-superior with x and y negated), where
 * segcast_camera_create_looking's "-y" with "+z" up is the view from the
 * front, the subject's right on the image's left ("+y": from behind, "-x":
 * from the subject's right, "-z" with "+y" up: from above).
 *
 * Reconstruction.  Samples are trilinear interpolations of the voxel values
 * (converted to float) at points inside the closed box, in index
 * coordinates l / spacing.
 *
 * Rays.  The image has width W and height H pixels; row 0 is the TOP row.
 * One ray passes through the centre of each pixel.  With the camera's unit
 * view direction d (from eye towards centre), unit up u (the component of
 * the given up orthogonal to d) and right r = d x u, pixel (x, y) maps to
 *   px = ((x + 0.5) / W - 0.5) * view_width,
 *   py = (0.5 - (y + 0.5) / H) * view_height,  view_width = view_height * W / H.
 *   orthographic: origin o = eye + px r + py u, direction d;
 *   perspective:  origin o = eye, direction normalize(d + (px r + py u)),
 *                 with view_height = 2 tan(fov / 2) on the plane at distance 1.
 * Only the part of a ray with t >= 0 is rendered, so a camera inside the
 * volume sees what is in front of its eye (plane).
 *
 * Where samples fall.  Along the ray p(t) = o + t * dir, samples lie on the
 * fixed lattice t_k = k * dt, k = 0, 1, 2, ... (dt = step in world units,
 * see segcast_settings.step), and a ray takes every lattice point with
 * t_enter <= t_k <= t_exit, the closed interval where it meets the box.  The
 * lattice depends only on the camera, never on the volume, so sub-boxes of
 * a volume see the very same sample points (see segcast_settings.region).
 * Rays parallel to a face, rays grazing an edge or running exactly along a
 * face are inside the closed box and are sampled like any other.
 *
 * Transfer function (TF).  A table of K entries (r, g, b, a) over the value
 * domain [lo, hi]: entry k sits at value lo + k (hi - lo) / (K - 1).  Colour
 * is NOT premultiplied; a is the opacity of a path of length `unit` (world
 * units, default one voxel of spacing 1).  Values are clamped to [lo, hi].
 *
 * Classification of one sample at step dt (world units).  First every entry
 * is opacity-corrected for the step, alpha_k = 1 - (1 - a_k)^(dt / unit);
 * then the sample value v is looked up with linear interpolation between the
 * two nearest entries, giving (rgb(v), alpha(v)) and the premultiplied colour
 * c = rgb(v) * alpha(v).  (Correcting the entries, as VTK does, keeps the
 * per-sample cost to one interpolation; at the entries it is exact.)  A NaN
 * sample is fully transparent: alpha = 0, c = 0.
 *
 * TRC composition, front to back (eq. 2), from C = (0,0,0), A = 0:
 *   C += (1 - A) * c,    A += (1 - A) * alpha.
 *
 * SRC composition.  A segment of n samples with representative entry
 * (rgb, alpha) contributes, in closed form (eq. 7-8),
 *   SA = alpha * W(alpha, n) = 1 - (1 - alpha)^n  (= 1 - (1-a)^(n dt / unit)
 *        at the table entries),   SC = rgb * SA,
 * composited by eq. 9:  C += (1 - A) * SC,  A += (1 - A) * SA.
 *   Adaptive SRC: a segment starts at sample i with V = s_i and takes
 *   s_{i+1}, s_{i+2}, ... while |s_j - V| <= S and its length stays <= M
 *   (and, with the gradient criterion, |g_j - g_i| <= G where g is the
 *   gradient magnitude, in data units per voxel, from central differences of
 *   the trilinear field one voxel apart along each axis).  The representative
 *   is the classification of the segment's last sample (the paper's choice,
 *   eq. 4), of its first sample, or of the mean of its sample values.
 *   Fixed SRC: segments on the lattice itself -- segment j holds the
 *   lattice points k with floor(k / n) == j that the ray takes (those in the
 *   box it renders) -- each represented by ONE sample, taken and classified
 *   at lattice point max(j n, kv), kv the ray's first lattice point inside
 *   the VOLUME's box (even when a region is rendered), and composited as a
 *   segment of as many samples as it has points in the box.  So fixed SRC
 *   of length n at step dt is TRC at step n*dt on the samples t_n, t_2n,
 *   ... (plus the ray's entry point), with the exact opacity correction
 *   for n samples; and a region renders exactly its part of each segment,
 *   with the whole render's representative, which may lie before the
 *   region's face: regions that share faces composite to the whole render
 *   as for TRC, given that each region's volume holds the voxels of those
 *   representatives (up to (n - 1) dt |dir_a| / spacing_a voxels, plus one,
 *   beyond each face on axis a; segcast_composite_over's recipe).
 *   Its representative is therefore always the first sample:
 *   SEGCAST_REP_FIRST and the default SEGCAST_REP_LAST (read as "the
 *   method's own") are accepted, SEGCAST_REP_MEAN is refused
 *   (SEGCAST_ERROR_INVALID_ARGUMENT) rather than ignored.
 *
 * Early ray termination.  After each composition, a ray stops when
 * A >= early_stop.  The default, SEGCAST_DEFAULT_EARLY_STOP = 1 - 2^-9,
 * follows from an error argument: with opacity A reached, what lies behind
 * adds (1 - A) (C_rest - A_rest bg) to the output, between -(1 - A) bg and
 * (1 - A) for colours and background in [0, 1]; so stopping at
 * A >= 1 - 2^-9 changes no output channel by more than 2^-9 = 0.00195,
 * less than half a step of an 8-bit image (1/510 = 0.00196) -- an 8-bit
 * rendering moves by at most one level, and only where a value sits at a
 * rounding boundary.  (VTK's fixed-point mapper stops at 0.9922, about
 * 1 - 2^-7; its GPU mapper at 1 - 1/255.)  early_stop = 1 is the exact
 * mode: a ray stops only when A reaches 1 exactly (an opaque sample), which
 * changes nothing since nothing behind it can contribute.
 *
 * Output.  Premultiplied RGBA float32, composited over the (premultiplied)
 * background:  rgb_out = C + (1 - A) * bg_rgb,   a_out = A + (1 - A) * bg_a.
 *
 * Numerics.  Classification and sampling are float32.  The scalar CPU
 * renderer (SEGCAST_ISA_SCALAR, the reference of every test) computes
 * positions origin + (k dt) dir and the composition accumulators in
 * double, so rays of 1e6 faint samples keep their digits.  The SIMD CPU
 * renderers (SSE2, AVX2, AVX-512: 4, 8, 16 rays per vector) work in
 * float32 lanes: positions relative to per-ray anchors (an exact double
 * position every <= 256 voxels of path, split into an integer cell and a
 * float offset), so every sample position is within 2^-24 * 1027 =
 * 6.2e-5 voxel of the scalar one whatever the volume size, camera distance
 * or ray length; accumulators in float32 (so a ray whose 1 - A falls below
 * 2^-25 stops also with early_stop = 1, where nothing behind it can change
 * the image by more); FMA where the ISA has one.  They agree with the
 * scalar renderer within 1e-5 per output channel on the scenes of
 * tests/c/test_simd.c (every ISA, voxel type, method and camera kind;
 * about 1e-6 measured), but that figure depends on the scene: fixed SRC
 * with a perspective camera measured 1.4e-5 on a 48^3 Shepp-Logan volume
 * with anisotropic spacing and 4.9e-5 on a 97^3 rotated volume
 * (seen while testing shading; docs/dask.md), since a shifted
 * representative shifts a whole segment.  In general the float accumulators add up to 2^-23 per
 * composited sample, and the 6.2e-5 voxel of position moves a sample's
 * value by up to sqrt(3) * 6.2e-5 times the largest difference between
 * voxels, which the transfer function turns into colour and opacity at its
 * steepest slope: a ray of n samples is within 1e-5 + n 2^-23 + 2 n L dv,
 * L the table's largest change of premultiplied colour or opacity per
 * data unit, dv that value error (the fuzzer's bound, tests/fuzz/
 * fuzz_api.c).  A steep transfer function on high-contrast data can
 * therefore differ by more than 1e-5, and a value within rounding of a
 * threshold (a TF step, S, G, early_stop) may go either way; so may a
 * sample within rounding of the face of a cell that holds a NaN voxel
 * (NaN, so transparent, on one path; a number on the other).  They take the same rays and lattice points: the
 * statistics are equal but where a sample lies within rounding of an empty
 * brick's face or a ray's opacity within rounding of early_stop, which can
 * move a few samples between stats.samples and stats.skipped_samples or
 * stop a ray one sample earlier or later.
 * W(A, n) is evaluated in the stable form A*W = -expm1(n log1p(-A)), with
 * the exact limits W -> n as A -> 0 and W = 1 at A = 1.
 *
 * Threads.  A render is split into square tiles computed by `threads`
 * pthreads.  Every pixel is computed by the same operations whatever the
 * thread count or tile size, so images and statistics are bit-identical
 * for a given ISA (across ISAs: within the bounds of "Numerics"), and with
 * and without empty-space skipping for TRC and fixed SRC.
 * There is no global mutable state: distinct contexts may render at the same
 * time from one shared, read-only volume and transfer function.  One context
 * must not be used by two threads at once.
 *
 * Errors.  Every function that can fail returns a segcast_status.  Functions
 * that take a context also leave a message there (which argument, which
 * limit) for segcast_last_error().  The library never prints, aborts, exits
 * or leaks; on failure no output handle is created and *out is set to NULL.
 *
 * NULL context.  Every function that takes a segcast_context accepts NULL
 * for it, and then does the same work and returns the same status; it only
 * leaves no message, and what a context caches (the empty-space grid of the
 * last volume, OpenCL devices and compiled programs) lasts for that one call
 * (so repeated OpenCL renders without a context recompile their kernels).
 * Calls with NULL share nothing, so any number of threads may make them.
 */
#ifndef SEGCAST_H
#define SEGCAST_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#if defined(SEGCAST_BUILDING) && defined(__GNUC__)
#define SEGCAST_API __attribute__((visibility("default")))
#else
#define SEGCAST_API
#endif

/* ===========================================================================
 * Stable API
 *
 * The ABI promise.  Everything outside the SEGCAST_EXPERIMENTAL section at
 * the end keeps working, unchanged, for every program linked against
 * libsegcast.so.0: a minor version only adds.  `make check` holds the
 * library to it (tests/abi: abidiff against the 0.1 baseline, a program
 * built with the 0.1 header run against this library).
 *
 * How the two public structs grow.  segcast_settings and segcast_stats
 * start with a `size` field, the sizeof of the struct in the header the
 * caller was compiled with.  The library reads a shorter (older) settings
 * struct with the defaults for the fields it lacks, and writes a stats
 * struct only up to its size; fields are only ever appended.  settings.size
 * is filled by segcast_settings_default, stats.size by the caller
 * (SEGCAST_STATS_INIT).  Since segcast_settings_default cannot know the
 * caller's header, it is versioned by symbol (lib/segcast.map): each
 * release that grows a struct adds a version node, and the entry points of
 * older nodes keep their frozen layouts.  The 0.1 structs had no size
 * field, so a program built against 0.1 binds to segcast_settings_default,
 * segcast_render and segcast_composite @SEGCAST_0, which read and write the
 * 0.1 layouts (lib/compat_0_1.c).
 *
 * Why a size field and not opaque settings with setters by enum (zstd's
 * ZSTD_CCtx_setParameter, Open VKL): the settings stay a plain value that
 * the caller copies, compares, keeps per view and fills in one place; there
 * is no handle to create, free or share between threads, and no setter call
 * that can fail one field at a time.  Every binding (cffi, ctypes) maps the
 * struct directly.  The cost, that the library must know the caller's
 * struct size, is paid once per growth in lib/segcast.map and checked by
 * the tests; the ABI of everything else is untouched.
 * ======================================================================== */

/* --- Version -------------------------------------------------------------- */

#define SEGCAST_VERSION_MAJOR 0
#define SEGCAST_VERSION_MINOR 4
#define SEGCAST_VERSION_PATCH 0
#define SEGCAST_VERSION_NUMBER \
    (SEGCAST_VERSION_MAJOR * 10000 + SEGCAST_VERSION_MINOR * 100 + SEGCAST_VERSION_PATCH)
#define SEGCAST_VERSION_STRING "0.4.0"
/* The release date of this version (ISO 8601); the man pages carry it too
 * (tests/cli/test_install.py keeps them equal). */
#define SEGCAST_VERSION_DATE "2026-12-18"

/* The version of the library at run time: "MAJOR.MINOR.PATCH". */
SEGCAST_API const char *segcast_version(void);
/* The same as MAJOR*10000 + MINOR*100 + PATCH. */
SEGCAST_API unsigned segcast_version_number(void);

/* --- Status codes --------------------------------------------------------- */

typedef enum segcast_status {
    SEGCAST_OK = 0,
    SEGCAST_ERROR_NULL_ARGUMENT = 1,  /* a required pointer or handle is NULL */
    SEGCAST_ERROR_INVALID_ARGUMENT = 2, /* a value out of its documented range */
    SEGCAST_ERROR_LIMIT = 3,          /* a size beyond a documented limit, or
                                         one that would overflow size_t */
    SEGCAST_ERROR_OUT_OF_MEMORY = 4,  /* an allocation failed */
    SEGCAST_ERROR_UNSUPPORTED = 5,    /* valid, but not available here (an ISA
                                         the CPU lacks, no OpenCL platform) */
    SEGCAST_ERROR_BACKEND = 6,        /* the OpenCL backend failed; the message
                                         names the CL error (and build log) */
    SEGCAST_ERROR_THREAD = 7,         /* a worker thread could not be started */
    SEGCAST_ERROR_NOT_FOUND = 8,      /* an unknown name (preset, phantom,
                                         device) */
    SEGCAST_ERROR_CANCELLED = 9       /* settings.progress returned non-zero
                                         (since 0.2) */
} segcast_status;

/* A constant name for a status, "SEGCAST_OK" ...; "SEGCAST_ERROR_UNKNOWN"
 * for a value that is not a status. Never NULL. */
SEGCAST_API const char *segcast_status_name(segcast_status status);

/* --- Limits --------------------------------------------------------------- */

#define SEGCAST_MAX_DIM        (1u << 16) /* voxels along one axis */
#define SEGCAST_MAX_VOXELS     ((uint64_t)1 << 34)
#define SEGCAST_MAX_IMAGE_DIM  (1u << 16) /* pixels along one image axis */
#define SEGCAST_MAX_TF_ENTRIES (1u << 20)
#define SEGCAST_MIN_STEP       (1.0 / 1024.0) /* voxels */
#define SEGCAST_MAX_RAY_SAMPLES (1u << 26) /* box diagonal / dt; beyond it
                                               segcast_render answers
                                               SEGCAST_ERROR_LIMIT */
#define SEGCAST_MAX_THREADS    256u
#define SEGCAST_MAX_PHANTOM_SIZE 1024u /* voxels per side of segcast_phantom */

/* The default early_stop, 1 - 2^-9: at most half an 8-bit step of error
 * (see "Early ray termination" above); 1 is the exact mode. */
#define SEGCAST_DEFAULT_EARLY_STOP 0.998046875

/* --- Context -------------------------------------------------------------- */

/* A context holds the last error message and per-context caches (classified
 * tables, compiled OpenCL programs).  It is cheap to create; use one per
 * thread that renders. */
typedef struct segcast_context segcast_context;

SEGCAST_API segcast_status segcast_context_create(segcast_context **out);
/* Destroys the context; NULL is a no-op. */
SEGCAST_API void segcast_context_destroy(segcast_context *ctx);
/* The message of the last failed call on this context, "" if none.  Valid
 * until the next call on the context.  NULL context: a fixed message. */
SEGCAST_API const char *segcast_last_error(const segcast_context *ctx);

/* --- Volume --------------------------------------------------------------- */

typedef enum segcast_dtype {
    SEGCAST_UINT8 = 1,
    SEGCAST_UINT16 = 2,
    SEGCAST_INT16 = 3,
    SEGCAST_FLOAT32 = 4
} segcast_dtype;

/* The size in bytes of one voxel of this type; 0 for an unknown type. */
SEGCAST_API size_t segcast_dtype_size(segcast_dtype type);

/* How segcast_volume_create treats the caller's buffer. */
typedef enum segcast_volume_mode {
    SEGCAST_VOLUME_COPY = 0,   /* the voxels are copied; the buffer may go */
    SEGCAST_VOLUME_BORROW = 1  /* no copy: the buffer must stay valid and
                                  unchanged until the volume is released */
} segcast_volume_mode;

typedef struct segcast_volume segcast_volume;

/* Creates a volume of dims[0] x dims[1] x dims[2] voxels (x fastest) of the
 * given type with spacing[3] world units (each > 0 and finite).  Each dim is
 * in 1..SEGCAST_MAX_DIM, the voxel count at most SEGCAST_MAX_VOXELS.  The
 * value range (NaNs ignored) is computed here.  The reference count is 1. */
SEGCAST_API segcast_status segcast_volume_create(segcast_context *ctx,
    const void *data, segcast_dtype type, const size_t dims[3],
    const double spacing[3], segcast_volume_mode mode, segcast_volume **out);
/* The same with a place in the world (segcast.h, "World coordinates"):
 * voxel (i, j, k) is at origin + D * diag(spacing) * (i, j, k).
 *   origin     world position of voxel (0, 0, 0), finite; NULL = (0, 0, 0).
 *   direction  D row-major, direction[3 * r + c] = D[r][c], so COLUMN c is
 *              the unit world direction of index axis c; NULL = identity.
 *              It must be orthonormal within 1e-4 (max |D^T D - I| <=
 *              SEGCAST_DIRECTION_TOLERANCE); det +1 or -1 (mirrors allowed).
 * The volume keeps the orthonormal matrix nearest to D (its polar factor,
 * which has the same determinant), not D itself: a render moves the camera
 * into the volume's frame with D^T, and only an orthonormal D makes that
 * rigid, keeping t, the sample lattice and opacity per world unit.  A D
 * orthonormal to rounding (max |D^T D - I| <= 8 DBL_EPSILON: permutations,
 * flips, rotations computed in double) is kept bit for bit; one that is
 * orthonormal only to 1e-5 (the float32 or printed matrices of NIfTI and
 * NRRD files) moves by about 1e-5, so a world point of the box moves by
 * about 1e-5 times its distance from the origin.  segcast_volume_create is
 * this function with origin and direction NULL.  Regions
 * (segcast_settings.region) stay in index space. */
#define SEGCAST_DIRECTION_TOLERANCE 1e-4
SEGCAST_API segcast_status segcast_volume_create_oriented(segcast_context *ctx,
    const void *data, segcast_dtype type, const size_t dims[3],
    const double spacing[3], const double origin[3], const double direction[9],
    segcast_volume_mode mode, segcast_volume **out);
/* Adds a reference.  Each holder of a reference releases it once. */
SEGCAST_API void segcast_volume_retain(segcast_volume *volume);
/* Drops a reference; the last one frees the volume.  NULL is a no-op.
 * Reference counting is atomic, so holders in different threads may
 * release at any time; a volume must not be released below zero. */
SEGCAST_API void segcast_volume_release(segcast_volume *volume);
/* Queries; every pointer argument may be NULL to skip it. */
SEGCAST_API segcast_status segcast_volume_info(const segcast_volume *volume,
    size_t dims[3], double spacing[3], segcast_dtype *type,
    double *min_value, double *max_value);
/* The origin and the (stored, orthonormal) direction matrix, row-major as
 * segcast_volume_create_oriented takes it; either pointer may be NULL. */
SEGCAST_API segcast_status segcast_volume_orientation(const segcast_volume *volume,
    double origin[3], double direction[9]);

/* --- Transfer function ---------------------------------------------------- */

typedef struct segcast_tf segcast_tf;

/* From a table of K >= 2 entries, rgba[4*k + 0..3] = r, g, b, a in [0, 1]
 * (finite), over the domain lo < hi (finite), with opacity per `unit` > 0
 * world units.  The table is copied. */
SEGCAST_API segcast_status segcast_tf_create_table(segcast_context *ctx,
    const float *rgba, size_t entries, double lo, double hi, double unit,
    segcast_tf **out);

/* From piecewise-linear control points, the way vtkPiecewiseFunction and
 * vtkColorTransferFunction define them: opacity[2*i] = value, [2*i+1] = a;
 * color[4*i] = value, [4*i+1..3] = r, g, b.  Values strictly increasing,
 * a and r, g, b in [0, 1]; at least one point each.  The functions are
 * constant beyond their first and last point.  They are sampled at the K
 * table positions over [lo, hi] (K >= 2). */
SEGCAST_API segcast_status segcast_tf_create_points(segcast_context *ctx,
    const double *opacity, size_t opacity_points,
    const double *color, size_t color_points,
    double lo, double hi, size_t entries, double unit, segcast_tf **out);

/* A named preset: "mri-soft" (the transfer function of the standard scenes:
 * opacity 0 at v <= 50, 0.10 at 100, 0.40 at 200 and above; colour
 * (0.8, 0.4, 0.3) at 50 to (1.0, 1.0, 0.9) at 255; 256 entries over
 * [0, 255], unit 1), and one per phantom ("shepp-logan", "marschner-lobb",
 * "noise"), documented in lib/presets.c.  SEGCAST_ERROR_NOT_FOUND otherwise. */
SEGCAST_API segcast_status segcast_tf_create_preset(segcast_context *ctx,
    const char *name, segcast_tf **out);
/* The name of preset i (0, 1, ...), NULL past the last. */
SEGCAST_API const char *segcast_tf_preset_name(size_t index);

SEGCAST_API void segcast_tf_retain(segcast_tf *tf);
SEGCAST_API void segcast_tf_release(segcast_tf *tf);
/* Queries; *rgba points into the TF (entries*4 floats) and lives as long as
 * the TF.  Every pointer argument may be NULL. */
SEGCAST_API segcast_status segcast_tf_info(const segcast_tf *tf,
    const float **rgba, size_t *entries, double *lo, double *hi, double *unit);

/* --- Camera --------------------------------------------------------------- */

typedef struct segcast_camera segcast_camera;

typedef enum segcast_projection {
    SEGCAST_ORTHOGRAPHIC = 0,
    SEGCAST_PERSPECTIVE = 1
} segcast_projection;

/* Look-at cameras in world coordinates: eye != center, up not parallel to
 * center - eye, all finite.  Orthographic: the view height (world units,
 * > 0).  Perspective: the vertical field of view in degrees, in (0, 180). */
SEGCAST_API segcast_status segcast_camera_create_orthographic(
    segcast_context *ctx, const double eye[3], const double center[3],
    const double up[3], double view_height, segcast_camera **out);
SEGCAST_API segcast_status segcast_camera_create_perspective(
    segcast_context *ctx, const double eye[3], const double center[3],
    const double up[3], double fov_degrees, segcast_camera **out);

/* An orthographic camera centred on the world centre of the volume's box
 * (origin + D * diag(spacing) * (dims - 1) / 2) looking along `direction`
 * with view-up `up`, both named WORLD axes "+x", "-x", "+y", "-y", "+z",
 * "-z" (e.g. "-y" and "+z": in RAS, the view from the anterior side with
 * the subject's right on the image's left).  The volume's direction matrix
 * does not change what the names mean: "-y" looks along world -y whatever
 * the order in which the voxels are stored.  The eye sits outside the
 * volume, one box diagonal from the centre.  view_height 0 fits the volume:
 * the box diagonal.  For a volume with o = 0 and D = I the camera is the
 * one of segcast 0.1, bit for bit. */
SEGCAST_API segcast_status segcast_camera_create_looking(segcast_context *ctx,
    const segcast_volume *volume, const char *direction, const char *up,
    double view_height, segcast_camera **out);

/* Destroys the camera; NULL is a no-op.  Cameras are small, immutable and
 * not reference counted; one camera may be used by many contexts at once. */
SEGCAST_API void segcast_camera_destroy(segcast_camera *camera);
/* Queries; any pointer may be NULL.  `param` is the view height
 * (orthographic) or the field of view in degrees (perspective). */
SEGCAST_API segcast_status segcast_camera_info(const segcast_camera *camera,
    segcast_projection *projection, double eye[3], double center[3],
    double up[3], double *param);

/* --- Render settings ------------------------------------------------------ */

typedef enum segcast_method {
    SEGCAST_TRC = 0,        /* every sample composited (eq. 2) */
    SEGCAST_SRC = 1,        /* adaptive segments: S, M, optional G (eq. 7-9) */
    SEGCAST_SRC_FIXED = 2   /* segments of n samples, one sample each */
} segcast_method;

/* The representative of an adaptive SRC segment.  Fixed SRC always takes
 * the first sample: it accepts LAST (the default) and FIRST, not MEAN. */
typedef enum segcast_representative {
    SEGCAST_REP_LAST = 0,   /* the segment's last sample (the paper, eq. 4) */
    SEGCAST_REP_FIRST = 1,  /* its first sample, V */
    SEGCAST_REP_MEAN = 2    /* the mean of its sample values */
} segcast_representative;

typedef enum segcast_backend {
    SEGCAST_BACKEND_CPU = 0,
    SEGCAST_BACKEND_OPENCL = 1
} segcast_backend;

typedef enum segcast_isa {
    SEGCAST_ISA_AUTO = 0,   /* the best the CPU and OS support; the
                               environment variable SEGCAST_ISA =
                               scalar|sse2|avx2|avx512 overrides AUTO */
    SEGCAST_ISA_SCALAR = 1, /* the plain C reference: the oracle of tests */
    SEGCAST_ISA_SSE2 = 2,
    SEGCAST_ISA_AVX2 = 3,
    SEGCAST_ISA_AVX512 = 4
} segcast_isa;

/* Progress of a render: called with the fraction of the image done, in
 * [0, 1]; a non-zero return cancels the render (SEGCAST_ERROR_CANCELLED).
 * See segcast_settings.progress. */
typedef int (*segcast_progress_fn)(void *user, double fraction);

/* How the samples of a ray make its pixel (vtkVolumeMapper's blend modes;
 * see "Blend modes" below).  Since 0.3 */
typedef enum segcast_blend {
    SEGCAST_BLEND_COMPOSITE = 0, /* emission-absorption, eq. 2 / eq. 7-9 */
    SEGCAST_BLEND_MIP = 1,       /* maximum intensity projection */
    SEGCAST_BLEND_MINIP = 2,     /* minimum intensity projection */
    SEGCAST_BLEND_AVERAGE = 3    /* average intensity */
} segcast_blend;

/* The most clipping planes a render takes (as vtkVolumeMapper). */
#define SEGCAST_MAX_CLIP_PLANES 6u

typedef struct segcast_settings {
    size_t size;                  /* sizeof(segcast_settings) as the caller
                                     was compiled; set by
                                     segcast_settings_default, never by
                                     hand (see "How the two public structs
                                     grow" above).  Since 0.2 */
    segcast_method method;        /* default SEGCAST_SRC */
    double step;                  /* sample distance in voxels: dt = step *
                                     the smallest spacing (world units);
                                     >= SEGCAST_MIN_STEP; default 0.5.  In
                                     segcast_composite: in units of tf unit */
    double similarity;            /* S, in data units, >= 0; default 3 */
    uint32_t max_length;          /* M >= 1; default 3 */
    double gradient_similarity;   /* G >= 0 enables the gradient criterion;
                                     < 0 disables it (default -1) */
    uint32_t fixed_length;        /* n >= 1 for SEGCAST_SRC_FIXED; default 3 */
    segcast_representative representative; /* default SEGCAST_REP_LAST */
    double early_stop;            /* in (0, 1]; default
                                     SEGCAST_DEFAULT_EARLY_STOP = 1 - 2^-9;
                                     1 = exact (see above) */
    float background[4];          /* premultiplied RGBA; default 0, 0, 0, 0 */
    uint32_t threads;             /* 0 = all online cores; default 0 */
    uint32_t tile_size;           /* pixels per tile side; 0 = default (32) */
    segcast_backend backend;      /* default SEGCAST_BACKEND_CPU */
    segcast_isa isa;              /* CPU only; default SEGCAST_ISA_AUTO */
    int empty_space_skipping;     /* nonzero: skip lattice points in bricks
                                     whose values the TF maps to zero
                                     opacity; default 1.  Exact for TRC and
                                     fixed SRC; in adaptive SRC a skipped
                                     run also ends the open segment. */
    const char *opencl_device;    /* index ("0") or name substring; NULL =
                                     $SEGCAST_OPENCL_DEVICE, else the first
                                     GPU, else the first CPU device */
    /* Sub-box rendering, for bricks and tiles of a larger scene: with
     * use_region nonzero, only lattice points p with region_lo <= p/spacing
     * < region_hi (in voxel index coordinates) are sampled, except that
     * p/spacing <= region_hi is taken on an axis where region_hi is the last
     * index (n - 1).  Boxes that share faces then partition the samples, and
     * their images (rendered with a zero background) composited in view
     * order with the `over` operator give exactly the TRC image of the
     * union (and of fixed SRC, whose segments lie on the lattice: see
 * "Composition").  Requires region_lo[a] < region_hi[a] <= n_a - 1 on each axis
     * with n_a > 1 (and 0, 0 where n_a = 1). */
    int use_region;
    size_t region_lo[3];
    size_t region_hi[3];
    /* --- since 0.2 --- */
    /* Progress and cancellation (NULL = none, the default).  segcast_render
     * calls progress(progress_user, fraction) from the thread that called
     * segcast_render, never from a worker and never two at a time: once
     * with 0 before the first pixel, then after its own finished tiles
     * and while it waits for the workers' last ones (CPU), or after bands
     * of rows (OpenCL), once SEGCAST_PROGRESS_INTERVAL_MS have passed since
     * the last call, and
     * once with 1 when the image is complete.  fraction is the share of
     * tiles (CPU) or rows (OpenCL) done.  A non-zero return cancels: no
     * new tile or band starts, those under way finish (so a cancel takes
     * effect within about one tile or band: the CPU tile is tile_size
     * pixels square; with a callback, OpenCL bands are sized to take about
     * 20 ms each), and segcast_render returns SEGCAST_ERROR_CANCELLED with
     * rgba defined: the finished tiles (bands) as rendered, every other
     * pixel the background.  The stats are then not written.  The callback
     * may not call segcast_render on the same context.  segcast_composite
     * does not call it. */
    segcast_progress_fn progress;
    void *progress_user;
    /* --- since 0.3: shading, blend modes, clipping (see "Shading" and
     * the sections after it, below the struct) --- */
    int shade;                /* nonzero: Blinn-Phong gradient shading of
                                 each classified sample; default 0 (off,
                                 as vtkVolumeProperty::ShadeOff) */
    double ambient;           /* k_a >= 0; default 0.1 (vtkVolumeProperty) */
    double diffuse;           /* k_d >= 0; default 0.7 */
    double specular;          /* k_s >= 0; default 0.2 */
    double specular_power;    /* p >= 0; default 10 */
    int light_directional;    /* 0: the headlight (default), a light that
                                 travels along the camera's view direction;
                                 nonzero: a directional light that travels
                                 along `light` */
    double light[3];          /* world direction the light TRAVELS (from the
                                 light into the scene, as VTK's
                                 focal point - position); finite, not zero,
                                 any length; read only when
                                 light_directional; default 0, 0, -1 */
    int gradient_opacity;     /* nonzero: opacity times the gradient factor
                                 min(1, |g| / g_ref) (below); default 0.
                                 Works with and without shade */
    segcast_blend blend;      /* default SEGCAST_BLEND_COMPOSITE */
    int back_to_front;        /* nonzero: composite back to front (eq. 3,
                                 eq. 10) without early ray termination;
                                 default 0 (front to back, eq. 2 / eq. 9) */
    uint32_t clip_plane_count;/* 0 .. SEGCAST_MAX_CLIP_PLANES; default 0 */
    double clip_planes[6][6]; /* SEGCAST_MAX_CLIP_PLANES of px, py, pz, nx, ny,
                                 nz in WORLD coordinates: a point on the
                                 plane and its normal (finite, not zero).
                                 The half-space the normal points into,
                                 n . (x - p) >= 0, is kept (vtkPlane and
                                 vtkVolumeMapper::AddClippingPlane) */
    /* --- since 0.4: the tolerance mode (see "Tolerance mode" below) --- */
    double tolerance;         /* the largest error per RGB channel the caller
                                 accepts; -1 (default): off, the knobs above
                                 as given; 0: exact TRC at `step` with
                                 early_stop 1 (method and early_stop are
                                 ignored); > 0 (e.g. SEGCAST_TOLERANCE_8BIT):
                                 the renderer chooses the step, segments and
                                 early termination itself */
} segcast_settings;

/* Half a step of an 8-bit channel: a tolerance that keeps 8-bit output
 * within one level of the converged image. */
#define SEGCAST_TOLERANCE_8BIT (1.0 / 510.0)

/* ---------------------------------------------------------------------------
 * Tolerance mode (since 0.4).  settings.tolerance = e > 0 states the
 * largest error per RGB channel (over the background, against the
 * converged image: TRC at a step fine enough that halving it changes
 * nothing at that level) that the caller accepts, and the renderer chooses
 * the work: method, step, segment lengths and early termination (the
 * settings method, step, S, M, G, n, representative, early_stop and
 * empty_space_skipping are then ignored).  e = 0 is exact TRC at
 * settings.step with early_stop 1, on any backend.  e < 0 other than -1 is
 * refused; e > 0 composites front to back without lighting (shade,
 * gradient_opacity, back_to_front and the blend modes are refused with
 * it) and runs on the CPU: on the SIMD lanes where the ISA has them, else
 * on the scalar renderer (stats.isa says which; OpenCL is refused,
 * SEGCAST_ERROR_UNSUPPORTED).  Clipping planes and regions apply.
 *
 * How it works (lib/tolerance.c plans, kernel/march_tolerance.h marches):
 * rays walk the camera-fixed lattice t_k = k dt of step 1/16 voxel
 * (stats.step) brick by brick through the min/max grid of empty-space
 * skipping (bricks of 8 cells).  For each brick the planner knows the
 * transfer function over the brick's value range (the extremes of opacity
 * and colour, and its slope) and the data's largest neighbour difference in
 * the brick, which together bound how far the classified, premultiplied
 * colour of two points of the brick can differ, per index unit of
 * distance.  In a brick the ray
 *   - skips the passage when every value of the brick has zero opacity
 *     (exact, as empty-space skipping);
 *   - composites the whole passage of n lattice points as ONE segment of
 *     the brick's middle value, SA = 1 - (1 - alpha)^n (eq. 7), without a
 *     sample, when T n d <= 19e/20, d the brick's bound on how far a sample's
 *     colour (and opacity times the brightest colour) can be from that
 *     representative and T the ray's transmittance at the brick (the
 *     "brick segments"; exact for a brick of one value);
 *   - else cuts the passage into segments of m lattice points that stand on
 *     one sample at their middle, composited with W(alpha, m) (eq. 7-9,
 *     fixed SRC on the brick), m as large as keeps the estimate
 *     T d_m^2 / kappa within 19e/20, d_m the bound on how far the segment's
 *     points can be from its middle one; so the step grows where the
 *     transfer function is flat over the brick's values, where the data are
 *     smooth, and as the transmittance falls.
 * Rays stop once their transmittance is at most e / (20 b), b the brightest
 * colour channel of a visible TF entry or of the background (early_stop =
 * 1 - that, stats.termination).
 *
 * What is guaranteed and what is estimated.  The split of e: a twentieth
 * to early termination (a cut ray errs in every pixel it crosses, which
 * costs PSNR everywhere), the rest to the segments.  The termination share
 * is a bound: the part of a ray cut off cannot move a channel by more than
 * e / 20.  A brick segment's error against the lattice's samples is
 * bounded by T n d as well.  The coarse segments' T d^2 / kappa is an
 * ESTIMATE: the middle sample balances first-order changes, and kappa
 * (0.0033) is calibrated on ch2-anterior so that the largest channel error
 * comes out near e; the data between samples, and the lattice's own error
 * against the converged image, are not bounded.  stats.estimated_error is
 * the largest estimate of any ray (termination share included when it
 * stopped); stats.brick_segments and stats.coarse_segments count the
 * segments.  Measured against the step-1/16 reference (docs/report.md,
 * "The tolerance mode", e = 1/32 .. 1/2048): the largest channel error was
 * 0.73 to 1.12 e on ch2-anterior, 0.41 to 0.79 e on noise-256, up to
 * 1.69 e on marschner-lobb-128 and 2.57 e on shepp-logan-256 (at the
 * tightest tolerances: the edges' one-off error is not in the estimate);
 * with SEGCAST_TOLERANCE_8BIT every standard scene stayed within 1/255.
 * On the scalar renderer it is 1.4-1.7x faster than scalar TRC at equal
 * PSNR on ch2-anterior and noise-256, and slower on marschner-lobb-128.
 *
 * The SIMD lanes (lib/simd/loop_tolerance.h) march the same plan with the
 * same split, bounds and estimate, in float: each lane decides at each
 * brick entry, from its transmittance before the segment it is
 * compositing (at least the true one: the bound and the estimate only
 * grow), how long its segments there are (no length classes: any length
 * up to the allowed one), crosses empty bricks a cube of them at a time,
 * and composites a segment of n points with SA = 1 - 2^(n log2(1 - alpha))
 * from a table of log transmittance (within 2e-7 relative of eq. 7's SA:
 * a ray of S segments within about 2e-7 S of its exact composition).
 * Its images are not the scalar mode's bit for bit; the same statements
 * hold for them (the termination share and the brick segments bounded
 * against the lattice's samples within the float positions' bound, the
 * coarse segments estimated) and tests/c/test_tolerance.c holds both to
 * the same limits.  On every renderer the chosen work depends only on the
 * scene, the settings and the ISA: images
 * and stats are identical across threads, tiles and runs.
 * ======================================================================== */

/* ---------------------------------------------------------------------------
 * Shading (since 0.3; off by default).  With settings.shade, every sample
 * that the transfer function gives a non-zero opacity is lit by the
 * Blinn-Phong model with vtkVolumeProperty's parameters (ambient k_a,
 * diffuse k_d, specular k_s, specular power p; defaults 0.1, 0.7, 0.2, 10)
 * and a white light of intensity 1:
 *   rgb' = min(1, (k_a + k_d max(N.L, 0)) rgb + k_s max(N.H, 0)^p)
 * per channel, the specular term only where N.L > 0, the colour then
 * premultiplied by the sample's opacity as without shading (rgb' alpha).
 * The clamp to 1 keeps the premultiplied colour within its opacity, as
 * VTK's shading tables do; with k_a = 1, k_d = k_s = 0 a shaded image is
 * the unshaded one.  Vectors are unit vectors in the volume's frame:
 *   N  the normalised gradient of the trilinear field at the sample, by
 *      central differences one voxel apart along each index axis (the
 *      gradient of the G criterion, "SRC composition"), divided per axis by
 *      the spacing so that it is the gradient in world units, and FLIPPED
 *      towards the viewer (N.V >= 0): two-sided lighting, as VTK's default
 *      (vtkVolumeProperty::TwoSidedLighting, the renderer's).  A zero
 *      gradient has no direction: such a sample gets the ambient term only.
 *   V  towards the eye along the ray (-ray direction; per ray in
 *      perspective).
 *   L  towards the light: the headlight (light_directional 0) travels along
 *      the camera's view direction d, so L = -d, the same for every ray, as
 *      VTK's headlight; a directional light travels along settings.light,
 *      L = -light / |light| (world, moved into the volume's frame by D^T).
 *   H  = normalize(L + V), the Blinn half vector (zero when L = -V: no
 *      highlight).
 * Only what is seen is computed: the gradient (6 trilinear samples, counted
 * in stats.gradient_samples) and the lighting are taken only for samples
 * whose classified opacity is non-zero, after empty-space skipping and
 * early ray termination.  Adaptive SRC shades a segment ONCE, with the
 * normal at its representative's position (the last sample for
 * SEGCAST_REP_LAST, the first for SEGCAST_REP_FIRST; SEGCAST_REP_MEAN,
 * whose value belongs to no position, uses the last sample's); fixed SRC
 * with the normal at its one sample; so SRC saves gradients as it saves
 * classifications.  Shading applies to SEGCAST_BLEND_COMPOSITE (a
 * projection has no surface: shade with another blend mode is refused,
 * SEGCAST_ERROR_INVALID_ARGUMENT).
 *
 * Gradient opacity (settings.gradient_opacity).  The classified opacity is
 * multiplied by min(1, |g| / g_ref), g the gradient in data units per
 * voxel (as G), g_ref = (hi - lo) / 2 of the transfer function's domain:
 * the central difference of a jump across the whole domain between
 * neighbouring voxels.  Homogeneous regions fade and boundaries stay (the
 * role of VTK's gradient opacity function, here a fixed ramp).
 *
 * Back to front (settings.back_to_front).  The same samples and segments
 * as front to back (the same segmentation, skipping and lattice), composited
 * from the back: C' = C_i + (1 - A_i) C'_{i+1} (eq. 3), for a segment
 * SC' = SC_i + (1 - SA_i) SC'_{i+1} (eq. 10).  So as not to keep every
 * sample of a ray, the recurrence runs over groups of 16 consecutive
 * contributions, and again over the groups' results (16 at a time, up to
 * seven levels); `over` is associative, so this is eq. 3 exactly in exact
 * arithmetic and equal to front to back within float rounding (the tests
 * allow 1e-6 per channel on every method).  There is NO early ray termination (the back is
 * composited first): every visible sample is taken, so it costs what front
 * to back costs with early_stop = 1, and stats.terminated_rays is 0.
 *
 * Blend modes (settings.blend; VTK's MAXIMUM_INTENSITY, MINIMUM_INTENSITY
 * and AVERAGE_INTENSITY).  The ray's sample VALUES are reduced -- maximum,
 * minimum, or mean -- over the method's samples (TRC: every lattice
 * point; SRC: each segment counts as n copies of its representative;
 * NaN samples are ignored), and the result is classified by the
 * transfer function with its opacity as given (not corrected for the step:
 * a projection is no path integral), giving the premultiplied colour
 * rgb(v) a(v) and opacity a(v), put over the background.  A ray with no
 * sample shows the background.  No early termination.  Empty-space
 * skipping adapts: the transfer function's empty bricks say nothing about
 * a maximum (a transparent maximum hides every smaller visible value), so
 * with TRC a MIP skips instead the bricks whose maximum is at most the
 * ray's running maximum (MinIP: whose minimum is at least the running
 * minimum), exactly: no sample there can change the result (the skipped
 * points count in stats.skipped_samples).  The average, and the SRC
 * methods, take every lattice point.  shade, gradient_opacity and
 * back_to_front apply to
 * SEGCAST_BLEND_COMPOSITE only and are refused with the others.
 *
 * Clipping planes (settings.clip_planes).  Up to six planes in world
 * coordinates; a sample is kept when it lies in every kept half-space
 * n . (x - p) >= 0 (points on a plane are kept).  The planes are moved into
 * the volume's index frame and each ray's lattice span [k0, k1] is cut to
 * them, deciding each lattice point with the very position the sampler
 * uses (origin + (k dt) dir), so a plane removes exactly the lattice points
 * behind it (up to a point within rounding of the plane, where the plane
 * test and the position may disagree by one ulp).  Convex clipping is an
 * interval per ray, so clipped renders keep every property of unclipped
 * ones (skipping, adaptive SRC segments start at the cut, statistics count
 * the kept points only).  A fixed-SRC segment cut by a plane is
 * represented by its first kept point (the lattice rule's max(j n, kv)
 * with kv the first point that the volume's box and the planes keep), so
 * no colour from behind a plane shows.
 *
 * Backends.  The scalar CPU renderer and the OpenCL kernels run the same
 * code for all of the above (lib/kernel/shade.h, blend.h, clip.h through
 * kernel/march.h): the double kernels bit for bit, the float ones (the
 * default) within 5e-5 (the float normal's rounding, raised to the
 * specular power).  OpenCL
 * takes every lattice point of a MIP or MinIP (the brick-range skipping is
 * the CPU's), so its stats.skipped_samples are 0 there; the image is the
 * same.  The SIMD renderers clip as the scalar one does (each ray's span
 * cut by kernel/clip.h before its lane starts: the same lattice points,
 * so TRC and fixed SRC without early termination count the same
 * stats.samples + stats.skipped_samples), on every method, within the SIMD
 * bound of "Numerics".  They shade too (shade and gradient_opacity, every
 * method: lib/simd/lanes_shade.h, kernel/shade.h's formula in float
 * lanes, the gradient only in steps where a lane's sample is visible, and
 * stats.gradient_samples counted per visible sample as above), within the
 * same bound: 1e-5 per channel on the shaded scenes of tests/c/test_simd.c;
 * on ch2-anterior TRC and fixed SRC differ from the scalar renderer by
 * what the unshaded paths do (1.5e-4), adaptive SRC by up to 5e-3 at the
 * few pixels where a segment ends a sample earlier or later (its normal is
 * then another point's).  For a uint8 volume the first shaded SIMD render
 * packs the voxels' central differences, 4 bytes a voxel kept with the
 * volume (in stats.setup_ms: 17 ms for ch2's 7.1 M voxels; one-sided on
 * the faces, where the sampler clamps, so that every gradient is one
 * interpolation of them).  Shaded TRC on ch2-anterior at step 0.5 (AVX2,
 * 1 thread) takes 2.0x the unshaded CPU time, adaptive SRC 1.6x.  They project
 * with every method (MIP, MinIP, average: lib/simd/loop_blend.h; fixed
 * SRC's and adaptive SRC's representatives counted n times, as above,
 * every point taken), TRC's MIP and MinIP with the
 * scalar renderer's brick-range skipping decided per point against the
 * running extreme (bit for bit the image without skipping; they skip a
 * little more than the scalar renderer, which decides per brick, and
 * stats.samples + stats.skipped_samples is the same; on ch2-anterior at
 * step 0.5 75 % of the points are skipped, 2.0x faster than without
 * skipping on AVX2).  They composite back to front with every method, no
 * early termination, within the SIMD bound of the scalar renderer and of
 * their own front to back (1e-5 per channel on the scenes of
 * tests/c/test_simd.c): TRC and fixed SRC march each ray from k1 down over
 * the same lattice points (fixed SRC: the same segment starts; its first
 * segment goes over the rest at the end), eq. 3 / eq. 10 one contribution
 * at a time, with the same empty-space skipping run backwards; adaptive
 * SRC finds its segments front to back as the scalar renderer does and
 * composites each ray's groups of 16 consecutive segments from the back
 * (lib/simd/loop_src_blocks.h), each group behind those before it.  On
 * ch2-anterior at step 0.5 (AVX2, 1 thread, CPU time, medians of 9
 * alternating) back to front takes 1.03x (TRC), 1.08x (fixed SRC) and
 * 1.25x (SRC) the time of front to back with early_stop 1.  So the CPU
 * backend renders every setting on the SIMD renderers where the ISA runs
 * (stats.isa says which).
 * segcast_composite (values without positions) takes blend and
 * back_to_front, and refuses shade, gradient_opacity and clipping planes.
 * ------------------------------------------------------------------------- */

#define SEGCAST_PROGRESS_INTERVAL_MS 2

/* Fills *settings with the defaults above, size included.  Always start
 * from these. */
SEGCAST_API void segcast_settings_default(segcast_settings *settings);

/* --- Statistics ----------------------------------------------------------- */

typedef struct segcast_stats {
    size_t size;              /* set by the caller: sizeof(segcast_stats),
                                 e.g. segcast_stats stats =
                                 SEGCAST_STATS_INIT;  the library writes
                                 no byte past it.  Since 0.2 */
    uint64_t rays;            /* rays cast (pixels) */
    uint64_t samples;         /* volume samples taken (trilinear), or sample
                                 values read by segcast_composite.  Counted
                                 as the scalar renderer takes them: in
                                 adaptive SRC the SIMD path may read up to
                                 15 more samples past a ray's early
                                 termination point (its last block), which
                                 are not counted */
    uint64_t gradient_samples;/* extra trilinear samples for G and for
                                 shading or gradient opacity (6 per
                                 gradient; shading takes one per visible
                                 sample or segment) */
    uint64_t skipped_samples; /* lattice points skipped in empty space */
    uint64_t tf_lookups;      /* classifications */
    uint64_t composites;      /* composition operations (eq. 2 or 9) */
    uint64_t terminated_rays; /* rays stopped by early ray termination */
    double render_ms;         /* wall time of the render itself */
    double setup_ms;          /* classification table, empty-space grid,
                                 uploads: work that a frame reuses */
    segcast_backend backend;
    segcast_isa isa;          /* the ISA used (CPU), SCALAR for OpenCL */
    uint32_t threads;         /* threads used (CPU) */
    char device[128];         /* "cpu" or the OpenCL platform: device */
    /* --- since 0.4: what the tolerance mode chose ("Tolerance mode") --- */
    double tolerance;         /* settings.tolerance of the render (-1: off) */
    double step;              /* the lattice step in voxels the render used:
                                 settings.step, or the tolerance mode's */
    double termination;       /* rays stopped once their transmittance fell
                                 to this (1 - early_stop) */
    uint64_t brick_segments;  /* brick passages composited as one segment in
                                 closed form (eq. 7), without a sample */
    uint64_t coarse_segments; /* segments of more than one lattice point
                                 standing on one sample (eq. 7-9) */
    double estimated_error;   /* the tolerance mode's estimate of the largest
                                 channel error of any pixel against the
                                 converged image (0 when it is off) */
} segcast_stats;

/* The initialiser of a stats struct: its size, every counter 0.  (Designated
 * in C, so that -Wmissing-field-initializers stays quiet.) */
#ifdef __cplusplus
#define SEGCAST_STATS_INIT { sizeof(segcast_stats) }
#else
#define SEGCAST_STATS_INIT { .size = sizeof(segcast_stats) }
#endif

/* --- Rendering ------------------------------------------------------------ */

/* Renders width x height pixels into rgba (premultiplied RGBA float32,
 * rgba[4 * (y * width + x) + c], row 0 at the top), which must hold
 * rgba_floats >= 4 * width * height floats.  stats may be NULL; else
 * stats->size must be at least the 0.2 size (SEGCAST_ERROR_INVALID_ARGUMENT
 * otherwise).  Only the render writes rgba: when argument checks fail it
 * is untouched, after SEGCAST_ERROR_CANCELLED it is defined (see
 * settings.progress), after other failures its content is unspecified. */
SEGCAST_API segcast_status segcast_render(segcast_context *ctx,
    const segcast_volume *volume, const segcast_tf *tf,
    const segcast_camera *camera, const segcast_settings *settings,
    uint32_t width, uint32_t height, float *rgba, size_t rgba_floats,
    segcast_stats *stats);

/* The composer on its own, without geometry: composites `rays` rays of
 * `samples_per_ray` sample values each (samples[r * samples_per_ray + i],
 * front first) with settings->method and its parameters, the sample
 * distance being settings->step * tf unit.  gradients, same shape, gives the
 * gradient magnitudes for the G criterion and is required when
 * settings->gradient_similarity >= 0 (else it may be NULL).  Writes
 * premultiplied RGBA per ray to rgba[4 * r + c] (rgba_floats >= 4 * rays),
 * over settings->background.  The renderer runs this very code on the
 * samples it takes, so both give the same bits on the same values.
 * Fixed SRC: the given samples are a ray's lattice from its entry into the
 * volume (k = 0 .. samples_per_ray - 1, kv = 0), so segment j is samples
 * [j n, j n + n), represented by sample j n, the last one shorter: what
 * segcast_render does on a ray whose entry point is a lattice start.
 * backend, isa, threads and the region fields are ignored (scalar). */
SEGCAST_API segcast_status segcast_composite(segcast_context *ctx,
    const segcast_tf *tf, const segcast_settings *settings,
    const float *samples, const float *gradients, size_t rays,
    size_t samples_per_ray, float *rgba, size_t rgba_floats,
    segcast_stats *stats);

/* --- Compositing partial images (sort-last) ------------------------------ */

/* A partial image: premultiplied RGBA float32, rgba[4 * (row * width + col)
 * + c], row 0 at the top, placed with its pixel (0, 0) at pixel (x, y) of a
 * common frame (the full image of the camera).  width or height 0: an empty
 * part (rgba may then be NULL). */
typedef struct segcast_image_part {
    const float *rgba;
    uint32_t x, y;
    uint32_t width, height;
} segcast_image_part;

/* Composites `count` parts, given FRONT TO BACK, behind what the
 * destination already holds: on every pixel the destination shares with a
 * part, d = d over p, i.e. d_c += (1 - d_a) * p_c for c = r, g, b, a (float32,
 * in that order; eq. 2 for whole images).  The destination rgba
 * (rgba_floats >= 4 * width * height) covers pixels [x, x + width) x
 * [y, y + height) of the frame; parts are clipped to it.  Start from zeros
 * (a transparent image) to composite from scratch; `over` is associative,
 * so a tree of these calls (each composites a run of consecutive parts into
 * the box that bounds them) gives the same image up to float rounding, in
 * whatever order the runs are done, as long as each keeps its place.
 *
 * Sort-last recipe (bricks on other threads, processes or machines): split
 * the volume's index box into bricks that share faces; render each with
 * settings.region = its box [lo, hi] (the upper face is half-open except at
 * the volume's last index), a zero background and early_stop 1, from a
 * volume that holds at least voxels lo .. hi + 1 (trilinear samples below
 * a face need the voxel past it; for fixed SRC of length n, also the
 * voxels of the representatives before its faces: e_a = (n - 1) dt
 * |dir_a| / spacing_a more on each side of axis a, rounded up, dir the
 * unit ray direction in the volume's frame, at most 1 for perspective);
 * crop each image to the brick's screen footprint; composite the parts
 * front to back, then put the result over the background.  For TRC and
 * fixed SRC this is the image of the whole volume up to float rounding
 * (adaptive SRC breaks segments at brick faces).
 * Front to back for a grid of bricks: along each axis a, bricks on the
 * eye's side come first -- orthographic: in the order of increasing
 * index when the view direction's local component d_a > 0, decreasing when
 * d_a < 0; perspective: from the brick holding the eye's coordinate
 * outwards on both sides (the eye in local index coordinates) -- and any
 * order that respects every axis at once, such as sorting by the tuple of
 * per-axis ranks, is a visibility order (segcast(3), "Sort-last
 * compositing"). */
SEGCAST_API segcast_status segcast_composite_over(segcast_context *ctx,
    float *rgba, size_t rgba_floats, uint32_t x, uint32_t y, uint32_t width,
    uint32_t height, const segcast_image_part *parts, size_t count);

/* --- Numerics of eq. 7 ---------------------------------------------------- */

/* W(A, n) = sum_{k=0}^{n-1} (1 - A)^k, extended to real n >= 0 by
 * (1 - (1-A)^n) / A, computed stably: W -> n as A -> 0 (denormals
 * included), W = 1 at A = 1 (n >= 1), W = 0 at n = 0.  Never NaN or Inf for
 * A in [0, 1] and finite n >= 0; NaN for arguments outside. */
SEGCAST_API double segcast_segment_weight(double alpha, double n);
SEGCAST_API float segcast_segment_weightf(float alpha, float n);
/* The opacity of n samples of opacity A: 1 - (1-A)^n = A * W(A, n). */
SEGCAST_API double segcast_segment_opacity(double alpha, double n);
SEGCAST_API float segcast_segment_opacityf(float alpha, float n);

/* --- Phantoms ------------------------------------------------------------- */

/* Fills out[size^3] (uint8, x fastest) with a built-in phantom on a cube of
 * `size` voxels per side (2..SEGCAST_MAX_PHANTOM_SIZE = 1024): "shepp-logan" (the 3D Shepp-Logan head
 * phantom, Kak & Slaney ellipsoids), "marschner-lobb" (alpha 0.25, f_M 6,
 * scaled to 0..255), "noise" (smooth value noise of little coherence).  The
 * same name is also a transfer function preset suited to it. */
SEGCAST_API segcast_status segcast_phantom(segcast_context *ctx,
    const char *name, size_t size, uint8_t *out, size_t out_bytes);
/* The name of phantom i (0, 1, ...), NULL past the last. */
SEGCAST_API const char *segcast_phantom_name(size_t index);

/* --- Image comparison ----------------------------------------------------- */

/* The error metrics of the standard scenes: both premultiplied RGBA images
 * (width * height pixels) are composited over black, i.e. their RGB taken as
 * linear floats; over the 3 * width * height channels: RMSE, PSNR =
 * 20 log10(1 / RMSE) in dB (INFINITY when equal) and the maximum absolute
 * channel error.  Any output pointer may be NULL. */
SEGCAST_API segcast_status segcast_image_compare(const float *rgba_a,
    const float *rgba_b, size_t width, size_t height, double *rmse,
    double *psnr, double *max_error);

/* --- Backends ------------------------------------------------------------- */

/* Whether this CPU and OS can run an ISA (AUTO and SCALAR: always). */
SEGCAST_API int segcast_isa_supported(segcast_isa isa);
/* "auto", "scalar", "sse2", "avx2", "avx512"; NULL for other values. */
SEGCAST_API const char *segcast_isa_name(segcast_isa isa);
/* The ISA that AUTO resolves to now (honouring $SEGCAST_ISA). */
SEGCAST_API segcast_isa segcast_isa_best(void);

/* OpenCL devices visible through the ICD loader, which is loaded at run
 * time: the library has no link-time dependency on libOpenCL.  count 0 and
 * SEGCAST_ERROR_UNSUPPORTED (with the reason in ctx) when none.
 *
 * The environment variable SEGCAST_OPENCL_DEVICE names the device when
 * settings.opencl_device is NULL (index or case-insensitive name
 * substring).  The kernel-selection variables are experimental (see the
 * end of this header).  With cl_khr_fp64 the kernels reproduce the scalar
 * CPU path bit for bit. */
SEGCAST_API segcast_status segcast_opencl_device_count(segcast_context *ctx,
    size_t *count);
/* "platform: device" of device i, NUL-terminated, truncated to size. */
SEGCAST_API segcast_status segcast_opencl_device_name(segcast_context *ctx,
    size_t index, char *name, size_t size);

#ifdef __cplusplus
}
#endif

#endif /* SEGCAST_H */

/* ===========================================================================
 * Experimental API: define SEGCAST_EXPERIMENTAL before including segcast.h.
 *
 * Outside the ABI promise (the model of zstd's ZSTD_STATIC_LINKING_ONLY):
 * what is here may change or go in any minor version, is not in
 * tests/abi/symbols.txt and is not compared by the ABI gate.  Its
 * functions are exported by libsegcast.a only, never by libsegcast.so, so
 * no binary can come to depend on them through the soname; link the static
 * library to use them.  What belongs here: knobs of one backend's current
 * implementation and entry points for the project's own tools (bench),
 * whose shape follows the implementation rather than the paper.
 *
 * Environment variables of the OpenCL backend's kernel choice (read at
 * each render):
 *   SEGCAST_CL_DIR         a folder of .cl files that replace the embedded
 *                          kernels (development; they include the shared
 *                          headers from ../lib/kernel beside it);
 *   SEGCAST_OPENCL_FP64    non-empty: the double kernel where the device
 *                          has cl_khr_fp64: images and work counters are
 *                          the scalar renderer's bit for bit.  Without it
 *                          OpenCL renders in float (positions, weights and
 *                          accumulators; the default, since GPUs run
 *                          doubles at a fraction of the float rate): the
 *                          same operations, images within PSNR 60 dB of
 *                          the scalar renderer's (test_opencl; measured
 *                          106-111 dB) and 1e-3 per channel
 *                          (test_orientation), counters equal up to the
 *                          lattice points a float position moves across a
 *                          box face; regions still partition exactly
 *                          (test_region_faces);
 *   SEGCAST_OPENCL_FP32    non-empty: float even with SEGCAST_OPENCL_FP64.
 * Both are read when a context first opens its OpenCL device.
 * ======================================================================== */
#if defined(SEGCAST_EXPERIMENTAL) && !defined(SEGCAST_H_EXPERIMENTAL)
#define SEGCAST_H_EXPERIMENTAL
#ifdef __cplusplus
extern "C" {
#endif
/* Declared without SEGCAST_API, so that only libsegcast.a exports these. */

/* The sampling microbenchmark of `make bench` (tools/bench): the bound the
 * machine sets on the renderer's sampling stage.  It takes exactly the
 * samples a TRC segcast_render with these settings takes when nothing is
 * skipped and no ray terminates (the same rays, lattice t_k = k dt, region,
 * tiles and settings.threads, and the same per-ISA dispatch, scalar
 * fallback included), trilinear interpolation only: no classification, no
 * composition.  rgba[4 * pixel] receives the sum of the pixel's samples,
 * the other three channels 0 (so the work cannot be optimised away; the
 * image is no picture).  settings.method, empty_space_skipping and
 * early_stop are ignored; settings.backend must be SEGCAST_BACKEND_CPU
 * (else SEGCAST_ERROR_UNSUPPORTED).  stats as segcast_render fills them:
 * rays, samples (tf_lookups and composites 0), isa, threads, render_ms.
 * Other errors are segcast_render's, and so are their messages. */
segcast_status segcast_sample_benchmark(segcast_context *ctx,
    const segcast_volume *volume, const segcast_camera *camera,
    const segcast_settings *settings, uint32_t width, uint32_t height,
    float *rgba, size_t rgba_floats, segcast_stats *stats);
#ifdef __cplusplus
}
#endif
#endif /* SEGCAST_EXPERIMENTAL */
