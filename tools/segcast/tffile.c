/*
 * tffile.c -- transfer function files: the plain text format of
 * `segcast tf NAME` and ParaView's colour-map JSON.
 *
 * The JSON parser is a complete, small recursive-descent one (RFC 8259
 * values, depth at most 64) so that malformed input is an error, not a
 * guess; only "RGBPoints", "Points" and "ColorSpace" of the first colour
 * map (the top-level object, or the first object of a top-level array) are
 * kept.  A JSON colour map is a ParaView preset: its values are fractions
 * of the domain when all lie in [0, 1] (see tfload.c).  A step is two
 * points at one value, as vtkPiecewiseFunction and
 * vtkColorTransferFunction allow.
 */
#include "reader.h"

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void cli_tf_points_free(cli_tf_points *p)
{
    if (!p) return;
    free(p->opacity);
    free(p->color);
    memset(p, 0, sizeof *p);
}

/* A growing array of doubles. */
typedef struct numbers {
    double *v;
    size_t n, cap;
} numbers;

static int numbers_push(numbers *a, double x)
{
    if (a->n == a->cap) {
        size_t cap = a->cap ? 2 * a->cap : 64;
        if (cap > 4 * (size_t)CLI_TF_MAX_POINTS + 8) return -1;
        double *v = realloc(a->v, cap * sizeof *v);
        if (!v) return -1;
        a->v = v;
        a->cap = cap;
    }
    a->v[a->n++] = x;
    return 0;
}

/* Checks one list: `stride` numbers per point, values not decreasing (at
 * most two at one value: a step), the rest in [0, 1]. */
static int check_points(const double *p, size_t count, size_t stride,
                        const char *what, char *err, size_t errsize)
{
    if (count > CLI_TF_MAX_POINTS)
        return cli_set_err(err, errsize, "%s: more than %d points", what,
                           CLI_TF_MAX_POINTS);
    for (size_t i = 0; i < count; i++) {
        const double *q = p + i * stride;
        for (size_t c = 0; c < stride; c++)
            if (!isfinite(q[c]))
                return cli_set_err(err, errsize, "%s point %zu: not finite", what,
                                   i + 1);
        if (i > 0 && q[0] < q[-(ptrdiff_t)stride])
            return cli_set_err(err, errsize,
                               "%s point %zu: value %g below the previous %g "
                               "(values must increase)", what, i + 1, q[0],
                               q[-(ptrdiff_t)stride]);
        if (i > 1 && q[0] == q[-2 * (ptrdiff_t)stride])
            return cli_set_err(err, errsize,
                               "%s point %zu: a third point at value %g (a step is "
                               "two points at one value)", what, i + 1, q[0]);
        for (size_t c = 1; c < stride; c++)
            if (q[c] < 0.0 || q[c] > 1.0)
                return cli_set_err(err, errsize,
                                   "%s point %zu (value %g): %g is outside [0, 1]",
                                   what, i + 1, q[0], q[c]);
    }
    return 0;
}

/* --- text format ---------------------------------------------------------- */

/* A directive line: "normalized" (or "normalised"), "colorspace NAME". */
static int text_directive(const char *p, int line_no, cli_tf_points *out, char *err,
                          size_t errsize)
{
    char word[32], arg[32], extra[2];
    int n = sscanf(p, "%31s %31s %1s", word, arg, extra);
    if ((strcmp(word, "normalized") == 0 || strcmp(word, "normalised") == 0) && n == 1) {
        out->normalized = 1;
        return 0;
    }
    if (strcmp(word, "colorspace") == 0 && n == 2) {
        if (cli_tf_space_parse(arg, &out->space))
            return cli_set_err(err, errsize, "line %d: colorspace \"%s\": RGB, HSV, Lab "
                               "or Diverging", line_no, arg);
        return 0;
    }
    return cli_set_err(err, errsize, "line %d: \"%.40s\" is neither numbers nor "
                       "\"normalized\" or \"colorspace NAME\"", line_no, p);
}

