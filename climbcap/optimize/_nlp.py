"""The IPOPT problem over the exact bounds function (:mod:`._exact`).

Decision variables: the varied parameters and the epigraph variable ``t`` of
``H_max = min(b1, H')``: maximize ``t`` with ``t <= b1`` and ``t <= H'`` (or ``t <=
b1 / M``, ``t <= H' / M`` per kg of total mass ``M``). Constraints: the static stability
margin at every sampled phase, optionally the head-raise torque and the total mass, and
for design changes every rule :class:`climbcap.design.RobotDesign` enforces. The
bounds are exact but only piecewise smooth (h0 and L_h are maxima, the rest switches
contact triangles, the stance-gap rule adds and drops supports), so IPOPT gets exact
derivatives of the piece it stands on. Maxima and minima over phases, hooks and hull
edges enter as smooth lower bounds (:func:`._exact.soft_max`, within 0.3 mm), so the
kinks between pieces are rounded and every constraint IPOPT meets is met exactly;
:mod:`._search` verifies and repairs the result.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from ..design import PAPER_ANTENNA_AMPLITUDE
from ..symbolic import DESIGN_PARAMETERS, GAIT_PARAMETERS, PARAMETERS
from ._exact import STANCE_GAP_TOLERANCE, bounds_function

__all__ = ["Group", "Solution", "BoundsNLP", "bounds_nlp"]

_IPOPT = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
          "ipopt.tol": 1e-9, "ipopt.acceptable_tol": 1e-7, "ipopt.acceptable_iter": 5,
          "ipopt.max_iter": 40, "ipopt.constr_viol_tol": 1e-9,
          "ipopt.mu_strategy": "adaptive"}


_PROBE_ITERATIONS = 15
"""IPOPT iterations of a probe across a pinned border (:mod:`._search`)."""


@dataclass(frozen=True)
class Group:
    """A named block of constraints ``lower <= g <= upper``."""

    name: str
    start: int
    stop: int
    lower: float
    upper: float
    unit: str = "m"

    @property
    def slice(self) -> slice:
        return slice(self.start, self.stop)


@dataclass
class Solution:
    x: np.ndarray
    t: float
    status: str
    success: bool
    iterations: int
    g: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    seconds: float


def _design_rules(P: dict) -> dict:
    """The rules :class:`climbcap.design.RobotDesign` enforces, each as an expression >= 0 (m)."""
    a = P["belly_clearance"] + P["body.joint_height"]
    return {
        "body.length <= body.segment_pitch": P["body.segment_pitch"] - P["body.length"],
        "body.joint_height <= body.height": P["body.height"] - P["body.joint_height"],
        "head.box_length <= head.length": P["head.length"] - P["head.box_length"],
        "legs.foot_radius < legs.length": P["legs.length"] - P["legs.foot_radius"] - 1e-4,
        "feet reach the ground": P["legs.length"] - (P["belly_clearance"] + P["legs.attach_height"]
                                                     - P["legs.foot_radius"]) - 1e-3,
        "antenna reaches the ground": P["antenna.length"] * math.sin(PAPER_ANTENNA_AMPLITUDE) - a,
        "legs.setback <= body.segment_pitch": P["body.segment_pitch"] - P["legs.setback"],
        "legs.setback <= head.length": P["head.length"] - P["legs.setback"],
    }


class BoundsNLP:
    """One IPOPT problem for a robot structure and request; ``objective`` is ``"H_max"``
    or ``"margin"`` (maximize the smallest stability margin: the feasibility report)."""

    def __init__(self, N: int, electronics_segment: int, mirror: bool, top_angle: float,
                 vary: tuple[str, ...], samples: int, margin: float,
                 torque_fraction: float | None, mass_budget: float | None, per_kg: bool,
                 design_rules: bool, objective: str):
        self.vary, self.samples = vary, samples
        self.fixed = tuple(n for n in PARAMETERS if n not in vary)
        x, t = ca.MX.sym("x", len(vary)), ca.MX.sym("t")
        pf = ca.MX.sym("fixed", len(self.fixed))
        pins = ca.MX.sym("pins", 2 * N * samples)
        self.n_pins = 2 * N * samples
        p = ca.vertcat(pf, pins)
        pieces = {n: x[i] for i, n in enumerate(vary)} | {n: pf[i] for i, n in enumerate(self.fixed)}
        design = ca.vertcat(*[pieces[n] for n in DESIGN_PARAMETERS])
        gait = ca.vertcat(*[pieces[n] for n in GAIT_PARAMETERS])
        F = bounds_function(N, electronics_segment, mirror, samples, top_angle)
        out = dict(zip(F.name_out(), F(design, gait)))
        blocks = []                                 # (name, expr, lower, upper, unit)
        scale = out["total_mass"] if per_kg else 1.0
        if objective == "H_max":
            blocks += [("b1", out["b1_smooth"] / scale - t, 0.0, np.inf, "m"),
                       ("b2", out["H_prime"] / scale - t, 0.0, np.inf, "m"),
                       ("margin", out["margins_smooth"], margin, np.inf, "m")]
        else:
            blocks += [("margin", out["margins_smooth"] - t, 0.0, np.inf, "m")]
        # pinned stance feet stay within the gap tolerance: there the margin would jump
        blocks.append(("pinned stance feet", pins * (out["foot_heights"] - STANCE_GAP_TOLERANCE)
                       + (pins - 1), -np.inf, 0.0, "m"))
        if torque_fraction is not None:
            blocks.append(("torque", out["torque"] - torque_fraction * pieces["stall_torque"],
                           -np.inf, 0.0, "N m"))
        if mass_budget is not None:
            blocks.append(("mass", out["total_mass"], -np.inf, mass_budget, "kg"))
        if design_rules:
            blocks += [(f"rule: {k}", v, 0.0, np.inf, "m") for k, v in _design_rules(pieces).items()]
        groups, gs, lbg, ubg, start = [], [], [], [], 0
        for name, expr, lo, hi, unit in blocks:
            n = expr.numel()
            groups.append(Group(name, start, start + n, lo, hi, unit))
            gs.append(expr)
            lbg += [lo] * n
            ubg += [hi] * n
            start += n
        self.groups = groups
        self.lbg, self.ubg = np.array(lbg), np.array(ubg)
        problem = {"x": ca.vertcat(x, t), "p": p, "f": -t, "g": ca.vertcat(*gs)}
        self.solver = ca.nlpsol("bounds", "ipopt", problem, _IPOPT)
        self.prober = ca.nlpsol("probe", "ipopt", problem, _IPOPT | {"ipopt.max_iter": _PROBE_ITERATIONS})

    def parameters(self, fixed_values: np.ndarray, pins=frozenset()) -> np.ndarray:
        """The parameter vector: the fixed parameters' values and the pinned (phase, foot)
        pairs, whose height above the ground must stay within the stance-gap tolerance."""
        mask = np.zeros(self.n_pins)
        n_feet = self.n_pins // self.samples
        for s, m in pins:
            mask[s * n_feet + m] = 1.0
        return np.r_[np.asarray(fixed_values, float), mask]

    def solve(self, x0, t0: float, p: np.ndarray, lower, upper, *, probe: bool = False) -> Solution:
        """IPOPT from ``x0``; ``probe``: a few iterations only, for a direction."""
        start = time.perf_counter()
        lbx, ubx = np.r_[lower, -np.inf], np.r_[upper, np.inf]
        x0 = np.clip(np.asarray(x0, float), lower, upper)
        solver = self.prober if probe else self.solver
        sol = solver(x0=np.r_[x0, t0], p=p, lbx=lbx, ubx=ubx, lbg=self.lbg, ubg=self.ubg)
        stats = solver.stats()
        z = np.asarray(sol["x"]).ravel()
        return Solution(x=z[:-1], t=float(z[-1]), status=stats["return_status"],
                        success=bool(stats["success"]), iterations=int(stats["iter_count"]),
                        g=np.asarray(sol["g"]).ravel(), lam_g=np.asarray(sol["lam_g"]).ravel(),
                        lam_x=np.asarray(sol["lam_x"]).ravel()[:-1],
                        seconds=time.perf_counter() - start)


@lru_cache(maxsize=16)
def bounds_nlp(*key) -> BoundsNLP:
    """A cached :class:`BoundsNLP` (same arguments)."""
    return BoundsNLP(*key)
