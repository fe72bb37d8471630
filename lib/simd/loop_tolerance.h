/*
 * loop_tolerance.h -- the tolerance mode (segcast.h, "Tolerance mode") in
 * float lanes: the plan of lib/tolerance.c marched as kernel/march_tolerance.h
 * marches it, with a per-lane segment length per brick passage.
 *
 * Each lane walks the camera-fixed lattice of the plan's step (1/16 voxel)
 * as in TRC, but a step of the loop takes a whole segment of n lattice
 * points: one sample at the segment's middle (a lattice point, or halfway
 * between two), composited with SA = 1 - (1 - A)^n (eq. 7, tol_opacity).  At a brick entry
 * (the lane's point left its passage) the lane reads the brick's plan
 * (8 floats, table_pairs' transposed loads), the last lattice point of its
 * passage (where the ray leaves the brick's box of cells, from the lane's
 * float position: a point within rounding of a face may go to the brick
 * beside its own, whose range holds its value within the position bound,
 * as the TRC lanes' brick test) and decides, from the transmittance there:
 *   - a brick of zero opacity: the passage is skipped (counted as skipped);
 *   - T n d <= share: the passage is ONE segment of the brick's
 *     representative, no sample (a bound against the lattice's samples);
 *   - else segments as long as T d_m^2 / kappa <= share allows (the scalar
 *     march's estimate), the passage cut into EQUAL segments of that many
 *     points at most (ceil(n / ceil(n / m))): as many samples as m-point
 *     segments and a short rest would take, each segment's points closer
 *     to its sample.
 * Passages end at the lane's stop step too (k1, or its anchor's reach),
 * where a new anchor starts a new passage in the same brick: the plan of a
 * ray depends only on the ray, so images are identical across threads and
 * tiles.  Termination is the planner's early_stop, as lane_event applies it.
 *
 * Cost.  A lane's next sample waits for its brick entry (cells, the
 * plan's 8 floats, the passage's end), not for a single add as in TRC:
 * the loop is pipelined across that chain (tol_steps), keeps divisions
 * and roots off it (the segment length is T's root times the brick's
 * 1 / rate), crosses empty space a cube of bricks per entry, and takes
 * the entries without branches.
 *
 * Part of the SIMD ray caster (render_kernel.h, which includes it once per
 * ISA after the ISA file defined the vector types and primitives).
 */

/* The plan and the mode's constants as vectors. */
typedef struct tol_access {
    const float *bricks; /* sc_tol_brick: 8 floats each */
    brick_access grid;   /* the plan's brick layout (brick_index) */
    vf size, inv_size;   /* cells per brick side, and its inverse (exact) */
    vf share, inv_calibration, allowed_sq4; /* 1 / kappa, 4 kappa share */
} tol_access;

static void tol_access_init(tol_access *ta, const sc_render_job *job)
{
    const sc_tol_params *tp = &job->tol->params;
    ta->bricks = (const float *)(const void *)job->tol->bricks;
    memset(&ta->grid, 0, sizeof ta->grid);
    ta->grid.shift = (int)tp->brick_log2;
    ta->grid.stride_y = vi_set1((int32_t)tp->bricks[0]);
    ta->grid.stride_z = vi_set1((int32_t)(tp->bricks[0] * tp->bricks[1]));
    ta->size = vf_set1((float)(1u << tp->brick_log2));
    ta->inv_size = vf_set1(1.0f / (float)(1u << tp->brick_log2));
    ta->share = vf_set1(tp->share);
    /* The lanes' kappa is half the planner's: their segments take any
     * length up to the allowed one (the scalar march's length classes
     * stop at 0.71-1 of it), which with kappa doubled the largest channel
     * error (--tolerance 8bit at 256 x 256: shepp-logan-256 0.0043,
     * marschner-lobb-128 0.0039; with kappa / 2 0.0021 and 0.0020, as the
     * scalar mode's 0.0025 and 0.0035). */
    const float kappa = 0.5f * tp->calibration;
    ta->inv_calibration = vf_set1(1.0f / kappa);
    ta->allowed_sq4 = vf_set1(4.0f * kappa * tp->share);
}

/* What a lane keeps of its passage between loops. */
typedef struct tol_lanes {
    float last[SC_W]; /* the passage's last step j; below j: a brick entry is due */
    float len[SC_W];  /* its segments' length in lattice points */
    float est[SC_W];  /* the ray's largest segment estimate so far */
    /* The brick's colour and log2 transmittance where the passage is one
     * brick segment; +1 where it is sampled. */
    float rgb[3][SC_W], log2_t[SC_W];
} tol_lanes;

