"""Blend modes and back-to-front composition (segcast.h, "Blend modes",
"Back to front"): MIP, MinIP and average against numpy on the same
samples, and eq. 3 / eq. 10 equal to front to back on every method."""
import os

import numpy as np
import pytest

import segcast
import segcast_reference as ref

CH2 = "/usr/share/mricron/templates/ch2.nii.gz"
METHODS = ("trc", "src", "src-fixed")


def grey_ramp(lo=0.0, hi=255.0):
    """r = g = b = (v - lo) / (hi - lo), opacity 1: the image is the value."""
    table = np.ones((256, 4), np.float32)
    table[:, :3] = np.linspace(0.0, 1.0, 256, dtype=np.float32)[:, None]
    return segcast.TransferFunction(table, (lo, hi))


def test_axis_aligned_projections_equal_numpy_along_the_view_axis():
    # Step 1 along -z from an integer eye, pixels on voxel centres: the
    # samples are the voxels themselves.
    rng = np.random.default_rng(7)
    nz, ny, nx = 24, 16, 32
    data = rng.integers(0, 256, (nz, ny, nx)).astype(np.uint8)
    vol = segcast.Volume(data)
    cx, cy = (nx - 1) / 2, (ny - 1) / 2
    cam = segcast.Camera.orthographic((cx, cy, nz + 9.0), (cx, cy, (nz - 1) / 2), (0, 1, 0),
                                      float(ny))
    tf = grey_ramp()
    # Row 0 is the top (+y), columns run along +x.
    view = data[:, ::-1, :].astype(np.float64)
    for blend, want in (("mip", view.max(axis=0)), ("minip", view.min(axis=0)),
                        ("average", view.mean(axis=0))):
        for method in ("trc", "src-fixed"):
            if method == "src-fixed" and blend != "mip":
                continue
            n = 1 if method == "trc" else 1  # src-fixed with n = 1 is TRC
            image, st = segcast.render(vol, tf, cam, nx, ny, method=method, n=n, step=1.0,
                                       blend=blend)
            # Every lattice point is taken or (MIP, MinIP: TRC) skipped as
            # unable to change the result.
            assert st["samples"] + st["skipped_samples"] == nx * ny * nz
            assert st["terminated_rays"] == 0
            assert np.abs(image[..., 0] * 255.0 - want).max() <= 1e-3, (blend, method)
            assert np.all(image[..., 3] == 1.0)


@pytest.mark.skipif(not os.path.exists(CH2), reason="ch2.nii.gz (mricron-data) is missing")
def test_mip_of_ch2_equals_the_maximum_of_the_same_samples():
    nibabel = pytest.importorskip("nibabel")
    img = nibabel.load(CH2)
    data = np.ascontiguousarray(np.asarray(img.dataobj).T)  # (z, y, x)
    spacing = tuple(float(s) for s in img.header.get_zooms()[:3])
    vol = segcast.Volume(data, spacing=spacing)
    lo, hi = float(data.min()), float(data.max())
    tf = grey_ramp(lo, hi)
    d = np.array([0.2, -1.0, 0.1])
    d /= np.linalg.norm(d)
    center = np.array(vol.center)
    extent = (np.array(vol.dims) - 1) * np.array(spacing)
    diag = float(np.linalg.norm(extent))
    eye = center - diag * d
    w = h = 40
    cam = segcast.Camera.orthographic(eye, center, (0, 0, 1), diag)
    # The definition, on the oracle (double positions); the SIMD renderers
    # (float lanes, lib/simd/loop_blend.h) agree with it within segcast.h's
    # SIMD bound, 1e-5 per channel.
    image, st = segcast.render(vol, tf, cam, w, h, method="trc", step=1.0, blend="mip",
                               isa="scalar")
    assert st["isa"] == "scalar"
    simd, st = segcast.render(vol, tf, cam, w, h, method="trc", step=1.0, blend="mip")
    assert np.abs(simd - image).max() <= 1e-5, st["isa"]
    origins, dirs = ref.camera_rays(eye, center, (0, 0, 1), w, h, view_height=diag)
    want = np.zeros((h, w))
    hit = np.zeros((h, w), bool)
    for y, x, q in ref.ray_points(data.shape, np.diag(list(spacing) + [1.0]), origins, dirs,
                                  step=1.0):
        if len(q):
            want[y, x] = (ref.trilinear(data, q).max() - lo) / (hi - lo)
            hit[y, x] = True
    assert hit.sum() > w * h / 4
    assert np.abs(image[..., 0][hit] - want[hit]).max() <= 1e-6
    assert np.all(image[..., 3][~hit] == 0)


def test_composite_reduces_segments_as_n_copies():
    tf = grey_ramp()
    samples = np.array([[10, 11, 12, 200, 201, 50, 51, 52, 53, 54]], np.float32)
    for blend, fn in (("mip", np.max), ("minip", np.min), ("average", np.mean)):
        rgba, _ = segcast.composite(samples, tf, method="trc", blend=blend)
        assert rgba[0, 0] * 255 == pytest.approx(fn(samples), abs=1e-3)
    # Fixed SRC, n = 3: segments [10 11 12] [200 201 50] [51 52 53] [54],
    # each its first sample: mean (10 * 3 + 200 * 3 + 51 * 3 + 54) / 10.
    rgba, _ = segcast.composite(samples, tf, method="src-fixed", n=3, blend="average")
    assert rgba[0, 0] * 255 == pytest.approx((10 * 3 + 200 * 3 + 51 * 3 + 54) / 10, abs=1e-3)
    # NaN is ignored; a ray of NaN alone shows the background.
    rgba, _ = segcast.composite(np.array([[np.nan, 30, np.nan]], np.float32), tf, blend="mip")
    assert rgba[0, 0] * 255 == pytest.approx(30, abs=1e-3)
    rgba, _ = segcast.composite(np.array([[np.nan]], np.float32), tf, blend="mip",
                                background=(0.5, 0.5, 0.5, 1.0))
    assert np.array_equal(rgba[0], np.float32([0.5, 0.5, 0.5, 1.0]))


