"""The tolerance mode from Python (segcast.h, "Tolerance mode"):
render(tolerance=...) against the fine-step TRC reference, tolerance 0
against TRC, "8bit", the stats it reports, and bad values."""
import numpy as np
import pytest

import segcast


def scene(name="marschner-lobb", size=32):
    vol = segcast.Volume(segcast.phantom(name, size))
    c = (size - 1) / 2
    cam = segcast.Camera.orthographic((c + 9, c - 2 * size, c + 12), (c, c, c), (0, 0, 1),
                                      1.1 * size)
    return vol, segcast.TransferFunction.preset(name), cam


def test_tolerance_zero_is_trc_bit_for_bit():
    vol, tf, cam = scene()
    trc, _ = segcast.render(vol, tf, cam, 40, 40, method="trc", step=0.7, early_stop=1.0)
    zero, st = segcast.render(vol, tf, cam, 40, 40, method="src", step=0.7, early_stop=0.5,
                              tolerance=0)
    assert np.array_equal(trc, zero)
    assert st["tolerance"] == 0.0 and st["step"] == 0.7 and st["brick_segments"] == 0


def test_8bit_tolerance_near_the_reference_and_stats():
    vol, tf, cam = scene()
    want, _ = segcast.render(vol, tf, cam, 40, 40, method="trc", step=1 / 16, early_stop=1.0,
                             isa="scalar")
    img, st = segcast.render(vol, tf, cam, 40, 40, tolerance="8bit")
    assert st["tolerance"] == pytest.approx(1 / 510)
    # The mode runs on the SIMD lanes where the CPU has them (stats say which).
    assert st["isa"] == segcast.isa_best()
    assert 0 < st["termination"] <= 1 / 510
    assert st["coarse_segments"] > 0 and st["estimated_error"] > 0
    # An estimate (segcast.h): held to twice the tolerance on this scene.
    assert np.abs(img[..., :3] - want[..., :3]).max() <= 2 / 510


def test_bad_tolerances_are_refused():
    vol, tf, cam = scene(size=16)
    with pytest.raises(segcast.InvalidArgumentError, match="tolerance"):
        segcast.render(vol, tf, cam, 8, 8, tolerance=-0.5)
    with pytest.raises(TypeError, match="tolerance"):
        segcast.render(vol, tf, cam, 8, 8, tolerance="7bit")
    with pytest.raises(segcast.InvalidArgumentError, match="tolerance"):
        segcast.render(vol, tf, cam, 8, 8, tolerance=0.01, shade=True)
