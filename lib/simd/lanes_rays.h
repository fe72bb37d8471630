/*
 * lanes_rays.h -- rays in lanes: the per-lane state, the tile's pixel queue,
 * anchors, events, refills, and the packet with its composition (eq. 2 / eq.
 * 9).
 *
 * Part of the SIMD ray caster (render_kernel.h, which includes it once per
 * ISA after the ISA file defined the vector types and primitives).
 */

/* The state of SC_W rays between inner loops (the vectors live in
 * registers inside them).  Lanes without a ray sit at the origin with a
 * zero direction, so their (ignored) samples read voxel 0. */
typedef struct lanes {
    float anchor[3][SC_W], f[3][SC_W], d[3][SC_W]; /* A, f, dt dir */
    float j[SC_W];       /* lattice steps since the anchor */
    float jstop[SC_W];   /* the last step before an event: k1 or the reach */
    float jend[SC_W];    /* k1 + 1 - k_a (at most 2^24): fixed SRC's lengths */
    float c[3][SC_W], a[SC_W];
    float len[SC_W], sum[SC_W];           /* adaptive SRC's open segment */
    float first[SC_W], last[SC_W], first_g[SC_W];
    int64_t at_first[SC_W], at_last[SC_W]; /* its lattice points (shading) */
    double reduced[SC_W], weight[SC_W];    /* sc_reduce (loop_blend.h) */
    float comp[SC_W];                      /* its sum's compensation */
    float box_lo[3][SC_W], box_hi[3][SC_W]; /* brick_box */
    /* Back to front, fixed SRC: its first segment's contribution
     * (premultiplied rgb, opacity), which lies in front of everything the
     * lane composites after it (lane_output puts it over them). */
    float front[4][SC_W];
    /* Back to front, adaptive SRC: the lane's open group of segments (SA,
     * rgb; loop_src_blocks.h's group_push) and their number. */
    float group[SC_BTF_GROUP][4][SC_W];
    float group_n[SC_W];
    int64_t k_anchor[SC_W];
    int64_t reach[SC_W];  /* R: lattice steps from one anchor to the next */
    int done[SC_W];
    sc_ray_span span[SC_W];
    uint32_t px[SC_W], py[SC_W];
    unsigned live;                        /* bit l: lane l has a ray */
    int sums_only;                        /* the sampling benchmark */
    /* Coarse steps (uses_brick_mask): a point in an empty brick stays in
     * the vector loop, masked, and rays start at k0 unsettled. */
    int mask_empty;
    /* Back to front (eq. 3 / eq. 10): the rays never stop early
     * (early_stop is infinite).  TRC and fixed SRC (reverse): each lane
     * marches its span from k1 down to k0 over the same lattice points,
     * k = k_anchor - j, with d = -dt dir and anchors at k1 - m R, and
     * composites under what it holds; fixed SRC's lane steps the segment
     * starts from the last one down to the second (its span's k0 becomes
     * that start), the first segment kept in lanes.front.  Adaptive SRC's
     * segments are found front to back (render_src_blocks), so its lanes
     * march forward and fold their segments back to front in groups. */
    int back_to_front, reverse;
    float early_stop;
} lanes;

/* The pixels of a tile, row by row, and the spans of the next SC_SETUP of
 * them (rays_setup), handed out in order. */
typedef struct pixel_queue {
    uint32_t x0, x1, y1, x, y;
    int count, next;
    int clip; /* clipping planes to cut the spans to (not when sampling) */
    int reverse; /* lanes.reverse */
    uint32_t px[SC_SETUP], py[SC_SETUP];
    int hit[SC_SETUP];
    ray_batch batch; /* the spans */
    /* What lane_direction and lane_anchor give each ray at k0. */
    float anchor[3][SC_SETUP], f[3][SC_SETUP], d[3][SC_SETUP], jstop[SC_SETUP],
        jend[SC_SETUP];
    double reach[SC_SETUP];
} pixel_queue;

/* lane_direction and lane_anchor at the first index (k0; k1 back to
 * front) for the rays of a batch, in loops that vectorise: the same
 * expressions (see those) with the integers as doubles (exact, below
 * 2^53). */
