/*
 * image.c -- the image writers: PNG (libpng) in 8-bit RGBA, 16-bit RGBA and
 * 8-bit RGB, and the float32 NRRD of the premultiplied RGBA itself.
 *
 * The renderer's pixels are premultiplied; PNG alpha is straight, so RGBA
 * PNGs are un-premultiplied (rgb / a, 0 where a = 0).  The RGB PNG keeps
 * the premultiplied colour, which is the image over the background (and
 * over black where the background is transparent).
 */
#include "cli.h"

#include <errno.h>
#include <png.h>
#include <setjmp.h>
#include <stdlib.h>
#include <string.h>

int cli_image_format_parse(const char *name, cli_image_format *out)
{
    static const struct {
        const char *name;
        cli_image_format format;
    } names[] = {{"png", CLI_IMAGE_PNG}, {"png16", CLI_IMAGE_PNG16},
                 {"rgb", CLI_IMAGE_RGB}, {"nrrd", CLI_IMAGE_NRRD}};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        if (strcmp(name, names[i].name) == 0) {
            *out = names[i].format;
            return 0;
        }
    return -1;
}

int cli_image_format_of_path(const char *path, cli_image_format *out)
{
    const char *base = strrchr(path, '/');
    base = base ? base + 1 : path;
    const char *dot = strrchr(base, '.');
    if (!dot || dot == base || strcmp(path, "-") == 0) {
        *out = CLI_IMAGE_PNG;
        return 0;
    }
    if (strcmp(dot, ".png") == 0 || strcmp(dot, ".PNG") == 0) {
        *out = CLI_IMAGE_PNG;
        return 0;
    }
    if (strcmp(dot, ".nrrd") == 0) {
        *out = CLI_IMAGE_NRRD;
        return 0;
    }
    return -1;
}

/* [0, 1] to 0..scale, rounded; NaN to 0. */
static unsigned quantize(float v, unsigned scale)
{
    if (!(v > 0.0f)) return 0;
    if (v >= 1.0f) return scale;
    return (unsigned)(v * (float)scale + 0.5f);
}

typedef struct png_failure {
    jmp_buf jump;
    char message[200];
} png_failure;

static void on_png_error(png_structp png, png_const_charp msg)
{
    png_failure *f = png_get_error_ptr(png);
    snprintf(f->message, sizeof f->message, "%s", msg);
    longjmp(f->jump, 1);
}

static void on_png_warning(png_structp png, png_const_charp msg)
{
    (void)png;
    (void)msg; /* nothing to tell the user */
}

/* libpng's own writer says only "Write Error": this one keeps errno's
 * text (a full disk says so). */
typedef struct png_sink {
    FILE *file;
    png_failure *failure;
} png_sink;

static void write_png_data(png_structp png, png_bytep data, png_size_t n)
{
    png_sink *sink = png_get_io_ptr(png);
    if (fwrite(data, 1, n, sink->file) != n) {
        snprintf(sink->failure->message, sizeof sink->failure->message,
                 "write failed: %s", strerror(errno));
        longjmp(sink->failure->jump, 1);
    }
}

static void flush_png_data(png_structp png)
{
    png_sink *sink = png_get_io_ptr(png);
    if (fflush(sink->file) != 0) {
        snprintf(sink->failure->message, sizeof sink->failure->message,
                 "write failed: %s", strerror(errno));
        longjmp(sink->failure->jump, 1);
    }
}

