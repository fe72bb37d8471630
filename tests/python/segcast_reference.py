"""A NumPy reference of segcast's composition, written from the equations
of the paper and the conventions of include/segcast.h, independent of the
library's code:

  classification: every table entry's opacity is corrected for the step,
      alpha_k = 1 - (1 - a_k)^(dt / unit), then the value is interpolated
      linearly between the two nearest entries, in float32 (segcast.h:
      "Classification and sampling are float32"); NaN is transparent;
  TRC (eq. 2): C += (1 - A) alpha rgb, A += (1 - A) alpha, front to back;
  SRC (eq. 7-9): a segment of n samples with representative (rgb, alpha)
      has SA = alpha W(alpha, n) = 1 - (1 - alpha)^n, SC = rgb SA, composited
      like one sample;
  adaptive SRC: a segment opened at V takes the next samples while
      |s - V| <= S (float32 arithmetic), |g - g_V| <= G when G is given, and
      its length stays <= M; representative last (eq. 4), first or mean;
  fixed SRC: segments of n samples (the last one shorter), first sample;
  early termination: after each composition, stop when A >= early_stop;
  output over the premultiplied background: C + (1 - A) bg, A + (1 - A) bg_a.
"""
import numpy as np

f32 = np.float32


def corrected_table(table, step):
    """(K, 3) colour and (K,) opacity corrected for a step of `step` units."""
    table = np.asarray(table, np.float64)
    a = np.clip(table[:, 3], 0.0, 1.0)
    with np.errstate(divide="ignore"):
        alpha = np.where(a >= 1.0, 1.0, -np.expm1(step * np.log1p(-np.minimum(a, 1.0))))
    return table[:, :3].astype(f32), alpha.astype(f32)


def classify(tf, step, values):
    """(rgb, alpha) of each value: float32, shapes (..., 3) and (...)."""
    rgb_k, alpha_k = corrected_table(tf.table, step)
    k = len(alpha_k)
    lo, hi = tf.domain
    v = np.asarray(values, f32)
    nan = np.isnan(v)
    scale = f32((k - 1) / (hi - lo))
    with np.errstate(invalid="ignore"):
        pos = (np.where(nan, f32(lo), v) - f32(lo)).astype(f32) * scale
    pos = np.clip(pos, f32(0), f32(k - 1)).astype(f32)
    i = np.minimum(np.floor(pos).astype(np.int64), k - 2)
    w = (pos - i.astype(f32)).astype(f32)
    rgb = (rgb_k[i] + w[..., None] * (rgb_k[i + 1] - rgb_k[i])).astype(f32)
    alpha = (alpha_k[i] + w * (alpha_k[i + 1] - alpha_k[i])).astype(f32)
    rgb[nan] = 0
    alpha[nan] = 0
    return rgb, alpha


def segment_alpha(alpha, n):
    """SA = alpha W(alpha, n) = 1 - (1 - alpha)^n (eq. 7-8), stably."""
    alpha = float(alpha)
    if alpha >= 1.0:
        return 1.0
    return -np.expm1(n * np.log1p(-alpha))


def segments(values, method, S=3.0, M=3, n=3, gradients=None, G=None):
    """The segments of one ray as (start, length) pairs, in ray order."""
    values = np.asarray(values, f32)
    count = len(values)
    out = []
    if method == "trc":
        return [(i, 1) for i in range(count)]
    if method == "src-fixed":
        return [(i, min(n, count - i)) for i in range(0, count, n)]
    i = 0
    while i < count:
        j = i + 1
        while j < count and j - i < M and abs(values[j] - values[i]) <= f32(S) and (
                G is None or abs(gradients[j] - gradients[i]) <= f32(G)):
            j += 1
        out.append((i, j - i))
        i = j
    return out


def representative(values, start, length, method, rep):
    if method == "src-fixed" or method == "trc" or rep == "first":
        return values[start]
    if rep == "last":
        return values[start + length - 1]
    return f32(np.sum(values[start:start + length].astype(np.float64)) / length)


