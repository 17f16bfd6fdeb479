"""Support polygons and the signed stability margin, vectorized over samples.

The support polygon is the convex hull of the contact points projected on the ground.
The margin is the distance from the ground projection of the centre of mass to the
polygon boundary: positive inside, negative outside (minus the distance to the
polygon), and ``-inf`` with no contact at all. A polygon with fewer than three
non-collinear contacts has no interior, so its margin is never positive.
"""

from __future__ import annotations

from functools import lru_cache
from itertools import combinations

import numpy as np

__all__ = ["support_margin"]


def _compact(points: np.ndarray, mask: np.ndarray):
    """Move each sample's contacts to the front and drop columns nobody uses."""
    order = np.argsort(~mask, axis=1, kind="stable")
    count = mask.sum(axis=1)
    K = max(int(count.max()), 1)
    order = order[:, :K]
    pts = np.take_along_axis(points, order[:, :, None], axis=1)
    valid = np.take_along_axis(mask, order, axis=1)
    return pts, valid, count


@lru_cache(maxsize=None)
def _pairs(K: int) -> np.ndarray:
    return np.array(list(combinations(range(K), 2)), dtype=int).reshape(-1, 2)


def _segment_distance(p, a, b):
    ab = b - a
    denom = (ab * ab).sum(axis=-1)
    t = np.clip(((p - a) * ab).sum(axis=-1) / np.where(denom > 0, denom, 1.0), 0.0, 1.0)
    closest = a + t[..., None] * ab
    return np.linalg.norm(p - closest, axis=-1)


def support_margin(points: np.ndarray, mask: np.ndarray, com: np.ndarray, *,
                   tolerance: float = 1e-9) -> np.ndarray:
    """Signed margin (S,) of ``com`` (S, 2) w.r.t. the hull of ``points[mask]`` (S, n, 2), m.

    A pair of contacts spans a hull edge when every other contact lies on one side of
    the line through them; inside the hull the margin is the smallest distance to such
    a line, outside it is minus the distance to the nearest hull edge.
    """
    points = np.asarray(points, float)[..., :2]
    com = np.asarray(com, float)[..., :2]
    mask = np.asarray(mask, bool)
    S = len(points)
    if points.shape[1] == 0:
        return np.full(S, -np.inf)
    pts, valid, count = _compact(points, mask)
    K = pts.shape[1]
    margin = np.full(S, -np.inf)
    one = count == 1
    margin[one] = -np.linalg.norm(com[one] - pts[one, 0], axis=1)
    if K < 2:
        return margin
    pairs = _pairs(K)
    I, J = pairs[:, 0], pairs[:, 1]
    px, py = pts[..., 0], pts[..., 1]
    ax, ay = px[:, I], py[:, I]                                   # (S, P)
    nx, ny = ay - py[:, J], px[:, J] - ax                         # normal (unnormalized)
    length = np.hypot(nx, ny)
    pair_ok = valid[:, I] & valid[:, J] & (length > tolerance)
    inv = 1.0 / np.where(pair_ok, length, 1.0)
    normal = np.stack([nx * inv, ny * inv], axis=-1)                              # (S, P, 2)
    side = normal @ pts.transpose(0, 2, 1) - (normal[..., 0] * ax + normal[..., 1] * ay)[..., None]
    side = np.where(valid[:, None, :], side, 0.0)                                  # (S, P, K)
    left = (side >= -tolerance).all(axis=2)
    right = (side <= tolerance).all(axis=2)
    hull = pair_ok & (left | right)
    flat = left & right                                           # every contact on this line
    orient = np.where(left, 1.0, -1.0)
    com_side = orient * (normal[..., 0] * (com[:, None, 0] - ax) + normal[..., 1] * (com[:, None, 1] - ay))
    inside = ((com_side >= 0.0) | ~hull).all(axis=1) & (hull & ~flat).any(axis=1) & (count >= 3)
    line = np.where(hull, com_side, np.inf).min(axis=1)
    inside &= line > tolerance             # on (or within tolerance of) the boundary: measure
    margin = np.where(inside, line, margin)  # the distance to the edges instead
    point_like = (count >= 2) & ~hull.any(axis=1)   # every contact at one point
    if point_like.any():
        margin[point_like] = -np.linalg.norm(com[point_like] - pts[point_like, 0], axis=1)
    outside = ~inside & (count >= 2) & ~point_like
    if outside.any():
        o = np.flatnonzero(outside)
        a = np.stack([ax[o], ay[o]], axis=-1)
        b = np.stack([px[o][:, J], py[o][:, J]], axis=-1)
        dist = np.where(hull[o], _segment_distance(com[o, None, :], a, b), np.inf)
        margin[o] = -dist.min(axis=1)
    return margin
