"""segcast.to_uint8: the premultiplied RGBA of a render as 8-bit pixels to
show or save, quantised exactly as the CLI's image writers
(tools/segcast/image.c, quantize): its bytes equal those of `segcast
render` for the same float image."""
import importlib.util
import os
import subprocess

import numpy as np
import pytest

import segcast

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
CLI = os.path.join(ROOT, "build", "segcast")


def cli_png_reader():
    """tests/cli/conftest.py's PNG reader (every filter type), loaded under
    another name so that pytest's own conftest handling is not disturbed."""
    spec = importlib.util.spec_from_file_location(
        "segcast_cli_png", os.path.join(ROOT, "tests", "cli", "conftest.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.read_png


def c_quantize(v):
    """image.c's quantize, one float32 at a time with numpy float32 scalars:
    (unsigned)(v * 255.0f + 0.5f), 0 for NaN and v <= 0, 255 for v >= 1."""
    v = np.float32(v)
    if not v > 0:
        return 0
    if v >= 1:
        return 255
    return int(v * np.float32(255) + np.float32(0.5))


def test_quantize_edges():
    values = [float("nan"), -1.0, 0.0, 1e-30, 0.5 / 255, np.nextafter(np.float32(0.5 / 255), 0),
              1.5 / 255, 0.25, 0.5, 254.5 / 255, 0.999, np.nextafter(np.float32(1), 0), 1.0,
              2.0, float("inf"), -float("inf")]
    values += list(np.random.default_rng(3).random(2000, dtype=np.float32))
    rgb = np.array(values, np.float32)
    image = np.zeros((len(values), 4), np.float32)
    image[:, 0] = rgb
    image[:, 3] = 1.0
    got = segcast.to_uint8(image)
    assert got.dtype == np.uint8 and got.shape == (len(values), 3)
    assert [int(x) for x in got[:, 0]] == [c_quantize(v) for v in rgb]


def test_composite_over_a_background():
    rng = np.random.default_rng(5)
    a = rng.random((6, 7, 1), dtype=np.float32)
    colour = rng.random((6, 7, 3), dtype=np.float32)
    image = np.concatenate([colour * a, a], axis=-1)
    bg = (0.2, 0.5, 1.0)
    got = segcast.to_uint8(image, background=bg)
    assert got.shape == (6, 7, 3)
    over = image[..., :3] + (np.float32(1) - a) * np.array(bg, np.float32)
    want = np.vectorize(c_quantize, otypes=[np.uint8])(over)
    np.testing.assert_array_equal(got, want)
    # Over black: the premultiplied colour itself.
    np.testing.assert_array_equal(segcast.to_uint8(image),
                                  np.vectorize(c_quantize, otypes=[np.uint8])(image[..., :3]))
    with pytest.raises(ValueError, match="background"):
        segcast.to_uint8(image, background=(1, 1, 1, 1))
    with pytest.raises(ValueError, match=r"\(\.\.\., 4\)"):
        segcast.to_uint8(image[..., :3])


@pytest.mark.skipif(not os.access(CLI, os.X_OK), reason="build/segcast is not built")
def test_bytes_equal_the_cli_writers(tmp_path):
    read_png = cli_png_reader()
    base = [CLI, "render", "--phantom", "shepp-logan", "--phantom-size", "48", "--size", "40x32",
            "--tf", "shepp-logan", "--method", "src", "-o"]
    outputs = {"nrrd": tmp_path / "a.nrrd", "png": tmp_path / "a.png", "rgb": tmp_path / "b.png"}
    for fmt, path in outputs.items():
        p = subprocess.run(base + [str(path), "--format", fmt], capture_output=True, text=True,
                           timeout=120)
        assert p.returncode == 0, p.stderr
    header, _, body = outputs["nrrd"].read_bytes().partition(b"\n\n")
    assert b"sizes: 4 40 32" in header and b"endian: little" in header
    image = np.frombuffer(body, "<f4").reshape(32, 40, 4)
    alpha = image[..., 3]
    assert ((alpha > 0) & (alpha < 1)).sum() > 100  # un-premultiplying is exercised
    w, h, depth, channels, rows = read_png(outputs["png"].read_bytes())
    assert (w, h, depth, channels) == (40, 32, 8, 4)
    np.testing.assert_array_equal(segcast.to_uint8(image, background=None),
                                  np.array(rows, np.uint8).reshape(32, 40, 4))
    w, h, depth, channels, rows = read_png(outputs["rgb"].read_bytes())
    assert (w, h, depth, channels) == (40, 32, 8, 3)
    np.testing.assert_array_equal(segcast.to_uint8(image),
                                  np.array(rows, np.uint8).reshape(32, 40, 3))
