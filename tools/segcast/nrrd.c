/*
 * nrrd.c -- the NRRD reader (teem.sourceforge.net/nrrd/format.html) for
 * scalar volumes.
 *
 * Supported: NRRD0001..NRRD0005 magic; attached data, a detached header
 * naming one data file, a list (`data file: LIST [SUBDIM]`, the names on
 * the lines that follow) or a numbered series (`data file: FMT MIN MAX
 * STEP [SUBDIM]`, FMT with one %d such as %03d), fetched through
 * opts->fetch, each file with its own line and byte skip; encodings raw,
 * gzip (gz), bzip2 (bz2), ascii (txt, text) and hex; `endian`; every
 * scalar type, read into the library's types as cli_stype_memory says.
 *
 * Axes: dimension 3 or more, of which three are the volume; an axis is
 * non-spatial when its `kinds` entry is not domain, space or ??? (or its
 * space direction is none).  Non-spatial axes must have one sample and are
 * dropped, and so are size-1 axes beyond the third (a 4-D file with one
 * size-1 axis is a volume); anything else is refused with the axis named.
 *
 * The grid: `space directions` give each axis' step (any orientation;
 * sheared axes are replaced by the nearest rotation), else `spacings` (a
 * negative spacing runs the axis the other way, as `unu make` writes it),
 * else unit spacing; `space origin` is voxel 0's position (0 without).
 * The world is turned into the CLI's RAS: for the spaces left-posterior-
 * superior (LPS) the x and y of directions and origin are negated, for
 * left-anterior-superior (LAS) x; right-anterior-superior, scanner-xyz,
 * 3D-right-handed, 3D-left-handed and spaceless files are taken as given.
 *
 * Rejected with a message: fewer than 3 dimensions, the "block" type, a
 * field given twice, sizes that do not add up.  Unknown fields, comments
 * and key:=value pairs are ignored, as the format asks.
 */
#include "reader.h"

#include <ctype.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

/* One header line, without its end of line. */
typedef struct line {
    const char *s;
    size_t n;
} line;

/* Reads the next line at *pos; 0 at the end of the buffer. */
static int next_line(cli_bytes in, size_t *pos, line *l, int *had_newline)
{
    if (*pos >= in.size) return 0;
    const char *s = (const char *)in.data + *pos;
    size_t left = in.size - *pos;
    const char *nl = memchr(s, '\n', left);
    size_t n = nl ? (size_t)(nl - s) : left;
    *pos += n + (nl ? 1 : 0);
    *had_newline = nl != NULL;
    if (n > 0 && s[n - 1] == '\r') n--;
    l->s = s;
    l->n = n;
    return 1;
}

static const struct {
    const char *name;
    cli_stype type;
} nrrd_types[] = {
    {"signed char", CLI_S_INT8}, {"int8", CLI_S_INT8}, {"int8_t", CLI_S_INT8},
    {"uchar", CLI_S_UINT8}, {"unsigned char", CLI_S_UINT8},
    {"uint8", CLI_S_UINT8}, {"uint8_t", CLI_S_UINT8},
    {"short", CLI_S_INT16}, {"short int", CLI_S_INT16},
    {"signed short", CLI_S_INT16}, {"signed short int", CLI_S_INT16},
    {"int16", CLI_S_INT16}, {"int16_t", CLI_S_INT16},
    {"ushort", CLI_S_UINT16}, {"unsigned short", CLI_S_UINT16},
    {"unsigned short int", CLI_S_UINT16}, {"uint16", CLI_S_UINT16},
    {"uint16_t", CLI_S_UINT16},
    {"int", CLI_S_INT32}, {"signed int", CLI_S_INT32}, {"int32", CLI_S_INT32},
    {"int32_t", CLI_S_INT32},
    {"uint", CLI_S_UINT32}, {"unsigned int", CLI_S_UINT32},
    {"uint32", CLI_S_UINT32}, {"uint32_t", CLI_S_UINT32},
    {"longlong", CLI_S_INT64}, {"long long", CLI_S_INT64},
    {"long long int", CLI_S_INT64}, {"signed long long", CLI_S_INT64},
    {"signed long long int", CLI_S_INT64}, {"int64", CLI_S_INT64},
    {"int64_t", CLI_S_INT64},
    {"ulonglong", CLI_S_UINT64}, {"unsigned long long", CLI_S_UINT64},
    {"unsigned long long int", CLI_S_UINT64}, {"uint64", CLI_S_UINT64},
    {"uint64_t", CLI_S_UINT64},
    {"float", CLI_S_FLOAT32}, {"double", CLI_S_FLOAT64},
};

/* The field's value with surrounding blanks removed, as a C string. */
static void copy_value(const char *s, size_t n, char *out, size_t size)
{
    while (n > 0 && isspace((unsigned char)*s)) s++, n--;
    while (n > 0 && isspace((unsigned char)s[n - 1])) n--;
    if (n >= size) n = size - 1;
    memcpy(out, s, n);
    out[n] = '\0';
}

