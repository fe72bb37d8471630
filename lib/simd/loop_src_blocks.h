/*
 * loop_src_blocks.h -- adaptive SRC in blocks: sampling, segment scan and
 * composition decoupled.
 *
 * Part of the SIMD ray caster (render_kernel.h, which includes it once per
 * ISA after the ISA file defined the vector types and primitives).
 */

/* Samples per lane per block: long enough that each lane closes several
 * segments per block (about 9 of 16 on ch2-anterior), so that the
 * classification and composition run on nearly full vectors; short enough
 * that the buffers stay in L1. */
#ifndef SRC_BLOCK
#define SRC_BLOCK 16
#endif

/* The closed segments of a block: slot s of lane l at [s * SC_W + l], in
 * each lane's closing order.  A lane closes at most one segment per
 * sample, so SRC_BLOCK slots suffice; the extra one takes the stores of
 * lanes that close nothing at the last step (scatter_f). */
typedef struct segment_slots {
    float rep[(SRC_BLOCK + 1) * SC_W];   /* the representative value */
    float len[(SRC_BLOCK + 1) * SC_W];   /* its number of samples */
    float at[(SRC_BLOCK + 1) * SC_W];    /* its point (lattice steps since
                                            the anchor), where it is shaded */
} segment_slots;

#ifndef SC_HAVE_SCATTER
/* Stores v[l] at base[index[l]] for the lanes l in bits.  Without a
 * scatter instruction every lane stores, which is branch-free; the callers
 * point the other lanes at a free slot, where the store does no harm. */
SC_INLINE void scatter_f(float *base, vi index, vf v, unsigned bits)
{
    int32_t at[SC_W];
    float x[SC_W];
    (void)bits;
    vi_store(at, index);
    vf_store(x, v);
    SC_UNROLL
    for (int l = 0; l < SC_W; l++) base[at[l]] = x[l];
}
#endif

/* The open segments' first and last lattice points (L->at_first,
 * L->at_last) as steps since each lane's anchor (store 0; exact, and
 * negative for a segment opened before the anchor), or back (store 1). */
static void lanes_segment_points(lanes *L, float first[SC_W], float last[SC_W], int store)
{
    for (int l = 0; l < SC_W; l++) {
        const int64_t ka = L->k_anchor[l];
        if (!(L->live >> l & 1u)) {
            if (!store) first[l] = last[l] = 0.0f;
        } else if (store) {
            L->at_first[l] = ka + (int64_t)first[l];
            L->at_last[l] = ka + (int64_t)last[l];
        } else if (L->len[l] > 0.0f) {
            first[l] = (float)(L->at_first[l] - ka);
            last[l] = (float)(L->at_last[l] - ka);
        } else {
            first[l] = last[l] = 0.0f;
        }
    }
}

/* The contribution of slot s of the lanes in todo: classified, shaded at
 * the representative's point (the packet p's lanes at that step), and
 * SA = alpha W(alpha, len) (eq. 7); 0 in the other lanes. */
SC_INLINE vf slot_alpha(const segment_slots *slots, int s, unsigned todo, const packet *p,
                        const classifier *cl, uint32_t max_len, const shader *sh,
                        const shade_rays *sr, const vol_access *va, vf rgb[3],
                        sc_counters *cnt)
{
    vf alpha = classify(cl, vf_load(slots->rep + s * SC_W), rgb);
    if (sh) {
        packet at = *p;
        at.j = vf_load(slots->at + s * SC_W);
        alpha = shade_points(sh, sr, va, &at, rgb, alpha, todo, cnt);
    }
    vf sa = segment_alpha(alpha, vf_load(slots->len + s * SC_W), max_len);
    return vf_blend(m_from_bits(todo), sa, vf_zero());
}

/* Back to front (eq. 10), lane l's segments wait in its group, in
 * closing order (lanes.group: SA and rgb); SC_BTF_GROUP of them are
 * composited from the last to the first (under) and the group's composite
 * goes behind what the lane holds, as kernel/blend.h groups a ray's
 * contributions by SC_BTF_GROUP: in exact arithmetic eq. 10 over the ray.
 * A lane's groups are its own segments counted from its ray's start (or
 * from a segment closed by skipped space, which lane_to_ray composites
 * with the open group), so neighbours and tiles cannot change its bits.
 * group_fold: the full groups of the lanes in bits. */