/* SA = 1 - 2^x for x = n log2(1 - alpha) <= 0: eq. 7's 1 - (1 - alpha)^n
 * for a segment of n lattice points, from the table's log transmittance
 * per point (sc_tol_plan.log_rgba), in a few float operations whatever n
 * is.  2^x = 2^k 2^f, k = round(x), f in [-0.5, 0.5], 2^f - 1 = f P(f)
 * with Cephes' exp2f polynomial (relative error 1.7e-7); where k = 0 (SA
 * < 0.3) SA = -f P(f) keeps SA's relative precision, elsewhere no digit is
 * lost to 1 - 2^x.  So SA is within 2e-7 relative, and a ray of S
 * segments within about 2e-7 S of its exact composition, far inside any
 * tolerance (at most 1e-4 of 1/2048 for a hundred segments). */
SC_INLINE vf tol_opacity(vf x)
{
    const vf one = vf_set1(1.0f);
    x = vf_max(x, vf_set1(-126.0f));
    const vf k = vf_floor(vf_add(x, vf_set1(0.5f)));
    const vf f = vf_sub(x, k);
    vf p = vf_set1(1.535336188319500e-4f);
    p = vf_madd(p, f, vf_set1(1.339887440266574e-3f));
    p = vf_madd(p, f, vf_set1(9.618437357674640e-3f));
    p = vf_madd(p, f, vf_set1(5.550332471162809e-2f));
    p = vf_madd(p, f, vf_set1(2.402264791363012e-1f));
    p = vf_madd(p, f, vf_set1(6.931472028550421e-1f));
    const vf em1 = vf_mul(p, f);
    const vf scale = vi_as_vf(vi_sll(vi_add(vf_to_vi(k), vi_set1(127)), 23));
    return vf_blend(vf_ge(k, vf_zero()), vf_sub(vf_zero(), em1),
                    vf_sub(one, vf_madd(scale, em1, scale)));
}

/* -floor(-x): the ceiling. */
SC_INLINE vf tol_ceil(vf x) { return vf_sub(vf_zero(), vf_floor(vf_sub(vf_zero(), x))); }

/* The brick entry of the lanes in `enter` (their step j left their
 * passage): reads each one's brick, sets its passage (last), segment
 * length, and, where the passage is one brick segment, its colour and
 * log2 transmittance per point (rgb, lt; else lt +1); skips empty bricks (j moves past
 * them: such a lane may enter again).  inv_d: 1 / (dt dir) per axis; w
 * (and inv_w = 1 / w): index units per lattice step, summed over the axes (the L1 length along
 * which the planner's rate bounds a sample's change).  The transmittance
 * T = 1 - a is the lane's before its current segment is composited (the
 * loop decides the next segment while that one's sample is loaded): at
 * least the true one, so the bound and the estimate only grow. */
SC_INLINE void tol_enter(packet *p, const vol_access *va, const tol_access *ta, vm enter,
                         const vf inv_d[3], vf w, vf inv_w, vf *last, vf *len, vf *est, vf rgb[3],
                         vf *lt, vf *skipped)
{
    const vf one = vf_set1(1.0f), zero = vf_zero(), big = vf_set1(0x1p30f);
    vf s[3];
    cells c;
    packet_position(p, s);
    cells_at(va, p->anchor, s, &c);
    vf e[8];
    table_pairs(ta->bricks, vi_sll(brick_index(&ta->grid, &c), 1), e);
    const vm visible = vf_le(e[7], zero);
    /* The last step inside the brick along each axis (for an empty brick
     * of reach r, inside the cube of the bricks closer than r, all empty):
     * before the far face (up) or at the near one (down); none past the
     * volume's outer bricks, whose cells the sampler clamps. */
    const vf r = vf_blend(visible, one, e[7]);
    vf end = p->jstop;
    SC_UNROLL
    for (int a = 0; a < 3; a++) {
        const vf brick = vf_floor(vf_mul(c.cf[a], ta->inv_size));
        const vf lo = vf_mul(vf_add(vf_sub(brick, r), one), ta->size);
        const vf hi = vf_mul(vf_add(brick, r), ta->size);
        const vm up = vf_gt(p->d[a], zero), down = vf_lt(p->d[a], zero);
        const vf face = vf_sub(vf_sub(vf_blend(up, hi, lo), p->anchor[a]), p->f[a]);
        const vf x = vf_mul(face, inv_d[a]);
        vf at = vf_blend(up, vf_sub(tol_ceil(x), one), vf_floor(x));
        const vm exits = m_or(m_and(up, vf_le(hi, va->cell_max[a])), m_and(down, vf_gt(lo, zero)));
        at = vf_blend(exits, at, big);
        end = vf_min(end, at);
    }
    end = vf_max(end, p->j);
    const vf pass = vf_add(vf_sub(end, p->j), one);
    const vf t = vf_sub(one, p->a);
    const vf reach = vf_sqrt(vf_div(ta->allowed_sq4, t)); /* 2 sqrt(kappa share / T) */
    /* A brick segment: every sample of the passage within `variation` of
     * the representative: T n d <= share bounds its error. */
    const vf bound = vf_mul(vf_mul(t, e[5]), pass);
    const vm brick = m_and(visible, vf_le(bound, ta->share));
    /* Coarse segments: m points deviate from their middle one by at most
     * rate w (m - 1) / 2 =: d; the estimate T d^2 / kappa <= share allows
     * m - 1 <= 2 sqrt(kappa share / T) / (rate w), from T alone times the
     * brick's 1 / rate: the division and root do not wait for the brick's
     * plan, which the lane's next step waits for. */
    const vf longest = vf_add(one, vf_floor(vf_mul(vf_mul(reach, e[0]), inv_w)));
    const vf m = vf_min(pass, longest);
    /* (Off the lane's chain of steps: only the estimate needs d.) */
    const vf per_point = vf_div(w, e[0]);
    const vf dev = vf_blend(vf_gt(m, one),
                            vf_min(vf_mul(vf_mul(per_point, vf_sub(m, one)), vf_set1(0.5f)), e[5]),
                            zero);
    const vf coarse = vf_mul(vf_mul(t, vf_mul(dev, dev)), ta->inv_calibration);
    const vm on = m_and(enter, visible);
    *est = vf_blend(on, vf_max(*est, vf_blend(brick, bound, coarse)), *est);
    *last = vf_blend(enter, end, *last);
    *len = vf_blend(enter, vf_blend(brick, pass, m), *len);
    SC_UNROLL
    for (int k = 0; k < 3; k++) rgb[k] = vf_blend(enter, e[1 + k], rgb[k]);
    *lt = vf_blend(enter, vf_blend(brick, e[7], one), *lt);
    /* Empty: past the passage, its points skipped. */
    const vm empty = m_andnot(visible, enter);
    *skipped = vf_add(*skipped, vf_blend(empty, pass, zero));
    p->j = vf_blend(empty, vf_add(end, one), p->j);
}

