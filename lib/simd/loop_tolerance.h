/*
 * loop_tolerance.h -- the tolerance mode (segcast.h, "Tolerance mode") in
 * float lanes: the plan of lib/tolerance.c marched as kernel/march_tolerance.h
 * marches it, with a per-lane segment length per brick passage.
 *
 * Each lane walks the camera-fixed lattice of the plan's step (1/16 voxel)
 * as in TRC, but a step of the loop takes a whole segment of n lattice
 * points: one sample at the segment's middle (a lattice point, or halfway
 * between two), composited with SA = A W(A, n) (eq. 7).  At a brick entry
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
 * Part of the SIMD ray caster (render_kernel.h, which includes it once per
 * ISA after the ISA file defined the vector types and primitives).
 */

/* The plan and the mode's constants as vectors. */
typedef struct tol_access {
    const float *bricks; /* sc_tol_brick: 8 floats each */
    brick_access grid;   /* the plan's brick layout (brick_index) */
    vf size, inv_size;   /* cells per brick side, and its inverse (exact) */
    vf share, calibration, allowed_sq; /* allowed_sq: kappa share */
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
    ta->calibration = vf_set1(tp->calibration);
    ta->allowed_sq = vf_set1(tp->calibration * tp->share);
}

/* What a lane keeps of its passage between loops. */
typedef struct tol_lanes {
    float last[SC_W]; /* the passage's last step j; below j: a brick entry is due */
    float len[SC_W];  /* its segments' length in lattice points */
    float est[SC_W];  /* the ray's largest segment estimate so far */
} tol_lanes;

/* W(A, n) = 1 + q + ... + q^(n-1), q = 1 - A (eq. 7), for per-lane counts
 * n >= 1, by binary powering over n's bits, lowest first: W(a + b) = W(a)
 * + q^a W(b).  Every term is positive, so W keeps its relative precision
 * (a few ulp per bit) where 1 - q^n would lose it to cancellation. */
SC_INLINE vf segment_weight(vf q, vf n)
{
    const vf one = vf_set1(1.0f), zero = vf_zero(), half = vf_set1(0.5f);
    vf w = zero, pw = one;       /* W and q^ of the bits taken */
    vf wb = one, qb = q;         /* W(2^i), q^(2^i) */
    vf rest = n;
    for (;;) {
        const vf up = vf_floor(vf_mul(rest, half));
        const vm bit = vf_gt(vf_sub(rest, vf_add(up, up)), zero);
        w = vf_blend(bit, vf_madd(pw, wb, w), w);
        pw = vf_blend(bit, vf_mul(pw, qb), pw);
        rest = up;
        if (!m_bits(vf_gt(rest, zero))) return w;
        wb = vf_madd(wb, qb, wb);
        qb = vf_mul(qb, qb);
    }
}

/* -floor(-x): the ceiling. */
SC_INLINE vf tol_ceil(vf x) { return vf_sub(vf_zero(), vf_floor(vf_sub(vf_zero(), x))); }

/* The brick entry of the lanes in `enter` (their step j left their
 * passage): reads each one's brick, sets its passage (last), segment
 * length, and whether the passage is one brick segment (*whole, with its
 * colour and opacity in rgb, alpha); skips empty bricks (j moves past
 * them: such a lane may enter again).  inv_d: 1 / (dt dir) per axis; w:
 * index units per lattice step, summed over the axes (the L1 length along
 * which the planner's rate bounds a sample's change). */
