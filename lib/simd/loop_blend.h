/*
 * loop_blend.h -- the maximum, minimum and average intensity projections
 * (segcast.h, "Blend modes"; kernel/blend.h's sc_reduce) in float lanes:
 * TRC's and fixed SRC's loop here, adaptive SRC's segments reduced by
 * render_src_blocks (loop_src_blocks.h) with the same lane functions.
 *
 * Part of the SIMD ray caster (render_kernel.h, which includes it once per
 * ISA after the ISA file defined the vector types and primitives).
 *
 * Each lane keeps its ray's sc_reduce in lanes.reduced and lanes.weight
 * (doubles, as the scalar renderer's): the running maximum or minimum (a
 * float sample, so exact), or for the average a compensated (Kahan) float
 * sum (reduced, with its compensation in lanes.comp) and the count of
 * samples, which each loop adds as an integer (at most the 2^22 steps of
 * one anchor: exact).  A segment of n samples (fixed and adaptive SRC)
 * counts its representative n times, as sc_reduce_push: n v into the sum,
 * n into the count.  The sum is carried in float across loops, so that
 * its roundings do not depend on where the loops end (on the neighbour
 * lanes' events): images stay bit-identical across tiles.  NaN samples
 * are ignored.  The ray's end classifies the reduced value (lane_output,
 * sc_ray_finish).
 *
 * Skipping (MIP, MinIP with job->range_grid, as the scalar renderer's
 * scalar_projection): a lane whose point lies in a brick whose maximum is
 * at most its running maximum (MinIP: minimum at least its running
 * minimum) does not need that sample, which cannot change the result: the
 * brick's widened range bounds every float sample of its cells
 * (range_brick).  The test is made per point against the current extreme
 * (the scalar renderer decides per brick at its entry, so it skips a
 * little less), and the 8-voxel gather of a step is made only when some
 * live lane needs its sample.  A lane's decision depends on its own ray
 * alone, and a sample taken for a neighbour cannot change a skipping
 * lane's extreme, so the image is bit for bit the one without skipping,
 * whatever the tiles; the skipped points count in stats.skipped_samples.
 * The average takes every point.
 */

/* The lanes' reductions between loops and in them.  MIP, MinIP: red the
 * extreme so far and seen whether there is one; average: red the sum,
 * comp its compensation and seen the count of this loop. */
typedef struct reduction {
    vf red, seen, comp;
} reduction;

static inline void reduction_load(const lanes *L, int blend, reduction *r)
{
    float red_l[SC_W], seen_l[SC_W];
    for (int l = 0; l < SC_W; l++) {
        red_l[l] = (float)L->reduced[l];
        seen_l[l] = blend == SC_BLEND_AVERAGE || L->weight[l] == 0.0 ? 0.0f : 1.0f;
    }
    r->red = vf_load(red_l);
    r->seen = vf_load(seen_l);
    r->comp = vf_load(L->comp);
}

static inline void reduction_store(lanes *L, int blend, const reduction *r)
{
    float red_l[SC_W], seen_l[SC_W];
    vf_store(red_l, r->red);
    vf_store(seen_l, r->seen);
    vf_store(L->comp, r->comp);
    for (int l = 0; l < SC_W; l++) {
        if (!(L->live >> l & 1u)) continue;
        if (blend == SC_BLEND_AVERAGE) {
            L->reduced[l] = (double)red_l[l];
            L->weight[l] += (double)seen_l[l];
        } else if (seen_l[l] > 0.0f) {
            L->reduced[l] = (double)red_l[l];
            L->weight[l] = 1.0;
        }
    }
}

/* sc_reduce_push in the lanes of `take`: value v counted n times, NaN
 * ignored.  The average's compensated sum steps only in those lanes (with
 * 0 for NaN), so a lane's bits depend on its own values alone. */
SC_INLINE void reduction_push(reduction *r, int blend, vm take, vf v, vf n)
{
    const vf one = vf_set1(1.0f), zero = vf_zero();
    const vm number = m_andnot(vf_isnan(v), take);
    if (blend == SC_BLEND_AVERAGE) {
        const vf y = vf_sub(vf_blend(number, vf_mul(n, v), zero), r->comp);
        const vf t = vf_add(r->red, y);
        r->comp = vf_blend(take, vf_sub(vf_sub(t, r->red), y), r->comp);
        r->red = vf_blend(take, t, r->red);
        r->seen = vf_add(r->seen, vf_blend(number, n, zero));
    } else {
        const vm better = blend == SC_BLEND_MIP ? vf_gt(v, r->red) : vf_lt(v, r->red);
        r->red = vf_blend(m_and(number, m_or(vf_lt(r->seen, one), better)), v, r->red);
        r->seen = vf_blend(number, one, r->seen);
    }
}

