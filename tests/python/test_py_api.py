"""The public names: version, eq. 7, transfer functions, cameras, phantoms,
backends."""
import math
import re

import numpy as np
import pytest

import segcast
from segcast import ffi, lib


def test_version_is_the_libraries():
    assert segcast.__version__ == ffi.string(lib.segcast_version()).decode()
    assert re.fullmatch(r"\d+\.\d+\.\d+", segcast.__version__)
    major, minor, patch = map(int, segcast.__version__.split("."))
    assert lib.segcast_version_number() == major * 10000 + minor * 100 + patch
    # The header the module was compiled against says the same.
    assert ffi.string(lib.SEGCAST_VERSION_STRING).decode() == segcast.__version__
    assert lib.SEGCAST_VERSION_NUMBER == lib.segcast_version_number()


def c_weight(a, n, single):
    fn = lib.segcast_segment_weightf if single else lib.segcast_segment_weight
    return fn(float(a), float(n))


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_segment_weight_equals_the_c_function(dtype):
    rng = np.random.default_rng(1)
    alpha = np.concatenate([rng.random(200), [0.0, 1.0, 1e-30, 5e-324, 1 - 1e-9, 0.5,
                                              -0.1, 1.5, np.nan]]).astype(dtype)
    n = np.concatenate([rng.uniform(0, 50, 200), [3, 3, 1e6, 7, 2, 0, 3, 3, 3]]).astype(dtype)
    w = segcast.segment_weight(alpha, n)
    assert w.dtype == dtype and w.shape == alpha.shape
    want = np.array([c_weight(a, m, dtype == np.float32) for a, m in zip(alpha, n)], dtype)
    np.testing.assert_array_equal(w, want)
    o = segcast.segment_opacity(alpha, n)
    fn = lib.segcast_segment_opacityf if dtype == np.float32 else lib.segcast_segment_opacity
    np.testing.assert_array_equal(o, np.array([fn(float(a), float(m)) for a, m in zip(alpha, n)],
                                              dtype))


def test_segment_weight_eq7():
    a = np.linspace(0.01, 1.0, 25)[:, None]
    n = np.arange(1, 9)[None, :]
    w = segcast.segment_weight(a, n)
    assert w.shape == (25, 8) and w.dtype == np.float64
    # W(A, n) = sum_{k<n} (1 - A)^k and (1 - A)^n = 1 - A W (eq. 7).
    series = np.array([[sum((1 - x) ** k for k in range(m)) for m in range(1, 9)]
                       for x in a[:, 0]])
    np.testing.assert_allclose(w, series, rtol=1e-12)
    np.testing.assert_allclose((1 - a) ** n, 1 - a * w, atol=1e-14)
    np.testing.assert_allclose(segcast.segment_opacity(a, n), a * w, rtol=1e-12)
    # The limits of segcast.h.
    assert segcast.segment_weight(0.0, 7.0) == 7.0
    assert segcast.segment_weight(1e-300, 7.0) == 7.0
    assert segcast.segment_weight(1.0, 5.0) == 1.0
    assert segcast.segment_weight(0.3, 0.0) == 0.0
    assert math.isnan(segcast.segment_weight(1.5, 2.0))
    assert math.isnan(segcast.segment_weight(0.5, -1.0))


def test_segment_weight_dtypes_and_scalars():
    f = np.float32
    assert segcast.segment_weight(f(0.5), f(3)).dtype == np.float32
    assert segcast.segment_weight(np.ones(3, f) / 2, 3).dtype == np.float32
    # alpha decides the dtype; n is a count (segment_weight's docstring).
    assert segcast.segment_weight(np.ones(3, f) / 2, np.float64(3)).dtype == np.float32
    assert segcast.segment_weight(np.ones(3, f) / 2, np.arange(3)).dtype == np.float32
    assert segcast.segment_opacity(f(0.5), np.arange(3, dtype=np.int64)).dtype == np.float32
    assert segcast.segment_weight(0.5, 3).dtype == np.float64
    assert segcast.segment_weight([0.5, 0.25], 2).dtype == np.float64
    assert np.ndim(segcast.segment_weight(0.5, 3)) == 0
    assert float(segcast.segment_weight(0.5, 3)) == 1.75


def test_transfer_function_table():
    table = np.array([[1, 0, 0, 0], [0, 1, 0, 0.5], [0, 0, 1, 1]], np.float64)
    tf = segcast.TransferFunction(table, (10, 20), unit=2.0)
    assert tf.table.dtype == np.float32 and tf.table.shape == (3, 4)
    np.testing.assert_array_equal(tf.table, table.astype(np.float32))
    assert tf.domain == (10.0, 20.0) and tf.unit == 2.0
    assert not tf.table.flags.writeable
    # Classification: opacity per unit 2, at step 1 unit -> 1 - (1-a)^0.5.
    rgba, _ = segcast.composite(np.array([[15.0]], np.float32), tf, step=0.5)
    want_alpha = 1 - (1 - 0.5) ** 0.5
    np.testing.assert_allclose(rgba[0], [0, want_alpha, 0, want_alpha], rtol=1e-6)


