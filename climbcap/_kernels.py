"""Compiled inner loops (numba): the resting pose, the support-polygon margin, and the
gait template at one phase (a controller evaluates it at every tick).

Both are small per-sample walks (a few dozen points) that numpy can only express as
many tiny array operations; here they run as plain loops. The algorithms are described
in :mod:`climbcap.rest` and :mod:`climbcap.support`, which validate inputs and call these.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

OK, FELL, UNFINISHED = 0, 1, 2
_TIE = 1e-9          # rad: supports touching within this angle of each other tie
_INSIDE = -1e-9      # barycentric coordinate still counted inside the contact triangle


@njit(cache=True)
def _rotate_about(P, C, R, t, px, py, pz, ax, ay, angle, tol):
    """Turn points ``P`` (n, 3), CoM ``C``, placement ``R``, ``t`` by ``angle`` about the
    horizontal unit axis (ax, ay, 0) through (px, py, pz)."""
    c, s = math.cos(angle), math.sin(angle)
    k = 1.0 - c
    r00, r01, r02 = c + ax * ax * k, ax * ay * k, ay * s
    r10, r11, r12 = ay * ax * k, c + ay * ay * k, -ax * s
    r20, r21, r22 = -ay * s, ax * s, c
    for i in range(P.shape[0]):
        x, y, z = P[i, 0] - px, P[i, 1] - py, P[i, 2] - pz
        P[i, 0] = r00 * x + r01 * y + r02 * z + px
        P[i, 1] = r10 * x + r11 * y + r12 * z + py
        zz = r20 * x + r21 * y + r22 * z + pz
        P[i, 2] = 0.0 if abs(zz) < tol else zz
    for v in (C, t):
        x, y, z = v[0] - px, v[1] - py, v[2] - pz
        v[0] = r00 * x + r01 * y + r02 * z + px
        v[1] = r10 * x + r11 * y + r12 * z + py
        v[2] = r20 * x + r21 * y + r22 * z + pz
    for j in range(3):
        a, b, d = R[0, j], R[1, j], R[2, j]
        R[0, j] = r00 * a + r01 * b + r02 * d
        R[1, j] = r10 * a + r11 * b + r12 * d
        R[2, j] = r20 * a + r21 * b + r22 * d


@njit(cache=True)
def _tip(P, C, R, t, pivot, dx, dy, tol):
    """Tip about the horizontal axis through support ``pivot`` normal to (dx, dy) so that
    side goes down, until the next support touches; its index, or -1 if none does within
    a quarter turn (the shape would flip over)."""
    px, py, pz = P[pivot, 0], P[pivot, 1], P[pivot, 2]
    n = P.shape[0]
    phi_min = np.inf
    for i in range(n):
        s = (P[i, 0] - px) * dx + (P[i, 1] - py) * dy
        if s > tol:
            phi = math.atan2(max(P[i, 2], 0.0), s)
            if phi < phi_min:
                phi_min = phi
    if not phi_min < 0.5 * math.pi:
        return -1
    best, best_s = -1, -np.inf
    for i in range(n):                      # ties go to the support farthest along (dx, dy)
        s = (P[i, 0] - px) * dx + (P[i, 1] - py) * dy
        if s > tol and math.atan2(max(P[i, 2], 0.0), s) <= phi_min + _TIE and s > best_s:
            best, best_s = i, s
    _rotate_about(P, C, R, t, px, py, pz, -dy, dx, phi_min, tol)
    return best


@njit(cache=True)
def _settle_one(P, C, R, t, tol, max_iterations):
    i1 = 0
    for i in range(P.shape[0]):
        if P[i, 2] < P[i1, 2]:
            i1 = i
    dx, dy = C[0] - P[i1, 0], C[1] - P[i1, 1]
    norm = math.hypot(dx, dy)
    if norm <= tol:
        return OK                            # balanced on a single support
    i2 = _tip(P, C, R, t, i1, dx / norm, dy / norm, tol)
    if i2 < 0:
        return FELL
    for _ in range(max_iterations):
        ex, ey = P[i2, 0] - P[i1, 0], P[i2, 1] - P[i1, 1]
        norm = math.hypot(ex, ey)
        if norm > tol:
            ex, ey = ex / norm, ey / norm
        else:
            ex, ey = 0.0, 0.0
        rx, ry = C[0] - P[i1, 0], C[1] - P[i1, 1]
        along = rx * ex + ry * ey
        wx, wy = rx - along * ex, ry - along * ey
        norm = math.hypot(wx, wy)
        if norm <= tol:
            return OK                        # centre of mass over the contact edge
        i3 = _tip(P, C, R, t, i1, wx / norm, wy / norm, tol)
        if i3 < 0:
            return FELL
        # barycentric coordinates of the CoM in triangle (i1, i2, i3)
        v0x, v0y = P[i2, 0] - P[i1, 0], P[i2, 1] - P[i1, 1]
        v1x, v1y = P[i3, 0] - P[i1, 0], P[i3, 1] - P[i1, 1]
        v2x, v2y = C[0] - P[i1, 0], C[1] - P[i1, 1]
        den = v0x * v1y - v1x * v0y
        if abs(den) < tol * tol:
            return OK                        # degenerate triangle: the CoM is on its line
        l2 = (v2x * v1y - v1x * v2y) / den
        l3 = (v0x * v2y - v2x * v0y) / den
        l1 = 1.0 - l2 - l3
        if l1 >= _INSIDE and l2 >= _INSIDE and l3 >= _INSIDE:
            return OK
        # tip about the edge opposite the most negative coordinate
        if l1 <= l2 and l1 <= l3:
            i1, i2 = i2, i3
        elif l2 <= l3:
            i2 = i3
    return UNFINISHED


@njit(cache=True)
def settle(P, C, R, t, tol, max_iterations):
    """Settle every sample in place (see :mod:`climbcap.rest`); status (S,) per sample."""
    S = P.shape[0]
    status = np.empty(S, np.int64)
    for s in range(S):
        status[s] = _settle_one(P[s], C[s], R[s], t[s], tol[s], max_iterations)
        if status[s] == OK and C[s, 2] < -tol[s]:
            status[s] = FELL                 # the centre of mass went through the ground
    return status


# ------------------------------------------------------------------ support polygons
@njit(cache=True)
def _hull(xs, ys):
    """Convex hull (Andrew's monotone chain), counter-clockwise, collinear points dropped."""
    m = xs.shape[0]
    order = np.argsort(ys, kind="mergesort")
    order = order[np.argsort(xs[order], kind="mergesort")]
    hx = np.empty(2 * m + 1)
    hy = np.empty(2 * m + 1)
    k = 0
    for sweep in range(2):
        start = k
        for j in range(m):
            i = order[j] if sweep == 0 else order[m - 1 - j]
            while k >= start + 2 and ((hx[k - 1] - hx[k - 2]) * (ys[i] - hy[k - 2])
                                      - (hy[k - 1] - hy[k - 2]) * (xs[i] - hx[k - 2])) <= 0.0:
                k -= 1
            hx[k], hy[k] = xs[i], ys[i]
            k += 1
        k -= 1                                # the last point starts the other chain
    if k < 1:
        k = 1
    return hx[:k], hy[:k]


@njit(cache=True)
def _segment_distance(cx, cy, ax, ay, bx, by):
    ex, ey = bx - ax, by - ay
    denom = ex * ex + ey * ey
    u = 0.0 if denom <= 0.0 else min(1.0, max(0.0, ((cx - ax) * ex + (cy - ay) * ey) / denom))
    return math.hypot(cx - ax - u * ex, cy - ay - u * ey)


@njit(cache=True)
def margins(points, mask, com, tol):
    """Signed margins (S, C) of ``com`` (S, C, 2) w.r.t. the hull of ``points[mask]``."""
    S, n = mask.shape
    C = com.shape[1]
    out = np.empty((S, C))
    xs = np.empty(n)
    ys = np.empty(n)
    for s in range(S):
        m = 0
        for i in range(n):
            if mask[s, i]:
                xs[m], ys[m] = points[s, i, 0], points[s, i, 1]
                m += 1
        if m == 0:
            out[s, :] = -np.inf
            continue
        hx, hy = _hull(xs[:m].copy(), ys[:m].copy())
        h = hx.shape[0]
        for c in range(C):
            cx, cy = com[s, c, 0], com[s, c, 1]
            if h >= 3:
                inside, nearest = True, np.inf
                for j in range(h):
                    k = (j + 1) % h
                    ex, ey = hx[k] - hx[j], hy[k] - hy[j]
                    d = (ex * (cy - hy[j]) - ey * (cx - hx[j])) / math.hypot(ex, ey)
                    if d < 0.0:
                        inside = False
                    nearest = min(nearest, d)
                if inside and nearest > tol:
                    out[s, c] = nearest
                    continue
            if h == 1:
                out[s, c] = -math.hypot(cx - hx[0], cy - hy[0])
                continue
            best = np.inf
            for j in range(h if h >= 3 else 1):
                k = (j + 1) % h
                best = min(best, _segment_distance(cx, cy, hx[j], hy[j], hx[k], hy[k]))
            out[s, c] = -best
    return out


@njit(cache=True)
def gait_vector(phase, yaw_offset, pitch_offset, leg_offset, yaw_amplitude, vertical_amplitude,
                leg_amplitude, lift_amplitude, duty_factor):
    """Joint vector (yaw, pitch, shoulder, lift, antenna = 0) of the wave templates at one
    phase; the formulas of :meth:`climbcap.gait.GaitTemplate.pose`."""
    n_yaw, n_pitch, n_legs = yaw_offset.size, pitch_offset.size, leg_offset.size
    out = np.zeros(n_yaw + n_pitch + 2 * n_legs + 1)
    for i in range(n_yaw):
        out[i] = yaw_amplitude * math.cos(phase + yaw_offset[i])
    for i in range(n_pitch):
        out[n_yaw + i] = vertical_amplitude * math.cos(2.0 * phase + pitch_offset[i])
    two_pi = 2.0 * math.pi
    stance_end = two_pi * duty_factor
    swing_len = two_pi * (1.0 - duty_factor)
    base = n_yaw + n_pitch
    for i in range(n_legs):
        phi = (phase + leg_offset[i]) % two_pi
        if phi < stance_end:
            out[base + i] = leg_amplitude * math.cos(phi / (2.0 * duty_factor))
        else:
            progress = (phi - stance_end) / swing_len
            out[base + i] = -leg_amplitude * math.cos(math.pi * progress)
            out[base + n_legs + i] = lift_amplitude * math.sin(math.pi * progress)
    return out
