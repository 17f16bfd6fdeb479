"""Quasi-static resting pose of a rigid shape on flat ground, vectorized over samples.

Method (quasi-static settling). For each sample the robot's shape is rigid (joint
angles fixed) and its candidate supports are points (foot soles, belly corners):

1. orient the shape so that a chosen "up" direction of the body is vertical, and drop
   it until its lowest support touches the ground ``z = 0``;
2. tip about that point toward the centre of mass until a second support touches;
3. tip about the edge through the two contacts toward the centre of mass until a third
   support touches;
4. if the vertical through the centre of mass passes inside the contact triangle, the
   shape rests (every support is on or above the ground and gravity holds it on three
   supports); otherwise tip about the triangle edge the centre of mass lies beyond and
   go to 4.

Each tip lowers the centre of mass, so the walk ends on a lower convex-hull facet of
the supports that holds the centre of mass: the equilibrium reached by letting the
robot settle from the starting orientation. Ties between supports that touch at the
same angle (coplanar feet) go to the support farthest toward the centre of mass.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import RestPoseError

__all__ = ["RestPose", "rest_on_ground", "rotation_between"]


@dataclass(frozen=True)
class RestPose:
    """Rigid placement of ``S`` shapes on the ground: ``world = rotation @ p + translation``."""

    rotation: np.ndarray      # (S, 3, 3)
    translation: np.ndarray   # (S, 3)
    heights: np.ndarray       # (S, n) support heights above ground after resting, m
    com: np.ndarray           # (S, 3) centre of mass in world, m

    def transform(self, points: np.ndarray) -> np.ndarray:
        """World coordinates of body points ``(S, n, 3)`` or ``(S, 3)``."""
        if points.ndim == 2:
            return _apply(self.rotation, points) + self.translation
        return points @ self.rotation.transpose(0, 2, 1) + self.translation[:, None, :]


def _apply(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors ``v`` (S, 3) by ``R`` (S, 3, 3)."""
    return (R @ v[:, :, None])[:, :, 0]


