/*
 * kernel/job.h -- sc_kjob, the one job struct of the host and the kernels:
 * everything a ray needs but the buffers (voxels, TF table, empty-brick
 * table), which kernels get as their own arguments and the host reads
 * through sc_render_job.
 *
 * The fields are listed once, in SC_KJOB_FIELDS, as X(KIND, name, dims):
 * KIND is REAL (sc_real), U32, I32 or F32, dims empty or an array bound.
 * The list is ordered by size (reals first), so that the struct has no
 * padding in any precision: SC_KJOB_PACKED checks that, here on the host
 * and again in the OpenCL compiler, where the host also passes the size it
 * packed (-DSC_KJOB_SIZE=...) and render.cl checks it (lib/opencl_launch.c
 * packs the struct field for field: the double variant is this very
 * struct, the float variant sc_kjob_f32 on the host).  A new field goes
 * into the list; a check that fails means it broke the ordering.
 */
#ifndef SC_KERNEL_JOB_H
#define SC_KERNEL_JOB_H

#include "kernel/types.h"

/* segcast.h's enums, for the kernels (the host checks they agree). */
#define SC_METHOD_TRC 0
#define SC_METHOD_SRC 1
#define SC_METHOD_SRC_FIXED 2
#define SC_REP_LAST 0
#define SC_REP_FIRST 1
#define SC_REP_MEAN 2

#define SC_KJOB_FIELDS(X)                                                         \
    /* camera in the volume's local frame (segcast.h, "Rays") */                \
    X(REAL, eye, [3]) X(REAL, right, [3]) X(REAL, up, [3]) X(REAL, dir, [3])     \
    X(REAL, spacing, [3])                                                        \
    /* the sampled box in index coordinates (render.c set_box) */               \
    X(REAL, box_lo, [3]) X(REAL, box_hi, [3])                                    \
    X(REAL, view_width, ) X(REAL, view_height, )                                 \
    X(REAL, dt, )           /* lattice step in world units: t_k = k dt */        \
    X(REAL, early_stop, )                                                        \
    X(U32, dims, [3])       /* voxels per axis */                               \
    X(U32, width, ) X(U32, height, )                                             \
    X(U32, perspective, )                                                        \
    X(U32, hi_closed, [3])  /* upper face closed (1) or shared, half-open (0) */ \
    /* composition (sc_compose_params) */                                       \
    X(I32, method, ) X(U32, max_length, ) X(U32, fixed_length, )                 \
    X(I32, use_gradient, ) X(I32, representative, )                              \
    X(F32, similarity, ) X(F32, gradient_similarity, ) X(F32, background, [4])   \
    /* the corrected TF table (sc_table, less its buffer) */                   \
    X(U32, table_entries, ) X(F32, table_lo, ) X(F32, table_scale, )             \
    X(F32, table_last, )                                                         \
    /* empty-space skipping: brick grid (sc_accel_bricks), 0: none */           \
    X(U32, bricks, [2]) X(U32, brick_log2, ) X(I32, skipping, )

#define SC_KIND_REAL sc_real
#define SC_KIND_U32 uint32_t
#define SC_KIND_I32 int32_t
#define SC_KIND_F32 float

#define SC_KJOB_MEMBER(kind, name, dims) SC_KIND_##kind name dims;
typedef struct sc_kjob {
    SC_KJOB_FIELDS(SC_KJOB_MEMBER)
} sc_kjob;

/* The sum of the fields' sizes: equal to sizeof(sc_kjob) when the struct
 * has no padding. */
#define SC_KJOB_FIELD_SIZE(kind, name, dims) + sizeof(SC_KIND_##kind dims)
#define SC_KJOB_PACKED_SIZE (0 SC_KJOB_FIELDS(SC_KJOB_FIELD_SIZE))
SC_STATIC_CHECK(sc_kjob_is_packed, sizeof(sc_kjob) == SC_KJOB_PACKED_SIZE);

#endif /* SC_KERNEL_JOB_H */
