/*
 * declared.c -- how many bytes of a volume stream to read, from its first
 * bytes: the header's declared size, so that `segcast info /dev/zero` stops
 * after a few hundred bytes and a pipe that stays open after the data is
 * not waited on.
 *
 * Each answer is an upper bound of what the readers (nrrd.c, nifti.c,
 * raw.c) can use, never a check: what these functions do not understand
 * they answer with `limit` (--max-bytes plus room for a header), and the
 * reader then says what is wrong.  A gzip stream's compressed size is not
 * declared, but its inflated size is, and the readers take exactly that
 * many inflated bytes: on a pipe the stream is inflated as it arrives and
 * ends at the member end where that size is reached.  A regular file
 * needs none of this (its size bounds the read): there deflate's worst
 * case, the declared size plus a 1/1024 and a MiB, bounds it.
 */
#include "cli.h"

#include <ctype.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

#define NIFTI_HEADER 348
/* Past this much text without its blank line a NRRD header is not one. */
#define NRRD_HEADER_MAX ((size_t)16 << 20)

/* Saturating arithmetic: an overflow is "as much as allowed". */
static uint64_t add_sat(uint64_t a, uint64_t b)
{
    return a > UINT64_MAX - 1 - b ? UINT64_MAX - 1 : a + b;
}

static uint64_t mul_sat(uint64_t a, uint64_t b)
{
    return b && a > (UINT64_MAX - 1) / b ? UINT64_MAX - 1 : a * b;
}

static uint64_t gzip_bound(uint64_t inflated)
{
    return add_sat(add_sat(inflated, inflated / 1024), (uint64_t)1 << 20);
}

/* A gzip stream followed while it arrives, to find where it ends. */
struct cli_gz_end {
    z_stream z;
    uint64_t start;     /* where the stream begins in the input */
    uint64_t fed;       /* input bytes given to zlib so far */
    uint64_t inflated;  /* output so far, over all members */
    uint64_t want;      /* the inflated size the header declares */
};

/* Where a gzip stream starting at `start` ends once `inflated` bytes came
 * out of it (the end of that member), CLI_NEED_MORE until then. */
static uint64_t gzip_end(cli_declared *d, cli_bytes in, int at_end, uint64_t start,
                         uint64_t inflated, int regular)
{
    if (regular || inflated >= d->limit) return add_sat(start, gzip_bound(inflated));
    struct cli_gz_end *g = d->gz;
    if (!g) {
        g = d->gz = calloc(1, sizeof *g);
        if (!g) return d->limit;
        if (inflateInit2(&g->z, 15 + 32) != Z_OK) {
            free(g);
            d->gz = NULL;
            return d->limit;
        }
        g->start = g->fed = start;
        g->want = inflated;
    }
    uint8_t scratch[1 << 14];
    while (g->fed < in.size || g->z.avail_in > 0) {
        if (g->z.avail_in == 0) {
            uint64_t left = in.size - g->fed;
            g->z.next_in = (Bytef *)(uintptr_t)(in.data + g->fed);
            g->z.avail_in = (uInt)(left < (1u << 30) ? left : (1u << 30));
            g->fed += g->z.avail_in;
        }
        g->z.next_out = scratch;
        g->z.avail_out = sizeof scratch;
        int rc = inflate(&g->z, Z_NO_FLUSH);
        g->inflated += sizeof scratch - g->z.avail_out;
        if (rc == Z_STREAM_END) {
            uint64_t end = g->fed - g->z.avail_in;
            /* Every declared byte out: the readers take no further member. */
            if (g->inflated >= g->want) return end;
            if (inflateReset(&g->z) != Z_OK) return in.size;
        } else if (rc != Z_OK && rc != Z_BUF_ERROR) {
            return in.size; /* corrupt: the reader says so */
        }
    }
    return at_end ? in.size : CLI_NEED_MORE;
}

void cli_declared_free(cli_declared *d)
{
    if (d->gz) inflateEnd(&d->gz->z);
    free(d->gz);
    d->gz = NULL;
}

static uint64_t raw_declared(cli_declared *d, cli_bytes in, int at_end, int regular)
{
    const cli_read_opts *o = d->opts;
    if (in.size < 2 && !at_end) return CLI_NEED_MORE; /* gzip magic? */
    uint64_t bytes = cli_stype_size(o->raw_type);
    for (int a = 0; a < 3; a++) bytes = mul_sat(bytes, o->raw_dims[a]);
    bytes = add_sat(bytes, o->raw_offset);
    return cli_is_gzip(in) ? gzip_end(d, in, at_end, 0, bytes, regular) : bytes;
}

static uint32_t get_u32(const uint8_t *p, int big)
{
    return big ? (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3]
               : (uint32_t)p[3] << 24 | (uint32_t)p[2] << 16 | (uint32_t)p[1] << 8 | p[0];
}

/* vox_offset + the voxels of dim[1..dim[0]] at bitpix, from the 348 bytes
 * of a NIfTI-1 header. */
static uint64_t nifti_declared(const uint8_t *hdr, uint64_t limit)
{
    int big = get_u32(hdr, 0) != NIFTI_HEADER;
    int dim0 = (int16_t)(big ? hdr[40] << 8 | hdr[41] : hdr[41] << 8 | hdr[40]);
    int bitpix = (int16_t)(big ? hdr[72] << 8 | hdr[73] : hdr[73] << 8 | hdr[72]);
    uint32_t off_bits = get_u32(hdr + 108, big);
    float vox_offset;
    memcpy(&vox_offset, &off_bits, sizeof vox_offset);
    if (dim0 < 1 || dim0 > 7 || bitpix < 8 || bitpix % 8 ||
        !(vox_offset >= NIFTI_HEADER && vox_offset < 1e15))
        return limit;
    uint64_t bytes = (uint64_t)bitpix / 8;
    for (int a = 1; a <= dim0; a++) {
        const uint8_t *p = hdr + 40 + 2 * a;
        int d = (int16_t)(big ? p[0] << 8 | p[1] : p[1] << 8 | p[0]);
        if (d < 1) return limit;
        bytes = mul_sat(bytes, (uint64_t)d);
    }
    return add_sat((uint64_t)vox_offset, bytes);
}

