/*
 * kernel/types.h -- the one shim between C99 and OpenCL C for the shared
 * kernel headers (lib/kernel/, the model is Open VKL's *Shared.h).
 *
 * The layout of lib/kernel/ (each header includes what it needs):
 *   types.h           this shim: fixed-width integers, sc_real, SC_GLOBAL,
 *                     SC_KINLINE, SC_STATIC_CHECK, sc_fabsf / sc_sqrtf
 *   job.h             sc_kjob, the one job struct of host and kernels
 *                     (passed by value to every OpenCL kernel), with its
 *                     size checked on both sides
 *   ray.h             the span of a pixel and its exact lattice ends
 *                     (sc_kjob_ray), the lattice position of a sample
 *   sample.h          trilinear sampling and the gradient magnitude,
 *                     generated per voxel type (SC_DEFINE_SAMPLER)
 *   classify.h        the corrected TF table and its lookup (sc_classify)
 *   segment_weight.h  W(A, n) and 1 - (1 - A)^n (eq. 7)
 *   compose.h         the ray state, eq. 2 (TRC) and eq. 7-9 (SRC)
 *   march.h           the three methods along one span (TRC, fixed and
 *                     adaptive SRC), with empty-space skipping; its
 *                     includer supplies sampling and skipping (sc_march)
 * The scalar renderer (lib/render_scalar.c, the oracle) and the OpenCL
 * kernels (cl/render.cl) include them; tools/embed_cl.c inlines them into
 * the embedded kernel source, so an installed library needs no files.
 *
 * Rules for code in lib/kernel/: no libc call but the math functions both
 * languages have; no VLAs; memory outside the work-item only through
 * SC_GLOBAL pointers (__global in OpenCL, nothing in C); no size_t (use
 * uint64_t); the real type is sc_real: double in C (the scalar oracle),
 * float in OpenCL unless the program is built with -DSC_FP64=1 (devices
 * with cl_khr_fp64: then bit for bit the oracle).  Literals are written
 * unsuffixed where they meet sc_real: OpenCL builds without doubles pass
 * -cl-single-precision-constant.
 */
#ifndef SC_KERNEL_TYPES_H
#define SC_KERNEL_TYPES_H

#if defined(__OPENCL_C_VERSION__) || defined(__OPENCL_VERSION__)
#define SC_OPENCL 1
#pragma OPENCL FP_CONTRACT OFF
#if SC_FP64
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
typedef double sc_real;
#else
typedef float sc_real;
#endif
typedef uchar uint8_t;
typedef ushort uint16_t;
typedef short int16_t;
typedef uint uint32_t;
typedef int int32_t;
typedef ulong uint64_t;
typedef long int64_t;
#define SC_GLOBAL __global
#define sc_fabsf(x) fabs(x)
#if SC_FP64
/* As C's sqrtf: correctly rounded, through double (OpenCL's float sqrt
 * may be 3 ulp off). */
#define sc_sqrtf(x) ((float)sqrt((double)(x)))
#else
#define sc_sqrtf(x) sqrt(x)
#endif
#else /* C99 */
#define SC_OPENCL 0
#include <math.h>
#include <stdint.h>
typedef double sc_real;
#define SC_GLOBAL
#define sc_fabsf(x) fabsf(x)
#define sc_sqrtf(x) sqrtf(x)
#endif

/* OpenCL: always inlined.  PoCL's inliner leaves the sampler, the
 * classification and the composer as calls in the ray loop ("too costly");
 * forced inline, ch2-anterior renders 20-40 % faster on PoCL (float,
 * 2 cores, alternating runs: TRC 3040 / 2958 ms against 4190 / 3115,
 * SRC 2082 / 2277 against 3459 / 3525). */
#if SC_OPENCL
#define SC_KINLINE static inline __attribute__((always_inline))
#else
#define SC_KINLINE static inline
#endif

/* Before a loop over the three axes (or another short constant count):
 * unrolled in OpenCL.  PoCL builds with unrolling off, and a private array
 * indexed in a loop then stays in memory, which keeps the compiler from
 * vectorising the loop over rays around it (cl/render.cl's packet kernel).
 * C compilers unroll these loops unasked. */
#if SC_OPENCL
#define SC_UNROLL_LOOP _Pragma("unroll")
#else
#define SC_UNROLL_LOOP
#endif

/* A compile-time check in both languages (C99 has no _Static_assert). */
#define SC_STATIC_CHECK(name, cond) typedef char name[(cond) ? 1 : -1]

#endif /* SC_KERNEL_TYPES_H */
