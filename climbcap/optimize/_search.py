"""Gait and design optimization: IPOPT region by region, hopping across region borders.

The bounds are smooth inside a region (one active set, :mod:`._active`) and jump or
kink between regions. Each region is solved exactly (:mod:`._region`); where the
optimum sits on a region border with a non-zero multiplier (the objective would grow
across it), the search steps just across, reads the neighbouring active set from the
numerics and solves that region too, keeping the best optimum the Pinocchio numbers
confirm. A start that violates the margin first maximizes the margin the same way:
if no explored gait meets it, the result is ``infeasible`` and says how close it came.
"""

from __future__ import annotations

import heapq
import itertools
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
from ._active import active_set
from ._nlp import BoundsNLP, Solution, bounds_nlp
from ._phase import max_edges
from ._result import ActiveConstraint, OptimizeResult

__all__ = ["Problem", "solve_problem", "OptimizationError"]

_MULTIPLIER_TOL = 1e-9
_ACTIVE_MULTIPLIER = 1e-6     # a region border holds the optimum back
_ACTIVE_SLACK = 1e-7
_AGREEMENT = 1e-7          # m: optimizer vs Pinocchio at the optimum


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
    max_regions: int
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
    active: object = None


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


def _feasible(problem: Problem, pt: _Point, slack: float = 1e-9) -> bool:
    ok = pt.min_margin >= problem.margin - slack
    if problem.torque_fraction is not None:
        ok &= pt.torque <= problem.torque_fraction * pt.design.stall_torque * (1 + 1e-9)
    if problem.mass_budget is not None:
        ok &= pt.design.total_mass <= problem.mass_budget * (1 + 1e-9)
    return bool(ok)


# ------------------------------------------------------------------ the search
_PHASE_SIZES = (4, 8, 12, 16)
_TRUST_RADIUS = 0.1
"""Each region solve stays within this fraction of every variable's range of its start..."""
_TRUST_MIN = 1e-3
"""... shrunk tenfold, down to this, where IPOPT finds no feasible point within it."""
_WALK_STEPS = 2
"""Tips about an edge the problem has room for at first (more: it is rebuilt larger)."""
_PHASE_MARGIN = 0.01
"""m: a phase whose margin is this close to the requirement is in the problem."""
_MAX_HOPS = 3
"""Region borders crossed from one region optimum (those with the largest multipliers)."""


