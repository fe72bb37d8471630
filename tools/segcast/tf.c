/*
 * tf.c -- `segcast tf [NAME]`: the transfer function presets, one per line,
 * or NAME's table in the text format that --tf reads (each table entry an
 * opacity point `v a` and a colour point `v r g b`), so that
 *   segcast tf mri-soft > my.tf; (edit); segcast render --tf my.tf ...
 * starts from a preset.
 */
#include "cli.h"

#include <string.h>

static const char tf_help[] =
"usage: segcast tf [NAME]\n"
"\n"
"Without NAME: the preset names.  With NAME: its table as a TF text file\n"
"(lines \"v a\" for opacity, \"v r g b\" for colour, # comments).\n"
"\n"
"  --help              this text\n";

int cmd_tf(int argc, char **argv)
{
    const char *name = NULL;
    cli_args a;
    cli_args_init(&a, "tf", argc, argv);
    const char *opt, *operand;
    while (cli_args_next(&a, &opt, &operand)) {
        if (operand) {
            if (name) return cli_usage("tf", "\"%s\": one name only", operand);
            name = operand;
        } else if (strcmp(opt, "--help") == 0 || strcmp(opt, "-h") == 0) {
            if (cli_args_no_value(&a, opt)) return CLI_EXIT_USAGE;
            fputs(tf_help, stdout);
            return 0;
        } else {
            return cli_usage("tf", "unknown option %s", opt);
        }
    }
    if (!name) {
        for (size_t i = 0; segcast_tf_preset_name(i); i++)
            printf("%s\n", segcast_tf_preset_name(i));
        return 0;
    }
    segcast_context *ctx = NULL;
    segcast_tf *tf = NULL;
    if (segcast_context_create(&ctx) != SEGCAST_OK) {
        cli_error("tf", "cannot create a segcast context");
        return CLI_EXIT_FAILURE;
    }
    if (segcast_tf_create_preset(ctx, name, &tf) != SEGCAST_OK) {
        cli_error("tf", "%s: %s (see segcast tf)", name, segcast_last_error(ctx));
        segcast_context_destroy(ctx);
        return CLI_EXIT_FAILURE;
    }
    const float *rgba;
    size_t entries;
    double lo, hi, unit;
    segcast_tf_info(tf, &rgba, &entries, &lo, &hi, &unit);
    printf("# segcast tf %s: %zu entries over [%.9g, %.9g], opacity per %.9g "
           "world units\n", name, entries, lo, hi, unit);
    printf("# opacity: value a\n");
    for (size_t k = 0; k < entries; k++) {
        double v = lo + (hi - lo) * (double)k / (double)(entries - 1);
        printf("%.9g %.9g\n", v, rgba[4 * k + 3]);
    }
    printf("# colour: value r g b\n");
    for (size_t k = 0; k < entries; k++) {
        double v = lo + (hi - lo) * (double)k / (double)(entries - 1);
        printf("%.9g %.9g %.9g %.9g\n", v, rgba[4 * k], rgba[4 * k + 1], rgba[4 * k + 2]);
    }
    segcast_tf_release(tf);
    segcast_context_destroy(ctx);
    if (fflush(stdout) != 0) {
        cli_error("tf", "stdout: write failed");
        return CLI_EXIT_FAILURE;
    }
    return 0;
}