/* Bytes per voxel of a NRRD type name, from its keywords ("unsigned short
 * int", "uint16_t", "ushort": 2); 8, the most, when unknown. */
static uint64_t nrrd_type_bytes(const char *v)
{
    if (strstr(v, "int8") || strstr(v, "char")) return 1;
    if (strstr(v, "int16") || strstr(v, "short")) return 2;
    if (strstr(v, "int64") || strstr(v, "long") || strstr(v, "double")) return 8;
    if (strstr(v, "int") || strstr(v, "float")) return 4;
    return 8;
}

/* One "field: value" line: is it `name`?  Then *value is its text. */
static int field_is(const char *s, size_t n, const char *name, char *value,
                    size_t size)
{
    size_t k = strlen(name);
    if (n < k + 2 || memcmp(s, name, k) != 0 || s[k] != ':' || s[k + 1] != ' ') return 0;
    s += k + 2, n -= k + 2;
    while (n > 0 && isspace((unsigned char)*s)) s++, n--;
    while (n > 0 && isspace((unsigned char)s[n - 1])) n--;
    if (n >= size) n = size - 1;
    memcpy(value, s, n);
    value[n] = '\0';
    return 1;
}

static uint64_t nrrd_declared(cli_declared *d, cli_bytes in, int at_end, int regular)
{
    uint64_t limit = d->limit;
    uint64_t voxels = 0, type_bytes = 8, skip = 0;
    int have_sizes = 0, gzip = 0, understood = 1;
    size_t pos = 0;
    char v[1024];
    while (pos < in.size) {
        const char *s = (const char *)in.data + pos;
        const char *nl = memchr(s, '\n', in.size - pos);
        if (!nl) break;
        size_t n = (size_t)(nl - s);
        pos += n + 1;
        if (n > 0 && s[n - 1] == '\r') n--;
        if (n == 0) { /* the blank line: the data follow */
            if (!understood || !have_sizes) return limit;
            uint64_t data = add_sat(mul_sat(voxels, type_bytes), skip);
            return gzip ? gzip_end(d, in, at_end, pos, data, regular) : add_sat(pos, data);
        }
        if (field_is(s, n, "data file", v, sizeof v) ||
            field_is(s, n, "datafile", v, sizeof v))
            return pos; /* detached: the rest of the header is all */
        if (field_is(s, n, "sizes", v, sizeof v)) {
            voxels = 1;
            for (char *p = v, *end; *p; p = end) {
                unsigned long long x = strtoull(p, &end, 10);
                if (end == p) break;
                voxels = mul_sat(voxels, x);
            }
            have_sizes = 1;
        } else if (field_is(s, n, "type", v, sizeof v)) {
            type_bytes = nrrd_type_bytes(v);
        } else if (field_is(s, n, "encoding", v, sizeof v)) {
            gzip = strcmp(v, "gzip") == 0 || strcmp(v, "gz") == 0;
            understood &= gzip || strcmp(v, "raw") == 0;
        } else if (field_is(s, n, "byte skip", v, sizeof v) ||
                   field_is(s, n, "byteskip", v, sizeof v)) {
            char *end;
            long long x = strtoll(v, &end, 10);
            if (x >= 0) skip = add_sat(skip, (uint64_t)x);
            else understood = 0; /* -1: the data end the file */
        } else if (field_is(s, n, "line skip", v, sizeof v) ||
                   field_is(s, n, "lineskip", v, sizeof v)) {
            understood &= strtoll(v, NULL, 10) == 0; /* lines of unknown length */
        }
    }
    if (at_end || in.size >= NRRD_HEADER_MAX) return in.size;
    return CLI_NEED_MORE;
}

uint64_t cli_declared_size(cli_declared *d, cli_bytes in, int at_end, int regular)
{
    if (d->raw & 1) return raw_declared(d, in, at_end, regular);
    if (in.size < 4 && !at_end) return CLI_NEED_MORE;
    if (in.size >= 4 && memcmp(in.data, "NRRD", 4) == 0)
        return nrrd_declared(d, in, at_end, regular);
    if (cli_is_gzip(in)) {
        uint8_t hdr[NIFTI_HEADER];
        size_t got = 0;
        char err[128];
        int bad = cli_gunzip_prefix(in, hdr, sizeof hdr, &got, err, sizeof err);
        /* A short prefix reads as a truncated stream: wait for more. */
        if (bad && !at_end && in.size < ((size_t)1 << 20)) return CLI_NEED_MORE;
        if (bad || got < sizeof hdr) return in.size; /* the reader says why */
        const char *format = cli_sniff_format((cli_bytes){hdr, sizeof hdr});
        if (!format || strcmp(format, "NIfTI-1") != 0) return in.size;
        return gzip_end(d, in, at_end, 0, nifti_declared(hdr, d->limit), regular);
    }
    const char *format = cli_sniff_format(in);
    if (format && strcmp(format, "NIfTI-1") == 0) {
        if (in.size < NIFTI_HEADER) return at_end ? in.size : CLI_NEED_MORE;
        return nifti_declared(in.data, d->limit);
    }
    /* Neither NRRD nor NIfTI-1, nor raw with --dims: the reader refuses
     * it from these bytes. */
    return in.size;
}
