"""The bounds at one sampled phase as one CasADi function, its piece chosen by numbers.

Inside one active set (:mod:`._active`) the rest at a phase is the plane through its
three facet supports (normal ``n`` toward the centre of mass); a point's height is
``n . (x - a)``; the stability margin is the smallest signed distance, in that plane,
from the centre of mass to the support hull's edges; eq. 1 is on a fixed branch per leg.
Those choices enter as *numeric inputs* (one-hot selections, flags), so one function,
and one derivative of it, serves every phase and every region: the optimizer is built
once per robot structure.

Inputs: design (:data:`DESIGN_PARAMETERS`), gait (:data:`GAIT_PARAMETERS`), ``tau``,
per leg ``wraps`` and ``stance`` (2N), facet selections (6N x 3), per foot
``gap_support`` flags (2N: a stance foot the stance-gap rule counts), and hull edge
selections ``edge_a``, ``edge_b`` (6N x K). Outputs: head-joint height, front-hook
distances to the head axis (2), edge margins (K), and the region's validity terms,
each >= 0 while the numbers would still pick this piece.
"""

from __future__ import annotations

import math
from functools import lru_cache

import casadi as ca

from ..symbolic import DESIGN_PARAMETERS, GAIT_PARAMETERS, chain_kinematics
from ._active import STANCE_GAP_TOLERANCE

__all__ = ["phase_function", "nominal_function", "max_edges", "GRAVITY"]

GRAVITY = 9.81


def max_edges(n_segments: int) -> int:
    """Hull edges a phase's support polygon may have (more: the problem is rebuilt larger)."""
    return n_segments + 4


def _axis_distance(r, axis):
    along = ca.dot(r, axis)
    return ca.sqrt(ca.dot(r, r) - along * along)


def _angles(g: dict, N: int, tau, wraps, stance, mirror: bool, head_pitch):
    """Eq. 1-3 at phase ``tau`` with each leg's branch selected by ``stance`` (0/1)."""
    xi, D = g["wave_number"], g["duty_factor"]
    shift = 2 * math.pi * xi / N
    sign = -1.0 if mirror else 1.0
    yaw = [sign * g["body_amplitude"] * ca.cos(tau - shift * i) for i in range(N - 1)]
    pitch = [g["vertical_amplitude"] * ca.cos(2 * tau - 2 * shift * i) for i in range(N - 1)]
    if head_pitch is not None:
        pitch[0] = head_pitch
    side_shift = (math.pi, 0.0) if mirror else (0.0, math.pi)
    shoulder, lift, phis = [], [], []
    for k in range(N):
        row_s, row_l = [], []
        for s in range(2):
            m = 2 * k + s
            phi = tau - (xi / N + 0.5) * math.pi - shift * k + side_shift[s] - 2 * math.pi * wraps[m]
            swing = (phi - 2 * math.pi * D) / (2 * math.pi * (1 - D))
            st = stance[m]
            row_s.append(st * g["leg_amplitude"] * ca.cos(phi / (2 * D))
                         - (1 - st) * g["leg_amplitude"] * ca.cos(math.pi * swing))
            row_l.append((1 - st) * g["lift_amplitude"] * ca.sin(math.pi * swing))
            phis.append((phi, st))
        shoulder.append(row_s)
        lift.append(row_l)
    return {"yaw": yaw, "pitch": pitch, "shoulder": shoulder, "lift": lift, "antenna": 0}, phis


