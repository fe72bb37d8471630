"""Gradient shading (segcast.h, "Shading"): Blinn-Phong against a NumPy
reference, the ambient-only identity, the headlight's cosine law on a
sphere, the gradients taken only where something is seen, and the paths
that do not shade yet saying so."""
import os
import subprocess
import sys

import numpy as np
import pytest

import segcast
import segcast_reference as ref
import shade_reference as sref

METHODS = ("trc", "src", "src-fixed")


def sphere(size=48, radius=18.0, width=2.0):
    """A float32 ball: 255 inside, 0 outside, a smooth shell of `width`
    voxels at `radius` about the centre, so that its gradient is radial."""
    c = (size - 1) / 2.0
    z, y, x = np.mgrid[:size, :size, :size].astype(np.float64)
    r = np.sqrt((x - c) ** 2 + (y - c) ** 2 + (z - c) ** 2)
    return (255.0 / (1.0 + np.exp((r - radius) / (width / 4.0)))).astype(np.float32)


def white_surface_tf():
    """White, opaque from value 128 up: a surface at the sphere's shell."""
    table = np.zeros((256, 4), np.float32)
    table[:, :3] = 1.0
    table[128:, 3] = 1.0
    return segcast.TransferFunction(table, (0.0, 255.0))


def ortho(volume, direction=(0, 0, -1), up=(0, 1, 0), height=None):
    center = np.array(volume.center)
    extent = (np.array(volume.dims) - 1) * np.array(volume.spacing)
    diag = float(np.linalg.norm(extent))
    eye = center - diag * np.asarray(direction, float)
    return segcast.Camera.orthographic(eye, center, up, height or diag), eye, center


def test_ambient_only_equals_unshaded_on_every_method():
    data = segcast.phantom("shepp-logan", 48)
    vol = segcast.Volume(data, spacing=(1.0, 1.2, 0.9))
    tf = segcast.TransferFunction.preset("shepp-logan")
    for perspective in (False, True):
        cam = segcast.Camera.looking(vol, "-y", "+z")
        if perspective:
            c = np.array(vol.center)
            cam = segcast.Camera.perspective(c + (0, -90, 10), c, (0, 0, 1), 40.0)
        for method in METHODS:
            for isa in ("scalar", None):
                for back_to_front in (False, True):
                    kw = dict(method=method, isa=isa, back_to_front=back_to_front)
                    lit, st = segcast.render(vol, tf, cam, 40, 36, shade=True, ambient=1.0,
                                             diffuse=0.0, specular=0.0, **kw)
                    assert st["gradient_samples"] > 0
                    # Against the unshaded render of the path that shaded
                    # (stats.isa: the SIMD renderers shade; back to front
                    # still runs on the scalar one, segcast.h "Backends").
                    kw["isa"] = st["isa"]
                    plain, _ = segcast.render(vol, tf, cam, 40, 36, **kw)
                    assert np.abs(lit - plain).max() <= 1e-5, (perspective, kw)
                    if st["isa"] == "scalar":
                        assert np.array_equal(lit, plain), (perspective, kw)


