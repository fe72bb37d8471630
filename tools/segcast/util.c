/*
 * util.c -- what every subcommand uses: one-line error messages, option
 * scanning, strict numbers, files read into memory and output that appears
 * complete or not at all.
 */
/* realpath(3) is XSI, beyond the POSIX base the Makefile asks for. */
#define _XOPEN_SOURCE 700
#include "cli.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <limits.h>
#include <signal.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

/* --- messages ------------------------------------------------------------- */

const char *cli_program = "segcast";

/* One line whatever the text holds (file names may contain newlines). */
static void print_line(const char *msg)
{
    char buf[2048];
    size_t n = 0;
    for (const char *p = msg; *p && n + 1 < sizeof buf; p++)
        buf[n++] = ((unsigned char)*p < 0x20 || *p == 0x7f) ? '?' : *p;
    buf[n] = '\0';
    fprintf(stderr, "%s: %s\n", cli_program, buf);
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
    if (cmd) snprintf(line, sizeof line, "%s: %s (see %s %s --help)", cmd, msg, cli_program, cmd);
    else snprintf(line, sizeof line, "%s (see %s --help)", msg, cli_program);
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

/* Files are read with read(2), never mapped: a mapped file that shrinks
 * while it is read kills the process with SIGBUS, a read one only reads
 * short.  Reads go in chunks so that a signal is served between them. */
#define READ_CHUNK ((size_t)4 << 20)
/* While the caller cannot yet tell how much it needs: this much more. */
#define PREFIX_STEP ((size_t)64 << 10)

static int grow(cli_file *f, size_t *cap, size_t want, char *err, size_t errsize)
{
    if (want <= *cap) return 0;
    uint8_t *nb = realloc(f->buf, want);
    if (!nb) return cli_set_err(err, errsize, "out of memory reading %zu bytes", want);
    f->buf = nb;
    f->bytes.data = nb;
    *cap = want;
    return 0;
}

int cli_file_read(const char *path, uint64_t limit, cli_need_fn need,
                  void *need_user, cli_file *f, char *err, size_t errsize)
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
    int regular = S_ISREG(st.st_mode);
    if (limit > SIZE_MAX) limit = SIZE_MAX;
    /* A regular file: its size bounds what there is to read. */
    uint64_t bound = regular ? (uint64_t)st.st_size : UINT64_MAX;
    if (regular && !need && bound > limit) {
        cli_set_err(err, errsize, "input larger than %llu bytes",
                    (unsigned long long)limit);
        goto fail;
    }
    size_t cap = 0, have = 0;
    uint64_t target = CLI_NEED_MORE;
    int at_end = 0;
    for (;;) {
        if (target == CLI_NEED_MORE && need) {
            target = need(f->bytes, at_end, regular, need_user);
            if (target != CLI_NEED_MORE) {
                if (target > limit) target = limit;
                if (target > bound) target = bound;
                if (target < have) target = have; /* read; the reader ignores it */
            }
        }
        if (target == CLI_NEED_MORE && !need && regular) target = bound;
        if (at_end || have == target) break;
        size_t goal;
        if (target != CLI_NEED_MORE) {
            goal = (size_t)target;
        } else if (have >= limit) {
            /* Still undecided (or no `need`) with the limit read. */
            char probe;
            ssize_t more = read(fd, &probe, 1);
            if (more == 0) break;
            cli_set_err(err, errsize, "input larger than %llu bytes",
                        (unsigned long long)limit);
            goto fail_free;
        } else {
            /* Doubling: stdin of unknown length costs O(n) copies. */
            goal = have < PREFIX_STEP ? PREFIX_STEP : 2 * have;
            if (goal > limit) goal = (size_t)limit;
            if (goal > bound && bound > have) goal = (size_t)bound;
        }
        if (grow(f, &cap, goal, err, errsize)) goto fail_free;
        size_t ask = goal - have < READ_CHUNK ? goal - have : READ_CHUNK;
        ssize_t got = read(fd, f->buf + have, ask);
        if (got < 0) {
            if (errno == EINTR) continue;
            cli_set_err(err, errsize, "read: %s", strerror(errno));
            goto fail_free;
        }
        if (got == 0) {
            if (regular && have < bound) {
                cli_set_err(err, errsize,
                            "changed while being read: it shrank from %llu bytes "
                            "to %zu", (unsigned long long)bound, have);
                goto fail_free;
            }
            at_end = 1;
            continue; /* `need` decides once more, knowing it is all */
        }
        have += (size_t)got;
        f->bytes.size = have;
        /* The caller reconsiders with each new prefix until it knows. */
    }
    if (!is_stdin) close(fd);
    return 0;
fail_free:
    free(f->buf);
    memset(f, 0, sizeof *f);
fail:
    if (!is_stdin) close(fd);
    return -1;
}

