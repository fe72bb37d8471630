"""Smoke test of the report's numerics part (tools/report/ulp.py) on a tiny
grid: the exact reference, the ulp measure and the naive formula behave as
the report says, and the library's stable W(A, n) is within an ulp or two.
The report's rendering parts are exercised by `make report` itself."""
import math
import os
import sys

import numpy as np
import pytest

import segcast

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tools", "report"))
import ulp  # noqa: E402


def test_exact_weight_matches_closed_forms():
    # Integer n: the geometric sum itself, in exact rationals.
    for a, n in ((0.5, 3), (0.25, 5), (0.125, 1), (1.0, 4)):
        exact = sum((1 - a) ** k for k in range(n))  # exact in binary for these a
        assert float(ulp.exact_weight(a, n)) == exact
    assert float(ulp.exact_weight(0.0, 7)) == 7.0
    # Tiny A: W = n - n(n-1)/2 A + O(A^2).
    w = ulp.exact_weight(1e-30, 3)
    assert abs(float(w) - 3.0) < 1e-15
    assert abs(float(w - 3) / 1e-30 + 3.0) < 1e-9  # beyond float64: W - 3 itself


def test_decimal_reference_agrees_with_mpmath(monkeypatch):
    if ulp.mpmath is None:
        pytest.skip("mpmath is not installed here: the decimal reference is the only one")
    values = [(a, n) for a in (5e-324, 1e-300, 1e-12, 0.0099, 0.01, 0.3, 0.999) for n in (1, 3, 1e6)]
    with_mpmath = [ulp.exact_weight(a, n) for a, n in values]
    monkeypatch.setattr(ulp, "mpmath", None)
    with_decimal = [ulp.exact_weight(a, n) for a, n in values]
    for m, d in zip(with_mpmath, with_decimal):
        assert abs(float(d) - float(m)) <= 1e-30 * abs(float(m))


def test_ulp_error_counts_units_in_the_last_place():
    exact = ulp.exact_weight(0.5, 3)  # 1.75
    assert ulp.ulp_error(1.75, exact, np.float32) == 0.0
    step = float(np.spacing(np.float32(1.75)))
    assert ulp.ulp_error(1.75 + step, exact, np.float32) == pytest.approx(1.0)
    assert ulp.ulp_error(float("nan"), exact, np.float64) == math.inf


def test_naive_fails_and_stable_holds_on_a_tiny_grid():
    for dtype, stable_limit in ((np.float32, 1.0), (np.float64, 4.0)):
        alpha, n = ulp.default_grid(dtype, 9, 5)
        exact = ulp.exact_grid(alpha, n)
        naive = ulp.summarize(ulp.ulp_errors(ulp.naive_weight, alpha, n, dtype, exact))
        stable = ulp.summarize(ulp.ulp_errors(segcast.segment_weight, alpha, n, dtype, exact))
        # At A = 1e-12 (float32) or 1e-20 (float64) 1 - A rounds to 1: W = 0.
        assert naive["max"] > 2.0 ** (23 if dtype == np.float32 else 52)
        assert stable["max"] <= stable_limit
    assert math.isnan(float(ulp.naive_weight(np.float32(0), np.float32(3))))


def test_ulp_errors_rejects_a_function_of_another_dtype():
    alpha, n = ulp.default_grid(np.float32, 3, 2)
    with pytest.raises(TypeError):
        ulp.ulp_errors(lambda a, m: a.astype(np.float64), alpha, n, np.float32)
