/*
 * render_packet.cl -- the same three methods for CPU devices: one
 * work-item casts a packet of 8 horizontally adjacent rays, one per lane of
 * double8 / float8 vectors.
 *
 * Why: a CPU OpenCL driver (PoCL) runs one work-item per SIMD lane only
 * when it can vectorize its work-item loop, and it cannot when every item
 * runs a loop of its own length (render.cl's rays): there each ray is
 * scalar code.  Here the vector code is written out, so the arithmetic of
 * 8 rays runs in one instruction stream (AVX-512 or AVX2 halves), as in
 * lib/simd/render_kernel.h; voxel and table reads stay per lane.
 *
 * Every lane performs exactly the operations of render.cl's functions
 * (which mirror the scalar CPU path) on its own ray, in the same order and
 * precision, and lanes that are not active keep their state through
 * select(); so the images and counters are the pixel kernel's, bit for
 * bit.  A packet steps while any lane is active.
 *
 * Empty-space skipping (render.cl's point_empty) is tested per lane at the
 * top of each step: lanes that stand on empty points move on, each to the
 * end of its brick at once (brick_last8), while the others take their
 * sample in the same step (letting them wait instead measured 5-8 % slower
 * on ch2-anterior).  Requires cl_khr_fp64
 * (lib/opencl.c uses it only then) and is compiled after render.cl, whose
 * functions and macros it uses (the file names sort that way).
 */
#if SC_FP64

#define SC_LANES 8

typedef double8 dv;
typedef float8 fv;
typedef long8 lv;  /* masks over double lanes: -1 true, 0 false */
typedef int8 iv;   /* masks over float lanes */
typedef uint8 uv;

/* Vectors of voxels (SC_VOXEL16: uchar16 ...), and the integer type of two
 * voxels (SC_VOXEL_PAIR, a build option: ushort for uchar ...).  Voxels
 * convert to float exactly (16 bits at most, or float already). */
#define SC_CAT(a, b) a##b
#define SC_XCAT(a, b) SC_CAT(a, b)
#define SC_VOXEL16 SC_XCAT(SC_VOXEL, 16)
#define SC_PAIR8 SC_XCAT(SC_VOXEL_PAIR, 8)
#define SC_AS_PAIR(v) SC_XCAT(as_, SC_VOXEL_PAIR)(v)
#define SC_AS_VOXEL16(v) SC_XCAT(as_, SC_VOXEL16)(v)

/* Code for each lane l of a vector (v.l), written out: OpenCL C cannot
 * index vector components with a variable. */
#define SC_EACH_LANE(X) X(s0) X(s1) X(s2) X(s3) X(s4) X(s5) X(s6) X(s7)

/* The per-sample functions belong inside the step loops. */
#define SC_INLINE static inline __attribute__((always_inline))

/* The packet: spans, lattice positions and the ray state of compose.h. */
typedef struct sc_packet {
    dv ox, oy, oz, dx, dy, dz;
    lv k, k1;
    lv active;
    dv c0, c1, c2, a;
    lv done;
    /* the open adaptive segment */
    uv len;
    fv first, first_gradient, last;
    dv sum;
    /* Work counters, per lane; the others follow from them at the end
     * (registers are scarce): every TF lookup is composited, TRC and fixed
     * SRC look up every sample, a gradient costs 6 samples, a lane that
     * stopped has `done` set. */
    lv samples, tf_lookups, skipped;
} sc_packet;

/* The cells of 8 sample positions (sample.c's axis_cell per axis). */
typedef struct sc_cells8 {
    lv i, j, k;
    fv wx, wy, wz;
} sc_cells8;

static inline lv m64(iv m) { return convert_long8(m); }
static inline iv m32(lv m) { return convert_int8(m); }

/* lattice_position of each lane at its own index k. */
SC_INLINE void positions8(const sc_job *j, const sc_packet *P, lv k, dv *x, dv *y, dv *z)
{
    dv t = convert_double8(k) * j->dt;
    *x = P->ox + t * P->dx;
    *y = P->oy + t * P->dy;
    *z = P->oz + t * P->dz;
}

