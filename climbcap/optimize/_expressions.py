"""The paper's bounds as CasADi expressions of every design and gait parameter, inside one
:class:`~._active.ActiveSet`.

With the active set fixed, the rest at each sampled phase is the plane through its
three facet supports (its normal ``n`` points to the centre of mass), a point's height is
``n . (x - a)``, the stability margin is the smallest signed distance, in that plane,
from the centre of mass to the edges of the support hull, and h0, L_h are the values at
the argmax phases. ``validity`` collects, as expressions that must stay >= 0, the
conditions under which the active set is still the one the numerics would pick (every
other support above the facet, the centre of mass inside it, stance feet on the right
side of the gap tolerance, the hull convex and holding its supports, the argmaxes still
maxima, the leg branches of eq. 1); the optimizer keeps to them, so every solution is
exactly what :func:`climbcap.bounds.analyze` computes there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca

from ..design import RobotDesign
from functools import lru_cache

from ..symbolic import DESIGN_PARAMETERS, PARAMETERS, chain_kinematics, gait_angles
from ._active import CONTACT_TOLERANCE, STANCE_GAP_TOLERANCE, ActiveSet

__all__ = ["BoundExpressions", "bound_expressions", "GRAVITY"]

GRAVITY = 9.81


def _angle_vector(angles: dict, N: int):
    return ca.vertcat(*angles["yaw"], *angles["pitch"],
                      *[a for row in angles["shoulder"] for a in row],
                      *[a for row in angles["lift"] for a in row], angles["antenna"])


@lru_cache(maxsize=32)
def _chain_function(N: int, electronics_segment: int) -> ca.Function:
    """The chain as one CasADi function (design parameters, joint angles) -> supports
    (3, 6N), centre of mass, front hooks (3, 2), head-joint axis; built once per structure
    and inlined at every phase."""
    d = ca.SX.sym("d", len(DESIGN_PARAMETERS))
    q = ca.SX.sym("q", 2 * (N - 1) + 4 * N + 1)
    p = dict(zip(DESIGN_PARAMETERS, ca.vertsplit(d)))
    yaw, pitch = ca.vertsplit(q[:N - 1]), ca.vertsplit(q[N - 1:2 * (N - 1)])
    sh = ca.vertsplit(q[2 * (N - 1):2 * (N - 1) + 2 * N])
    li = ca.vertsplit(q[2 * (N - 1) + 2 * N:2 * (N - 1) + 4 * N])
    angles = {"yaw": yaw, "pitch": pitch, "shoulder": [sh[2 * k:2 * k + 2] for k in range(N)],
              "lift": [li[2 * k:2 * k + 2] for k in range(N)], "antenna": q[-1]}
    ch = chain_kinematics(p, N, electronics_segment, angles)
    return ca.Function("chain", [d, q], [ca.horzcat(*ch.supports()), ch.com,
                                         ca.horzcat(*ch.hooks), ch.head_axis])


def _axis_distance(r, axis):
    along = ca.dot(r, axis)
    return ca.sqrt(ca.dot(r, r) - along * along)


@dataclass
class BoundExpressions:
    """Symbols (every name of :data:`PARAMETERS`) and the bounds and constraints as
    expressions of them (m, N m, kg)."""

    symbols: ca.SX
    head_height: list            # per phase
    hook_distance: list          # per phase: [left, right]
    h0: ca.SX
    L_c: ca.SX
    L_h: ca.SX
    L: ca.SX
    H_prime: ca.SX
    b1: ca.SX
    margins: list                # per phase: the edge distances (empty: no inside)
    torque: ca.SX                # head-raise torque for one segment, N m
    total_mass: ca.SX
    validity: dict = field(default_factory=dict)   # group -> list of expressions >= 0


def bound_expressions(design: RobotDesign, mirror: bool, active: ActiveSet, *,
                      head_pitch: float | None = 0.0, vary_phase_structure: bool = True
                      ) -> BoundExpressions:
    """Build the expressions for a design's structure (segment count, electronics
    segment, joint limits) and ``active``; ``vary_phase_structure`` adds the leg-branch
    validity (needed when the wave number or duty factor vary)."""
    x = ca.SX.sym("p", len(PARAMETERS))
    P = dict(zip(PARAMETERS, ca.vertsplit(x)))
    N, e = design.n_segments, design.masses.electronics_segment
    validity: dict[str, list] = {"facet": [], "stance_gap": [], "hull": [], "argmax": [],
                                 "branch": []}
    heads, hooks, margins = [], [], []
    xi, D = P["wave_number"], P["duty_factor"]
    chain = _chain_function(N, e)
    design_symbols = ca.vertcat(*[P[n] for n in DESIGN_PARAMETERS])
    n_sup = 6 * N
    for ph in active.phases:
        angles = gait_angles(P, N, ph.tau, ph.branches, mirror=mirror, head_pitch=head_pitch)
        sup, c, hook_points, head_axis = chain(design_symbols, _angle_vector(angles, N))
        i, j, k = ph.facet
        normal = ca.cross(sup[:, j] - sup[:, i], sup[:, k] - sup[:, i])
        n = normal / ca.norm_2(normal)
        heights = (n.T @ (sup - ca.repmat(sup[:, i], 1, n_sup))).T           # (6N, 1)
        heads.append(-ca.dot(n, sup[:, i]))                  # the head joint is the origin
        hooks.append([_axis_distance(hook_points[:, s], head_axis) for s in range(2)])
        others = [m for m in range(n_sup) if m not in ph.facet]
        validity["facet"].append(heights[others])
        area = ca.dot(n, normal)
        for a, b, d in ((i, j, k), (j, k, i), (k, i, j)):
            validity["facet"].append(ca.dot(n, ca.cross(sup[:, b] - c, sup[:, d] - c)) / area)
        support = set(ph.support)
        for m in ph.stance_feet:
            if m in ph.facet:
                continue
            validity["stance_gap"].append(STANCE_GAP_TOLERANCE - heights[m] if m in support
                                          else heights[m] - STANCE_GAP_TOLERANCE)
        hull = ph.hull
        edges = list(zip(hull, hull[1:] + hull[:1]))
        members = sorted(support)
        phase_margins = []
        for a, b in edges:
            u = sup[:, b] - sup[:, a]
            along = ca.dot(n, u)
            scale = 1.0 / ca.sqrt(ca.dot(u, u) - along * along)
            w = ca.cross(n, u)          # in-plane normal of the edge, pointing inside
            phase_margins.append(ca.dot(w, c - sup[:, a]) * scale)
            rest = [m for m in members if m not in (a, b)]
            if rest:
                rel = sup[:, rest] - ca.repmat(sup[:, a], 1, len(rest))
                validity["hull"].append((w.T @ rel).T * scale)
        margins.append(phase_margins)
        if vary_phase_structure:
            shift = 2 * math.pi * xi / N
            side_shift = (math.pi, 0.0) if mirror else (0.0, math.pi)
            for kk in range(N):
                for s in range(2):
                    br = ph.branches[kk][s]
                    phi = (ph.tau - (xi / N + 0.5) * math.pi - shift * kk + side_shift[s]
                           - 2 * math.pi * br.wraps)
                    validity["branch"] += ([phi, 2 * math.pi * D - phi] if br.stance
                                           else [phi - 2 * math.pi * D, 2 * math.pi - phi])
    h0 = heads[active.h0_phase]
    validity["argmax"] += [h0 - h for s, h in enumerate(heads) if s != active.h0_phase]
    sp, side = active.hook
    L_h = hooks[sp][side]
    validity["argmax"] += [L_h - h for s, pair in enumerate(hooks) for t, h in enumerate(pair)
                           if (s, t) != (sp, side)]

    nominal = chain_kinematics(P, N, e, {"yaw": [0] * (N - 1), "pitch": [0] * (N - 1),
                                         "shoulder": [[0, 0]] * N, "lift": [[0, 0]] * N,
                                         "antenna": 0})
    front_mass, front = nominal.front_com()
    L_c = _axis_distance(front, ca.vertcat(0, 1, 0))
    mid = [(nominal.hips[k][0] + nominal.hips[k][1]) / 2 for k in (0, N - 1)]
    L = ca.norm_2(mid[0] - mid[1])
    validity["argmax"].append(L_h - L_c if active.lever == "L_h" else L_c - L_h)
    lever = L_h if active.lever == "L_h" else L_c
    H_prime = ca.sin(0.8 * ca.atan(P["mu"])) * L

    top = min(math.pi / 2, design.limits.body_pitch[1])
    u, z = front[0], front[2]
    arms = [ca.fabs(u), ca.fabs(u * math.cos(top) - z * math.sin(top)), ca.sqrt(u * u + z * z)]
    torque = GRAVITY * front_mass * arms[active.torque_candidate]
    total_mass = sum((m for _, m, _ in nominal.bodies[1:]), nominal.bodies[0][1])
    return BoundExpressions(symbols=x, head_height=heads, hook_distance=hooks, h0=h0, L_c=L_c,
                            L_h=L_h, L=L, H_prime=H_prime, b1=h0 + lever, margins=margins,
                            torque=torque, total_mass=total_mass, validity=validity)


__all__ += ["CONTACT_TOLERANCE"]
