/*
 * compat_0_3.c -- segcast_settings_default @SEGCAST_0.3, which programs
 * built against the 0.3 header bind to (lib/segcast.map).
 *
 * 0.4 appended the tolerance to segcast_settings; a 0.3 program's struct
 * ends at clip_planes, so its segcast_settings_default must write no byte
 * past that (the current one writes the whole 0.4 struct).  segcast_render
 * and segcast_composite need no such entry: they read the caller's
 * settings by its size field, with the defaults for what a 0.3 struct
 * lacks (settings.c), and segcast_stats is written up to its size.
 */
#include "internal.h"

#include <stddef.h>
#include <string.h>

#define SC_COMPAT_0_3(internal, public) \
    __asm__(".symver " #internal ", " #public "@SEGCAST_0.3")
SC_COMPAT_0_3(sc_settings_default_0_3, segcast_settings_default);

/* The 0.3 struct: up to its last field, clip_planes (then padded to the
 * struct's alignment, as the 0.3 compiler did). */
#define SC_SETTINGS_END_0_3 \
    (offsetof(segcast_settings, clip_planes) + sizeof(((segcast_settings *)0)->clip_planes))
#define SC_SETTINGS_SIZE_0_3 \
    ((SC_SETTINGS_END_0_3 + sizeof(double) - 1) / sizeof(double) * sizeof(double))

SEGCAST_API void sc_settings_default_0_3(void *settings);

void sc_settings_default_0_3(void *settings)
{
    if (!settings) return;
    segcast_settings full;
    segcast_settings_default(&full);
    full.size = SC_SETTINGS_SIZE_0_3;
    memcpy(settings, &full, SC_SETTINGS_SIZE_0_3);
}
