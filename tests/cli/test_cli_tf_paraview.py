"""Transfer function files as ParaView applies them (issue 13, item 4):
normalised presets are rescaled to the data range or --tf-domain, the
ColorSpace is honoured, a UTF-8 byte-order mark is fine, steps are allowed."""
import json

import numpy as np
import pytest

from conftest import one_error_line, run
from test_cli_orient import read_image_nrrd

COOL = [0.230, 0.299, 0.754]
WARM = [0.706, 0.016, 0.150]


def volume(tmp_path, values, name="v.nrrd"):
    """A float32 NRRD of the given 8 x 8 x 8 values."""
    a = np.broadcast_to(np.asarray(values, np.float32), (8, 8, 8))
    p = tmp_path / name
    p.write_bytes(b"NRRD0004\ntype: float\ndimension: 3\nsizes: 8 8 8\nendian: little\n"
                  b"encoding: raw\n\n" + np.ascontiguousarray(a, "<f4").tobytes())
    return p


def ramp_volume(tmp_path, lo=0.0, hi=200.0):
    v = np.linspace(lo, hi, 8, dtype=np.float32)
    return volume(tmp_path, np.broadcast_to(v[None, None, :], (8, 8, 8)), "ramp.nrrd")


def render(tmp_path, vol, tf, *args):
    out = tmp_path / "out.nrrd"
    p = run(["render", vol, "-o", out, "--size", "24x24", "--tf", tf] + list(args))
    assert p.returncode == 0, p.stderr
    return read_image_nrrd(out)


def preset(tmp_path, rgb, points, name="p.json", space=None, bom=False):
    d = {"Name": "test", "RGBPoints": rgb, "Points": points}
    if space:
        d["ColorSpace"] = space
    text = json.dumps([d]).encode()
    p = tmp_path / name
    p.write_bytes((b"\xef\xbb\xbf" if bom else b"") + text)
    return p


def scaled(values, stride, lo, hi):
    out = list(values)
    for i in range(0, len(out), stride):
        out[i] = lo + out[i] * (hi - lo)
    return out


RGB = [0, 1, 0, 0, 0.5, 0, 1, 0, 1, 0, 0, 1]
OPACITY = [0, 0, 0.5, 0, 0.4, 0.05, 0.5, 0, 1, 0.3, 0.5, 0]


def test_normalised_preset_goes_onto_the_data_range(segcast, tmp_path):
    """Points in [0, 1] from a ParaView preset cover the data range, as the
    same points in data units do; the old reader drew an opaque red block."""
    vol = ramp_volume(tmp_path)
    norm = render(tmp_path, vol, preset(tmp_path, RGB, OPACITY))
    absolute = preset(tmp_path, scaled(RGB, 4, 0, 200), scaled(OPACITY, 4, 0, 200), "a.json")
    want = render(tmp_path, vol, absolute)
    assert norm[..., 3].max() > 0.2
    assert np.abs(norm - want).max() < 1e-4


def test_normalised_preset_goes_onto_tf_domain(segcast, tmp_path):
    vol = ramp_volume(tmp_path)
    norm = render(tmp_path, vol, preset(tmp_path, RGB, OPACITY), "--tf-domain", "50,150")
    absolute = preset(tmp_path, scaled(RGB, 4, 50, 150), scaled(OPACITY, 4, 50, 150), "a.json")
    want = render(tmp_path, vol, absolute, "--tf-domain", "50,150")
    assert np.abs(norm - want).max() < 1e-4
    assert np.abs(norm - render(tmp_path, vol, preset(tmp_path, RGB, OPACITY))).max() > 0.01


def test_text_file_says_normalized(segcast, tmp_path):
    vol = ramp_volume(tmp_path)
    t = tmp_path / "n.tf"
    t.write_text("normalized\n0 0\n0.4 0.05\n1 0.3\n0 1 0 0\n0.5 0 1 0\n1 0 0 1\n")
    a = tmp_path / "a.tf"
    a.write_text("0 0\n80 0.05\n200 0.3\n0 1 0 0\n100 0 1 0\n200 0 0 1\n")
    assert np.abs(render(tmp_path, vol, t) - render(tmp_path, vol, a)).max() < 1e-4
    t.write_text("normalized\n0 0\n2 0.3\n")
    p = run(["render", vol, "-o", tmp_path / "x.png", "--tf", t])
    one_error_line(p, 1)


