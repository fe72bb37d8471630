/*
 * colorspace.c -- interpolation between two colours in the colour spaces of
 * VTK's vtkColorTransferFunction (which ParaView's presets name in
 * "ColorSpace"): RGB, HSV (hue the short way round, VTK's HSVWrap), CIELAB
 * (sRGB with its gamma, D65 white, as vtkMath::RGBToLab) and Diverging
 * (Moreland, "Diverging Color Maps for Scientific Visualization", ISVC
 * 2009: Msh, a polar CIELAB, with white put between two saturated
 * colours of distant hues, and the hue of an unsaturated end spun).
 */
#include "reader.h"

#include <math.h>
#include <string.h>

#define CS_PI 3.14159265358979323846

static void rgb_to_hsv(const double c[3], double hsv[3])
{
    double mx = fmax(c[0], fmax(c[1], c[2])), mn = fmin(c[0], fmin(c[1], c[2]));
    double h = 0.0, s = mx > 0 ? (mx - mn) / mx : 0.0;
    if (s > 0) {
        double d = mx - mn;
        if (c[0] == mx) h = (c[1] - c[2]) / d / 6.0;
        else if (c[1] == mx) h = 1.0 / 3.0 + (c[2] - c[0]) / d / 6.0;
        else h = 2.0 / 3.0 + (c[0] - c[1]) / d / 6.0;
        if (h < 0) h += 1.0;
    }
    hsv[0] = h, hsv[1] = s, hsv[2] = mx;
}

static void hsv_to_rgb(const double hsv[3], double c[3])
{
    double h = hsv[0] * 6.0, s = hsv[1], v = hsv[2];
    int i = (int)floor(h);
    double f = h - i, p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
    switch (((i % 6) + 6) % 6) {
    case 0: c[0] = v, c[1] = t, c[2] = p; break;
    case 1: c[0] = q, c[1] = v, c[2] = p; break;
    case 2: c[0] = p, c[1] = v, c[2] = t; break;
    case 3: c[0] = p, c[1] = q, c[2] = v; break;
    case 4: c[0] = t, c[1] = p, c[2] = v; break;
    default: c[0] = v, c[1] = p, c[2] = q; break;
    }
}

/* sRGB (D65) <-> CIELAB, with vtkMath's constants. */
static const double white[3] = {0.9505, 1.000, 1.089};

static void rgb_to_lab(const double c[3], double lab[3])
{
    double l[3], f[3];
    for (int k = 0; k < 3; k++)
        l[k] = c[k] > 0.04045 ? pow((c[k] + 0.055) / 1.055, 2.4) : c[k] / 12.92;
    double xyz[3] = {l[0] * 0.4124 + l[1] * 0.3576 + l[2] * 0.1805,
                     l[0] * 0.2126 + l[1] * 0.7152 + l[2] * 0.0722,
                     l[0] * 0.0193 + l[1] * 0.1192 + l[2] * 0.9505};
    for (int k = 0; k < 3; k++) {
        double v = xyz[k] / white[k];
        f[k] = v > 0.008856 ? cbrt(v) : 7.787 * v + 16.0 / 116.0;
    }
    lab[0] = 116.0 * f[1] - 16.0;
    lab[1] = 500.0 * (f[0] - f[1]);
    lab[2] = 200.0 * (f[1] - f[2]);
}

static void lab_to_rgb(const double lab[3], double c[3])
{
    double f[3];
    f[1] = (lab[0] + 16.0) / 116.0;
    f[0] = lab[1] / 500.0 + f[1];
    f[2] = f[1] - lab[2] / 200.0;
    double xyz[3];
    for (int k = 0; k < 3; k++) {
        double cube = f[k] * f[k] * f[k];
        xyz[k] = white[k] * (cube > 0.008856 ? cube : (f[k] - 16.0 / 116.0) / 7.787);
    }
    double l[3] = {xyz[0] * 3.2406 + xyz[1] * -1.5372 + xyz[2] * -0.4986,
                   xyz[0] * -0.9689 + xyz[1] * 1.8758 + xyz[2] * 0.0415,
                   xyz[0] * 0.0557 + xyz[1] * -0.2040 + xyz[2] * 1.0570};
    for (int k = 0; k < 3; k++)
        c[k] = l[k] > 0.0031308 ? 1.055 * pow(l[k], 1 / 2.4) - 0.055 : 12.92 * l[k];
    /* Out of gamut: scaled down, then clipped at 0 (as vtkMath does). */
    double mx = fmax(c[0], fmax(c[1], c[2]));
    for (int k = 0; k < 3; k++) {
        if (mx > 1.0) c[k] /= mx;
        if (c[k] < 0.0) c[k] = 0.0;
    }
}