static int write_png(FILE *file, cli_image_format format, const float *rgba,
                     uint32_t w, uint32_t h, char *err, size_t errsize)
{
    int channels = format == CLI_IMAGE_RGB ? 3 : 4;
    int depth = format == CLI_IMAGE_PNG16 ? 16 : 8;
    size_t row_bytes = (size_t)w * (size_t)channels * (size_t)(depth / 8);
    unsigned char *row = malloc(row_bytes);
    if (!row) return cli_set_err(err, errsize, "out of memory for a PNG row");
    png_failure failure;
    failure.message[0] = '\0';
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &failure,
                                              on_png_error, on_png_warning);
    png_infop info = png ? png_create_info_struct(png) : NULL;
    if (!png || !info) {
        png_destroy_write_struct(&png, NULL);
        free(row);
        return cli_set_err(err, errsize, "libpng: out of memory");
    }
    /* Nothing the code below changes lives across the jump but `row`,
     * which is set before it. */
    png_sink sink = {file, &failure};
    if (setjmp(failure.jump)) {
        png_destroy_write_struct(&png, &info);
        free(row);
        if (strncmp(failure.message, "write failed", 12) == 0)
            return cli_set_err(err, errsize, "%s", failure.message);
        return cli_set_err(err, errsize, "PNG: %s", failure.message);
    }
    png_set_write_fn(png, &sink, write_png_data, flush_png_data);
    png_set_IHDR(png, info, w, h, depth,
                 channels == 3 ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_RGBA,
                 PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
                 PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    for (uint32_t y = 0; y < h; y++) {
        const float *px = rgba + 4 * (size_t)y * w;
        for (uint32_t x = 0; x < w; x++, px += 4) {
            float v[4];
            if (channels == 3) {
                v[0] = px[0], v[1] = px[1], v[2] = px[2];
            } else {
                float a = px[3];
                float inv = a > 0.0f ? 1.0f / a : 0.0f;
                v[0] = px[0] * inv, v[1] = px[1] * inv, v[2] = px[2] * inv;
                v[3] = a;
            }
            for (int c = 0; c < channels; c++) {
                size_t at = ((size_t)x * (size_t)channels + (size_t)c) * (size_t)(depth / 8);
                if (depth == 16) {
                    unsigned q = quantize(v[c], 65535);
                    row[at] = (unsigned char)(q >> 8); /* PNG is big-endian */
                    row[at + 1] = (unsigned char)(q & 0xff);
                } else {
                    row[at] = (unsigned char)quantize(v[c], 255);
                }
            }
        }
        png_write_row(png, row);
    }
    png_write_end(png, info);
    png_destroy_write_struct(&png, &info);
    free(row);
    return 0;
}

static int write_nrrd(FILE *file, const float *rgba, uint32_t w, uint32_t h,
                      char *err, size_t errsize)
{
    fprintf(file,
            "NRRD0004\n"
            "# segcast render: premultiplied RGBA, row 0 at the top\n"
            "type: float\n"
            "dimension: 3\n"
            "sizes: 4 %u %u\n"
            "kinds: RGBA-color domain domain\n"
            "endian: %s\n"
            "encoding: raw\n"
            "\n",
            (unsigned)w, (unsigned)h, cli_host_big_endian() ? "big" : "little");
    size_t n = 4 * (size_t)w * (size_t)h;
    if (fwrite(rgba, sizeof *rgba, n, file) != n)
        return cli_set_err(err, errsize, "write failed: %s", strerror(errno));
    return 0;
}

int cli_write_image_stream(FILE *f, cli_image_format format, const float *rgba,
                           uint32_t w, uint32_t h, char *err, size_t errsize)
{
    if (format == CLI_IMAGE_NRRD) return write_nrrd(f, rgba, w, h, err, errsize);
    return write_png(f, format, rgba, w, h, err, errsize);
}

int cli_write_image(const char *path, cli_image_format format,
                    const float *rgba, uint32_t w, uint32_t h, char *err,
                    size_t errsize)
{
    cli_out o;
    if (cli_out_open(&o, path, 0, err, errsize)) return -1;
    char werr[256];
    if (cli_write_image_stream(o.f, format, rgba, w, h, werr, sizeof werr)) {
        cli_set_err(err, errsize, "%s: %s", cli_out_name(&o), werr);
        cli_out_discard(&o);
        return -1;
    }
    if (cli_out_close(&o, err, errsize) || cli_out_publish(&o, err, errsize)) {
        cli_out_discard(&o);
        return -1;
    }
    cli_out_discard(&o);
    return 0;
}

int cli_write_png(const char *path, const float *rgba, uint32_t w, uint32_t h,
                  char *err, size_t errsize)
{
    if (!path || !rgba || w == 0 || h == 0)
        return cli_set_err(err, errsize, "cli_write_png: no image");
    return cli_write_image(path, CLI_IMAGE_PNG, rgba, w, h, err, errsize);
}
