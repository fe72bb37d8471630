"""Arguments as a demanding user passes them: integers must be integers
(or numpy integers; never a float, a bool or a str), numbers numbers,
sequences of their length; every error names its argument; sizes past the
library's limits raise its LimitError before anything is allocated; and
the smaller promises: Volume.borrowed, segment_weight's dtype, fixed SRC's
representative."""
import numpy as np
import pytest

import segcast


@pytest.fixture(scope="module")
def scene():
    vol = segcast.Volume(segcast.phantom("shepp-logan", 16))
    return vol, segcast.TransferFunction.preset("shepp-logan"), segcast.Camera.looking(vol)


def test_image_size_past_the_limit_before_allocating(scene):
    # 100000 x 100000 x 4 float32 would be 149 GiB: the library's limit
    # answers, not numpy's MemoryError.
    with pytest.raises(segcast.LimitError, match="width 100000") as e:
        segcast.render(*scene, 100000, 100000)
    assert e.value.status == segcast.lib.SEGCAST_ERROR_LIMIT
    with pytest.raises(segcast.LimitError, match="height 70000"):
        segcast.render(*scene, 16, 70000)
    # Out of range, not "must be positive".
    with pytest.raises(segcast.LimitError, match="width 4294967296: out of range"):
        segcast.render(*scene, 2 ** 32, 8)
    with pytest.raises(ValueError, match="width 0: must be >= 1"):
        segcast.render(*scene, 0, 8)
    image, _ = segcast.render(*scene, 3, 2)
    assert image.shape == (2, 3, 4)


def test_phantom_size_past_the_limit_before_allocating():
    with pytest.raises(segcast.LimitError, match="size 1000000") as e:
        segcast.phantom("noise", 10 ** 6)
    assert "SEGCAST_MAX_PHANTOM_SIZE" in str(e.value)
    with pytest.raises(ValueError, match="phantom: size -1"):
        segcast.phantom("noise", -1)
    with pytest.raises(TypeError, match="phantom: size"):
        segcast.phantom("noise", 8.0)
    assert segcast.phantom("noise", np.int16(4)).shape == (4, 4, 4)


@pytest.mark.parametrize("kw,words", [
    (dict(width=64.7), "width"), (dict(width="64"), "width"), (dict(width=True), "width"),
    (dict(height=np.float64(8)), "height"), (dict(M=2.5), "M"), (dict(n="3"), "n"),
    (dict(threads=1.0), "threads"), (dict(tile_size=False), "tile_size"),
    (dict(S="3"), "S"), (dict(step=None), "step"), (dict(early_stop=True), "early_stop"),
    (dict(G="2"), "G"), (dict(background=(0, 0, "0", 0)), "background"),
    (dict(region=((0, 0, 0.5), (8, 8, 8))), "region"),
])
def test_wrong_types_refused_by_name(scene, kw, words):
    args = dict(width=8, height=8)
    args.update(kw)
    width, height = args.pop("width"), args.pop("height")
    with pytest.raises(TypeError, match=words):
        segcast.render(*scene, width, height, **args)


@pytest.mark.parametrize("region,words", [
    (((0, 0, -1), (8, 8, 8)), r"region\[0\]\[2\] -1: must be >= 0"),
    (((0, 0), (8, 8)), r"region\[0\]: expected 3"),
    (((0, 0, 0),), "region: expected 2"),
    (((0, 0, 0), (8, 8, 8), (9, 9, 9)), "region: expected 2"),
])
def test_region_shape_and_sign_named(scene, region, words):
    with pytest.raises(ValueError, match=words):
        segcast.render(*scene, 8, 8, region=region)


def test_integers_of_numpy_accepted(scene):
    a, _ = segcast.render(*scene, np.int64(8), np.uint16(6), M=np.int32(4), threads=np.uint8(1),
                          region=(np.zeros(3, np.int64), np.array([8, 8, 8])))
    b, _ = segcast.render(*scene, 8, 6, M=4, threads=1, region=((0, 0, 0), (8, 8, 8)))
    np.testing.assert_array_equal(a, b)
    # Numbers of any real type for the real arguments.
    c, _ = segcast.render(*scene, 8, 6, S=np.float32(3), step=np.int8(1), early_stop=1)
    d, _ = segcast.render(*scene, 8, 6, S=3.0, step=1.0, early_stop=1.0)
    np.testing.assert_array_equal(c, d)


def test_composite_arguments():
    tf = segcast.TransferFunction.preset("mri-soft")
    s = np.full((2, 6), 120, np.float32)
    with pytest.raises(TypeError, match="M"):
        segcast.composite(s, tf, method="src", M=2.5)
    with pytest.raises(ValueError, match="n -1"):
        segcast.composite(s, tf, method="src-fixed", n=-1)
    # Gradients of the samples' size but another shape.
    with pytest.raises(ValueError, match="gradients shape"):
        segcast.composite(s, tf, method="src", G=1.0, gradients=np.zeros((3, 4), np.float32))
    with pytest.raises(ValueError, match="gradients shape"):
        segcast.composite(s, tf, method="src", G=1.0, gradients=np.zeros(12, np.float32))
    ok, _ = segcast.composite(s, tf, method="src", G=1.0, gradients=np.zeros_like(s))
    ray, _ = segcast.composite(s[0], tf, method="src", G=1.0, gradients=np.zeros(6, np.float32))
    np.testing.assert_array_equal(ok[:1], ray)