def _closed_form(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``I + [v]x + [v]x^2 / (1 + a.b)`` with ``v = a x b``: exact for ``a.b > 0``."""
    v = np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                  a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)
    vx = np.zeros((len(a), 3, 3))
    vx[:, 0, 1], vx[:, 0, 2], vx[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    vx[:, 1, 0], vx[:, 2, 0], vx[:, 2, 1] = v[:, 2], -v[:, 1], v[:, 0]
    return np.eye(3) + vx + (vx @ vx) / (1.0 + (a * b).sum(axis=1))[:, None, None]


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(S, 3, 3) rotations taking unit vectors ``a`` (S, 3) onto ``b`` (S, 3).

    Where ``a . b > 0`` the closed form ``I + [v]x + [v]x^2 / (1 + a.b)`` (``v = a x b``)
    is well conditioned; elsewhere a half turn about a normal of ``a`` first takes ``a``
    to ``-a``, which is within a quarter turn of ``b``. Accurate to rounding everywhere.
    """
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    R = np.empty((len(a), 3, 3))
    near = (a * b).sum(axis=1) > 0.0
    if near.any():
        R[near] = _closed_form(a[near], b[near])
    far = ~near
    if far.any():
        af = a[far]
        helper = np.where(np.abs(af[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
        n = np.cross(af, helper)
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        half = 2.0 * n[:, :, None] * n[:, None, :] - np.eye(3)         # a -> -a
        R[far] = _closed_form(-af, b[far]) @ half
    return R


def _axis_rotation(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(S, 3, 3) Rodrigues rotations about unit axes (S, 3) by ``angle`` (S,)."""
    x, y, z = axis[:, 0], axis[:, 1], axis[:, 2]
    c, s = np.cos(angle), np.sin(angle)
    C = 1.0 - c
    R = np.empty((len(axis), 3, 3))
    R[:, 0, 0] = c + x * x * C
    R[:, 0, 1] = x * y * C - z * s
    R[:, 0, 2] = x * z * C + y * s
    R[:, 1, 0] = y * x * C + z * s
    R[:, 1, 1] = c + y * y * C
    R[:, 1, 2] = y * z * C - x * s
    R[:, 2, 0] = z * x * C - y * s
    R[:, 2, 1] = z * y * C + x * s
    R[:, 2, 2] = c + z * z * C
    return R


class _Settler:
    """State of the vectorized settling walk; points are stored (S, 3, n) for fast broadcasting.

    Methods act on a subset ``rows`` of the samples: the walk ends at different steps.
    """

    def __init__(self, points, com, up, scale):
        S = len(points)
        self.tol = 1e-9 * scale                       # (S,) per-sample length tolerance
        self.R = rotation_between(up, np.broadcast_to([0.0, 0.0, 1.0], (S, 3)))
        self.P = self.R @ points.transpose(0, 2, 1)
        self.C = _apply(self.R, com)
        self.t = np.zeros((S, 3))
        lowest = self.P[:, 2, :].min(axis=1)
        self.P[:, 2, :] -= lowest[:, None]
        self.C[:, 2] -= lowest
        self.t[:, 2] = -lowest

    def point(self, rows, index):
        """(len(rows), 3) coordinates of support ``index[k]`` of sample ``rows[k]``."""
        return self.P[rows, :, index]

    def tip(self, rows, pivot_index, direction):
        """Rotate samples ``rows`` about the horizontal axis through their pivot support,
        normal to ``direction`` (unit, horizontal), so the ``direction`` side goes down,
        until the next support touches. Returns that support's index (-1 where none)."""
        P = self.P[rows]
        pivot = P[np.arange(len(rows)), :, pivot_index]
        rel = P - pivot[:, :, None]
        s = rel[:, 0, :] * direction[:, 0, None] + rel[:, 1, :] * direction[:, 1, None]
        h = np.maximum(P[:, 2, :], 0.0)
        tol = self.tol[rows, None]
        candidate = s > tol
        phi = np.where(candidate, np.arctan2(h, np.where(candidate, s, 1.0)), np.inf)
        phi_min = phi.min(axis=1)
        ties = candidate & (phi <= phi_min[:, None] + 1e-9)
        touching = np.argmax(np.where(ties, s, -np.inf), axis=1)
        # a support must come down within a quarter turn; beyond it the shape flips over
        found = np.isfinite(phi_min) & (phi_min < 0.5 * np.pi)
        angle = np.where(found, phi_min, 0.0)
        axis = np.stack([-direction[:, 1], direction[:, 0], np.zeros(len(direction))], axis=1)
        R = _axis_rotation(axis, angle)
        P = R @ rel + pivot[:, :, None]
        z = P[:, 2, :]
        z[np.abs(z) < tol] = 0.0
        self.P[rows] = P
        self.C[rows] = _apply(R, self.C[rows] - pivot) + pivot
        self.R[rows] = R @ self.R[rows]
        self.t[rows] = _apply(R, self.t[rows] - pivot) + pivot
        return np.where(found, touching, -1)


def _unit(v, tol):
    """Unit vectors of ``v`` (K, 3) and whether each is longer than ``tol`` (K,)."""
    n = np.sqrt((v * v).sum(axis=-1))
    ok = n > tol
    return np.where(ok[:, None], v / np.where(ok, n, 1.0)[:, None], 0.0), ok


def _horizontal(v):
    out = np.zeros((len(v), 3))
    out[:, :2] = v[:, :2]
    return out


def rest_on_ground(points: np.ndarray, com: np.ndarray, up: np.ndarray, *,
                   max_iterations: int = 16) -> RestPose:
    """Settle rigid shapes on flat ground (see module docs).

    ``points`` (S, n, 3) candidate supports and ``com`` (S, 3) in a body frame, ``up``
    (S, 3) the body direction that starts vertical. Raises :class:`RestPoseError` where
    no resting facet holds the centre of mass (the shape falls over).
    """
    points = np.asarray(points, float)
    com = np.asarray(com, float)
    up = np.asarray(up, float)
    up = up / np.linalg.norm(up, axis=1, keepdims=True)
    if not (np.all(np.isfinite(points)) and np.all(np.isfinite(com)) and np.all(np.isfinite(up))):
        raise RestPoseError("non-finite support points or centre of mass")
    scale = np.ptp(points, axis=1).max(axis=1)          # each sample's own size, m
    st = _Settler(points, com, up, np.where(scale > 0.0, scale, 1.0))
    S = len(points)
    done = np.zeros(S, bool)
    failed = np.zeros(S, bool)

    # 1-2: lowest point, then tip about it toward the centre of mass
    rows = np.arange(S)
    i1 = np.argmin(st.P[:, 2, :], axis=1)
    d, moving = _unit(_horizontal(st.C - st.point(rows, i1)), st.tol)
    done[~moving] = True                 # balanced on a single point
    rows = rows[moving]
    i2 = i1.copy()
    touched = st.tip(rows, i1[rows], d[moving])
    failed[rows[touched < 0]] = True
    i2[rows] = np.where(touched < 0, i1[rows], touched)
    rows = rows[touched >= 0]

    # 3-4: tip about edges until the centre of mass is over a contact triangle
    for _ in range(max_iterations):
        if not len(rows):
            break
        a1, a2 = i1[rows], i2[rows]
        p1 = st.point(rows, a1)
        tol = st.tol[rows]
        e, _ = _unit(_horizontal(st.point(rows, a2) - p1), tol)
        r = _horizontal(st.C[rows] - p1)
        w, off_edge = _unit(r - (r * e).sum(axis=1)[:, None] * e, tol)
        done[rows[~off_edge]] = True     # centre of mass over the contact edge
        rows, a1, a2, w, tol = rows[off_edge], a1[off_edge], a2[off_edge], w[off_edge], tol[off_edge]
        a3 = st.tip(rows, a1, w)
        failed[rows[a3 < 0]] = True
        ok = a3 >= 0
        rows, a1, a2, a3, tol = rows[ok], a1[ok], a2[ok], a3[ok], tol[ok]
        # barycentric coordinates of the CoM in triangle (a1, a2, a3)
        a, b, c = st.point(rows, a1)[:, :2], st.point(rows, a2)[:, :2], st.point(rows, a3)[:, :2]
        v0, v1, v2 = b - a, c - a, st.C[rows, :2] - a
        den = v0[:, 0] * v1[:, 1] - v1[:, 0] * v0[:, 1]
        den = np.where(np.abs(den) < tol**2, np.nan, den)
        l2 = (v2[:, 0] * v1[:, 1] - v1[:, 0] * v2[:, 1]) / den
        l3 = (v0[:, 0] * v2[:, 1] - v2[:, 0] * v0[:, 1]) / den
        lam = np.stack([1.0 - l2 - l3, l2, l3], axis=1)
        lam[np.isnan(lam)] = 0.0
        inside = np.all(lam >= -1e-9, axis=1)
        done[rows[inside]] = True
        # drop the vertex opposite the edge the CoM lies beyond
        drop = np.argmin(lam, axis=1)
        move = ~inside
        i1[rows[move]] = np.where(drop == 0, a2, a1)[move]
        i2[rows[move]] = np.where(drop == 2, a2, a3)[move]
        rows = rows[move]
    failed |= st.C[:, 2] < -st.tol            # the centre of mass went through the ground
    if failed.any() or not done.all():
        bad = np.flatnonzero(failed | ~done)
        raise RestPoseError(f"no resting facet holds the centre of mass for sample(s) "
                            f"{bad.tolist()}: the robot would fall over")
    return RestPose(st.R, st.t, st.P[:, 2, :].copy(), st.C.copy())
