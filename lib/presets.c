/*
 * presets.c -- the named transfer functions, as piecewise-linear control
 * points in the way of vtkPiecewiseFunction / vtkColorTransferFunction
 * (sampled into tables by segcast_tf_create_points).
 *
 * All four are for uint8 data (values 0..255), 256 entries over [0, 255]
 * (one entry per integer value) and opacity per 1 world unit (one voxel of
 * spacing 1).  No shading: colour and opacity carry all the structure.
 */
#include "presets.h"

#define COUNT(a) (sizeof(a) / sizeof((a)[0]))

/* "mri-soft": the transfer function of the standard scenes, exactly as in
 * docs/scenes.md.  Air, noise and CSF below 50 are transparent;
 * grey and white matter (about 100..200 in the Colin27 T1) rise from 0.10
 * to 0.40 per mm so that the cortex shows with some depth; fat and bright
 * tissue above 200 stay at 0.40.  Colour goes from a reddish brown at 50 to
 * a warm white at 255. */
static const double mri_soft_opacity[] = {
    50.0, 0.00,
    100.0, 0.10,
    200.0, 0.40,
};
static const double mri_soft_color[] = {
    50.0, 0.8, 0.4, 0.3,
    255.0, 1.0, 1.0, 0.9,
};

/* "shepp-logan": the modified Shepp-Logan phantom (Toft's contrast, Kak &
 * Slaney ellipsoids) has the intensities 1.0 (skull), 0.2 (brain), 0.0
 * (ventricles and background), 0.3 and 0.4 (the small features, where they
 * overlap the brain once or twice); scaled to 0..255 that is 255, 51, 0,
 * about 77 and 102.  The opacities make the piecewise constant regions read
 * as such: background and ventricles transparent; brain faint (0.01 per
 * voxel: a ray crossing 200 voxels of it still lets 0.99^200 = 13 % of
 * what lies behind through, visible but not a wall); the features
 * strongly opaque and coloured (0.3 per voxel); the skull thin and nearly
 * transparent (0.02) so it does not hide the inside.  The plateaus are
 * wide (flat from 40 to 62 and from 70 to 110) so that the partial-volume
 * values of trilinear interpolation at region borders do not make bright
 * rims, and SRC's similarity test has real runs of equal values to merge. */
static const double shepp_logan_opacity[] = {
    20.0, 0.00,
    40.0, 0.01,
    62.0, 0.01,
    70.0, 0.30,
    110.0, 0.30,
    130.0, 0.00,
    200.0, 0.00,
    240.0, 0.02,
};
static const double shepp_logan_color[] = {
    40.0, 0.55, 0.60, 0.85,    /* brain: cool grey-blue */
    62.0, 0.55, 0.60, 0.85,
    70.0, 1.00, 0.55, 0.20,    /* features: orange */
    110.0, 1.00, 0.30, 0.15,   /* brighter features: red */
    200.0, 0.95, 0.95, 0.95,   /* skull: white */
};

/* "marschner-lobb": the signal lies in [0, 1] (0..255 here) and its
 * classic display is the isosurface at 0.5 (127.5).  Without shading an
 * opaque isosurface renders as a flat silhouette, so this is a translucent
 * tent around the isovalue instead (opacity 0 at 100 and at 156, 0.15 per
 * voxel at 128): the rippled sheet of values near 0.5 is what shows, its
 * ripples seen edge-on in the standard -y view, and reconstruction and
 * sampling-rate errors appear as distorted or aliased ripples.  Colour runs
 * blue below the isovalue, white at it and orange above, so which side of
 * the sheet a pixel sees stays readable. */
static const double marschner_lobb_opacity[] = {
    100.0, 0.00,
    128.0, 0.15,
    156.0, 0.00,
};
static const double marschner_lobb_color[] = {
    100.0, 0.10, 0.30, 1.00,
    128.0, 1.00, 1.00, 1.00,
    156.0, 1.00, 0.50, 0.10,
};

/* "noise": smooth value noise over 0..255 with little coherence, the worst
 * case for SRC.  A gradual ramp (transparent up to 96, 0.05 per voxel at
 * 160, 0.30 at 255) keeps most of the value range visible, so nearly every
 * sample contributes and the similarity test is exercised everywhere
 * rather than skipped as empty space.  Colour from dark teal to yellow
 * shows which values dominate a pixel. */
static const double noise_opacity[] = {
    96.0, 0.00,
    160.0, 0.05,
    255.0, 0.30,
};
static const double noise_color[] = {
    96.0, 0.10, 0.45, 0.50,
    255.0, 1.00, 0.90, 0.20,
};

#define PRESET(name, op, col) \
    { name, op, COUNT(op) / 2, col, COUNT(col) / 4, 0.0, 255.0, 256, 1.0 }

static const sc_tf_preset presets[] = {
    PRESET("mri-soft", mri_soft_opacity, mri_soft_color),
    PRESET("shepp-logan", shepp_logan_opacity, shepp_logan_color),
    PRESET("marschner-lobb", marschner_lobb_opacity, marschner_lobb_color),
    PRESET("noise", noise_opacity, noise_color),
};

const sc_tf_preset *sc_tf_preset_at(size_t index)
{
    return index < COUNT(presets) ? &presets[index] : NULL;
}
