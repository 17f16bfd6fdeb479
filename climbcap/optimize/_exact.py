"""The paper's bounds as one CasADi function of every design and gait parameter.

Everything :func:`climbcap.bounds.analyze` does, written as CasADi expressions, branches
included: eq. 1 picks stance or swing by the leg's phase, the rest replays the settling
walk of :func:`climbcap.rest.rest_on_ground` (turn the body's mean up vector vertical,
tip about the lowest support toward the centre of mass until a second touches, then
about the contact edge until a third does, and again about the triangle edge the centre
of mass lies beyond), the support set follows the stance-gap rule, the margin is the
distance to the nearest edge of the support hull (a pair of supports is a hull edge
when every other support lies on its left), and h0, L_h are maxima over the sampled
phases. ``if_else`` and ``fmin``/``fmax`` select the branches, so the function equals the
numerics everywhere and its derivatives are exact on every smooth piece.
``tests/test_optimize.py`` checks it against the Pinocchio numbers (1e-9).
"""

from __future__ import annotations

import math
from functools import lru_cache

import casadi as ca

from ..gait import STANCE_TIE
from ..symbolic import DESIGN_PARAMETERS, GAIT_PARAMETERS, chain_kinematics

__all__ = ["bounds_function", "WALK_STEPS", "GRAVITY"]

GRAVITY = 9.81
CONTACT_TOLERANCE = 1e-6
"""m: a support this close to the ground is a contact (as :func:`climbcap.bounds.analyze`)."""
STANCE_GAP_TOLERANCE = 0.05
"""m: a stance foot at most this far above the ground still supports (the default
``stance_gap_tolerance`` of :func:`climbcap.bounds.analyze`, which the optimizer's
verification calls)."""
WALK_STEPS = 3
"""Tips about an edge replayed after the first two contacts (the numerics allow 16; a
walk that has not ended by then is flagged in the ``settled`` output)."""
_TOL = 1e-9          # m: as rest_on_ground for a robot about a metre long
_TIE = 1e-9          # rad: as climbcap._kernels
_INSIDE = -1e-9
_BIG = 1e3


SMOOTHING = 1e-4
"""m: temperature of the smooth lower bounds the optimizer works on (:func:`soft_max`):
each is within ``SMOOTHING * log(n)`` (under 0.3 mm here) below the exact value."""


def soft_max(x, eps: float = SMOOTHING):
    """A smooth lower bound of ``max(x)`` within ``eps log(len(x))``:
    ``eps log(sum exp(x / eps)) - eps log(n)``, evaluated with its maximum shifted out."""
    n = x.numel()
    top = ca.mmax(x)
    return top + eps * ca.log(ca.sum1(ca.exp((x - top) / eps))) - eps * math.log(n)


def _leg_angles(G: dict, N: int, tau: float, mirror: bool):
    xi, D = G["wave_number"], G["duty_factor"]
    shift = 2 * math.pi * xi / N
    side_shift = (math.pi, 0.0) if mirror else (0.0, math.pi)
    shoulder, lift, stance = [], [], []
    for k in range(N):
        rs, rl, rt = [], [], []
        for s in range(2):
            raw = tau - (xi / N + 0.5) * math.pi - shift * k + side_shift[s]
            phi = raw - 2 * math.pi * ca.floor(raw / (2 * math.pi))
            wrap = phi > 2 * math.pi - STANCE_TIE                 # the tie at 2 pi is 0 (stance)
            st = ca.logic_or(phi < 2 * math.pi * D - STANCE_TIE, wrap)
            phi = ca.if_else(wrap, phi - 2 * math.pi, phi)
            swing = (phi - 2 * math.pi * D) / (2 * math.pi * (1 - D))
            rs.append(ca.if_else(st, G["leg_amplitude"] * ca.cos(phi / (2 * D)),
                                 -G["leg_amplitude"] * ca.cos(math.pi * swing)))
            rl.append(ca.if_else(st, 0, G["lift_amplitude"]
                                 * ca.sin(math.pi * ca.fmin(ca.fmax(swing, 0), 1))))
            rt.append(st)
        shoulder.append(rs)
        lift.append(rl)
        stance += rt
    return shoulder, lift, stance


