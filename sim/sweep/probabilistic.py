"""The probabilistic bound: H_max when friction (and other design values) are uncertain.

Given distributions for design fields (``{"mu": Uniform(0.45, 0.55), "legs.length":
Normal(0.08, 0.001)}``, :mod:`sim.distributions`), :func:`bound_distribution` draws
``samples`` designs and runs each through :func:`climbcap.bounds.analyze`, giving the
distribution of H_max; the chance the robot can climb a step of height h is then

    P(climb h) = P(H_max >= h),

the survival function of that distribution, non-increasing in h and in [0, 1]. A point
mass (constants, or ``normal(m, 0)``) gives the step function 1[h <= H_max] of the
deterministic bound. The report draws it next to the simulated success rate.

Friction changes only H' (the Pinocchio model does not depend on mu), so a draw that
changes mu alone reuses the nominal design's model through ``analyze(..., mu=...)``.
A draw that makes the design invalid (a negative length, say) is left out and counted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["BoundDistribution", "bound_distribution", "p_climb", "predicted_bound"]


def p_climb(h_max_samples, h):
    """P(H_max >= h) over the samples (an array of H_max draws), at each ``h``."""
    s = np.sort(np.asarray(h_max_samples, dtype=float).ravel())
    if s.size == 0:
        raise ValueError("p_climb needs at least one H_max sample")
    h = np.asarray(h, dtype=float)
    below = np.searchsorted(s, h, side="left")      # samples < h
    return (s.size - below) / s.size


@dataclass(frozen=True)
class BoundDistribution:
    """H_max draws (m) of a design whose fields follow ``distributions``."""

    samples: np.ndarray
    nominal: float
    """H_max of the nominal design (every field at its given value), m."""
    distributions: dict
    """Design path -> distribution spec text (constants as numbers)."""
    rng: int | None = None
    invalid: int = 0
    """Draws left out because they made the design invalid."""
    invalid_example: str = ""
    binding: dict = field(default_factory=dict)
    """How often each bound ("b1", "b2") binds over the draws."""

    def p_climb(self, h):
        return p_climb(self.samples, h)

    def quantile(self, q):
        return np.quantile(self.samples, q)

    def describe(self) -> str:
        dists = ", ".join(f"{k} ~ {v}" for k, v in self.distributions.items())
        q5, q50, q95 = (100 * float(v) for v in self.quantile([0.05, 0.5, 0.95]))
        text = (f"{dists} ({self.samples.size} draws): H_max median {q50:.1f} cm, 90 % within "
                f"{q5:.1f} to {q95:.1f} cm")
        if self.invalid:
            text += f"; {self.invalid} draw{'s' if self.invalid != 1 else ''} left out as invalid " \
                    f"({self.invalid_example})"
        return text

    def as_dict(self) -> dict:
        q = self.quantile([0.05, 0.25, 0.5, 0.75, 0.95]) if self.samples.size else [None] * 5
        return {"distributions": dict(self.distributions), "draws": int(self.samples.size), "rng": self.rng,
                "nominal_H_max": self.nominal, "mean": float(self.samples.mean()),
                "quantiles": {k: float(v) for k, v in zip(("q05", "q25", "q50", "q75", "q95"), q)},
                "invalid": self.invalid, "binding": dict(self.binding)}


def _format(v) -> str:
    from sim.distributions import format_value
    return format_value(v)


def predicted_bound(design, gait):
    """``climbcap.bounds.analyze(design, gait)``, with designs that differ only in mu
    sharing one Pinocchio model (friction enters only H')."""
    import dataclasses

    from climbcap.bounds import analyze
    base = dataclasses.replace(design, mu=1.0)
    return analyze(base, gait, mu=design.mu)


def bound_distribution(design, gait=None, distributions: dict | None = None, *, samples: int = 200,
                       rng=0) -> BoundDistribution:
    """Monte Carlo of H_max (see module docs). ``distributions``: design path (``"mu"``,
    ``"legs.length"``) -> a :mod:`sim.distributions` value or its text; ``rng``: an int
    seed or a numpy Generator."""
    from climbcap.errors import DesignError
    from climbcap.gait import PAPER_GAIT
    from sim.distributions import Distribution, as_generator, parse_value
    gait = PAPER_GAIT if gait is None else gait
    if not isinstance(samples, int) or isinstance(samples, bool) or samples < 1:
        raise ValueError(f"samples must be an integer >= 1, got {samples!r}")
    dists = {}
    for path, value in (distributions or {}).items():
        dists[path] = parse_value(value) if isinstance(value, str) else value
    g = as_generator(rng)
    seed = rng if isinstance(rng, int) else None
    nominal_changes = {p: v for p, v in dists.items() if not isinstance(v, Distribution)}
    nominal = design.replace(**{p.replace(".", "__"): float(v) for p, v in nominal_changes.items()}) \
        if nominal_changes else design
    nominal_h = predicted_bound(nominal, gait).bounds.H_max
    out, invalid, example, binding = [], 0, "", {}
    names = sorted(dists)
    for _ in range(samples):
        changes = {p: float(dists[p].sample(g)) if isinstance(dists[p], Distribution) else float(dists[p])
                   for p in names}
        try:
            drawn = design.replace(**{p.replace(".", "__"): v for p, v in changes.items()})
        except DesignError as exc:
            invalid += 1
            example = example or str(exc)
            continue
        b = predicted_bound(drawn, gait).bounds
        out.append(b.H_max)
        binding[b.binding] = binding.get(b.binding, 0) + 1
    if not out:
        raise ValueError(f"every one of the {samples} draws made the design invalid ({example})")
    return BoundDistribution(np.array(out), float(nominal_h), {p: _format(dists[p]) for p in names},
                             seed, invalid, example, binding)


def step(h_max: float, h):
    """The deterministic P(climb h): 1 where h <= H_max, else 0."""
    h = np.asarray(h, dtype=float)
    if not math.isfinite(h_max):
        raise ValueError(f"H_max must be finite, got {h_max}")
    return (h <= h_max).astype(float)
