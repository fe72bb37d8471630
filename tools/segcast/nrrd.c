/*
 * nrrd.c -- the NRRD reader (teem.sourceforge.net/nrrd/format.html) for 3D
 * scalar volumes.
 *
 * Supported: NRRD0001..NRRD0005 magic; attached data or a detached header
 * (`data file:` naming one file, fetched through opts->fetch); encodings
 * raw and gzip (also `gz`); `endian` little/big; every scalar type, read
 * into the library's types as cli_stype_memory says; `sizes`; `spacings`,
 * or `space directions` (each axis' spacing is its vector's length);
 * `line skip` and `byte skip` (-1 = the data is the end of a raw file).
 * Rejected with a message: other dimensions, encodings (ascii, hex, bzip2),
 * "block" type, lists of data files, a field given twice.  Unknown fields,
 * comments and key:=value pairs are ignored, as the format asks.
 */
#include "reader.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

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

/* "(x,y,z) (x,y,z) (x,y,z)" into the vectors' lengths; "none" is an error
 * here since all three axes of a volume are spatial. */
static int parse_directions(const char *v, int space_dim, double lengths[3])
{
    const char *p = v;
    for (int a = 0; a < 3; a++) {
        while (isspace((unsigned char)*p)) p++;
        if (*p != '(') return -1;
        p++;
        double sum = 0.0;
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
            sum += x * x;
        }
        if (*p != ')') return -1;
        p++;
        lengths[a] = sqrt(sum);
    }
    while (isspace((unsigned char)*p)) p++;
    return *p ? -1 : 0;
}

static int space_dimension_of(const char *space)
{
    static const char *three[] = {
        "right-anterior-superior", "RAS", "left-anterior-superior", "LAS",
        "left-posterior-superior", "LPS", "scanner-xyz", "3D-right-handed",
        "3D-left-handed"};
    static const char *four[] = {
        "right-anterior-superior-time", "RAST", "left-anterior-superior-time",
        "LAST", "left-posterior-superior-time", "LPST", "scanner-xyz-time",
        "3D-right-handed-time", "3D-left-handed-time"};
    for (size_t i = 0; i < sizeof three / sizeof three[0]; i++)
        if (strcmp(space, three[i]) == 0) return 3;
    for (size_t i = 0; i < sizeof four / sizeof four[0]; i++)
        if (strcmp(space, four[i]) == 0) return 4;
    return 0;
}

/* The header fields we use; a flag per field to catch repeats. */
typedef struct header {
    int dimension;
    cli_stype type;
    size_t sizes[3];
    int have_sizes;
    char encoding[32];
    int big_endian, have_endian;
    double spacings[3];
    int have_spacings;
    double directions[3];
    int have_directions;
    int space_dim;
    char direction_text[1024];
    long long line_skip, byte_skip;
    char data_file[256];
    int have_type, have_dimension, have_encoding;
} header;

#define FIELD_MAX 64

