"""Statistics of success rates: Wilson intervals, the simulated limit, a logistic fit.

* :func:`wilson_interval`: the Wilson score interval of a binomial proportion (95 % by
  default), good at small counts and at 0 or n successes, where the normal interval fails.
* :func:`simulated_limit`: the highest height whose success rate is at least 50 %.
* :func:`fit_logistic`: maximum-likelihood fit of P(success | h) = 1 / (1 + exp((h - H50) / s))
  to per-trial outcomes. The maximum-likelihood estimate exists only when successes and
  failures overlap in height; otherwise the fit is *degenerate* and says why (every trial
  succeeded, every trial failed, the two separate without overlap, success rises with
  height, a single height) instead of returning a number.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Z95", "wilson_interval", "simulated_limit", "LogisticFit", "fit_logistic"]

Z95 = 1.959963984540054
"""The two-sided 95 % quantile of the standard normal."""


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval ``(low, high)`` of ``successes`` out of ``n``; ``(0, 1)``
    when ``n == 0``."""
    if n < 0 or successes < 0 or successes > n:
        raise ValueError(f"need 0 <= successes <= n, got {successes} of {n}")
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / denom
    low, high = max(0.0, centre - half), min(1.0, centre + half)
    if successes == 0:
        low = 0.0
    if successes == n:
        high = 1.0
    return (low, high)


def simulated_limit(heights, rates, threshold: float = 0.5) -> float | None:
    """Highest height whose success rate is >= ``threshold``; None if none is."""
    best = None
    for h, r in zip(heights, rates):
        if r is not None and r >= threshold and (best is None or h > best):
            best = float(h)
    return best


@dataclass(frozen=True)
class LogisticFit:
    """P(success | h) = 1 / (1 + exp((h - h50) / scale)).

    ``status``: ``"ok"``; or, degenerate (``h50`` None): ``"no-data"``, ``"one-height"``,
    ``"all-success"``, ``"all-failure"``, ``"separated"`` (every success below every
    failure: H50 lies in ``bracket``, the slope is unbounded), ``"increasing"`` (success
    rises with height), ``"outside"`` (the fitted H50 lies outside the tested heights, in
    ``bracket``: the curve never crosses 50 % where it was measured). ``message`` says it
    in words. ``h50_se``: the standard error of H50 (delta method on the observed
    information), m.
    """

    status: str
    message: str
    h50: float | None = None
    scale: float | None = None
    h50_se: float | None = None
    bracket: tuple | None = None
    n: int = 0

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def probability(self, h):
        """The fitted success probability at ``h`` (NaN when degenerate)."""
        h = np.asarray(h, dtype=float)
        if not self.ok:
            return np.full(h.shape, np.nan)
        return 1.0 / (1.0 + np.exp((h - self.h50) / self.scale))

    def as_dict(self) -> dict:
        return {"status": self.status, "message": self.message, "h50": self.h50, "scale": self.scale,
                "h50_se": self.h50_se, "bracket": None if self.bracket is None else list(self.bracket),
                "n": self.n}


def _cm(x: float) -> str:
    return f"{100 * x:.1f} cm"


def fit_logistic(heights, successes) -> LogisticFit:
    """Fit per-trial outcomes (``successes``: booleans) against ``heights`` (m)."""
    from scipy.optimize import minimize
    from scipy.special import expit, log_expit

    h = np.asarray(heights, dtype=float).ravel()
    y = np.asarray(successes, dtype=bool).ravel()
    if h.shape != y.shape:
        raise ValueError(f"heights and successes differ in length: {h.size} vs {y.size}")
    n = int(h.size)
    if n == 0:
        return LogisticFit("no-data", "logistic fit: no trials", n=0)
    lo, hi = float(h.min()), float(h.max())
    if y.all():
        return LogisticFit("all-success", f"degenerate logistic fit: all {n} trials succeeded "
                           f"({_cm(lo)} to {_cm(hi)}): H50 is above {_cm(hi)}, no finite estimate",
                           bracket=(hi, math.inf), n=n)
    if not y.any():
        return LogisticFit("all-failure", f"degenerate logistic fit: all {n} trials failed "
                           f"({_cm(lo)} to {_cm(hi)}): H50 is below {_cm(lo)}, no finite estimate",
                           bracket=(-math.inf, lo), n=n)
    if lo == hi:
        return LogisticFit("one-height", f"degenerate logistic fit: every trial at one height "
                           f"({_cm(lo)}); a fit needs several", n=n)
    max_s, min_f = float(h[y].max()), float(h[~y].min())
    min_s, max_f = float(h[y].min()), float(h[~y].max())
    if max_s <= min_f:
        return LogisticFit("separated", f"degenerate logistic fit: every success ({_cm(max_s)} and "
                           f"below) is at or below every failure ({_cm(min_f)} and above): H50 lies "
                           f"between {_cm(max_s)} and {_cm(min_f)}, the slope is unbounded",
                           bracket=(max_s, min_f), n=n)
    if max_f <= min_s:
        return LogisticFit("increasing", f"degenerate logistic fit: every failure ({_cm(max_f)} and "
                           f"below) is at or below every success: success rises with height", n=n)
    mean, std = float(h.mean()), float(h.std())
    x = (h - mean) / std
    t = y.astype(float)

    def nll(theta):
        a, b = theta
        z = a + b * x
        return -(t * log_expit(z) + (1 - t) * log_expit(-z)).sum()

    def grad(theta):
        a, b = theta
        r = expit(a + b * x) - t
        return np.array([r.sum(), (r * x).sum()])

    res = minimize(nll, np.zeros(2), jac=grad, method="BFGS", options={"gtol": 1e-10, "maxiter": 500})
    a, b = (float(v) for v in res.x)
    if not b < 0:
        return LogisticFit("increasing", "degenerate logistic fit: the fitted success probability "
                           "does not fall with height", n=n)
    h50 = mean - a / b * std
    scale = -std / b
    if not lo <= h50 <= hi:                 # a fit that never crosses 50 % where it was tested
        below = h50 < lo
        edge = lo if below else hi
        guess = (f" (the fit extrapolates to {_cm(h50)})" if abs(h50 - edge) <= hi - lo
                 else " (the fitted curve is nearly flat)")
        return LogisticFit("outside", f"degenerate logistic fit: the fitted success probability is "
                           f"{'below' if below else 'above'} 50 % at every tested height ({_cm(lo)} to "
                           f"{_cm(hi)}): H50 is {'below' if below else 'above'} {_cm(edge)}{guess}",
                           bracket=(-math.inf, lo) if below else (hi, math.inf), n=n)
    p = expit(a + b * x)
    w = p * (1 - p)
    info = np.array([[w.sum(), (w * x).sum()], [(w * x).sum(), (w * x * x).sum()]])
    se = None
    try:
        cov = np.linalg.inv(info)
        g = np.array([-1.0 / b, a / (b * b)]) * std     # d h50 / d (a, b)
        var = float(g @ cov @ g)
        se = math.sqrt(var) if var >= 0 and math.isfinite(var) else None
    except np.linalg.LinAlgError:  # pragma: no cover - info is positive definite when overlapping
        pass
    se_text = f" +- {_cm(se)} (s.e.)" if se is not None else ""
    return LogisticFit("ok", f"logistic fit: H50 = {_cm(h50)}{se_text}, scale {_cm(scale)} "
                       f"({n} trials)", h50=float(h50), scale=float(scale), h50_se=se, n=n)
