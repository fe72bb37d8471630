/*
 * compat_0_2.c -- segcast_settings_default @SEGCAST_0.2, which programs
 * built against the 0.2 header bind to (lib/segcast.map).
 *
 * 0.3 appended the shading, blend and clipping fields to segcast_settings;
 * a 0.2 program's struct ends at progress_user, so its
 * segcast_settings_default must write no byte past that (the current one
 * writes the whole current struct).  segcast_render and segcast_composite need
 * no such entry: they read the caller's settings by its size field, with
 * the defaults for what a 0.2 struct lacks (settings.c).
 */
#include "internal.h"

#include <string.h>

#define SC_COMPAT_0_2(internal, public) \
    __asm__(".symver " #internal ", " #public "@SEGCAST_0.2")
SC_COMPAT_0_2(sc_settings_default_0_2, segcast_settings_default);


SEGCAST_API void sc_settings_default_0_2(void *settings);

void sc_settings_default_0_2(void *settings)
{
    if (!settings) return;
    segcast_settings full;
    segcast_settings_default(&full);
    full.size = SC_SETTINGS_SIZE_0_2;
    memcpy(settings, &full, SC_SETTINGS_SIZE_0_2);
}
