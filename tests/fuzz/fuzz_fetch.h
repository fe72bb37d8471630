/* fuzz_fetch.h -- the data-file fetcher of the fuzz targets: every detached
 * file (a NRRD data file, a NIfTI .img) is a second copy of the input, so
 * that those paths are fuzzed too. */
#ifndef SEGCAST_FUZZ_FETCH_H
#define SEGCAST_FUZZ_FETCH_H

#include "reader.h"

static int fetch_self(void *user, const char *name, cli_bytes *out,
                      void **handle, char *err, size_t errsize)
{
    (void)name;
    (void)err;
    (void)errsize;
    *out = *(const cli_bytes *)user;
    *handle = NULL;
    return 0;
}

#endif
