"""The top of a heap of loose pieces, and whether the head went over it.

The paper's pile experiment asks more than an exit: the robot must "reach the peak and
exit". A :class:`Summit` is the heap's top layer once it has settled: every lying
cylinder (axis within 30 deg of level) whose top is within its radius of the highest
lying top; for the two-layer pile, the bridges of its second layer. :meth:`Summit.under`
tells, at any moment, whether a point (the head joint) is over one of them: within the
piece's length along its axis, within its radius of the axis sideways, and above the
axis. The pieces are followed as they move, and one counts only while it still lies that
high and that level: a bridge pushed along the top counts, one knocked off the heap or
standing on its end (its top may be as high) does not.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ._kernels import cylinder_tops, summit_piece_under

__all__ = ["Summit"]

_LEVEL = 0.5
"""Largest |axis z| of a summit piece that still counts: its axis within 30 deg of level."""


@dataclass(frozen=True)
class Summit:
    """The summit pieces of a settled heap (see module docs)."""

    geoms: np.ndarray
    """Geom ids of the summit pieces."""
    radius: np.ndarray
    """Their radii, m."""
    half_length: np.ndarray
    """Their half lengths, m."""
    height: float
    """The highest point of the settled heap above the ground, m."""

    @classmethod
    def of_cylinders(cls, model: mujoco.MjModel, data: mujoco.MjData, names) -> Summit:
        """The summit of the cylinder geoms ``names`` as they lie now (call after settling,
        with positions current): the lying pieces whose top is within their radius of the
        highest lying top. ValueError if a name is not a cylinder geom, or none lies."""
        ids = []
        for name in names:
            gid = model.geom(name).id
            if model.geom_type[gid] != mujoco.mjtGeom.mjGEOM_CYLINDER:
                raise ValueError(f"summit piece {name!r} is not a cylinder geom")
            ids.append(gid)
        if not ids:
            raise ValueError("a summit needs at least one piece")
        ids = np.array(ids, dtype=np.intp)
        radius, half = model.geom_size[ids, 0].copy(), model.geom_size[ids, 1].copy()
        tops = cylinder_tops(data.geom_xpos, data.geom_xmat, ids, radius, half)
        lying = np.abs(data.geom_xmat[ids, 8]) <= _LEVEL
        if not lying.any():
            raise ValueError("no piece of the heap lies within 30 deg of level")
        highest = float(tops[lying].max())
        keep = lying & (tops >= highest - radius)
        return cls(ids[keep], radius[keep], half[keep], highest)

    def under(self, data: mujoco.MjData, point) -> int | None:
        """The index (into :attr:`geoms`) of the summit piece that ``point`` (world, m)
        is over right now, or None (one compiled pass over the pieces, a few us: it runs
        at every control tick of a pile trial)."""
        k = summit_piece_under(np.asarray(point, dtype=float), data.geom_xpos, data.geom_xmat, self.geoms,
                               self.radius, self.half_length, self.height, _LEVEL)
        return None if k < 0 else int(k)

