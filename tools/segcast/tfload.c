/*
 * tfload.c -- --tf NAME|FILE, --opacity FILE and --tf-domain into a
 * segcast_tf.
 *
 * A preset name wins over a file of the same name (write ./NAME for the
 * file).  A file's points are sampled into a table of TF_FILE_ENTRIES
 * entries over --tf-domain, by default the span of its points (beyond them
 * the functions are constant, which the clamping of the table gives
 * exactly).  A file without colour points is white; one without opacity
 * points needs --opacity.  --tf-domain on a preset keeps its table and
 * moves it to the new domain (mri-soft on 12-bit data: 0,4095).
 *
 * Normalised files are applied as ParaView applies a preset: a file whose
 * values are fractions (a JSON colour map with every value in [0, 1], or a
 * text file saying `normalized`) has its points mapped linearly from the
 * span of its own values to --tf-domain, or else to the data's value range;
 * that is also the table's domain.  Each file (--tf, --opacity) is mapped
 * on its own.  Colours are interpolated in the file's colour space: for
 * RGB the points go to segcast_tf_create_points as they are; for HSV, Lab
 * and Diverging the colour is evaluated at every table position here (and
 * handed on as one point per entry, which the table then holds exactly).
 * A step (two points at one value v) is the first colour below v and the
 * second from v on: the first point moves to the double just below v.
 */
#include "cli.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define TF_FILE_ENTRIES 4096

static int is_preset(const char *name)
{
    for (size_t i = 0; segcast_tf_preset_name(i); i++)
        if (strcmp(segcast_tf_preset_name(i), name) == 0) return 1;
    return 0;
}

static int read_points(const char *path, cli_tf_points *p, char *err, size_t errsize)
{
    cli_file f;
    char ferr[512];
    if (cli_file_open(path, (uint64_t)64 << 20, &f, ferr, sizeof ferr))
        return cli_set_err(err, errsize, "%s: %s", path, ferr);
    int rc = cli_parse_tf(f.bytes, p, ferr, sizeof ferr);
    cli_file_close(&f);
    if (rc) return cli_set_err(err, errsize, "%s: %s", path, ferr);
    return 0;
}

/* value -> lo + (value - from) / (to - from) * (hi - lo) for every point
 * (stride numbers each) of a normalised list. */
static void rescale(double *p, size_t points, size_t stride, double from, double to,
                    double lo, double hi)
{
    for (size_t i = 0; i < points; i++) {
        double *v = p + stride * i;
        *v = to > from ? lo + (*v - from) / (to - from) * (hi - lo) : lo;
    }
}

/* The span of a file's values. */
static void span(const cli_tf_points *p, double *from, double *to)
{
    *from = INFINITY;
    *to = -INFINITY;
    for (size_t i = 0; i < p->opacity_points; i++) {
        *from = fmin(*from, p->opacity[2 * i]);
        *to = fmax(*to, p->opacity[2 * i]);
    }
    for (size_t i = 0; i < p->color_points; i++) {
        *from = fmin(*from, p->color[4 * i]);
        *to = fmax(*to, p->color[4 * i]);
    }
}

static void apply_normalized(cli_tf_points *p, const double target[2])
{
    if (!p->normalized) return;
    double from, to;
    span(p, &from, &to);
    rescale(p->opacity, p->opacity_points, 2, from, to, target[0], target[1]);
    rescale(p->color, p->color_points, 4, from, to, target[0], target[1]);
}

/* A step's first point moves just below the second: the library wants
 * values strictly increasing. */
static void open_steps(double *p, size_t points, size_t stride)
{
    for (size_t i = points; i-- > 1;)
        if (p[stride * (i - 1)] >= p[stride * i])
            p[stride * (i - 1)] = nextafter(p[stride * i], -INFINITY);
}

/* The colour function sampled at the table positions in its colour space:
 * one point per entry. */
static double *colour_table(const cli_tf_points *p, double lo, double hi,
                            size_t entries)
{
    double *t = malloc(4 * entries * sizeof *t);
    if (!t) return NULL;
    const double *c = p->color;
    size_t n = p->color_points, seg = 0;
    for (size_t k = 0; k < entries; k++) {
        /* The positions exactly as segcast_tf_create_points computes them. */
        double x = k + 1 == entries ? hi : lo + (hi - lo) * (double)k / (double)(entries - 1);
        double *o = t + 4 * k;
        o[0] = x;
        if (x <= c[0] || n == 1) {
            memcpy(o + 1, c + 1, 3 * sizeof *o);
        } else if (x >= c[4 * (n - 1)]) {
            memcpy(o + 1, c + 4 * (n - 1) + 1, 3 * sizeof *o);
        } else {
            while (seg + 2 < n && c[4 * (seg + 1)] <= x) seg++;
            const double *a = c + 4 * seg, *b = a + 4;
            cli_tf_interpolate(p->space, a + 1, b + 1, (x - a[0]) / (b[0] - a[0]), o + 1);
        }
    }
    return t;
}

