/*
 * ray_setup.h -- sc_job_ray (kernel/ray.h, sc_kjob_ray) for SC_SETUP rays at once.
 *
 * Included by render_kernel.h, so compiled with each ISA's flags: the
 * loops below run over the rays of a batch with no branch in their bodies
 * (the ray that sc_job_ray would leave early is marked, not left), so that
 * the compiler turns them into double-precision vector code (4 rays per
 * ymm on AVX2).  Every lane evaluates exactly sc_job_ray's expressions in
 * the same order (the library is built with -ffp-contract=off), so the
 * spans are sc_job_ray's bit for bit: the same origin, dir and inv_dir,
 * the same early misses, and the same lattice ends k0, k1 -- the points
 * that pass the six face tests.
 *
 * The ends.  Each face test flips once along the ray (positions are
 * monotone in k), so its flip point is unique; sc_job_ray finds it by
 * galloping from the analytic guess floor(t / dt) and bisecting.  The
 * guess is nearly always right or one short, so here each face tests the
 * three points g - 1, g, g + 1 and accepts g or g + 1 when the test flips
 * there; a ray where some face's flip lies farther from its guess (an
 * estimate spoilt by rounding: grazing or nearly parallel rays) is handed
 * to sc_job_ray itself.  Either way the flip point is the one sc_job_ray
 * returns (tests/c/test_ray_setup.c checks it on random rays, orthographic
 * and perspective, with and without region boxes). */

/* Rays per setup batch (simd.h): a row of a default tile (32 pixels), the
 * loops' arrays in L1; at step 50 on ch2-anterior 32 rays per batch set up
 * about 15 % faster than 16 (the per-batch work: bounds, loop overheads). */
#define SC_SETUP SC_SETUP_RAYS

/* Lattice indices as kernel/ray.h bounds them (as a double: exact). */
#define SETUP_MAX_LATTICE SC_MAX_LATTICE
#define SETUP_MAX_K ((double)SC_MAX_K)

/* floor(x) for -1 <= x <= 2^52 (the clamped guesses), without a libm call
 * so that the loops vectorise: x + 2^52 rounds x to the nearest integer
 * (the spacing of doubles in [2^52, 2^53] is 1), exactly. */
static inline double setup_floor(double x)
{
    const double r = (x + 0x1p52) - 0x1p52;
    return x < 0.0 ? -1.0 : r > x ? r - 1.0 : r;
}

/* One face of one axis for the rays of a batch: the first lattice index at
 * which its test gives `want` (kernel/ray.h's sc_first_k), into first[l], and
 * found[l] = 0 where that is not within one point of the guess.  The test
 * is given as sign p >= bound (see setup_face_of), so that the loop has no
 * branch and one kind of comparison. */
static inline void setup_face(const double *restrict o, const double *restrict d,
                              const double *restrict guess_in, double dt, double sign,
                              double bound, double *restrict first, double *restrict found)
{
    for (int l = 0; l < SC_SETUP; l++) {
        double guess = guess_in[l];
        guess = guess > -1.0 ? guess : -1.0; /* also NaN */
        guess = guess > SETUP_MAX_K ? SETUP_MAX_K : guess;
        const double g = setup_floor(guess);
        /* Outcomes as 0.0 or 1.0: selects of doubles vectorise, mixed
         * boolean widths do not. */
        const double at = sign * (o[l] + (g * dt) * d[l]) >= bound ? 1.0 : 0.0;
        /* The one neighbour that decides: g - 1 where the test holds at g,
         * else g + 1. */
        const double h = at > 0.0 ? g - 1.0 : g + 1.0;
        const double at_h = sign * (o[l] + (h * dt) * d[l]) >= bound ? 1.0 : 0.0;
        const double at_start = g <= -1.0 ? 1.0 : 0.0, below_end = g < SETUP_MAX_K ? 1.0 : 0.0;
        first[l] = g + (1.0 - at);
        /* at g and not at g - 1 (or g the first index); else at g + 1. */
        const double not_before = at_start > 1.0 - at_h ? at_start : 1.0 - at_h;
        found[l] = at * not_before + (1.0 - at) * at_h * below_end;
    }
}

/* setup_face for one face of kernel/ray.h's sc_face_passed (p >= lo on the lower
 * face, p <= hi on a closed upper one, p < hi on a half-open one) and the
 * outcome wanted, rewritten as sign p >= bound: x > y is x >= the next
 * double above y, negation is exact, and positions are never NaN (finite
 * eye, direction and step), so each rewriting keeps every outcome. */
