/* fuzz_tf.c -- libFuzzer entry point for the transfer function file parser
 * (text format and ParaView JSON).  Accepted points must satisfy what
 * segcast_tf_create_points requires: checked here, so a parser that lets
 * bad points through is a finding. */
#include "reader.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    cli_bytes in = {data, size};
    cli_tf_points p;
    if (cli_parse_tf(in, &p, NULL, 0) != 0) return 0;
    for (size_t i = 0; i < p.opacity_points; i++) {
        double v = p.opacity[2 * i], a = p.opacity[2 * i + 1];
        if (!isfinite(v) || !(a >= 0 && a <= 1)) abort();
        if (i > 0 && !(v >= p.opacity[2 * i - 2])) abort();
        if (i > 1 && v == p.opacity[2 * i - 4]) abort(); /* steps: two at most */
    }
    for (size_t i = 0; i < p.color_points; i++) {
        const double *c = p.color + 4 * i;
        if (!isfinite(c[0])) abort();
        for (int k = 1; k < 4; k++)
            if (!(c[k] >= 0 && c[k] <= 1)) abort();
        if (i > 0 && !(c[0] >= c[-4])) abort();
        if (i > 1 && c[0] == c[-8]) abort();
    }
    if (p.space > CLI_TF_DIVERGING) abort();
    /* The colour spaces keep colours in [0, 1]. */
    if (p.color_points >= 2) {
        double rgb[3];
        cli_tf_interpolate(p.space, p.color + 1, p.color + 5, 0.37, rgb);
        for (int k = 0; k < 3; k++)
            if (!(rgb[k] >= 0 && rgb[k] <= 1)) abort();
    }
    cli_tf_points_free(&p);
    return 0;
}
