/*
 * info.c -- `segcast info [FILE]`: what a volume file holds, or, without
 * FILE, what this build of the library can do.  Output is "key: value"
 * lines on stdout.
 */
#include "cli.h"

#include <string.h>

static const char info_help[] =
"usage: segcast info [FILE] [OPTIONS]\n"
"\n"
"With FILE (- for stdin): its format, dims, type, spacing, orientation\n"
"(RAS world: axis codes, origin, direction), value range, byte order,\n"
"encoding and NIfTI scaling.  Without: the library version,\n"
"backends, ISAs and OpenCL devices.\n"
"\n"
CLI_VOLUME_OPTIONS_HELP
"  --help              this text\n";

static int info_library(void)
{
    segcast_context *ctx = NULL;
    if (segcast_context_create(&ctx) != SEGCAST_OK) {
        cli_error("info", "cannot create a segcast context");
        return CLI_EXIT_FAILURE;
    }
    printf("segcast: %s\n", SEGCAST_VERSION_STRING);
    printf("library: %s\n", segcast_version());
    printf("isa supported:");
    for (int i = SEGCAST_ISA_SCALAR; i <= SEGCAST_ISA_AVX512; i++)
        if (segcast_isa_supported((segcast_isa)i))
            printf(" %s", segcast_isa_name((segcast_isa)i));
    printf("\n");
    const char *best = segcast_isa_name(segcast_isa_best());
    printf("isa best: %s\n", best ? best : "unknown");
    size_t count = 0;
    segcast_status st = segcast_opencl_device_count(ctx, &count);
    printf("backends: cpu%s\n", st == SEGCAST_OK && count > 0 ? " opencl" : "");
    if (st != SEGCAST_OK || count == 0) {
        const char *why = segcast_last_error(ctx);
        printf("opencl devices: 0 (%s)\n", why && why[0] ? why : "none found");
    } else {
        printf("opencl devices: %zu\n", count);
        for (size_t i = 0; i < count; i++) {
            char name[256];
            if (segcast_opencl_device_name(ctx, i, name, sizeof name) == SEGCAST_OK)
                printf("opencl device %zu: %s\n", i, name);
            else
                printf("opencl device %zu: (%s)\n", i, segcast_last_error(ctx));
        }
    }
    printf("phantoms:");
    for (size_t i = 0; segcast_phantom_name(i); i++) printf(" %s", segcast_phantom_name(i));
    printf("\ntf presets:");
    for (size_t i = 0; segcast_tf_preset_name(i); i++) printf(" %s", segcast_tf_preset_name(i));
    printf("\n");
    segcast_context_destroy(ctx);
    return 0;
}

/* The grid in the CLI's world (RAS): where it came from, its axis codes,
 * origin and direction (row-major; column c is index axis c). */
static void print_orientation(const cli_volume_data *m)
{
    char code[4];
    cli_axis_codes(m->direction, code);
    printf("orientation: %s\n", code);
    printf("orientation from: %s%s\n", m->orientation_from,
           m->sheared ? " (sheared: the nearest rotation is used)" : "");
    if (m->space[0]) printf("space: %s\n", m->space);
    if (m->units && m->units[0]) printf("units: %s\n", m->units);
    printf("origin: %.9g %.9g %.9g\n", m->origin[0] + 0.0, m->origin[1] + 0.0,
           m->origin[2] + 0.0);
    printf("direction:");
    for (int r = 0; r < 3; r++)
        printf("%s %.9g %.9g %.9g", r ? ";" : "", m->direction[3 * r] + 0.0,
               m->direction[3 * r + 1] + 0.0, m->direction[3 * r + 2] + 0.0);
    printf("\n");
}

int cmd_info(int argc, char **argv)
{
    cli_read_opts ro;
    cli_read_opts_default(&ro);
    int raw = 0;
    const char *path = NULL;
    cli_args a;
    cli_args_init(&a, "info", argc, argv);
    const char *opt, *operand;
    while (cli_args_next(&a, &opt, &operand)) {
        if (operand) {
            if (path) return cli_usage("info", "\"%s\": one file only", operand);
            path = operand;
            continue;
        }
        int handled = cli_volume_option(&a, opt, &ro, &raw);
        if (handled < 0) return CLI_EXIT_USAGE;
        if (handled) continue;
        if (strcmp(opt, "--help") == 0 || strcmp(opt, "-h") == 0) {
            if (cli_args_no_value(&a, opt)) return CLI_EXIT_USAGE;
            fputs(info_help, stdout);
            return 0;
        }
        return cli_usage("info", "unknown option %s", opt);
    }
    if (cli_raw_check("info", raw)) return CLI_EXIT_USAGE;
    if (!path) {
        if (raw) return cli_usage("info", "raw options need a FILE");
        return info_library();
    }

    segcast_context *ctx = NULL;
    if (segcast_context_create(&ctx) != SEGCAST_OK) {
        cli_error("info", "cannot create a segcast context");
        return CLI_EXIT_FAILURE;
    }
    segcast_volume *vol = NULL;
    cli_volume_keep keep;
    cli_volume_data m;
    char err[2048];
    if (cli_load_volume_borrowing(ctx, path, &ro, raw, &vol, &m, &keep, err, sizeof err)) {
        cli_error_msg(err);
        segcast_context_destroy(ctx);
        return CLI_EXIT_FAILURE;
    }
    double lo = 0, hi = 0;
    segcast_volume_info(vol, NULL, NULL, NULL, &lo, &hi);
    printf("file: %s\n", strcmp(path, "-") == 0 ? "stdin" : path);
    printf("format: %s\n", m.format);
    printf("dims: %zu %zu %zu\n", m.dims[0], m.dims[1], m.dims[2]);
    printf("voxels: %llu\n",
           (unsigned long long)m.dims[0] * m.dims[1] * m.dims[2]);
    printf("type: %s\n", cli_stype_name(m.stored));
    if (strcmp(cli_stype_name(m.stored), cli_dtype_name(m.type)) != 0)
        printf("converted to: %s\n", cli_dtype_name(m.type));
    printf("spacing: %.9g %.9g %.9g\n", m.spacing[0], m.spacing[1], m.spacing[2]);
    print_orientation(&m);
    printf("value range: %.9g %.9g\n", lo, hi);
    printf("endian: %s\n", cli_stype_size(m.stored) == 1 ? "(single bytes)"
                           : m.big_endian ? "big" : "little");
    printf("encoding: %s\n", m.encoding);
    printf("data offset: %llu\n", (unsigned long long)m.data_offset);
    if (m.data_file[0]) printf("data file: %s\n", m.data_file);
    if (m.has_scaling) {
        printf("scl_slope: %.9g\n", m.scl_slope);
        printf("scl_inter: %.9g\n", m.scl_inter);
        printf("scaling: %s\n", m.scaling_applied ? "applied" : "none");
    }
    segcast_volume_release(vol);
    segcast_context_destroy(ctx);
    cli_volume_keep_free(&keep);
    if (fflush(stdout) != 0) {
        cli_error("info", "stdout: write failed");
        return CLI_EXIT_FAILURE;
    }
    return 0;
}
