/*
 * loop_blend.h -- TRC's maximum, minimum and average intensity projections
 * (segcast.h, "Blend modes"; kernel/blend.h's sc_reduce) in float lanes.
 *
 * Part of the SIMD ray caster (render_kernel.h, which includes it once per
 * ISA after the ISA file defined the vector types and primitives).
 *
 * Each lane keeps its ray's sc_reduce in lanes.reduced and lanes.weight
 * (doubles, as the scalar renderer's): the running maximum or minimum (a
 * float sample, so exact), or for the average a compensated (Kahan) float
 * sum (reduced, with its compensation in lanes.comp) and the count of
 * samples, which each loop adds as an integer (at most the 2^22 steps of
 * one anchor: exact).  The sum is carried in float across loops, so that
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

/* The inner loop of render_blend: steps the packet until a lane passes
 * its stop step; `blend` (SC_BLEND_*) and whether ra (MIP, MinIP: the
 * range grid) skips, constants where it is inlined. */
SC_INLINE unsigned blend_steps(packet *p, lanes *L, const vol_access *va, int blend,
                               const range_access *ra, sc_counters *cnt)
{
    const vf one = vf_set1(1.0f), zero = vf_zero();
    const unsigned live_bits = L->live;
    const vm live = m_from_bits(live_bits);
    float red_l[SC_W], seen_l[SC_W];
    for (int l = 0; l < SC_W; l++) {
        red_l[l] = (float)L->reduced[l];
        seen_l[l] = blend == SC_BLEND_AVERAGE || L->weight[l] == 0.0 ? 0.0f : 1.0f;
    }
    /* MIP, MinIP: the extreme so far and whether there is one; average:
     * the sum, its compensation and the count of this loop. */
    vf red = vf_load(red_l), seen = vf_load(seen_l), comp = vf_load(L->comp);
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
            const vm can = m_or(vf_lt(seen, one), blend == SC_BLEND_MIP ? vf_gt(bound, red)
                                                                         : vf_lt(bound, red));
            const vm skip = m_andnot(can, live);
            skipped = vf_add(skipped, vf_blend(skip, one, zero));
            take &= ~m_bits(skip);
        }
        if (take) {
            const vf v = sample_cells(va, &c);
            const vm number = m_not(vf_isnan(v));
            if (blend == SC_BLEND_AVERAGE) {
                const vf y = vf_sub(vf_blend(number, v, zero), comp);
                const vf t = vf_add(red, y);
                comp = vf_sub(vf_sub(t, red), y);
                red = t;
                seen = vf_add(seen, vf_blend(number, one, zero));
            } else {
                const vm better = blend == SC_BLEND_MIP ? vf_gt(v, red) : vf_lt(v, red);
                red = vf_blend(m_and(number, m_or(vf_lt(seen, one), better)), v, red);
                seen = vf_blend(number, one, seen);
            }
        }
        p->j = vf_add(p->j, one);
        steps++;
        events = m_bits(m_and(live, vf_gt(p->j, p->jstop)));
        if (events) break;
    }
    vf_store(red_l, red);
    vf_store(seen_l, seen);
    vf_store(L->comp, comp);
    for (int l = 0; l < SC_W; l++) {
        if (!(live_bits >> l & 1u)) continue;
        if (blend == SC_BLEND_AVERAGE) {
            L->reduced[l] = (double)red_l[l];
            L->weight[l] += (double)seen_l[l];
        } else if (seen_l[l] > 0.0f) {
            L->reduced[l] = (double)red_l[l];
            L->weight[l] = 1.0;
        }
    }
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

/* TRC with blend MIP, MINIP or AVERAGE (settings.c sends the other
 * methods' projections to the scalar renderer). */
static void render_blend(const sc_render_job *job, uint32_t x0, uint32_t y0, uint32_t x1,
                         uint32_t y1, sc_counters *cnt)
{
    const int blend = (int)job->params.blend;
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
        if (blend == SC_BLEND_AVERAGE) events = blend_steps(&p, &L, &va, blend, NULL, cnt);
        else if (blend == SC_BLEND_MIP)
            events = ra ? blend_steps(&p, &L, &va, SC_BLEND_MIP, ra, cnt)
                        : blend_steps(&p, &L, &va, SC_BLEND_MIP, NULL, cnt);
        else
            events = ra ? blend_steps(&p, &L, &va, SC_BLEND_MINIP, ra, cnt)
                        : blend_steps(&p, &L, &va, SC_BLEND_MINIP, NULL, cnt);
        packet_store(&p, &L);
        for (; events; events &= events - 1)
            lane_event(job, &L, __builtin_ctz(events), &q, cnt);
    }
}
