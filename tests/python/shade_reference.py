"""A NumPy reference of segcast's shading, blend modes and clipping, written
from include/segcast.h ("Shading", "Blend modes", "Clipping planes") on top
of segcast_reference's lattice, trilinear sampling and classification:

  gradient: central differences of the trilinear field one voxel apart
      along each index axis (float32), divided by the spacing;
  Blinn-Phong, two-sided: N flipped towards the eye, L towards the light
      (the headlight: -d of the camera), H = normalize(L + V),
      rgb' = min(1, (ka + kd max(N.L, 0)) rgb + ks max(N.H, 0)^p), the
      specular term only where N.L > 0, ambient only for a zero gradient;
  only samples of non-zero opacity are lit (their count is the gradient
      work: 6 samples each);
  clipping: a lattice point is kept when n . (x - p) >= 0 for every plane.
"""
import numpy as np

import segcast_reference as ref

f32 = np.float32


def gradient(volume_zyx, q):
    """(N, 3) float32 central differences at index points q (N, 3)."""
    g = np.empty(q.shape, f32)
    for a in range(3):
        e = np.zeros(3)
        e[a] = 1.0
        g[:, a] = f32(0.5) * (ref.trilinear(volume_zyx, q + e) - ref.trilinear(volume_zyx, q - e))
    return g


def shade(rgb, g, spacing, to_eye, to_light, ka=0.1, kd=0.7, ks=0.2, power=10.0):
    """The lit colours (N, 3) float32 of colours rgb with gradients g."""
    n = g.astype(np.float64) / np.asarray(spacing, np.float64)
    length = np.linalg.norm(n, axis=1)
    ok = length > 0
    n[ok] /= length[ok, None]
    n[ok] *= np.where(n[ok] @ to_eye < 0, -1.0, 1.0)[:, None]
    half = to_light + to_eye
    half = half / np.linalg.norm(half) if np.linalg.norm(half) > 0 else half
    n_l = np.where(ok, n @ to_light, 0.0)
    n_h = np.where(ok, n @ half, 0.0)
    diffuse = np.maximum(n_l, 0.0)
    specular = np.where((n_l > 0) & (n_h > 0), np.maximum(n_h, 0.0) ** power, 0.0)
    lit = (ka + kd * diffuse)[:, None] * rgb.astype(np.float64) + (ks * specular)[:, None]
    return np.minimum(lit, 1.0).astype(f32)


def render_trc(volume_zyx, spacing, tf, origins, dirs, view_dir, step=0.5, light=None,
               clip=(), shading=None, gradient_opacity=False, **coefficients):
    """(image (H, W, 4), lit samples, kept samples) of TRC through an
    axis-aligned volume (origin 0, identity direction) of this spacing.
    shading: None (unshaded) or True; light: the direction it travels, None
    = the headlight along view_dir; clip: planes (px, py, pz, nx, ny, nz)."""
    v = np.asarray(volume_zyx)
    spacing = np.asarray(spacing, np.float64)
    affine = np.diag(list(spacing) + [1.0])
    dt = step * spacing.min()
    travel = np.asarray(view_dir if light is None else light, np.float64)
    to_light = -travel / np.linalg.norm(travel)
    lo, hi = tf.domain
    image = np.zeros(origins.shape[:2] + (4,))
    lit_count = kept = 0
    for y, x, q in ref.ray_points(v.shape, affine, origins, dirs, step):
        world = q * spacing
        for plane in clip:
            p, n = np.asarray(plane[:3], float), np.asarray(plane[3:], float)
            world_keep = (world - p) @ n >= 0
            q, world = q[world_keep], world[world_keep]
        kept += len(q)
        if not len(q):
            continue
        rgb, alpha = ref.classify(tf, dt / tf.unit, ref.trilinear(v, q))
        visible = alpha > 0
        lit_count += int(visible.sum())
        if shading or gradient_opacity:
            g = gradient(v, q[visible])
            if gradient_opacity:
                m = np.linalg.norm(g.astype(np.float64), axis=1) * 2.0 / (hi - lo)
                alpha[visible] = (alpha[visible] * np.minimum(m, 1.0)).astype(f32)
            if shading:
                d = dirs[y, x] / np.linalg.norm(dirs[y, x])
                rgb[visible] = shade(rgb[visible], g, spacing, -d, to_light, **coefficients)
        c, a = np.zeros(3), 0.0
        for col, al in zip(rgb, alpha):
            w = (1.0 - a) * float(al)
            c += w * col.astype(np.float64)
            a += w
        image[y, x, :3], image[y, x, 3] = c, a
    return image, lit_count, kept
