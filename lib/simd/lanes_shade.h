/*
 * lanes_shade.h -- gradient shading in float lanes: the gradient of the
 * trilinear field (kernel/sample.h's sc_gradient_vector) and Blinn-Phong
 * with the gradient-opacity factor (kernel/shade.h's sc_shade_sample), for
 * the samples of a packet that the transfer function makes visible.
 *
 * Part of the SIMD ray caster (render_kernel.h, which includes it once per
 * ISA after the ISA file defined the vector types and primitives).
 *
 * The gradient without 6 trilinear samples.  The scalar renderer takes
 *   g_a(x) = (T(x + e_a) - T(x - e_a)) / 2,
 * T the trilinear field.  Away from the volume's faces, x + e_a lies in
 * the cell next to x's with the same weights (an integer shift commutes
 * with trilinear interpolation), so g_a(x) is the trilinear interpolation,
 * over x's cell, of the voxels' central differences
 *   D_a(v) = (v[i + e_a] - v[i - e_a]) / 2.
 * The 8 corners of D_x need the 4 voxels i - 1 .. i + 2 of each of the
 * cell's 4 x rows (two pair gathers per row), which hold the cell itself
 * too; D_y and D_z need one row more on each side in y and z (pairs of 4
 * rows each): 16 pair gathers and 3 trilinear interpolations instead of
 * the 24 gathers and 6 interpolations of 6 samples.  For uint8 volumes the
 * differences (integers in [-255, 255]) are precomputed, three to a 32-bit
 * word (lib/gradients.c: once per volume, 4 bytes a voxel), and the 8
 * corners are 4 pairs of words (render_*.c's pairs_u32).  Measured on
 * ch2-anterior TRC (AVX2, 1 thread, alternating runs, before the
 * pipelined loop of FAST1): shaded / unshaded 2.40 with the 16 pair
 * gathers, 2.12 with 8 gathers of table words, 2.06 with 4 gathers of
 * 64-bit pairs, and with a gradient for free (a stub) 1.12-1.27: loading
 * the differences is most of the cost.  With the pipelined loop (user CPU
 * time, 1 thread, 4 renders a run, medians of 10 runs alternating, AMD
 * EPYC, 2 shared cores): 2.28 with 8 64-bit loads per pair of rows, 2.11
 * with a cell's 4 row pairs loaded per lane from one address
 * (cell_words_u32), 2.01 with the loop's cells passed to the hook instead
 * of a second cells_at, 1.99 with fields scaled in place (no shift down);
 * a later quieter set of 5 runs: 2.31 before, 2.07 after (bench medians
 * 580 / 243 ms before, 521 / 250 ms after): at the 2x bound, not under it.
 * The forms agree up to float
 * rounding (for integer voxels the differences are exact, and both give
 * the same bits).  A gradient is taken for the whole packet when any of
 * its live lanes is visible; on ch2-anterior 21 % of TRC's samples are,
 * so most steps of 8 lanes take one.  A lane whose point is within
 * one voxel of a face (cell 0 or n - 2, where the scalar code clamps
 * x +- e_a into the box) takes the 6 clamped samples instead, as the G
 * criterion does (lanes_sample.h's gradient).
 */

typedef struct shader {
    int shade;            /* Blinn-Phong; else gradient opacity alone */
    int gradient_opacity;
    int inner;            /* every axis has >= 4 voxels: the fast form exists */
    const uint32_t *table; /* job->gradients, or NULL */
    ptrdiff_t row, plane; /* nx, nx ny */
    int power;            /* the specular power as an integer, -1: not one */
    float power_f;
    vf ambient, diffuse, specular, inv_g_ref;
    vf to_light[3], inv_spacing[3], spacing[3];
    vf inner_hi[3];       /* n - 3: the highest cell of the fast form */
} shader;

/* The vectors of a packet's rays (sc_shade_ray): V and H per lane. */
typedef struct shade_rays {
    vf to_eye[3], halfway[3];
} shade_rays;