/* Parses exactly `count` blank-separated integers. */
static int parse_sizes(const char *v, size_t count, size_t *out)
{
    const char *p = v;
    for (size_t i = 0; i < count; i++) {
        while (isspace((unsigned char)*p)) p++;
        if (!isdigit((unsigned char)*p)) return -1;
        errno = 0;
        char *end;
        unsigned long long x = strtoull(p, &end, 10);
        if (errno || x > SEGCAST_MAX_DIM) return -2;
        out[i] = (size_t)x;
        p = end;
        if (*p && !isspace((unsigned char)*p)) return -1;
    }
    while (isspace((unsigned char)*p)) p++;
    return *p ? -1 : 0;
}

/* Parses exactly `count` numbers ("nan" allowed). */
static int parse_doubles(const char *v, size_t count, double *out)
{
    const char *p = v;
    for (size_t i = 0; i < count; i++) {
        while (isspace((unsigned char)*p)) p++;
        if (!*p) return -1;
        char *end;
        out[i] = strtod(p, &end);
        if (end == p || (*end && !isspace((unsigned char)*end))) return -1;
        p = end;
    }
    while (isspace((unsigned char)*p)) p++;
    return *p ? -1 : 0;
}

#define NRRD_MAX_DIM 16
#define NRRD_MAX_FILES 65536

/* The axis vectors of "space directions": D entries, each "(a,b,...)" of
 * space_dim numbers or "none". */
static int parse_directions(const char *v, int dim, int space_dim,
                            double vec[][4], int none[])
{
    const char *p = v;
    for (int a = 0; a < dim; a++) {
        while (isspace((unsigned char)*p)) p++;
        if (strncmp(p, "none", 4) == 0) {
            none[a] = 1;
            p += 4;
            continue;
        }
        none[a] = 0;
        if (*p != '(') return -1;
        p++;
        for (int c = 0; c < space_dim; c++) {
            while (isspace((unsigned char)*p)) p++;
            char *end;
            double x = strtod(p, &end);
            if (end == p) return -1;
            p = end;
            while (isspace((unsigned char)*p)) p++;
            if (c + 1 < space_dim) {
                if (*p != ',') return -1;
                p++;
            }
            if (c < 4) vec[a][c] = x;
        }
        if (*p != ')') return -1;
        p++;
    }
    while (isspace((unsigned char)*p)) p++;
    return *p ? -1 : 0;
}

/* The spaces of the format; flip: the rows negated into RAS. */
static const struct {
    const char *name, *abbrev;
    int flip_x, flip_y;
} nrrd_spaces[] = {
    {"right-anterior-superior", "RAS", 0, 0},
    {"left-anterior-superior", "LAS", 1, 0},
    {"left-posterior-superior", "LPS", 1, 1},
    {"scanner-xyz", NULL, 0, 0},
    {"3D-right-handed", NULL, 0, 0},
    {"3D-left-handed", NULL, 0, 0},
};

/* 3 or 4 (the "-time" spaces), and the entry, or 0. */
static int space_lookup(const char *space, int *index)
{
    for (size_t i = 0; i < sizeof nrrd_spaces / sizeof nrrd_spaces[0]; i++) {
        const char *names[2] = {nrrd_spaces[i].name, nrrd_spaces[i].abbrev};
        for (int k = 0; k < 2; k++) {
            if (!names[k]) continue;
            size_t n = strlen(names[k]);
            if (strncmp(space, names[k], n) != 0) continue;
            *index = (int)i;
            if (space[n] == '\0') return 3;
            if (strcmp(space + n, k ? "T" : "-time") == 0) return 4;
        }
    }
    return 0;
}

static int spatial_kind(const char *k)
{
    return !k[0] || strcmp(k, "domain") == 0 || strcmp(k, "space") == 0 ||
           strcmp(k, "???") == 0 || strcmp(k, "none") == 0;
}

/* The header fields we use. */
typedef struct header {
    int dimension;
    cli_stype type;
    size_t sizes[NRRD_MAX_DIM];
    const char *encoding;       /* a static name: out->encoding keeps it */
    int big_endian, have_endian;
    double spacings[NRRD_MAX_DIM];
    int have_spacings;
    char kinds[NRRD_MAX_DIM][32];
    int space_dim, space;       /* space: index into nrrd_spaces, -1 none */
    char space_name[48];
    char direction_text[1024], origin_text[256];
    int have_directions, have_origin;
    long long line_skip, byte_skip;
    /* data files: one name, a list, or FMT MIN MAX STEP */
    char data_file[256];
    int list, pattern, subdim;
    long long first, last, step;
    line *names;                /* the list's names */
    size_t n_names;
    size_t files;
    int have_type, have_dimension, have_encoding, have_sizes;
} header;

/* Splits a line's value into blank-separated words (at most max). */
static int words(char *v, char **w, int max)
{
    int n = 0;
    char *p = v;
    for (;;) {
        while (isspace((unsigned char)*p)) *p++ = '\0';
        if (!*p) return n;
        if (n == max) return max + 1;
        w[n++] = p;
        while (*p && !isspace((unsigned char)*p)) p++;
    }
}

