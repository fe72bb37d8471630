/* fuzz_nrrd.c -- libFuzzer entry point for the NRRD reader (attached data;
 * a detached header's data file is fetched from a second copy of the input
 * so that that path is fuzzed too).  The voxel limit is kept small so that
 * declared sizes cannot exhaust the fuzzer's memory. */
#include "fuzz_fetch.h"
#include "reader.h"

#include <stddef.h>
#include <stdint.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    cli_bytes in = {data, size};
    cli_read_opts opts = {0};
    opts.max_bytes = (uint64_t)1 << 24;
    opts.fetch = fetch_self;
    opts.fetch_user = &in;
    cli_volume_data v;
    if (cli_read_nrrd(in, &opts, &v, NULL, 0) == 0) {
        /* Touch every voxel: a short buffer shows up under ASan. */
        size_t n = v.dims[0] * v.dims[1] * v.dims[2] * cli_dtype_size(v.type);
        volatile uint8_t sum = 0;
        for (size_t i = 0; i < n; i++) sum += ((const uint8_t *)v.voxels)[i];
        (void)sum;
        cli_volume_data_free(&v);
    }
    (void)cli_sniff_format(in);
    return 0;
}