static inline void setup_face_of(const double *o, const double *d, const double *guess,
                                 double dt, int upper, int want, double face, int closed,
                                 double *first, double *found)
{
    double sign = 1.0, bound = face; /* p >= lo */
    if (upper) { /* p <= hi: -p >= -hi;  p < hi: -p > -hi */
        sign = -1.0;
        bound = closed ? -face : nextafter(-face, INFINITY);
    }
    if (!want) { /* not (q >= b): -q > -b */
        sign = -sign;
        bound = nextafter(-bound, INFINITY);
    }
    setup_face(o, d, guess, dt, sign, bound, first, found);
}

/* The spans of a batch, one array per quantity (the loops that start the
 * rays' lanes read them so); batch_span gives ray l's as a sc_ray_span,
 * where and when one is needed (writing all of them cost 7 % of a frame
 * at step 50). */
typedef struct ray_batch {
    double origin[3][SC_SETUP], dir[3][SC_SETUP], inv_dir[3][SC_SETUP];
    double k0[SC_SETUP], k1[SC_SETUP]; /* integers, exact */
} ray_batch;

static void batch_span(const ray_batch *b, int l, sc_ray_span *s)
{
    for (int a = 0; a < 3; a++) {
        s->origin[a] = b->origin[a][l];
        s->dir[a] = b->dir[a][l];
        s->inv_dir[a] = b->inv_dir[a][l];
    }
    s->k0 = (int64_t)b->k0[l];
    s->k1 = (int64_t)b->k1[l];
}

/* The spans of pixels (x[l], y[l]), l < SC_SETUP, into *batch (batch_span
 * of ray l is the span of sc_job_ray(job, x[l], y[l], &span); hit[l] is
 * what it returns).  Unused slots may repeat a pixel. */
