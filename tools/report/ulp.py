"""The accuracy of the segment weight W(A, n) of eq. 7, in ulp.

W(A, n) = sum_{k<n} (1 - A)^k = (1 - (1 - A)^n) / A is the factor by which
SRC composites a segment of n samples at once (eq. 7-8).  Written as that
quotient ("naive") it is 0/0 at A = 0 and loses its digits as A -> 0, since
1 - (1 - A)^n cancels; the library evaluates A*W = -expm1(n log1p(-A))
("stable"), whose only roundings are those of log1p, expm1 and a product.

This module measures both against an exact reference, for float32 and
float64, on a grid of (A, n).  It needs numpy only; the reference is mpmath
when it is installed, else Python's decimal module at 100 significant digits
with series for log1p and expm1 near 0 (both far beyond float64's 16
digits, so the reference's own error is nothing next to one ulp).
"""
import decimal
import math

import numpy as np

try:  # the preferred reference; the report's venv installs it
    import mpmath
except ImportError:  # pragma: no cover - depends on the environment
    mpmath = None

#: The digits the reference carries (both back ends).
REFERENCE_DIGITS = 100


def reference_name():
    """What computes the exact values, in words, for the report."""
    if mpmath is not None:
        return "mpmath %s at %d significant digits" % (mpmath.__version__, REFERENCE_DIGITS)
    return ("Python decimal at %d significant digits (mpmath is not installed), "
            "with series for log1p and expm1 near 0" % REFERENCE_DIGITS)


def naive_weight(alpha, n):
    """(1 - (1 - A)^n) / A evaluated as written, in alpha's dtype."""
    alpha = np.asarray(alpha)
    one = alpha.dtype.type(1)
    with np.errstate(all="ignore"):
        return (one - np.power(one - alpha, np.asarray(n, alpha.dtype))) / alpha


# --- The exact reference ---------------------------------------------------------

def _decimal_log1p_neg(a, ctx):
    """ln(1 - a) for a Decimal 0 < a < 1, to ctx's precision."""
    if a < decimal.Decimal("0.01"):
        # -sum a^k / k: converges fast here and never cancels.
        total, power, k = decimal.Decimal(0), a, 1
        limit = decimal.Decimal(10) ** (-(ctx.prec + 5))
        while True:
            term = ctx.divide(power, k)
            total = ctx.subtract(total, term)
            if term < limit * abs(total):
                return total
            power, k = ctx.multiply(power, a), k + 1
    return ctx.ln(ctx.subtract(1, a))


def _decimal_expm1(x, ctx):
    """exp(x) - 1 for a Decimal x <= 0, to ctx's precision."""
    if x > decimal.Decimal("-0.01"):
        total, term, k = decimal.Decimal(0), x, 1
        limit = decimal.Decimal(10) ** (-(ctx.prec + 5))
        while term != 0 and abs(term) >= limit * abs(total):
            total = ctx.add(total, term)
            k += 1
            term = ctx.divide(ctx.multiply(term, x), k)
        return total
    return ctx.subtract(ctx.exp(x), 1)


def exact_weight(alpha, n):
    """W(alpha, n) of two floats, exactly for their binary values (to
    REFERENCE_DIGITS), as an mpmath.mpf or a decimal.Decimal."""
    alpha, n = float(alpha), float(n)
    if not (0.0 <= alpha <= 1.0) or not n >= 0.0:
        raise ValueError("exact_weight: alpha %r and n %r are outside [0, 1] and n >= 0"
                         % (alpha, n))
    if mpmath is not None:
        with mpmath.workdps(REFERENCE_DIGITS):
            if alpha == 0.0:
                return mpmath.mpf(n)
            if alpha == 1.0:
                return mpmath.mpf(1) if n >= 1 else mpmath.mpf(n)  # 1 - 0^n
            a = mpmath.mpf(alpha)
            return -mpmath.expm1(mpmath.mpf(n) * mpmath.log1p(-a)) / a
    ctx = decimal.Context(prec=REFERENCE_DIGITS, Emin=-999999, Emax=999999)
    if alpha == 0.0:
        return decimal.Decimal(n)
    if alpha == 1.0:
        return decimal.Decimal(1) if n >= 1 else decimal.Decimal(n)
    a = decimal.Decimal(alpha)  # exact: every binary float is a finite decimal
    x = ctx.multiply(decimal.Decimal(n), _decimal_log1p_neg(a, ctx))
    return ctx.divide(ctx.minus(_decimal_expm1(x, ctx)), a)


def ulp_error(computed, exact, dtype):
    """|computed - exact| in units of the last place of exact in dtype
    (np.spacing of exact rounded to dtype); inf for a NaN or infinite
    computed value."""
    computed = float(computed)
    if not math.isfinite(computed):
        return math.inf
    ulp = float(np.spacing(np.abs(dtype(float(exact)))))
    if mpmath is not None and isinstance(exact, mpmath.mpf):
        with mpmath.workdps(REFERENCE_DIGITS):
            return float(abs(mpmath.mpf(computed) - exact) / ulp)
    return float(abs(decimal.Decimal(computed) - exact) / decimal.Decimal(ulp))


# --- The grid ----------------------------------------------------------------------

def default_grid(dtype, points_alpha=73, points_n=49):
    """(alpha, n) axes: alpha log-spaced from 1e-12 (float32) or 1e-20
    (float64) to 1, ending on 1 exactly; integer n log-spaced from 1 to 1e6
    (segment lengths are integers).  Values are exact in dtype."""
    lowest = -12 if dtype == np.float32 else -20
    alpha = np.logspace(lowest, 0, points_alpha).astype(dtype)
    alpha[-1] = 1
    n = np.unique(np.round(np.logspace(0, 6, points_n))).astype(dtype)
    return alpha, n


def exact_grid(alpha, n):
    """The exact W at every point of the grid alpha x n: an object array of
    shape (len(n), len(alpha)), to share between the formulas measured."""
    out = np.empty((len(n), len(alpha)), dtype=object)
    for i, m in enumerate(n):
        for j, a in enumerate(alpha):
            out[i, j] = exact_weight(a, m)
    return out


def ulp_errors(weight_fn, alpha, n, dtype, exact=None):
    """The ulp error of weight_fn(alpha, n) (a vectorised function that
    takes and returns arrays of dtype) at every point of the grid
    alpha x n: an array of shape (len(n), len(alpha)).  exact: the
    exact_grid of the same axes, when already computed."""
    a = np.asarray(alpha, dtype)[None, :].repeat(len(n), axis=0)
    m = np.asarray(n, dtype)[:, None].repeat(len(alpha), axis=1)
    computed = np.asarray(weight_fn(a, m))
    if computed.dtype != dtype:
        raise TypeError("ulp_errors: the weight function returned %s for %s input"
                        % (computed.dtype, np.dtype(dtype)))
    if exact is None:
        exact = exact_grid(alpha, n)
    out = np.empty(a.shape)
    for index in np.ndindex(a.shape):
        out[index] = ulp_error(computed[index], exact[index], dtype)
    return out


def summarize(errors):
    """Maximum, 99th percentile and the fractions within 1 and 4 ulp."""
    finite = np.where(np.isfinite(errors), errors, np.inf)
    return {
        "max": float(np.max(finite)),
        "p99": float(np.percentile(finite, 99, method="higher")),
        "within_1": float(np.mean(finite <= 1.0)),
        "within_4": float(np.mean(finite <= 4.0)),
    }
