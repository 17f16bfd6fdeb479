"""Gait and design optimization: IPOPT on the exact bounds, checked against Pinocchio.

The bounds function (:mod:`._exact`) equals the numerics everywhere, but it is only
piecewise smooth: the stability margin jumps where the rest changes its contact triangle
or a stance foot crosses the gap tolerance. Stance feet the gap rule counts are pinned
inside the tolerance (a smooth constraint), so IPOPT, given exact derivatives of the
piece it stands on, ends on the border of the jump; where a pin holds the optimum back,
a short probe and bisection cross its border and IPOPT starts again there. Every result
is recomputed with :func:`climbcap.bounds.analyze`. A start that violates the margin
first maximizes the margin the same way: if no point found meets it, the result is
``infeasible`` and says how close it came.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..bounds import analyze
from ..design import RobotDesign
from ..errors import ClimbcapError, RestPoseError
from ..gait import GaitParameters
from ..symbolic import GAIT_PARAMETERS, PARAMETERS, parameter_values, with_parameters
from ._exact import STANCE_GAP_TOLERANCE as _GAP
from ._nlp import BoundsNLP, Solution, bounds_nlp
from ._result import ActiveConstraint, OptimizeResult

__all__ = ["Problem", "solve_problem", "OptimizationError"]

_MULTIPLIER_TOL = 1e-7
_AGREEMENT = 1e-7          # m: optimizer vs Pinocchio at the optimum
_REPAIRS = 8
"""IPOPT restarts from the last feasible point on the way to an infeasible one."""
_BISECTIONS = 12
_PIN_FIRST = True
"""Start with every stance foot the gap rule counts pinned inside the tolerance; pins
whose border holds the optimum back are then released one region at a time."""


class OptimizationError(ClimbcapError, ValueError):
    """A malformed optimization request (unknown variable, empty or inverted bounds)."""


@dataclass
class Problem:
    """What to optimize: the start, the varied names with their box, and the constraints."""

    kind: str
    design: RobotDesign
    gait: GaitParameters
    vary: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    margin: float
    torque_fraction: float | None
    mass_budget: float | None
    per_kg: bool
    samples: int
    bound_notes: dict          # name -> (lower note, upper note)


# ------------------------------------------------------------------ evaluation
@dataclass
class _Point:
    x: np.ndarray
    design: RobotDesign
    gait: GaitParameters
    H_max: float
    objective: float
    min_margin: float
    torque: float
    report: object
    feet: tuple | None = None      # (stance-foot heights, stance flags), see _foot_state


def _evaluate(problem: Problem, x: np.ndarray) -> _Point | None:
    """Pinocchio numbers at ``x``; ``None`` where the design is invalid or falls over."""
    try:
        design, gait = with_parameters(problem.design, problem.gait, dict(zip(problem.vary, x)))
        report = analyze(design, gait, samples=problem.samples)
    except (ClimbcapError, RestPoseError, ValueError):
        return None
    b = report.bounds
    objective = b.H_max / design.total_mass if problem.per_kg else b.H_max
    return _Point(np.array(x, float), design, gait, b.H_max, objective,
                  report.stability.min_margin, report.head_raise.case(1).torque, report)


def _foot_state(pt: _Point):
    """(S, 2N) stance-foot heights above the rest and stance flags at ``pt``, from the
    numbers (the stability margin's support set is built from them)."""
    if pt.feet is None:                    # computed once per point, when a pin needs it
        from ..bounds import _rest_cycle, model_for
        pose, _, rest = _rest_cycle(model_for(pt.design), pt.gait, len(pt.report.stability.phase), 0.0)
        n = 2 * pt.design.n_segments
        pt.feet = (rest.heights[:, :n], pose.stance.reshape(len(pose), -1))
    return pt.feet


def _feasible(problem: Problem, pt: _Point, slack: float = 1e-9) -> bool:
    ok = pt.min_margin >= problem.margin - slack
    if problem.torque_fraction is not None:
        ok &= pt.torque <= problem.torque_fraction * pt.design.stall_torque * (1 + 1e-9)
    if problem.mass_budget is not None:
        ok &= pt.design.total_mass <= problem.mass_budget * (1 + 1e-9)
    return bool(ok)


# ------------------------------------------------------------------ the search
class _Search:
    def __init__(self, problem: Problem):
        self.problem = problem
        self.fixed_names = tuple(n for n in PARAMETERS if n not in problem.vary)
        self.iterations = 0
        self.solves = 0
        self.bisected = False      # the best point so far came from a bisection

    def nlp(self, objective: str) -> BoundsNLP:
        pr, d = self.problem, self.problem.design
        top = min(math.pi / 2, d.limits.body_pitch[1])
        return bounds_nlp(d.n_segments, d.masses.electronics_segment, pr.gait.mirror, top,
                          pr.vary, pr.samples, pr.margin, pr.torque_fraction, pr.mass_budget,
                          pr.per_kg, pr.kind == "design", objective)

    def _value(self, pt: _Point, objective: str) -> float:
        return pt.objective if objective == "H_max" else pt.min_margin

    def _ok(self, pt: _Point | None, objective: str) -> bool:
        return pt is not None and (objective == "margin" or _feasible(self.problem, pt))

    def run(self, start: _Point, objective: str):
        """Best verified (point, solution) from ``start``: IPOPT, then repairs.

        Where IPOPT's point falls short of the margin numerically, a stance foot has
        crossed the gap tolerance on the way (the margin jumps there): it is pinned inside
        the tolerance, a smooth constraint, and IPOPT solves again from the start. Where
        that finds nothing new, bisection on the way finds the last feasible point and
        IPOPT continues from it.
        """
        problem, nlp = self.problem, self.nlp(objective)
        fixed = parameter_values(start.design, start.gait, self.fixed_names)
        best, best_sol = (start, None) if self._ok(start, objective) else (None, None)

        def better(pt, than, by=1e-9):
            return than is None or self._value(pt, objective) > self._value(than, objective) + by

        def solve(seed, pins, probe=False):
            sol = nlp.solve(seed.x, self._value(seed, objective), nlp.parameters(fixed, pins),
                            problem.lower, problem.upper, probe=probe)
            self.solves += 1
            self.iterations += sol.iterations
            # IPOPT may end a rounding error (1e-9) outside the box: the joint range, say
            return sol, _evaluate(problem, np.clip(sol.x, problem.lower, problem.upper))

        seed, pins = start, (self._all_gap_feet(start) if _PIN_FIRST else frozenset())
        for _ in range(1 + _REPAIRS):
            sol, found = solve(seed, pins)
            if self._ok(found, objective):
                improved = better(found, best)
                if best is None or not better(best, found, -1e-12):
                    best, best_sol, self.bisected = found, sol, False
                if not pins or not _pins_active(sol, nlp) or (not sol.success and not improved):
                    break            # a KKT point of the exact bounds, or no progress on a jump
                # a pinned foot holds the optimum back: look across its border
                free, _ = solve(found, frozenset(), probe=True)
                end = free.x
            else:
                new = self._pins(seed, found) - pins if found is not None else frozenset()
                if new:
                    pins |= new
                    continue
                end = sol.x
            back, beyond = self._bisect(seed if not self._ok(found, objective) else found, end,
                                        objective)
            if back is None or not better(back, best):
                break
            # no IPOPT solution belongs to a bisected point (``sol`` is the far end's)
            best, best_sol, seed, self.bisected = back, None, back, True
            pins = self._pins(back, beyond) if beyond is not None else frozenset()
        return (best, best_sol) if best is not None else None

    def _all_gap_feet(self, pt: _Point) -> frozenset:
        """Every (phase, foot) the stance-gap rule counts at ``pt`` though not on the ground."""
        heights, stance = _foot_state(pt)
        return frozenset((int(s), int(m)) for s, m in zip(*np.nonzero(
            stance & (heights <= _GAP) & (heights > 1e-6))))

    def _bisect(self, start: _Point, end: np.ndarray, objective: str):
        """(the farthest acceptable point on the segment from ``start`` to ``end``, the
        nearest unacceptable point past it); either may be ``None``."""
        lo, hi, best, past = 0.0, 1.0, None, None
        for _ in range(_BISECTIONS):
            mid = 0.5 * (lo + hi)
            pt = _evaluate(self.problem, start.x + mid * (end - start.x))
            if self._ok(pt, objective) and self._value(pt, objective) >= self._value(start, objective):
                lo, best = mid, pt
            else:
                hi, past = mid, pt
        return best, past

    def _pins(self, seed: _Point, found: _Point) -> frozenset:
        """(phase, foot) pairs of stance feet within the gap tolerance at ``seed`` and
        beyond it at ``found``, in the phases whose margin falls short at ``found``."""
        problem = self.problem
        short = np.flatnonzero(found.report.stability.margin < problem.margin)
        n_feet = 2 * problem.design.n_segments
        before, after = _foot_state(seed), _foot_state(found)
        out = set()
        for s in short:
            for m in range(n_feet):
                if before[1][s, m] and before[0][s, m] <= _GAP and after[0][s, m] > _GAP:
                    out.add((int(s), m))
        return frozenset(out)


def _pins_active(sol: Solution, nlp: BoundsNLP) -> bool:
    grp = next(g for g in nlp.groups if g.name == "pinned stance feet")
    return bool(np.any(np.abs(sol.lam_g[grp.slice]) > _MULTIPLIER_TOL))


def _active_constraints(sol: Solution, nlp: BoundsNLP, problem: Problem) -> list[ActiveConstraint]:
    """User constraints and variable bounds that bind at ``sol`` (multiplier > 0)."""
    out = []
    for grp in nlp.groups:
        lam, g = sol.lam_g[grp.slice], sol.g[grp.slice]
        for i in np.flatnonzero(np.abs(lam) > _MULTIPLIER_TOL):
            at_lower = np.isfinite(grp.lower) and (not np.isfinite(grp.upper)
                                                   or abs(g[i] - grp.lower) <= abs(g[i] - grp.upper))
            detail = f"phase {i} of {problem.samples}" if grp.name == "margin" else ""
            out.append(ActiveConstraint(grp.name, detail, float(g[i]),
                                        float(grp.lower if at_lower else grp.upper),
                                        float(lam[i]), grp.unit))
    for k, name in enumerate(problem.vary):
        lam = sol.lam_x[k]
        if abs(lam) > _MULTIPLIER_TOL:
            at_upper = lam > 0
            note = problem.bound_notes.get(name, ("", ""))[1 if at_upper else 0]
            out.append(ActiveConstraint(f"{name} {'<=' if at_upper else '>='}", note,
                                        float(sol.x[k]),
                                        float(problem.upper[k] if at_upper else problem.lower[k]),
                                        float(lam), "rad" if name in GAIT_PARAMETERS else "SI"))
    return out


def solve_problem(problem: Problem) -> OptimizeResult:
    """Run the search and package the result."""
    from ..bounds import _versions
    clock = time.perf_counter()
    x0 = parameter_values(problem.design, problem.gait, problem.vary)
    start = _evaluate(problem, x0)
    if start is None:
        raise OptimizationError(f"the starting {problem.kind} cannot be analysed (invalid design "
                                f"or the robot falls over)")
    base = dict(kind=problem.kind, start=dict(zip(problem.vary, map(float, x0))),
                H_max_start=start.H_max, required_margin=problem.margin,
                objective_name="H_max per kg" if problem.per_kg else "H_max",
                versions=_versions() | {"casadi": ca.__version__})
    inside = np.clip(x0, problem.lower, problem.upper)
    if not np.array_equal(inside, x0):         # a box that leaves out the start: start in it
        moved = [f"{n} {a:.6g} -> {b:.6g}" for n, a, b in zip(problem.vary, x0, inside) if a != b]
        start = _evaluate(problem, inside)
        if start is None:
            raise OptimizationError(f"the start moved into the bounds ({', '.join(moved)}) cannot be "
                                    f"analysed: {_why_not(problem, inside)}")
    search = _Search(problem)

    def finish(pt: _Point, sol, status, message, success):
        return OptimizeResult(
            success=success, status=status, message=message,
            x=dict(zip(problem.vary, map(float, pt.x))), design=pt.design, gait=pt.gait,
            bounds=pt.report.bounds, objective=pt.objective, min_margin=pt.min_margin,
            active=[] if sol is None else _active_constraints(sol, search.nlp("H_max"), problem),
            iterations=search.iterations, solves=search.solves,
            time=time.perf_counter() - clock, **base)

    reason = _static_infeasibility(problem, start)
    if reason:
        return finish(start, None, "infeasible", reason, False)
    seed = start
    if not _feasible(problem, start):
        phase1 = search.run(start, "margin")
        found = start if phase1 is None else phase1[0]
        if found.min_margin < problem.margin - 1e-9:
            return finish(found, None, "infeasible",
                          f"no {problem.kind} meets the stability margin >= "
                          f"{100 * problem.margin:.2f} cm: the largest margin found is "
                          f"{100 * found.min_margin:.2f} cm", False)
        seed = found
    best = search.run(seed, "H_max")
    if best is None:
        return finish(seed, None, "failed",
                      f"IPOPT found no feasible point in {search.solves} solve(s)", False)
    pt, sol = best
    on_border = search.bisected
    message = (f"verified against Pinocchio; {search.solves} IPOPT solve(s)"
               + (", the optimum lies on a border where the stability margin jumps "
                  "(found by bisection; no shadow prices there)" if on_border else ""))
    return finish(pt, sol, "optimal", message, True)


def _why_not(problem: Problem, x: np.ndarray) -> str:
    """Why :func:`_evaluate` has no point at ``x`` (the analysis's own message)."""
    try:
        design, gait = with_parameters(problem.design, problem.gait, dict(zip(problem.vary, x)))
        analyze(design, gait, samples=problem.samples)
    except (ClimbcapError, RestPoseError, ValueError) as exc:
        return str(exc)
    return "no reason found"


def _static_infeasibility(problem: Problem, start: _Point) -> str:
    """Reasons no point can be feasible, found without solving."""
    if problem.mass_budget is not None:
        lightest = _lightest_mass(problem)
        if lightest > problem.mass_budget:
            return (f"mass budget {problem.mass_budget:.3f} kg is below the lightest design the "
                    f"bounds allow ({lightest:.3f} kg)")
    if problem.torque_fraction is not None and not any(
            v not in GAIT_PARAMETERS for v in problem.vary):
        limit = problem.torque_fraction * start.design.stall_torque
        if start.torque > limit:
            return (f"the head-raise torque {start.torque:.3f} N m exceeds "
                    f"{100 * problem.torque_fraction:.0f} % of stall ({limit:.3f} N m) and no "
                    f"gait parameter changes it; vary the design")
    return ""


def _lightest_mass(problem: Problem) -> float:
    """Total mass with every varied mass at its lower bound, kg."""
    import dataclasses
    low = {v.split(".", 1)[1]: float(lo) for v, lo in zip(problem.vary, problem.lower)
           if v.startswith("masses.")}
    d = problem.design
    return dataclasses.replace(d, masses=dataclasses.replace(d.masses, **low)).total_mass