def test_back_to_front_equals_front_to_back_on_every_method():
    vol = segcast.Volume(segcast.phantom("shepp-logan", 48), spacing=(1.0, 0.9, 1.1))
    tf = segcast.TransferFunction.preset("shepp-logan")
    c = np.array(vol.center)
    cams = (segcast.Camera.looking(vol, "-y", "+z"),
            segcast.Camera.perspective(c + (20, -80, 15), c, (0, 0, 1), 45.0))
    for cam in cams:
        for method in METHODS:
            for shade in (False, True):
                # Front to back exactly (early_stop 1): back to front has no
                # early termination.  On the scalar renderer (the oracle),
                # then on the best ISA: the SIMD renderers composite back to
                # front with every method, within their bound of the oracle
                # (segcast.h, "Numerics": on this anisotropic 48^3 volume
                # TRC and fixed SRC measure 1.2e-5 and 1.7e-5 also front to
                # back; tests/c/test_simd.c holds its scenes to 1e-5).
                kw = dict(method=method, early_stop=1.0, shade=shade, isa="scalar")
                ftb, a = segcast.render(vol, tf, cam, 36, 32, **kw)
                btf, b = segcast.render(vol, tf, cam, 36, 32, back_to_front=True, **kw)
                assert b["isa"] == "scalar"
                assert np.abs(btf - ftb).max() <= 1e-6, (method, shade)
                assert b["terminated_rays"] == 0
                assert b["samples"] == a["samples"]
                assert b["composites"] == a["composites"]
                kw["isa"] = "auto"
                simd, c = segcast.render(vol, tf, cam, 36, 32, back_to_front=True, **kw)
                assert c["isa"] == segcast.isa_best() and c["terminated_rays"] == 0
                assert np.abs(simd - btf).max() <= 5e-5, (method, shade, c["isa"])
    # The default early_stop stops front to back early; back to front takes
    # every sample, within the early-stop bound of segcast.h (2^-9).
    table = np.full((256, 4), 0.3, np.float32)
    table[:20, 3] = 0.0
    dense = segcast.TransferFunction(table, (0.0, 255.0))
    ftb, a = segcast.render(vol, dense, cams[0], 36, 32, method="trc", isa="scalar")
    btf, b = segcast.render(vol, dense, cams[0], 36, 32, method="trc", back_to_front=True)
    assert a["terminated_rays"] > 0 and b["samples"] > a["samples"]
    assert np.abs(btf - ftb).max() <= 2.0 ** -9


def test_back_to_front_of_long_rays_in_composite():
    # More samples than the 16 x 16 x ... groups of one level, and than a
    # render can take in a ray (the top level folding into itself).
    rng = np.random.default_rng(3)
    tf = segcast.TransferFunction.preset("mri-soft")
    for length in (1, 15, 16, 17, 257, 5000):
        samples = rng.uniform(0, 255, (3, length)).astype(np.float32)
        for method in METHODS:
            ftb, _ = segcast.composite(samples, tf, method=method, step=0.01)
            btf, st = segcast.composite(samples, tf, method=method, step=0.01,
                                        back_to_front=True)
            assert np.abs(btf - ftb).max() <= 1e-6, (length, method)
            assert st["terminated_rays"] == 0


def test_mip_skips_bricks_below_the_running_maximum_exactly():
    data = segcast.phantom("shepp-logan", 64)
    vol = segcast.Volume(data)
    tf = grey_ramp()
    for look, up in (("-y", "+z"), ("+x", "+z")):
        cam = segcast.Camera.looking(vol, look, up)
        for blend in ("mip", "minip"):
            # The scalar renderer's brick-range skipping (the SIMD ones skip
            # per point, tests/c/test_simd.c; OpenCL takes every point).
            full, a = segcast.render(vol, tf, cam, 48, 40, method="trc", blend=blend,
                                     skip=False, isa="scalar")
            fast, b = segcast.render(vol, tf, cam, 48, 40, method="trc", blend=blend,
                                     isa="scalar")
            assert np.array_equal(full, fast), (look, blend)
            assert b["skipped_samples"] > 0 and a["skipped_samples"] == 0
            assert b["samples"] + b["skipped_samples"] == a["samples"]
    # A perspective camera inside the volume, and NaN voxels (never a
    # maximum, and a brick of NaN alone is skipped).
    f = data.astype(np.float32)
    f[20:30, 20:40, :] = np.nan
    vol = segcast.Volume(f)
    c = np.array(vol.center)
    cam = segcast.Camera.perspective(c + (3, -5, 2), c, (0, 0, 1), 100.0)
    full, _ = segcast.render(vol, tf, cam, 40, 40, method="trc", blend="mip", skip=False,
                             isa="scalar")
    fast, st = segcast.render(vol, tf, cam, 40, 40, method="trc", blend="mip", isa="scalar")
    assert np.array_equal(full, fast) and st["skipped_samples"] > 0