/* axis_cell, per lane. */
SC_INLINE void axis_cell8(dv x, uint n, lv *i0, fv *w)
{
    if (n == 1) {
        *i0 = (lv)(0);
        *w = (fv)(0.0f);
        return;
    }
    double last = (double)(n - 1);
    x = select((dv)(0.0), x, x >= 0.0); /* NaN, too, goes to 0 */
    x = select(x, (dv)(last), x > last);
    lv i = convert_long8(x); /* floor for x >= 0 */
    dv f = convert_double8(i);
    lv top = f > last - 1.0;
    f = select(f, (dv)(last - 1.0), top);
    i = select(i, (lv)((long)n - 2), top);
    *i0 = i;
    *w = convert_float8(x - f);
}

SC_INLINE void cells8(const sc_job *j, dv x, dv y, dv z, sc_cells8 *c)
{
    axis_cell8(x, j->nx, &c->i, &c->wx);
    axis_cell8(y, j->ny, &c->j, &c->wy);
    axis_cell8(z, j->nz, &c->k, &c->wz);
}

/* point_empty, per lane, for the lanes of m. */
SC_INLINE lv empty8(const sc_job *j, const sc_cells8 *c, lv m)
{
    const long b = j->brick_log2;
    lv brick = (c->i >> b) + (long)j->bricks_x * ((c->j >> b) + (long)j->bricks_y * (c->k >> b));
    uchar8 e;
#define SC_EMPTY(l) e.l = j->empty[brick.l];
    SC_EACH_LANE(SC_EMPTY)
#undef SC_EMPTY
    return m & convert_long8(e != (uchar8)(0));
}

/* sample_trilinear, per lane, at cells c: the reads one lane at a time,
 * the lerps in vectors. */
SC_INLINE fv sample_cells8(const sc_job *j, const sc_cells8 *c)
{
    const lv i = c->i, jj = c->j, k = c->k;
    const fv wx = c->wx, wy = c->wy, wz = c->wz;
    const long nx = j->nx, ny = j->ny;
    const long oy = j->ny > 1 ? nx : 0, oz = j->nz > 1 ? nx * ny : 0;
    lv base = i + nx * (jj + ny * k);
    /* The x neighbours are adjacent (ox = 1: a volume with a dimension of 1
     * has no extent, so no sample, see job_ray): one read of both, as one
     * wider integer (SC_VOXEL_PAIR), split into even (x) and odd (x + 1)
     * halves afterwards. */
    SC_PAIR8 w0, w1, w2, w3;
#define SC_PAIRS(l)                                                              \
    {                                                                            \
        __global const voxel *p = j->volume + base.l;                            \
        w0.l = SC_AS_PAIR(vload2(0, p));                                         \
        w1.l = SC_AS_PAIR(vload2(0, p + oy));                                    \
        w2.l = SC_AS_PAIR(vload2(0, p + oz));                                    \
        w3.l = SC_AS_PAIR(vload2(0, p + oy + oz));                               \
    }
    SC_EACH_LANE(SC_PAIRS)
#undef SC_PAIRS
    SC_VOXEL16 v0 = SC_AS_VOXEL16(w0), v1 = SC_AS_VOXEL16(w1);
    SC_VOXEL16 v2 = SC_AS_VOXEL16(w2), v3 = SC_AS_VOXEL16(w3);
    fv c000 = convert_float8(v0.even), c100 = convert_float8(v0.odd);
    fv c010 = convert_float8(v1.even), c110 = convert_float8(v1.odd);
    fv c001 = convert_float8(v2.even), c101 = convert_float8(v2.odd);
    fv c011 = convert_float8(v3.even), c111 = convert_float8(v3.odd);
    fv c00 = c000 + wx * (c100 - c000);
    fv c10 = c010 + wx * (c110 - c010);
    fv c01 = c001 + wx * (c101 - c001);
    fv c11 = c011 + wx * (c111 - c011);
    fv c0 = c00 + wy * (c10 - c00);
    fv c1 = c01 + wy * (c11 - c01);
    return c0 + wz * (c1 - c0);
}

