/*
 * compose.h -- the scalar composer: classification, eq. 2 (TRC) and eq. 7-9
 * (SRC), one sample at a time.  Its one definition is kernel/compose.h,
 * shared with the OpenCL kernels; this header gives it to the library's
 * files (segcast_composite, the scalar and SIMD renderers) with the
 * library's types around it.
 */
#ifndef SEGCAST_COMPOSE_H
#define SEGCAST_COMPOSE_H

#include "internal.h"
#include "kernel/compose.h"

#endif /* SEGCAST_COMPOSE_H */
