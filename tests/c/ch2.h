/* ch2.h -- the C tests' reader of the real MRI volume (Debian's
 * mricron-data): /usr/share/mricron/templates/ch2.nii.gz, NIfTI-1 with a
 * 348-byte header (sizeof_hdr int32 at 0, dims int16[8] at 40, datatype
 * int16 at 70, pixdim float[8] at 76, vox_offset float at 108) and uint8
 * voxels from vox_offset.  Only what ch2 is: little-endian uint8 3D.  The
 * tool's full reader is tools/segcast/nifti.c; this one keeps the library
 * tests independent of it.  Link with -lz. */
#ifndef SEGCAST_TEST_CH2_H
#define SEGCAST_TEST_CH2_H

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

#define CH2_PATH "/usr/share/mricron/templates/ch2.nii.gz"

/* The voxels (malloc'd, x fastest) with dims and spacing, or NULL with the
 * reason in why. */
static uint8_t *ch2_load(size_t dims[3], double spacing[3], char *why, size_t why_size)
{
    gzFile f = gzopen(CH2_PATH, "rb");
    if (!f) {
        snprintf(why, why_size, "%s: cannot open (Debian package mricron-data)", CH2_PATH);
        return NULL;
    }
    unsigned char header[348];
    uint8_t *voxels = NULL;
    if (gzread(f, header, sizeof header) != (int)sizeof header) {
        snprintf(why, why_size, "%s: short header", CH2_PATH);
        goto done;
    }
    int32_t sizeof_hdr;
    int16_t dim[8], datatype;
    float pixdim[8], vox_offset;
    memcpy(&sizeof_hdr, header, sizeof sizeof_hdr);
    memcpy(dim, header + 40, sizeof dim);
    memcpy(&datatype, header + 70, sizeof datatype);
    memcpy(pixdim, header + 76, sizeof pixdim);
    memcpy(&vox_offset, header + 108, sizeof vox_offset);
    if (sizeof_hdr != 348 || dim[0] < 3 || dim[1] < 2 || dim[2] < 2 || dim[3] < 2 ||
        datatype != 2 || !(vox_offset >= 348.0f) || vox_offset > 65536.0f) {
        snprintf(why, why_size, "%s: not a little-endian uint8 3D NIfTI-1 file", CH2_PATH);
        goto done;
    }
    for (int a = 0; a < 3; a++) {
        dims[a] = (size_t)dim[a + 1];
        spacing[a] = pixdim[a + 1] > 0.0f ? (double)pixdim[a + 1] : 1.0;
    }
    size_t count = dims[0] * dims[1] * dims[2];
    voxels = malloc(count);
    if (!voxels || gzseek(f, (z_off_t)vox_offset, SEEK_SET) < 0 ||
        gzread(f, voxels, (unsigned)count) != (int)count) {
        snprintf(why, why_size, "%s: cannot read %zu voxels", CH2_PATH, count);
        free(voxels);
        voxels = NULL;
    }
done:
    gzclose(f);
    return voxels;
}

#endif
