/* golden_scene.h -- the volume of the golden scenes (test_determinism.c),
 * also rendered by test_orientation.c: NX x NY x NZ uint8 voxels made from
 * integers only (the same bits on every machine), a ball with a shell at
 * 118 and a texture that shows any misplaced sample; and the FNV-1a 64-bit
 * checksum that tests/golden/CHECKSUMS lists. */
#ifndef SEGCAST_TEST_GOLDEN_SCENE_H
#define SEGCAST_TEST_GOLDEN_SCENE_H

#include <stddef.h>
#include <stdint.h>

enum { NX = 24, NY = 20, NZ = 18 };

static void make_voxels(uint8_t *v)
{
    for (int k = 0; k < NZ; k++)
        for (int j = 0; j < NY; j++)
            for (int i = 0; i < NX; i++) {
                int x = 2 * i - NX, y = 2 * j - NY, z = 2 * k - NZ;
                int r2 = x * x + y * y + z * z;
                int value = 255 - r2 * 255 / 420;
                if (value < 0) value = 0;
                if (r2 > 150 && r2 < 230) value = 118;
                value += ((i ^ (2 * j) ^ k) & 7) * 3;
                v[i + NX * (j + NY * k)] = (uint8_t)(value > 255 ? 255 : value);
            }
}

static uint64_t fnv1a64(const void *data, size_t bytes)
{
    const unsigned char *p = data;
    uint64_t h = 0xcbf29ce484222325u;
    for (size_t i = 0; i < bytes; i++) {
        h ^= p[i];
        h *= 0x100000001b3u;
    }
    return h;
}

#endif
