"""Support polygons and the signed stability margin, over many samples at once.

The support polygon is the convex hull of the contact points projected on the ground.
The margin is the distance from the ground projection of the centre of mass to the
polygon boundary: positive inside, negative outside (minus the distance to the
polygon), and ``-inf`` with no contact at all. A polygon with fewer than three
non-collinear contacts has no interior, so its margin is never positive.
"""

from __future__ import annotations

import numpy as np

__all__ = ["support_margin"]


def support_margin(points: np.ndarray, mask: np.ndarray, com: np.ndarray, *,
                   tolerance: float = 1e-9) -> np.ndarray:
    """Signed margin of ``com`` w.r.t. the hull of ``points[mask]`` (S, n, 2), m.

    ``com`` is (S, 2), giving margins (S,), or (S, C, 2): C points per polygon, giving
    (S, C). The hull is Andrew's monotone chain; inside it the margin is the distance to
    the nearest edge, outside (or within ``tolerance`` of the boundary) it is minus the
    distance to the hull; a hull of one or two distinct points has no inside.
    """
    from . import _kernels
    points = np.asarray(points, float)[..., :2]
    com = np.asarray(com, float)[..., :2]
    mask = np.asarray(mask, bool)
    single = com.ndim == 2
    if single:
        com = com[:, None, :]
    if points.shape[1] == 0:
        margin = np.full(com.shape[:2], -np.inf)
    else:
        margin = _kernels.margins(np.ascontiguousarray(points), np.ascontiguousarray(mask),
                                  np.ascontiguousarray(com), float(tolerance))
    return margin[:, 0] if single else margin