int cli_read_nrrd(cli_bytes in, const cli_read_opts *opts,
                  cli_volume_data *out, char *err, size_t errsize)
{
    memset(out, 0, sizeof *out);
    header h;
    memset(&h, 0, sizeof h);
    char seen[32][FIELD_MAX];
    size_t n_seen = 0;

    size_t pos = 0;
    line l;
    int had_nl;
    if (!next_line(in, &pos, &l, &had_nl) || l.n != 8 ||
        memcmp(l.s, "NRRD000", 7) != 0 || l.s[7] < '1' || l.s[7] > '5')
        return cli_set_err(err, errsize,
                           "not a NRRD file (no NRRD0001..NRRD0005 magic line)");
    int ended_by_blank = 0;
    int line_no = 1;
    while (next_line(in, &pos, &l, &had_nl)) {
        line_no++;
        if (l.n == 0) {
            ended_by_blank = 1;
            break;
        }
        if (l.s[0] == '#') continue;
        const char *colon = NULL;
        for (size_t i = 0; i + 1 < l.n; i++)
            if (l.s[i] == ':' && (l.s[i + 1] == ' ' || l.s[i + 1] == '=')) {
                colon = l.s + i;
                break;
            }
        if (!colon)
            return cli_set_err(err, errsize,
                               "header line %d: not \"field: value\"", line_no);
        if (colon[1] == '=') continue; /* key:=value, free for all */
        size_t name_n = (size_t)(colon - l.s);
        if (name_n >= FIELD_MAX)
            return cli_set_err(err, errsize, "header line %d: field name too long",
                               line_no);
        char name[FIELD_MAX], value[1024];
        memcpy(name, l.s, name_n);
        name[name_n] = '\0';
        size_t vn = l.n - name_n - 2;
        if (vn >= sizeof value)
            return cli_set_err(err, errsize,
                               "header line %d: value of \"%s\" too long",
                               line_no, name);
        copy_value(colon + 2, vn, value, sizeof value);
        if (strcmp(name, "datafile") == 0) strcpy(name, "data file");
        if (strcmp(name, "centerings") == 0) strcpy(name, "centers");
        for (size_t i = 0; i < n_seen; i++)
            if (strcmp(seen[i], name) == 0)
                return cli_set_err(err, errsize, "field \"%s\" given twice", name);
        if (n_seen < sizeof seen / sizeof seen[0]) strcpy(seen[n_seen++], name);

        if (strcmp(name, "dimension") == 0) {
            char *end;
            long d = strtol(value, &end, 10);
            if (end == value || *end)
                return cli_set_err(err, errsize, "dimension: \"%s\" is not a number",
                                   value);
            if (d != 3)
                return cli_set_err(err, errsize,
                                   "dimension: %ld: only 3D volumes (dimension: 3)"
                                   " are supported", d);
            h.dimension = 3;
            h.have_dimension = 1;
        } else if (strcmp(name, "type") == 0) {
            h.have_type = 1;
            for (size_t i = 0; i < sizeof nrrd_types / sizeof nrrd_types[0]; i++)
                if (strcmp(value, nrrd_types[i].name) == 0)
                    h.type = nrrd_types[i].type;
            if (h.type == CLI_S_NONE)
                return cli_set_err(err, errsize, "type: \"%s\" is not supported",
                                   value);
        } else if (strcmp(name, "sizes") == 0) {
            if (!h.have_dimension)
                return cli_set_err(err, errsize, "sizes: given before dimension");
            int bad = parse_sizes(value, 3, h.sizes);
            if (bad == -2)
                return cli_set_err(err, errsize, "sizes: \"%s\": each must be in 1..%u",
                                   value, SEGCAST_MAX_DIM);
            if (bad)
                return cli_set_err(err, errsize,
                                   "sizes: \"%s\": 3 positive integers expected",
                                   value);
            h.have_sizes = 1;
        } else if (strcmp(name, "encoding") == 0) {
            if (strcmp(value, "raw") == 0) strcpy(h.encoding, "raw");
            else if (strcmp(value, "gzip") == 0 || strcmp(value, "gz") == 0)
                strcpy(h.encoding, "gzip");
            else
                return cli_set_err(err, errsize,
                                   "encoding: \"%s\" is not supported (raw, gzip)",
                                   value);
            h.have_encoding = 1;
        } else if (strcmp(name, "endian") == 0) {
            if (strcmp(value, "little") == 0) h.big_endian = 0;
            else if (strcmp(value, "big") == 0) h.big_endian = 1;
            else
                return cli_set_err(err, errsize,
                                   "endian: \"%s\": little or big expected", value);
            h.have_endian = 1;
        } else if (strcmp(name, "spacings") == 0) {
            if (parse_doubles(value, 3, h.spacings))
                return cli_set_err(err, errsize, "spacings: \"%s\": 3 numbers expected",
                                   value);
            h.have_spacings = 1;
        } else if (strcmp(name, "space") == 0) {
            h.space_dim = space_dimension_of(value);
            if (!h.space_dim)
                return cli_set_err(err, errsize, "space: \"%s\" is not known", value);
        } else if (strcmp(name, "space dimension") == 0) {
            char *end;
            long d = strtol(value, &end, 10);
            if (end == value || *end || d < 1 || d > 16)
                return cli_set_err(err, errsize, "space dimension: \"%s\": 1..16",
                                   value);
            h.space_dim = (int)d;
        } else if (strcmp(name, "space directions") == 0) {
            strcpy(h.direction_text, value);
            h.have_directions = 1;
        } else if (strcmp(name, "line skip") == 0 || strcmp(name, "byte skip") == 0) {
            char *end;
            errno = 0;
            long long x = strtoll(value, &end, 10);
            int is_byte = name[0] == 'b';
            if (end == value || *end || errno || x < (is_byte ? -1 : 0))
                return cli_set_err(err, errsize, "%s: \"%s\": %s expected", name,
                                   value, is_byte ? "-1 or a count" : "a count");
            if (is_byte) h.byte_skip = x;
            else h.line_skip = x;
        } else if (strcmp(name, "data file") == 0) {
            if (strcmp(value, "LIST") == 0 || strchr(value, ' ') ||
                strchr(value, '%'))
                return cli_set_err(err, errsize,
                                   "data file: \"%s\": lists of data files are not "
                                   "supported", value);
            if (strlen(value) >= sizeof h.data_file || !value[0])
                return cli_set_err(err, errsize, "data file: name empty or too long");
            strcpy(h.data_file, value);
        }
        /* Other fields (content, kinds, centers, space origin, units, min,
         * max, ...) do not change how the voxels are read. */
    }
    if (!h.have_dimension) return cli_set_err(err, errsize, "dimension: missing");
    if (!h.have_type) return cli_set_err(err, errsize, "type: missing");
    if (!h.have_sizes) return cli_set_err(err, errsize, "sizes: missing");
    if (!h.have_encoding) return cli_set_err(err, errsize, "encoding: missing");
    size_t vsize = cli_stype_size(h.type);
    if (vsize > 1 && !h.have_endian)
        return cli_set_err(err, errsize, "endian: missing (needed for type %s)",
                           cli_stype_name(h.type));
    if (!h.have_endian) h.big_endian = cli_host_big_endian();
    if (h.byte_skip < 0 && strcmp(h.encoding, "raw") != 0)
        return cli_set_err(err, errsize, "byte skip: -1 works with raw encoding only");

    double spacing[3] = {1.0, 1.0, 1.0};
    if (h.have_directions) {
        if (h.space_dim == 0)
            return cli_set_err(err, errsize,
                               "space directions: given without space or space "
                               "dimension");
        if (parse_directions(h.direction_text, h.space_dim, spacing))
            return cli_set_err(err, errsize,
                               "space directions: \"%s\": 3 vectors of %d numbers "
                               "expected", h.direction_text, h.space_dim);
    } else if (h.have_spacings) {
        memcpy(spacing, h.spacings, sizeof spacing);
    }
    for (int a = 0; a < 3; a++)
        if (!(spacing[a] > 0.0) || !isfinite(spacing[a]))
            return cli_set_err(err, errsize,
                               "spacing %g along axis %d: must be positive and finite",
                               spacing[a], a);

    out->format = "NRRD";
    out->encoding = strcmp(h.encoding, "gzip") == 0 ? "gzip" : "raw";
    memcpy(out->dims, h.sizes, sizeof out->dims);
    memcpy(out->spacing, spacing, sizeof spacing);
    out->stored = h.type;
    out->type = cli_stype_memory(h.type);
    out->big_endian = h.big_endian;
    strcpy(out->data_file, h.data_file);

    uint64_t bytes;
    uint64_t max = opts && opts->max_bytes ? opts->max_bytes : CLI_DEFAULT_MAX_BYTES;
    if (cli_check_size(h.sizes, h.type, out->type, max, &bytes, err, errsize))
        return -1;

    /* The data stream: after the blank line, or the detached file. */
    cli_bytes data;
    void *handle = NULL;
    int fetched = 0;
    if (h.data_file[0]) {
        if (!opts || !opts->fetch)
            return cli_set_err(err, errsize,
                               "data file: \"%s\": detached data cannot be read here",
                               h.data_file);
        char ferr[512];
        if (opts->fetch(opts->fetch_user, h.data_file, &data, &handle, ferr,
                        sizeof ferr))
            return cli_set_err(err, errsize, "data file: %s", ferr);
        fetched = 1;
    } else {
        if (!ended_by_blank)
            return cli_set_err(err, errsize,
                               "no data: the header ends without a blank line and "
                               "names no data file");
        data.data = in.data + pos;
        data.size = in.size - pos;
    }

    int rc = -1;
    size_t dpos = 0;
    for (long long i = 0; i < h.line_skip; i++) {
        const uint8_t *nl = dpos < data.size
            ? memchr(data.data + dpos, '\n', data.size - dpos) : NULL;
        if (!nl) {
            cli_set_err(err, errsize, "line skip: %lld: the data has fewer lines",
                        h.line_skip);
            goto done;
        }
        dpos = (size_t)(nl - data.data) + 1;
    }
    cli_bytes stream = {data.data + dpos, data.size - dpos};
    out->data_offset = (uint64_t)(stream.data - (fetched ? data.data : in.data));
    size_t count = h.sizes[0] * h.sizes[1] * h.sizes[2];
    if (strcmp(h.encoding, "raw") == 0) {
        uint64_t skip = h.byte_skip >= 0 ? (uint64_t)h.byte_skip : 0;
        if (h.byte_skip < 0) {
            if (stream.size < bytes) {
                cli_set_err(err, errsize,
                            "data: %zu bytes, %llu declared", stream.size,
                            (unsigned long long)bytes);
                goto done;
            }
            skip = stream.size - bytes;
        }
        if (skip > stream.size || stream.size - skip < bytes) {
            cli_set_err(err, errsize,
                        "data: %llu bytes after %llu skipped, %llu declared "
                        "(%zux%zux%zu %s)",
                        (unsigned long long)(skip > stream.size ? 0 : stream.size - skip),
                        (unsigned long long)skip, (unsigned long long)bytes,
                        h.sizes[0], h.sizes[1], h.sizes[2], cli_stype_name(h.type));
            goto done;
        }
        out->data_offset += skip;
        if (fetched) {
            /* The fetched file goes away: copy before converting. */
            uint8_t *copy = malloc(bytes ? (size_t)bytes : 1);
            if (!copy) {
                cli_set_err(err, errsize, "out of memory for %llu bytes",
                            (unsigned long long)bytes);
                goto done;
            }
            memcpy(copy, stream.data + skip, (size_t)bytes);
            rc = cli_convert_voxels(copy, copy, count, 0, 0, 0, out, err, errsize);
        } else {
            rc = cli_convert_voxels(stream.data + skip, NULL, count, 0, 0, 0, out,
                                    err, errsize);
        }
    } else {
        uint8_t *raw;
        char gerr[256];
        if (cli_gunzip_exact(stream, (uint64_t)h.byte_skip, bytes, &raw, gerr,
                             sizeof gerr)) {
            cli_set_err(err, errsize, "data: %s", gerr);
            goto done;
        }
        rc = cli_convert_voxels(raw, raw, count, 0, 0, 0, out, err, errsize);
    }
done:
    if (fetched && opts->release) opts->release(opts->fetch_user, handle);
    return rc;
}