def _argmin(values):
    """Index (an SX scalar) of the first smallest of ``values``."""
    best, idx = values[0], ca.SX(0)
    for i in range(1, len(values)):
        take = values[i] < best
        best = ca.if_else(take, values[i], best)
        idx = ca.if_else(take, i, idx)
    return idx


def _masks(idx, n):
    return [idx == i for i in range(n)]


def _pick(P, masks):
    """The column of ``P`` (3, >= n) whose mask is set, as (3, 1)."""
    return sum((ca.if_else(m, P[:, i], ca.DM.zeros(3, 1)) for i, m in enumerate(masks[1:], 1)),
               ca.if_else(masks[0], P[:, 0], ca.DM.zeros(3, 1)))


def _rotate(P, pivot, ax, ay, angle):
    c, s = ca.cos(angle), ca.sin(angle)
    k = 1 - c
    R = ca.vertcat(ca.horzcat(c + ax * ax * k, ax * ay * k, ay * s),
                   ca.horzcat(ay * ax * k, c + ay * ay * k, -ax * s),
                   ca.horzcat(-ay * s, ax * s, c))
    n = P.shape[1]
    return R @ (P - ca.repmat(pivot, 1, n)) + ca.repmat(pivot, 1, n)


def _tip(P, n_sup, pivot, dx, dy):
    """As ``climbcap._kernels._tip``: (angle, index of the support that touches, ok)."""
    angles, s_all = [], []
    for i in range(n_sup):
        s = (P[0, i] - pivot[0]) * dx + (P[1, i] - pivot[1]) * dy
        s_all.append(s)
        angles.append(ca.if_else(s > _TOL, ca.atan2(ca.fmax(P[2, i], 0), s), _BIG))
    phi = angles[0]
    for a in angles[1:]:
        phi = ca.fmin(phi, a)
    # ties go to the support farthest along (dx, dy)
    score = [ca.if_else(a <= phi + _TIE, -s, _BIG) for a, s in zip(angles, s_all)]
    return phi, _argmin(score), phi < 0.5 * math.pi


def _walk(Q, n_sup):
    """Replay the settling walk on the columns of ``Q`` (supports, then extra points):
    (Q in the rest frame with the ground at z = 0, settled flag)."""
    m1 = _masks(_argmin([Q[2, i] for i in range(n_sup)]), n_sup)
    low = _pick(Q, m1)
    Q = Q - ca.repmat(ca.vertcat(0, 0, low[2]), 1, Q.shape[1])
    c, p1 = Q[:, n_sup], _pick(Q, m1)
    dx, dy = c[0] - p1[0], c[1] - p1[1]
    norm = ca.sqrt(dx * dx + dy * dy)
    phi, i2, ok = _tip(Q, n_sup, p1, dx / norm, dy / norm)
    m2 = _masks(i2, n_sup)
    Q = _rotate(Q, p1, -dy / norm, dx / norm, phi)
    done = 0
    for _ in range(WALK_STEPS):
        p1, p2 = _pick(Q, m1), _pick(Q, m2)
        ex, ey = p2[0] - p1[0], p2[1] - p1[1]
        en = ca.sqrt(ex * ex + ey * ey)
        ex, ey = ex / en, ey / en
        c = Q[:, n_sup]
        rx, ry = c[0] - p1[0], c[1] - p1[1]
        along = rx * ex + ry * ey
        wx, wy = rx - along * ex, ry - along * ey
        wn = ca.sqrt(wx * wx + wy * wy)
        phi, i3, ok_k = _tip(Q, n_sup, p1, wx / wn, wy / wn)
        m3 = _masks(i3, n_sup)
        Q = _rotate(Q, p1, -wy / wn, wx / wn, ca.if_else(done, 0, phi))
        ok = ca.logic_and(ok, ca.logic_or(done, ok_k))
        p1, p2, p3 = (_pick(Q, m) for m in (m1, m2, m3))
        c = Q[:, n_sup]
        v0x, v0y, v1x, v1y = p2[0] - p1[0], p2[1] - p1[1], p3[0] - p1[0], p3[1] - p1[1]
        v2x, v2y = c[0] - p1[0], c[1] - p1[1]
        den = v0x * v1y - v1x * v0y
        l2 = (v2x * v1y - v1x * v2y) / den
        l3 = (v0x * v2y - v2x * v0y) / den
        l1 = 1 - l2 - l3
        inside = ca.logic_and(ca.logic_and(l1 >= _INSIDE, l2 >= _INSIDE), l3 >= _INSIDE)
        first = ca.logic_and(l1 <= l2, l1 <= l3)
        second = ca.logic_and(ca.logic_not(first), l2 <= l3)
        keep = ca.logic_or(done, inside)
        m1, m2 = ([ca.if_else(keep, a, ca.if_else(first, b, a)) for a, b in zip(m1, m2)],
                  [ca.if_else(keep, b, ca.if_else(ca.logic_or(first, second), d, b))
                   for b, d in zip(m2, m3)])
        done = ca.logic_or(done, inside)
    return Q, ca.logic_and(ok, done)


