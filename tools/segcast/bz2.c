/*
 * bz2.c -- bzip2 streams (NRRD's "bzip2" encoding) inflated from memory
 * into a buffer of exactly the declared size, with the checks of gz.c: a
 * corrupt, short or long stream is an error.  Concatenated streams (as
 * `cat a.bz2 b.bz2` or pbzip2 make) are one stream, as bzip2(1) reads them.
 * libbz2's counters are 32-bit, so input and output are fed in chunks.
 */
#include "reader.h"

#include <bzlib.h>
#include <string.h>

#define BZ_CHUNK ((size_t)1 << 30)

typedef struct bz_reader {
    bz_stream z;
    int open;
    const uint8_t *next;    /* input not yet given to libbz2 */
    size_t left;
    int ended;
} bz_reader;

static int bz_start(bz_reader *r, char *err, size_t errsize)
{
    memset(&r->z, 0, sizeof r->z);
    if (BZ2_bzDecompressInit(&r->z, 0, 0) != BZ_OK)
        return cli_set_err(err, errsize, "bzip2: cannot start libbz2");
    r->open = 1;
    return 0;
}

/* Up to n bytes into buf; *got < n only at the end of the data. */
static int bz_read(bz_reader *r, uint8_t *buf, size_t n, size_t *got, char *err,
                   size_t errsize)
{
    size_t done = 0;
    while (done < n && !r->ended) {
        if (r->z.avail_in == 0 && r->left > 0) {
            size_t chunk = r->left < BZ_CHUNK ? r->left : BZ_CHUNK;
            r->z.next_in = (char *)(uintptr_t)r->next;
            r->z.avail_in = (unsigned)chunk;
            r->next += chunk;
            r->left -= chunk;
        }
        size_t want = n - done < BZ_CHUNK ? n - done : BZ_CHUNK;
        r->z.next_out = (char *)buf + done;
        r->z.avail_out = (unsigned)want;
        int rc = BZ2_bzDecompress(&r->z);
        size_t produced = want - r->z.avail_out;
        done += produced;
        if (rc == BZ_STREAM_END) {
            const uint8_t *rest = (const uint8_t *)r->z.next_in;
            size_t rest_n = r->z.avail_in + r->left;
            BZ2_bzDecompressEnd(&r->z);
            r->open = 0;
            if (rest_n >= 3 && memcmp(rest, "BZh", 3) == 0) {
                /* Another stream follows: go on with it. */
                r->next = rest;
                r->left = rest_n;
                if (bz_start(r, err, errsize)) return -1;
                continue;
            }
            r->ended = 1;
            break;
        }
        if (rc != BZ_OK)
            return cli_set_err(err, errsize, "bzip2: corrupt data (libbz2 error %d)",
                               rc);
        if (r->z.avail_in == 0 && r->left == 0 && produced == 0)
            return cli_set_err(err, errsize,
                               "bzip2: stream truncated (ends before its end mark)");
    }
    *got = done;
    return 0;
}

int cli_bunzip2_into(cli_bytes in, uint64_t skip, uint8_t *out, uint64_t size,
                     char *err, size_t errsize)
{
    if (size > SIZE_MAX)
        return cli_set_err(err, errsize, "bzip2: %llu bytes do not fit in memory",
                           (unsigned long long)size);
    if (in.size < 3 || memcmp(in.data, "BZh", 3) != 0)
        return cli_set_err(err, errsize, "bzip2: not a bzip2 stream");
    bz_reader r;
    memset(&r, 0, sizeof r);
    r.next = in.data;
    r.left = in.size;
    if (bz_start(&r, err, errsize)) return -1;
    int rc = -1;
    uint8_t scratch[4096];
    uint64_t skipped = 0;
    size_t got;
    while (skipped < skip) {
        size_t want = skip - skipped < sizeof scratch ? (size_t)(skip - skipped)
                                                      : sizeof scratch;
        if (bz_read(&r, scratch, want, &got, err, errsize)) goto done;
        skipped += got;
        if (got < want) {
            cli_set_err(err, errsize, "bzip2: stream ends before the data at byte %llu",
                        (unsigned long long)skip);
            goto done;
        }
    }
    if (bz_read(&r, out, (size_t)size, &got, err, errsize)) goto done;
    if (got < size) {
        cli_set_err(err, errsize, "bzip2: stream gives %zu bytes of data, %llu declared",
                    got, (unsigned long long)size);
        goto done;
    }
    if (bz_read(&r, scratch, 1, &got, err, errsize)) goto done;
    if (got > 0) {
        cli_set_err(err, errsize, "bzip2: stream holds more than the %llu declared bytes",
                    (unsigned long long)size);
        goto done;
    }
    rc = 0;
done:
    if (r.open) BZ2_bzDecompressEnd(&r.z);
    return rc;
}