SC_INLINE fv trilinear8(const sc_job *j, dv x, dv y, dv z)
{
    sc_cells8 c;
    cells8(j, x, y, z, &c);
    return sample_cells8(j, &c);
}

/* gradient_magnitude, per lane. */
SC_INLINE fv gradient8(const sc_job *j, dv x, dv y, dv z)
{
    fv gx = 0.5f * (trilinear8(j, x + 1.0, y, z) - trilinear8(j, x - 1.0, y, z));
    fv gy = 0.5f * (trilinear8(j, x, y + 1.0, z) - trilinear8(j, x, y - 1.0, z));
    fv gz = 0.5f * (trilinear8(j, x, y, z + 1.0) - trilinear8(j, x, y, z - 1.0));
    return convert_float8(sqrt(convert_double8(gx * gx + gy * gy + gz * gz)));
}

/* classify, per lane. */
SC_INLINE fv classify8(const sc_job *j, fv v, fv *r, fv *g, fv *b)
{
    iv nan = isnan(v);
    fv f = (v - j->table_lo) * j->table_scale;
    f = select(f, (fv)(0.0f), f < 0.0f);
    f = select(f, (fv)(j->table_last), f > j->table_last);
    f = select(f, (fv)(0.0f), nan); /* a valid index; the result is replaced */
    uv i = min(convert_uint8(f), (uv)(j->entries - 2));
    fv w = f - convert_float8(i);
    /* Entries i and i + 1 of each lane: one read of 8 floats, the rows of
     * the 8 lanes then transposed into the 8 components. */
    float8 e0, e1, e2, e3, e4, e5, e6, e7;
    e0 = vload8(0, (__global const float *)(j->table + i.s0));
    e1 = vload8(0, (__global const float *)(j->table + i.s1));
    e2 = vload8(0, (__global const float *)(j->table + i.s2));
    e3 = vload8(0, (__global const float *)(j->table + i.s3));
    e4 = vload8(0, (__global const float *)(j->table + i.s4));
    e5 = vload8(0, (__global const float *)(j->table + i.s5));
    e6 = vload8(0, (__global const float *)(j->table + i.s6));
    e7 = vload8(0, (__global const float *)(j->table + i.s7));
    const uint8 pair_lo = (uint8)(0, 8, 1, 9, 4, 12, 5, 13);
    const uint8 pair_hi = (uint8)(2, 10, 3, 11, 6, 14, 7, 15);
    const uint8 quad_lo = (uint8)(0, 1, 8, 9, 4, 5, 12, 13);
    const uint8 quad_hi = (uint8)(2, 3, 10, 11, 6, 7, 14, 15);
    const uint8 half_lo = (uint8)(0, 1, 2, 3, 8, 9, 10, 11);
    const uint8 half_hi = (uint8)(4, 5, 6, 7, 12, 13, 14, 15);
    float8 t0 = shuffle2(e0, e1, pair_lo), t1 = shuffle2(e0, e1, pair_hi);
    float8 t2 = shuffle2(e2, e3, pair_lo), t3 = shuffle2(e2, e3, pair_hi);
    float8 t4 = shuffle2(e4, e5, pair_lo), t5 = shuffle2(e4, e5, pair_hi);
    float8 t6 = shuffle2(e6, e7, pair_lo), t7 = shuffle2(e6, e7, pair_hi);
    float8 u0 = shuffle2(t0, t2, quad_lo), u1 = shuffle2(t0, t2, quad_hi);
    float8 u2 = shuffle2(t1, t3, quad_lo), u3 = shuffle2(t1, t3, quad_hi);
    float8 u4 = shuffle2(t4, t6, quad_lo), u5 = shuffle2(t4, t6, quad_hi);
    float8 u6 = shuffle2(t5, t7, quad_lo), u7 = shuffle2(t5, t7, quad_hi);
    fv r0 = shuffle2(u0, u4, half_lo), r1 = shuffle2(u0, u4, half_hi);
    fv g0 = shuffle2(u1, u5, half_lo), g1 = shuffle2(u1, u5, half_hi);
    fv b0 = shuffle2(u2, u6, half_lo), b1 = shuffle2(u2, u6, half_hi);
    fv a0 = shuffle2(u3, u7, half_lo), a1 = shuffle2(u3, u7, half_hi);
    *r = select(r0 + w * (r1 - r0), (fv)(0.0f), nan);
    *g = select(g0 + w * (g1 - g0), (fv)(0.0f), nan);
    *b = select(b0 + w * (b1 - b0), (fv)(0.0f), nan);
    return select(a0 + w * (a1 - a0), (fv)(0.0f), nan);
}

