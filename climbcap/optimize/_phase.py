"""The bounds at one sampled phase as one CasADi function, its piece chosen by numbers.

Inside one active set (:mod:`._active`) the rest at a phase is the same walk of tips as
the numerics took (:func:`climbcap.rest.rest_on_ground`), so heights are those above its
final contact triangle; the stability margin is the smallest signed distance from the
centre of mass to the support hull's edges on the ground; eq. 1 is on a fixed branch per
leg.
Those choices enter as *numeric inputs* (one-hot selections, flags), so one function,
and one derivative of it, serves every phase and every region: the optimizer is built
once per robot structure.

Inputs: design (:data:`DESIGN_PARAMETERS`), gait (:data:`GAIT_PARAMETERS`), ``tau``,
per leg ``wraps`` and ``stance`` (2N), the rest's walk (which supports touch at each
step, :func:`phase_function`), per foot ``gap_support`` flags (2N: a pinned stance foot
the stance-gap rule counts), and hull edge selections ``edge_a``, ``edge_b`` (6N x K).
Outputs: head-joint height, front-hook distances to the head axis (2), edge margins
(K), and the region's validity terms, each >= 0 while the numbers would still pick this
piece.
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


def _rotate(points, pivot, ax, ay, angle):
    """Turn the columns of ``points`` by ``angle`` about the horizontal unit axis
    (ax, ay, 0) through ``pivot``, as :func:`climbcap._kernels._rotate_about`."""
    c, s = ca.cos(angle), ca.sin(angle)
    k = 1 - c
    R = ca.vertcat(ca.horzcat(c + ax * ax * k, ax * ay * k, ay * s),
                   ca.horzcat(ay * ax * k, c + ay * ay * k, -ax * s),
                   ca.horzcat(-ay * s, ax * s, c))
    n = points.shape[1]
    return R @ (points - ca.repmat(pivot, 1, n)) + ca.repmat(pivot, 1, n)


def _tip_rows(Q, pivot, wx, wy, found, weight, on_axis):
    """Validity of one tip about the axis through ``pivot`` normal to (wx, wy): the
    support ``found`` touches first, i.e. has the smallest angle ``atan2(z, s)`` of every
    support with ``s > 0``: rows ``sin(angle_l - angle_f) = (z_l s_f - z_f s_l) / (|r_l| |r_f|)
    >= 0`` (true too where ``s_l <= 0``), and ``s_f > 0``. Rows are 1 where ``weight`` is
    0, and for the supports ``on_axis`` (one-hot sum: the pivot, the edge's other end,
    the support found), whose rows are identically 0. Returns (rows, angle)."""
    n = Q.shape[1]
    rel = Q - ca.repmat(pivot, 1, n)
    s_all = wx * rel[0, :] + wy * rel[1, :]
    z_all = rel[2, :]
    f = found - pivot
    s_f, z_f = wx * f[0] + wy * f[1], f[2]
    norm_all = ca.sqrt(s_all * s_all + z_all * z_all + 1e-18)
    norm_f = ca.sqrt(s_f * s_f + z_f * z_f)
    sines = ((z_all * s_f - z_f * s_all) / (norm_all * norm_f)).T
    sines = (1 - on_axis) * sines + on_axis
    rows = ca.vertcat(sines, s_f / norm_f)
    return weight * rows + (1 - weight), ca.atan2(z_f, s_f)


@lru_cache(maxsize=32)
def phase_function(N: int, electronics_segment: int, mirror: bool, edges: int, walk_steps: int,
                   head_pitch: float | None = 0.0) -> ca.Function:
    """The per-phase function of the module docs for one robot structure, with room for
    ``edges`` hull edges and ``walk_steps`` tips about an edge in the rest's walk.

    The rest replays :func:`climbcap.rest.rest_on_ground` step by step: turn the body's
    mean up vector vertical, tip about the lowest support toward the centre of mass until
    the second touches, then about the contact edge until a third does, and again about
    the triangle's edge the centre of mass lies beyond, as the numbers did. The inputs
    name the supports of each step; the validity rows say each is still the one that
    touches first, so inside a region the expressions are the numerics exactly.
    """
    K, W, n_sup = edges, walk_steps, 6 * N
    d = ca.SX.sym("design", len(DESIGN_PARAMETERS))
    g = ca.SX.sym("gait", len(GAIT_PARAMETERS))
    tau = ca.SX.sym("tau")
    wraps, stance = ca.SX.sym("wraps", 2 * N), ca.SX.sym("stance", 2 * N)
    first = ca.SX.sym("first", n_sup, 2)                 # lowest support, second contact
    steps = ca.SX.sym("steps", n_sup, 3 * W)             # per tip: edge ends, support found
    taken = ca.SX.sym("taken", W)                         # 1: this tip happened
    final = ca.SX.sym("final", W)                         # 1: the walk ended after this tip
    beyond = ca.SX.sym("beyond", 3, W)                    # one-hot: coordinate most negative
    gap_support = ca.SX.sym("gap_support", 2 * N)
    edge_a, edge_b = ca.SX.sym("edge_a", n_sup, K), ca.SX.sym("edge_b", n_sup, K)
    P = dict(zip(DESIGN_PARAMETERS, ca.vertsplit(d)))
    G = dict(zip(GAIT_PARAMETERS, ca.vertsplit(g)))
    angles, phis = _angles(G, N, tau, ca.vertsplit(wraps), ca.vertsplit(stance), mirror, head_pitch)
    ch = chain_kinematics(P, N, electronics_segment, angles)
    # columns: supports, then the centre of mass and the head joint (the origin)
    Q = ca.horzcat(*ch.supports(), ch.com, ca.DM.zeros(3, 1))
    up = ch.up / ca.norm_2(ch.up)
    v = ca.cross(up, ca.DM([0, 0, 1]))
    vx = ca.vertcat(ca.horzcat(0, -v[2], v[1]), ca.horzcat(v[2], 0, -v[0]),
                    ca.horzcat(-v[1], v[0], 0))
    Q = (ca.DM.eye(3) + vx + vx @ vx / (1 + up[2])) @ Q           # up -> +z
    sup = lambda M: Q[:, :n_sup] @ M                               # noqa: E731
    com = lambda: Q[:, n_sup]                                      # noqa: E731
    walk_rows = []
    lowest, second = sup(first[:, 0]), sup(first[:, 1])
    lowest_is = first[:, 0]
    walk_rows.append((1 - lowest_is) * (Q[2, :n_sup] - lowest[2]).T + lowest_is)   # it is lowest
    r = com() - lowest
    rn = ca.sqrt(r[0] ** 2 + r[1] ** 2)
    dx, dy = r[0] / rn, r[1] / rn
    rows, phi = _tip_rows(Q[:, :n_sup], lowest, dx, dy, second, 1, first[:, 0] + first[:, 1])
    walk_rows.append(rows)
    Q = _rotate(Q, lowest, -dy, dx, phi)
    bary_rows = []
    for k in range(W):
        a, b, f = (sup(steps[:, 3 * k + j]) for j in range(3))
        e = b - a
        en = ca.sqrt(e[0] ** 2 + e[1] ** 2)
        ex, ey = e[0] / en, e[1] / en
        r = com() - a
        along = r[0] * ex + r[1] * ey
        wx, wy = r[0] - along * ex, r[1] - along * ey
        wn = ca.sqrt(wx ** 2 + wy ** 2)
        on_axis = steps[:, 3 * k] + steps[:, 3 * k + 1] + steps[:, 3 * k + 2]
        rows, phi = _tip_rows(Q[:, :n_sup], a, wx / wn, wy / wn, f, taken[k], on_axis)
        walk_rows.append(rows)
        Q = _rotate(Q, a, -wy / wn, wx / wn, taken[k] * phi)
        a, b, f = (sup(steps[:, 3 * k + j]) for j in range(3))
        c = com()
        v0, v1, v2 = b - a, f - a, c - a
        den = v0[0] * v1[1] - v1[0] * v0[1]
        l2 = (v2[0] * v1[1] - v1[0] * v2[1]) / den
        l3 = (v0[0] * v2[1] - v2[0] * v0[1]) / den
        lam = ca.vertcat(1 - l2 - l3, l2, l3)
        out = ca.dot(beyond[:, k], lam)       # the coordinate the walk tipped beyond
        inside = final[k] * lam + (1 - final[k])
        beyond_rows = ca.vertcat(-out, lam - out) * (taken[k] - final[k]) + (1 - taken[k] + final[k])
        bary_rows += [inside, beyond_rows]
    last = sum((final[k] * (Q[:, :n_sup] @ steps[:, 3 * k]) for k in range(W)), ca.DM.zeros(3, 1))
    ground = last[2]
    heights = (Q[2, :n_sup] - ground).T
    c = com()
    gap = ca.vertcat(*[gap_support[m] * (STANCE_GAP_TOLERANCE - heights[m]) + (1 - gap_support[m])
                        for m in range(2 * N)])      # 1 (slack) for feet the rule does not count
    Ea, Eb = sup(edge_a), sup(edge_b)                              # (3, K) edge ends
    margins = []
    for e in range(K):
        ux, uy = Eb[0, e] - Ea[0, e], Eb[1, e] - Ea[1, e]
        margins.append((ux * (c[1] - Ea[1, e]) - uy * (c[0] - Ea[0, e])) / ca.sqrt(ux * ux + uy * uy))
    D = G["duty_factor"]
    branch = []
    for phi_leg, st in phis:    # stance: 0 <= phi <= 2 pi D; swing: 2 pi D <= phi <= 2 pi
        branch += [phi_leg - (1 - st) * 2 * math.pi * D,
                   st * 2 * math.pi * D + (1 - st) * 2 * math.pi - phi_leg]
    hooks = ca.vertcat(*[_axis_distance(h, ch.head_axis) for h in ch.hooks])
    head = Q[2, n_sup + 1] - ground
    names_in = ["design", "gait", "tau", "wraps", "stance", "first", "steps", "taken", "final",
                "beyond", "gap_support", "edge_a", "edge_b"]
    return ca.Function(
        "phase", [d, g, tau, wraps, stance, first, steps, taken, final, beyond, gap_support,
                  edge_a, edge_b],
        [head, hooks, ca.vertcat(*margins), ca.vertcat(*walk_rows), ca.vertcat(*bary_rows), gap,
         ca.vertcat(*branch)],
        names_in, ["head_height", "hooks", "margins", "walk", "bary", "gap", "branch"])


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
