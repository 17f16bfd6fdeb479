"""Public entry points: :func:`optimize_gait` and :func:`optimize_design`."""

from __future__ import annotations

import math

import numpy as np

from ..design import RobotDesign
from ..gait import PAPER_GAIT, GaitParameters, amplitude_limit
from ..symbolic import DESIGN_PARAMETERS, GAIT_PARAMETERS, parameter_values
from ._result import OptimizeResult
from ._search import OptimizationError, Problem, solve_problem

__all__ = ["optimize_gait", "optimize_design", "gait_bounds", "design_bounds",
           "DEFAULT_GAIT_VARY", "DEFAULT_DESIGN_VARY", "PAPER_VERTICAL_LIMIT", "DEFAULT_MARGIN"]

PAPER_VERTICAL_LIMIT = 2 * math.pi / 9
"""The paper's empirical limit on A_v (section IV-A): larger vertical waves tip the robot."""
DEFAULT_MARGIN = 0.02
"""Default required static stability margin at every sampled phase, m."""
DEFAULT_GAIT_VARY = ("vertical_amplitude", "leg_amplitude")
DEFAULT_DESIGN_VARY = ("body.segment_pitch", "head.length", "legs.setback", "legs.length",
                       "masses.head", "masses.segment")
_GAIT_RANGES = {"wave_number": (0.5, 3.0), "duty_factor": (0.3, 0.8)}
_DESIGN_SCALE = (0.5, 1.5)
"""Default box of a design parameter: from half to one and a half times its value."""


def gait_bounds(design: RobotDesign, name: str, *, paper_limit: bool = True):
    """Default box ``(lower, upper, (lower note, upper note))`` of a gait parameter."""
    if name in _GAIT_RANGES:
        lo, hi = _GAIT_RANGES[name]
        return lo, hi, ("default range", "default range")
    hi = amplitude_limit(design.limits, name)
    note = "joint range"
    if name == "vertical_amplitude" and paper_limit and PAPER_VERTICAL_LIMIT < hi:
        hi, note = PAPER_VERTICAL_LIMIT, "paper's limit A_v <= 2 pi/9"
    return 0.0, hi, ("zero amplitude", note)


def design_bounds(design: RobotDesign, name: str):
    """Default box of a design parameter: 0.5 to 1.5 times its value."""
    value = float(parameter_values(design, PAPER_GAIT, (name,))[0])
    return value * _DESIGN_SCALE[0], value * _DESIGN_SCALE[1], ("0.5 x start", "1.5 x start")


def _box(design, vary, overrides, default):
    lower, upper, notes = [], [], {}
    for name in vary:
        lo, hi, note = default(design, name)
        if name in overrides:
            lo, hi = map(float, overrides[name])
            note = ("requested", "requested")
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
            raise OptimizationError(f"bounds of {name} must be finite with lower < upper, "
                                    f"got [{lo:g}, {hi:g}]")
        lower.append(lo)
        upper.append(hi)
        notes[name] = note
    unknown = set(overrides) - set(vary)
    if unknown:
        raise OptimizationError(f"bounds given for {sorted(unknown)[0]!r}, which is not varied")
    return np.array(lower), np.array(upper), notes


def _check_vary(vary, allowed, kind) -> tuple[str, ...]:
    vary = tuple(vary)
    if not vary:
        raise OptimizationError(f"vary at least one {kind} parameter")
    for v in vary:
        if v not in allowed:
            raise OptimizationError(f"{v!r} is not a {kind} parameter (choose from "
                                    f"{', '.join(allowed)})")
    if len(set(vary)) != len(vary):
        raise OptimizationError("vary lists a parameter twice")
    return vary


def _check_margin(margin) -> float:
    if not isinstance(margin, (int, float)) or not math.isfinite(margin):
        raise OptimizationError(f"margin must be a finite number of m, got {margin!r}")
    return float(margin)


def optimize_gait(design: RobotDesign, gait: GaitParameters = PAPER_GAIT, *,
                  vary=DEFAULT_GAIT_VARY, bounds: dict | None = None,
                  margin: float = DEFAULT_MARGIN, paper_limit: bool = True,
                  torque_fraction: float | None = None, samples: int = 24) -> OptimizeResult:
    """The gait that maximizes H_max for ``design``, starting from ``gait``.

    ``vary``: any of ``vertical_amplitude`` (A_v), ``leg_amplitude`` (Theta_leg),
    ``body_amplitude`` (Theta_body), ``wave_number`` (xi), ``duty_factor`` (D),
    ``lift_amplitude``; the others stay as in ``gait``. ``bounds`` overrides their boxes
    ``{name: (lower, upper)}`` (default: the joint ranges, A_v <= 2 pi/9 with
    ``paper_limit``, xi in [0.5, 3], D in [0.3, 0.8]). Constraints: static stability
    margin >= ``margin`` (m) at every one of ``samples`` phases, and with
    ``torque_fraction`` the head-raise torque within that fraction of stall.
    """
    vary = _check_vary(vary, GAIT_PARAMETERS, "gait")
    lower, upper, notes = _box(design, vary, bounds or {},
                               lambda d, n: gait_bounds(d, n, paper_limit=paper_limit))
    problem = Problem("gait", design, gait, vary, lower, upper, _check_margin(margin),
                      torque_fraction, None, False, samples, notes)
    return solve_problem(problem)


def optimize_design(design: RobotDesign, gait: GaitParameters = PAPER_GAIT, *,
                    vary=DEFAULT_DESIGN_VARY, bounds: dict | None = None,
                    mass_budget: float | None = None, per_kg: bool = False,
                    segments=None, margin: float = DEFAULT_MARGIN,
                    torque_fraction: float | None = 0.8, samples: int = 24) -> OptimizeResult:
    """The design change that maximizes H_max (or H_max per kg with ``per_kg``).

    ``vary``: continuous design parameters (dotted names, e.g. ``legs.length``; the
    gait's too). ``bounds`` as in :func:`optimize_gait` (default 0.5 to 1.5 times the
    start). ``mass_budget`` caps the total mass (kg); ``torque_fraction`` keeps the
    head-raise torque within that fraction of the servo's stall torque; ``segments``
    enumerates segment counts (e.g. ``range(4, 9)``) and keeps the best. Every design
    rule of :class:`~climbcap.design.RobotDesign` is a constraint.
    """
    vary = _check_vary(vary, DESIGN_PARAMETERS + GAIT_PARAMETERS, "design or gait")
    bounds = bounds or {}

    def default(d, n):
        if n in GAIT_PARAMETERS:
            return gait_bounds(d, n)
        return design_bounds(design, n)

    lower, upper, notes = _box(design, vary, bounds, default)
    if mass_budget is not None and (not isinstance(mass_budget, (int, float))
                                    or not math.isfinite(mass_budget) or mass_budget <= 0):
        raise OptimizationError(f"mass_budget must be a finite number of kg > 0, got {mass_budget!r}")
    counts = [design.n_segments] if segments is None else [int(n) for n in segments]
    if not counts:
        raise OptimizationError("segments must list at least one segment count")
    import dataclasses
    best = None
    for n in counts:
        try:
            start = dataclasses.replace(design, n_segments=n)
        except ValueError as exc:
            raise OptimizationError(f"segments: {exc}") from None
        problem = Problem("design", start, gait, vary, lower, upper, _check_margin(margin),
                          torque_fraction, mass_budget, per_kg, samples, notes)
        result = solve_problem(problem)
        if best is None or (result.success and (not best.success or result.objective > best.objective)):
            best = result
    return best