SC_INLINE void tol_enter(packet *p, const vol_access *va, const tol_access *ta, vm enter,
                         const vf inv_d[3], vf w, vf *last, vf *len, vf *est, vm *whole,
                         vf rgb[3], vf *alpha, vf *skipped)
{
    const vf one = vf_set1(1.0f), zero = vf_zero(), big = vf_set1(0x1p30f);
    vf s[3];
    cells c;
    packet_position(p, s);
    cells_at(va, p->anchor, s, &c);
    vf e[8];
    table_pairs(ta->bricks, vi_sll(brick_index(&ta->grid, &c), 1), e);
    /* The last step inside the brick along each axis: before the far face
     * (up) or at the near one (down); none past the volume's outer bricks,
     * whose cells the sampler clamps. */
    vf end = p->jstop;
    SC_UNROLL
    for (int a = 0; a < 3; a++) {
        const vf lo = vf_mul(vf_floor(vf_mul(c.cf[a], ta->inv_size)), ta->size);
        const vf hi = vf_add(lo, ta->size);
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
    const vm visible = vf_gt(e[7], zero);
    /* A brick segment: every sample of the passage within `variation` of
     * the representative: T n d <= share bounds its error. */
    const vf bound = vf_mul(vf_mul(t, e[5]), pass);
    const vm brick = m_and(visible, vf_le(bound, ta->share));
    /* Coarse segments: m points deviate from their middle one by at most
     * rate w (m - 1) / 2 =: d, estimated error T d^2 / kappa <= share. */
    const vf per_point = vf_mul(e[6], w);
    const vf allowed = vf_sqrt(vf_div(ta->allowed_sq, t));
    const vf longest = vf_add(one, vf_floor(vf_div(vf_add(allowed, allowed), per_point)));
    vf m = vf_min(pass, longest);
    m = tol_ceil(vf_div(pass, tol_ceil(vf_div(pass, m))));
    const vf dev = vf_min(vf_mul(vf_mul(per_point, vf_sub(m, one)), vf_set1(0.5f)), e[5]);
    const vf coarse = vf_div(vf_mul(t, vf_mul(dev, dev)), ta->calibration);
    const vm on = m_and(enter, visible);
    *est = vf_blend(on, vf_max(*est, vf_blend(brick, bound, coarse)), *est);
    *last = vf_blend(enter, end, *last);
    *len = vf_blend(enter, vf_blend(brick, pass, m), *len);
    *whole = m_or(m_and(enter, brick), m_andnot(enter, *whole));
    SC_UNROLL
    for (int k = 0; k < 3; k++) rgb[k] = vf_blend(enter, e[1 + k], rgb[k]);
    *alpha = vf_blend(enter, e[4], *alpha);
    /* Empty: past the passage, its points skipped. */
    const vm empty = m_andnot(visible, enter);
    *skipped = vf_add(*skipped, vf_blend(empty, pass, zero));
    p->j = vf_blend(empty, vf_add(end, one), p->j);
}

/* Steps the packet segment by segment until a lane has an event (it
 * terminated or passed its stop step); returns the events. */
SC_INLINE unsigned tol_steps(packet *p, const lanes *L, const vol_access *va,
                             const classifier *cl, const tol_access *ta, tol_lanes *tl,
                             sc_counters *cnt)
{
    const vf one = vf_set1(1.0f), zero = vf_zero(), half = vf_set1(0.5f);
    const vf early_stop = vf_set1(L->early_stop);
    const unsigned live_bits = L->live;
    const vm live = m_from_bits(live_bits);
    vf inv_d[3];
    SC_UNROLL
    for (int a = 0; a < 3; a++) inv_d[a] = vf_div(one, p->d[a]);
    const vf w = vf_add(vf_abs(p->d[0]), vf_add(vf_abs(p->d[1]), vf_abs(p->d[2])));
    vf last = vf_load(tl->last), len = vf_load(tl->len), est = vf_load(tl->est);
    vf skipped = zero, brick_rgb[3] = {zero, zero, zero}, brick_alpha = zero;
    uint64_t samples = 0, coarse = 0, bricks = 0;
    unsigned events;
    for (;;) {
        vm whole = m_from_bits(0);
        unsigned enter;
        while ((enter = m_bits(m_and(live, m_and(vf_gt(p->j, last), vf_le(p->j, p->jstop))))))
            tol_enter(p, va, ta, m_from_bits(enter), inv_d, w, &last, &len, &est, &whole,
                      brick_rgb, &brick_alpha, &skipped);
        /* Lanes past their stop step (after skipping) have their event. */
        events = live_bits & ~m_bits(vf_le(p->j, last));
        if (events) break;
        const vf n = vf_min(len, vf_add(vf_sub(last, p->j), one));
        vf s[3];
        const vf at = vf_madd(vf_sub(n, one), half, p->j);
        SC_UNROLL
        for (int a = 0; a < 3; a++) s[a] = vf_madd(at, p->d[a], p->f[a]);
        vf rgb[3];
        vf alpha = classify(cl, sample(va, p->anchor, s), rgb);
        SC_UNROLL
        for (int k = 0; k < 3; k++) rgb[k] = vf_blend(whole, brick_rgb[k], rgb[k]);
        alpha = vf_blend(whole, brick_alpha, alpha);
        const vf sa = vf_mul(alpha, segment_weight(vf_sub(one, alpha), n));
        packet_over(p, sa, rgb);
        const unsigned whole_bits = m_bits(whole) & live_bits;
        bricks += popcount(whole_bits);
        samples += popcount(live_bits & ~whole_bits);
        coarse += popcount(m_bits(vf_gt(n, one)) & live_bits & ~whole_bits);
        p->j = vf_add(p->j, n);
        events = m_bits(m_and(live, m_or(vf_ge(p->a, early_stop), vf_gt(p->j, p->jstop))));
        if (events) break;
    }
    vf_store(tl->last, last);
    vf_store(tl->len, len);
    vf_store(tl->est, est);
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
    classifier cl;
    classifier_init(&cl, &job->table, job->volume);
    tol_access ta;
    tol_access_init(&ta, job);
    tol_lanes tl;
    for (int l = 0; l < SC_W; l++) {
        tl.last[l] = -1.0f; /* every lane enters its first brick */
        tl.len[l] = 1.0f;
        tl.est[l] = 0.0f;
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
