/*
 * lanes_classify.h -- classification (sc_classify) and segment opacity (eq.
 * 7) in float lanes.
 *
 * Part of the SIMD ray caster (render_kernel.h, which includes it once per
 * ISA after the ISA file defined the vector types and primitives).
 */

typedef struct classifier {
    const float *rgba;
    vf lo, scale, last, last_cell; /* last_cell: K - 2 */
    int may_be_nan;  /* float32 volumes; integer samples are never NaN */
} classifier;

static void classifier_init(classifier *cl, const sc_table *t, const segcast_volume *v)
{
    cl->rgba = t->rgba;
    cl->may_be_nan = v->type == SEGCAST_FLOAT32;
    cl->lo = vf_set1(t->lo);
    cl->scale = vf_set1(t->scale);
    cl->last = vf_set1(t->last);
    cl->last_cell = vf_set1((float)(t->entries - 2));
}

/* sc_classify: alpha, and the colour (not premultiplied) in rgb.  Lanes
 * whose value is NaN get 0, 0, 0, 0 when the volume can hold NaN (a
 * masked-out lane's NaN elsewhere is harmless: max(NaN, 0) = 0 keeps the
 * lookup in the table). */
SC_INLINE vf classify(const classifier *cl, vf v, vf rgb[3])
{
    vf f = vf_min(vf_max(vf_mul(vf_sub(v, cl->lo), cl->scale), vf_zero()), cl->last);
    vf fi = vf_min(vi_to_vf(vf_to_vi(f)), cl->last_cell);
    vf w = vf_sub(f, fi);
    vf e[8];
    table_pairs(cl->rgba, vf_to_vi(fi), e);
    SC_UNROLL
    for (int c = 0; c < 3; c++) rgb[c] = lerp(e[c], e[4 + c], w);
    vf alpha = lerp(e[3], e[7], w);
    if (cl->may_be_nan) {
        vm nan = vf_isnan(v);
        const vf zero = vf_zero();
        SC_UNROLL
        for (int c = 0; c < 3; c++) rgb[c] = vf_blend(nan, zero, rgb[c]);
        alpha = vf_blend(nan, zero, alpha);
    }
    return alpha;
}

/* sc_segment_alpha for per-lane lengths n (1 <= n <= max_n): the Horner
 * sum W = 1 + q (1 + q (...)), q = 1 - alpha (eq. 7); lanes with n > 16
 * take the closed form, as the scalar code does. */
SC_INLINE vf segment_alpha(vf alpha, vf n, uint32_t max_n)
{
    const vf one = vf_set1(1.0f);
    vf q = vf_sub(one, alpha), w = one;
    /* A constant bound, so that the loop unrolls and i becomes an
     * immediate; max_n stops it early. */
    SC_UNROLL
    for (uint32_t i = 1; i < 16; i++) {
        if (i >= max_n) break;
        w = vf_blend(vf_gt(n, vf_set1((float)i)), vf_madd(q, w, one), w);
    }
    vf sa = vf_mul(alpha, w);
    if (max_n > 16) {
        float a_l[SC_W], n_l[SC_W], sa_l[SC_W];
        vf_store(a_l, alpha);
        vf_store(n_l, n);
        vf_store(sa_l, sa);
        for (int l = 0; l < SC_W; l++)
            if (n_l[l] > 16.0f) sa_l[l] = segcast_segment_opacityf(a_l[l], n_l[l]);
        sa = vf_load(sa_l);
    }
    return sa;
}

