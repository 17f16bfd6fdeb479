"""The IPOPT problem: built once per robot structure and request, solved region by region.

Decision variables: the varied parameters and the epigraph variable ``t``: maximize
``t`` with ``t <= b1`` and ``t <= H'`` (that is, ``t = H_max = min(b1, H')``), or, for the
feasibility report, ``t <= `` every stability margin. The active set enters as numeric
parameters (:func:`pack`): the phase function of :mod:`._phase` is mapped over the
sampled phases, h0 and L_h pick their argmax phase by one-hot weights (holding the
argmax fixed is conservative: the true maximum is never lower), and the region's
validity terms are constraints >= 0. Exact Jacobians and Hessians come from CasADi.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import lru_cache

import casadi as ca
import numpy as np

from ..design import PAPER_ANTENNA_AMPLITUDE
from ..symbolic import DESIGN_PARAMETERS, PARAMETERS
from ._active import ActiveSet
from ._phase import GRAVITY, nominal_function, phase_function

__all__ = ["Group", "Solution", "BoundsNLP", "bounds_nlp"]

_IPOPT = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
          "ipopt.tol": 1e-10, "ipopt.acceptable_tol": 1e-8, "ipopt.max_iter": 200,
          "ipopt.constr_viol_tol": 1e-9, "ipopt.mu_strategy": "adaptive",
          "ipopt.mu_oracle": "probing"}


@dataclass(frozen=True)
class Group:
    """A named block of constraints ``lower <= g <= upper``."""

    name: str
    start: int
    stop: int
    lower: float
    upper: float
    unit: str = "m"
    validity: bool = False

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
    p: np.ndarray = field(repr=False, default=None)
    phases: list = field(default_factory=list)     # the sampled phases in the problem
    nlp: object = field(repr=False, default=None)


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


WALK_TIE = 1e-8
"""Supports whose touching angles differ by less (rad) tie: the numerics break ties
within 1e-9 rad (:mod:`climbcap._kernels`), so a start on a border is feasible."""


class BoundsNLP:
    """See the module docs. ``objective``: ``"H_max"`` or ``"margin"``."""

    def __init__(self, N: int, electronics_segment: int, mirror: bool, top_angle: float,
                 vary: tuple[str, ...], samples: int, margin: float,
                 torque_fraction: float | None, mass_budget: float | None, per_kg: bool,
                 design_rules: bool, objective: str, edges: int, phases: int,
                 walk_steps: int):
        self.N, self.samples, self.K, self.W = N, samples, edges, walk_steps
        W = walk_steps
        self.S = S = phases          # phases in the problem (a subset of the samples)
        self.vary = vary
        self.fixed = tuple(n for n in PARAMETERS if n not in vary)
        n_sup, K = 6 * N, self.K
        x, t = ca.MX.sym("x", len(vary)), ca.MX.sym("t")
        pf = ca.MX.sym("fixed", len(self.fixed))
        shapes = {"tau": (1, S), "wraps": (2 * N, S), "stance": (2 * N, S),
                  "first": (n_sup, 2 * S), "steps": (n_sup, 3 * W * S), "taken": (W, S),
                  "final": (W, S), "beyond": (3, W * S), "gap_support": (2 * N, S), "edge_a": (n_sup, K * S), "edge_b": (n_sup, K * S),
                  "hull_ok": (1, S), "w_h0": (S, 1), "w_hook": (2 * S, 1), "lever_h": (1, 1),
                  "w_torque": (3, 1)}
        data = {k: ca.MX.sym(k, *v) for k, v in shapes.items()}
        self.shapes = shapes
        pieces = {n: x[i] for i, n in enumerate(vary)} | {n: pf[i] for i, n in enumerate(self.fixed)}
        full = ca.vertcat(*[pieces[n] for n in PARAMETERS])
        design, gait = full[:len(DESIGN_PARAMETERS)], full[len(DESIGN_PARAMETERS):]
        P = dict(zip(PARAMETERS, [pieces[n] for n in PARAMETERS]))

        F = phase_function(N, electronics_segment, mirror, edges, walk_steps).map(S)
        H, hooks, margins, walk, bary, gap, _ = F(
            design, gait, data["tau"], data["wraps"], data["stance"], data["first"],
            data["steps"], data["taken"], data["final"], data["beyond"],
            data["gap_support"], data["edge_a"], data["edge_b"])
        L_c, L, arms, front_mass, total_mass = nominal_function(N, electronics_segment, top_angle)(design)
        h0 = H @ data["w_h0"]
        L_h = ca.reshape(hooks, 1, 2 * S) @ data["w_hook"]
        b1 = h0 + data["lever_h"] * L_h + (1 - data["lever_h"]) * L_c
        H_prime = ca.sin(0.8 * ca.atan(P["mu"])) * L
        ok = ca.repmat(data["hull_ok"], K, 1)
        edge_margins = ca.reshape(margins * ok + (ok - 1), K * S, 1)

        blocks = []                                 # (name, expr, lower, upper, unit, validity)
        scale = total_mass if per_kg else 1.0
        if objective == "H_max":
            blocks += [("b1", b1 / scale - t, 0.0, np.inf, "m", False),
                       ("b2", H_prime / scale - t, 0.0, np.inf, "m", False),
                       ("margin", edge_margins, margin, np.inf, "m", False)]
        else:
            blocks += [("margin", edge_margins - t, 0.0, np.inf, "m", False)]
        if torque_fraction is not None:
            torque = GRAVITY * front_mass * ca.dot(arms, data["w_torque"])
            blocks.append(("torque", torque - torque_fraction * P["stall_torque"], -np.inf, 0.0,
                           "N m", False))
        if mass_budget is not None:
            blocks.append(("mass", total_mass, -np.inf, mass_budget, "kg", False))
        if design_rules:
            blocks += [(f"rule: {k}", v, 0.0, np.inf, "m", False) for k, v in _design_rules(P).items()]
        # Region borders are constraints where the rest changes (another support would
        # touch first in its walk, the walk would end on another triangle) and for pinned
        # stance feet (:mod:`._search`); borders where the bounds only kink
        # conservatively (another phase becomes the argmax, the hull gains a vertex, a
        # leg changes branch) are crossed by solving again with the active set found at
        # the optimum.
        blocks += [("region: the rest's walk", ca.reshape(walk, -1, 1), -WALK_TIE, np.inf, "", True),
                   ("region: where the walk ends", ca.reshape(bary, -1, 1), 0.0, np.inf, "", True),
                   ("region: stance feet within the gap tolerance", ca.reshape(gap, -1, 1),
                    0.0, np.inf, "m", True)]
        groups, gs, lbg, ubg, start = [], [], [], [], 0
        for name, expr, lo, hi, unit, validity in blocks:
            n = expr.numel()
            groups.append(Group(name, start, start + n, lo, hi, unit, validity))
            gs.append(expr)
            lbg += [lo] * n
            ubg += [hi] * n
            start += n
        self.groups = groups
        self.lbg, self.ubg = np.array(lbg), np.array(ubg)
        G = ca.vertcat(*gs)
        p = ca.vertcat(pf, *[ca.reshape(data[k], -1, 1) for k in shapes])
        self._jac = ca.Function("jac_g", [x, t, p], [ca.jacobian(G, x)])
        self._values = ca.Function("values", [x, p], [b1, H_prime, h0, L_h, L_c, L, total_mass])
        self.solver = ca.nlpsol("bounds", "ipopt", {"x": ca.vertcat(x, t), "p": p, "f": -t, "g": G},
                                _IPOPT)

    # ---------------------------------------------------------------- numbers in
    def pack(self, fixed_values: np.ndarray, active: ActiveSet, phases, pins=frozenset()
             ) -> np.ndarray:
        """The parameter vector for ``active`` restricted to the sampled ``phases`` (at
        most :attr:`S`; the first is repeated to fill), the fixed parameters' values, and
        ``pins``: (phase, foot) pairs held within the stance-gap tolerance."""
        N, S, K = self.N, self.S, self.K
        phases = list(phases)
        if not 0 < len(phases) <= S or len(active.phases) != self.samples:
            raise ValueError(f"{len(phases)} phases of {len(active.phases)} for a problem of "
                             f"{S} of {self.samples}")
        order = phases + [phases[0]] * (S - len(phases))
        v = {k: np.zeros(shape) for k, shape in self.shapes.items()}
        for col, s in enumerate(order):
            ph = active.phases[s]
            v["tau"][0, col] = ph.tau
            for k in range(N):
                for side in range(2):
                    br = ph.branches[k][side]
                    v["wraps"][2 * k + side, col] = br.wraps
                    v["stance"][2 * k + side, col] = float(br.stance)
            for c, i in enumerate(ph.first):
                v["first"][i, 2 * col + c] = 1.0
            W = self.W
            if len(ph.steps) > W:
                raise ValueError(f"a rest walk of {len(ph.steps)} tips exceeds {W}")
            steps = list(ph.steps) + [ph.steps[-1]] * (W - len(ph.steps))
            for k, tri in enumerate(steps):
                for j, i in enumerate(tri):
                    v["steps"][i, 3 * W * col + 3 * k + j] = 1.0
                taken = k < len(ph.steps)
                v["taken"][k, col] = float(taken)
                v["final"][k, col] = float(k == len(ph.steps) - 1)
                code = ph.beyond[k] if k < len(ph.beyond) else 0
                v["beyond"][code, W * col + k] = 1.0
            for m in ph.support:
                if (s, m) in pins:
                    v["gap_support"][m, col] = 1.0
            hull = ph.hull
            if len(hull) > K:
                raise ValueError(f"a support hull of {len(hull)} edges exceeds {K}")
            edges = list(zip(hull, hull[1:] + hull[:1])) if hull else [(0, 1)]
            edges += [edges[0]] * (K - len(edges))
            for e, (a, b) in enumerate(edges):
                v["edge_a"][a, K * col + e] = 1.0
                v["edge_b"][b, K * col + e] = 1.0
            v["hull_ok"][0, col] = 1.0 if hull else 0.0
        v["w_h0"][phases.index(active.h0_phase), 0] = 1.0
        v["w_hook"][2 * phases.index(active.hook[0]) + active.hook[1], 0] = 1.0
        v["lever_h"][0, 0] = 1.0 if active.lever == "L_h" else 0.0
        v["w_torque"][active.torque_candidate, 0] = 1.0
        return np.concatenate([np.asarray(fixed_values, float)]
                              + [v[k].reshape(-1, order="F") for k in self.shapes])

    # ---------------------------------------------------------------- solving
    def solve(self, x0, t0: float, p: np.ndarray, lower, upper) -> Solution:
        start = time.perf_counter()
        lbx, ubx = np.r_[lower, -np.inf], np.r_[upper, np.inf]
        x0 = np.clip(np.asarray(x0, float), lower, upper)
        sol = self.solver(x0=np.r_[x0, t0], p=p, lbx=lbx, ubx=ubx, lbg=self.lbg, ubg=self.ubg)
        stats = self.solver.stats()
        z = np.asarray(sol["x"]).ravel()
        return Solution(x=z[:-1], t=float(z[-1]), status=stats["return_status"],
                        success=bool(stats["success"]), iterations=int(stats["iter_count"]),
                        g=np.asarray(sol["g"]).ravel(), lam_g=np.asarray(sol["lam_g"]).ravel(),
                        lam_x=np.asarray(sol["lam_x"]).ravel()[:-1],
                        seconds=time.perf_counter() - start, p=p)

    def jacobian(self, sol: Solution) -> np.ndarray:
        """d g / d x at a solution."""
        return np.asarray(self._jac(sol.x, sol.t, sol.p))

    def values(self, x, p) -> dict:
        """b1, H', h0, L_h, L_c, L (m) and total mass (kg) at ``x`` in the packed region."""
        out = self._values(x, p)
        names = ("b1", "H_prime", "h0", "L_h", "L_c", "L", "total_mass")
        return {k: float(v) for k, v in zip(names, out)}


@lru_cache(maxsize=16)
def bounds_nlp(*key) -> BoundsNLP:
    """A cached :class:`BoundsNLP` (same arguments)."""
    return BoundsNLP(*key)
