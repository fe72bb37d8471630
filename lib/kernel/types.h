/*
 * types.h -- the shim that lets lib/kernel headers compile as C99 and as
 * OpenCL C: the real type and the fixed-width integers.
 *
 * (The shade branch's minimal version, so that its headers build before the
 * kernel branch's layout lands; the kernel branch owns this file and its
 * version replaces this one.)
 */
#ifndef SC_KERNEL_TYPES_H
#define SC_KERNEL_TYPES_H

#ifdef __OPENCL_VERSION__
typedef long int64_t;
typedef uint uint32_t;
#ifndef sc_real
#define sc_real float
#endif
#else
#include <math.h>
#include <stdint.h>
/* The scalar oracle works in double (segcast.h, "Numerics"). */
#ifndef sc_real
#define sc_real double
#endif
#endif

#endif /* SC_KERNEL_TYPES_H */
