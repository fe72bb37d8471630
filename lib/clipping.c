/*
 * clipping.c -- the clipping planes of one render (segcast.h, "Clipping
 * planes"), moved from world coordinates into the volume's index frame, in
 * which lib/kernel/clip.h cuts each ray's lattice span.
 */
#include "internal.h"

#include <math.h>

void sc_clipping_setup(const segcast_volume *v, const segcast_settings *s, sc_clip *clip)
{
    clip->count = s->clip_plane_count;
    for (uint32_t i = 0; i < clip->count; i++) {
        const double *plane = s->clip_planes[i];
        /* Local frame l = D^T (w - o) (segcast.h, "World coordinates"):
         * the point moves, the normal turns. */
        double p[3], n[3], len2 = 0.0;
        for (int a = 0; a < 3; a++) {
            p[a] = n[a] = 0.0;
            for (int r = 0; r < 3; r++) {
                p[a] += v->direction[3 * r + a] * (plane[r] - v->origin[r]);
                n[a] += v->direction[3 * r + a] * plane[3 + r];
            }
            len2 += n[a] * n[a];
        }
        /* Index coordinates x = l / spacing: n . (l - p) >= 0 is
         * (n * spacing) . x >= n . p.  len2 > 0: validated (settings.c). */
        double inv = 1.0 / sqrt(len2), offset = 0.0;
        for (int a = 0; a < 3; a++) {
            n[a] *= inv;
            clip->normal[i][a] = n[a] * v->spacing[a];
            offset += n[a] * p[a];
        }
        clip->offset[i] = offset;
    }
}