/* NULL when the job shades nothing: the loops then compile without it. */
static const shader *shader_init(shader *sh, const sc_render_job *job)
{
    if (!job->lit) return NULL;
    const sc_shade *s = &job->shade;
    sh->shade = s->shade;
    sh->gradient_opacity = s->gradient_opacity;
    sh->inner = 1;
    sh->table = job->gradients;
    sh->row = (ptrdiff_t)job->volume->dims[0];
    sh->plane = (ptrdiff_t)job->volume->dims[0] * (ptrdiff_t)job->volume->dims[1];
    for (int a = 0; a < 3; a++) {
        sh->to_light[a] = vf_set1((float)s->to_light[a]);
        sh->inv_spacing[a] = vf_set1((float)s->inv_spacing[a]);
        sh->spacing[a] = vf_set1((float)job->volume->spacing[a]);
        sh->inner_hi[a] = vf_set1((float)job->volume->dims[a] - 3.0f);
        if (job->volume->dims[a] < 4) sh->inner = 0;
    }
    sh->ambient = vf_set1((float)s->ambient);
    sh->diffuse = vf_set1((float)s->diffuse);
    sh->specular = vf_set1((float)s->specular);
    sh->inv_g_ref = vf_set1((float)s->inv_g_ref);
    sh->power_f = (float)s->specular_power;
    sh->power = s->specular_power == floor(s->specular_power) && s->specular_power <= 1024.0
                    ? (int)s->specular_power : -1;
    return sh;
}

/* sc_shade_ray_setup for the packet's rays, from their steps d = dt dir
 * (index units; the direction in the volume's frame is dir times the
 * spacing, normalised: dt cancels). */
SC_INLINE void shade_rays_init(const shader *sh, const vf d[3], shade_rays *r)
{
    const vf zero = vf_zero();
    vf w[3], len2 = zero, h2 = zero;
    SC_UNROLL
    for (int a = 0; a < 3; a++) {
        w[a] = vf_mul(d[a], sh->spacing[a]);
        len2 = vf_madd(w[a], w[a], len2);
    }
    /* Idle lanes have d = 0: their (unused) vectors stay finite. */
    vm moving = vf_gt(len2, zero);
    vf inv = vf_blend(moving, vf_div(vf_set1(-1.0f), vf_sqrt(len2)), zero);
    SC_UNROLL
    for (int a = 0; a < 3; a++) {
        r->to_eye[a] = vf_mul(w[a], inv);
        r->halfway[a] = vf_add(sh->to_light[a], r->to_eye[a]);
        h2 = vf_madd(r->halfway[a], r->halfway[a], h2);
    }
    vf hinv = vf_blend(vf_gt(h2, zero), vf_div(vf_set1(1.0f), vf_sqrt(h2)), zero);
    SC_UNROLL
    for (int a = 0; a < 3; a++) r->halfway[a] = vf_mul(r->halfway[a], hinv);
}

/* The voxel pair (v[off], v[off + 1]) of each lane, off >= 2. */
SC_INLINE void pair_at(const vol_access *va, vi off, vf *lo, vf *hi)
{
    switch (va->type) {
    case SEGCAST_UINT8: pairs_u8_from2(va->data, vi_add(off, vi_set1(-2)), lo, hi); break;
    case SEGCAST_UINT16: pairs_u16(va->data, off, lo, hi); break;
    case SEGCAST_INT16: pairs_i16(va->data, off, lo, hi); break;
    default: pairs_f32(va->data, off, lo, hi); break;
    }
}

/* The fast form (see the top) at the cells c; lanes near a face are
 * recomputed by the caller.  Every read lies in the volume: the table has
 * a word for every voxel, and the voxels are read at the cells clamped
 * into [1, n - 3]. */