def composite_ray(values, tf, method="trc", S=3.0, M=3, n=3, step=1.0, representative_="last",
                  early_stop=1.0, gradients=None, G=None, background=(0, 0, 0, 0)):
    """(rgba, compositions, terminated) of one ray, sequentially."""
    values = np.asarray(values, f32)
    segs = segments(values, method, S, M, n, gradients, G)
    reps = np.array([representative(values, s, m, method, representative_) for s, m in segs],
                    f32)
    rgb, alpha = classify(tf, step, reps)
    c = np.zeros(3)
    a = 0.0
    done = False
    composites = 0
    for (start, length), col, al in zip(segs, rgb, alpha):
        sa = segment_alpha(al, length)
        w = (1.0 - a) * sa
        c += w * col.astype(np.float64)
        a += w
        composites += 1
        if a >= early_stop:
            done = True
            break
    bg = np.asarray(background, np.float64)
    out = np.concatenate([c + (1.0 - a) * bg[:3], [a + (1.0 - a) * bg[3]]])
    return out, composites, done


def composite(samples, tf, method="trc", S=3.0, M=3, n=3, step=1.0, representative="last",
              early_stop=1.0, gradients=None, G=None, background=(0, 0, 0, 0)):
    """The reference of segcast.composite: (rgba (R, 4) float64, stats)."""
    samples = np.atleast_2d(np.asarray(samples, f32))
    grads = None if gradients is None else np.atleast_2d(np.asarray(gradients, f32))
    rows, composites, terminated = [], 0, 0
    for r in range(samples.shape[0]):
        rgba, k, done = composite_ray(samples[r], tf, method, S, M, n, step, representative,
                                      early_stop, None if grads is None else grads[r], G,
                                      background)
        rows.append(rgba)
        composites += k
        terminated += done
    return np.array(rows), {"rays": samples.shape[0], "composites": composites,
                            "tf_lookups": composites, "terminated_rays": terminated}


def trc_long_ray(values, tf, step=1.0):
    """TRC of one long ray in closed form, for rays too long to loop over:
    with transmittance T_i = prod_{j<i} (1 - alpha_j), C = sum_i T_i alpha_i
    rgb_i and A = 1 - T_n (eq. 2 unrolled); products as sums of log1p."""
    rgb, alpha = classify(tf, step, values)
    log_t = np.cumsum(np.log1p(-alpha.astype(np.float64)))
    t_before = np.exp(np.concatenate([[0.0], log_t[:-1]]))
    c = (t_before * alpha)[:, None] * rgb.astype(np.float64)
    return np.concatenate([c.sum(axis=0), [-np.expm1(log_t[-1])]])


# --- Geometry: rays in the world, samples in index space ---------------------
#
# From segcast.h ("World coordinates", "Rays", "Where samples fall",
# "Reconstruction"), independently of the library's code: the volume's
# index-to-world matrix is inverted as a general 4 x 4 (numpy.linalg.inv),
# not by the library's D^T, and lattice points are tested against the box
# one by one.

def camera_basis(eye, center, up):
    """(d, u, r): unit view direction, unit up orthogonal to it, d x u."""
    eye, center, up = (np.asarray(v, np.float64) for v in (eye, center, up))
    d = center - eye
    d /= np.linalg.norm(d)
    u = up / np.linalg.norm(up)
    u = u - (u @ d) * d
    u /= np.linalg.norm(u)
    return d, u, np.cross(d, u)


def camera_rays(eye, center, up, width, height, view_height=None, fov=None):
    """Ray origins and unit directions, (H, W, 3) each, row 0 at the top;
    orthographic with view_height, or perspective with fov (degrees)."""
    d, u, r = camera_basis(eye, center, up)
    if fov is not None:
        view_height = 2.0 * np.tan(0.5 * np.radians(fov))
    view_width = view_height * width / height
    px = ((np.arange(width) + 0.5) / width - 0.5) * view_width
    py = (0.5 - (np.arange(height) + 0.5) / height) * view_height
    plane = px[None, :, None] * r + py[:, None, None] * u
    eye = np.asarray(eye, np.float64)
    if fov is None:
        return eye + plane, np.broadcast_to(d, plane.shape).copy()
    dirs = d + plane
    return np.broadcast_to(eye, plane.shape).copy(), dirs / np.linalg.norm(dirs, axis=-1,
                                                                            keepdims=True)