SC_INLINE void group_fold(const lanes *L, packet *p, unsigned bits)
{
    const vm full = m_from_bits(bits);
    packet group = *p;
    group.a = vf_zero();
    SC_UNROLL
    for (int c = 0; c < 3; c++) group.c[c] = vf_zero();
    for (int i = SC_BTF_GROUP - 1; i >= 0; i--) {
        vf rgb[3];
        SC_UNROLL
        for (int c = 0; c < 3; c++) rgb[c] = vf_load(L->group[i][c]);
        packet_under(&group, vf_blend(full, vf_load(L->group[i][3]), vf_zero()), rgb);
    }
    packet_behind(p, &group);
}

/* Adds the lanes' contributions (sa, rgb) in todo to their groups
 * (*count entries each, below SC_BTF_GROUP: the other lanes store in
 * their next free entry, which does no harm) and folds the full ones. */
SC_INLINE void group_push(lanes *L, packet *p, vf *count, unsigned todo, vf sa,
                          const vf rgb[3], vf ramp)
{
    const vi at = vf_to_vi(vf_madd(*count, vf_set1(4.0f * SC_W), ramp));
    SC_UNROLL
    for (int c = 0; c < 3; c++) scatter_f(L->group[0][c], at, rgb[c], todo);
    scatter_f(L->group[0][3], at, sa, todo);
    *count = vf_add(*count, vf_blend(m_from_bits(todo), vf_set1(1.0f), vf_zero()));
    const vm full = vf_ge(*count, vf_set1((float)SC_BTF_GROUP));
    if (m_bits(full)) {
        group_fold(L, p, m_bits(full));
        *count = vf_blend(full, vf_zero(), *count);
    }
}

/* Adaptive SRC with sampling, segment scan and composition decoupled.
 * The packet's work is split into three passes over a block of up to
 * SRC_BLOCK lattice steps:
 *   1. sample: every lane takes the block's samples (and gradients) into a
 *      buffer; the block ends early where any lane has an event (its next
 *      sample lies in an empty brick, or it passed its stop step), as the
 *      packet loop ends, so every live lane takes exactly the block's
 *      samples;
 *   2. scan: sc_src_push's segment logic across lanes on the buffer; each
 *      closed segment (representative value, length) goes to its lane's
 *      next slot; the open segment carries over to the next block;
 *   3. compose: slot s of every lane at once -- classification, eq. 7's
 *      segment opacity and eq. 9 -- on full vectors but for lanes with
 *      fewer segments; a lane stops at the segment that terminates it.
 *      Back to front (eq. 10) the segments are still found front to back,
 *      as the scalar renderer finds them, and go to the lane's group
 *      (group_push); a projection (MIP, MinIP, average) counts each
 *      representative len times instead (loop_blend.h's reduction_push).
 * Statistics: a lane that terminates inside a block counts only the
 * samples up to the one that closed its last segment, as sc_src_push would
 * have taken them; the rest of its block (at most SRC_BLOCK - 1 samples)
 * was read but is not counted (segcast.h, stats.samples). */