static int parse_ll(const char *s, long long *out)
{
    char *end;
    errno = 0;
    *out = strtoll(s, &end, 10);
    return end == s || *end || errno ? -1 : 0;
}

/* `data file:` in its three forms. */
static int parse_data_file(header *h, const char *value, char *err, size_t errsize)
{
    char buf[1024], *w[6];
    strcpy(buf, value);
    int n = words(buf, w, 5);
    if (n >= 1 && n <= 2 && strcmp(w[0], "LIST") == 0) {
        h->list = 1;
        h->subdim = 0;
        if (n == 2) {
            long long s;
            if (parse_ll(w[1], &s) || s < 1 || s > NRRD_MAX_DIM)
                return cli_set_err(err, errsize, "data file: LIST \"%s\": SUBDIM must "
                                   "be a dimension", w[1]);
            h->subdim = (int)s;
        }
        return 0;
    }
    if (strchr(value, '%')) {
        long long v[4] = {0, 0, 0, 0};
        if (n < 4 || n > 5 || parse_ll(w[1], &v[0]) || parse_ll(w[2], &v[1]) ||
            parse_ll(w[3], &v[2]) || (n == 5 && parse_ll(w[4], &v[3])))
            return cli_set_err(err, errsize,
                               "data file: \"%s\": FORMAT MIN MAX STEP [SUBDIM] expected",
                               value);
        /* FORMAT: one %d, optionally %0Nd or %Nd, and no other %. */
        const char *pc = strchr(w[0], '%');
        const char *q = pc + 1;
        if (*q == '0') q++;
        int digits = 0;
        while (isdigit((unsigned char)*q) && digits < 3) q++, digits++;
        if (*q != 'd' || strchr(q, '%'))
            return cli_set_err(err, errsize,
                               "data file: \"%s\": the format needs exactly one %%d "
                               "(such as %%03d)", w[0]);
        for (int i = 0; i < 3; i++)
            if (v[i] > 1000000000000LL || v[i] < -1000000000000LL)
                return cli_set_err(err, errsize, "data file: \"%s\": numbers too large",
                                   value);
        long long count = v[2] == 0 ? -1 : (v[1] - v[0]) / v[2] + 1;
        if (v[2] == 0 || count < 1 || (v[1] - v[0]) % v[2] != 0 || count > NRRD_MAX_FILES)
            return cli_set_err(err, errsize,
                               "data file: \"%s\": MIN MAX STEP give no whole number of "
                               "files (1..%d)", value, NRRD_MAX_FILES);
        if (strlen(w[0]) + 24 >= sizeof h->data_file)
            return cli_set_err(err, errsize, "data file: name too long");
        if (n == 5 && (v[3] < 1 || v[3] > NRRD_MAX_DIM))
            return cli_set_err(err, errsize, "data file: SUBDIM %lld: must be a dimension",
                               v[3]);
        strcpy(h->data_file, w[0]);
        h->pattern = 1;
        h->first = v[0], h->last = v[1], h->step = v[2];
        h->subdim = (int)v[3];
        h->files = (size_t)count;
        return 0;
    }
    if (strlen(value) >= sizeof h->data_file || !value[0])
        return cli_set_err(err, errsize, "data file: name empty or too long");
    strcpy(h->data_file, value);
    h->files = 1;
    return 0;
}

/* The name of data file i (0-based). */
static void data_file_name(const header *h, size_t i, char *out, size_t size)
{
    if (h->list) {
        size_t n = h->names[i].n < size - 1 ? h->names[i].n : size - 1;
        memcpy(out, h->names[i].s, n);
        out[n] = '\0';
    } else if (h->pattern) {
        const char *pc = strchr(h->data_file, '%');
        const char *d = strchr(pc, 'd');
        int zero = pc[1] == '0';
        int width = atoi(pc + 1 + zero);
        long long v = h->first + (long long)i * h->step;
        if (zero)
            snprintf(out, size, "%.*s%0*lld%s", (int)(pc - h->data_file), h->data_file,
                     width, v, d + 1);
        else
            snprintf(out, size, "%.*s%*lld%s", (int)(pc - h->data_file), h->data_file,
                     width, v, d + 1);
    } else {
        snprintf(out, size, "%s", h->data_file);
    }
}

/* --- one data stream into bytes --------------------------------------------- */