def trilinear(volume_zyx, q):
    """Trilinear values at index points q (..., 3) = (x, y, z), clamped to
    the box, with float32 weights and lerps (x, then y, then z)."""
    v = np.asarray(volume_zyx)
    n = np.array(v.shape[::-1])
    q = np.clip(q, 0, n - 1)
    f = np.minimum(np.floor(q), np.maximum(n - 2, 0)).astype(np.int64)
    w = (q - f).astype(f32)
    step = (n > 1).astype(np.int64)

    def at(dx, dy, dz):
        return v[f[..., 2] + dz * step[2], f[..., 1] + dy * step[1],
                 f[..., 0] + dx * step[0]].astype(f32)

    wx, wy, wz = w[..., 0], w[..., 1], w[..., 2]
    c00 = at(0, 0, 0) + wx * (at(1, 0, 0) - at(0, 0, 0))
    c10 = at(0, 1, 0) + wx * (at(1, 1, 0) - at(0, 1, 0))
    c01 = at(0, 0, 1) + wx * (at(1, 0, 1) - at(0, 0, 1))
    c11 = at(0, 1, 1) + wx * (at(1, 1, 1) - at(0, 1, 1))
    c0 = c00 + wy * (c10 - c00)
    c1 = c01 + wy * (c11 - c01)
    return (c0 + wz * (c1 - c0)).astype(f32)


def ray_points(shape_zyx, affine, origins, dirs, step=0.5):
    """The lattice of every pixel: yields (y, x, q), q the (N, 3) index
    points (x, y, z) of the samples of that pixel's world ray, front first:
    t_k = k dt, k >= 0, dt = step * the smallest spacing, wherever p(t_k)
    lies in the closed box of a volume of shape (nz, ny, nx) placed by
    `affine` (index (i, j, k) to world, 4 x 4)."""
    affine = np.asarray(affine, np.float64)
    spacing = np.linalg.norm(affine[:3, :3], axis=0)
    dt = step * spacing.min()
    inverse = np.linalg.inv(affine)
    last = np.array(shape_zyx[::-1], np.float64) - 1
    h, w = origins.shape[:2]
    q0 = origins @ inverse[:3, :3].T + inverse[:3, 3]
    qd = dirs @ inverse[:3, :3].T
    for y in range(h):
        for x in range(w):
            o, d = q0[y, x], qd[y, x]
            # The slab method gives the range; every point is then tested.
            with np.errstate(divide="ignore", invalid="ignore"):
                t1, t2 = (0 - o) / d, (last - o) / d
            inside = (d != 0) | ((o >= 0) & (o <= last))
            if not inside.all():
                yield y, x, np.zeros((0, 3))
                continue
            lo = np.nanmax(np.where(d != 0, np.minimum(t1, t2), -np.inf))
            hi = np.nanmin(np.where(d != 0, np.maximum(t1, t2), np.inf))
            k = np.arange(max(0, int(np.floor(lo / dt)) - 1), int(np.ceil(hi / dt)) + 2)
            k = k[k >= 0]
            q = o + (k * dt)[:, None] * d
            yield y, x, q[((q >= 0) & (q <= last)).all(axis=1)]


def render_trc(volume_zyx, affine, tf, origins, dirs, step=0.5):
    """TRC image (H, W, 4) of a volume placed by `affine` (index (i, j, k)
    to world, 4 x 4) along world rays (the lattice of ray_points)."""
    v = np.asarray(volume_zyx)
    spacing = np.linalg.norm(np.asarray(affine, np.float64)[:3, :3], axis=0)
    dt = step * spacing.min()
    image = np.zeros(origins.shape[:2] + (4,))
    for y, x, q in ray_points(v.shape, affine, origins, dirs, step):
        if len(q):
            image[y, x] = composite_ray(trilinear(v, q), tf, "trc", step=dt / tf.unit)[0]
    return image