static void queue_start_lanes(const sc_render_job *job, const ray_batch *b, pixel_queue *q)
{
    const double dt = job->dt, reach_max = (double)((int64_t)1 << 22);
    const int reverse = q->reverse;
    float d_max[SC_SETUP];
    for (int l = 0; l < SC_SETUP; l++) d_max[l] = 0.0f;
    for (int a = 0; a < 3; a++)
        for (int l = 0; l < SC_SETUP; l++) {
            float d = (float)(dt * b->dir[a][l]);
            q->d[a][l] = reverse ? -d : d;
            d = d < 0.0f ? -d : d;
            d_max[l] = d > d_max[l] ? d : d_max[l];
        }
    for (int l = 0; l < SC_SETUP; l++) {
        double r = (double)d_max[l] * reach_max > SC_ANCHOR_REACH
                       ? setup_floor(SC_ANCHOR_REACH / (double)d_max[l]) : reach_max;
        r = r < 1.0 ? 1.0 : r;
        q->reach[l] = r;
        const double k0 = b->k0[l], k1 = b->k1[l];
        const double last = k1 < k0 + r - 1.0 ? k1 : k0 + r - 1.0;
        const double first = k0 > k1 - r + 1.0 ? k0 : k1 - r + 1.0;
        const double end = k1 + 1.0 - k0 < 0x1p24 ? k1 + 1.0 - k0 : 0x1p24;
        q->jstop[l] = (float)(reverse ? k1 - first : last - k0);
        q->jend[l] = (float)end;
    }
    for (int a = 0; a < 3; a++)
        for (int l = 0; l < SC_SETUP; l++) {
            const double k = reverse ? b->k1[l] : b->k0[l];
            const double p = b->origin[a][l] + (k * dt) * b->dir[a][l];
            const double cell = floor(p);
            q->anchor[a][l] = (float)cell;
            q->f[a][l] = (float)(p - cell);
        }
}

/* The clipping planes (segcast.h, "Clipping planes") on the spans of a
 * batch: sc_march_begin's sc_clip_span on each hit ray's span, so that
 * the lanes start on the scalar renderer's lattice points exactly, and
 * their anchors (k0 + m R, see the top) are those of the clipped span. */
static void queue_clip(const sc_render_job *job, pixel_queue *q)
{
    for (int l = 0; l < SC_SETUP; l++) {
        if (!q->hit[l]) continue;
        sc_ray_span s;
        batch_span(&q->batch, l, &s);
        q->hit[l] = sc_clip_span(&job->clip, s.origin, s.dir, job->dt, &s.k0, &s.k1);
        q->batch.k0[l] = (double)s.k0;
        q->batch.k1[l] = (double)s.k1;
    }
}

/* The spans of the tile's next pixels; 0 when the tile has none left. */
static int queue_fill(const sc_render_job *job, pixel_queue *q)
{
    int n = 0;
    for (; n < SC_SETUP && q->y < q->y1; n++) {
        q->px[n] = q->x;
        q->py[n] = q->y;
        if (++q->x == q->x1) {
            q->x = q->x0;
            q->y++;
        }
    }
    if (n == 0) return 0;
    for (int i = n; i < SC_SETUP; i++) { /* padding: the last pixel again */
        q->px[i] = q->px[n - 1];
        q->py[i] = q->py[n - 1];
    }
    rays_setup(job, q->px, q->py, q->hit, &q->batch);
    if (q->clip) queue_clip(job, q);
    queue_start_lanes(job, &q->batch, q);
    q->count = n;
    q->next = 0;
    return 1;
}

static void lane_to_ray(const lanes *L, int l, sc_ray *ray)
{
    sc_ray_start(ray); /* what the lanes do not hold: the lighting (the
                          * _job functions light a ray), no blend */
    if (L->back_to_front) {
        /* The lane's composite as contributions to eq. 3, front first: a
         * reversed lane's first segment, what the lane holds, the open
         * group's segments (as sc_over pushes them). */
        if (L->reverse)
            sc_btf_push(&ray->btf, L->front[0][l], L->front[1][l], L->front[2][l],
                        L->front[3][l]);
        sc_btf_push(&ray->btf, L->c[0][l], L->c[1][l], L->c[2][l], L->a[l]);
        for (int i = 0; i < (int)L->group_n[l]; i++) {
            const double sa = L->group[i][3][l];
            sc_btf_push(&ray->btf, sa * L->group[i][0][l], sa * L->group[i][1][l],
                        sa * L->group[i][2][l], sa);
        }
    } else {
        for (int c = 0; c < 3; c++) ray->c[c] = L->c[c][l];
        ray->a = L->a[l];
    }
    ray->done = L->done[l];
    ray->len = (uint32_t)L->len[l];
    ray->first = L->first[l];
    ray->first_gradient = L->first_g[l];
    ray->last = L->last[l];
    ray->sum = L->sum[l];
    ray->at_first = L->at_first[l];
    ray->at_last = L->at_last[l];
    ray->reduce.value = L->reduced[l] - (double)L->comp[l];
    ray->reduce.weight = L->weight[l];
}

