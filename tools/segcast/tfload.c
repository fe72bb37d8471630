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
 */
#include "cli.h"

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

int cli_load_tf(segcast_context *ctx, const char *spec, const char *opacity_file,
                const double *domain, segcast_tf **out, char *err, size_t errsize)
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
    if (read_points(spec, &p, err, errsize)) return -1;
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
        /* --opacity replaces the file's own opacity points. */
        free(p.opacity);
        p.opacity = op.opacity;
        p.opacity_points = op.opacity_points;
        op.opacity = NULL;
        cli_tf_points_free(&op);
    }
    int rc = -1;
    if (p.opacity_points == 0) {
        cli_set_err(err, errsize, "%s: no opacity points (lines \"v a\", or "
                    "\"Points\" in JSON); give them or --opacity FILE", spec);
        goto done;
    }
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
    if (segcast_tf_create_points(ctx, p.opacity, p.opacity_points, color,
                                 color_points, lo, hi, TF_FILE_ENTRIES, 1.0,
                                 out) != SEGCAST_OK) {
        *out = NULL;
        cli_set_err(err, errsize, "%s: %s", spec, segcast_last_error(ctx));
        goto done;
    }
    rc = 0;
done:
    cli_tf_points_free(&p);
    return rc;
}