class _Search:
    def __init__(self, problem: Problem):
        self.problem = problem
        self.fixed_names = tuple(n for n in PARAMETERS if n not in problem.vary)
        self.iterations = 0
        self.regions = 0
        self._edges: dict[str, int] = {}
        self._walk: dict[str, int] = {}

    def nlp(self, objective: str, A, phases: int) -> BoundsNLP:
        """The problem for ``objective`` with room for the hull edges and rest walks of
        ``A`` and for ``phases`` sampled phases (sizes rounded up and only ever grown, so
        that few problems are built)."""
        pr, d = self.problem, self.problem.design
        edges = max(max(len(ph.hull) for ph in A.phases), max_edges(d.n_segments),
                    self._edges.get(objective, 0))
        walk = max(max(len(ph.steps) for ph in A.phases), _WALK_STEPS,
                   self._walk.get(objective, 0))
        self._edges[objective], self._walk[objective] = edges, walk
        size = next((n for n in _PHASE_SIZES if n >= phases), pr.samples)
        top = min(math.pi / 2, d.limits.body_pitch[1])
        return bounds_nlp(d.n_segments, d.masses.electronics_segment, pr.gait.mirror, top,
                          pr.vary, pr.samples, pr.margin, pr.torque_fraction, pr.mass_budget,
                          pr.per_kg, pr.kind == "design", objective, edges,
                          min(size, pr.samples), walk)

    def _phases(self, pt: _Point, objective: str) -> set[int]:
        """The phases that can bind near ``pt``: the argmaxes of h0 and L_h and every phase
        whose margin is within :data:`_PHASE_MARGIN` of the requirement (or of the
        smallest, when the margin itself is maximized)."""
        A, margins = pt.active, pt.report.stability.margin
        floor = self.problem.margin if objective == "H_max" else margins.min()
        near = set(np.flatnonzero(margins < floor + _PHASE_MARGIN).tolist())
        return near | {A.h0_phase, A.hook[0]}

    def explore(self, start: _Point, objective: str):
        """Best verified (point, solution) over the regions reached from ``start``.

        Best first: the most promising point is solved next, in its region and within a
        trust radius that grows while solves succeed and shrinks where IPOPT finds no
        feasible point. Each solve keeps the phases that can bind; a phase that then falls
        short joins them. A stance foot may leave the gap tolerance on the way (the margin
        drops where it does); where that leaves a phase short, the foot is pinned inside
        the tolerance and the region solved again.
        """
        problem = self.problem
        span = problem.upper - problem.lower
        heap: list = []
        counter = itertools.count()

        def push(pt, pins=frozenset(), extra=frozenset(), radius=_TRUST_RADIUS):
            heapq.heappush(heap, (-self._value(pt, objective), next(counter), pt, pins, extra, radius))

        push(start)
        seen = set()
        best: tuple[_Point, Solution] | None = None
        while heap and self.regions < problem.max_regions:
            _, _, pt, pins, extra, radius = heapq.heappop(heap)
            if best is not None and self._value(pt, objective) < self._value(best[0], objective) - _AGREEMENT:
                continue
            try:
                A = pt.active = pt.active or active_set(pt.design, pt.gait, samples=problem.samples)
                phases = sorted(self._phases(pt, objective) | extra)
                nlp = self.nlp(objective, A, len(phases))
                p = nlp.pack(parameter_values(pt.design, pt.gait, self.fixed_names), A, phases, pins)
            except (ValueError, RestPoseError):
                continue
            key = (A.key(), pins, tuple(phases), tuple(np.round(pt.x, 9)))
            if key in seen:
                continue
            seen.add(key)
            t0 = self._value(pt, objective)
            while True:                            # the walk's rows are far from linear
                lower = np.maximum(problem.lower, pt.x - radius * span)
                upper = np.minimum(problem.upper, pt.x + radius * span)
                sol = nlp.solve(pt.x, t0, p, lower, upper)
                self.iterations += sol.iterations
                if sol.success or radius <= _TRUST_MIN:
                    break
                radius *= 0.1
            sol.phases, sol.nlp = phases, nlp
            self.regions += 1
            if not sol.success:
                continue
            found = _evaluate(problem, sol.x)
            if found is None:
                continue
            value = self._value(found, objective)
            feasible = objective == "margin" or _feasible(problem, found)
            if feasible and value >= sol.t - _AGREEMENT and (
                    best is None or value > self._value(best[0], objective) + 1e-12):
                best = (found, sol)
            if not feasible:
                short = set(np.flatnonzero(found.report.stability.margin < problem.margin).tolist())
                new_pins = self._pins(A, found) - pins
                if short - set(phases) or new_pins:
                    push(pt, pins | new_pins, extra | frozenset(short), radius)
                back = self._backtrack(pt, found)
                if back is not None:
                    push(back, frozenset(), extra, radius)
                continue
            on_edge = np.any((np.abs(sol.x - lower) < 1e-9 * span) & (lower > problem.lower)
                             | (np.abs(sol.x - upper) < 1e-9 * span) & (upper < problem.upper))
            grown = min(_TRUST_RADIUS, 2 * radius) if on_edge else radius
            push(found, frozenset(), extra, grown)          # the true active set there
            for h in self._hops(nlp, sol, span):
                if (objective == "margin" or _feasible(problem, h)) and \
                        self._value(h, objective) >= value - _AGREEMENT:
                    push(h, frozenset(), extra, radius)
        return best

    def _backtrack(self, start: _Point, end: _Point, steps: int = 8) -> _Point | None:
        """The farthest feasible point on the segment ``start -> end`` (bisection), where
        the region's expressions stopped describing the robot; ``None`` if it gains nothing."""
        lo, hi, best = 0.0, 1.0, None
        for _ in range(steps):
            mid = 0.5 * (lo + hi)
            pt = _evaluate(self.problem, start.x + mid * (end.x - start.x))
            if pt is not None and _feasible(self.problem, pt):
                lo, best = mid, pt
            else:
                hi = mid
        if best is None or best.objective <= start.objective + _AGREEMENT:
            return None
        return best

    def _pins(self, A, found: _Point) -> frozenset:
        """(phase, foot) pairs that counted as support in ``A`` but not at ``found``, in the
        phases whose margin falls short there."""
        problem = self.problem
        found.active = found.active or active_set(found.design, found.gait, samples=problem.samples)
        margins = found.report.stability.margin
        out = set()
        for s in np.flatnonzero(margins < problem.margin):
            before, after = A.phases[s], found.active.phases[s]
            out |= {(int(s), m) for m in before.support
                    if m in before.stance_feet and m not in before.facet and m not in after.support}
        return frozenset(out)

    def _hops(self, nlp: BoundsNLP, sol: Solution, span: np.ndarray) -> list[_Point]:
        """Points just across the region borders that hold the optimum back."""
        rows = []
        for grp in nlp.groups:
            if grp.validity:
                lam = np.abs(sol.lam_g[grp.slice])
                slack = np.abs(sol.g[grp.slice] - grp.lower)
                rows += [(lam[i], grp.start + i)
                         for i in np.flatnonzero((lam > _ACTIVE_MULTIPLIER) & (slack < _ACTIVE_SLACK))]
        if not rows:
            return []
        J = nlp.jacobian(sol)
        out = []
        problem = self.problem
        for _, row in sorted(rows, reverse=True)[:_MAX_HOPS]:
            grad = J[row] * span
            norm = np.linalg.norm(grad)
            if norm == 0:
                continue
            step = -grad / norm * 1e-5 * span
            pt = _evaluate(problem, np.clip(sol.x + step, problem.lower, problem.upper))
            if pt is not None:
                out.append(pt)
        return out

    @staticmethod
    def _value(pt: _Point, objective: str) -> float:
        return pt.objective if objective == "H_max" else pt.min_margin