def _margin(xs, ys, included, cx, cy):
    """Signed distances from (cx, cy) to the edges of the hull of the included points,
    by gift wrapping (as many steps as points; steps after the hull closes give
    ``_BIG``): their minimum is the margin, positive inside (outside, the smallest signed
    edge distance: negative, as the numerics' sign)."""
    n = len(xs)
    key = [ca.if_else(inc, x + 1e-6 * y, _BIG) for x, y, inc in zip(xs, ys, included)]
    start = _argmin(key)                          # leftmost (then lowest) included point
    sm = _masks(start, n)
    sx = sum((ca.if_else(m, x, 0) for m, x in zip(sm, xs)), 0)
    sy = sum((ca.if_else(m, y, 0) for m, y in zip(sm, ys)), 0)
    cur_x, cur_y, cur = sx, sy, start
    closed = ca.SX(0)
    edges = []
    for _ in range(n):
        # the next hull point: every included point on its left (farthest when collinear)
        nx, ny, nxt = cur_x, cur_y, cur
        for k in range(n):
            ux, uy = nx - cur_x, ny - cur_y
            vx, vy = xs[k] - cur_x, ys[k] - cur_y
            cross = ux * vy - uy * vx
            same = ca.logic_and(ca.fabs(ux) < 1e-12, ca.fabs(uy) < 1e-12)
            farther = ca.logic_and(ca.fabs(cross) <= 1e-15, vx * vx + vy * vy > ux * ux + uy * uy)
            take = ca.logic_and(included[k], ca.logic_and(
                ca.logic_not(cur == k), ca.logic_or(same, ca.logic_or(cross < -1e-15, farther))))
            nx, ny, nxt = ca.if_else(take, xs[k], nx), ca.if_else(take, ys[k], ny), ca.if_else(take, k, nxt)
        ux, uy = nx - cur_x, ny - cur_y
        length = ca.sqrt(ux * ux + uy * uy)
        dist = ca.if_else(length > 1e-12, (ux * (cy - cur_y) - uy * (cx - cur_x)) / length, -_BIG)
        edges.append(ca.if_else(closed, _BIG, dist))
        closed = ca.logic_or(closed, nxt == start)
        cur_x, cur_y, cur = nx, ny, nxt
    return edges