static int parse_text(cli_bytes in, numbers *op, numbers *col, cli_tf_points *out,
                      char *err, size_t errsize)
{
    size_t pos = 0;
    int line_no = 0;
    while (pos < in.size) {
        const char *s = (const char *)in.data + pos;
        const char *nl = memchr(s, '\n', in.size - pos);
        size_t n = nl ? (size_t)(nl - s) : in.size - pos;
        pos += n + (nl ? 1 : 0);
        line_no++;
        char buf[512];
        const char *hash = memchr(s, '#', n);
        if (hash) n = (size_t)(hash - s);
        if (n >= sizeof buf)
            return cli_set_err(err, errsize, "line %d: too long", line_no);
        memcpy(buf, s, n);
        buf[n] = '\0';
        double v[5];
        int count = 0;
        char *p = buf;
        while (isspace((unsigned char)*p)) p++;
        if (isalpha((unsigned char)*p) && strncmp(p, "nan", 3) != 0 &&
            strncmp(p, "inf", 3) != 0) {
            if (text_directive(p, line_no, out, err, errsize)) return -1;
            continue;
        }
        for (;;) {
            while (isspace((unsigned char)*p)) p++;
            if (!*p) break;
            if (count == 5)
                return cli_set_err(err, errsize,
                                   "line %d: 2 (v a) or 4 (v r g b) numbers expected",
                                   line_no);
            char *end;
            v[count] = strtod(p, &end);
            if (end == p || (*end && !isspace((unsigned char)*end)))
                return cli_set_err(err, errsize, "line %d: \"%.40s\" is not a number",
                                   line_no, p);
            if (!isfinite(v[count]))
                return cli_set_err(err, errsize, "line %d: number not finite", line_no);
            count++;
            p = end;
        }
        if (count == 0) continue;
        if (count != 2 && count != 4)
            return cli_set_err(err, errsize,
                               "line %d: %d numbers; 2 (v a) or 4 (v r g b) expected",
                               line_no, count);
        numbers *to = count == 2 ? op : col;
        if (to->n / (size_t)count >= CLI_TF_MAX_POINTS)
            return cli_set_err(err, errsize, "line %d: more than %d points", line_no,
                               CLI_TF_MAX_POINTS);
        size_t prev = to->n;
        for (int i = 0; i < count; i++)
            if (numbers_push(to, v[i])) return cli_set_err(err, errsize, "out of memory");
        if (prev > 0 && v[0] < to->v[prev - (size_t)count])
            return cli_set_err(err, errsize,
                               "line %d: value %g below the previous %s point's "
                               "%g (values must increase)", line_no, v[0],
                               count == 2 ? "opacity" : "colour",
                               to->v[prev - (size_t)count]);
        if (prev > (size_t)count && v[0] == to->v[prev - 2 * (size_t)count])
            return cli_set_err(err, errsize,
                               "line %d: a third %s point at value %g (a step is two "
                               "points at one value)", line_no,
                               count == 2 ? "opacity" : "colour", v[0]);
        for (int i = 1; i < count; i++)
            if (v[i] < 0.0 || v[i] > 1.0)
                return cli_set_err(err, errsize, "line %d: %g is outside [0, 1]",
                                   line_no, v[i]);
    }
    return 0;
}

/* --- JSON ------------------------------------------------------------------ */

typedef struct json {
    const char *s;
    size_t n, pos;
    int depth;
    char *err;
    size_t errsize;
} json;

static void json_blank(json *j)
{
    while (j->pos < j->n && (j->s[j->pos] == ' ' || j->s[j->pos] == '\t' ||
                             j->s[j->pos] == '\n' || j->s[j->pos] == '\r'))
        j->pos++;
}

static int json_fail(json *j, const char *what)
{
    /* The line of the failure, for the message. */
    int line_no = 1;
    for (size_t i = 0; i < j->pos && i < j->n; i++)
        if (j->s[i] == '\n') line_no++;
    return cli_set_err(j->err, j->errsize, "JSON line %d: %s", line_no, what);
}

static int json_value(json *j, numbers *into);

/* A string; when key is given it gets the (unescaped, ASCII) text. */
static int json_string(json *j, char *key, size_t keysize)
{
    if (j->pos >= j->n || j->s[j->pos] != '"') return json_fail(j, "string expected");
    j->pos++;
    size_t k = 0;
    while (j->pos < j->n) {
        unsigned char c = (unsigned char)j->s[j->pos++];
        if (c == '"') {
            if (key) key[k < keysize ? k : keysize - 1] = '\0';
            return 0;
        }
        if (c < 0x20) return json_fail(j, "control character in a string");
        if (c == '\\') {
            if (j->pos >= j->n) break;
            c = (unsigned char)j->s[j->pos++];
            if (c == 'u') {
                for (int i = 0; i < 4; i++, j->pos++)
                    if (j->pos >= j->n || !isxdigit((unsigned char)j->s[j->pos]))
                        return json_fail(j, "bad \\u escape");
                c = '?';
            } else if (!strchr("\"\\/bfnrt", c)) {
                return json_fail(j, "bad escape in a string");
            }
        }
        if (key && k + 1 < keysize) key[k++] = (char)c;
    }
    return json_fail(j, "unterminated string");
}