def test_transfer_function_from_points_and_preset():
    tf = segcast.TransferFunction.from_points(
        opacity=[(50, 0.0), (100, 0.10), (200, 0.40)],
        color=[(50, (0.8, 0.4, 0.3)), (255, (1.0, 1.0, 0.9))], domain=(0, 255), size=256)
    preset = segcast.TransferFunction.preset("mri-soft")
    assert preset.domain == (0.0, 255.0) and preset.unit == 1.0 and preset.table.shape == (256, 4)
    np.testing.assert_allclose(tf.table, preset.table, atol=1e-6)
    # The documented points of mri-soft (segcast.h, docs/scenes.md).
    t = preset.table
    assert t[50, 3] == 0 and t[0, 3] == 0
    assert t[100, 3] == pytest.approx(0.10, abs=1e-6)
    assert t[200, 3] == pytest.approx(0.40, abs=1e-6) and t[255, 3] == pytest.approx(0.40, abs=1e-6)
    np.testing.assert_allclose(t[50, :3], [0.8, 0.4, 0.3], atol=1e-6)
    np.testing.assert_allclose(t[255, :3], [1.0, 1.0, 0.9], atol=1e-6)
    assert "mri-soft" in segcast.TransferFunction.preset_names()
    for name in segcast.phantom_names():
        assert name in segcast.TransferFunction.preset_names()
        segcast.TransferFunction.preset(name)
    # Default domain: the control points' span; default colour white.
    tf = segcast.TransferFunction.from_points(opacity=[(10, 0.0), (30, 1.0)], size=3)
    assert tf.domain == (10.0, 30.0)
    np.testing.assert_allclose(tf.table, [[1, 1, 1, 0], [1, 1, 1, 0.5], [1, 1, 1, 1]], atol=1e-7)


def test_cameras():
    cam = segcast.Camera.orthographic((0, -10, 0), (0, 0, 0), (0, 0, 1), 5.0)
    assert cam.projection == "orthographic" and cam.param == 5.0
    assert cam.eye == (0, -10, 0) and cam.center == (0, 0, 0)
    cam = segcast.Camera.perspective((1, 2, 3), (4, 5, 6), (0, 0, 1), 30)
    assert cam.projection == "perspective" and cam.param == 30.0
    vol = segcast.Volume(np.zeros((5, 7, 9), np.uint8), spacing=(1, 2, 3))
    cam = segcast.Camera.looking(vol, "-y", "+z")
    assert cam.center == pytest.approx(vol.center) == (4.0, 6.0, 6.0)
    diag = math.sqrt(8 ** 2 + 12 ** 2 + 12 ** 2)
    assert cam.param == pytest.approx(diag)             # height None: fit
    assert cam.eye == pytest.approx((4.0, 6.0 + diag, 6.0))  # looking along -y
    assert segcast.Camera.looking(vol, "+x", "+y", height=3).param == 3.0
    with pytest.raises(TypeError):
        segcast.Camera()


def test_phantoms():
    names = segcast.phantom_names()
    assert {"shepp-logan", "marschner-lobb", "noise"} <= set(names)
    for name in names:
        p = segcast.phantom(name, 24)
        assert p.shape == (24, 24, 24) and p.dtype == np.uint8 and p.flags.c_contiguous
        assert p.max() > p.min()
    np.testing.assert_array_equal(segcast.phantom("shepp-logan", 24),
                                  segcast.phantom("shepp-logan", 24))


def test_isa_and_opencl():
    assert segcast.isa_supported("scalar") and segcast.isa_supported("auto")
    assert segcast.isa_best() in ("scalar", "sse2", "avx2", "avx512")
    assert segcast.isa_supported(segcast.isa_best())
    with pytest.raises(ValueError):
        segcast.isa_supported("mmx")
    devices = segcast.opencl_devices()
    assert isinstance(devices, list) and all(isinstance(d, str) and d for d in devices)


def test_docstrings():
    for name in segcast.__all__:
        obj = getattr(segcast, name)
        if name != "__version__":
            assert obj.__doc__ and len(obj.__doc__) > 20, name
    assert "eq. 7" in segcast.segment_weight.__doc__
    assert "eq. 2" in segcast.composite.__doc__ and "eq. 7-9" in segcast.composite.__doc__
    for cls in (segcast.TransferFunction, segcast.Camera):
        for attr in vars(cls):
            if not attr.startswith("_"):
                assert getattr(cls, attr).__doc__, (cls, attr)