SC_INLINE void gradient_inner(const shader *sh, const vol_access *va, const cells *c,
                              vm need, vf g[3])
{
    const vf one = vf_set1(1.0f), half = vf_set1(0.5f);
    const vi row = va->row, plane = va->plane;
    /* The table is read at the cell's own offset (the sampler's). */
    vi o = c->o;
    if (!sh->table) {
        SC_UNROLL
        for (int a = 0; a < 3; a++) {
            vi ca = vf_to_vi(vf_min(vf_max(c->cf[a], one), sh->inner_hi[a]));
            o = a == 0 ? ca : vi_add(o, vi_mullo(ca, a == 1 ? row : plane));
        }
    }
    const vf wx = c->w[0], wy = c->w[1], wz = c->w[2];
#define SC_TRI(d) trilinear(d[0][0][0], d[1][0][0], d[0][1][0], d[1][1][0], d[0][0][1], \
                            d[1][0][1], d[0][1][1], d[1][1][1], wx, wy, wz)
    if (sh->table) { /* the packed differences at the 8 corners */
        const vi top10 = vi_set1((int32_t)0xffc00000u), top12 = vi_set1((int32_t)0xfff00000u);
        vf d[3][2][2][2];
        vi lo[4], hi[4];
#ifdef SC_HAS_CELL_WORDS_U32
        (void)need;
        cell_words_u32(sh->table, o, sh->row, sh->plane, lo, hi);
#else
        SC_UNROLL
        for (int k = 0; k < 4; k++)
            pairs_u32(sh->table, vi_add(o, vi_add(k & 1 ? row : vi_set1(0), k & 2 ? plane : vi_set1(0))),
                      need, &lo[k], &hi[k]);
#endif
        SC_UNROLL
        for (int k = 0; k < 4; k++) {
            const int y = k & 1, z = k >> 1;
            const vi w[2] = {lo[k], hi[k]};
            SC_UNROLL
            for (int x = 0; x < 2; x++) {
                /* Each field at the top of its lane, the bits below it
                 * cleared: 2^22 D_x, 2^22 D_y and 2^20 D_z, exact as
                 * floats (10 and 12 significant bits). */
                d[0][x][y][z] = vi_to_vf(vi_sll(w[x], 22));
                d[1][x][y][z] = vi_to_vf(vi_and(vi_sll(w[x], 12), top10));
                d[2][x][y][z] = vi_to_vf(vi_and(w[x], top12));
            }
        }
        /* Scaling by a power of 2 commutes exactly with the trilinear
         * interpolation (no overflow or subnormal here), so these are the
         * bits of 1/2 times the interpolated differences. */
        const vf unscale[3] = {vf_set1(0x1p-23f), vf_set1(0x1p-23f), vf_set1(0x1p-21f)};
        SC_UNROLL
        for (int a = 0; a < 3; a++) g[a] = vf_mul(unscale[a], SC_TRI(d[a]));
        return;
    }
    const vi minus_row = vi_mullo(row, vi_set1(-1));
    const vi minus_plane = vi_mullo(plane, vi_set1(-1));
    /* v[x][y][z] for x in -1..2 (i - 1 .. i + 2), y, z in 0..1: the x rows. */
    vf v[4][2][2];
    SC_UNROLL
    for (int z = 0; z < 2; z++)
        SC_UNROLL
        for (int y = 0; y < 2; y++) {
            vi r = vi_add(o, vi_add(y ? row : vi_set1(0), z ? plane : vi_set1(0)));
            pair_at(va, vi_add(r, vi_set1(-1)), &v[0][y][z], &v[1][y][z]);
            pair_at(va, vi_add(r, vi_set1(1)), &v[2][y][z], &v[3][y][z]);
        }
    /* The rows y - 1, y + 2 (at z, z + 1) and z - 1, z + 2 (at y, y + 1). */
    vf ym[2][2], yp[2][2], zm[2][2], zp[2][2]; /* [x][other axis] */
    SC_UNROLL
    for (int k = 0; k < 2; k++) {
        vi rz = vi_add(o, k ? plane : vi_set1(0)), ry = vi_add(o, k ? row : vi_set1(0));
        pair_at(va, vi_add(rz, minus_row), &ym[0][k], &ym[1][k]);
        pair_at(va, vi_add(rz, vi_add(row, row)), &yp[0][k], &yp[1][k]);
        pair_at(va, vi_add(ry, minus_plane), &zm[0][k], &zm[1][k]);
        pair_at(va, vi_add(ry, vi_add(plane, plane)), &zp[0][k], &zp[1][k]);
    }
    /* The central differences at the cell's corners [x][y][z]. */
    vf dx[2][2][2], dy[2][2][2], dz[2][2][2];
    SC_UNROLL
    for (int x = 0; x < 2; x++)
        SC_UNROLL
        for (int y = 0; y < 2; y++)
            SC_UNROLL
            for (int z = 0; z < 2; z++) {
                dx[x][y][z] = vf_sub(v[x + 2][y][z], v[x][y][z]);
                dy[x][y][z] = vf_sub(y ? yp[x][z] : v[x + 1][1][z], y ? v[x + 1][0][z] : ym[x][z]);
                dz[x][y][z] = vf_sub(z ? zp[x][y] : v[x + 1][y][1], z ? v[x + 1][y][0] : zm[x][y]);
            }
    g[0] = vf_mul(half, SC_TRI(dx));
    g[1] = vf_mul(half, SC_TRI(dy));
    g[2] = vf_mul(half, SC_TRI(dz));