def test_data_units_unchanged(segcast, tmp_path):
    """A file in data units is not rescaled (it renders as before)."""
    vol = ramp_volume(tmp_path)
    a = preset(tmp_path, scaled(RGB, 4, 0, 200), scaled(OPACITY, 4, 0, 200), "a.json")
    b = render(tmp_path, vol, a)
    c = render(tmp_path, vol, a, "--tf-domain", "0,200")
    assert np.abs(b - c).max() < 1e-4


def colour_at(tmp_path, space, a, b, t=0.5):
    """The colour of a constant volume of value t under a 2-point colour map
    from a to b in space, with opacity 1: the pixel's colour."""
    vol = volume(tmp_path, t, "c%g.nrrd" % t)
    tf = preset(tmp_path, [0] + a + [1] + b, [0, 1, 0.5, 0, 1, 1, 0.5, 0],
                "c_%s.json" % space, space=space)
    img = render(tmp_path, vol, tf, "--tf-domain", "0,1")
    px = img[12, 12]
    assert px[3] == pytest.approx(1.0, abs=1e-5)
    return px[:3] / px[3]


def test_diverging_midpoint_is_moreland_white(segcast, tmp_path):
    """Moreland 2009, Table 1: cool to warm passes (221, 221, 221) / 255."""
    c = colour_at(tmp_path, "Diverging", COOL, WARM)
    np.testing.assert_allclose(c, [0.865] * 3, atol=0.01)
    rgb = colour_at(tmp_path, "RGB", COOL, WARM)
    np.testing.assert_allclose(rgb, (np.array(COOL) + WARM) / 2, atol=1e-3)


def test_hsv_goes_round_the_short_way(segcast, tmp_path):
    """Red to blue in HSV wraps through magenta (VTK's HSVWrap)."""
    np.testing.assert_allclose(colour_at(tmp_path, "HSV", [1, 0, 0], [0, 0, 1]),
                               [1, 0, 1], atol=2e-3)
    np.testing.assert_allclose(colour_at(tmp_path, "HSV", [1, 0, 0], [0, 1, 0]),
                               [1, 1, 0], atol=2e-3)


def test_lab_midpoint(segcast, tmp_path):
    """Black to white in CIELAB: L* 50 is sRGB 0.466 (linear RGB would
    give 0.5)."""
    np.testing.assert_allclose(colour_at(tmp_path, "Lab", [0, 0, 0], [1, 1, 1]),
                               [0.466] * 3, atol=3e-3)


def test_unknown_colour_space_is_refused(segcast, tmp_path):
    vol = volume(tmp_path, 0.5)
    tf = preset(tmp_path, [0, 0, 0, 0, 1, 1, 1, 1], [0, 0, 0.5, 0, 1, 1, 0.5, 0],
                space="Lab/CIEDE2000")
    p = run(["render", vol, "-o", tmp_path / "x.png", "--tf", tf])
    one_error_line(p, 1)
    assert b"ColorSpace" in p.stderr and b"Lab/CIEDE2000" in p.stderr


def test_byte_order_mark(segcast, tmp_path):
    vol = ramp_volume(tmp_path)
    a = render(tmp_path, vol, preset(tmp_path, RGB, OPACITY))
    b = render(tmp_path, vol, preset(tmp_path, RGB, OPACITY, "bom.json", bom=True))
    assert np.array_equal(a, b)
    t = tmp_path / "bom.tf"
    t.write_bytes(b"\xef\xbb\xbf0 0\n200 0.5\n")
    assert render(tmp_path, vol, t)[..., 3].max() > 0.1


def test_step(segcast, tmp_path):
    """Two points at one value: below it the first, from it on the second."""
    t = tmp_path / "step.tf"
    t.write_text("0 0\n100 0\n100 1\n200 1\n0 1 0 0\n100 1 0 0\n100 0 0 1\n200 0 0 1\n")
    low = render(tmp_path, volume(tmp_path, 99.0, "a.nrrd"), t, "--tf-domain", "0,200")
    high = render(tmp_path, volume(tmp_path, 101.0, "b.nrrd"), t, "--tf-domain", "0,200")
    assert low[..., 3].max() < 0.05
    np.testing.assert_allclose(high[12, 12], [0, 0, 1, 1], atol=1e-4)
    t.write_text("0 0\n100 0\n100 1\n100 0.5\n")
    p = run(["render", volume(tmp_path, 1.0), "-o", tmp_path / "x.png", "--tf", t])
    one_error_line(p, 1)
    assert b"step" in p.stderr