static void ray_to_lane(sc_ray *ray, lanes *L, int l)
{
    double out[4] = {ray->c[0], ray->c[1], ray->c[2], ray->a};
    if (L->back_to_front) sc_btf_result(&ray->btf, out);
    /* A reversed lane composites what lies in front of the ray's
     * composite, the others what lies behind it. */
    for (int c = 0; c < 4; c++) L->front[c][l] = L->reverse ? (float)out[c] : 0.0f;
    L->group_n[l] = 0.0f;
    for (int c = 0; c < 3; c++) L->c[c][l] = L->reverse ? 0.0f : (float)out[c];
    L->a[l] = L->reverse ? 0.0f : (float)out[3];
    L->done[l] = ray->done;
    L->len[l] = (float)ray->len;
    L->first[l] = ray->first;
    L->first_g[l] = ray->first_gradient;
    L->last[l] = ray->last;
    L->sum[l] = (float)ray->sum;
    L->at_first[l] = ray->at_first;
    L->at_last[l] = ray->at_last;
    L->reduced[l] = ray->reduce.value;
    L->comp[l] = 0.0f;
    L->weight[l] = ray->reduce.weight;
}

/* The lattice index of lane l. */
static int64_t lane_k(const lanes *L, int l)
{
    return L->reverse ? L->k_anchor[l] - (int64_t)L->j[l] : L->k_anchor[l] + (int64_t)L->j[l];
}

/* Whether lattice index k lies before lane l's end (k1; k0 back to front). */
static int lane_before_end(const lanes *L, int l, int64_t k)
{
    return L->reverse ? k >= L->span[l].k0 : k <= L->span[l].k1;
}

/* Gives lane l its ray's step dt dir and its anchors' spacing R (in
 * lattice steps), once per ray; the first anchor is set by lane_anchor. */
static void lane_direction(const sc_render_job *job, lanes *L, int l)
{
    const sc_ray_span *span = &L->span[l];
    float d_max = 0.0f;
    for (int a = 0; a < 3; a++) {
        float d = (float)(job->dt * span->dir[a]);
        L->d[a][l] = L->reverse ? -d : d;
        d = d < 0.0f ? -d : d;
        d_max = d > d_max ? d : d_max;
    }
    int64_t reach = (int64_t)1 << 22;
    if ((double)d_max * (double)reach > SC_ANCHOR_REACH)
        reach = (int64_t)(SC_ANCHOR_REACH / (double)d_max);
    L->reach[l] = reach < 1 ? 1 : reach;
    L->k_anchor[l] = INT64_MIN; /* no anchor yet */
}

/* Puts lane l at lattice index k of its span, with the anchor of k's
 * block (see the top; back to front the blocks count down from k1): the
 * current one while k is in its block. */
static void lane_anchor(const sc_render_job *job, lanes *L, int l, int64_t k)
{
    const sc_ray_span *span = &L->span[l];
    const int64_t reach = L->reach[l];
    const int reverse = L->reverse;
    int64_t ka = L->k_anchor[l];
    if (ka == INT64_MIN || (reverse ? k > ka || ka - k >= reach : k < ka || k - ka >= reach)) {
        ka = reverse ? span->k1 - (span->k1 - k) / reach * reach
                     : span->k0 + (k - span->k0) / reach * reach;
        double t = (double)ka * job->dt;
        for (int a = 0; a < 3; a++) {
            double p = span->origin[a] + t * span->dir[a], cell = floor(p);
            L->anchor[a][l] = (float)cell;
            L->f[a][l] = (float)(p - cell);
        }
        L->k_anchor[l] = ka;
    }
    int64_t last = span->k1 < ka + reach - 1 ? span->k1 : ka + reach - 1;
    int64_t first = span->k0 > ka - reach + 1 ? span->k0 : ka - reach + 1;
    int64_t end = span->k1 + 1 - ka < ((int64_t)1 << 24) ? span->k1 + 1 - ka : (int64_t)1 << 24;
    L->j[l] = (float)(reverse ? ka - k : k - ka);
    L->jstop[l] = (float)(reverse ? ka - first : last - ka);
    L->jend[l] = (float)end;
}