static void lab_to_msh(const double lab[3], double msh[3])
{
    double m = sqrt(lab[0] * lab[0] + lab[1] * lab[1] + lab[2] * lab[2]);
    double s = m > 0.001 ? acos(lab[0] / m) : 0.0;
    msh[0] = m, msh[1] = s, msh[2] = s > 0.001 ? atan2(lab[2], lab[1]) : 0.0;
}

static double angle_diff(double a, double b)
{
    double d = fabs(a - b);
    while (d >= 2 * CS_PI) d -= 2 * CS_PI;
    return d > CS_PI ? 2 * CS_PI - d : d;
}

/* Moreland's hue for the unsaturated end: spun so that the perceived
 * change stays near constant (away from 0, except in purple hues). */
static double adjust_hue(const double msh[3], double unsat_m)
{
    if (msh[0] >= unsat_m - 0.1) return msh[2];
    double spin = msh[1] * sqrt(unsat_m * unsat_m - msh[0] * msh[0]) /
                  (msh[0] * sin(msh[1]));
    return msh[2] > -0.3 * CS_PI ? msh[2] + spin : msh[2] - spin;
}

static void diverging(const double a[3], const double b[3], double t, double out[3])
{
    double lab1[3], lab2[3], m1[3], m2[3];
    rgb_to_lab(a, lab1);
    rgb_to_lab(b, lab2);
    lab_to_msh(lab1, m1);
    lab_to_msh(lab2, m2);
    if (m1[1] > 0.05 && m2[1] > 0.05 && angle_diff(m1[2], m2[2]) > 0.33 * CS_PI) {
        /* Two saturated colours of distant hues: white in the middle. */
        double mid = fmax(88.0, fmax(m1[0], m2[0]));
        if (t < 0.5) {
            m2[0] = mid, m2[1] = 0.0, m2[2] = 0.0;
            t = 2.0 * t;
        } else {
            m1[0] = mid, m1[1] = 0.0, m1[2] = 0.0;
            t = 2.0 * t - 1.0;
        }
    }
    if (m1[1] < 0.05 && m2[1] > 0.05) m1[2] = adjust_hue(m2, m1[0]);
    else if (m2[1] < 0.05 && m1[1] > 0.05) m2[2] = adjust_hue(m1, m2[0]);
    double m[3], lab[3];
    for (int k = 0; k < 3; k++) m[k] = (1 - t) * m1[k] + t * m2[k];
    lab[0] = m[0] * cos(m[1]);
    lab[1] = m[0] * sin(m[1]) * cos(m[2]);
    lab[2] = m[0] * sin(m[1]) * sin(m[2]);
    lab_to_rgb(lab, out);
}

void cli_tf_interpolate(cli_tf_space space, const double a[3], const double b[3],
                        double t, double out[3])
{
    double p[3], q[3], r[3];
    switch (space) {
    case CLI_TF_HSV:
        rgb_to_hsv(a, p);
        rgb_to_hsv(b, q);
        if (fabs(p[0] - q[0]) > 0.5) {
            if (p[0] > q[0]) p[0] -= 1.0;
            else q[0] -= 1.0;
        }
        for (int k = 0; k < 3; k++) r[k] = (1 - t) * p[k] + t * q[k];
        if (r[0] < 0) r[0] += 1.0;
        hsv_to_rgb(r, out);
        break;
    case CLI_TF_LAB:
        rgb_to_lab(a, p);
        rgb_to_lab(b, q);
        for (int k = 0; k < 3; k++) r[k] = (1 - t) * p[k] + t * q[k];
        lab_to_rgb(r, out);
        break;
    case CLI_TF_DIVERGING:
        diverging(a, b, t, out);
        break;
    default:
        for (int k = 0; k < 3; k++) out[k] = a[k] + t * (b[k] - a[k]);
        break;
    }
    for (int k = 0; k < 3; k++) out[k] = fmin(1.0, fmax(0.0, out[k]));
}

int cli_tf_space_parse(const char *name, cli_tf_space *out)
{
    static const struct {
        const char *name;
        cli_tf_space space;
    } names[] = {{"RGB", CLI_TF_RGB}, {"HSV", CLI_TF_HSV}, {"Lab", CLI_TF_LAB},
                 {"CIELAB", CLI_TF_LAB}, {"Diverging", CLI_TF_DIVERGING}};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        if (strcmp(name, names[i].name) == 0) {
            *out = names[i].space;
            return 0;
        }
    return -1;
}
