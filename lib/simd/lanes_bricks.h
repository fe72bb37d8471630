/*
 * lanes_bricks.h -- empty bricks seen from the lanes: accel.c's brick table
 * and the per-lane boxes of visible bricks.
 *
 * Part of the SIMD ray caster (render_kernel.h, which includes it once per
 * ISA after the ISA file defined the vector types and primitives).
 */

/* accel.c's brick table (sc_accel_get_bricks), tested per sample: a lane
 * whose sample lies in an empty brick leaves the inner loop before it is
 * taken, and settle() skips the run with sc_accel_next. */
typedef struct brick_access {
    const uint8_t *empty, *reach, *run;
    int shift;       /* log2 of the brick size in cells */
    vi stride_y, stride_z;
    vf size, inv_size; /* the brick size in cells, and its inverse (exact) */
} brick_access;

/* NULL when the job skips nothing. */
static const brick_access *brick_access_init(brick_access *ba, const sc_render_job *job)
{
    if (!job->accel) return NULL;
    sc_accel_bricks b;
    sc_accel_get_bricks(job, &b);
    ba->empty = b.empty;
    ba->reach = b.reach;
    ba->run = b.run;
    ba->shift = (int)b.log2_size;
    ba->stride_y = vi_set1((int32_t)b.bricks[0]);
    ba->stride_z = vi_set1((int32_t)(b.bricks[0] * b.bricks[1]));
    ba->size = vf_set1((float)(1u << b.log2_size));
    ba->inv_size = vf_set1(1.0f / (float)(1u << b.log2_size));
    return ba;
}

/* Per lane a box of cells [lo, hi) per axis around the visible brick it
 * last looked up: the bricks closer than that brick's reach (accel.c's
 * chessboard distance to the nearest empty brick), all visible.  While no
 * lane's cell leaves its box the brick table need not be read.  The cells
 * are exact float integers and the box's faces brick faces, so the test
 * decides exactly as the table lookup per step would: images and
 * statistics do not change, only the number of gathers.  A box holds only
 * visible bricks whatever ray the lane carries, so it stays valid across
 * events; lanes start with lo = hi = 0, a box no cell lies in. */
typedef struct brick_box {
    vf lo[3], hi[3];
} brick_box;

/* Bit l: lane l's cell lies outside its box. */
SC_INLINE unsigned brick_box_left(const brick_box *b, const cells *c)
{
    vm out = m_or(vf_lt(c->cf[0], b->lo[0]), vf_ge(c->cf[0], b->hi[0]));
    SC_UNROLL
    for (int a = 1; a < 3; a++)
        out = m_or(out, m_or(vf_lt(c->cf[a], b->lo[a]), vf_ge(c->cf[a], b->hi[a])));
    return m_bits(out);
}

/* Every lane's box becomes one around the (visible) brick its cell lies
 * in, whose table index is `index`: the cube of the bricks closer than its
 * reach, or, where the lane's ray (step d) follows it farther, the column
 * of the run of visible bricks ahead along the ray's main axis (accel.c's
 * walk makes the same choice in empty space).  On views along an axis the
 * rays run in their columns until the run ends: on ch2-anterior at step
 * 0.5 TRC reads the table at 4.3 % of its steps instead of 16.6 %.  d NULL:
 * cubes only (adaptive SRC's sampling pass, whose tight loop the longer
 * code slowed by 5 % for 2.8 % instead of 5.7 % of its steps). */
SC_INLINE void brick_box_set(brick_box *b, const brick_access *ba, const cells *c, vi index,
                             const vf *d)
{
    const vf one = vf_set1(1.0f), zero = vf_zero();
    const vf reach = vi_to_vf(gather_bytes(ba->reach, index));
    const vf below = vf_sub(reach, one);
    vm column = m_from_bits(0), down = column, is_m[3] = {column, column, column};
    vf ahead = zero;
    if (d) {
        /* The main axis m (is_m[a]), the direction along it, the largest
         * component across; then the run ahead (run[6 b + 2 m + down]). */
        const vf ax = vf_abs(d[0]), ay = vf_abs(d[1]), az = vf_abs(d[2]);
        is_m[0] = m_and(vf_ge(ax, ay), vf_ge(ax, az));
        is_m[1] = m_andnot(is_m[0], vf_ge(ay, az));
        is_m[2] = m_not(m_or(is_m[0], is_m[1]));
        const vf along = vf_max(ax, vf_max(ay, az));
        const vf across = vf_blend(is_m[0], vf_max(ay, az),
                                   vf_blend(is_m[1], vf_max(ax, az), vf_max(ax, ay)));
        down = vf_lt(vf_blend(is_m[0], d[0], vf_blend(is_m[1], d[1], d[2])), zero);
        const vf dir = vf_add(vf_blend(is_m[0], zero, vf_blend(is_m[1], vf_set1(2.0f),
                                                               vf_set1(4.0f))),
                              vf_blend(down, one, zero));
        const vi at = vi_add(vi_mullo(index, vi_set1(6)), vf_to_vi(dir));
        ahead = vf_sub(vi_to_vf(gather_bytes(ba->run, at)), one);
        column = m_and(vf_gt(ahead, below),
                       vf_gt(vf_mul(vf_set1(0.5f), along), vf_mul(below, across)));
    }
    SC_UNROLL
    for (int a = 0; a < 3; a++) {
        vf brick = vf_floor(vf_mul(c->cf[a], ba->inv_size));
        vf lo = vf_sub(brick, below), hi = vf_add(brick, reach);
        if (d) { /* column: the brick across m; along m, the run ahead */
            vf col_lo = vf_blend(m_and(is_m[a], down), vf_sub(brick, ahead), brick);
            vf col_hi = vf_add(vf_blend(m_andnot(down, is_m[a]), vf_add(brick, ahead), brick),
                               one);
            lo = vf_blend(column, col_lo, lo);
            hi = vf_blend(column, col_hi, hi);
        }
        b->lo[a] = vf_mul(lo, ba->size);
        b->hi[a] = vf_mul(hi, ba->size);
    }
}

