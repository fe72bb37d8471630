"""Clipping planes (segcast.h, "Clipping planes"): exact on the sample
lattice -- a plane through the volume's centre removes exactly the lattice
points behind it, counted by stats.samples against numpy -- in world
coordinates whatever the volume's placement, and composited like the
unclipped samples (a NumPy reference of the clipped TRC image)."""
import numpy as np
import pytest

import segcast
import segcast_reference as ref
import shade_reference as sref


def volume(nz=24, ny=16, nx=32, seed=5):
    rng = np.random.default_rng(seed)
    return rng.integers(20, 256, (nz, ny, nx)).astype(np.uint8)


def every_point_tf():
    """Visible everywhere: a projection without skipping takes every lattice
    point (no early termination)."""
    return segcast.TransferFunction(np.ones((2, 4), np.float32), (0.0, 255.0))


def count(data, eye, center, up, w, h, height, step, planes):
    """The lattice points of the camera's rays that every plane keeps."""
    origins, dirs = ref.camera_rays(eye, center, up, w, h, view_height=height)
    total = 0
    for _, _, q in ref.ray_points(data.shape, np.eye(4), origins, dirs, step):
        keep = np.ones(len(q), bool)
        for p in planes:
            keep &= (q - np.asarray(p[:3])) @ np.asarray(p[3:]) >= 0
        total += int(keep.sum())
    return total


def test_a_plane_through_the_centre_removes_exactly_the_points_behind_it():
    data = volume()
    vol = segcast.Volume(data)
    nz, ny, nx = data.shape
    c = np.array(vol.center)
    eye, up, w, h, height = c + (0, 0, 40.0), (0, 1, 0), 32, 16, 16.0
    cam = segcast.Camera.orthographic(eye, c, up, height)
    tf = every_point_tf()

    def samples(clip):
        _, st = segcast.render(vol, tf, cam, w, h, method="trc", step=0.5, blend="mip",
                               skip=False, clip=clip)
        return st["samples"]

    everything = samples(None)
    assert everything == count(data, eye, c, up, w, h, height, 0.5, [])
    # z >= 11.5 (and its complement); lattice points z = 51.5 - k / 2 fall
    # on the plane itself, which both sides keep.
    front = (*c, 0, 0, 1)
    back = (*c, 0, 0, -1)
    kept_front, kept_back = samples(front), samples(back)
    assert kept_front == count(data, eye, c, up, w, h, height, 0.5, [front])
    assert kept_back == count(data, eye, c, up, w, h, height, 0.5, [back])
    on_plane = w * h
    assert kept_front + kept_back == everything + on_plane
    # Oblique planes and an oblique view: the numpy count of the same
    # lattice, and the two sides partition the points.
    d = np.array([0.3, -0.4, -1.0])
    d /= np.linalg.norm(d)
    eye = c - 50.0 * d
    cam = segcast.Camera.orthographic(eye, c, up, 30.0)
    for normal in ((1, 2, 3), (-0.5, 1, 0.1), (0, 1, 0)):
        plus, minus = (*c, *normal), (*c, *(-np.array(normal, float)))
        n_all, n_plus, n_minus = (
            segcast.render(vol, tf, cam, 24, 20, method="trc", blend="mip", skip=False,
                           clip=clip)[1]
            ["samples"] for clip in (None, plus, minus))
        assert n_plus == count(data, eye, c, up, 24, 20, 30.0, 0.5, [plus])
        assert n_plus + n_minus == n_all
        assert 0 < n_plus < n_all
    # Six planes that cut the box down to its middle: what is left is the
    # intersection.
    box = [(*(c - 4), 1, 0, 0), (*(c + 4), -1, 0, 0), (*(c - 3), 0, 1, 0),
           (*(c + 3), 0, -1, 0), (*(c - 5), 0, 0, 1), (*(c + 5), 0, 0, -1)]
    _, st = segcast.render(vol, tf, cam, 24, 20, method="trc", blend="mip", skip=False,
                           clip=box)
    assert st["samples"] == count(data, eye, c, up, 24, 20, 30.0, 0.5, box)