def test_shaded_trc_equals_the_numpy_reference():
    # Anisotropic spacing, a directional light and specular highlights: every
    # part of the formula, against the reference written from segcast.h.
    data = sphere(24, 8.0, 3.0)
    spacing = (1.0, 1.25, 0.8)
    vol = segcast.Volume(data, spacing=spacing)
    table = np.zeros((256, 4), np.float32)
    table[:, 0] = np.linspace(0.2, 1.0, 256)
    table[:, 1] = 0.6
    table[:, 2] = np.linspace(1.0, 0.3, 256)
    table[:, 3] = np.clip(np.linspace(-0.4, 0.6, 256), 0, 1)
    tf = segcast.TransferFunction(table, (0.0, 255.0))
    d = np.array([0.3, -1.0, 0.2])
    d /= np.linalg.norm(d)
    cam, eye, center = ortho(vol, d, (0, 0, 1))
    origins, dirs = ref.camera_rays(eye, center, (0, 0, 1), 20, 18,
                                    view_height=float(np.linalg.norm((np.array(vol.dims) - 1)
                                                                     * spacing)))
    light = (1.0, 0.5, -0.7)
    coefficients = dict(ka=0.15, kd=0.6, ks=0.4, power=12.0)
    want, lit_count, _ = sref.render_trc(data, spacing, tf, origins, dirs, d, step=0.5,
                                         light=light, shading=True, **coefficients)
    got, st = segcast.render(vol, tf, cam, 20, 18, method="trc", step=0.5, early_stop=1.0,
                             skip=False, shade=True, ambient=0.15, diffuse=0.6, specular=0.4,
                             specular_power=12.0, light=light)
    assert np.abs(got - want).max() <= 1e-5
    # Gradients only for the samples of non-zero opacity: 6 samples each.
    assert st["gradient_samples"] == 6 * lit_count
    assert lit_count < st["samples"]
    # The headlight, and gradient opacity without shading.
    want, _, _ = sref.render_trc(data, spacing, tf, origins, dirs, d, shading=True)
    got, _ = segcast.render(vol, tf, cam, 20, 18, method="trc", early_stop=1.0, shade=True)
    assert np.abs(got - want).max() <= 1e-5
    want, _, _ = sref.render_trc(data, spacing, tf, origins, dirs, d, gradient_opacity=True)
    got, _ = segcast.render(vol, tf, cam, 20, 18, method="trc", early_stop=1.0,
                            gradient_opacity=True)
    assert np.abs(got - want).max() <= 1e-5
    plain, _ = segcast.render(vol, tf, cam, 20, 18, method="trc", early_stop=1.0)
    assert np.abs(got - plain).max() > 0.01  # the factor changes the image


def test_headlight_sphere_follows_the_cosine_law():
    size, radius = 64, 24.0
    # A soft shell (about 6 voxels): central differences one voxel apart
    # then see a nearly linear profile, whose gradient is radial.
    vol = segcast.Volume(sphere(size, radius, 6.0))
    cam, _, _ = ortho(vol, height=float(size - 1))
    w = 63  # an odd width: one pixel on the centre of view
    image, _ = segcast.render(vol, white_surface_tf(), cam, w, w, method="trc", step=0.25,
                              early_stop=1.0, shade=True, ambient=0.0, diffuse=1.0,
                              specular=0.0)
    lum = image[..., 0].astype(np.float64)
    centre = (w - 1) // 2
    y, x = np.unravel_index(np.argmax(lum), lum.shape)
    assert abs(y - centre) <= 1 and abs(x - centre) <= 1, (y, x)
    # Pixel spacing: the view height (size - 1) over w pixels.  N.L on the
    # sphere's visible face is cos(theta) = sqrt(1 - (rho / R)^2); the
    # surface sits where the shell crosses 128, at the radius itself.
    pitch = (size - 1) / w
    rho = np.hypot(*np.mgrid[:w, :w] - centre) * pitch
    inside = rho < 0.9 * radius
    want = np.sqrt(1.0 - (rho[inside] / radius) ** 2)
    assert np.abs(lum[inside] - want).max() < 0.015  # 0.008 measured
    # Falling off: brighter at the centre than at half and 0.8 radius.
    ring = lambda r: lum[np.abs(rho - r * radius) < 0.5].mean()
    assert ring(0.0) > ring(0.5) > ring(0.8)
    assert ring(0.8) == pytest.approx(0.6, abs=0.015)


def test_two_sided_normals_face_the_viewer():
    # A ramp along z seen from both ends: from +z its gradient points at the
    # eye, from -z away from it, and is flipped, so both faces are lit
    # head on (N.L = 1).  Without the flip the second view would be black.
    z = np.arange(32, dtype=np.float32)
    ramp = np.clip((z - 8) * 16, 0, 255)
    data = np.broadcast_to(ramp[:, None, None], (32, 16, 16)).copy()
    table = np.zeros((256, 4), np.float32)
    table[:, :3] = 1.0
    table[100:161, 3] = 1.0  # an opaque band on the ramp
    tf = segcast.TransferFunction(table, (0.0, 255.0))
    vol = segcast.Volume(data)
    images = []
    for direction in ((0, 0, -1), (0, 0, 1)):
        cam, _, _ = ortho(vol, direction, height=10.0)
        img, _ = segcast.render(vol, tf, cam, 8, 8, method="trc", early_stop=1.0, shade=True,
                                ambient=0.0, diffuse=1.0, specular=0.0)
        images.append(img)
    assert images[0][..., 0].min() > 0.99
    assert np.abs(images[0] - images[1]).max() <= 1e-6


