"""How numpy arrays reach C: no copy for C-contiguous uint8, uint16, int16
and float32 (the C side reads the caller's buffer), conversion only with
copy=True, a TypeError or ValueError naming the dtype or layout otherwise;
the (z, y, x) axis order."""
import sys

import numpy as np
import pytest

import segcast

DTYPES = [np.uint8, np.uint16, np.int16, np.float32]


def ramp_tf():
    """Opacity 0 at 0 rising to 0.5 at 100: a zero volume renders empty."""
    return segcast.TransferFunction.from_points(opacity=[(0, 0.0), (100, 0.5)],
                                                color=[(0, (1.0, 1.0, 1.0))], domain=(0, 100))


def front_view(volume, size=16, **kw):
    cam = segcast.Camera.looking(volume, "-y", "+z")
    image, _ = segcast.render(volume, ramp_tf(), cam, size, size, method="trc", skip=False, **kw)
    return image


@pytest.mark.parametrize("dtype", DTYPES)
def test_borrowed_without_copy(dtype):
    data = np.zeros((8, 9, 10), dtype)
    vol = segcast.Volume(data)
    assert vol.borrowed and vol.array is data and vol.dtype == np.dtype(dtype)
    # The library got a pointer to the array's own memory ...
    assert int(segcast.ffi.cast("uintptr_t", vol._buffer)) == data.ctypes.data
    assert front_view(vol).max() == 0.0
    # ... and reads it there: a change of the array shows in the next
    # render (skipping off, so nothing was derived from the old values).
    data[2:6, 3:6, 3:7] = 90
    assert front_view(vol)[..., 3].max() > 0.5
    # While borrowed, the array cannot be reallocated under the library.
    with pytest.raises(ValueError):
        data.resize((10, 10, 10))


@pytest.mark.parametrize("dtype", DTYPES)
def test_copy_true_holds_its_own_copy(dtype):
    data = np.zeros((8, 9, 10), dtype)
    vol = segcast.Volume(data, copy=True)
    assert not vol.borrowed and vol.array is None and vol.dtype == np.dtype(dtype)
    data[...] = 90
    assert front_view(vol).max() == 0.0


def test_reference_is_kept_and_dropped():
    data = np.zeros((4, 5, 6), np.uint8)
    before = sys.getrefcount(data)
    vol = segcast.Volume(data)
    assert sys.getrefcount(data) > before
    del vol
    assert sys.getrefcount(data) == before


@pytest.mark.parametrize("dtype", [np.float64, np.int32, np.int64, np.int8, np.uint32, np.float16])
def test_other_dtypes_need_copy(dtype):
    data = (np.arange(6 * 7 * 8).reshape(6, 7, 8) % 100).astype(dtype)
    with pytest.raises(TypeError, match=np.dtype(dtype).name):
        segcast.Volume(data)
    vol = segcast.Volume(data, copy=True)
    assert vol.dtype == np.float32 and vol.shape == data.shape
    np.testing.assert_array_equal(front_view(vol), front_view(segcast.Volume(data.astype(np.float32))))


def test_byte_swapped_needs_copy():
    data = (np.arange(6 * 7 * 8).reshape(6, 7, 8) % 100).astype(">u2")
    with pytest.raises(TypeError, match="byte-swapped"):
        segcast.Volume(data)
    vol = segcast.Volume(data, copy=True)
    assert vol.dtype == np.uint16
    np.testing.assert_array_equal(front_view(vol), front_view(segcast.Volume(data.astype(np.uint16))))


@pytest.mark.parametrize("make", [
    lambda a: a[:, :, ::2],                # strided
    lambda a: a.transpose(1, 0, 2),        # permuted axes
])
def test_non_contiguous_layouts_need_copy(make):
    # (Fortran order needs its axes declared: test_py_orientation.py.)
    base = (np.arange(8 * 9 * 10).reshape(8, 9, 10) % 100).astype(np.uint8)
    data = make(base)
    with pytest.raises(ValueError, match="C-contiguous"):
        segcast.Volume(data)
    vol = segcast.Volume(data, copy=True)
    # A private converted array: the caller's is not borrowed.
    assert vol.shape == data.shape and not vol.borrowed
    assert vol.array is not data and vol.array.flags.c_contiguous
    np.testing.assert_array_equal(front_view(vol),
                                  front_view(segcast.Volume(np.ascontiguousarray(data))))