/* Brings a ray at lattice index *k to a point it samples, the way the
 * scalar loops of render_scalar.c treat empty space (sc_accel_next's
 * contract per method, the same counting).  With `empty`, the vector brick
 * test found point *k in an empty brick: it is skipped even where
 * accel.c's double arithmetic puts it, within rounding, in the visible
 * neighbour brick (see the top).  ray: adaptive SRC's open segment, which
 * a skipped run closes; NULL for the other methods and for a fresh ray
 * (none open).  Returns 0 when the ray has ended (past k1, or terminated
 * by closing its segment). */
static int settle(const sc_render_job *job, const sc_ray_span *span, sc_ray *ray,
                  int64_t *k, int empty, sc_counters *cnt)
{
    int64_t at = *k;
    if (at > span->k1) return 0;
    if (!job->accel) return 1;
    int64_t next = sc_accel_next(job, span, at);
    if (next == at && empty) next = sc_accel_next(job, span, at + 1);
    if (job->params.method == SEGCAST_SRC_FIXED) {
        /* Jump to the first segment start at or after next, which may be
         * empty too (fixed_lattice.h). */
        const int64_t n = job->params.fixed_length;
        while (next > at) {
            int64_t jump = sc_fixed_start_at_or_after(next, n);
            int64_t end = jump <= span->k1 ? jump : span->k1 + 1;
            cnt->skipped_samples += (uint64_t)(end - at);
            at = jump;
            if (at > span->k1) break;
            next = sc_accel_next(job, span, at);
        }
    } else if (next > at) {
        cnt->skipped_samples += (uint64_t)((next <= span->k1 ? next : span->k1 + 1) - at);
        /* A skipped run ends the open segment of adaptive SRC. */
        if (job->params.method == SEGCAST_SRC && ray && ray->len > 0 &&
            sc_src_close_job(job, span, ray, cnt)) {
            *k = next;
            return 0;
        }
        at = next;
    }
    *k = at;
    return at <= span->k1;
}

/* settle() back to front (TRC, fixed SRC): brings a ray at *k to the last
 * point at or before it that it samples.  accel.c's walk runs forward; on
 * the mirrored span (dir -> -dir, k -> -k) it runs backward over the same
 * points, bit for bit: origin + (-k dt)(-dir) is origin + (k dt) dir,
 * negation being exact.  So back to front skips exactly what front to back
 * does: for fixed SRC the segments whose start (representative) lies in
 * empty space, counted by their points as settle() counts them. */
static int settle_back(const sc_render_job *job, const sc_ray_span *span, int64_t *k,
                       int empty, sc_counters *cnt)
{
    int64_t at = *k;
    if (at < span->k0) return 0;
    if (!job->accel) return 1;
    sc_ray_span mirror = *span;
    for (int a = 0; a < 3; a++) {
        mirror.dir[a] = -span->dir[a];
        mirror.inv_dir[a] = -span->inv_dir[a];
    }
    mirror.k0 = -span->k1;
    mirror.k1 = -span->k0;
    int64_t next = -sc_accel_next(job, &mirror, -at);
    if (next == at && empty) next = -sc_accel_next(job, &mirror, -(at - 1));
    if (job->params.method == SEGCAST_SRC_FIXED) {
        /* From segment start `at` down to the last start at or before
         * next; the segments between start in empty space.  span->k0 is
         * a start (the second segment's) and next >= k0 - 1 >= 0. */
        const int64_t n = job->params.fixed_length;
        while (next < at) {
            int64_t jump = next / n * n;
            int64_t end = at + n - 1 < span->k1 ? at + n - 1 : span->k1;
            cnt->skipped_samples += (uint64_t)(end - (jump + n) + 1);
            at = jump;
            if (at < span->k0) break;
            next = -sc_accel_next(job, &mirror, -at);
        }
        next = at;
    } else if (next < at) {
        cnt->skipped_samples += (uint64_t)(at - (next >= span->k0 ? next : span->k0 - 1));
    }
    *k = next;
    return next >= span->k0;
}

