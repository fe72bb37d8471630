"""segcast.composite against the NumPy reference of eq. 2 and 7-9
(segcast_reference.py): random and hard inputs, every method and
representative."""
import numpy as np
import pytest

import segcast
import segcast_reference as ref

METHODS = ["trc", "src", "src-fixed"]
REPRESENTATIVES = ["last", "first", "mean"]


def random_tf(rng, entries=None, lo=None, hi=None):
    k = entries or int(rng.integers(2, 80))
    table = rng.random((k, 4)).astype(np.float32)
    # Some fully transparent and some opaque entries.
    table[rng.random(k) < 0.15, 3] = 0.0
    table[rng.random(k) < 0.05, 3] = 1.0
    lo = float(rng.uniform(-50, 50)) if lo is None else lo
    hi = lo + float(rng.uniform(1, 300)) if hi is None else hi
    return segcast.TransferFunction(table, (lo, hi), unit=float(rng.choice([0.5, 1.0, 2.0])))


def check_against_reference(samples, tf, gradients=None, **kw):
    if kw.get("method") == "src-fixed" and kw.get("representative") != "first":
        # Fixed SRC takes the first sample and refuses other representatives
        # (test_py_arguments.py): the combinations run with its own.
        kw.pop("representative", None)
    rgba, stats = segcast.composite(samples, tf, gradients=gradients, **kw)
    want, want_stats = ref.composite(samples, tf, gradients=gradients, **kw)
    assert rgba.dtype == np.float32
    assert rgba.shape == want.shape
    np.testing.assert_allclose(rgba, want, rtol=2e-6, atol=1e-7)
    for key in ("rays", "composites", "tf_lookups", "terminated_rays"):
        assert stats[key] == want_stats[key], key
    if want_stats["terminated_rays"] == 0 and kw.get("method", "trc") != "src-fixed":
        assert stats["samples"] == np.asarray(samples).size
    return rgba, stats


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("rep", REPRESENTATIVES)
@pytest.mark.parametrize("seed", range(4))
def test_random_inputs(method, rep, seed):
    rng = np.random.default_rng(1000 * seed + 7)
    tf = random_tf(rng)
    lo, hi = tf.domain
    rays, n = int(rng.integers(1, 25)), int(rng.integers(0, 70))
    # Values beyond the domain (clamped), smooth stretches and a few NaNs.
    walk = np.cumsum(rng.normal(0, (hi - lo) / 40, (rays, n)), axis=1)
    samples = (rng.uniform(lo - 10, hi + 10, (rays, 1)) + walk).astype(np.float32)
    samples[rng.random(samples.shape) < 0.03] = np.nan
    bg = rng.random(4).astype(np.float32) * 0.5
    bg[:3] *= bg[3]
    check_against_reference(
        samples, tf, method=method, representative=rep,
        S=float(rng.choice([0.0, 1.5, 3.0, (hi - lo) / 10])), M=int(rng.choice([1, 2, 3, 5, 17])),
        n=int(rng.choice([1, 2, 3, 7])), step=float(rng.choice([0.25, 1.0, 2.5])),
        early_stop=float(rng.choice([1.0, 0.95, 0.5])), background=tuple(bg))


@pytest.mark.parametrize("rep", REPRESENTATIVES)
def test_gradient_criterion(rep):
    rng = np.random.default_rng(5)
    tf = random_tf(rng, lo=0.0, hi=255.0)
    samples = np.repeat(rng.integers(0, 256, (8, 30)), 2, axis=1).astype(np.float32)
    gradients = rng.uniform(0, 6, samples.shape).astype(np.float32)
    check_against_reference(samples, tf, gradients=gradients, method="src", S=3.0, M=4,
                            G=2.0, representative=rep)
    # Without G the gradients are not consulted.
    a, _ = segcast.composite(samples, tf, method="src", gradients=gradients, representative=rep)
    b, _ = segcast.composite(samples, tf, method="src", representative=rep)
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("rep", REPRESENTATIVES)
def test_runs_of_equal_values_and_similarity_edges(method, rep):
    rng = np.random.default_rng(11)
    tf = random_tf(rng, entries=256, lo=0.0, hi=255.0)
    values = rng.integers(0, 256, 60)
    runs = rng.integers(1, 9, 60)
    ray = np.repeat(values, runs).astype(np.float32)
    # Exactly V + S and V - S stay in the segment, V + S + tiny does not.
    edges = np.array([10, 13, 7, 13, 13.0001, 16, 19, 22, 22, 22, 25, 28.5], np.float32)
    samples = np.stack([np.resize(ray, 300), np.resize(edges, 300)])
    for S, M in ((0.0, 3), (3.0, 3), (3.0, 8), (3.0, 1), (50.0, 1000)):
        check_against_reference(samples, tf, method=method, S=S, M=M, n=M,
                                representative=rep)


