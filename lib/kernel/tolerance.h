/*
 * kernel/tolerance.h -- the plan of the tolerance mode as the march reads
 * it (kernel/march_tolerance.h): one entry per brick of lib/accel.c's
 * min/max grid, and the ray-independent parameters.  lib/tolerance.c
 * (the planner) fills them; segcast.h, "Tolerance mode", explains them.
 */
#ifndef SC_KERNEL_TOLERANCE_H
#define SC_KERNEL_TOLERANCE_H

#include "kernel/types.h"


#define SC_TOL_CLASSES 24

/* One brick of the plan (lib/tolerance.c). */
typedef struct sc_tol_brick {
    float inv_rate;    /* 1 / rate (infinite for 0): the SIMD lanes' segment
                          length without a division */
    float rgb[3];      /* the classification of the brick's middle value: */
    float alpha;       /* its representative as a brick segment */
    float variation;   /* the largest difference of a sample's premultiplied
                          colour (and of its opacity times the brightest
                          colour) from the representative, over every value
                          the brick holds */
    float rate;        /* a bound on the same difference between two points
                          of the brick per index unit of distance: the TF's
                          slope over the brick's values times the data's
                          largest neighbour difference in the brick */
    float log2_t;      /* log2(1 - alpha) of the representative (<= 0), or
                          > 0: the brick is empty (every value of it has zero
                          opacity; for the SIMD lanes r >= 1, the bricks
                          closer than r are empty too); else sampled.  The SIMD lanes read
                          a brick as 8 floats (loop_tolerance.h) */
} sc_tol_brick;

/* What the march needs of the plan besides its bricks. */
typedef struct sc_tol_params {
    float share;       /* the segments' share of the tolerance, 19 e / 20 */
    float calibration; /* kappa: a segment whose samples lie within d of
                          its middle one at transmittance T is estimated
                          to err by T d^2 / kappa */
    float termination; /* 1 - early_stop: transmittance where rays stop */
    float brightest;   /* the largest colour channel (or background) */
    uint32_t bricks[3]; /* the brick grid of the plan, x fastest */
    uint32_t brick_log2; /* cells per brick side: 2^brick_log2 */
    /* Segment lengths with their own classification table, opacity
     * corrected for that many lattice steps: 1 (the render's table), 2, 3,
     * 4, 6, 8, 11, ... (about two per octave); 0 classes: every coarse
     * segment takes 1 - (1 - alpha)^n by powers. */
    uint32_t class_count;
    uint32_t class_len[SC_TOL_CLASSES];
} sc_tol_params;

#endif /* SC_KERNEL_TOLERANCE_H */
