/*
 * presets.h -- the transfer-function presets as data (presets.c), shared
 * with tf.c only.
 */
#ifndef SEGCAST_PRESETS_H
#define SEGCAST_PRESETS_H

#include <stddef.h>

/* A preset in the form of segcast_tf_create_points' arguments. */
typedef struct sc_tf_preset {
    const char *name;
    const double *opacity;   /* value, a pairs */
    size_t opacity_points;
    const double *color;     /* value, r, g, b quadruples */
    size_t color_points;
    double lo, hi;
    size_t entries;
    double unit;
} sc_tf_preset;

/* Preset i (0, 1, ...), NULL past the last. */
const sc_tf_preset *sc_tf_preset_at(size_t index);

#endif /* SEGCAST_PRESETS_H */