static int hex_digit(int c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* Writes one ascii number as the stored type at dst (native order). */
static int store_ascii(const char *tok, char **end, cli_stype t, uint8_t *dst)
{
    errno = 0;
    if (t == CLI_S_FLOAT32 || t == CLI_S_FLOAT64) {
        double v = strtod(tok, end);
        if (*end == tok) return -1;
        if (t == CLI_S_FLOAT32) {
            float f = (float)v;
            memcpy(dst, &f, 4);
        } else {
            memcpy(dst, &v, 8);
        }
        return 0;
    }
    int is_signed = t == CLI_S_INT8 || t == CLI_S_INT16 || t == CLI_S_INT32 ||
                    t == CLI_S_INT64;
    size_t n = cli_stype_size(t);
    if (is_signed) {
        long long v = strtoll(tok, end, 10);
        long long lim = n == 8 ? LLONG_MAX : (1LL << (8 * n - 1)) - 1;
        if (*end == tok || errno || v > lim || v < -lim - 1) return -1;
        int8_t a = (int8_t)v;
        int16_t b = (int16_t)v;
        int32_t c = (int32_t)v;
        int64_t d = v;
        memcpy(dst, n == 1 ? (void *)&a : n == 2 ? (void *)&b : n == 4 ? (void *)&c
                                                                         : (void *)&d, n);
    } else {
        if (*tok == '-') return -1;
        unsigned long long v = strtoull(tok, end, 10);
        unsigned long long lim = n == 8 ? ULLONG_MAX : (1ULL << (8 * n)) - 1;
        if (*end == tok || errno || v > lim) return -1;
        uint8_t a = (uint8_t)v;
        uint16_t b = (uint16_t)v;
        uint32_t c = (uint32_t)v;
        uint64_t d = v;
        memcpy(dst, n == 1 ? (void *)&a : n == 2 ? (void *)&b : n == 4 ? (void *)&c
                                                                         : (void *)&d, n);
    }
    return 0;
}

static int decode_ascii(cli_bytes s, cli_stype t, uint8_t *dst, size_t count,
                        char *err, size_t errsize)
{
    size_t vs = cli_stype_size(t), pos = 0;
    for (size_t i = 0; i < count; i++) {
        while (pos < s.size && (isspace(s.data[pos]) || s.data[pos] == ','))
            pos++;
        if (pos >= s.size)
            return cli_set_err(err, errsize, "ascii data: %zu numbers, %zu declared", i,
                               count);
        char tok[80];
        size_t n = 0;
        while (pos + n < s.size && n < sizeof tok - 1 && !isspace(s.data[pos + n]) &&
               s.data[pos + n] != ',')
            n++;
        memcpy(tok, s.data + pos, n);
        tok[n] = '\0';
        char *end;
        int whole = pos + n == s.size || isspace(s.data[pos + n]) || s.data[pos + n] == ',';
        if (!whole || memchr(tok, '\0', n) || store_ascii(tok, &end, t, dst + i * vs) ||
            *end) {
            /* Binary bytes would not make one clear line. */
            for (size_t c = 0; c < n; c++)
                if (!isprint((unsigned char)tok[c])) tok[c] = '?';
            return cli_set_err(err, errsize, "ascii data, number %zu: \"%.20s\" is not a "
                               "%s", i + 1, tok, cli_stype_name(t));
        }
        pos += n;
    }
    return 0;
}

static int decode_hex(cli_bytes s, uint8_t *dst, uint64_t bytes, char *err,
                      size_t errsize)
{
    size_t pos = 0;
    for (uint64_t i = 0; i < bytes; i++) {
        int nib[2];
        for (int k = 0; k < 2; k++) {
            while (pos < s.size && isspace(s.data[pos])) pos++;
            if (pos >= s.size)
                return cli_set_err(err, errsize, "hex data: %llu bytes, %llu declared",
                                   (unsigned long long)i, (unsigned long long)bytes);
            nib[k] = hex_digit(s.data[pos++]);
            if (nib[k] < 0)
                return cli_set_err(err, errsize, "hex data: '%c' is not a hex digit",
                                   isprint(s.data[pos - 1]) ? s.data[pos - 1] : '?');
        }
        dst[i] = (uint8_t)(nib[0] << 4 | nib[1]);
    }
    return 0;
}

/* Line skip, byte skip and the encoding of one data stream into exactly
 * `bytes` stored bytes at dst. */
static int decode_stream(cli_bytes data, const header *h, uint8_t *dst,
                         uint64_t bytes, size_t count, char *err, size_t errsize)
{
    size_t pos = 0;
    for (long long i = 0; i < h->line_skip; i++) {
        const uint8_t *nl = pos < data.size
            ? memchr(data.data + pos, '\n', data.size - pos) : NULL;
        if (!nl)
            return cli_set_err(err, errsize, "line skip: %lld: the data has fewer lines",
                               h->line_skip);
        pos = (size_t)(nl - data.data) + 1;
    }
    cli_bytes s = {data.data + pos, data.size - pos};
    char zerr[256];
    if (strcmp(h->encoding, "gzip") == 0 || strcmp(h->encoding, "bzip2") == 0) {
        int bz = h->encoding[0] == 'b';
        if ((bz ? cli_bunzip2_into : cli_gunzip_into)(s, (uint64_t)h->byte_skip, dst,
                                                      bytes, zerr, sizeof zerr))
            return cli_set_err(err, errsize, "data: %s", zerr);
        return 0;
    }
    uint64_t skip = h->byte_skip >= 0 ? (uint64_t)h->byte_skip : 0;
    if (h->byte_skip < 0) {
        if (s.size < bytes)
            return cli_set_err(err, errsize, "data: %zu bytes, %llu declared", s.size,
                               (unsigned long long)bytes);
        skip = s.size - bytes;
    }
    if (skip > s.size)
        return cli_set_err(err, errsize, "byte skip: %llu: the data has fewer bytes",
                           (unsigned long long)skip);
    s.data += skip;
    s.size -= skip;
    if (strcmp(h->encoding, "ascii") == 0)
        return decode_ascii(s, h->type, dst, count, err, errsize);
    if (strcmp(h->encoding, "hex") == 0) return decode_hex(s, dst, bytes, err, errsize);
    if (s.size < bytes)
        return cli_set_err(err, errsize,
                           "data: %llu bytes after %llu skipped, %llu declared "
                           "(%zux%zux%zu %s)", (unsigned long long)s.size,
                           (unsigned long long)skip, (unsigned long long)bytes,
                           h->sizes[0], h->sizes[1], h->sizes[2],
                           cli_stype_name(h->type));
    memcpy(dst, s.data, (size_t)bytes);
    return 0;
}

/* --- the axes and the grid ----------------------------------------------------- */

/* Which three axes are the volume (see the top of the file), into keep[]. */
static int volume_axes(const header *h, const int none[], int keep[3], char *err,
                       size_t errsize)
{
    int alive[NRRD_MAX_DIM], n = h->dimension;
    for (int a = 0; a < h->dimension; a++) {
        int spatial = spatial_kind(h->kinds[a]) && !(h->have_directions && none[a]);
        alive[a] = 1;
        if (spatial) continue;
        if (h->sizes[a] > 1) {
            if (!spatial_kind(h->kinds[a]))
                return cli_set_err(err, errsize,
                                   "kinds: axis %d is \"%s\" with %zu samples: segcast "
                                   "renders scalar volumes (axes of kind domain or "
                                   "space, or of one sample)", a, h->kinds[a], h->sizes[a]);
            return cli_set_err(err, errsize,
                               "space directions: axis %d is \"none\" (non-spatial) with "
                               "%zu samples: segcast renders scalar volumes", a,
                               h->sizes[a]);
        }
        if (n > 3) alive[a] = 0, n--;
    }
    for (int a = h->dimension - 1; a >= 0 && n > 3; a--)
        if (alive[a] && h->sizes[a] == 1) alive[a] = 0, n--;
    if (n > 3)
        return cli_set_err(err, errsize,
                           "sizes: %d axes of more than one sample: segcast renders one "
                           "3D volume", n);
    int k = 0;
    for (int a = 0; a < h->dimension; a++)
        if (alive[a]) {
            if (h->have_directions && none[a])
                return cli_set_err(err, errsize,
                                   "space directions: axis %d of the volume is \"none\"", a);
            keep[k++] = a;
        }
    return 0;
}

static int nrrd_grid(const header *h, const int keep[3], double vec[][4],
                     cli_volume_data *out, char *err, size_t errsize)
{
    double m[9];
    for (int c = 0; c < 3; c++) {
        int a = keep[c];
        for (int r = 0; r < 3; r++) {
            double s = h->have_spacings ? h->spacings[a] : 1.0;
            m[3 * r + c] = h->have_directions ? vec[a][r] : r == c ? s : 0.0;
        }
        if (!h->have_directions && h->have_spacings &&
            !(h->spacings[a] != 0 && isfinite(h->spacings[a])))
            return cli_set_err(err, errsize,
                               "spacings: %g along axis %d: must be non-zero and finite",
                               h->spacings[a], a);
    }
    int sheared = 0;
    if (cli_grid_from_axes(m, out->spacing, out->direction, &sheared))
        return cli_set_err(err, errsize,
                           "space directions: \"%s\": the volume's axes are zero, not "
                           "finite or dependent", h->direction_text);
    out->sheared = sheared;
    out->orientation_from = h->have_directions ? "space directions"
                            : h->have_spacings ? "spacings" : "none";
    memset(out->origin, 0, sizeof out->origin);
    if (h->have_origin) {
        const char *p = h->origin_text;
        while (isspace((unsigned char)*p)) p++;
        double o[4][4];
        int none[1];
        if (parse_directions(p, 1, h->space_dim, o, none) || none[0])
            return cli_set_err(err, errsize, "space origin: \"%s\": a vector of %d "
                               "numbers expected", h->origin_text, h->space_dim);
        for (int r = 0; r < 3; r++) {
            if (isinf(o[0][r]))
                return cli_set_err(err, errsize, "space origin: not finite");
            out->origin[r] = isnan(o[0][r]) ? 0.0 : o[0][r];
        }
    }
    if (h->space >= 0) {
        /* Into RAS: negate the world rows that point the other way. */
        int flip[3] = {nrrd_spaces[h->space].flip_x, nrrd_spaces[h->space].flip_y, 0};
        for (int r = 0; r < 3; r++)
            if (flip[r]) {
                out->origin[r] = -out->origin[r];
                for (int c = 0; c < 3; c++)
                    out->direction[3 * r + c] = -out->direction[3 * r + c];
            }
    }
    snprintf(out->space, sizeof out->space, "%s", h->space_name);
    out->units = "";
    return 0;
}

/* --- the header ---------------------------------------------------------------- */

#define FIELD_MAX 64

/* Per-axis lists must have one entry per axis. */
static int need_dimension(const header *h, const char *name, char *err, size_t errsize)
{
    if (!h->have_dimension)
        return cli_set_err(err, errsize, "%s: given before dimension", name);
    return 0;
}

static int parse_field(header *h, const char *name, char *value, char *err,
                       size_t errsize)
{
    if (strcmp(name, "dimension") == 0) {
        long long d;
        if (parse_ll(value, &d))
            return cli_set_err(err, errsize, "dimension: \"%s\" is not a number", value);
        if (d < 3 || d > NRRD_MAX_DIM)
            return cli_set_err(err, errsize,
                               "dimension: %lld: only volumes (dimension 3, or more "
                               "with axes of one sample) are supported", d);
        h->dimension = (int)d;
        h->have_dimension = 1;
    } else if (strcmp(name, "type") == 0) {
        h->have_type = 1;
        for (size_t i = 0; i < sizeof nrrd_types / sizeof nrrd_types[0]; i++)
            if (strcmp(value, nrrd_types[i].name) == 0) h->type = nrrd_types[i].type;
        if (h->type == CLI_S_NONE)
            return cli_set_err(err, errsize, "type: \"%s\" is not supported", value);
    } else if (strcmp(name, "sizes") == 0) {
        if (need_dimension(h, name, err, errsize)) return -1;
        int bad = parse_sizes(value, (size_t)h->dimension, h->sizes);
        if (bad == -2)
            return cli_set_err(err, errsize, "sizes: \"%s\": each must be in 1..%u",
                               value, SEGCAST_MAX_DIM);
        for (int a = 0; !bad && a < h->dimension; a++)
            if (h->sizes[a] < 1) bad = -1;
        if (bad)
            return cli_set_err(err, errsize, "sizes: \"%s\": %d positive integers expected",
                               value, h->dimension);
        h->have_sizes = 1;
    } else if (strcmp(name, "encoding") == 0) {
        static const char *names[][2] = {
            {"raw", "raw"}, {"gzip", "gzip"}, {"gz", "gzip"}, {"bzip2", "bzip2"},
            {"bz2", "bzip2"}, {"ascii", "ascii"}, {"txt", "ascii"}, {"text", "ascii"},
            {"hex", "hex"}};
        for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
            if (strcasecmp(value, names[i][0]) == 0) h->encoding = names[i][1];
        if (!h->encoding)
            return cli_set_err(err, errsize, "encoding: \"%s\" is not supported (raw, "
                               "gzip, bzip2, ascii, hex)", value);
        h->have_encoding = 1;
    } else if (strcmp(name, "endian") == 0) {
        if (strcmp(value, "little") == 0) h->big_endian = 0;
        else if (strcmp(value, "big") == 0) h->big_endian = 1;
        else return cli_set_err(err, errsize, "endian: \"%s\": little or big expected",
                                value);
        h->have_endian = 1;
    } else if (strcmp(name, "spacings") == 0) {
        if (need_dimension(h, name, err, errsize)) return -1;
        if (parse_doubles(value, (size_t)h->dimension, h->spacings))
            return cli_set_err(err, errsize, "spacings: \"%s\": %d numbers expected",
                               value, h->dimension);
        h->have_spacings = 1;
    } else if (strcmp(name, "kinds") == 0) {
        if (need_dimension(h, name, err, errsize)) return -1;
        char *w[NRRD_MAX_DIM + 1];
        if (words(value, w, NRRD_MAX_DIM) != h->dimension)
            return cli_set_err(err, errsize, "kinds: %d words expected", h->dimension);
        for (int a = 0; a < h->dimension; a++) {
            if (strlen(w[a]) >= sizeof h->kinds[a])
                return cli_set_err(err, errsize, "kinds: \"%.40s\" is not a kind", w[a]);
            memcpy(h->kinds[a], w[a], strlen(w[a]) + 1);
        }
    } else if (strcmp(name, "space") == 0) {
        h->space_dim = space_lookup(value, &h->space);
        if (!h->space_dim)
            return cli_set_err(err, errsize, "space: \"%s\" is not known", value);
        /* A known name: short. */
        memcpy(h->space_name, value, strlen(value) + 1);
    } else if (strcmp(name, "space dimension") == 0) {
        long long d;
        if (parse_ll(value, &d) || d < 1 || d > NRRD_MAX_DIM)
            return cli_set_err(err, errsize, "space dimension: \"%s\": 1..16", value);
        if (d != 3)
            return cli_set_err(err, errsize, "space dimension: %lld: segcast needs a 3D "
                               "space", d);
        h->space_dim = 3;
    } else if (strcmp(name, "space directions") == 0) {
        strcpy(h->direction_text, value);
        h->have_directions = 1;
    } else if (strcmp(name, "space origin") == 0) {
        if (strlen(value) >= sizeof h->origin_text)
            return cli_set_err(err, errsize, "space origin: too long");
        memcpy(h->origin_text, value, strlen(value) + 1);
        h->have_origin = 1;
    } else if (strcmp(name, "line skip") == 0 || strcmp(name, "byte skip") == 0) {
        long long x;
        int is_byte = name[0] == 'b';
        if (parse_ll(value, &x) || x < (is_byte ? -1 : 0))
            return cli_set_err(err, errsize, "%s: \"%s\": %s expected", name, value,
                               is_byte ? "-1 or a count" : "a count");
        if (is_byte) h->byte_skip = x;
        else h->line_skip = x;
    } else if (strcmp(name, "data file") == 0) {
        return parse_data_file(h, value, err, errsize);
    }
    /* Other fields (content, centers, units, min, max, ...) do not change
     * how the voxels are read or placed. */
    return 0;
}

static int read_header(cli_bytes in, header *h, size_t *data_pos, int *ended_by_blank,
                       char *err, size_t errsize)
{
    char seen[32][FIELD_MAX];
    size_t n_seen = 0, pos = 0, cap = 0;
    line l;
    int had_nl;
    if (!next_line(in, &pos, &l, &had_nl) || l.n != 8 ||
        memcmp(l.s, "NRRD000", 7) != 0 || l.s[7] < '1' || l.s[7] > '5')
        return cli_set_err(err, errsize,
                           "not a NRRD file (no NRRD0001..NRRD0005 magic line)");
    int line_no = 1;
    while (next_line(in, &pos, &l, &had_nl)) {
        line_no++;
        if (l.n == 0) {
            *ended_by_blank = 1;
            break;
        }
        if (h->list) {
            /* After "data file: LIST" every line is a file name. */
            if (h->n_names == cap) {
                cap = cap ? 2 * cap : 64;
                line *names = cap <= NRRD_MAX_FILES
                    ? realloc(h->names, cap * sizeof *names) : NULL;
                if (!names)
                    return cli_set_err(err, errsize, "data file: LIST: more than %d files",
                                       NRRD_MAX_FILES);
                h->names = names;
            }
            if (l.n >= sizeof h->data_file)
                return cli_set_err(err, errsize, "header line %d: file name too long",
                                   line_no);
            h->names[h->n_names++] = l;
            continue;
        }
        if (l.s[0] == '#') continue;
        const char *colon = NULL;
        for (size_t i = 0; i + 1 < l.n; i++)
            if (l.s[i] == ':' && (l.s[i + 1] == ' ' || l.s[i + 1] == '=')) {
                colon = l.s + i;
                break;
            }
        if (!colon)
            return cli_set_err(err, errsize, "header line %d: not \"field: value\"",
                               line_no);
        if (colon[1] == '=') continue; /* key:=value, free for all */
        size_t name_n = (size_t)(colon - l.s);
        if (name_n >= FIELD_MAX)
            return cli_set_err(err, errsize, "header line %d: field name too long", line_no);
        char name[FIELD_MAX], value[1024];
        memcpy(name, l.s, name_n);
        name[name_n] = '\0';
        size_t vn = l.n - name_n - 2;
        if (vn >= sizeof value)
            return cli_set_err(err, errsize, "header line %d: value of \"%s\" too long",
                               line_no, name);
        copy_value(colon + 2, vn, value, sizeof value);
        if (strcmp(name, "datafile") == 0) strcpy(name, "data file");
        if (strcmp(name, "centerings") == 0) strcpy(name, "centers");
        for (size_t i = 0; i < n_seen; i++)
            if (strcmp(seen[i], name) == 0)
                return cli_set_err(err, errsize, "field \"%s\" given twice", name);
        if (n_seen < sizeof seen / sizeof seen[0]) strcpy(seen[n_seen++], name);
        if (parse_field(h, name, value, err, errsize)) return -1;
    }
    *data_pos = pos;
    if (h->list) {
        if (h->n_names == 0)
            return cli_set_err(err, errsize, "data file: LIST names no files");
        h->files = h->n_names;
    }
    if (!h->have_dimension) return cli_set_err(err, errsize, "dimension: missing");
    if (!h->have_type) return cli_set_err(err, errsize, "type: missing");
    if (!h->have_sizes) return cli_set_err(err, errsize, "sizes: missing");
    if (!h->have_encoding) return cli_set_err(err, errsize, "encoding: missing");
    int text = strcmp(h->encoding, "ascii") == 0;
    if (cli_stype_size(h->type) > 1 && !h->have_endian && !text)
        return cli_set_err(err, errsize, "endian: missing (needed for type %s)",
                           cli_stype_name(h->type));
    /* ascii numbers are read into our own byte order. */
    if (!h->have_endian || text) h->big_endian = cli_host_big_endian();
    if (h->byte_skip < 0 && strcmp(h->encoding, "raw") != 0)
        return cli_set_err(err, errsize, "byte skip: -1 works with raw encoding only");
    if ((h->have_directions || h->have_origin) && h->space_dim == 0)
        return cli_set_err(err, errsize,
                           "space directions/origin: given without space or space "
                           "dimension");
    return 0;
}

int cli_read_nrrd(cli_bytes in, const cli_read_opts *opts,
                  cli_volume_data *out, char *err, size_t errsize)
{
    memset(out, 0, sizeof *out);
    header h;
    memset(&h, 0, sizeof h);
    h.space = -1;
    size_t pos = 0;
    int ended_by_blank = 0, rc = -1;
    uint8_t *buf = NULL;
    if (read_header(in, &h, &pos, &ended_by_blank, err, errsize)) goto done;

    double vec[NRRD_MAX_DIM][4];
    int none[NRRD_MAX_DIM] = {0}, keep[3];
    memset(vec, 0, sizeof vec);
    if (h.have_directions &&
        parse_directions(h.direction_text, h.dimension, h.space_dim, vec, none)) {
        cli_set_err(err, errsize, "space directions: \"%s\": %d vectors of %d numbers "
                    "(or none) expected", h.direction_text, h.dimension, h.space_dim);
        goto done;
    }
    if (volume_axes(&h, none, keep, err, errsize)) goto done;
    size_t dims[3] = {h.sizes[keep[0]], h.sizes[keep[1]], h.sizes[keep[2]]};
    if (nrrd_grid(&h, keep, vec, out, err, errsize)) goto done;

    out->format = "NRRD";
    out->encoding = h.encoding;
    memcpy(out->dims, dims, sizeof dims);
    out->stored = h.type;
    out->type = cli_stype_memory(h.type);
    out->big_endian = h.big_endian;
    out->data_files = h.files;
    if (h.files) data_file_name(&h, 0, out->data_file, sizeof out->data_file);

    uint64_t bytes;
    uint64_t max = opts && opts->max_bytes ? opts->max_bytes : CLI_DEFAULT_MAX_BYTES;
    if (cli_check_size(dims, h.type, out->type, max, &bytes, err, errsize)) goto done;
    size_t count = dims[0] * dims[1] * dims[2];

    if (!h.files) {
        if (!ended_by_blank) {
            cli_set_err(err, errsize, "no data: the header ends without a blank line and "
                        "names no data file");
            goto done;
        }
        cli_bytes data = {in.data + pos, in.size - pos};
        out->data_offset = pos;
        if (strcmp(h.encoding, "raw") == 0 && h.line_skip == 0) {
            /* Attached raw voxels: converted in place or used as they are. */
            uint64_t skip = h.byte_skip >= 0 ? (uint64_t)h.byte_skip
                            : data.size >= bytes ? data.size - bytes : 0;
            if (skip > data.size || data.size - skip < bytes) {
                cli_set_err(err, errsize,
                            "data: %llu bytes after %llu skipped, %llu declared "
                            "(%zux%zux%zu %s)",
                            (unsigned long long)(skip > data.size ? 0 : data.size - skip),
                            (unsigned long long)skip, (unsigned long long)bytes,
                            dims[0], dims[1], dims[2], cli_stype_name(h.type));
                goto done;
            }
            out->data_offset += skip;
            rc = cli_convert_voxels(data.data + skip, NULL, count, 0, 0, 0, out, err,
                                    errsize);
            goto done;
        }
        buf = malloc(bytes ? (size_t)bytes : 1);
        if (!buf) {
            cli_set_err(err, errsize, "out of memory for %llu bytes",
                        (unsigned long long)bytes);
            goto done;
        }
        if (decode_stream(data, &h, buf, bytes, count, err, errsize)) goto done;
    } else {
        if (!opts || !opts->fetch) {
            cli_set_err(err, errsize, "data file: \"%s\": detached data cannot be read "
                        "here", out->data_file);
            goto done;
        }
        /* Each file holds the same number of voxels: the slabs of SUBDIM
         * axes (default: all but the slowest for several files). */
        size_t per_file = count / h.files;
        if (h.subdim) {
            per_file = 1;
            for (int a = 0; a < h.subdim && a < h.dimension; a++) per_file *= h.sizes[a];
        }
        if (per_file == 0 || per_file * h.files != count) {
            cli_set_err(err, errsize, "data file: %zu files do not hold %zu voxels in "
                        "equal parts%s", h.files, count,
                        h.subdim ? " of SUBDIM axes" : "");
            goto done;
        }
        size_t vs = cli_stype_size(h.type);
        buf = malloc(bytes ? (size_t)bytes : 1);
        if (!buf) {
            cli_set_err(err, errsize, "out of memory for %llu bytes",
                        (unsigned long long)bytes);
            goto done;
        }
        for (size_t i = 0; i < h.files; i++) {
            char name[256], ferr[512];
            data_file_name(&h, i, name, sizeof name);
            cli_bytes data;
            void *handle = NULL;
            if (opts->fetch(opts->fetch_user, name, &data, &handle, ferr, sizeof ferr)) {
                cli_set_err(err, errsize, "data file: %s", ferr);
                goto done;
            }
            int bad = decode_stream(data, &h, buf + i * per_file * vs,
                                    (uint64_t)per_file * vs, per_file, ferr, sizeof ferr);
            if (opts->release) opts->release(opts->fetch_user, handle);
            if (bad) {
                cli_set_err(err, errsize, "data file %s: %s", name, ferr);
                goto done;
            }
        }
    }
    rc = cli_convert_voxels(buf, buf, count, 0, 0, 0, out, err, errsize);
    buf = NULL; /* taken over */
done:
    free(buf);
    free(h.names);
    return rc;
}