@pytest.mark.parametrize("method", METHODS)
def test_alpha_near_zero_long_rays(method):
    # Opacity 1e-6 per unit: a faint medium over 1e5 samples keeps its digits.
    table = np.array([[1.0, 0.5, 0.25, 1e-6], [0.2, 0.4, 1.0, 3e-6]], np.float32)
    tf = segcast.TransferFunction(table, (0.0, 100.0))
    rng = np.random.default_rng(3)
    ray = np.repeat(rng.uniform(0, 100, 25000), 4).astype(np.float32)
    rgba, _ = check_against_reference(ray, tf, method=method, S=2.0, M=5, n=4, step=0.5)
    assert 0.05 < rgba[0, 3] < 0.3


def test_alpha_near_zero_a_million_samples():
    table = np.array([[1.0, 0.5, 0.25, 1e-7], [0.2, 0.4, 1.0, 4e-7]], np.float32)
    tf = segcast.TransferFunction(table, (0.0, 1.0))
    ray = np.random.default_rng(9).random(1_000_000).astype(np.float32)
    rgba, stats = segcast.composite(ray, tf, method="trc")
    want = ref.trc_long_ray(ray, tf)
    np.testing.assert_allclose(rgba[0], want, rtol=2e-6)
    assert stats["samples"] == 1_000_000 and stats["composites"] == 1_000_000
    # The same ray as fixed SRC, segments of 1, is the same composition.
    fixed, _ = segcast.composite(ray, tf, method="src-fixed", n=1)
    np.testing.assert_array_equal(fixed, rgba)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("rep", REPRESENTATIVES)
def test_alpha_near_one_and_opaque(method, rep):
    # Entries of opacity 1 - 1e-6 and exactly 1: A reaches 1, rays stop.
    table = np.array([[0.9, 0.1, 0.1, 0.0], [0.1, 0.9, 0.1, 1 - 1e-6], [0.1, 0.1, 0.9, 1.0]],
                     np.float32)
    tf = segcast.TransferFunction(table, (0.0, 2.0))
    rng = np.random.default_rng(4)
    samples = rng.choice(np.array([0.0, 0.5, 1.0, 1.5, 2.0], np.float32), (40, 25))
    for early_stop in (1.0, 0.999, 0.5):
        _, stats = check_against_reference(samples, tf, method=method, representative=rep,
                                           early_stop=early_stop, M=4, n=2)
        if early_stop < 1.0:
            assert stats["terminated_rays"] > 0


def test_fixed_src_is_trc_at_n_times_the_step():
    # segcast.h: fixed SRC of length n at step dt equals TRC at step n dt on
    # the samples t_0, t_n, ... (exact at table entries: integer values).
    tf = segcast.TransferFunction.preset("mri-soft")
    rng = np.random.default_rng(2)
    samples = rng.integers(0, 256, (10, 30)).astype(np.float32)
    fixed, _ = segcast.composite(samples, tf, method="src-fixed", n=3, step=0.5)
    trc, _ = segcast.composite(samples[:, ::3].copy(), tf, method="trc", step=1.5)
    np.testing.assert_allclose(fixed, trc, rtol=1e-5, atol=1e-7)


def test_src_with_M_1_is_trc():
    tf = segcast.TransferFunction.preset("mri-soft")
    samples = np.random.default_rng(8).uniform(0, 255, (16, 40)).astype(np.float32)
    a, sa = segcast.composite(samples, tf, method="src", M=1, representative="mean")
    b, sb = segcast.composite(samples, tf, method="trc")
    np.testing.assert_array_equal(a, b)
    assert sa["composites"] == sb["composites"] == samples.size


def test_one_ray_and_shapes():
    tf = segcast.TransferFunction.preset("mri-soft")
    ray = np.linspace(0, 255, 50, dtype=np.float32)
    rgba, stats = segcast.composite(ray, tf)
    assert rgba.shape == (1, 4) and stats["rays"] == 1
    two, _ = segcast.composite(np.stack([ray, ray]), tf)
    np.testing.assert_array_equal(two[0], rgba[0])
    np.testing.assert_array_equal(two[1], rgba[0])
    # Lists have no buffer to share and are converted.
    listed, _ = segcast.composite(ray.tolist(), tf)
    np.testing.assert_array_equal(listed, rgba)
    empty, stats = segcast.composite(np.zeros((3, 0), np.float32), tf, background=(0, 0, 0.5, 0.5))
    np.testing.assert_array_equal(empty, np.tile([0, 0, 0.5, 0.5], (3, 1)).astype(np.float32))


def test_stats_keys():
    tf = segcast.TransferFunction.preset("mri-soft")
    _, stats = segcast.composite(np.full((2, 9), 150, np.float32), tf, method="src", S=3, M=3)
    assert stats["rays"] == 2 and stats["samples"] == 18
    assert stats["composites"] == 6 and stats["tf_lookups"] == 6
    assert stats["backend"] == "cpu" and stats["device"] == "cpu"
    assert set(stats) >= {"gradient_samples", "skipped_samples", "terminated_rays", "render_ms",
                          "setup_ms", "isa", "threads"}
