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
    const uint8_t *empty, *reach;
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

/* Every lane's box becomes the one around the (visible) brick its cell
 * lies in, whose table index is `index`. */
SC_INLINE void brick_box_set(brick_box *b, const brick_access *ba, const cells *c, vi index)
{
    const vf reach = vi_to_vf(gather_bytes(ba->reach, index));
    const vf below = vf_sub(reach, vf_set1(1.0f));
    SC_UNROLL
    for (int a = 0; a < 3; a++) {
        vf brick = vf_floor(vf_mul(c->cf[a], ba->inv_size));
        b->lo[a] = vf_mul(vf_sub(brick, below), ba->size);
        b->hi[a] = vf_mul(vf_add(brick, reach), ba->size);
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
                               int fixed, unsigned live_bits)
{
    /* Fixed SRC steps n points at a time, out of its box too often for
     * the box to pay (measured at n = 3): it reads the table at every
     * step. */
    if (!ba || !(fixed || (brick_box_left(box, c) & live_bits))) return 0;
    vi index = brick_index(ba, c);
    unsigned empty = vi_nonzero_bits(gather_bytes(ba->empty, index)) & live_bits;
    if (!empty && !fixed) brick_box_set(box, ba, c, index);
    return empty;
}
