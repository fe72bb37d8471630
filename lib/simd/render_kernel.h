/*
 * render_kernel.h -- the SIMD ray caster, written once for every ISA.
 *
 * Included at the end of lib/simd/render_ISA.c after that file defined SC_W
 * (lanes), SC_FN (the name suffix of the exported functions), the vector
 * types vf (SC_W floats), vi (SC_W int32) and vm (a lane mask), and the
 * primitives used below (vf_madd, pairs_u8, ...).  Each ISA file is its own
 * translation unit, so everything here is static.
 *
 * Float lanes.  Every quantity of the inner loops is a float32 (or int32)
 * lane, so a packet is as wide as the ISA's float vector: 16 rays on
 * AVX-512, 8 on AVX2, 4 on SSE2.  The scalar renderer (double positions
 * and accumulators) stays the reference; this path agrees with it within
 * the bounds segcast.h states ("Numerics"), and is bit-identical with
 * itself across threads, tiles and runs: each ray's operations do not
 * depend on which lanes, packets or tiles its neighbours fell into.
 *
 * Positions relative to an anchor.  A float has 24 bits, so the absolute
 * position origin + (k dt) dir of a ray whose eye is 10^5 voxels away
 * would be off by 10^-2 voxel.  Instead each lane holds an anchor, a
 * lattice index k_a whose exact position p_a = origin + (k_a dt) dir is
 * computed in double (the scalar expression) and split into an integer
 * cell A = floor(p_a) and a fraction f = p_a - A in [0, 1).  The sample j
 * steps later lies at A + s with s = f + j (dt dir) in float, its cell is
 * A + floor(s) and its weight s - floor(s) (exact: Sterbenz).  The error of
 * s, per axis, is at most 2^-24 (3 + 4 |j dt dir_a|) voxel: the roundings
 * of f, of dt dir, of the product and of the sum.  The anchors of a ray
 * sit at the fixed indices k0 + m R, R lattice steps apart with
 * R |dt dir_a| <= SC_ANCHOR_REACH = 256 voxels, and a lane passes to the
 * next one by an event (in scalar code, a few ns).  So the error of every
 * position is below 2^-24 * 1027 = 6.2e-5 voxel whatever the volume, the
 * camera or the ray's length (tests/c/test_simd.c checks it on the longest
 * ray of a 1024-voxel axis seen from 10^5 voxels away), and the position
 * of lattice point k does not depend on how the lane got there: skipping
 * empty space leaves TRC and fixed SRC images bit for bit as they are
 * without it, as on the scalar path.
 *
 * Packets of rays.  A packet holds SC_W rays, one per lane, each at its own
 * lattice step j: lanes gather their voxels independently, so they need
 * not advance in lockstep.  The inner loop runs while no lane has an event
 * (the ray ends, terminates early, reaches its anchor's reach, or its next
 * sample lies in an empty brick); then, in scalar code, the lanes with an
 * event are continued (re-anchored, or empty space crossed by
 * sc_accel_next) or finished, and a finished lane takes the tile's next
 * pixel at once.  So lanes stay busy until the tile runs out of rays.
 * Rays cost little before their first sample: they are set up SC_SETUP
 * (32) at a time in vectorised double loops (ray_setup.h: sc_job_ray's
 * spans bit for bit, then each lane's direction, reach and first anchor,
 * queue_start_lanes), pixels that take no sample get the background at
 * once, and a finished ray's output comes from its lane's floats.  At
 * steps of a brick or more (TRC front to back, unshaded) rays take a few
 * points each and never settle, so the lanes take a batch's rays SC_W at
 * a time instead (lanes_take_group: vector loads, no per-ray refill) and
 * a step whose live lanes all lie in empty bricks samples nothing.
 * Empty bricks are found in accel.c's brick table, read only when a lane's
 * cell leaves the box of visible bricks around the last one it looked up
 * (brick_box: a cube of bricks or a column along the ray's axis; on
 * ch2-anterior at step 0.5, 4.3 % of the steps).  At fine steps a lane whose next point lies in one leaves the
 * loop and sc_accel_next crosses the run, whole boxes of bricks per
 * lookup; at steps of a brick or more (uses_brick_mask) it stays: the
 * point composites nothing and counts as skipped.  The float brick test
 * and accel.c's double walk may disagree on a sample within rounding of a
 * brick face: such a sample is skipped (its value is within the position
 * bound of the empty brick's range, so its opacity is 0 to within that
 * bound), so stats.samples and stats.skipped_samples can differ from the
 * scalar renderer's by such samples; their sum does not (without early
 * termination).
 *
 * Back to front (eq. 3; eq. 10 for fixed SRC) the lanes march each span
 * from k1 down to k0 (lanes.reverse): anchors at k1 - m R, steps of -dt
 * dir, the same lattice points (fixed SRC: the same segment starts) within
 * the same position bound, composited under what the lane holds, never
 * stopped early; settle_back skips empty space with accel.c's walk on the
 * mirrored span, which visits the same points bit for bit.  Fixed SRC's
 * first segment, set from k0 (fixed_lattice.h), is composited at the ray's
 * start as front to back and put over the rest at its end.
 *
 * Clipping planes cut each ray's span after the batched setup
 * (queue_clip, with kernel/clip.h's sc_clip_span as the scalar path calls
 * it), so the lanes take exactly the scalar renderer's lattice points.
 *
 * Adaptive SRC runs in packets with the sampling, the segment scan and the
 * composition decoupled (render_src_blocks): in packets that composite as
 * they scan, a classification and composition step would run whenever any
 * lane closes a segment -- on ch2-anterior (S = 3, M = 3: 1.77 samples per
 * segment) in nearly every step, masked.  Blocks composite the closed
 * segments slot by slot, on nearly full vectors.  The gain is bounded by
 * Amdahl's law: SRC keeps all of TRC's samples and 56 % of its
 * classifications on ch2-anterior.
 */