/* The inner loop of render_blend: steps the packet (fixed SRC: its
 * segment starts, n apart) until a lane passes its stop step; `blend`
 * (SC_BLEND_*), fixed and whether ra (MIP, MinIP: the range grid) skips,
 * constants where it is inlined. */
SC_INLINE unsigned blend_steps(packet *p, lanes *L, const vol_access *va, int blend,
                               int fixed, uint32_t n, const range_access *ra, sc_counters *cnt)
{
    const vf one = vf_set1(1.0f), zero = vf_zero(), stride = vf_set1((float)n);
    const unsigned live_bits = L->live;
    const vm live = m_from_bits(live_bits);
    reduction r;
    reduction_load(L, blend, &r);
    uint64_t steps = 0;
    unsigned events;
    /* Skipping: each lane's brick (lo = hi: none yet), the bound of its
     * samples that could change the extreme (MIP: their maximum), and the
     * points skipped per lane (exact in float: at most 2^22 per loop). */
    brick_box box;
    SC_UNROLL
    for (int a = 0; a < 3; a++) box.lo[a] = box.hi[a] = zero;
    vf bound = zero, skipped = zero;
    for (;;) {
        vf s[3];
        cells c;
        packet_position(p, s);
        cells_at(va, p->anchor, s, &c);
        unsigned take = live_bits;
        if (ra) {
            if (brick_box_left(&box, &c) & live_bits) {
                vf lo, hi;
                range_brick(ra, &c, &box, &lo, &hi);
                bound = blend == SC_BLEND_MIP ? hi : lo;
            }
            /* sc_reduce_can_change, per point. */
            const vm can = m_or(vf_lt(r.seen, one), blend == SC_BLEND_MIP
                                                        ? vf_gt(bound, r.red)
                                                        : vf_lt(bound, r.red));
            const vm skip = m_andnot(can, live);
            skipped = vf_add(skipped, vf_blend(skip, one, zero));
            take &= ~m_bits(skip);
        }
        /* A sample taken for a neighbour cannot change a skipping lane's
         * extreme: every live lane takes it. */
        if (take)
            reduction_push(&r, blend, live, sample_cells(va, &c),
                           point_length(p, stride, fixed, 0));
        p->j = vf_add(p->j, stride);
        steps++;
        events = m_bits(m_and(live, vf_gt(p->j, p->jstop)));
        if (events) break;
    }
    reduction_store(L, blend, &r);
    uint64_t work = steps * popcount(live_bits);
    if (ra) {
        float sk[SC_W];
        vf_store(sk, skipped);
        for (int l = 0; l < SC_W; l++) {
            cnt->skipped_samples += (uint64_t)sk[l];
            work -= (uint64_t)sk[l];
        }
    }
    cnt->samples += work;
    cnt->composites += work;
    return events;
}

/* TRC and fixed SRC with blend MIP, MINIP or AVERAGE (fixed SRC's first
 * segment reduced by lane_refill, in double). */
static void render_blend(const sc_render_job *job, uint32_t x0, uint32_t y0, uint32_t x1,
                         uint32_t y1, sc_counters *cnt)
{
    const int blend = (int)job->params.blend;
    const int fixed = job->params.method == SEGCAST_SRC_FIXED;
    const uint32_t n = fixed ? job->params.fixed_length : 1;
    vol_access va;
    vol_access_init(&va, job->volume);
    range_access ranges;
    const range_access *ra = range_access_init(&ranges, job);
    lanes L;
    pixel_queue q;
    lanes_start(job, &L, &q, x0, y0, x1, y1, 0, cnt);
    while (L.live) {
        packet p;
        packet_load(&p, &L);
        unsigned events;
        /* The range grid is TRC's (render.c). */
        if (fixed)
            events = blend == SC_BLEND_AVERAGE
                         ? blend_steps(&p, &L, &va, SC_BLEND_AVERAGE, 1, n, NULL, cnt)
                     : blend == SC_BLEND_MIP
                         ? blend_steps(&p, &L, &va, SC_BLEND_MIP, 1, n, NULL, cnt)
                         : blend_steps(&p, &L, &va, SC_BLEND_MINIP, 1, n, NULL, cnt);
        else if (blend == SC_BLEND_AVERAGE)
            events = blend_steps(&p, &L, &va, blend, 0, 1, NULL, cnt);
        else if (blend == SC_BLEND_MIP)
            events = ra ? blend_steps(&p, &L, &va, SC_BLEND_MIP, 0, 1, ra, cnt)
                        : blend_steps(&p, &L, &va, SC_BLEND_MIP, 0, 1, NULL, cnt);
        else
            events = ra ? blend_steps(&p, &L, &va, SC_BLEND_MINIP, 0, 1, ra, cnt)
                        : blend_steps(&p, &L, &va, SC_BLEND_MINIP, 0, 1, NULL, cnt);
        packet_store(&p, &L);
        for (; events; events &= events - 1)
            lane_event(job, &L, __builtin_ctz(events), &q, cnt);
    }
}