/* segment_alpha, per lane, for the lanes of m: Horner up to n = 16, the
 * closed form (rare: M or n above 16) one lane at a time. */
SC_INLINE dv segment_alpha8(fv alpha, uv n, iv m)
{
    dv a = convert_double8(alpha);
    dv q = 1.0 - a, w = (dv)(1.0);
    uint n_lanes[SC_LANES];
    int m_lanes[SC_LANES];
    vstore8(n, 0, n_lanes);
    vstore8(m, 0, m_lanes);
    uint most = 0;
    int any_long = 0;
    for (int l = 0; l < SC_LANES; l++) {
        if (!m_lanes[l]) continue;
        if (n_lanes[l] > 16) any_long = 1;
        else if (n_lanes[l] > most) most = n_lanes[l];
    }
    for (uint i = 1; i < most; i++) w = select(w, 1.0 + q * w, m64(i < n));
    dv sa = a * w;
    if (any_long) {
        double s[SC_LANES], al[SC_LANES];
        vstore8(sa, 0, s);
        vstore8(a, 0, al);
        for (int l = 0; l < SC_LANES; l++)
            if (m_lanes[l] && n_lanes[l] > 16) s[l] = segment_opacity(al[l], (double)n_lanes[l]);
        sa = vload8(0, s);
    }
    return sa;
}

/* over, for the lanes of m; returns the lanes that stop. */
SC_INLINE lv over8(sc_packet *P, lv m, fv r, fv g, fv b, dv sa, double early_stop)
{
    dv w = (1.0 - P->a) * sa;
    P->c0 = select(P->c0, P->c0 + w * convert_double8(r), m);
    P->c1 = select(P->c1, P->c1 + w * convert_double8(g), m);
    P->c2 = select(P->c2, P->c2 + w * convert_double8(b), m);
    P->a = select(P->a, P->a + w, m);
    lv stop = m & (P->a >= early_stop);
    P->done |= stop;
    return stop;
}

/* src_close, for the lanes of m. */
SC_INLINE lv close8(const sc_job *j, sc_packet *P, iv m)
{
    fv rep;
    if (j->representative == SC_REP_FIRST) rep = P->first;
    else if (j->representative == SC_REP_MEAN)
        rep = convert_float8(P->sum / convert_double8(P->len)); /* 0/0 only off m */
    else rep = P->last;
    uv n = P->len;
    P->len = select(P->len, (uv)(0), m);
    fv r, g, b;
    fv alpha = classify8(j, rep, &r, &g, &b);
    P->tf_lookups -= m64(m); /* adaptive SRC only reads it */
    return over8(P, m64(m), r, g, b, segment_alpha8(alpha, n, m), j->early_stop);
}

/* One step of every active lane, at its point's cells c. */
SC_INLINE void trc_step8(const sc_job *j, sc_packet *P, const sc_cells8 *c)
{
    fv v = sample_cells8(j, c);
    P->samples -= P->active;
    fv r, g, b;
    fv alpha = classify8(j, v, &r, &g, &b);
    lv stop = over8(P, P->active, r, g, b, convert_double8(alpha), j->early_stop);
    P->k -= P->active; /* only theirs: skipping lanes have moved */
    P->active &= ~stop & (P->k <= P->k1);
}

SC_INLINE void fixed_step8(const sc_job *j, sc_packet *P, const sc_cells8 *c)
{
    const long n = j->fixed_length;
    lv left = P->k1 - P->k + 1;
    uv len = convert_uint8(select((lv)(n), left, left < n));
    fv v = sample_cells8(j, c);
    P->samples -= P->active;
    fv r, g, b;
    fv alpha = classify8(j, v, &r, &g, &b);
    lv stop = over8(P, P->active, r, g, b, segment_alpha8(alpha, len, m32(P->active)),
                    j->early_stop);
    P->k += select((lv)(0), (lv)(n), P->active);
    P->active &= ~stop & (P->k <= P->k1);
}