#undef SC_TRI
}

/* sc_gradient_vector at the packet's current points (cells c): the fast
 * form, and the 6 clamped samples for lanes near a face among `need` (the
 * points' positions are worked out only for those). */
SC_INLINE void gradient_vector(const shader *sh, const vol_access *va, const packet *p,
                               const cells *c, unsigned need, vf g[3])
{
    vf s[3];
    if (!sh->inner) {
        packet_position(p, s);
        gradient_vector_clamped(va, p->anchor, s, g);
        return;
    }
    const vf one = vf_set1(1.0f);
    gradient_inner(sh, va, c, m_from_bits(need), g);
    vm near_face = m_from_bits(0);
    SC_UNROLL
    for (int a = 0; a < 3; a++)
        near_face = m_or(near_face, m_or(vf_lt(c->cf[a], one), vf_gt(c->cf[a], sh->inner_hi[a])));
    if (!(m_bits(near_face) & need)) return;
    vf clamped[3];
    packet_position(p, s);
    gradient_vector_clamped(va, p->anchor, s, clamped);
    SC_UNROLL
    for (int a = 0; a < 3; a++) g[a] = vf_blend(near_face, clamped[a], g[a]);
}

/* x^p for x in [0, 1]: by squaring for an integer p (as exact as pow to
 * a few ulp), else per lane. */
SC_INLINE vf power(const shader *sh, vf x)
{
    if (sh->power >= 0) {
        vf r = vf_set1(1.0f), b = x;
        for (int p = sh->power; p; p >>= 1) {
            if (p & 1) r = vf_mul(r, b);
            if (p > 1) b = vf_mul(b, b);
        }
        return r;
    }
    float xl[SC_W];
    vf_store(xl, x);
    for (int l = 0; l < SC_W; l++) xl[l] = powf(xl[l], sh->power_f);
    return vf_load(xl);
}

/* sc_shade_sample on the lanes in `visible` (alpha > 0) of the packet's
 * current points: their gradient, then the gradient-opacity factor and
 * Blinn-Phong; rgb becomes the lit colour; returns the opacity.  The
 * other lanes keep theirs.  Counts 6 gradient samples per visible lane,
 * as the scalar renderer does. */