int cli_file_open(const char *path, uint64_t limit, cli_file *f, char *err,
                  size_t errsize)
{
    return cli_file_read(path, limit, NULL, NULL, f, err, errsize);
}

void cli_file_close(cli_file *f)
{
    free(f->buf);
    memset(f, 0, sizeof *f);
}

/* --- output --------------------------------------------------------------- */

/* What -o names, and how it is written. */
typedef enum target_kind {
    TARGET_NEW,      /* absent: a temporary file renamed to it */
    TARGET_REPLACE,  /* a regular file: the same, keeping its mode */
    TARGET_DIRECT    /* stdout, a character device or a FIFO: written in place */
} target_kind;

static int classify_target(const char *path, unsigned flags, target_kind *kind,
                           struct stat *st, char *err, size_t errsize)
{
    if (strcmp(path, "-") == 0) {
        *kind = TARGET_DIRECT;
        return 0;
    }
    if (stat(path, st) != 0) {
        if (errno == ENOENT) {
            *kind = TARGET_NEW;
            return 0;
        }
        return cli_set_err(err, errsize, "%s: %s", path, strerror(errno));
    }
    if (S_ISCHR(st->st_mode) || S_ISFIFO(st->st_mode)) {
        *kind = TARGET_DIRECT;
        return 0;
    }
    if (S_ISDIR(st->st_mode)) return cli_set_err(err, errsize, "%s: is a directory", path);
    if (!S_ISREG(st->st_mode))
        return cli_set_err(err, errsize,
                           "%s: is a %s, not a regular file, character device or "
                           "FIFO: not written", path,
                           S_ISBLK(st->st_mode) ? "block device"
                           : S_ISSOCK(st->st_mode) ? "socket" : "special file");
    /* As cp(1) and install(1) without -f: a file its owner protected from
     * writing is not replaced behind their back (root included). */
    if (!(flags & CLI_OUT_FORCE) && ((st->st_mode & 0222) == 0 || access(path, W_OK) != 0))
        return cli_set_err(err, errsize,
                           "%s: write-protected (mode %04o): not replaced without "
                           "--force", path, (unsigned)(st->st_mode & 07777));
    *kind = TARGET_REPLACE;
    return 0;
}

int cli_out_is_direct(const char *path)
{
    struct stat st;
    return strcmp(path, "-") == 0 ||
           (stat(path, &st) == 0 && (S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode)));
}

int cli_out_check(const char *path, unsigned flags, char *err, size_t errsize)
{
    target_kind kind;
    struct stat st;
    return classify_target(path, flags, &kind, &st, err, errsize);
}