@lru_cache(maxsize=32)
def phase_function(N: int, electronics_segment: int, mirror: bool, edges: int,
                   head_pitch: float | None = 0.0) -> ca.Function:
    """The per-phase function of the module docs for one robot structure, with room for
    ``edges`` hull edges."""
    K, n_sup = edges, 6 * N
    d = ca.SX.sym("design", len(DESIGN_PARAMETERS))
    g = ca.SX.sym("gait", len(GAIT_PARAMETERS))
    tau = ca.SX.sym("tau")
    wraps, stance = ca.SX.sym("wraps", 2 * N), ca.SX.sym("stance", 2 * N)
    facet = ca.SX.sym("facet", n_sup, 3)
    gap_support = ca.SX.sym("gap_support", 2 * N)
    edge_a, edge_b = ca.SX.sym("edge_a", n_sup, K), ca.SX.sym("edge_b", n_sup, K)
    P = dict(zip(DESIGN_PARAMETERS, ca.vertsplit(d)))
    G = dict(zip(GAIT_PARAMETERS, ca.vertsplit(g)))
    angles, phis = _angles(G, N, tau, ca.vertsplit(wraps), ca.vertsplit(stance), mirror, head_pitch)
    ch = chain_kinematics(P, N, electronics_segment, angles)
    S = ca.horzcat(*ch.supports())                               # (3, 6N)
    A = S @ facet                                                # the facet's three points
    a, b, c3 = A[:, 0], A[:, 1], A[:, 2]
    normal = ca.cross(b - a, c3 - a)
    n = normal / ca.norm_2(normal)
    heights = (n.T @ (S - ca.repmat(a, 1, n_sup))).T             # (6N, 1)
    com = ch.com
    area = ca.dot(n, normal)
    bary = ca.vertcat(*[ca.dot(n, ca.cross(q - com, r - com)) / area
                        for q, r in ((b, c3), (c3, a), (a, b))])
    gap = ca.vertcat(*[gap_support[m] * (STANCE_GAP_TOLERANCE - heights[m]) + (1 - gap_support[m])
                        for m in range(2 * N)])      # 1 (slack) for feet the rule does not count
    Ea, Eb = S @ edge_a, S @ edge_b                              # (3, K) edge ends
    margins = []
    for e in range(K):
        u = Eb[:, e] - Ea[:, e]
        along = ca.dot(n, u)
        margins.append(ca.dot(ca.cross(n, u), com - Ea[:, e]) / ca.sqrt(ca.dot(u, u) - along * along))
    D = G["duty_factor"]
    branch = []
    for phi, st in phis:    # stance: 0 <= phi <= 2 pi D; swing: 2 pi D <= phi <= 2 pi
        branch += [phi - (1 - st) * 2 * math.pi * D, st * 2 * math.pi * D + (1 - st) * 2 * math.pi - phi]
    hooks = ca.vertcat(*[_axis_distance(h, ch.head_axis) for h in ch.hooks])
    return ca.Function(
        "phase", [d, g, tau, wraps, stance, facet, gap_support, edge_a, edge_b],
        [-ca.dot(n, a), hooks, ca.vertcat(*margins), heights, bary, gap, ca.vertcat(*branch)],
        ["design", "gait", "tau", "wraps", "stance", "facet", "gap_support", "edge_a", "edge_b"],
        ["head_height", "hooks", "margins", "heights", "bary", "gap", "branch"])


@lru_cache(maxsize=32)
def nominal_function(N: int, electronics_segment: int, top_angle: float) -> ca.Function:
    """Design -> (L_c, L, H' per unit friction factor inputs, head-raise arms, front mass,
    total mass) at the nominal pose: outputs ``L_c``, ``L``, ``arms`` (3: the gravity
    lever of the front part at raise angle 0, at ``top_angle``, at the interior critical
    angle), ``front_mass``, ``total_mass``."""
    d = ca.SX.sym("design", len(DESIGN_PARAMETERS))
    P = dict(zip(DESIGN_PARAMETERS, ca.vertsplit(d)))
    zero = {"yaw": [0] * (N - 1), "pitch": [0] * (N - 1), "shoulder": [[0, 0]] * N,
            "lift": [[0, 0]] * N, "antenna": 0}
    ch = chain_kinematics(P, N, electronics_segment, zero)
    front_mass, front = ch.front_com()
    L_c = _axis_distance(front, ca.vertcat(0, 1, 0))
    mid = [(ch.hips[k][0] + ch.hips[k][1]) / 2 for k in (0, N - 1)]
    L = ca.norm_2(mid[0] - mid[1])
    u, z = front[0], front[2]
    arms = ca.vertcat(ca.fabs(u), ca.fabs(u * math.cos(top_angle) - z * math.sin(top_angle)),
                      ca.sqrt(u * u + z * z))
    total = sum((m for _, m, _ in ch.bodies[1:]), ch.bodies[0][1])
    return ca.Function("nominal", [d], [L_c, L, arms, front_mass, total],
                       ["design"], ["L_c", "L", "arms", "front_mass", "total_mass"])
