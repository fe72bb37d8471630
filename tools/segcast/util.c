/*
 * util.c -- what every subcommand uses: one-line error messages, option
 * scanning, strict numbers, whole files in memory and atomic output.
 */
#include "cli.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

/* --- messages ------------------------------------------------------------- */

/* One line whatever the text holds (file names may contain newlines). */
static void print_line(const char *msg)
{
    char buf[2048];
    size_t n = 0;
    for (const char *p = msg; *p && n + 1 < sizeof buf; p++)
        buf[n++] = ((unsigned char)*p < 0x20 || *p == 0x7f) ? '?' : *p;
    buf[n] = '\0';
    fprintf(stderr, "segcast: %s\n", buf);
    fflush(stderr);
}

void cli_error_msg(const char *msg) { print_line(msg); }

void cli_error(const char *what, const char *fmt, ...)
{
    char msg[1536], line[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    snprintf(line, sizeof line, "%s: %s", what, msg);
    print_line(line);
}

int cli_usage(const char *cmd, const char *fmt, ...)
{
    char msg[1536], line[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    snprintf(line, sizeof line, "%s: %s (see segcast %s --help)", cmd, msg, cmd);
    print_line(line);
    return CLI_EXIT_USAGE;
}

void cli_json_string(FILE *f, const char *s)
{
    fputc('"', f);
    for (const unsigned char *p = (const unsigned char *)s; *p; p++) {
        if (*p == '"' || *p == '\\') fprintf(f, "\\%c", *p);
        else if (*p < 0x20) fprintf(f, "\\u%04x", *p);
        else fputc(*p, f);
    }
    fputc('"', f);
}

/* --- options -------------------------------------------------------------- */

void cli_args_init(cli_args *a, const char *cmd, int argc, char **argv)
{
    memset(a, 0, sizeof *a);
    a->argc = argc;
    a->argv = argv;
    a->next = 1; /* argv[0] is the subcommand */
    a->cmd = cmd;
}

int cli_args_next(cli_args *a, const char **opt, const char **operand)
{
    *opt = *operand = NULL;
    /* Every option either takes its value or calls cli_args_no_value, so a
     * value left here has been dealt with. */
    a->inline_value = NULL;
    if (a->next >= a->argc) return 0;
    char *s = a->argv[a->next++];
    if (!a->options_done && strcmp(s, "--") == 0) {
        a->options_done = 1;
        return cli_args_next(a, opt, operand);
    }
    if (a->options_done || s[0] != '-' || s[1] == '\0') {
        *operand = s;
        return 1;
    }
    char *eq = s[1] == '-' ? strchr(s, '=') : NULL;
    if (eq) {
        /* "--opt=value": the name is the argument itself, cut at '='. */
        *eq = '\0';
        a->inline_value = eq + 1;
    }
    *opt = s;
    return 1;
}

int cli_args_value(cli_args *a, const char *opt, const char **value)
{
    if (a->inline_value) {
        *value = a->inline_value;
        a->inline_value = NULL;
        return 0;
    }
    if (a->next >= a->argc) return cli_usage(a->cmd, "%s: missing value", opt);
    *value = a->argv[a->next++];
    return 0;
}

int cli_args_no_value(cli_args *a, const char *opt)
{
    if (a->inline_value) {
        a->inline_value = NULL;
        return cli_usage(a->cmd, "%s takes no value", opt);
    }
    return 0;
}

int cli_num(const char *cmd, const char *opt, const char *text, double lo,
            double hi, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(text, &end);
    while (end != text && (*end == ' ' || *end == '\t')) end++;
    if (end == text || *end || !isfinite(v) || errno == ERANGE)
        return cli_usage(cmd, "%s: \"%s\" is not a number", opt, text);
    if (v < lo || v > hi)
        return cli_usage(cmd, "%s: %s is out of range [%g, %g]", opt, text, lo, hi);
    *out = v;
    return 0;
}

int cli_uint(const char *cmd, const char *opt, const char *text,
             unsigned long long lo, unsigned long long hi,
             unsigned long long *out)
{
    const char *p = text;
    if (*p == '+') p++;
    if (*p < '0' || *p > '9')
        return cli_usage(cmd, "%s: \"%s\" is not a whole number", opt, text);
    char *end;
    errno = 0;
    unsigned long long v = strtoull(p, &end, 10);
    if (*end) return cli_usage(cmd, "%s: \"%s\" is not a whole number", opt, text);
    if (errno == ERANGE || v < lo || v > hi)
        return cli_usage(cmd, "%s: %s is out of range [%llu, %llu]", opt, text, lo, hi);
    *out = v;
    return 0;
}

int cli_num_list(const char *cmd, const char *opt, const char *text, int n,
                 double lo, double hi, double *out)
{
    const char *p = text;
    for (int i = 0; i < n; i++) {
        char item[64];
        const char *comma = strchr(p, ',');
        size_t len = comma ? (size_t)(comma - p) : strlen(p);
        if ((i + 1 < n) != (comma != NULL) || len == 0 || len >= sizeof item)
            return cli_usage(cmd, "%s: \"%s\": %d comma-separated numbers expected",
                             opt, text, n);
        memcpy(item, p, len);
        item[len] = '\0';
        if (cli_num(cmd, opt, item, lo, hi, &out[i])) return CLI_EXIT_USAGE;
        p = comma ? comma + 1 : p + len;
    }
    return 0;
}

/* --- files ---------------------------------------------------------------- */

int cli_file_open(const char *path, uint64_t limit, cli_file *f, char *err,
                  size_t errsize)
{
    memset(f, 0, sizeof *f);
    int is_stdin = strcmp(path, "-") == 0;
    int fd = is_stdin ? 0 : open(path, O_RDONLY);
    if (fd < 0) return cli_set_err(err, errsize, "%s", strerror(errno));
    struct stat st;
    if (fstat(fd, &st) != 0) {
        cli_set_err(err, errsize, "%s", strerror(errno));
        goto fail;
    }
    if (S_ISDIR(st.st_mode)) {
        cli_set_err(err, errsize, "is a directory");
        goto fail;
    }
    if (S_ISREG(st.st_mode) && st.st_size > 0) {
        if ((uint64_t)st.st_size > SIZE_MAX) {
            cli_set_err(err, errsize, "too large for this machine");
            goto fail;
        }
        void *m = mmap(NULL, (size_t)st.st_size, PROT_READ, MAP_PRIVATE, fd, 0);
        if (m != MAP_FAILED) {
            f->map = m;
            f->map_size = (size_t)st.st_size;
            f->bytes.data = m;
            f->bytes.size = (size_t)st.st_size;
            if (!is_stdin) close(fd);
            return 0;
        }
        /* Not mappable: read it. */
    }
    size_t cap = 1 << 16, n = 0;
    uint8_t *buf = malloc(cap);
    if (!buf) {
        cli_set_err(err, errsize, "out of memory");
        goto fail;
    }
    for (;;) {
        if (n == cap) {
            if ((uint64_t)cap >= limit) {
                free(buf);
                cli_set_err(err, errsize, "input larger than %llu bytes",
                            (unsigned long long)limit);
                goto fail;
            }
            size_t ncap = cap * 2;
            if ((uint64_t)ncap > limit) ncap = (size_t)limit;
            uint8_t *nb = realloc(buf, ncap);
            if (!nb) {
                free(buf);
                cli_set_err(err, errsize, "out of memory reading %zu bytes", ncap);
                goto fail;
            }
            buf = nb;
            cap = ncap;
        }
        ssize_t got = read(fd, buf + n, cap - n);
        if (got < 0) {
            if (errno == EINTR) continue;
            cli_set_err(err, errsize, "read: %s", strerror(errno));
            free(buf);
            goto fail;
        }
        if (got == 0) break;
        n += (size_t)got;
    }
    f->buf = buf;
    f->bytes.data = buf;
    f->bytes.size = n;
    if (!is_stdin) close(fd);
    return 0;
fail:
    if (!is_stdin) close(fd);
    return -1;
}

void cli_file_close(cli_file *f)
{
    if (f->map) munmap(f->map, f->map_size);
    free(f->buf);
    memset(f, 0, sizeof *f);
}

/* --- atomic output -------------------------------------------------------- */

int cli_out_open(cli_out *o, const char *path, char *err, size_t errsize)
{
    memset(o, 0, sizeof *o);
    if (strcmp(path, "-") == 0) {
        o->f = stdout;
        o->is_stdout = 1;
        return 0;
    }
    size_t n = strlen(path) + 32;
    o->path = malloc(strlen(path) + 1);
    o->tmp = malloc(n);
    if (!o->path || !o->tmp) {
        free(o->path);
        free(o->tmp);
        o->path = o->tmp = NULL;
        return cli_set_err(err, errsize, "%s: out of memory", path);
    }
    strcpy(o->path, path);
    snprintf(o->tmp, n, "%s.tmp.%ld", path, (long)getpid());
    /* O_EXCL: never write through a link someone planted at the name. */
    int fd = open(o->tmp, O_WRONLY | O_CREAT | O_EXCL, 0666);
    if (fd < 0 && errno == EEXIST) {
        unlink(o->tmp); /* our own leftover (same pid) */
        fd = open(o->tmp, O_WRONLY | O_CREAT | O_EXCL, 0666);
    }
    if (fd < 0) {
        cli_set_err(err, errsize, "%s: cannot create: %s", path, strerror(errno));
        free(o->path);
        free(o->tmp);
        o->path = o->tmp = NULL;
        return -1;
    }
    o->f = fdopen(fd, "wb");
    if (!o->f) {
        cli_set_err(err, errsize, "%s: %s", path, strerror(errno));
        close(fd);
        unlink(o->tmp);
        free(o->path);
        free(o->tmp);
        o->path = o->tmp = NULL;
        return -1;
    }
    return 0;
}

int cli_out_close(cli_out *o, char *err, size_t errsize)
{
    if (o->closed) return 0;
    o->closed = 1;
    const char *name = o->is_stdout ? "stdout" : o->path;
    int bad = ferror(o->f) != 0;
    if (o->is_stdout) {
        bad |= fflush(o->f) != 0;
    } else {
        bad |= fclose(o->f) != 0;
    }
    o->f = NULL;
    if (bad) return cli_set_err(err, errsize, "%s: write failed: %s", name,
                                errno ? strerror(errno) : "I/O error");
    return 0;
}

int cli_out_publish(cli_out *o, char *err, size_t errsize)
{
    if (o->is_stdout) return 0;
    if (rename(o->tmp, o->path) != 0)
        return cli_set_err(err, errsize, "%s: cannot rename %s: %s", o->path,
                           o->tmp, strerror(errno));
    free(o->tmp);
    o->tmp = NULL;
    return 0;
}

void cli_out_discard(cli_out *o)
{
    if (!o->closed && o->f && !o->is_stdout) fclose(o->f);
    if (o->tmp) unlink(o->tmp);
    free(o->tmp);
    free(o->path);
    memset(o, 0, sizeof *o);
}