/* The table index of each lane's brick. */
SC_INLINE vi brick_index(const brick_access *ba, const cells *c)
{
    vi bx = vi_srl(c->c[0], ba->shift), by = vi_srl(c->c[1], ba->shift);
    vi bz = vi_srl(c->c[2], ba->shift);
    return vi_add(bx, vi_add(vi_mullo(by, ba->stride_y), vi_mullo(bz, ba->stride_z)));
}

/* Bit l: lane l's point lies in an empty brick. */
SC_INLINE unsigned empty_bits(const brick_access *ba, const cells *c)
{
    return vi_nonzero_bits(gather_bytes(ba->empty, brick_index(ba, c)));
}

/* The brick test of the loops that leave empty space (not the masked
 * one) on cells c: the live lanes whose point lies in an empty brick
 * (they leave before they sample it), and, when there are none, every
 * lane's box around its (visible) brick.  The table is read only when a
 * live lane left its box. */
SC_INLINE unsigned point_empty(const brick_access *ba, brick_box *box, const cells *c,
                               const vf *d, int fixed, unsigned live_bits)
{
    /* Fixed SRC steps n points at a time, out of its box too often for
     * the box to pay (measured at n = 3): it reads the table at every
     * step. */
    if (!ba || !(fixed || (brick_box_left(box, c) & live_bits))) return 0;
    vi index = brick_index(ba, c);
    unsigned empty = vi_nonzero_bits(gather_bytes(ba->empty, index)) & live_bits;
    if (!empty && !fixed) brick_box_set(box, ba, c, index, d);
    return empty;
}

/* accel.c's min/max brick grid (sc_accel_range_grid) for MIP and MinIP
 * (loop_blend.h): each lane's brick of cells and the bounds of every
 * sample in it.  The bricks are those of the table above (same size and
 * layout). */
typedef struct range_access {
    const float *range; /* min, max per brick */
    int shift;
    vi stride_y, stride_z;
    vf size, inv_size;
} range_access;

/* NULL when the job has no grid (skipping off, or a flat volume). */
static const range_access *range_access_init(range_access *ra, const sc_render_job *job)
{
    if (!job->range_grid) return NULL;
    sc_accel_ranges g;
    sc_accel_range_grid(job, &g);
    ra->range = g.range;
    ra->shift = (int)g.log2_size;
    ra->stride_y = vi_set1((int32_t)g.bricks[0]);
    ra->stride_z = vi_set1((int32_t)(g.bricks[0] * g.bricks[1]));
    ra->size = vf_set1((float)(1u << g.log2_size));
    ra->inv_size = vf_set1(1.0f / (float)(1u << g.log2_size));
    return ra;
}

/* Every lane's box becomes the one brick its cell lies in, and *lo, *hi
 * that brick's value range widened as sc_accel_brick_last widens it (a
 * trilinear sample may pass its voxels' bounds by an ulp or two; +inf,
 * -inf for a brick of NaN alone).  The lane's sample reads the 8 voxels
 * of that very cell, so it lies in [*lo, *hi] whatever rounding put the
 * lane's point in the cell. */
SC_INLINE void range_brick(const range_access *ra, const cells *c, brick_box *box, vf *lo,
                           vf *hi)
{
    vi bx = vi_srl(c->c[0], ra->shift), by = vi_srl(c->c[1], ra->shift);
    vi bz = vi_srl(c->c[2], ra->shift);
    vi index = vi_add(bx, vi_add(vi_mullo(by, ra->stride_y), vi_mullo(bz, ra->stride_z)));
    vf mn, mx;
    pairs_f32(ra->range, vi_add(index, index), &mn, &mx);
    const vf mag = vf_max(vf_abs(mn), vf_abs(mx));
    const vf pad = vf_blend(vf_lt(mn, mx),
                            vf_add(vf_mul(mag, vf_set1(0x1p-20f)), vf_set1(0x1p-126f)),
                            vf_zero());
    *lo = vf_sub(mn, pad);
    *hi = vf_add(mx, pad);
    SC_UNROLL
    for (int a = 0; a < 3; a++) {
        box->lo[a] = vf_mul(vf_floor(vf_mul(c->cf[a], ra->inv_size)), ra->size);
        box->hi[a] = vf_add(box->lo[a], ra->size);
    }
}
