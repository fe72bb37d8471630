"""The examples of bindings/python/README.md run as written."""
import os
import re
import struct
import zlib

import numpy as np
import pytest

README = os.path.join(os.path.dirname(__file__), "..", "..", "bindings", "python", "README.md")


def examples():
    with open(README) as f:
        return re.findall(r"```python\n(.*?)```", f.read(), re.S)


def read_png_rgb(path):
    with open(path, "rb") as f:
        data = f.read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, chunks = 8, {}
    while pos < len(data):
        (length,), kind = struct.unpack(">I", data[pos:pos + 4]), data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + length]
        assert struct.unpack(">I", data[pos + 8 + length:pos + 12 + length])[0] == \
            zlib.crc32(kind + body)
        chunks[kind] = chunks.get(kind, b"") + body
        pos += 12 + length
    w, h, depth, color = struct.unpack(">IIBB", chunks[b"IHDR"][:10])
    assert (depth, color) == (8, 2)
    raw = np.frombuffer(zlib.decompress(chunks[b"IDAT"]), np.uint8).reshape(h, 1 + 3 * w)
    assert (raw[:, 0] == 0).all()
    return raw[:, 1:].reshape(h, w, 3)


def test_phantom_example(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    scope = {"__name__": "__readme__"}
    exec(compile(examples()[0], README, "exec"), scope)
    rgb = read_png_rgb(tmp_path / "shepp-logan.png")
    assert rgb.shape == (256, 256, 3) and rgb.max() > 100
    image = scope["image"]
    want = (np.clip(image[..., :3], 0, 1) * 255 + 0.5).astype(np.uint8)
    np.testing.assert_array_equal(rgb, want)
    assert "psnr" in capsys.readouterr().out


def test_ch2_example():
    pytest.importorskip("nibabel", reason="nibabel is not installed (optional)")
    if not os.path.exists("/usr/share/mricron/templates/ch2.nii.gz"):
        pytest.skip("ch2.nii.gz (Debian mricron-data) is not installed")
    scope = {"__name__": "__readme__"}
    exec(compile(examples()[1], README, "exec"), scope)
    assert scope["volume"].borrowed and scope["volume"].dims == (181, 217, 181)
    assert scope["volume"].origin == (-90.0, -125.0, -71.0)  # ch2's sform
    assert scope["image"].shape == (512, 512, 4) and scope["image"][..., 3].max() > 0.5


def test_display_example(tmp_path, monkeypatch):
    # The display block runs on the image of the first example; pyplot is
    # a stand-in that keeps what imshow is given (matplotlib is optional).
    import sys
    import types
    shown = []
    pyplot = types.ModuleType("matplotlib.pyplot")
    pyplot.imshow = shown.append
    package = types.ModuleType("matplotlib")
    package.pyplot = pyplot
    monkeypatch.setitem(sys.modules, "matplotlib", package)
    monkeypatch.setitem(sys.modules, "matplotlib.pyplot", pyplot)
    monkeypatch.chdir(tmp_path)
    scope = {"__name__": "__readme__"}
    exec(compile(examples()[0], README, "exec"), scope)
    block = [e for e in examples() if "to_uint8(image, background=None)" in e]
    assert len(block) == 1
    exec(compile(block[0], README, "exec"), scope)
    assert scope["rgba"].shape == (256, 256, 4) and scope["rgba"].dtype == np.uint8
    assert [a.shape for a in shown] == [(256, 256, 3)] * 2
    assert all(a.dtype == np.uint8 for a in shown)
    assert (shown[1] >= shown[0]).all() and (shown[1] > shown[0]).any()  # white vs black