/* splitmix64: spreads a seed into candidate names. */
static uint64_t next_random(uint64_t *state)
{
    uint64_t z = (*state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

/* The candidates differ between runs even where PIDs repeat (containers
 * sharing a folder): /dev/urandom, else the clock, PID and an address.
 * SEGCAST_TEST_TEMP_SEED fixes the sequence, so that a test can make two
 * runs try the same names; O_EXCL then decides. */
static uint64_t random_seed(void)
{
    const char *forced = getenv("SEGCAST_TEST_TEMP_SEED");
    if (forced && *forced) return strtoull(forced, NULL, 10);
    uint64_t seed = 0;
    int fd = open("/dev/urandom", O_RDONLY);
    if (fd >= 0) {
        if (read(fd, &seed, sizeof seed) != (ssize_t)sizeof seed) seed = 0;
        close(fd);
    }
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    seed ^= (uint64_t)ts.tv_nsec ^ ((uint64_t)ts.tv_sec << 30) ^
            ((uint64_t)getpid() << 16) ^ (uint64_t)(uintptr_t)&seed;
    return seed;
}

/* DIR/.segcast-XXXXXXXXXX.tmp, created with O_EXCL (mkstemp's rule, but
 * with the final file's permissions, 0666 less the umask), in the output's
 * own directory so that rename(2) can publish it.  The name is short
 * whatever the output's is, so output names up to NAME_MAX work. */
static int create_temp(const char *path, char **tmp_out, int *fd_out, char *err,
                       size_t errsize)
{
    static const char letters[] =
        "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
    const char *slash = strrchr(path, '/');
    size_t dir_n = slash ? (size_t)(slash - path) + 1 : 0;
    const char prefix[] = ".segcast-", suffix[] = ".tmp";
    enum { RANDOM_CHARS = 10, TRIES = 100 };
    size_t size = dir_n + sizeof prefix - 1 + RANDOM_CHARS + sizeof suffix;
    char *tmp = malloc(size);
    if (!tmp) return cli_set_err(err, errsize, "%s: out of memory", path);
    uint64_t state = random_seed();
    for (int attempt = 0; attempt < TRIES; attempt++) {
        char *p = tmp;
        memcpy(p, path, dir_n);
        p += dir_n;
        memcpy(p, prefix, sizeof prefix - 1);
        p += sizeof prefix - 1;
        uint64_t r = next_random(&state);
        for (int i = 0; i < RANDOM_CHARS; i++, r /= 62) *p++ = letters[r % 62];
        memcpy(p, suffix, sizeof suffix);
        int fd = open(tmp, O_WRONLY | O_CREAT | O_EXCL, 0666);
        if (fd >= 0) {
            *tmp_out = tmp;
            *fd_out = fd;
            return 0;
        }
        if (errno != EEXIST) {
            cli_set_err(err, errsize, "%s: cannot create a temporary file beside it: %s",
                        path, strerror(errno));
            free(tmp);
            return -1;
        }
    }
    free(tmp);
    return cli_set_err(err, errsize, "%s: no free temporary name after %d tries",
                       path, (int)TRIES);
}

static int open_direct(cli_out *o, const char *path, char *err, size_t errsize)
{
    if (strcmp(path, "-") == 0) {
        o->f = stdout;
        o->is_stdout = 1;
        o->direct = 1;
        return 0;
    }
    int fd = open(path, O_WRONLY | O_NOCTTY);
    struct stat st;
    if (fd < 0) return cli_set_err(err, errsize, "%s: %s", path, strerror(errno));
    /* Still the device or FIFO it was when classified? */
    if (fstat(fd, &st) != 0 || !(S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode))) {
        close(fd);
        return cli_set_err(err, errsize, "%s: changed while being opened", path);
    }
    o->f = fdopen(fd, "wb");
    if (!o->f) {
        cli_set_err(err, errsize, "%s: %s", path, strerror(errno));
        close(fd);
        return -1;
    }
    o->direct = 1;
    return 0;
}

int cli_out_open(cli_out *o, const char *path, unsigned flags, char *err,
                 size_t errsize)
{
    memset(o, 0, sizeof *o);
    o->temp_slot = -1;
    target_kind kind;
    struct stat st;
    if (classify_target(path, flags, &kind, &st, err, errsize)) return -1;
    /* A symbolic link to a file: the file is replaced, the link stays (as
     * cp(1) writes through it). */
    struct stat lst;
    o->path = kind == TARGET_REPLACE && lstat(path, &lst) == 0 && S_ISLNK(lst.st_mode)
                  ? realpath(path, NULL) : NULL;
    if (!o->path && (o->path = malloc(strlen(path) + 1)) != NULL) strcpy(o->path, path);
    if (!o->path) return cli_set_err(err, errsize, "%s: out of memory", path);
    path = o->path;
    if (kind == TARGET_DIRECT) {
        if (open_direct(o, path, err, errsize)) goto fail;
        return 0;
    }
    int fd = -1;
    /* Registered before it exists: a signal between open and register
     * would otherwise leave it. */
    sigset_t saved;
    cli_interrupt_block(&saved);
    if (create_temp(path, &o->tmp, &fd, err, errsize)) {
        cli_interrupt_unblock(&saved);
        goto fail;
    }
    o->temp_slot = cli_temp_register(o->tmp);
    cli_interrupt_unblock(&saved);
    if (o->temp_slot < 0) {
        cli_set_err(err, errsize, "%s: too many temporary files", path);
        close(fd);
        goto fail;
    }
    if (kind == TARGET_REPLACE) {
        /* The new file takes the old one's place: its owner, group (where
         * we may give them) and mode.  chown first: it clears set-id bits. */
        if (fchown(fd, st.st_uid, st.st_gid) != 0 && errno != EPERM) {
            cli_set_err(err, errsize, "%s: %s", o->tmp, strerror(errno));
            close(fd);
            goto fail;
        }
        if (fchmod(fd, st.st_mode & 07777) != 0) {
            cli_set_err(err, errsize, "%s: %s", o->tmp, strerror(errno));
            close(fd);
            goto fail;
        }
    }
    o->f = fdopen(fd, "wb");
    if (!o->f) {
        cli_set_err(err, errsize, "%s: %s", path, strerror(errno));
        close(fd);
        goto fail;
    }
    return 0;
fail:
    cli_out_discard(o);
    return -1;
}

const char *cli_out_name(const cli_out *o)
{
    return o->is_stdout ? "stdout" : o->path ? o->path : "output";
}

int cli_out_close(cli_out *o, char *err, size_t errsize)
{
    if (o->closed) return 0;
    o->closed = 1;
    int bad = ferror(o->f) != 0, e = bad ? EIO : 0;
    if (!bad && fflush(o->f) != 0) bad = 1, e = errno;
    /* Durable before it replaces anything: after a crash the name holds
     * the old file or the new one, never an empty one. */
    if (!bad && !o->direct && fsync(fileno(o->f)) != 0) bad = 1, e = errno;
    if (!o->is_stdout && fclose(o->f) != 0 && !bad) bad = 1, e = errno;
    o->f = NULL;
    if (bad) return cli_set_err(err, errsize, "%s: write failed: %s", cli_out_name(o),
                                strerror(e));
    return 0;
}

int cli_out_publish(cli_out *o, char *err, size_t errsize)
{
    if (o->direct || !o->tmp) return 0;
    /* No signal between the rename and forgetting the name: the handler
     * must not unlink a name that is no longer ours. */
    sigset_t saved;
    cli_interrupt_block(&saved);
    if (rename(o->tmp, o->path) != 0) {
        int e = errno;
        cli_interrupt_unblock(&saved);
        return cli_set_err(err, errsize, "%s: cannot replace it: %s", o->path,
                           strerror(e));
    }
    cli_temp_forget(o->temp_slot);
    o->temp_slot = -1;
    free(o->tmp);
    o->tmp = NULL;
    cli_interrupt_unblock(&saved);
    return 0;
}

void cli_out_discard(cli_out *o)
{
    if (!o->closed && o->f && !o->is_stdout) fclose(o->f);
    sigset_t saved;
    cli_interrupt_block(&saved);
    if (o->tmp) unlink(o->tmp);
    cli_temp_forget(o->temp_slot);
    cli_interrupt_unblock(&saved);
    free(o->tmp);
    free(o->path);
    memset(o, 0, sizeof *o);
    o->temp_slot = -1;
}