/* The sample of each lane's segment of n points from its step j: at the
 * segment's middle. */
SC_INLINE vf tol_sample(const packet *p, const vol_access *va, vf n)
{
    const vf at = vf_madd(vf_sub(n, vf_set1(1.0f)), vf_set1(0.5f), p->j);
    vf s[3];
    SC_UNROLL
    for (int a = 0; a < 3; a++) s[a] = vf_madd(at, p->d[a], p->f[a]);
    return sample(va, p->anchor, s);
}

/* Steps the packet segment by segment until a lane has an event (it
 * terminated or passed its stop step); returns the events.  Software
 * pipelined as trc_fixed_steps: each step decides the next segment (its
 * brick entry) and loads its sample before it classifies and composites
 * the current one, so the gathers overlap the table loads and the
 * composition.  What a lane does depends only on its own ray, wherever
 * the loop breaks: the next segment's decision is kept (tol_lanes) and
 * its sample taken again. */
SC_INLINE unsigned tol_steps(packet *p, const lanes *L, const vol_access *va,
                             const classifier *cl, const tol_access *ta, tol_lanes *tl,
                             sc_counters *cnt)
{
    const vf one = vf_set1(1.0f), zero = vf_zero();
    const vf early_stop = vf_set1(L->early_stop);
    const unsigned live_bits = L->live;
    const vm live = m_from_bits(live_bits);
    vf inv_d[3];
    SC_UNROLL
    for (int a = 0; a < 3; a++) inv_d[a] = vf_div(one, p->d[a]);
    const vf w = vf_add(vf_abs(p->d[0]), vf_add(vf_abs(p->d[1]), vf_abs(p->d[2])));
    const vf inv_w = vf_div(one, w);
    vf last = vf_load(tl->last), len = vf_load(tl->len), est = vf_load(tl->est);
    vf brick_rgb[3], brick_lt = vf_load(tl->log2_t);
    SC_UNROLL
    for (int k = 0; k < 3; k++) brick_rgb[k] = vf_load(tl->rgb[k]);
    vf skipped = zero;
    uint64_t samples = 0, coarse = 0, bricks = 0;
    unsigned enter, events;
    /* Brick entries due (a new ray or a new anchor). */
    while ((enter = m_bits(m_and(live, m_and(vf_gt(p->j, last), vf_le(p->j, p->jstop))))))
        tol_enter(p, va, ta, m_from_bits(enter), inv_d, w, inv_w, &last, &len, &est, brick_rgb,
                  &brick_lt, &skipped);
    /* Lanes past their stop step (after skipping) have their event. */
    events = live_bits & ~m_bits(vf_le(p->j, last));
    if (!events) {
        vf n = vf_min(len, vf_add(vf_sub(last, p->j), one));
        vf v = tol_sample(p, va, n);
        for (;;) {
            const vf rgb_b[3] = {brick_rgb[0], brick_rgb[1], brick_rgb[2]};
            const vf lt_b = brick_lt;
            /* The next segment: one brick entry attempt per step for the
             * lanes whose passage ended, without a branch (entries are
             * data-dependent: a branch on them mispredicts); a lane that
             * crossed empty bricks takes a segment of no point (SA = 0)
             * and tries again at the next step. */
            p->j = vf_add(p->j, n);
            tol_enter(p, va, ta, m_and(live, m_and(vf_gt(p->j, last), vf_le(p->j, p->jstop))),
                      inv_d, w, inv_w, &last, &len, &est, brick_rgb, &brick_lt, &skipped);
            const vf n_next = vf_blend(vf_le(p->j, last),
                                       vf_min(len, vf_add(vf_sub(last, p->j), one)), zero);
            const vf v_next = tol_sample(p, va, n_next);
            /* The current one: its sample, or its brick's colour (the
             * classifier reads the log table: lt is log2(1 - alpha)). */
            vf rgb[3];
            vf lt = classify(cl, v, rgb);
            const vm whole = vf_le(lt_b, zero);
            SC_UNROLL
            for (int k = 0; k < 3; k++) rgb[k] = vf_blend(whole, rgb_b[k], rgb[k]);
            lt = vf_blend(whole, lt_b, lt);
            packet_over(p, tol_opacity(vf_mul(n, lt)), rgb);
            const unsigned taken = m_bits(vf_gt(n, zero)) & live_bits;
            const unsigned whole_bits = m_bits(whole) & taken;
            bricks += popcount(whole_bits);
            samples += popcount(taken & ~whole_bits);
            coarse += popcount(m_bits(vf_gt(n, one)) & taken & ~whole_bits);
            events = m_bits(m_and(live, m_or(vf_ge(p->a, early_stop), vf_gt(p->j, p->jstop))));
            if (events) break;
            v = v_next;
            n = n_next;
        }
    }
    vf_store(tl->last, last);
    vf_store(tl->len, len);
    vf_store(tl->est, est);
    vf_store(tl->log2_t, brick_lt);
    SC_UNROLL
    for (int k = 0; k < 3; k++) vf_store(tl->rgb[k], brick_rgb[k]);
    cnt->samples += samples;
    cnt->tf_lookups += samples;
    cnt->composites += samples + bricks;
    cnt->brick_segments += bricks;
    cnt->coarse_segments += coarse;
    float sk[SC_W];
    vf_store(sk, skipped);
    for (int l = 0; l < SC_W; l++) cnt->skipped_samples += (uint64_t)sk[l];
    return events;
}