SC_INLINE vf shade_lanes(const shader *sh, const shade_rays *r, const vol_access *va,
                         const packet *p, const cells *c, vf rgb[3], vf alpha,
                         unsigned visible, sc_counters *cnt)
{
    if (!visible) return alpha;
    cnt->gradient_samples += 6 * (uint64_t)popcount(visible);
    const vm vis = m_from_bits(visible);
    const vf zero = vf_zero(), one = vf_set1(1.0f);
    vf g[3];
    gradient_vector(sh, va, p, c, visible, g);
    if (sh->gradient_opacity) {
        vf m = vf_mul(vf_sqrt(vf_madd(g[0], g[0], vf_madd(g[1], g[1], vf_mul(g[2], g[2])))),
                      sh->inv_g_ref);
        alpha = vf_blend(m_and(vis, vf_lt(m, one)), vf_mul(alpha, m), alpha);
    }
    if (!sh->shade) return alpha;
    vf n[3], len2 = zero, n_v = zero;
    SC_UNROLL
    for (int a = 0; a < 3; a++) {
        n[a] = vf_mul(g[a], sh->inv_spacing[a]);
        len2 = vf_madd(n[a], n[a], len2);
        n_v = vf_madd(n[a], r->to_eye[a], n_v);
    }
    /* Two-sided: the normal faces the viewer; a zero gradient lights
     * nothing but the ambient term. */
    vm has_normal = vf_gt(len2, zero);
    vf inv = vf_div(vf_blend(vf_lt(n_v, zero), vf_set1(-1.0f), one), vf_sqrt(len2));
    vf n_l = zero, n_h = zero;
    SC_UNROLL
    for (int a = 0; a < 3; a++) {
        vf u = vf_mul(n[a], inv);
        n_l = vf_madd(u, sh->to_light[a], n_l);
        n_h = vf_madd(u, r->halfway[a], n_h);
    }
    vm lit = m_and(has_normal, vf_gt(n_l, zero));
    vf diffuse = vf_blend(lit, n_l, zero);
    vm highlight = m_and(lit, vf_gt(n_h, zero));
    vf specular = zero;
    if (m_bits(m_and(highlight, vis))) specular = vf_blend(highlight, power(sh, vf_max(n_h, zero)), zero);
    vf k = vf_madd(sh->diffuse, diffuse, sh->ambient), add = vf_mul(sh->specular, specular);
    /* Lanes that are not visible get finite colours too (their gradient
     * may be NaN, their lighting is then ambient only), which they
     * composite with opacity 0. */
    SC_UNROLL
    for (int ch = 0; ch < 3; ch++) rgb[ch] = vf_min(vf_madd(k, rgb[ch], add), one);
    return alpha;
}

/* The hook of the TRC and fixed SRC loops: shade_lanes on the live lanes
 * of the packet's current points that are visible; c: their cells, which
 * the loop has at hand from the sample (no second cells_at). */
SC_INLINE vf shade_points_at(const shader *sh, const shade_rays *sr, const vol_access *va,
                             const packet *p, const cells *c, vf rgb[3], vf alpha,
                             unsigned live, sc_counters *cnt)
{
    const unsigned visible = m_bits(vf_gt(alpha, vf_zero())) & live;
    if (!visible) return alpha;
    return shade_lanes(sh, sr, va, p, c, rgb, alpha, visible, cnt);
}

/* shade_points_at where the cells are not at hand (SRC's blocks). */
SC_INLINE vf shade_points(const shader *sh, const shade_rays *sr, const vol_access *va,
                          const packet *p, vf rgb[3], vf alpha, unsigned live,
                          sc_counters *cnt)
{
    if (!(m_bits(vf_gt(alpha, vf_zero())) & live)) return alpha;
    vf s[3];
    packet_position(p, s);
    cells c;
    cells_at(va, p->anchor, s, &c);
    return shade_points_at(sh, sr, va, p, &c, rgb, alpha, live, cnt);
}