/* settle() on lane l, and a new anchor where the ray goes on. */
static int lane_settle(const sc_render_job *job, lanes *L, int l, int empty,
                       sc_counters *cnt)
{
    sc_ray ray;
    /* Only adaptive SRC's open segment can change in settle(). */
    const int src = job->params.method == SEGCAST_SRC;
    if (src) lane_to_ray(L, l, &ray);
    int64_t k = lane_k(L, l);
    int on = L->reverse ? settle_back(job, &L->span[l], &k, empty, cnt)
                        : settle(job, &L->span[l], src ? &ray : NULL, &k, empty, cnt);
    if (src) ray_to_lane(&ray, L, l);
    if (on) lane_anchor(job, L, l, k);
    return on;
}

/* Pixel (x, y) of the job's image. */
SC_INLINE float *job_pixel(const sc_render_job *job, uint32_t x, uint32_t y)
{
    return job->rgba + 4 * ((size_t)y * job->width + x);
}

/* The pixel of a queued ray without a sample (sc_ray_output of an empty
 * ray): the background, or 0 for the sampling benchmark's sums. */
static void queue_write_empty(const sc_render_job *job, const pixel_queue *q, int i,
                              int sums_only)
{
    float *out = job_pixel(job, q->px[i], q->py[i]);
    for (int c = 0; c < 4; c++) out[c] = sums_only ? 0.0f : job->params.background[c];
}

/* sc_ray_output of lane l's composited ray (its doubles are the lane's
 * floats; a reversed lane's first segment goes over them, eq. 10) into
 * out. */
static void lane_write(const sc_render_job *job, const lanes *L, int l, float *out)
{
    double ray[4] = {L->c[0][l], L->c[1][l], L->c[2][l], L->a[l]};
    if (L->reverse) {
        double front[1][4] = {{L->front[0][l], L->front[1][l], L->front[2][l], L->front[3][l]}};
        sc_btf_fold(front, 1, ray, ray);
    }
    const double t = 1.0 - ray[3];
    const float *bg = job->params.background;
    for (int c = 0; c < 3; c++) out[c] = (float)(ray[c] + t * (double)bg[c]);
    out[3] = (float)(ray[3] + t * (double)bg[3]);
}

/* Writes lane l's pixel (closing an open segment first). */
static void lane_output(const sc_render_job *job, lanes *L, int l, sc_counters *cnt)
{
    float *out = job_pixel(job, L->px[l], L->py[l]);
    if (L->sums_only) { /* the sampling benchmark: the sum in c[0] */
        out[0] = L->c[0][l];
        out[1] = out[2] = out[3] = 0.0f;
        return;
    }
    if ((job->params.method == SEGCAST_SRC && L->len[l] > 0.0f && !L->done[l]) ||
        job->params.blend != SC_BLEND_COMPOSITE || L->group_n[l] > 0.0f) {
        /* An open segment, the reduced value, or back to front an open
         * group, to composite first. */
        sc_ray ray;
        lane_to_ray(L, l, &ray);
        sc_ray_finish_job(job, &L->span[l], &ray, cnt);
        sc_ray_output(&ray, &job->params, out);
        return;
    }
    lane_write(job, L, l, out);
}

static void lane_idle(lanes *L, int l)
{
    for (int a = 0; a < 3; a++) L->anchor[a][l] = L->f[a][l] = L->d[a][l] = 0.0f;
    L->j[l] = L->jstop[l] = L->jend[l] = 0.0f;
    L->live &= ~(1u << l);
}

/* Lane l's composition state as sc_ray_start leaves a ray. */
static void lane_fresh(lanes *L, int l)
{
    for (int c = 0; c < 3; c++) L->c[c][l] = 0.0f;
    L->a[l] = L->len[l] = L->sum[l] = 0.0f;
    L->first[l] = L->first_g[l] = L->last[l] = 0.0f;
    L->reduced[l] = L->weight[l] = 0.0;
    L->comp[l] = 0.0f;
    for (int c = 0; c < 4; c++) L->front[c][l] = 0.0f;
    L->group_n[l] = 0.0f;
    L->done[l] = 0;
}