/* The first lattice segment of each active lane (render.cl's ray_fixed):
 * its sample at rep, its points from k (k0) to next or k1; then the lanes
 * go on at next, a lattice start j n, where fixed_step8 takes over. */
SC_INLINE void fixed_first8(const sc_job *j, sc_packet *P, lv rep, lv next)
{
    lv end = select(next, P->k1 + 1, next > P->k1);
    uv len = convert_uint8(end - P->k);
    dv x, y, z;
    positions8(j, P, rep, &x, &y, &z);
    sc_cells8 c;
    cells8(j, x, y, z, &c);
    lv take = P->active;
    if (j->skipping) {
        lv skip = empty8(j, &c, take);
        P->skipped += select((lv)(0), end - P->k, skip);
        take &= ~skip;
    }
    lv stop = (lv)(0);
    if (any(take)) {
        fv v = sample_cells8(j, &c);
        P->samples -= take;
        fv r, g, b;
        fv alpha = classify8(j, v, &r, &g, &b);
        stop = over8(P, take, r, g, b, segment_alpha8(alpha, len, m32(take)), j->early_stop);
    }
    P->k = select(P->k, next, P->active);
    P->active &= ~stop & (P->k <= P->k1);
}

/* src_push, per lane. */
SC_INLINE void src_step8(const sc_job *j, sc_packet *P, const sc_cells8 *c, dv x, dv y,
                         dv z)
{
    fv v = sample_cells8(j, c);
    P->samples -= P->active;
    fv g = (fv)(0.0f);
    if (j->use_gradient) {
        g = gradient8(j, x, y, z);
    }
    iv act = m32(P->active);
    iv has = act & (P->len > 0u);
    iv similar = has & (fabs(v - P->first) <= j->similarity);
    if (j->use_gradient) similar &= fabs(g - P->first_gradient) <= j->gradient_similarity;
    /* A similar sample extends the segment; a full one closes. */
    P->len = select(P->len, P->len + 1u, similar);
    P->last = select(P->last, v, similar);
    P->sum = select(P->sum, P->sum + convert_double8(v), m64(similar));
    iv closing = (similar & (P->len >= j->max_length)) | (has & ~similar);
    lv stop = (lv)(0);
    if (any(closing)) stop = close8(j, P, closing);
    /* A dissimilar sample (or the first) opens the next segment. */
    iv open = act & ~similar & ~m32(stop);
    P->len = select(P->len, (uv)(1), open);
    P->first = select(P->first, v, open);
    P->last = select(P->last, v, open);
    P->first_gradient = select(P->first_gradient, g, open);
    P->sum = select(P->sum, convert_double8(v), m64(open));
    if (j->max_length <= 1 && any(open)) stop |= close8(j, P, open);
    P->k -= P->active; /* only theirs: skipping lanes have moved */
    P->active &= ~stop & (P->k <= P->k1);
}

/* The lanes of `skip` stand on empty points: they pass them as the
 * method says (render.cl's ray_trc, ray_fixed, ray_src). */
/* The exit of one axis from the box of cells [lo, hi) of a brick, as
 * accel.c's box_last: the ray parameter t at the face it moves towards,
 * infinity when it never leaves on this axis (no motion, or the face is
 * the volume's last cell, where the sampler clamps). */
SC_INLINE dv axis_exit8(dv o, dv d, lv cell_lo, lv cell_hi, uint n)
{
    const double last = (double)(n - 1);
    dv hi = convert_double8(cell_hi), lo = convert_double8(cell_lo);
    dv t = (dv)(INFINITY);
    t = select(t, (hi - o) / d, d > 0.0 && hi < last);
    t = select(t, (lo - o) / d, d < 0.0 && lo > 0.0);
    return t;
}

/* For the lanes of `skip`, which stand at point k in an empty brick: the
 * last point of their span that lies in that same brick, k itself where
 * that cannot be shown.  The points of one brick are one range of k
 * (accel.c: each axis's cell is monotone in k), so when k and the guess
 * both lie in the brick, so does every point between them: the guess from
 * the ray's exit through the brick's faces is checked on its own cells,
 * never trusted. */