def test_composite_samples_dtype_and_layout():
    tf = segcast.TransferFunction.preset("mri-soft")
    samples = np.random.default_rng(0).uniform(0, 255, (6, 20))
    with pytest.raises(TypeError, match="float64"):
        segcast.composite(samples, tf)
    want, _ = segcast.composite(samples.astype(np.float32), tf)
    got, _ = segcast.composite(samples, tf, copy=True)
    np.testing.assert_array_equal(got, want)
    f32 = samples.astype(np.float32)
    with pytest.raises(ValueError, match="C-contiguous"):
        segcast.composite(f32.T, tf)
    got, _ = segcast.composite(np.asfortranarray(f32), tf, copy=True)
    np.testing.assert_array_equal(got, want)
    with pytest.raises(TypeError, match="int16"):
        segcast.composite(f32.astype(np.int16), tf)


def test_axis_order_zyx_is_x_fastest():
    # numpy (nz, ny, nx) = (6, 10, 20) is C dims (nx, ny, nz) = (20, 10, 6).
    data = np.zeros((6, 10, 20), np.uint8)
    vol = segcast.Volume(data, spacing=(1.0, 2.0, 3.0))
    assert vol.dims == (20, 10, 6) and vol.shape == (6, 10, 20)
    assert vol.spacing == (1.0, 2.0, 3.0)
    assert vol.center == (9.5, 9.0, 7.5)
    # Seen along -z with up +y, pixel (col, row) of 40 x 40 over a view
    # height of 40 looks at world x = col - 10, y = 28.5 - row (row 0 at the
    # top); the box spans x in [0, 19], y in [0, 18].
    cam = segcast.Camera.orthographic(eye=(9.5, 9.0, 50.0), center=(9.5, 9.0, 7.5),
                                      up=(0, 1, 0), height=40.0)
    # Bright where i < 10, array[..., :10]: x <= 9 lights up, x >= 10 not.
    data[:, :, :10] = 100
    image, _ = segcast.render(vol, ramp_tf(), cam, 40, 40, method="trc", skip=False)
    alpha = image[..., 3]
    assert alpha[11:29, 10:20].min() > 0.5      # x in [0, 9], inside the box
    assert alpha[:, 21:].max() == 0.0           # x >= 11
    assert alpha[:, :10].max() == 0.0           # x < 0: beside the box
    # Bright where j < 5, array[:, :5, :]: y <= 8 (the bottom rows).
    data[...] = 0
    data[:, :5, :] = 100
    image, _ = segcast.render(vol, ramp_tf(), cam, 40, 40, method="trc", skip=False)
    alpha = image[..., 3]
    assert alpha[21:29, 10:30].min() > 0.5      # y in [0.5, 7.5]
    assert alpha[:19].max() == 0.0              # y >= 9.5


def test_image_compare_inputs():
    a = np.zeros((4, 5, 4), np.float32)
    b = a.copy()
    b[1, 2, 0] = 0.5
    r = segcast.image_compare(a, b)
    assert r["max_error"] == pytest.approx(0.5)
    assert r["rmse"] == pytest.approx(np.sqrt(0.25 / 60))
    assert r["psnr"] == pytest.approx(20 * np.log10(1 / r["rmse"]))
    assert segcast.image_compare(a, a)["psnr"] == float("inf")
    with pytest.raises(TypeError, match="float64"):
        segcast.image_compare(a.astype(np.float64), b)
    assert segcast.image_compare(a.astype(np.float64), b, copy=True) == r
    with pytest.raises(ValueError):
        segcast.image_compare(a, b[:, :4])