static void render_src_blocks(const sc_render_job *job, uint32_t x0, uint32_t y0,
                              uint32_t x1, uint32_t y1, sc_counters *cnt)
{
    const sc_compose_params *pp = &job->params;
    const int use_g = pp->use_gradient;
    const uint32_t max_len = pp->max_length;
    const int need_sum = pp->representative == SEGCAST_REP_MEAN;
    const int need_last = pp->representative == SEGCAST_REP_LAST;
    const int blend = pp->blend;
    vol_access va;
    vol_access_init(&va, job->volume);
    classifier cl;
    classifier_init(&cl, &job->table, job->volume);
    const vf one = vf_set1(1.0f), zero = vf_zero();
    const vf max_len_f = vf_set1((float)max_len);
    const vf similarity = vf_set1(pp->similarity);
    const vf g_similarity = vf_set1(pp->gradient_similarity);
    const vf lanes_f = vf_set1((float)SC_W);
    float ramp_l[SC_W];
    for (int l = 0; l < SC_W; l++) ramp_l[l] = (float)l;
    const vf ramp = vf_load(ramp_l);
    brick_access bricks;
    const brick_access *ba = brick_access_init(&bricks, job);
    shader shading;
    const shader *sh = shader_init(&shading, job);
    float values[SRC_BLOCK][SC_W], grads[SRC_BLOCK][SC_W];
    float at_first_l[SC_W], at_last_l[SC_W];
    unsigned closes[SRC_BLOCK];  /* bit l: lane l closed a segment at step j */
    segment_slots slots;
    /* Slots past a lane's count are read (masked out) in pass 3: keep them
     * initialised. */
    memset(&slots, 0, sizeof slots);
    lanes L;
    pixel_queue q;
    lanes_start(job, &L, &q, x0, y0, x1, y1, 0, cnt);
    const vf early_stop = vf_set1(L.early_stop);
    while (L.live) {
        packet p;
        packet_load(&p, &L);
        vf len = vf_load(L.len), sum = vf_load(L.sum);
        vf first = vf_load(L.first), last = vf_load(L.last), first_g = vf_load(L.first_g);
        vf group_n = vf_load(L.group_n);
        reduction r = {zero, zero, zero}; /* (read only with a blend) */
        if (blend != SC_BLEND_COMPOSITE) reduction_load(&L, blend, &r);
        /* Shading: the open segment's first and last points, in steps
         * since the (current) anchor, and the rays' vectors. */
        vf at_first = zero, at_last = zero;
        shade_rays sr;
        if (sh) {
            lanes_segment_points(&L, at_first_l, at_last_l, 0);
            at_first = vf_load(at_first_l);
            at_last = vf_load(at_last_l);
            shade_rays_init(sh, p.d, &sr);
        } else {
            memset(&sr, 0, sizeof sr); /* unread; for the compiler's sake */
        }
        const unsigned live_bits = L.live;
        const vm live = m_from_bits(live_bits);
        unsigned events = 0;
        brick_box box;
        SC_UNROLL
        for (int a = 0; a < 3; a++) {
            box.lo[a] = vf_load(L.box_lo[a]);
            box.hi[a] = vf_load(L.box_hi[a]);
        }
        while (!events) {
            /* Pass 1: sample. */
            const vf j0 = p.j;
            int steps = 0;
            while (steps < SRC_BLOCK) {
                vf s[3];
                packet_position(&p, s);
                cells c;
                cells_at(&va, p.anchor, s, &c);
                /* Lanes in empty space leave before they sample. */
                events = point_empty(ba, &box, &c, NULL, 0, live_bits);
                if (events) break;
                vf_store(values[steps], sample_cells(&va, &c));
                if (use_g) vf_store(grads[steps], gradient(&va, p.anchor, s));
                p.j = vf_add(p.j, one);
                steps++;
                events = m_bits(m_and(live, vf_gt(p.j, p.jstop)));
                if (events) break;
            }
            /* Pass 2: scan, sc_src_push in every lane: each lane extends,
             * closes or opens its own segment; a closed one goes to the
             * lane's next slot instead of being composited here. */
            vf count = zero; /* closed segments per lane */
            for (int j = 0; j < steps; j++) {
                vf v = vf_load(values[j]);
                vf g = use_g ? vf_load(grads[j]) : zero;
                vf len2, sum2, last2, at_last2 = at_last;
                const vf at = vf_add(j0, vf_set1((float)j));
                vm close, start;
                if (max_len <= 1) {
                    len2 = one;
                    last2 = v;
                    sum2 = v;
                    first = v;
                    at_first = at_last2 = at;
                    close = live;
                    start = m_from_bits(0);
                } else {
                    vm open = vf_gt(len, zero);
                    vm similar = vf_le(vf_abs(vf_sub(v, first)), similarity);
                    if (use_g)
                        similar = m_and(similar, vf_le(vf_abs(vf_sub(g, first_g)), g_similarity));
                    vm extend = m_and(open, similar), broken = m_andnot(similar, open);
                    len2 = vf_blend(extend, vf_add(len, one), len);
                    last2 = need_last ? vf_blend(extend, v, last) : last;
                    sum2 = need_sum ? vf_blend(extend, vf_add(sum, v), sum) : sum;
                    if (sh) at_last2 = vf_blend(extend, at, at_last);
                    close = m_and(live, m_or(broken, m_and(extend, vf_ge(len2, max_len_f))));
                    start = m_or(broken, m_not(open));
                }
                unsigned close_bits = m_bits(close);
                closes[j] = close_bits;
                if (close_bits) {
                    vf rep;
                    switch (pp->representative) {
                    case SEGCAST_REP_FIRST: rep = first; break;
                    case SEGCAST_REP_MEAN: rep = vf_div(sum2, len2); break;
                    default: rep = last2; break;
                    }
                    vi slot = vf_to_vi(vf_madd(count, lanes_f, ramp));
                    scatter_f(slots.rep, slot, rep, close_bits);
                    scatter_f(slots.len, slot, len2, close_bits);
                    if (sh)
                        scatter_f(slots.at, slot, pp->representative == SEGCAST_REP_FIRST
                                                      ? at_first : at_last2, close_bits);
                    count = vf_add(count, vf_blend(close, one, zero));
                }
                len = vf_blend(start, one, vf_blend(close, zero, len2));
                first = vf_blend(start, v, first);
                if (need_last) last = vf_blend(start, v, last2);
                if (need_sum) sum = vf_blend(start, v, sum2);
                if (use_g) first_g = vf_blend(start, g, first_g);
                if (sh) {
                    at_first = vf_blend(start, at, at_first);
                    at_last = vf_blend(start, at, at_last2);
                }
            }
            /* Pass 3: compose slot s of every lane that has one. */
            unsigned stopped = 0;   /* lanes terminated in this block */
            uint64_t composed = 0;
            int stop_slot[SC_W];
            for (int s = 0;; s++) {
                unsigned todo = m_bits(vf_le(vf_set1((float)(s + 1)), count)) & ~stopped;
                if (!todo) break;
                if (blend != SC_BLEND_COMPOSITE) {
                    reduction_push(&r, blend, m_from_bits(todo), vf_load(slots.rep + s * SC_W),
                                   vf_load(slots.len + s * SC_W));
                    composed += popcount(todo);
                    continue;
                }
                vf rgb[3];
                vf sa = slot_alpha(&slots, s, todo, &p, &cl, max_len, sh, &sr, &va, rgb, cnt);
                composed += popcount(todo);
                if (L.back_to_front) {
                    group_push(&L, &p, &group_n, todo, sa, rgb, ramp);
                    continue;
                }
                packet_over(&p, sa, rgb);
                unsigned now = todo & m_bits(vf_ge(p.a, early_stop));
                for (unsigned b = now; b; b &= b - 1) stop_slot[__builtin_ctz(b)] = s;
                stopped |= now;
            }
            uint64_t samples = (uint64_t)steps * popcount(live_bits);
            /* A terminated lane took its samples up to the one that
             * closed its segment stop_slot (the close of that index). */
            for (unsigned b = stopped; b; b &= b - 1) {
                int l = __builtin_ctz(b), seen = 0, j = 0;
                for (; j < steps; j++)
                    if ((closes[j] >> l & 1u) && seen++ == stop_slot[l]) break;
                samples -= (uint64_t)(steps - (j + 1));
            }
            cnt->samples += samples;
            if (use_g) cnt->gradient_samples += 6 * samples;
            if (blend == SC_BLEND_COMPOSITE) cnt->tf_lookups += composed;
            cnt->composites += composed;
            events |= stopped;
        }
        SC_UNROLL
        for (int a = 0; a < 3; a++) {
            vf_store(L.box_lo[a], box.lo[a]);
            vf_store(L.box_hi[a], box.hi[a]);
        }
        packet_store(&p, &L);
        vf_store(L.len, len);
        vf_store(L.sum, sum);
        vf_store(L.first, first);
        vf_store(L.last, last);
        vf_store(L.first_g, first_g);
        vf_store(L.group_n, group_n);
        if (blend != SC_BLEND_COMPOSITE) reduction_store(&L, blend, &r);
        if (sh) {
            vf_store(at_first_l, at_first);
            vf_store(at_last_l, at_last);
            lanes_segment_points(&L, at_first_l, at_last_l, 1);
        }
        for (; events; events &= events - 1)
            lane_event(job, &L, __builtin_ctz(events), &q, cnt);
    }
}