static int json_number(json *j, double *out)
{
    size_t start = j->pos;
    if (j->pos < j->n && j->s[j->pos] == '-') j->pos++;
    if (j->pos >= j->n || !isdigit((unsigned char)j->s[j->pos]))
        return json_fail(j, "number expected");
    while (j->pos < j->n && isdigit((unsigned char)j->s[j->pos])) j->pos++;
    if (j->pos < j->n && j->s[j->pos] == '.') {
        j->pos++;
        if (j->pos >= j->n || !isdigit((unsigned char)j->s[j->pos]))
            return json_fail(j, "digit expected after '.'");
        while (j->pos < j->n && isdigit((unsigned char)j->s[j->pos])) j->pos++;
    }
    if (j->pos < j->n && (j->s[j->pos] == 'e' || j->s[j->pos] == 'E')) {
        j->pos++;
        if (j->pos < j->n && (j->s[j->pos] == '+' || j->s[j->pos] == '-')) j->pos++;
        if (j->pos >= j->n || !isdigit((unsigned char)j->s[j->pos]))
            return json_fail(j, "digit expected in an exponent");
        while (j->pos < j->n && isdigit((unsigned char)j->s[j->pos])) j->pos++;
    }
    char buf[64];
    size_t len = j->pos - start;
    if (len >= sizeof buf) return json_fail(j, "number too long");
    memcpy(buf, j->s + start, len);
    buf[len] = '\0';
    *out = strtod(buf, NULL);
    if (!isfinite(*out)) return json_fail(j, "number out of range");
    return 0;
}

/* An array; its numbers go to `into` when given (then only numbers). */
static int json_array(json *j, numbers *into)
{
    j->pos++; /* '[' */
    json_blank(j);
    if (j->pos < j->n && j->s[j->pos] == ']') {
        j->pos++;
        return 0;
    }
    for (;;) {
        json_blank(j);
        if (into) {
            double x;
            if (json_number(j, &x)) return -1;
            if (numbers_push(into, x))
                return json_fail(j, "too many numbers in a points array");
        } else if (json_value(j, NULL)) {
            return -1;
        }
        json_blank(j);
        if (j->pos >= j->n) return json_fail(j, "unterminated array");
        char c = j->s[j->pos++];
        if (c == ']') return 0;
        if (c != ',') return json_fail(j, "',' or ']' expected in an array");
    }
}

/* An object; with op/col given, it is the colour map: its "Points" and
 * "RGBPoints" arrays are collected. */
static int json_object(json *j, numbers *op, numbers *col, char *space, size_t spacesize)
{
    j->pos++; /* '{' */
    json_blank(j);
    if (j->pos < j->n && j->s[j->pos] == '}') {
        j->pos++;
        return 0;
    }
    for (;;) {
        json_blank(j);
        char key[32];
        if (json_string(j, key, sizeof key)) return -1;
        json_blank(j);
        if (j->pos >= j->n || j->s[j->pos] != ':') return json_fail(j, "':' expected");
        j->pos++;
        json_blank(j);
        numbers *target = NULL;
        if (op && strcmp(key, "Points") == 0) target = op;
        if (col && strcmp(key, "RGBPoints") == 0) target = col;
        if (space && strcmp(key, "ColorSpace") == 0) {
            if (space[0]) return json_fail(j, "ColorSpace given twice");
            if (json_string(j, space, spacesize)) return -1;
            if (!space[0]) return json_fail(j, "ColorSpace is empty");
        } else if (target) {
            if (target->n > 0) return json_fail(j, "points array given twice");
            if (j->pos >= j->n || j->s[j->pos] != '[')
                return json_fail(j, "an array of numbers expected");
            j->depth++;
            if (json_array(j, target)) return -1;
            j->depth--;
        } else if (json_value(j, NULL)) {
            return -1;
        }
        json_blank(j);
        if (j->pos >= j->n) return json_fail(j, "unterminated object");
        char c = j->s[j->pos++];
        if (c == '}') return 0;
        if (c != ',') return json_fail(j, "',' or '}' expected in an object");
    }
}

static int json_value(json *j, numbers *into)
{
    (void)into;
    json_blank(j);
    if (j->pos >= j->n) return json_fail(j, "value expected");
    if (++j->depth > 64) return json_fail(j, "nested too deeply");
    char c = j->s[j->pos];
    int rc;
    if (c == '{') rc = json_object(j, NULL, NULL, NULL, 0);
    else if (c == '[') rc = json_array(j, NULL);
    else if (c == '"') rc = json_string(j, NULL, 0);
    else if (c == '-' || isdigit((unsigned char)c)) {
        double x;
        rc = json_number(j, &x);
    } else {
        static const char *words[] = {"true", "false", "null"};
        rc = -1;
        for (int i = 0; i < 3; i++) {
            size_t len = strlen(words[i]);
            if (j->n - j->pos >= len && memcmp(j->s + j->pos, words[i], len) == 0) {
                j->pos += len;
                rc = 0;
                break;
            }
        }
        if (rc) return json_fail(j, "value expected");
    }
    j->depth--;
    return rc;
}

