"""Support polygons and the signed stability margin, vectorized over samples.

The support polygon is the convex hull of the contact points projected on the ground.
The margin is the distance from the ground projection of the centre of mass to the
polygon boundary: positive inside, negative outside (minus the distance to the
polygon), and ``-inf`` with no contact at all. A polygon with fewer than three
non-collinear contacts has no interior, so its margin is never positive.
"""

from __future__ import annotations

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


def _segment_distance(p, a, b):
    ab = b - a
    denom = np.einsum("...i,...i->...", ab, ab)
    t = np.clip(np.einsum("...i,...i->...", p - a, ab) / np.where(denom > 0, denom, 1.0), 0.0, 1.0)
    closest = a + t[..., None] * ab
    return np.linalg.norm(p - closest, axis=-1)


def support_margin(points: np.ndarray, mask: np.ndarray, com: np.ndarray, *,
                   tolerance: float = 1e-9) -> np.ndarray:
    """Signed margin (S,) of ``com`` (S, 2) w.r.t. the hull of ``points[mask]`` (S, n, 2)."""
    points = np.asarray(points, float)[..., :2]
    com = np.asarray(com, float)[..., :2]
    mask = np.asarray(mask, bool)
    S = len(points)
    pts, valid, count = _compact(points, mask)
    K = pts.shape[1]
    margin = np.full(S, -np.inf)
    one = count == 1
    if one.any():
        margin[one] = -np.linalg.norm(com[one] - pts[one, 0], axis=1)
    if K < 2:
        return margin
    pairs = np.array(list(combinations(range(K), 2)))
    a, b = pts[:, pairs[:, 0]], pts[:, pairs[:, 1]]          # (S, P, 2)
    pair_ok = valid[:, pairs[:, 0]] & valid[:, pairs[:, 1]]
    edge = b - a
    length = np.linalg.norm(edge, axis=-1)
    pair_ok &= length > tolerance
    normal = np.stack([-edge[..., 1], edge[..., 0]], axis=-1) / np.where(length > 0, length, 1.0)[..., None]
    side = np.einsum("spi,ski->spk", normal, pts) - np.einsum("spi,spi->sp", normal, a)[..., None]
    side = np.where(valid[:, None, :], side, 0.0)
    left = np.all(side >= -tolerance, axis=2)
    right = np.all(side <= tolerance, axis=2)
    hull = pair_ok & (left | right)
    orient = np.where(left, 1.0, -1.0)
    com_side = orient * (np.einsum("spi,si->sp", normal, com) - np.einsum("spi,spi->sp", normal, a))
    inside_all = np.all(np.where(hull, com_side >= 0.0, True), axis=1)
    # a polygon with area: some contact strictly off every hull line
    has_area = np.any(hull & np.any(np.abs(side) > tolerance, axis=2), axis=1)
    inside = inside_all & has_area & (count >= 3)
    seg_dist = np.where(hull, _segment_distance(com[:, None, :], a, b), np.inf)
    line_dist = np.where(hull, com_side, np.inf)
    many = count >= 2
    margin = np.where(many & inside, line_dist.min(axis=1), margin)
    margin = np.where(many & ~inside, -seg_dist.min(axis=1), margin)
    return margin