/* Gives lane l the tile's next ray that has a sample to take; pixels
 * without one are written on the way.  Leaves the lane idle at the end.
 * The ray's span is read from the queue, not from the lane's fresh copy
 * (a load from a store just made in another width waits for the store). */
static void lane_refill(const sc_render_job *job, lanes *L, int l, pixel_queue *q,
                        sc_counters *cnt)
{
    while (q->next < q->count || queue_fill(job, q)) {
        const int i = q->next++;
        cnt->rays++;
        L->px[l] = q->px[i];
        L->py[l] = q->py[i];
        if (!q->hit[i]) {
            queue_write_empty(job, q, i, L->sums_only);
            continue;
        }
        sc_ray_span ray_span;
        batch_span(&q->batch, i, &ray_span);
        const sc_ray_span *span = &ray_span;
        L->span[l] = ray_span;
        const int64_t start = L->reverse ? span->k1 : span->k0;
        int64_t k = start;
        int on;
        if (!L->sums_only && job->params.method == SEGCAST_SRC_FIXED) {
            /* Fixed SRC's first segment may start before k0 or take kv
             * (fixed_lattice.h): composited here, in double; the lane
             * then steps the lattice starts j n. */
            sc_ray ray;
            sc_ray_start(&ray);
            k = sc_fixed_first_segment(job, span, &ray, cnt);
            if (L->reverse) {
                /* Back to front the lane steps the starts from the last
                 * one down to k, the second segment's (lanes.reverse). */
                const int64_t n = job->params.fixed_length;
                L->span[l].k0 = k;
                k = span->k1 / n * n;
                on = L->mask_empty ? k >= L->span[l].k0
                                   : settle_back(job, &L->span[l], &k, 0, cnt);
            } else {
                on = L->mask_empty ? k <= span->k1 : settle(job, span, NULL, &k, 0, cnt);
            }
            ray_to_lane(&ray, L, l);
        } else {
            on = L->sums_only || (L->mask_empty ? k <= span->k1
                                  : L->reverse ? settle_back(job, span, &k, 0, cnt)
                                               : settle(job, span, NULL, &k, 0, cnt));
            lane_fresh(L, l);
        }
        if (on) {
            /* As computed for the batch (fixed SRC starts at a later
             * segment, and back to front its lane's span is cut). */
            if (k == start && job->params.method != SEGCAST_SRC_FIXED) {
                for (int a = 0; a < 3; a++) {
                    L->d[a][l] = q->d[a][i];
                    L->anchor[a][l] = q->anchor[a][i];
                    L->f[a][l] = q->f[a][i];
                }
                L->reach[l] = (int64_t)q->reach[i];
                L->k_anchor[l] = k;
                L->j[l] = 0.0f;
                L->jstop[l] = q->jstop[i];
                L->jend[l] = q->jend[i];
            } else {
                lane_direction(job, L, l);
                lane_anchor(job, L, l, k);
            }
            L->live |= 1u << l;
            return;
        }
        lane_output(job, L, l, cnt);
    }
    lane_idle(L, l);
}

/* Whether TRC and fixed SRC keep lanes in empty bricks in the vector loop.
 * At fine steps a lane whose next point lies in an empty brick leaves the
 * loop, and sc_accel_next crosses the empty run, whole boxes of bricks per
 * lookup.  At steps of a brick or more a ray's points lie in different
 * bricks and the walk would look up each point's brick (accel.c), which
 * the loop's gather has already done: there a point in an empty brick is
 * taken, composites nothing (its value lies in the brick's transparent
 * range: alpha is 0 exactly) and is counted as skipped, and no ray leaves
 * the loop for empty space. */
static int uses_brick_mask(const sc_render_job *job)
{
    if (!job->accel || job->params.method == SEGCAST_SRC) return 0;
    const double *sp = job->volume->spacing;
    const double max_sp = fmax(sp[0], fmax(sp[1], sp[2]));
    sc_accel_bricks b;
    sc_accel_get_bricks(job, &b);
    return job->dt / max_sp >= (double)(1u << b.log2_size);
}