static int parse_json(cli_bytes in, numbers *op, numbers *col, cli_tf_points *out,
                      char *err, size_t errsize)
{
    json j = {(const char *)in.data, in.size, 0, 0, err, errsize};
    char space[32] = "";
    json_blank(&j);
    if (j.s[j.pos] == '[') {
        /* ParaView writes a list of colour maps: take the first. */
        j.pos++;
        json_blank(&j);
        if (j.pos >= j.n || j.s[j.pos] != '{')
            return json_fail(&j, "a colour map object expected in the array");
        j.depth = 1;
        if (json_object(&j, op, col, space, sizeof space)) return -1;
        for (;;) {
            json_blank(&j);
            if (j.pos >= j.n) return json_fail(&j, "unterminated array");
            char c = j.s[j.pos++];
            if (c == ']') break;
            if (c != ',') return json_fail(&j, "',' or ']' expected");
            if (json_value(&j, NULL)) return -1;
        }
    } else {
        j.depth = 1;
        if (json_object(&j, op, col, space, sizeof space)) return -1;
    }
    json_blank(&j);
    if (j.pos != j.n) return json_fail(&j, "extra text after the JSON value");
    if (col->n % 4)
        return cli_set_err(err, errsize,
                           "RGBPoints: %zu numbers, not a multiple of 4 (v, r, g, b)",
                           col->n);
    if (op->n % 4)
        return cli_set_err(err, errsize,
                           "Points: %zu numbers, not a multiple of 4 (v, a, mid, sharp)",
                           op->n);
    /* Keep (v, a) of each (v, a, midpoint, sharpness). */
    for (size_t i = 0; i < op->n / 4; i++) {
        op->v[2 * i] = op->v[4 * i];
        op->v[2 * i + 1] = op->v[4 * i + 1];
    }
    op->n /= 2;
    if (space[0] && cli_tf_space_parse(space, &out->space))
        return cli_set_err(err, errsize, "ColorSpace \"%s\" is not supported (RGB, HSV, "
                           "Lab, Diverging)", space);
    /* A ParaView preset: normalised when every value is in [0, 1]. */
    int unit = 1;
    for (size_t i = 0; i < col->n; i += 4) unit &= col->v[i] >= 0 && col->v[i] <= 1;
    for (size_t i = 0; i < op->n; i += 2) unit &= op->v[i] >= 0 && op->v[i] <= 1;
    out->normalized = unit;
    return 0;
}

int cli_parse_tf(cli_bytes in, cli_tf_points *out, char *err, size_t errsize)
{
    memset(out, 0, sizeof *out);
    numbers op = {0}, col = {0};
    /* A UTF-8 byte-order mark, as Windows editors write it. */
    if (in.size >= 3 && memcmp(in.data, "\xef\xbb\xbf", 3) == 0) {
        in.data += 3;
        in.size -= 3;
    }
    size_t i = 0;
    while (i < in.size && isspace(in.data[i])) i++;
    int is_json = i < in.size && (in.data[i] == '[' || in.data[i] == '{');
    int rc = is_json ? parse_json(in, &op, &col, out, err, errsize)
                     : parse_text(in, &op, &col, out, err, errsize);
    if (rc == 0)
        rc = check_points(op.v, op.n / 2, 2, "opacity", err, errsize);
    if (rc == 0)
        rc = check_points(col.v, col.n / 4, 4, "colour", err, errsize);
    for (size_t k = 0; rc == 0 && !is_json && out->normalized && k < op.n + col.n; k++) {
        /* The first number of each point is its value. */
        int in_op = k < op.n;
        size_t at = in_op ? k : k - op.n;
        if (at % (in_op ? 2 : 4)) continue;
        double v = in_op ? op.v[at] : col.v[at];
        if (v < 0 || v > 1)
            rc = cli_set_err(err, errsize, "normalized: value %g is outside [0, 1]", v);
    }
    if (rc) {
        free(op.v);
        free(col.v);
        memset(out, 0, sizeof *out);
        return -1;
    }
    out->opacity = op.v;
    out->opacity_points = op.n / 2;
    out->color = col.v;
    out->color_points = col.n / 4;
    return 0;
}