#include "compose.h"
#include "fixed_lattice.h"

#include <math.h>
#include <string.h>

#include "ray_setup.h"

/* The per-sample functions must be inlined into the loops, whatever the
 * compiler thinks of their size (and their little loops are unrolled,
 * SC_UNROLL in simd.h). */
#define SC_INLINE static inline __attribute__((always_inline))

/* The largest |j dt dir_a| (voxels) of a lane before it re-anchors: the
 * position bound above. */
#define SC_ANCHOR_REACH 256.0

#include "lanes_sample.h"
#include "lanes_bricks.h"
#include "lanes_classify.h"
#include "lanes_rays.h"
#include "lanes_shade.h"
#include "loop_trc_fixed.h"
#include "loop_blend.h"
#include "loop_src_blocks.h"
#include "loop_tolerance.h"

/* --- Exported -------------------------------------------------------------- */

void SC_FN(sc_rays_setup)(const sc_render_job *job, const uint32_t x[SC_SETUP],
                          const uint32_t y[SC_SETUP], sc_ray_span span[SC_SETUP],
                          int hit[SC_SETUP])
{
    ray_batch batch;
    rays_setup(job, x, y, hit, &batch);
    for (int l = 0; l < SC_SETUP; l++) batch_span(&batch, l, &span[l]);
}

void SC_FN(sc_render_tile)(const sc_render_job *job, uint32_t x0, uint32_t y0,
                           uint32_t x1, uint32_t y1, sc_counters *k)
{
    if (!volume_fits(job->volume)) {
        sc_render_tile_scalar(job, x0, y0, x1, y1, k);
        return;
    }
    if (job->params.blend != SC_BLEND_COMPOSITE && job->params.method != SEGCAST_SRC) {
        render_blend(job, x0, y0, x1, y1, k);
        return;
    }
    if (job->tol) { /* the tolerance mode (settings.c sets TRC) */
        render_tolerance(job, x0, y0, x1, y1, k);
        return;
    }
    switch (job->params.method) {
    case SEGCAST_TRC:
    case SEGCAST_SRC_FIXED: render_trc_fixed(job, x0, y0, x1, y1, k); break;
    case SEGCAST_SRC: render_src_blocks(job, x0, y0, x1, y1, k); break;
    }
}

/* The samples TRC takes, summed per pixel in lattice order (float), in
 * packets like the renderer: the bound of `make bench`. */
void SC_FN(sc_sample_tile)(const sc_render_job *job, uint32_t x0, uint32_t y0,
                           uint32_t x1, uint32_t y1, sc_counters *k)
{
    if (!volume_fits(job->volume)) {
        sc_sample_tile_scalar(job, x0, y0, x1, y1, k);
        return;
    }
    /* The same lanes without skipping, termination or composition. */
    sc_render_job plain = *job;
    plain.accel = NULL;
    vol_access va;
    vol_access_init(&va, job->volume);
    const vf one = vf_set1(1.0f);
    lanes L;
    pixel_queue q;
    lanes_start(&plain, &L, &q, x0, y0, x1, y1, 1, k);
    while (L.live) {
        packet p;
        packet_load(&p, &L);
        const vm live = m_from_bits(L.live);
        uint64_t steps = 0;
        unsigned events;
        for (;;) {
            vf s[3];
            packet_position(&p, s);
            p.c[0] = vf_add(p.c[0], sample(&va, p.anchor, s));
            p.j = vf_add(p.j, one);
            steps++;
            events = m_bits(m_and(live, vf_gt(p.j, p.jstop)));
            if (events) break;
        }
        packet_store(&p, &L);
        k->samples += steps * popcount(L.live);
        for (; events; events &= events - 1)
            lane_event(&plain, &L, __builtin_ctz(events), &q, k);
    }
}