/* The tile's pixels, none set up yet. */
static void queue_start(const sc_render_job *job, pixel_queue *q, uint32_t x0, uint32_t y0,
                        uint32_t x1, uint32_t y1, int sums_only)
{
    q->x0 = x0;
    q->x1 = x1;
    q->y1 = y1;
    q->x = x0;
    q->y = y0;
    q->count = q->next = 0;
    q->clip = !sums_only && job->clip.count > 0;
}

static void lanes_start(const sc_render_job *job, lanes *L, pixel_queue *q,
                        uint32_t x0, uint32_t y0, uint32_t x1, uint32_t y1,
                        int sums_only, sc_counters *cnt)
{
    memset(L, 0, sizeof *L);
    L->sums_only = sums_only;
    L->back_to_front = !sums_only && job->params.back_to_front;
    L->reverse = q->reverse = L->back_to_front && job->params.method != SEGCAST_SRC;
    L->mask_empty = !sums_only && uses_brick_mask(job);
    L->early_stop = L->back_to_front ? INFINITY : (float)job->params.early_stop;
    queue_start(job, q, x0, y0, x1, y1, sums_only);
    for (int l = 0; l < SC_W; l++) lane_refill(job, L, l, q, cnt);
}

/* Lane l had an event in the inner loop: it terminated, passed its stop
 * step (k1, or its anchor's reach), or its next sample lies in an empty
 * brick.  Continue it (a new anchor, or across empty space), or finish it
 * and give the lane the next ray. */
static void lane_event(const sc_render_job *job, lanes *L, int l, pixel_queue *q,
                       sc_counters *cnt)
{
    if (!L->sums_only && L->a[l] >= L->early_stop) {
        L->done[l] = 1;
        cnt->terminated_rays++;
    } else if (L->j[l] > L->jstop[l]) {
        int64_t k = lane_k(L, l);
        if (lane_before_end(L, l, k)) {
            lane_anchor(job, L, l, k);
            return;
        }
    } else if (lane_settle(job, L, l, 1, cnt)) {
        return;
    }
    lane_output(job, L, l, cnt);
    lane_refill(job, L, l, q, cnt);
}

static unsigned popcount(unsigned bits) { return (unsigned)__builtin_popcount(bits); }

/* The vectors of a packet that all methods use. */
typedef struct packet {
    vf anchor[3], f[3], d[3], j, jstop, jend, c[3], a;
} packet;

static inline void packet_load(packet *p, const lanes *L)
{
    for (int a = 0; a < 3; a++) {
        p->anchor[a] = vf_load(L->anchor[a]);
        p->f[a] = vf_load(L->f[a]);
        p->d[a] = vf_load(L->d[a]);
        p->c[a] = vf_load(L->c[a]);
    }
    p->j = vf_load(L->j);
    p->jstop = vf_load(L->jstop);
    p->jend = vf_load(L->jend);
    p->a = vf_load(L->a);
}

/* Only what the inner loops change. */
static inline void packet_store(const packet *p, lanes *L)
{
    for (int a = 0; a < 3; a++) vf_store(L->c[a], p->c[a]);
    vf_store(L->j, p->j);
    vf_store(L->a, p->a);
}

/* The packet's current points, relative to their anchors. */
SC_INLINE void packet_position(const packet *p, vf s[3])
{
    SC_UNROLL
    for (int a = 0; a < 3; a++) s[a] = vf_madd(p->j, p->d[a], p->f[a]);
}

/* Eq. 2 / eq. 9: C += (1 - A) SA rgb, A += (1 - A) SA.  A (not the
 * transmittance 1 - A) is accumulated: faint rays, whose A stays small,
 * keep their digits (1 - A near 1 would lose them at every step).  The
 * price: A rounds to 1 once 1 - A is below 2^-25, which stops a ray also
 * with early_stop = 1 where nothing behind it could change the image by
 * more than that. */
SC_INLINE void packet_over(packet *p, vf sa, const vf rgb[3])
{
    vf w = vf_mul(vf_sub(vf_set1(1.0f), p->a), sa);
    SC_UNROLL
    for (int c = 0; c < 3; c++) p->c[c] = vf_madd(w, rgb[c], p->c[c]);
    p->a = vf_add(p->a, w);
}

/* Eq. 3 (back to front, the packet's points taken from the back): the
 * point's contribution goes over what lies behind it, C = SA rgb + (1 - SA)
 * C, A = SA + (1 - SA) A -- kernel/blend.h's sc_btf_fold, one contribution
 * at a time. */
