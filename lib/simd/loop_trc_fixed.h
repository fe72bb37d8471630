/*
 * loop_trc_fixed.h -- the TRC and fixed SRC loops (eq. 2; eq. 7-9 with one
 * sample per segment).
 *
 * Part of the SIMD ray caster (render_kernel.h, which includes it once per
 * ISA after the ISA file defined the vector types and primitives).
 */

/* The length of the segment each lane's current point stands for: n
 * (stride) but at the ray's end k1 (fixed SRC), k1 + 1 - k points away
 * with k = k_a + j, or k_a - j where the lane walks back to front
 * (`under`); 1 for TRC. */
SC_INLINE vf point_length(const packet *p, vf stride, int fixed, int under)
{
    if (!fixed) return vf_set1(1.0f);
    return vf_min(stride, under ? vf_add(p->jend, p->j) : vf_sub(p->jend, p->j));
}

/* Classifies the values v of the packet's current points (cells c),
 * shades the visible ones with `sh` (NULL or not where it is inlined;
 * lanes_shade.h) and composites them (eq. 2; eq. 7-9 with W(alpha, len);
 * `under`, a constant where it is inlined: back to front, eq. 3). */
SC_INLINE void point_over(packet *p, const classifier *cl, vf v, const cells *c, vf len,
                          int fixed, uint32_t n, const shader *sh, const shade_rays *sr,
                          const vol_access *va, unsigned live, int under, sc_counters *cnt)
{
    vf rgb[3];
    vf alpha = classify(cl, v, rgb);
    if (sh) alpha = shade_points_at(sh, sr, va, p, c, rgb, alpha, live, cnt);
    const vf sa = fixed ? segment_alpha(alpha, len, n) : alpha;
    if (under) packet_under(p, sa, rgb);
    else packet_over(p, sa, rgb);
}

/* Bit l: lane l terminated or passed its stop step. */
SC_INLINE unsigned stop_events(const packet *p, vf early_stop, vm live)
{
    return m_bits(m_and(live, m_or(vf_ge(p->a, early_stop), vf_gt(p->j, p->jstop))));
}

/* The inner loop of render_trc_fixed: steps the packet until a lane has
 * an event (it terminated, passed its stop step, or its next point lies in
 * an empty brick); returns the events and adds the work to *cnt.  `mask`
 * (uses_brick_mask, a constant where it is inlined): points in empty
 * bricks are taken and masked instead of events; they composite nothing
 * and count as skipped.
 *
 * Unmasked, the loop is software pipelined: each step computes the next
 * point's cells, brick test and trilinear sample before it classifies and
 * composites the current one, so that the gathers of the next point
 * overlap the table loads and composition of this one (the two chains are
 * independent, but in the plain order the core's reorder window holds
 * little more than one step, and the step's latency, not its work, set
 * the pace: 1.2x on ch2-anterior).  Every lane takes the same points with
 * the same arithmetic as in the plain order, so images and statistics do
 * not change: the sample taken ahead is dropped when the loop ends (a lane
 * that terminated or passed its stop step is handled as such by
 * lane_event before its next point is looked at again), and the brick
 * boxes stay valid whatever cell they were set from (lanes_bricks.h).
 * Masked (steps of a brick or more), rays take a few points each and
 * events end nearly every loop: a sample taken ahead would mostly be
 * dropped, so that loop keeps the plain order. */
