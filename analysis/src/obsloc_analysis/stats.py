"""Chi-square quantiles without SciPy (for the NEES consistency band).

The regularized lower incomplete gamma function P(a, x) by its power series for
x < a + 1 and by the continued fraction of Q = 1 - P otherwise (modified Lentz), and the
quantile by bisection on the monotone CDF.
"""

from __future__ import annotations

import math


def gammainc_lower(a: float, x: float) -> float:
    """Regularized lower incomplete gamma P(a, x), a > 0, x >= 0."""
    if x <= 0.0:
        return 0.0
    log_front = -x + a * math.log(x) - math.lgamma(a)
    if x < a + 1.0:
        term = 1.0 / a
        total = term
        n = 0
        while abs(term) > abs(total) * 1e-16 and n < 100000:
            n += 1
            term *= x / (a + n)
            total += term
        return min(1.0, math.exp(log_front) * total)
    tiny = 1e-300
    b = x + 1.0 - a
    c = 1.0 / tiny
    d = 1.0 / b
    h = d
    for i in range(1, 100000):
        an = -i * (i - a)
        b += 2.0
        d = an * d + b
        d = tiny if abs(d) < tiny else d
        c = b + an / c
        c = tiny if abs(c) < tiny else c
        d = 1.0 / d
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < 1e-16:
            break
    return max(0.0, 1.0 - math.exp(log_front) * h)


def chi2_cdf(x: float, dof: float) -> float:
    return gammainc_lower(dof / 2.0, x / 2.0)


def chi2_ppf(q: float, dof: float) -> float:
    """x with chi2_cdf(x, dof) = q, 0 < q < 1."""
    if not 0.0 < q < 1.0:
        raise ValueError("q must be in (0, 1)")
    lo, hi = 0.0, max(1.0, dof)
    while chi2_cdf(hi, dof) < q:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if chi2_cdf(mid, dof) < q:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-12 * max(1.0, hi):
            break
    return 0.5 * (lo + hi)


def nees_band(n_trials: int, dof: int = 3, level: float = 0.95):
    """Two-sided `level` band of the mean NEES over n_trials independent trials:
    n * mean ~ chi2(n * dof)."""
    n = max(1, int(n_trials))
    tail = (1.0 - level) / 2.0
    return chi2_ppf(tail, n * dof) / n, chi2_ppf(1.0 - tail, n * dof) / n