def test_clipped_images_equal_the_reference_on_every_method():
    data = volume(20, 18, 22, seed=9)
    spacing = (1.0, 1.0, 1.0)
    vol = segcast.Volume(data, spacing=spacing)
    tf = segcast.TransferFunction.preset("mri-soft")
    c = np.array(vol.center)
    d = np.array([0.2, -1.0, 0.3])
    d /= np.linalg.norm(d)
    eye, up, height = c - 40.0 * d, (0, 0, 1), 36.0
    cam = segcast.Camera.orthographic(eye, c, up, height)
    planes = [(*c, 1.0, 0.3, -0.2), (*(c + (0, 0, 4)), 0, 0, -1)]
    origins, dirs = ref.camera_rays(eye, c, up, 20, 18, view_height=height)
    want, _, kept = sref.render_trc(data, spacing, tf, origins, dirs, d, clip=planes)
    got, st = segcast.render(vol, tf, cam, 20, 18, method="trc", early_stop=1.0, skip=False,
                             clip=planes)
    assert st["samples"] == kept
    assert np.abs(got - want).max() <= 1e-5
    # Adaptive SRC: segments start at the cut, as if the clipped samples
    # did not exist -- the composer on the reference's kept samples.
    got, _ = segcast.render(vol, tf, cam, 20, 18, method="src", isa="scalar", clip=planes)
    affine = np.eye(4)
    for y, x, q in ref.ray_points(data.shape, affine, origins, dirs, 0.5):
        for p in planes:
            q = q[(q - np.asarray(p[:3])) @ np.asarray(p[3:]) >= 0]
        if not len(q):
            assert np.all(got[y, x] == 0)
            continue
        want_px, _ = segcast.composite(ref.trilinear(data, q), tf, method="src", step=0.5,
                                       early_stop=None)
        assert np.abs(got[y, x] - want_px[0]).max() <= 1e-5, (y, x)


def test_planes_are_in_world_coordinates():
    # The same object stored turned and placed elsewhere, with the same
    # world plane, gives the same image (as the unclipped one does).
    data = volume(12, 14, 16, seed=2)
    direction = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]], float)  # 90 degrees about z
    origin = np.array([10.0, -5.0, 3.0])
    spacing = (1.0, 1.2, 0.8)
    placed = segcast.Volume(data, spacing=spacing, origin=origin, direction=direction)
    # The world box of `placed`, re-stored axis-aligned: index (i, j, k) of
    # placed lies at world origin + D diag(s) (i, j, k); D turns x to y.
    plain_data = np.ascontiguousarray(np.flip(np.swapaxes(data, 1, 2), axis=2))
    plain = segcast.Volume(plain_data, spacing=(spacing[1], spacing[0], spacing[2]),
                           origin=origin - np.array([(data.shape[1] - 1) * spacing[1], 0, 0]))
    np.testing.assert_allclose(placed.center, plain.center, atol=1e-12)
    tf = segcast.TransferFunction.preset("mri-soft")
    c = np.array(placed.center)
    cam = segcast.Camera.orthographic(c + (5, -40, 8), c, (0, 0, 1), 30.0)
    plane = (*(c + (1, 0, 0)), 1.0, 0.5, 0.2)
    a, _ = segcast.render(placed, tf, cam, 24, 24, method="trc", clip=plane)
    b, _ = segcast.render(plain, tf, cam, 24, 24, method="trc", clip=plane)
    none, _ = segcast.render(placed, tf, cam, 24, 24, method="trc")
    assert np.abs(a - b).max() <= 1e-5
    assert np.abs(a - none).max() > 0.05


def test_fixed_src_represents_a_segment_by_a_kept_point():
    # Red behind the plane, faint green in front of it: a fixed-SRC segment
    # cut by the plane must not take its colour from the clipped part (its
    # lattice start, when that lies behind the plane).
    data = np.full((32, 16, 16), 100, np.uint8)
    data[:12] = 250
    table = np.zeros((256, 4), np.float32)
    table[90:110] = (0.0, 1.0, 0.0, 0.05)
    table[200:] = (1.0, 0.0, 0.0, 1.0)
    tf = segcast.TransferFunction(table, (0.0, 255.0))
    vol = segcast.Volume(data)
    c = np.array(vol.center)
    cam = segcast.Camera.perspective(c - (1, 2, 60), c, (0, 1, 0), 12.0)
    plane = (0, 0, 12.3, 0, 0, 1)
    for n in (2, 3, 5):
        image, _ = segcast.render(vol, tf, cam, 24, 24, method="src-fixed", n=n, step=0.7,
                                  clip=plane)
        assert image[..., 1].max() > 0.1
        assert image[..., 0].max() == 0.0, n
    unclipped, _ = segcast.render(vol, tf, cam, 24, 24, method="src-fixed", n=3)
    assert unclipped[..., 0].max() > 0.5