def _active_constraints(sol: Solution, nlp: BoundsNLP, problem: Problem) -> list[ActiveConstraint]:
    """User constraints and variable bounds that bind at ``sol`` (multiplier > 0)."""
    out = []
    K = nlp.K
    for grp in nlp.groups:
        if grp.validity:
            continue
        lam = sol.lam_g[grp.slice]
        g = sol.g[grp.slice]
        for i in np.flatnonzero(np.abs(lam) > _MULTIPLIER_TOL):
            at_lower = np.isfinite(grp.lower) and (not np.isfinite(grp.upper)
                                                   or abs(g[i] - grp.lower) <= abs(g[i] - grp.upper))
            detail = (f"phase {sol.phases[min(i // K, len(sol.phases) - 1)]} of {problem.samples}"
                      if grp.name == "margin" else "")
            out.append(ActiveConstraint(grp.name, detail, float(g[i]),
                                        float(grp.lower if at_lower else grp.upper),
                                        float(-lam[i]), grp.unit))
    for k, name in enumerate(problem.vary):
        lam = sol.lam_x[k]
        at_bound = min(abs(sol.x[k] - problem.lower[k]), abs(sol.x[k] - problem.upper[k]))
        if abs(lam) > _MULTIPLIER_TOL and at_bound <= 1e-7 * (problem.upper[k] - problem.lower[k]):
            at_upper = lam > 0
            note = problem.bound_notes.get(name, ("", ""))[1 if at_upper else 0]
            out.append(ActiveConstraint(f"{name} {'<=' if at_upper else '>='}", note,
                                        float(sol.x[k]),
                                        float(problem.upper[k] if at_upper else problem.lower[k]),
                                        float(-lam), "rad" if name in GAIT_PARAMETERS else "SI"))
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
    search = _Search(problem)
    base = dict(kind=problem.kind, start=dict(zip(problem.vary, map(float, x0))),
                H_max_start=start.H_max, required_margin=problem.margin,
                objective_name="H_max per kg" if problem.per_kg else "H_max",
                versions=_versions() | {"casadi": ca.__version__})

    def finish(pt: _Point, sol, status, message, success):
        return OptimizeResult(
            success=success, status=status, message=message,
            x=dict(zip(problem.vary, map(float, pt.x))), design=pt.design, gait=pt.gait,
            bounds=pt.report.bounds, objective=pt.objective, min_margin=pt.min_margin,
            active=[] if sol is None else _active_constraints(sol, sol.nlp, problem),
            iterations=search.iterations, regions=search.regions,
            time=time.perf_counter() - clock, **base)

    reason = _static_infeasibility(problem, start)
    if reason:
        return finish(start, None, "infeasible", reason, False)
    seed = start
    if not _feasible(problem, start):
        phase1 = search.explore(start, "margin")
        if phase1 is None or phase1[0].min_margin < problem.margin - 1e-9:
            best_margin = start.min_margin if phase1 is None else phase1[0].min_margin
            pt = start if phase1 is None else phase1[0]
            return finish(pt, None, "infeasible",
                          f"no {problem.kind} meets the stability margin >= "
                          f"{100 * problem.margin:.2f} cm: the largest margin found over "
                          f"{search.regions} region(s) is {100 * best_margin:.2f} cm", False)
        seed = phase1[0]
    best = search.explore(seed, "H_max")
    if best is None:
        return finish(seed, None, "failed",
                      f"IPOPT found no verified optimum in {search.regions} region(s)", False)
    pt, sol = best
    return finish(pt, sol, "optimal",
                  f"optimum verified against Pinocchio in {search.regions} region(s)", True)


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