SC_INLINE void packet_under(packet *p, vf sa, const vf rgb[3])
{
    vf t = vf_sub(vf_set1(1.0f), sa);
    SC_UNROLL
    for (int c = 0; c < 3; c++) p->c[c] = vf_madd(t, p->c[c], vf_mul(sa, rgb[c]));
    p->a = vf_madd(t, p->a, sa);
}


/* Groups of rays (coarse steps: lanes.mask_empty, TRC front to back).  At
 * steps of a brick or more a ray takes a few points and no settling, so
 * refilling lanes one at a time (lane_refill) cost more than its samples.
 * Instead the lanes take the queue's rays SC_W at a time, in vector
 * loads of what queue_start_lanes computed, run until every ray of the
 * group has ended (a lane that ends sits masked) and are written out
 * together.  Each lane's ray takes the same points with the same
 * arithmetic as with lane_refill, so images and statistics do not change.
 * Rays of a group are neighbours in a row, so their lengths differ little.
 *
 * lanes_take_group gives the lanes the queue's rays g .. g + SC_W - 1
 * (those below q->count; SC_SETUP is a multiple of SC_W) and returns the
 * lanes with a ray to march; pixels without a sample get the background
 * at once, lanes without a ray sit at the origin with a zero direction.
 * A lane's span (for a new anchor, lane_group_anchor) stays in the queue,
 * which is not refilled while the group runs. */
static unsigned lanes_take_group(const sc_render_job *job, lanes *L, const pixel_queue *q,
                                 int g, sc_counters *cnt)
{
    unsigned live = 0;
    for (int l = 0; l < SC_W && g + l < q->count; l++) {
        const int i = g + l;
        cnt->rays++;
        L->px[l] = q->px[i];
        L->py[l] = q->py[i];
        if (!q->hit[i]) {
            queue_write_empty(job, q, i, 0);
            continue;
        }
        live |= 1u << l;
        L->k_anchor[l] = (int64_t)q->batch.k0[i];
        L->reach[l] = (int64_t)q->reach[i];
    }
    const vm on = m_from_bits(live);
    const vf zero = vf_zero();
    for (int a = 0; a < 3; a++) {
        vf_store(L->anchor[a], vf_blend(on, vf_load(&q->anchor[a][g]), zero));
        vf_store(L->f[a], vf_blend(on, vf_load(&q->f[a][g]), zero));
        vf_store(L->d[a], vf_blend(on, vf_load(&q->d[a][g]), zero));
        vf_store(L->c[a], zero);
    }
    vf_store(L->j, zero);
    vf_store(L->a, zero);
    vf_store(L->jstop, vf_blend(on, vf_load(&q->jstop[g]), zero));
    vf_store(L->jend, vf_blend(on, vf_load(&q->jend[g]), zero));
    L->live = live;
    return live;
}

/* Lane l of group g passed its stop step: a new anchor where its ray goes
 * on (1), or 0 where the ray has ended (lane_event's second case). */
static int lane_group_anchor(const sc_render_job *job, lanes *L, int l, const pixel_queue *q,
                             int g)
{
    batch_span(&q->batch, g + l, &L->span[l]);
    const int64_t k = lane_k(L, l);
    if (!lane_before_end(L, l, k)) return 0;
    lane_anchor(job, L, l, k);
    return 1;
}

/* Writes the pixels of the group's rays (bits of `rays`), counting the
 * terminated ones as lane_event does. */
static void lanes_group_output(const sc_render_job *job, const lanes *L, unsigned rays,
                               sc_counters *cnt)
{
    for (; rays; rays &= rays - 1) {
        const int l = __builtin_ctz(rays);
        cnt->terminated_rays += L->a[l] >= L->early_stop;
        lane_write(job, L, l, job_pixel(job, L->px[l], L->py[l]));
    }
}

/* Composite q (premultiplied, as packet_under leaves it) behind what p
 * holds: C += (1 - A) C_q, A += (1 - A) A_q. */
SC_INLINE void packet_behind(packet *p, const packet *q)
{
    vf t = vf_sub(vf_set1(1.0f), p->a);
    SC_UNROLL
    for (int c = 0; c < 3; c++) p->c[c] = vf_madd(t, q->c[c], p->c[c]);
    p->a = vf_madd(t, q->a, p->a);
}

