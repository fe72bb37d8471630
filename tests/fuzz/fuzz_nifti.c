/* fuzz_nifti.c -- libFuzzer entry point for the NIfTI-1/NIfTI-2 reader
 * (.nii, .nii.gz, and .hdr pairs, whose .img is fetched from a second copy
 * of the input) and the raw reader on the same bytes. */
#include "fuzz_fetch.h"
#include "reader.h"

#include <stddef.h>
#include <stdint.h>

static void touch(const cli_volume_data *v)
{
    size_t n = v->dims[0] * v->dims[1] * v->dims[2] * cli_dtype_size(v->type);
    volatile uint8_t sum = 0;
    for (size_t i = 0; i < n; i++) sum += ((const uint8_t *)v->voxels)[i];
    (void)sum;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    cli_bytes in = {data, size};
    cli_read_opts opts = {0};
    opts.max_bytes = (uint64_t)1 << 24;
    opts.name = "fuzz.hdr";
    opts.fetch = fetch_self;
    opts.fetch_user = &in;
    cli_volume_data v;
    if (cli_read_nifti(in, &opts, &v, NULL, 0) == 0) {
        touch(&v);
        cli_volume_data_free(&v);
    }
    /* Raw: dims from the first bytes, so sizes vary with the input. */
    if (size >= 4) {
        opts.raw_dims[0] = 1 + data[0] % 16;
        opts.raw_dims[1] = 1 + data[1] % 16;
        opts.raw_dims[2] = 1 + data[2] % 16;
        opts.raw_type = (cli_stype)(1 + data[3] % 10);
        opts.raw_big_endian = data[3] >> 7;
        opts.raw_offset = data[3] >> 4;
        opts.raw_spacing[0] = opts.raw_spacing[1] = opts.raw_spacing[2] = 1.0;
        if (cli_read_raw(in, &opts, &v, NULL, 0) == 0) {
            touch(&v);
            cli_volume_data_free(&v);
        }
    }
    return 0;
}