/* The tolerance mode's tile. */
static void render_tolerance(const sc_render_job *job, uint32_t x0, uint32_t y0, uint32_t x1,
                             uint32_t y1, sc_counters *cnt)
{
    const sc_tol_params *tp = &job->tol->params;
    vol_access va;
    vol_access_init(&va, job->volume);
    /* The job's table with log2(1 - alpha) for alpha (tol_opacity). */
    sc_table log_table = job->table;
    log_table.rgba = job->tol->log_rgba;
    classifier cl;
    classifier_init(&cl, &log_table, job->volume);
    tol_access ta;
    tol_access_init(&ta, job);
    tol_lanes tl;
    for (int l = 0; l < SC_W; l++) {
        tl.last[l] = -1.0f; /* every lane enters its first brick */
        tl.len[l] = 1.0f;
        tl.est[l] = 0.0f;
        tl.log2_t[l] = 1.0f;
        tl.rgb[0][l] = tl.rgb[1][l] = tl.rgb[2][l] = 0.0f;
    }
    lanes L;
    pixel_queue q;
    lanes_start(job, &L, &q, x0, y0, x1, y1, 0, cnt);
    while (L.live) {
        packet p;
        packet_load(&p, &L);
        unsigned events = tol_steps(&p, &L, &va, &cl, &ta, &tl, cnt);
        packet_store(&p, &L);
        for (; events; events &= events - 1) {
            const int l = __builtin_ctz(events);
            const uint32_t px = L.px[l], py = L.py[l];
            const int stopped = L.a[l] >= L.early_stop;
            lane_event(job, &L, l, &q, cnt);
            /* A new anchor or a new ray: a new passage. */
            tl.last[l] = -1.0f;
            if (!(L.live >> l & 1) || L.px[l] != px || L.py[l] != py) {
                /* The ray ended: its estimate, with the termination's
                 * share when it stopped early (segcast.h). */
                float e = tl.est[l] + (stopped ? tp->termination * tp->brightest : 0.0f);
                if (e > cnt->estimated_error) cnt->estimated_error = e;
                tl.est[l] = 0.0f;
            }
        }
    }
}