def test_camera_and_tf_numbers():
    with pytest.raises(TypeError, match="eye"):
        segcast.Camera.orthographic("abc", (0, 0, 0), (0, 0, 1), 3)
    with pytest.raises(TypeError, match="height"):
        segcast.Camera.orthographic((0, -5, 0), (0, 0, 0), (0, 0, 1), "3")
    with pytest.raises(TypeError, match="fov"):
        segcast.Camera.perspective((0, -5, 0), (0, 0, 0), (0, 0, 1), None)
    with pytest.raises(TypeError, match="domain"):
        segcast.TransferFunction(np.zeros((2, 4)), ("0", 1))
    with pytest.raises(TypeError, match="size"):
        segcast.TransferFunction.from_points([(0, 0.0), (1, 1.0)], size=16.5)
    # Was cffi's bare OverflowError, naming nothing.
    with pytest.raises(ValueError, match="from_points: size -1: must be >= 0"):
        segcast.TransferFunction.from_points([(0, 0.0), (1, 1.0)], size=-1)
    with pytest.raises(ValueError, match=r"color\[0\]"):
        segcast.TransferFunction.from_points([(0, 0.0)], color=[(0, (1, 1))])
    cam = segcast.Camera.orthographic(np.array([0, -5, 0]), (0, 0, 0), (0, 0, 1), np.float32(3))
    assert cam.param == 3.0


@pytest.mark.parametrize("array", [
    np.zeros((4, 4, 4), np.float64),                   # another dtype
    np.zeros((4, 5, 12), np.uint8)[:, :, ::2],         # another layout (Fortran order
                                                       # must declare axes: test_py_orientation)
    np.zeros((4, 4, 4), np.uint8),                     # already what C reads
])
def test_copy_true_is_never_borrowed(array):
    vol = segcast.Volume(array, copy=True)
    assert not vol.borrowed
    assert "copied" in repr(vol) and "borrowed" not in repr(vol)
    array[...] = 7  # the volume must not see it
    vol2 = segcast.Volume(np.zeros((4, 4, 4), np.uint8))
    assert vol2.borrowed and "borrowed" in repr(vol2)


def test_segment_weight_dtype_follows_alpha():
    alpha = np.linspace(0, 1, 5, dtype=np.float32)
    n = np.arange(5)
    w = segcast.segment_weight(alpha, n)
    assert w.dtype == np.float32
    want = np.array([segcast.lib.segcast_segment_weightf(float(a), float(k))
                     for a, k in zip(alpha, n)], np.float32)
    np.testing.assert_array_equal(w, want)
    assert segcast.segment_opacity(alpha, n).dtype == np.float32
    assert segcast.segment_weight(alpha.astype(np.float64), n.astype(np.float32)).dtype == \
        np.float64


@pytest.mark.parametrize("rep", ["last", "mean"])
def test_fixed_src_refuses_another_representative(scene, rep):
    tf = scene[1]
    s = np.linspace(0, 255, 24, dtype=np.float32).reshape(2, 12)
    with pytest.raises(ValueError, match="representative %r" % rep):
        segcast.composite(s, tf, method="src-fixed", representative=rep)
    with pytest.raises(ValueError, match="src-fixed"):
        segcast.render(*scene, 8, 8, method="src-fixed", representative=rep)


def test_fixed_src_default_is_first(scene):
    tf = scene[1]
    s = np.linspace(0, 255, 24, dtype=np.float32).reshape(2, 12)
    a, _ = segcast.composite(s, tf, method="src-fixed", n=4)
    b, _ = segcast.composite(s, tf, method="src-fixed", n=4, representative="first")
    np.testing.assert_array_equal(a, b)
    # TRC on every 4th sample at 4 times the step: what "first" means.
    c, _ = segcast.composite(s[:, ::4], tf, method="trc", step=4.0, copy=True)
    np.testing.assert_allclose(a, c, rtol=1e-5, atol=1e-6)
    # The C library refuses the mean too (segcast_settings check).
    settings = segcast.ffi.new("segcast_settings *")
    segcast.lib.segcast_settings_default(settings)
    settings.method = segcast.lib.SEGCAST_SRC_FIXED
    settings.representative = segcast.lib.SEGCAST_REP_MEAN
    out = segcast.ffi.new("float[8]")
    st = segcast.lib.segcast_composite(segcast.ffi.NULL, tf._handle, settings,
                                       segcast.ffi.from_buffer("float[]", s), segcast.ffi.NULL,
                                       2, 12, out, 8, segcast.ffi.NULL)
    assert st == segcast.lib.SEGCAST_ERROR_INVALID_ARGUMENT
    for rep in ("last", "first", "mean"):
        segcast.composite(s, tf, method="src", representative=rep)