SC_INLINE lv brick_last8(const sc_job *j, const sc_packet *P, const sc_cells8 *c, lv skip)
{
    const long b = j->brick_log2;
    lv bx = c->i >> b, by = c->j >> b, bz = c->k >> b;
    dv t = fmin(axis_exit8(P->ox, P->dx, bx << b, (bx + 1) << b, j->nx),
                fmin(axis_exit8(P->oy, P->dy, by << b, (by + 1) << b, j->ny),
                     axis_exit8(P->oz, P->dz, bz << b, (bz + 1) << b, j->nz)));
    /* The last point before the face, less one for the rounding of t. */
    dv k_exit = t / j->dt;
    lv before = k_exit < convert_double8(P->k1);
    lv guess = select(P->k1, convert_long8(select((dv)(0.0), k_exit, before)) - 1, before);
    guess = select(P->k, guess, skip & (guess > P->k));
    dv x, y, z;
    positions8(j, P, guess, &x, &y, &z);
    sc_cells8 g;
    cells8(j, x, y, z, &g);
    lv same = (g.i >> b) == bx & (g.j >> b) == by & (g.k >> b) == bz;
    return select(P->k, guess, same);
}

/* The lanes of `skip` stand on empty points: they pass the empty run up
 * to the end of the brick as the method says (render.cl's ray_trc,
 * ray_fixed, ray_src). */
SC_INLINE void skip_step8(const sc_job *j, sc_packet *P, const sc_cells8 *c, int method,
                          lv skip)
{
    lv last = brick_last8(j, P, c, skip);
    if (method == SC_SRC_FIXED) {
        /* Every segment that starts in [k, last]: the next start after
         * last, the points up to it (or to the span's end) skipped. */
        const long n = j->fixed_length;
        lv next = P->k + ((last - P->k) / n + 1) * n;
        lv end = select(next, P->k1 + 1, next > P->k1);
        P->skipped += select((lv)(0), end - P->k, skip);
        P->k = select(P->k, next, skip);
    } else {
        P->skipped += select((lv)(0), last - P->k + 1, skip);
        /* Adaptive SRC closes the open segment first.  A lane that stops
         * there stays active while its empty run lasts, to count the run
         * as the CPU does; the caller then retires it (P->done). */
        iv closing = m32(skip & ~P->done) & (P->len > 0u);
        if (method == SC_SRC && any(closing)) close8(j, P, closing);
        P->k = select(P->k, last + 1, skip);
    }
}

