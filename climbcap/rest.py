"""Quasi-static resting pose of a rigid shape on flat ground, for many samples at once.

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
same angle (coplanar feet) go to the support farthest toward the centre of mass. A
shape that would turn more than a quarter turn before the next support touches, or
whose centre of mass would pass below the ground, falls over: RestPoseError. The walk
itself runs compiled (:mod:`climbcap._kernels`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import RestPoseError

__all__ = ["RestPose", "rest_on_ground", "rotation_between", "axis_rotations"]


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


def axis_rotations(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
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


def rest_on_ground(points: np.ndarray, com: np.ndarray, up: np.ndarray, *,
                   max_iterations: int = 16) -> RestPose:
    """Settle rigid shapes on flat ground (see module docs).

    ``points`` (S, n, 3) candidate supports and ``com`` (S, 3) in a body frame, ``up``
    (S, 3) the body direction that starts vertical. Raises :class:`RestPoseError` where
    no resting facet holds the centre of mass (the shape falls over). Lengths are
    compared with a tolerance of 1e-9 times each sample's own size.
    """
    from . import _kernels
    points = np.asarray(points, float)
    com = np.asarray(com, float)
    up = np.asarray(up, float)
    if points.ndim != 3 or points.shape[2] != 3 or com.shape != (len(points), 3) or up.shape != com.shape:
        raise RestPoseError(f"expected points (S, n, 3), com and up (S, 3); got {points.shape}, "
                            f"{com.shape}, {up.shape}")
    if not (np.all(np.isfinite(points)) and np.all(np.isfinite(com)) and np.all(np.isfinite(up))):
        raise RestPoseError("non-finite support points, centre of mass or up vector")
    norm = np.linalg.norm(up, axis=1, keepdims=True)
    if np.any(norm == 0.0):
        raise RestPoseError("the up vector must not be zero")
    S = len(points)
    scale = np.ptp(points, axis=1).max(axis=1) if points.shape[1] else np.ones(S)
    tol = 1e-9 * np.where(scale > 0.0, scale, 1.0)
    R = rotation_between(up / norm, np.broadcast_to([0.0, 0.0, 1.0], (S, 3)))
    P = np.ascontiguousarray(points @ R.transpose(0, 2, 1))
    C = _apply(R, com)
    t = np.zeros((S, 3))
    lowest = P[:, :, 2].min(axis=1)
    P[:, :, 2] -= lowest[:, None]
    C[:, 2] -= lowest
    t[:, 2] = -lowest
    status = _kernels.settle(P, C, R, t, tol, max_iterations)
    if np.any(status != _kernels.OK):
        bad = np.flatnonzero(status != _kernels.OK)
        raise RestPoseError(f"no resting facet holds the centre of mass for sample(s) "
                            f"{bad.tolist()}: the robot would fall over")
    return RestPose(R, t, P[:, :, 2].copy(), C)