@lru_cache(maxsize=16)
def phase_function(N: int, electronics_segment: int, mirror: bool,
                   head_pitch: float | None = 0.0) -> ca.Function:
    """``(design, gait, tau) -> head_height, hook_distances (2), margin, settled`` at one
    gait phase ``tau`` (rad), exactly as the numerics."""
    d = ca.SX.sym("design", len(DESIGN_PARAMETERS))
    g = ca.SX.sym("gait", len(GAIT_PARAMETERS))
    tau = ca.SX.sym("tau")
    P = dict(zip(DESIGN_PARAMETERS, ca.vertsplit(d)))
    G = dict(zip(GAIT_PARAMETERS, ca.vertsplit(g)))
    n_sup = 6 * N
    shift = 2 * math.pi * G["wave_number"] / N
    sign = -1.0 if mirror else 1.0
    yaw = [sign * G["body_amplitude"] * ca.cos(tau - shift * i) for i in range(N - 1)]
    pitch = [G["vertical_amplitude"] * ca.cos(2 * tau - 2 * shift * i) for i in range(N - 1)]
    if head_pitch is not None:
        pitch[0] = head_pitch
    shoulder, lift, stance = _leg_angles(G, N, tau, mirror)
    ch = chain_kinematics(P, N, electronics_segment,
                          {"yaw": yaw, "pitch": pitch, "shoulder": shoulder, "lift": lift,
                           "antenna": 0})
    Q = ca.horzcat(*ch.supports(), ch.com, ca.DM.zeros(3, 1))   # supports, CoM, head joint
    up = ch.up / ca.norm_2(ch.up)
    v = ca.cross(up, ca.DM([0, 0, 1]))
    vx = ca.vertcat(ca.horzcat(0, -v[2], v[1]), ca.horzcat(v[2], 0, -v[0]),
                    ca.horzcat(-v[1], v[0], 0))
    Q = (ca.DM.eye(3) + vx + vx @ vx / (1 + up[2])) @ Q             # up -> +z
    Q, settled = _walk(Q, n_sup)
    hooks = ca.vertcat(*[ca.sqrt(ca.dot(h, h) - ca.dot(h, ch.head_axis) ** 2) for h in ch.hooks])
    z = [Q[2, i] for i in range(n_sup)]
    included = [ca.logic_or(z[m] <= CONTACT_TOLERANCE,
                            ca.logic_and(stance[m], z[m] <= STANCE_GAP_TOLERANCE))
                for m in range(2 * N)]
    xs, ys = [Q[0, m] for m in range(2 * N)], [Q[1, m] for m in range(2 * N)]
    # every belly point on the ground is a support too, as in the numerics, not only the
    # settling walk's last three: without a yaw wave a segment's left and right corners
    # touch together, and the walk ends on one of the two
    for m in range(2 * N, n_sup):
        xs.append(Q[0, m])
        ys.append(Q[1, m])
        included.append(z[m] <= CONTACT_TOLERANCE)
    edges = ca.vertcat(*_margin(xs, ys, included, Q[0, n_sup], Q[1, n_sup]))
    feet = ca.vertcat(*z[:2 * N])
    return ca.Function("phase", [d, g, tau],
                       [Q[2, n_sup + 1], hooks, ca.mmin(edges), -soft_max(-edges), settled, feet,
                        ca.vertcat(*stance)],
                       ["design", "gait", "tau"],
                       ["head_height", "hooks", "margin", "margin_smooth", "settled",
                        "foot_heights", "stance"])


