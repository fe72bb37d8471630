/*
 * gz.c -- gzip (and zlib) streams inflated from memory with exact sizes.
 *
 * A reader knows from its header how many bytes the stream must give, so it
 * allocates exactly that, inflates into it, and then checks that the stream
 * ends there: a corrupt, short or long stream is an error, never a partial
 * volume.  Concatenated gzip members (as `cat a.gz b.gz` or pigz make) are
 * one stream, as gzip(1) reads them.  zlib's counters are 32-bit, so input
 * and output are fed in chunks.
 */
#include "reader.h"

#include <limits.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

int cli_is_gzip(cli_bytes in)
{
    return in.size >= 2 && in.data[0] == 0x1f && in.data[1] == 0x8b;
}

typedef struct gz_reader {
    z_stream z;
    const uint8_t *next;    /* input not yet given to zlib */
    size_t left;
    int ended;              /* the last member ended */
} gz_reader;

static int gz_open(gz_reader *r, cli_bytes in, char *err, size_t errsize)
{
    memset(r, 0, sizeof *r);
    r->next = in.data;
    r->left = in.size;
    /* 15 + 32: a gzip or zlib header, detected. */
    if (inflateInit2(&r->z, 15 + 32) != Z_OK)
        return cli_set_err(err, errsize, "gzip: cannot start zlib");
    return 0;
}

static void gz_close(gz_reader *r) { inflateEnd(&r->z); }

/* Inflates up to n bytes into buf; *got is how many came (< n only at the
 * end of the stream). */
static int gz_read(gz_reader *r, uint8_t *buf, size_t n, size_t *got,
                   char *err, size_t errsize)
{
    size_t done = 0;
    while (done < n && !r->ended) {
        if (r->z.avail_in == 0 && r->left > 0) {
            size_t chunk = r->left < (size_t)1 << 30 ? r->left : (size_t)1 << 30;
            r->z.next_in = (Bytef *)(uintptr_t)r->next;
            r->z.avail_in = (uInt)chunk;
            r->next += chunk;
            r->left -= chunk;
        }
        size_t want = n - done < (size_t)1 << 30 ? n - done : (size_t)1 << 30;
        r->z.next_out = buf + done;
        r->z.avail_out = (uInt)want;
        int rc = inflate(&r->z, Z_NO_FLUSH);
        done += want - r->z.avail_out;
        if (rc == Z_STREAM_END) {
            /* Another member follows?  Then go on with it; anything else
             * after the end (padding) is ignored, as gzip(1) does. */
            const uint8_t *rest = r->z.next_in;
            size_t rest_n = r->z.avail_in + r->left;
            if (rest_n >= 2 && rest[0] == 0x1f && rest[1] == 0x8b) {
                if (inflateReset(&r->z) != Z_OK)
                    return cli_set_err(err, errsize, "gzip: cannot restart zlib");
                continue;
            }
            r->ended = 1;
            break;
        }
        if (rc == Z_BUF_ERROR && r->z.avail_in == 0 && r->left == 0)
            return cli_set_err(err, errsize,
                               "gzip: stream truncated (ends without its trailer)");
        if (rc != Z_OK && rc != Z_BUF_ERROR)
            return cli_set_err(err, errsize, "gzip: corrupt data (%s)",
                               r->z.msg ? r->z.msg : "zlib error");
    }
    *got = done;
    return 0;
}

int cli_gunzip_prefix(cli_bytes in, uint8_t *buf, size_t size, size_t *got,
                      char *err, size_t errsize)
{
    gz_reader r;
    if (gz_open(&r, in, err, errsize)) return -1;
    int rc = gz_read(&r, buf, size, got, err, errsize);
    gz_close(&r);
    return rc;
}

int cli_gunzip_into(cli_bytes in, uint64_t skip, uint8_t *buf, uint64_t size,
                    char *err, size_t errsize)
{
    if (size > SIZE_MAX)
        return cli_set_err(err, errsize, "gzip: %llu bytes do not fit in memory",
                           (unsigned long long)size);
    gz_reader r;
    if (gz_open(&r, in, err, errsize)) return -1;
    uint8_t scratch[4096];
    uint64_t skipped = 0;
    while (skipped < skip) {
        size_t want = skip - skipped < sizeof scratch ? (size_t)(skip - skipped)
                                                      : sizeof scratch;
        size_t got;
        if (gz_read(&r, scratch, want, &got, err, errsize)) goto fail;
        skipped += got;
        if (got < want) {
            cli_set_err(err, errsize,
                        "gzip: stream ends after %llu bytes, before the data "
                        "at byte %llu", (unsigned long long)skipped,
                        (unsigned long long)skip);
            goto fail;
        }
    }
    size_t got;
    if (gz_read(&r, buf, (size_t)size, &got, err, errsize)) goto fail;
    if (got < size) {
        cli_set_err(err, errsize,
                    "gzip: stream gives %zu bytes of data, %llu declared", got,
                    (unsigned long long)size);
        goto fail;
    }
    size_t extra;
    if (gz_read(&r, scratch, 1, &extra, err, errsize)) goto fail;
    if (extra > 0) {
        cli_set_err(err, errsize,
                    "gzip: stream holds more than the %llu declared bytes",
                    (unsigned long long)size);
        goto fail;
    }
    gz_close(&r);
    return 0;
fail:
    gz_close(&r);
    return -1;
}

int cli_gunzip_exact(cli_bytes in, uint64_t skip, uint64_t size, uint8_t **out,
                     char *err, size_t errsize)
{
    *out = NULL;
    if (size > SIZE_MAX)
        return cli_set_err(err, errsize, "gzip: %llu bytes do not fit in memory",
                           (unsigned long long)size);
    uint8_t *buf = malloc(size ? (size_t)size : 1);
    if (!buf)
        return cli_set_err(err, errsize, "gzip: out of memory for %llu bytes",
                           (unsigned long long)size);
    if (cli_gunzip_into(in, skip, buf, size, err, errsize)) {
        free(buf);
        return -1;
    }
    *out = buf;
    return 0;
}