SC_INLINE unsigned trc_fixed_steps(packet *p, lanes *L, const vol_access *va,
                                   const classifier *cl, const brick_access *ba,
                                   int fixed, uint32_t n, int mask, const shader *sh,
                                   const shade_rays *sr, int under, sc_counters *cnt)
{
    const vf stride = vf_set1((float)n);
    const vf early_stop = vf_set1(L->early_stop);
    const unsigned live_bits = L->live;
    const vm live = m_from_bits(live_bits);
    /* Masked points, per lane (exact in float: at most 2^24 per loop), and
     * how many lane-steps they were. */
    vf skipped = vf_zero();
    uint64_t steps = 0, empty_steps = 0;
    unsigned events;
    vf s[3];
    cells c;
    if (mask) {
        for (;;) {
            packet_position(p, s);
            cells_at(va, p->anchor, s, &c);
            const vf len = point_length(p, stride, fixed, under);
            unsigned empty = empty_bits(ba, &c) & live_bits;
            empty_steps += popcount(empty);
            skipped = vf_add(skipped, vf_blend(m_from_bits(empty), len, vf_zero()));
            point_over(p, cl, sample_cells(va, &c), &c, len, fixed, n, sh, sr, va, live_bits,
                       under, cnt);
            p->j = vf_add(p->j, stride);
            steps++;
            events = stop_events(p, early_stop, live);
            if (events) break;
        }
    } else {
        brick_box box;
        SC_UNROLL
        for (int a = 0; a < 3; a++) {
            box.lo[a] = vf_load(L->box_lo[a]);
            box.hi[a] = vf_load(L->box_hi[a]);
        }
        packet_position(p, s);
        cells_at(va, p->anchor, s, &c);
        events = point_empty(ba, &box, &c, p->d, fixed, live_bits);
        if (!events) {
            vf v = sample_cells(va, &c);
            for (;;) {
                /* The current point's cells, for the shading hook (dead,
                 * and gone, without one). */
                const cells here = c;
                const vf j_next = vf_add(p->j, stride);
                SC_UNROLL
                for (int a = 0; a < 3; a++) s[a] = vf_madd(j_next, p->d[a], p->f[a]);
                cells_at(va, p->anchor, s, &c);
                const unsigned empty_next = point_empty(ba, &box, &c, p->d, fixed, live_bits);
                const vf v_next = sample_cells(va, &c);
                point_over(p, cl, v, &here, point_length(p, stride, fixed, under), fixed, n, sh,
                           sr, va, live_bits, under, cnt);
                p->j = j_next;
                steps++;
                events = stop_events(p, early_stop, live) | empty_next;
                if (events) break;
                v = v_next;
            }
        }
        SC_UNROLL
        for (int a = 0; a < 3; a++) {
            vf_store(L->box_lo[a], box.lo[a]);
            vf_store(L->box_hi[a], box.hi[a]);
        }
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

/* trc_fixed_steps in the lanes' mode (masked or not, back to front or
 * not), each a loop of its own. */
SC_INLINE unsigned trc_fixed_loop(packet *p, lanes *L, const vol_access *va,
                                  const classifier *cl, const brick_access *ba, int fixed,
                                  uint32_t n, const shader *sh, const shade_rays *sr,
                                  sc_counters *cnt)
{
    if (L->reverse)
        return L->mask_empty ? trc_fixed_steps(p, L, va, cl, ba, fixed, n, 1, sh, sr, 1, cnt)
                             : trc_fixed_steps(p, L, va, cl, ba, fixed, n, 0, sh, sr, 1, cnt);
    return L->mask_empty ? trc_fixed_steps(p, L, va, cl, ba, fixed, n, 1, sh, sr, 0, cnt)
                         : trc_fixed_steps(p, L, va, cl, ba, fixed, n, 0, sh, sr, 0, cnt);
}

/* The masked loop of trc_fixed_steps (TRC, front to back, unshaded) for a
 * group of rays (lanes_take_group): steps the lanes in *live until one
 * passed its stop step before its ray's end (a new anchor is due: those
 * lanes are returned) or none is left.  A lane whose ray ends or
 * terminates leaves *live and keeps its composition and its last point
 * (sampled again, masked, so that no lane reads outside the volume). */
SC_INLINE unsigned trc_group_steps(packet *p, unsigned *live, const vol_access *va,
                                   const classifier *cl, const brick_access *ba, vf early_stop,
                                   sc_counters *cnt)
{
    const vf one = vf_set1(1.0f);
    unsigned on = *live, anchor_events;
    uint64_t work = 0, empty_steps = 0;
    for (;;) {
        vf s[3], rgb[3];
        cells c;
        packet_position(p, s);
        cells_at(va, p->anchor, s, &c);
        const unsigned empty = empty_bits(ba, &c) & on;
        work += popcount(on);
        empty_steps += popcount(empty);
        /* Points in empty bricks composite nothing (alpha 0 exactly, see
         * uses_brick_mask): where every lane's is one, the step samples
         * nothing (on ch2-anterior at step 50, a quarter of the steps). */
        if (empty != on) {
            const vf alpha = classify(cl, sample_cells(va, &c), rgb);
            const vm taking = m_from_bits(on);
            packet before = *p;
            packet_over(p, alpha, rgb);
            SC_UNROLL
            for (int a = 0; a < 3; a++) p->c[a] = vf_blend(taking, p->c[a], before.c[a]);
            p->a = vf_blend(taking, p->a, before.a);
        }
        const vf j_next = vf_add(p->j, one);
        const vm past = vf_gt(j_next, p->jstop);
        const unsigned ended =
            m_bits(m_or(vf_ge(p->a, early_stop), m_and(past, vf_ge(j_next, p->jend)))) & on;
        anchor_events = m_bits(past) & on & ~ended;
        p->j = vf_blend(m_from_bits(on & ~ended), j_next, p->j);
        on &= ~(ended | anchor_events);
        if (anchor_events || !on) break;
    }
    *live = on;
    work -= empty_steps;
    cnt->samples += work;
    cnt->tf_lookups += work;
    cnt->composites += work;
    cnt->skipped_samples += empty_steps;
    return anchor_events;
}

/* TRC at coarse steps (uses_brick_mask), front to back and unshaded: the
 * tile's rays in groups (lanes_take_group). */
static void render_trc_groups(const sc_render_job *job, uint32_t x0, uint32_t y0, uint32_t x1,
                              uint32_t y1, const vol_access *va, const classifier *cl,
                              const brick_access *ba, sc_counters *cnt)
{
    lanes L;
    pixel_queue q;
    memset(&L, 0, sizeof L);
    L.mask_empty = 1;
    L.early_stop = (float)job->params.early_stop;
    q.reverse = 0;
    queue_start(job, &q, x0, y0, x1, y1, 0);
    const vf early_stop = vf_set1(L.early_stop);
    while (queue_fill(job, &q)) {
        for (int g = 0; g < q.count; g += SC_W) {
            const unsigned rays = lanes_take_group(job, &L, &q, g, cnt);
            while (L.live) {
                packet p;
                packet_load(&p, &L);
                unsigned events = trc_group_steps(&p, &L.live, va, cl, ba, early_stop, cnt);
                packet_store(&p, &L);
                for (; events; events &= events - 1) {
                    const int l = __builtin_ctz(events);
                    if (lane_group_anchor(job, &L, l, &q, g)) L.live |= 1u << l;
                }
            }
            lanes_group_output(job, &L, rays, cnt);
        }
    }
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
    if (!fixed && !sh && !job->params.back_to_front && uses_brick_mask(job)) {
        render_trc_groups(job, x0, y0, x1, y1, &va, &cl, ba, cnt);
        return;
    }
    lanes L;
    pixel_queue q;
    lanes_start(job, &L, &q, x0, y0, x1, y1, 0, cnt);
    while (L.live) {
        packet p;
        packet_load(&p, &L);
        unsigned events;
        if (sh) {
            /* The view direction is the ray's, also where the lanes step
             * back to front (d = -dt dir). */
            vf dir[3];
            for (int a = 0; a < 3; a++) dir[a] = L.reverse ? vf_sub(vf_zero(), p.d[a]) : p.d[a];
            shade_rays sr;
            shade_rays_init(sh, dir, &sr);
            events = trc_fixed_loop(&p, &L, &va, &cl, ba, fixed, n, sh, &sr, cnt);
        } else {
            events = trc_fixed_loop(&p, &L, &va, &cl, ba, fixed, n, NULL, NULL, cnt);
        }
        packet_store(&p, &L);
        for (; events; events &= events - 1)
            lane_event(job, &L, __builtin_ctz(events), &q, cnt);
    }
}

