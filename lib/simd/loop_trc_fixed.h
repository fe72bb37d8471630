/*
 * loop_trc_fixed.h -- the TRC and fixed SRC loops (eq. 2; eq. 7-9 with one
 * sample per segment).
 *
 * Part of the SIMD ray caster (render_kernel.h, which includes it once per
 * ISA after the ISA file defined the vector types and primitives).
 */

/* The inner loop of render_trc_fixed: steps the packet until a lane has
 * an event; returns the events and adds the work to *cnt.  `mask`
 * (uses_brick_mask, a constant where it is inlined): empty points are
 * masked instead of events.  `sh` (NULL or not where it is inlined): the
 * visible samples are shaded (lanes_shade.h) with the rays' vectors sr. */
SC_INLINE unsigned trc_fixed_steps(packet *p, lanes *L, const vol_access *va,
                                   const classifier *cl, const brick_access *ba,
                                   int fixed, uint32_t n, int mask, const shader *sh,
                                   const shade_rays *sr, sc_counters *cnt)
{
    const vf stride = vf_set1((float)n), one = vf_set1(1.0f);
    const vf early_stop = vf_set1(L->early_stop);
    const unsigned live_bits = L->live;
    const vm live = m_from_bits(live_bits);
    /* Masked points, per lane (exact in float: at most 2^24 per loop), and
     * how many lane-steps they were. */
    vf skipped = vf_zero();
    uint64_t steps = 0, empty_steps = 0;
    unsigned events;
    brick_box box;
    SC_UNROLL
    for (int a = 0; a < 3; a++) {
        box.lo[a] = vf_load(L->box_lo[a]);
        box.hi[a] = vf_load(L->box_hi[a]);
    }
    for (;;) {
        vf s[3];
        packet_position(p, s);
        cells c;
        cells_at(va, p->anchor, s, &c);
        vf len = fixed ? vf_min(stride, vf_sub(p->jend, p->j)) : one;
        if (ba) {
            if (mask) {
                unsigned empty = empty_bits(ba, &c) & live_bits;
                empty_steps += popcount(empty);
                skipped = vf_add(skipped, vf_blend(m_from_bits(empty), len, vf_zero()));
            } else if (fixed || (brick_box_left(&box, &c) & live_bits)) {
                /* Fixed SRC steps n points at a time, out of its box
                 * too often for the box to pay (measured at n = 3):
                 * it reads the table at every step. */
                vi index = brick_index(ba, &c);
                unsigned empty = vi_nonzero_bits(gather_bytes(ba->empty, index)) & live_bits;
                if (empty) {
                    /* Lanes in empty space leave before they sample. */
                    events = empty;
                    break;
                }
                if (!fixed) brick_box_set(&box, ba, &c, index);
            }
        }
        vf v = sample_cells(va, &c);
        vf rgb[3];
        vf alpha = classify(cl, v, rgb);
        if (sh) alpha = shade_points(sh, sr, va, p, rgb, alpha, live_bits, cnt);
        vf sa = fixed ? segment_alpha(alpha, len, n) : alpha;
        packet_over(p, sa, rgb);
        p->j = vf_add(p->j, stride);
        steps++;
        events = m_bits(m_and(live, m_or(vf_ge(p->a, early_stop), vf_gt(p->j, p->jstop))));
        if (events) break;
    }
    SC_UNROLL
    for (int a = 0; a < 3; a++) {
        vf_store(L->box_lo[a], box.lo[a]);
        vf_store(L->box_hi[a], box.hi[a]);
    }
    uint64_t work = steps * popcount(live_bits) - empty_steps;
    cnt->samples += work;
    cnt->tf_lookups += work;
    cnt->composites += work;
    if (empty_steps) {
        float sk[SC_W];
        vf_store(sk, skipped);
        for (int l = 0; l < SC_W; l++) cnt->skipped_samples += (uint64_t)sk[l];
    }
    return events;
}

/* TRC (eq. 2) and fixed SRC (eq. 7-9 with W(alpha, len), one sample per
 * segment of n, at the lattice starts j n after the first segment, which
 * lane_refill composites): the same loop with a stride. */
static void render_trc_fixed(const sc_render_job *job, uint32_t x0, uint32_t y0,
                             uint32_t x1, uint32_t y1, sc_counters *cnt)
{
    const int fixed = job->params.method == SEGCAST_SRC_FIXED;
    const uint32_t n = fixed ? job->params.fixed_length : 1;
    vol_access va;
    vol_access_init(&va, job->volume);
    classifier cl;
    classifier_init(&cl, &job->table, job->volume);
    brick_access bricks;
    const brick_access *ba = brick_access_init(&bricks, job);
    shader shading;
    const shader *sh = shader_init(&shading, job);
    lanes L;
    pixel_queue q;
    lanes_start(job, &L, &q, x0, y0, x1, y1, 0, cnt);
    while (L.live) {
        packet p;
        packet_load(&p, &L);
        unsigned events;
        if (sh) {
            shade_rays sr;
            shade_rays_init(sh, p.d, &sr);
            events = L.mask_empty
                         ? trc_fixed_steps(&p, &L, &va, &cl, ba, fixed, n, 1, sh, &sr, cnt)
                         : trc_fixed_steps(&p, &L, &va, &cl, ba, fixed, n, 0, sh, &sr, cnt);
        } else {
            events = L.mask_empty
                         ? trc_fixed_steps(&p, &L, &va, &cl, ba, fixed, n, 1, NULL, NULL, cnt)
                         : trc_fixed_steps(&p, &L, &va, &cl, ba, fixed, n, 0, NULL, NULL, cnt);
        }
        packet_store(&p, &L);
        for (; events; events &= events - 1)
            lane_event(job, &L, __builtin_ctz(events), &q, cnt);
    }
}