/* The packet of 8 pixels from x0 in row y (band row band_y). */
static void render_packet(const sc_job *j, int method, uint y_offset,
                          __global float4 *image, __global ulong *counters)
{
    uint x0 = (uint)get_global_id(0) * SC_LANES, band_y = (uint)get_global_id(1);
    uint y = y_offset + band_y;
    if (x0 >= j->width || y >= j->height) return; /* padding of the global size */
    double o[3][SC_LANES], d[3][SC_LANES];
    long k0[SC_LANES], k1[SC_LANES], has[SC_LANES], rep[SC_LANES], next[SC_LANES];
    for (int l = 0; l < SC_LANES; l++) {
        sc_span s;
        has[l] = x0 + l < j->width && job_ray(j, x0 + l, y, &s) ? -1 : 0;
        rep[l] = next[l] = 0;
        if (has[l] && method == SC_SRC_FIXED) rep[l] = fixed_first_rep(j, &s, &next[l]);
        for (int a = 0; a < 3; a++) {
            o[a][l] = has[l] ? s.o[a] : 0.0;
            d[a][l] = has[l] ? s.d[a] : 0.0;
        }
        k0[l] = has[l] ? s.k0 : 0;
        k1[l] = has[l] ? s.k1 : -1;
    }
    sc_packet P;
    P.ox = vload8(0, o[0]);
    P.oy = vload8(0, o[1]);
    P.oz = vload8(0, o[2]);
    P.dx = vload8(0, d[0]);
    P.dy = vload8(0, d[1]);
    P.dz = vload8(0, d[2]);
    P.k = vload8(0, k0);
    P.k1 = vload8(0, k1);
    P.active = vload8(0, has);
    P.c0 = P.c1 = P.c2 = P.a = (dv)(0.0);
    P.done = (lv)(0);
    P.len = (uv)(0);
    P.first = P.first_gradient = P.last = (fv)(0.0f);
    P.sum = (dv)(0.0);
    P.samples = P.tf_lookups = P.skipped = (lv)(0);
    if (method == SC_SRC_FIXED) fixed_first8(j, &P, vload8(0, rep), vload8(0, next));

    while (any(P.active)) {
        dv x, y, z;
        positions8(j, &P, P.k, &x, &y, &z);
        sc_cells8 c;
        cells8(j, x, y, z, &c);
        if (j->skipping) {
            lv skip = empty8(j, &c, P.active);
            if (any(skip)) {
                skip_step8(j, &P, &c, method, skip);
                /* The other lanes sample at their unchanged point (cells
                 * c); a lane that stopped while skipping and now stands on
                 * a visible point retires. */
                lv rest = P.active & ~skip & ~P.done;
                lv later = skip & (P.k <= P.k1);
                if (any(rest)) {
                    P.active = rest;
                    if (method == SC_TRC) trc_step8(j, &P, &c);
                    else if (method == SC_SRC_FIXED) fixed_step8(j, &P, &c);
                    else src_step8(j, &P, &c, x, y, z);
                    P.active |= later;
                } else {
                    P.active = later;
                }
                continue;
            }
            /* A lane stopped while skipping, now at a visible point. */
            P.active &= ~P.done;
            if (!any(P.active)) break;
        }
        if (method == SC_TRC) trc_step8(j, &P, &c);
        else if (method == SC_SRC_FIXED) fixed_step8(j, &P, &c);
        else src_step8(j, &P, &c, x, y, z);
    }
    /* sc_ray_finish: a still open segment of a ray that did not stop. */
    iv finish = m32(vload8(0, has) & ~P.done) & (P.len > 0u);
    if (any(finish)) close8(j, &P, finish);

    /* sc_ray_output, lane by lane. */
    dv t = 1.0 - P.a;
    double c[4][SC_LANES];
    vstore8(P.c0 + t * (double)j->background.x, 0, c[0]);
    vstore8(P.c1 + t * (double)j->background.y, 0, c[1]);
    vstore8(P.c2 + t * (double)j->background.z, 0, c[2]);
    vstore8(P.a + t * (double)j->background.w, 0, c[3]);
    long n[RAY_COUNTERS_CL][SC_LANES];
    lv lookups = method == SC_SRC ? P.tf_lookups : P.samples;
    vstore8(P.samples, 0, n[0]);
    vstore8(method == SC_SRC && j->use_gradient ? 6 * P.samples : (lv)(0), 0, n[1]);
    vstore8(lookups, 0, n[2]);
    vstore8(lookups, 0, n[3]);
    vstore8(-P.done, 0, n[4]);
    vstore8(P.skipped, 0, n[5]);
    for (int l = 0; l < SC_LANES && x0 + l < j->width; l++) {
        size_t pixel = (size_t)band_y * j->width + x0 + l;
        image[pixel] = (float4)((float)c[0][l], (float)c[1][l], (float)c[2][l],
                                (float)c[3][l]);
        for (int q = 0; q < RAY_COUNTERS_CL; q++) counters[RAY_COUNTERS_CL * pixel + q] = n[q][l];
    }
}

#define SC_PACKET_KERNEL(name, method)                                           \
    __kernel void name(SC_KERNEL_ARGS)                                           \
    {                                                                            \
        SC_JOB_INIT(j);                                                          \
        render_packet(&j, method, y_offset, image, counters);                    \
    }

SC_PACKET_KERNEL(sc_packet_trc, SC_TRC)
SC_PACKET_KERNEL(sc_packet_src, SC_SRC)
SC_PACKET_KERNEL(sc_packet_fixed, SC_SRC_FIXED)

#endif /* SC_FP64 */
