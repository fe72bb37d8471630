/*
 * phantom.c -- `segcast phantom NAME SIZE [-o OUT.nrrd] [--gzip]`: a
 * built-in phantom (segcast_phantom) as a uint8 NRRD volume, spacing 1,
 * raw or gzip encoding, on stdout by default, so that
 *   segcast phantom shepp-logan 256 | segcast render - -o out.png
 * works.
 */
#include "cli.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <zlib.h>

static const char phantom_help[] =
"usage: segcast phantom NAME SIZE [-o OUT.nrrd] [--gzip] [--force]\n"
"\n"
"Writes the phantom NAME (shepp-logan|marschner-lobb|noise) on SIZE^3\n"
"voxels (2..1024) as a uint8 NRRD volume to OUT (default: stdout).\n"
"\n"
"  -o, --output OUT    the NRRD file; - is stdout\n"
"  --gzip              gzip encoding instead of raw\n"
"  --force             replace a write-protected OUT\n"
"  --help              this text\n";

/* The voxels gzip-compressed (deflate with a gzip wrapper: windowBits 31). */
static int write_gzip(FILE *f, const uint8_t *data, size_t size, char *err,
                      size_t errsize)
{
    z_stream z;
    memset(&z, 0, sizeof z);
    if (deflateInit2(&z, 6, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK)
        return cli_set_err(err, errsize, "gzip: cannot start zlib");
    unsigned char buf[1 << 16];
    size_t fed = 0;
    int rc;
    do {
        if (z.avail_in == 0 && fed < size) {
            size_t chunk = size - fed < (size_t)1 << 30 ? size - fed : (size_t)1 << 30;
            z.next_in = (Bytef *)(uintptr_t)(data + fed);
            z.avail_in = (uInt)chunk;
            fed += chunk;
        }
        z.next_out = buf;
        z.avail_out = sizeof buf;
        rc = deflate(&z, fed == size ? Z_FINISH : Z_NO_FLUSH);
        size_t have = sizeof buf - z.avail_out;
        if (have && fwrite(buf, 1, have, f) != have) {
            deflateEnd(&z);
            return cli_set_err(err, errsize, "write failed: %s", strerror(errno));
        }
    } while (rc != Z_STREAM_END && (rc == Z_OK || rc == Z_BUF_ERROR));
    deflateEnd(&z);
    if (rc != Z_STREAM_END) return cli_set_err(err, errsize, "gzip: deflate failed");
    return 0;
}

int cmd_phantom(int argc, char **argv)
{
    const char *name = NULL, *size_text = NULL, *output = "-";
    int gzip = 0;
    unsigned out_flags = 0;
    cli_args a;
    cli_args_init(&a, "phantom", argc, argv);
    const char *opt, *operand;
    while (cli_args_next(&a, &opt, &operand)) {
        if (operand) {
            if (!name) name = operand;
            else if (!size_text) size_text = operand;
            else return cli_usage("phantom", "\"%s\": too many arguments", operand);
        } else if (strcmp(opt, "--help") == 0 || strcmp(opt, "-h") == 0) {
            if (cli_args_no_value(&a, opt)) return CLI_EXIT_USAGE;
            fputs(phantom_help, stdout);
            return 0;
        } else if (strcmp(opt, "-o") == 0 || strcmp(opt, "--output") == 0) {
            if (cli_args_value(&a, opt, &output)) return CLI_EXIT_USAGE;
        } else if (strcmp(opt, "--gzip") == 0) {
            if (cli_args_no_value(&a, opt)) return CLI_EXIT_USAGE;
            gzip = 1;
        } else if (strcmp(opt, "--force") == 0) {
            if (cli_args_no_value(&a, opt)) return CLI_EXIT_USAGE;
            out_flags |= CLI_OUT_FORCE;
        } else {
            return cli_usage("phantom", "unknown option %s", opt);
        }
    }
    if (!name || !size_text) return cli_usage("phantom", "NAME and SIZE expected");
    unsigned long long n;
    if (cli_uint("phantom", "SIZE", size_text, 2, SEGCAST_MAX_PHANTOM_SIZE, &n))
        return CLI_EXIT_USAGE;
    if (strcmp(output, "-") == 0 && isatty(1)) {
        cli_error("phantom", "stdout is a terminal: give -o OUT.nrrd or a pipe");
        return CLI_EXIT_FAILURE;
    }

    size_t bytes = (size_t)(n * n * n);
    uint8_t *data = malloc(bytes);
    segcast_context *ctx = NULL;
    int rc = CLI_EXIT_FAILURE;
    if (!data) {
        cli_error("phantom", "out of memory for %zu bytes", bytes);
        return rc;
    }
    if (segcast_context_create(&ctx) != SEGCAST_OK) {
        cli_error("phantom", "cannot create a segcast context");
        free(data);
        return rc;
    }
    if (segcast_phantom(ctx, name, (size_t)n, data, bytes) != SEGCAST_OK) {
        cli_error("phantom", "%s", segcast_last_error(ctx));
        goto done;
    }
    cli_out out;
    char err[1024];
    cli_interrupt_install();
    if (cli_out_open(&out, output, out_flags, err, sizeof err)) {
        cli_error_msg(err);
        goto done;
    }
    fprintf(out.f,
            "NRRD0004\n"
            "# segcast phantom %s %llu\n"
            "content: %s\n"
            "type: uint8\n"
            "dimension: 3\n"
            "sizes: %llu %llu %llu\n"
            "spacings: 1 1 1\n"
            "kinds: domain domain domain\n"
            "encoding: %s\n"
            "\n",
            name, n, name, n, n, n, gzip ? "gzip" : "raw");
    int bad = gzip ? write_gzip(out.f, data, bytes, err, sizeof err)
                   : (fwrite(data, 1, bytes, out.f) != bytes
                          ? cli_set_err(err, sizeof err, "write failed: %s",
                                        strerror(errno)) : 0);
    if (bad) {
        cli_error(cli_out_name(&out), "%s", err);
        cli_out_discard(&out);
        goto done;
    }
    if (cli_out_close(&out, err, sizeof err) || cli_out_publish(&out, err, sizeof err)) {
        cli_error_msg(err);
        cli_out_discard(&out);
        goto done;
    }
    cli_out_discard(&out);
    rc = 0;
done:
    segcast_context_destroy(ctx);
    free(data);
    return rc;
}
