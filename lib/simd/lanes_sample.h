/*
 * lanes_sample.h -- trilinear sampling of SC_W points in float lanes
 * (sc_sample_trilinear), and the gradient magnitude of the G criterion.
 *
 * Part of the SIMD ray caster (render_kernel.h, which includes it once per
 * ISA after the ISA file defined the vector types and primitives).
 */

typedef struct vol_access {
    const void *data;
    segcast_dtype type;
    vf cell_max[3];  /* n - 2: the highest cell */
    vi row, plane;   /* nx, nx ny: 32-bit element offsets */
} vol_access;

/* The gathers take 32-bit element offsets; larger volumes (more than 2^31
 * voxels), and those with nothing to sample, are left to the scalar
 * renderer (sc_simd_takes_volume, which segcast_render asks too). */
static int volume_fits(const segcast_volume *v)
{
    return sc_simd_takes_volume(v->dims);
}

static void vol_access_init(vol_access *va, const segcast_volume *v)
{
    va->data = v->data;
    va->type = v->type;
    for (int a = 0; a < 3; a++) va->cell_max[a] = vf_set1((float)(v->dims[a] - 2));
    va->row = vi_set1((int32_t)v->dims[0]);
    va->plane = vi_set1((int32_t)(v->dims[0] * v->dims[1]));
}

/* sample.c's axis_cell on x = anchor + s: the cell anchor + floor(s)
 * (exact: integers below 2^24) and the weight s - floor(s) (exact); below
 * the volume cell 0 with weight 0, at or past the last voxel the last cell
 * with weight 1, as the scalar clamp of x into [0, n - 1] gives. */
SC_INLINE void axis_cell(vf anchor, vf s, vf cell_max, vf *cf, vi *c, vf *w)
{
    const vf zero = vf_zero();
    vf fl = vf_floor(s);
    vf cell = vf_add(anchor, fl);
    vf frac = vf_sub(s, fl);
    frac = vf_blend(vf_gt(cell, cell_max), vf_set1(1.0f), frac);
    frac = vf_blend(vf_lt(cell, zero), zero, frac);
    *cf = vf_min(vf_max(cell, zero), cell_max);
    *c = vf_to_vi(*cf);
    *w = frac;
}

SC_INLINE vf lerp(vf a, vf b, vf w) { return vf_madd(w, vf_sub(b, a), a); }

/* SC_TRILINEAR's lerps: along x, then y, then z. */
SC_INLINE vf trilinear(vf c000, vf c100, vf c010, vf c110, vf c001, vf c101, vf c011,
                       vf c111, vf wx, vf wy, vf wz)
{
    vf c00 = lerp(c000, c100, wx), c10 = lerp(c010, c110, wx);
    vf c01 = lerp(c001, c101, wx), c11 = lerp(c011, c111, wx);
    vf c0 = lerp(c00, c10, wy), c1 = lerp(c01, c11, wy);
    return lerp(c0, c1, wz);
}

/* The cells (lower voxels) of SC_W points and their weights. */
typedef struct cells {
    vf cf[3];  /* the cells as floats (exact) */
    vi c[3];
    vf w[3];
    vi o;      /* c[0] + c[1] nx + c[2] nx ny: the cell's voxel offset */
} cells;

SC_INLINE void cells_at(const vol_access *va, const vf anchor[3], const vf s[3], cells *c)
{
    SC_UNROLL
    for (int a = 0; a < 3; a++) axis_cell(anchor[a], s[a], va->cell_max[a], &c->cf[a], &c->c[a], &c->w[a]);
    c->o = vi_add(c->c[0], vi_add(vi_mullo(c->c[1], va->row), vi_mullo(c->c[2], va->plane)));
}

/* sc_sample_trilinear of the points of c. */
SC_INLINE vf sample_cells(const vol_access *va, const cells *c)
{
    const vf wx = c->w[0], wy = c->w[1], wz = c->w[2];
    const vi o00 = c->o;
    vf c000, c100, c010, c110, c001, c101, c011, c111;
    if (va->type == SEGCAST_UINT8) {
        /* 8-bit pairs are read as the upper half of the 32 bits that end
         * at off + 1 (never past the volume), which needs off >= 2: true
         * for every row but the first two voxels (rows y and z above 0
         * start at off >= nx >= 2). */
        vi m00 = vi_add(o00, vi_set1(-2));
        vi m10 = vi_add(m00, va->row), m01 = vi_add(m00, va->plane);
        vi m11 = vi_add(m10, va->plane);
        if (vi_signs(m00)) pairs_u8(va->data, o00, &c000, &c100);
        else pairs_u8_from2(va->data, m00, &c000, &c100);
        pairs_u8_from2(va->data, m10, &c010, &c110);
        pairs_u8_from2(va->data, m01, &c001, &c101);
        pairs_u8_from2(va->data, m11, &c011, &c111);
        return trilinear(c000, c100, c010, c110, c001, c101, c011, c111, wx, wy, wz);
    }
    vi o10 = vi_add(o00, va->row), o01 = vi_add(o00, va->plane);
    vi o11 = vi_add(o10, va->plane);
    switch (va->type) {
    case SEGCAST_UINT16:
        pairs_u16(va->data, o00, &c000, &c100);
        pairs_u16(va->data, o10, &c010, &c110);
        pairs_u16(va->data, o01, &c001, &c101);
        pairs_u16(va->data, o11, &c011, &c111);
        break;
    case SEGCAST_INT16:
        pairs_i16(va->data, o00, &c000, &c100);
        pairs_i16(va->data, o10, &c010, &c110);
        pairs_i16(va->data, o01, &c001, &c101);
        pairs_i16(va->data, o11, &c011, &c111);
        break;
    default: /* SEGCAST_FLOAT32: volume.c admits no other type */
        pairs_f32(va->data, o00, &c000, &c100);
        pairs_f32(va->data, o10, &c010, &c110);
        pairs_f32(va->data, o01, &c001, &c101);
        pairs_f32(va->data, o11, &c011, &c111);
        break;
    }
    return trilinear(c000, c100, c010, c110, c001, c101, c011, c111, wx, wy, wz);
}

/* sc_sample_trilinear at SC_W points anchor + s. */
SC_INLINE vf sample(const vol_access *va, const vf anchor[3], const vf s[3])
{
    cells c;
    cells_at(va, anchor, s, &c);
    return sample_cells(va, &c);
}

/* sc_gradient_vector: central differences one voxel apart, the points
 * clamped into the box as the scalar sampler clamps them. */
SC_INLINE void gradient_vector_clamped(const vol_access *va, const vf anchor[3], const vf s[3],
                                       vf g[3])
{
    const vf one = vf_set1(1.0f), half = vf_set1(0.5f);
    SC_UNROLL
    for (int a = 0; a < 3; a++) {
        vf up[3] = {s[0], s[1], s[2]}, down[3] = {s[0], s[1], s[2]};
        up[a] = vf_add(s[a], one);
        down[a] = vf_sub(s[a], one);
        g[a] = vf_mul(half, vf_sub(sample(va, anchor, up), sample(va, anchor, down)));
    }
}

/* sc_gradient_magnitude. */
SC_INLINE vf gradient(const vol_access *va, const vf anchor[3], const vf s[3])
{
    vf g[3], sq = vf_zero();
    gradient_vector_clamped(va, anchor, s, g);
    SC_UNROLL
    for (int a = 0; a < 3; a++) sq = vf_madd(g[a], g[a], sq);
    return vf_sqrt(sq);
}