int cli_load_tf(segcast_context *ctx, const char *spec, const char *opacity_file,
                const double *domain, const double *data_range, segcast_tf **out,
                char *err, size_t errsize)
{
    *out = NULL;
    if (is_preset(spec)) {
        if (opacity_file)
            return cli_set_err(err, errsize,
                               "--opacity: works with a TF file, not the preset %s",
                               spec);
        segcast_tf *tf;
        if (segcast_tf_create_preset(ctx, spec, &tf) != SEGCAST_OK)
            return cli_set_err(err, errsize, "--tf %s: %s", spec,
                               segcast_last_error(ctx));
        if (!domain) {
            *out = tf;
            return 0;
        }
        const float *rgba;
        size_t entries;
        double unit;
        segcast_status st = segcast_tf_info(tf, &rgba, &entries, NULL, NULL, &unit);
        segcast_tf *moved = NULL;
        if (st == SEGCAST_OK)
            st = segcast_tf_create_table(ctx, rgba, entries, domain[0], domain[1],
                                         unit, &moved);
        segcast_tf_release(tf);
        if (st != SEGCAST_OK)
            return cli_set_err(err, errsize, "--tf-domain: %s", segcast_last_error(ctx));
        *out = moved;
        return 0;
    }

    cli_tf_points p, op;
    memset(&op, 0, sizeof op);
    if (access(spec, F_OK) != 0)
        return cli_set_err(err, errsize,
                           "--tf %s: neither a preset (segcast tf lists them) nor a "
                           "file", spec);
    /* Where normalised files go: --tf-domain, else the data range. */
    double target[2] = {0.0, 1.0};
    if (domain) memcpy(target, domain, sizeof target);
    else if (data_range) memcpy(target, data_range, sizeof target);
    if (!(target[1] > target[0])) target[0] -= 0.5, target[1] += 0.5;
    if (read_points(spec, &p, err, errsize)) return -1;
    apply_normalized(&p, target);
    int normalized = p.normalized;
    if (opacity_file) {
        if (read_points(opacity_file, &op, err, errsize)) {
            cli_tf_points_free(&p);
            return -1;
        }
        if (op.opacity_points == 0) {
            cli_tf_points_free(&p);
            cli_tf_points_free(&op);
            return cli_set_err(err, errsize, "%s: no opacity points", opacity_file);
        }
        apply_normalized(&op, target);
        normalized |= op.normalized;
        /* --opacity replaces the file's own opacity points. */
        free(p.opacity);
        p.opacity = op.opacity;
        p.opacity_points = op.opacity_points;
        op.opacity = NULL;
        cli_tf_points_free(&op);
    }
    int rc = -1;
    double *table = NULL;
    if (p.opacity_points == 0) {
        cli_set_err(err, errsize, "%s: no opacity points (lines \"v a\", or "
                    "\"Points\" in JSON); give them or --opacity FILE", spec);
        goto done;
    }
    if (normalized && !domain) domain = target;
    static const double white[4] = {0.0, 1.0, 1.0, 1.0};
    const double *color = p.color_points ? p.color : white;
    size_t color_points = p.color_points ? p.color_points : 1;
    double lo, hi;
    if (domain) {
        lo = domain[0];
        hi = domain[1];
    } else {
        lo = p.opacity[0];
        hi = p.opacity[2 * (p.opacity_points - 1)];
        if (p.color_points) {
            if (p.color[0] < lo) lo = p.color[0];
            if (p.color[4 * (p.color_points - 1)] > hi) hi = p.color[4 * (p.color_points - 1)];
        }
        if (!(hi > lo)) {
            /* A single value: constant functions; any small domain works. */
            lo -= 0.5;
            hi += 0.5;
        }
    }
    open_steps(p.opacity, p.opacity_points, 2);
    open_steps(p.color, p.color_points, 4);
    if (p.space != CLI_TF_RGB && p.color_points > 1) {
        table = colour_table(&p, lo, hi, TF_FILE_ENTRIES);
        if (!table) {
            cli_set_err(err, errsize, "%s: out of memory", spec);
            goto done;
        }
        color = table;
        color_points = TF_FILE_ENTRIES;
    }
    if (segcast_tf_create_points(ctx, p.opacity, p.opacity_points, color,
                                 color_points, lo, hi, TF_FILE_ENTRIES, 1.0,
                                 out) != SEGCAST_OK) {
        *out = NULL;
        cli_set_err(err, errsize, "%s: %s", spec, segcast_last_error(ctx));
        goto done;
    }
    rc = 0;
done:
    free(table);
    cli_tf_points_free(&p);
    return rc;
}