@lru_cache(maxsize=16)
def bounds_function(N: int, electronics_segment: int, mirror: bool, samples: int,
                    top_angle: float, head_pitch: float | None = 0.0) -> ca.Function:
    """``(design, gait) -> H_max, b1, H_prime, h0, L_c, L_h, L, margins (S), torque,
    total_mass, head_heights (S), settled, foot_heights (2N S: phase-major), stance``
    for one robot structure, exactly as :func:`climbcap.bounds.analyze` (``torque``:
    lifting one segment, N m). The phase function is built once and mapped over the
    ``samples`` phases."""
    d = ca.MX.sym("design", len(DESIGN_PARAMETERS))
    g = ca.MX.sym("gait", len(GAIT_PARAMETERS))
    # Half a cycle later the gait is its own mirror image (the yaw wave changes sign, the
    # vertical wave repeats, left and right legs trade phases), so with an even number
    # of samples the second half repeats the first.
    half = samples // 2 if samples % 2 == 0 else samples
    taus = ca.DM([2 * math.pi * s / samples for s in range(half)]).T
    F = phase_function(N, electronics_segment, mirror, head_pitch).map(half)
    heads, hooks, margins, margins_smooth, settled, feet, stance = F(d, g, taus)
    smooth_h0, smooth_hook = soft_max(heads.T), soft_max(ca.reshape(hooks, -1, 1))
    if half != samples:
        swap = [m ^ 1 for m in range(2 * N)]             # left <-> right
        heads, margins, settled, margins_smooth = (ca.horzcat(v, v) for v in
                                                   (heads, margins, settled, margins_smooth))
        hooks = ca.horzcat(hooks, hooks[[1, 0], :])
        feet, stance = (ca.horzcat(v, v[swap, :]) for v in (feet, stance))
    L_c, L, torque, total = nominal_function(N, electronics_segment, top_angle)(d)
    P_mu = d[DESIGN_PARAMETERS.index("mu")]
    h0, L_h = ca.mmax(heads), ca.mmax(hooks)
    b1_smooth = smooth_h0 + soft_max(ca.vertcat(L_c, smooth_hook))
    b1 = h0 + ca.fmax(L_c, L_h)
    H_prime = ca.sin(0.8 * ca.atan(P_mu)) * L
    outputs = {"H_max": ca.fmin(b1, H_prime), "b1": b1, "H_prime": H_prime, "h0": h0, "L_c": L_c,
               "L_h": L_h, "L": L, "margins": margins.T, "torque": torque,
               "total_mass": total, "head_heights": heads.T, "settled": ca.mmin(settled),
               "foot_heights": ca.reshape(feet, -1, 1), "stance": ca.reshape(stance, -1, 1),
               "b1_smooth": b1_smooth, "margins_smooth": margins_smooth.T}
    return ca.Function("bounds", [d, g], list(outputs.values()), ["design", "gait"],
                       list(outputs))


@lru_cache(maxsize=16)
def nominal_function(N: int, electronics_segment: int, top_angle: float) -> ca.Function:
    """``design -> L_c, L, torque, total_mass`` at the nominal pose (``torque``: the
    largest gravity torque about body pitch joint 1 while it raises the head segment from
    0 to ``top_angle``, as :func:`climbcap.bounds._max_gravity_torque`, N m)."""
    d = ca.SX.sym("design", len(DESIGN_PARAMETERS))
    P = dict(zip(DESIGN_PARAMETERS, ca.vertsplit(d)))
    zero = {"yaw": [0] * (N - 1), "pitch": [0] * (N - 1), "shoulder": [[0, 0]] * N,
            "lift": [[0, 0]] * N, "antenna": 0}
    nominal = chain_kinematics(P, N, electronics_segment, zero)
    front_mass, front = nominal.front_com()
    L_c = ca.sqrt(front[0] ** 2 + front[2] ** 2)
    mid = [(nominal.hips[k][0] + nominal.hips[k][1]) / 2 for k in (0, N - 1)]
    L = ca.norm_2(mid[0] - mid[1])
    u, zc = front[0], front[2]
    crit = ca.atan2(-zc, u)
    crit = crit - math.pi * ca.floor(crit / math.pi)
    arms = [ca.fabs(u * ca.cos(a) - zc * ca.sin(a)) for a in (0.0, top_angle, ca.fmin(crit, top_angle))]
    torque = GRAVITY * front_mass * ca.mmax(ca.vertcat(*arms))
    total = sum((m for _, m, _ in nominal.bodies[1:]), nominal.bodies[0][1])
    return ca.Function("nominal", [d], [L_c, L, torque, total], ["design"],
                       ["L_c", "L", "torque", "total_mass"])