def test_adaptive_src_shades_each_segment_once():
    vol = segcast.Volume(segcast.phantom("shepp-logan", 48))
    tf = segcast.TransferFunction.preset("shepp-logan")
    cam = segcast.Camera.looking(vol, "-y", "+z")
    _, trc = segcast.render(vol, tf, cam, 32, 32, method="trc", shade=True)
    _, src = segcast.render(vol, tf, cam, 32, 32, method="src", shade=True)
    _, fixed = segcast.render(vol, tf, cam, 32, 32, method="src-fixed", shade=True)
    for st in (trc, src, fixed):
        # One gradient (6 samples) per classified segment at most.
        assert 0 < st["gradient_samples"] <= 6 * st["tf_lookups"]
    assert src["gradient_samples"] < trc["gradient_samples"]
    assert fixed["gradient_samples"] < trc["gradient_samples"]
    _, off = segcast.render(vol, tf, cam, 32, 32, method="trc")
    assert off["gradient_samples"] == 0


def compare_opencl(tolerance, counters):
    """OpenCL against the scalar oracle on every method and new setting."""
    vol = segcast.Volume(segcast.phantom("shepp-logan", 32), spacing=(1.0, 1.1, 0.9))
    tf = segcast.TransferFunction.preset("shepp-logan")
    c = np.array(vol.center)
    cams = (segcast.Camera.looking(vol, "-y", "+z"),
            segcast.Camera.perspective(c + (10, -50, 8), c, (0, 0, 1), 50.0))
    settings = [dict(shade=True), dict(shade=True, light=(1, -1, 0.5), specular=0.6),
                dict(gradient_opacity=True), dict(back_to_front=True, early_stop=1.0),
                dict(blend="mip"), dict(blend="minip"), dict(blend="average"),
                dict(clip=[(*c, 1, 0.2, 0), (*(c + 3), 0, 0, -1)], shade=True)]
    for cam in cams:
        for method in METHODS:
            for kw in settings:
                cpu, a = segcast.render(vol, tf, cam, 20, 16, method=method, isa="scalar",
                                        skip=False, **kw)
                gpu, b = segcast.render(vol, tf, cam, 20, 16, method=method, skip=False,
                                        backend="opencl", **kw)
                assert np.abs(gpu - cpu).max() <= tolerance, (method, kw)
                if counters:
                    for key in ("samples", "gradient_samples", "tf_lookups", "composites"):
                        assert a[key] == b[key], (method, kw, key)


def test_opencl_runs_the_same_code_as_the_scalar_renderer():
    # cl/render.cl includes lib/kernel/shade.h, blend.h and clip.h through
    # kernel/march.h.  The double kernels ($SEGCAST_OPENCL_FP64, read when a
    # context opens its device: so in a process of their own) give the
    # oracle's bits and counters; the float default is within 5e-5 (2.2e-5
    # measured: the specular power amplifies the float normal's rounding).
    if not segcast.opencl_devices():
        pytest.skip("no OpenCL device")
    env = dict(os.environ, SEGCAST_OPENCL_FP64="1")
    env.pop("SEGCAST_OPENCL_FP32", None)
    p = subprocess.run([sys.executable, "-c", "import test_py_shade as t; "
                        "t.compare_opencl(1e-6, True)"], cwd=os.path.dirname(__file__),
                       env=env, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    compare_opencl(5e-5, False)


@pytest.mark.parametrize("kw, match", [
    (dict(shade=True, ambient=-0.1), "ambient"),
    (dict(shade=True, specular_power=float("nan")), "specular_power"),
    (dict(shade=True, light=(0, 0, 0)), "light"),
    (dict(shade=True, blend="mip"), "shade"),
    (dict(back_to_front=True, blend="average"), "back_to_front"),
    (dict(blend="brightest"), "blend"),
    (dict(clip=(0, 0, 0, 0, 0, 0)), "clip_planes"),
    (dict(clip=[(0, 0, 0, 1, 0, 0)] * 7), "at most 6"),
])
def test_bad_settings_are_refused(kw, match):
    vol = segcast.Volume(segcast.phantom("shepp-logan", 16))
    tf = segcast.TransferFunction.preset("shepp-logan")
    cam = segcast.Camera.looking(vol, "-y", "+z")
    with pytest.raises(ValueError, match=match):
        segcast.render(vol, tf, cam, 8, 8, **kw)