static void rays_setup(const sc_render_job *job, const uint32_t x[SC_SETUP],
                       const uint32_t y[SC_SETUP], int hit[SC_SETUP], ray_batch *batch)
{
    const segcast_camera *cam = job->camera;
    const double *spacing = job->volume->spacing;
    const double dt = job->dt, inv_dt = 1.0 / dt;
    const int ortho = cam->projection == SEGCAST_ORTHOGRAPHIC;
    double px[SC_SETUP], py[SC_SETUP];
    /* The origins and directions are built where the batch keeps them. */
    double(*o)[SC_SETUP] = batch->origin, (*d)[SC_SETUP] = batch->dir;
    double(*inv)[SC_SETUP] = batch->inv_dir;
    double t_enter[SC_SETUP], t_exit[SC_SETUP], k0[SC_SETUP], k1[SC_SETUP];
    double guess[2][SC_SETUP], first[2][SC_SETUP], found[2][SC_SETUP];
    int64_t miss[SC_SETUP], lost[SC_SETUP];

    /* The pixel centre on the image plane (segcast.h, "Rays"). */
    for (int l = 0; l < SC_SETUP; l++) {
        px[l] = (((double)x[l] + 0.5) / (double)job->width - 0.5) * job->view_width;
        py[l] = (0.5 - ((double)y[l] + 0.5) / (double)job->height) * job->view_height;
    }
    for (int a = 0; a < 3; a++) {
        const double eye = cam->eye[a], dir = cam->dir[a];
        const double right = cam->right[a], up = cam->up[a];
        for (int l = 0; l < SC_SETUP; l++) {
            o[a][l] = ortho ? eye + px[l] * right + py[l] * up : eye;
            d[a][l] = ortho ? dir : dir + px[l] * right + py[l] * up;
        }
    }
    if (!ortho) {
        for (int l = 0; l < SC_SETUP; l++) {
            double len = sqrt(d[0][l] * d[0][l] + d[1][l] * d[1][l] + d[2][l] * d[2][l]);
            for (int a = 0; a < 3; a++) d[a][l] /= len;
        }
    }
    /* Index coordinates, and the reciprocals of the directions (0 where
     * parallel): divisions are most of the setup, and an orthographic
     * camera's rays share one direction. */
    for (int a = 0; a < 3; a++) {
        const double s = spacing[a];
        const double d_ortho = cam->dir[a] / s;
        const double r_ortho = d_ortho == 0.0 ? 0.0 : 1.0 / d_ortho;
        for (int l = 0; l < SC_SETUP; l++) o[a][l] /= s;
        if (ortho) {
            for (int l = 0; l < SC_SETUP; l++) {
                d[a][l] = d_ortho;
                inv[a][l] = r_ortho;
            }
        } else {
            for (int l = 0; l < SC_SETUP; l++) {
                d[a][l] /= s;
                inv[a][l] = d[a][l] == 0.0 ? 0.0 : 1.0 / d[a][l];
            }
        }
    }

    /* The slabs, clipped to t >= 0, and the early misses. */
    for (int l = 0; l < SC_SETUP; l++) {
        t_enter[l] = 0.0;
        t_exit[l] = INFINITY;
        miss[l] = 0;
        lost[l] = 0;
        k0[l] = 0.0;
        k1[l] = SETUP_MAX_K;
    }
    for (int a = 0; a < 3; a++) {
        const double lo = job->box_lo[a], hi = job->box_hi[a];
        const int closed = job->hi_closed[a];
        const int64_t flat = !(hi > lo);
        if (ortho && cam->dir[a] == 0.0) {
            /* Every ray parallel to the faces (the loop below without the
             * slab, which such rays leave as it is). */
            for (int l = 0; l < SC_SETUP; l++) {
                const double p = o[a][l] + (0.0 * dt) * d[a][l];
                const int64_t inside = (p >= lo) & (closed ? p <= hi : p < hi);
                miss[l] |= flat | (inside ^ 1);
            }
            continue;
        }
        for (int l = 0; l < SC_SETUP; l++) {
            const double o_a = o[a][l], d_a = d[a][l];
            const int64_t parallel = d_a == 0.0;
            /* Parallel to the faces: p = o_a at every k. */
            const double p = o_a + (0.0 * dt) * d_a;
            const int64_t inside = (p >= lo) & (closed ? p <= hi : p < hi);
            miss[l] |= flat | (parallel & (inside ^ 1));
            const double r = inv[a][l];
            const double t1 = (lo - o_a) * r, t2 = (hi - o_a) * r;
            const double near = t1 > t2 ? t2 : t1, far = t1 > t2 ? t1 : t2;
            t_enter[l] = !parallel && near > t_enter[l] ? near : t_enter[l];
            t_exit[l] = !parallel && far < t_exit[l] ? far : t_exit[l];
        }
    }
    for (int l = 0; l < SC_SETUP; l++) {
        miss[l] |= (int64_t)(t_enter[l] - t_exit[l] > dt);
        miss[l] |= (int64_t)!(t_exit[l] / dt < SETUP_MAX_LATTICE);
    }

    /* The lattice ends: per axis, the first point in and the first point
     * out (kernel/ray.h's sc_first_k).  Moving up the axis the lower face starts
     * passing and the upper one stops; moving down, the other way round. */
    for (int a = 0; a < 3; a++) {
        const double lo = job->box_lo[a], hi = job->box_hi[a];
        const int closed = job->hi_closed[a];
        int64_t up_any = 0, down_any = 0;
        for (int l = 0; l < SC_SETUP; l++) {
            const double o_a = o[a][l], d_a = d[a][l], scale = inv[a][l] * inv_dt;
            const double t_lo = (lo - o_a) * scale, t_hi = (hi - o_a) * scale;
            guess[0][l] = d_a > 0 ? t_lo : t_hi;
            guess[1][l] = d_a > 0 ? t_hi : t_lo;
            up_any |= (int64_t)(d_a > 0);
            down_any |= (int64_t)(d_a < 0);
        }
        /* Which face is tested depends on the direction: the batches of an
         * image mostly share it, so each face is computed for the
         * directions present. */
        for (int dir = 0; dir < 2; dir++) {
            if (!(dir ? down_any : up_any)) continue;
            const int upper_in = dir; /* the entering face's upper flag */
            setup_face_of(o[a], d[a], guess[0], dt, upper_in, 1, upper_in ? hi : lo, closed,
                          first[0], found[0]);
            setup_face_of(o[a], d[a], guess[1], dt, !upper_in, 0, upper_in ? lo : hi, closed,
                          first[1], found[1]);
            for (int l = 0; l < SC_SETUP; l++) {
                const int64_t used = dir ? d[a][l] < 0 : d[a][l] > 0;
                lost[l] |= used & (int64_t)(found[0][l] * found[1][l] == 0.0);
                k0[l] = used && first[0][l] > k0[l] ? first[0][l] : k0[l];
                k1[l] = used && first[1][l] - 1.0 < k1[l] ? first[1][l] - 1.0 : k1[l];
            }
        }
    }

    /* The ends as found; then those of the rays whose ends were not found
     * near the guesses, from sc_job_ray (whose origin, dir and inv_dir are
     * these). */
    int any_lost = 0;
    for (int l = 0; l < SC_SETUP; l++) {
        const int on = !miss[l] && k1[l] >= k0[l];
        hit[l] = on;
        batch->k0[l] = on ? k0[l] : 0.0;
        batch->k1[l] = on ? k1[l] : -1.0;
        any_lost |= (int)(lost[l] & (miss[l] ^ 1));
    }
    for (int l = 0; any_lost && l < SC_SETUP; l++) {
        if (!lost[l] || miss[l]) continue;
        sc_ray_span span;
        hit[l] = sc_job_ray(job, x[l], y[l], &span);
        batch->k0[l] = (double)span.k0;
        batch->k1[l] = (double)span.k1;
    }
}
