"""One smooth piece of the problem: IPOPT inside the region of one active set.

Decision variables are the varied parameters and the epigraph variable ``t`` of
``H_max = min(b1, H')`` (maximize ``t`` with ``t <= b1`` and ``t <= H'``). Constraints:
the stability margin at every sampled phase and hull edge, the head-raise torque, the
mass budget, the design rules that can bind, and the region's validity conditions
(:mod:`._expressions`). Exact first and second derivatives come from CasADi.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..symbolic import PARAMETERS
from ._expressions import BoundExpressions

__all__ = ["Constraint", "RegionSolution", "RegionProblem"]

_IPOPT = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
          "ipopt.tol": 1e-10, "ipopt.acceptable_tol": 1e-8, "ipopt.max_iter": 300}


@dataclass(frozen=True)
class Constraint:
    """A named group of constraints ``lower <= expr <= upper`` (units of ``unit``)."""

    name: str
    expr: object
    lower: float
    upper: float = np.inf
    unit: str = "m"
    validity: bool = False       # a region condition, not the user's constraint


@dataclass
class RegionSolution:
    x: np.ndarray                 # varied parameters
    t: float                      # the objective's value (H_max, or the maximized margin)
    status: str
    success: bool
    iterations: int
    g: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    seconds: float
    groups: list = field(default_factory=list)   # (name, slice) into g


class RegionProblem:
    """IPOPT on one region. ``objective`` is ``"H_max"`` or ``"margin"`` (maximize the
    smallest stability margin: the feasibility report); ``per_kg`` divides H_max by the
    total mass."""

    def __init__(self, exprs: BoundExpressions, vary: tuple[str, ...], lower, upper,
                 constraints: list[Constraint], *, objective: str = "H_max", per_kg: bool = False):
        self.vary = vary
        index = [PARAMETERS.index(v) for v in vary]
        fixed = [i for i in range(len(PARAMETERS)) if i not in index]
        self.index, self.fixed = index, fixed
        x = ca.SX.sym("x", len(vary))
        p = ca.SX.sym("p", len(fixed))
        t = ca.SX.sym("t")
        full = [None] * len(PARAMETERS)
        for k, i in enumerate(index):
            full[i] = x[k]
        for k, i in enumerate(fixed):
            full[i] = p[k]
        subs = lambda e: ca.substitute(e, exprs.symbols, ca.vertcat(*full))   # noqa: E731
        groups, g, lbg, ubg = [], [], [], []
        if objective == "H_max":
            scale = exprs.total_mass if per_kg else 1.0
            constraints = [Constraint("b1", exprs.b1 / scale - t, 0.0),
                           Constraint("b2", exprs.H_prime / scale - t, 0.0)] + constraints
        else:                                   # maximize the smallest margin: margin >= t
            margins = ca.vertcat(*[m for ms in exprs.margins for m in ms])
            constraints = [Constraint("margin", margins - t, 0.0)] + [
                c for c in constraints if c.name != "margin"]
        value = t
        start = 0
        for c in constraints:
            e = subs(ca.vertcat(c.expr))
            if e.numel() == 0:
                continue
            g.append(e)
            lbg += [c.lower] * e.numel()
            ubg += [c.upper] * e.numel()
            groups.append((c, slice(start, start + e.numel())))
            start += e.numel()
        self.groups = groups
        self.constraints = constraints
        self.lbx = np.r_[np.asarray(lower, float), -np.inf]
        self.ubx = np.r_[np.asarray(upper, float), np.inf]
        self.lbg, self.ubg = np.array(lbg), np.array(ubg)
        G = ca.vertcat(*g)
        self._g = ca.Function("g", [x, p], [G])
        self._grad_g = ca.Function("jac_g", [x, p], [ca.jacobian(G, x)])
        nlp = {"x": ca.vertcat(x, t), "p": p, "f": -value, "g": G}
        self.solver = ca.nlpsol("region", "ipopt", nlp, _IPOPT)

    def constraint_values(self, x, p) -> np.ndarray:
        return np.asarray(self._g(x, p)).ravel()

    def constraint_jacobian(self, x, p) -> np.ndarray:
        return np.asarray(self._grad_g(x, p))

    def solve(self, x0, t0, p) -> RegionSolution:
        start = time.perf_counter()
        x0 = np.clip(np.asarray(x0, float), self.lbx[:-1], self.ubx[:-1])
        sol = self.solver(x0=np.r_[x0, t0], p=p, lbx=self.lbx, ubx=self.ubx,
                          lbg=self.lbg, ubg=self.ubg)
        stats = self.solver.stats()
        z = np.asarray(sol["x"]).ravel()
        return RegionSolution(x=z[:-1], t=float(z[-1]), status=stats["return_status"],
                              success=bool(stats["success"]), iterations=int(stats["iter_count"]),
                              g=np.asarray(sol["g"]).ravel(), lam_g=np.asarray(sol["lam_g"]).ravel(),
                              lam_x=np.asarray(sol["lam_x"]).ravel(),
                              seconds=time.perf_counter() - start, groups=self.groups)
