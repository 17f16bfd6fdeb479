"""The combinatorial state of the bounds at one (design, gait): found from Pinocchio numbers.

The paper's bounds are smooth only piecewise: the robot rests on a different facet of
its supports at each phase, legs switch between stance and swing, the support polygon
gains and loses vertices, and h0 and L_h are maxima over the cycle. Inside one
:class:`ActiveSet` every bound is a smooth expression (:mod:`._expressions`); the set
itself comes from the same numerics as :func:`climbcap.bounds.analyze`.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from ..bounds import _axis_distance, _front_masses, _max_gravity_torque, _rest_cycle, model_for
from ..design import RobotDesign
from ..gait import GaitParameters
from ..symbolic import LegBranch, leg_branches

__all__ = ["ActiveSet", "PhaseState", "active_set", "STANCE_GAP_TOLERANCE"]

STANCE_GAP_TOLERANCE = 0.05
"""As :func:`climbcap.bounds.analyze`: a stance foot at most this far above the ground
in the rigid rest still supports, m."""
CONTACT_TOLERANCE = 1e-6
"""A support this close to the ground (m) is a contact of the rest."""


@dataclass(frozen=True)
class PhaseState:
    """One sampled phase: leg branches, the resting facet (three support indices ordered
    counter-clockwise seen from above), the support set of the stability margin and its
    hull (support indices, counter-clockwise; empty when the polygon has no inside)."""

    tau: float
    branches: tuple
    first: tuple[int, int]            # the lowest support and the second contact
    steps: tuple                      # per tip about an edge: (end, end, support found)
    beyond: tuple                     # per tip but the last: the coordinate tipped beyond
    facet: tuple[int, int, int]
    support: tuple[int, ...]
    stance_feet: tuple[int, ...]
    hull: tuple[int, ...]


@dataclass(frozen=True)
class ActiveSet:
    """Everything that selects a smooth piece of the bounds."""

    phases: tuple[PhaseState, ...]
    h0_phase: int
    hook: tuple[int, int]          # (phase, side) of L_h
    lever: str                      # "L_h" or "L_c": the larger, in b1
    torque_candidate: int           # 0: raise angle 0, 1: top angle, 2: interior critical angle

    def key(self) -> tuple:
        return (tuple((p.branches, p.first, p.steps, p.support, p.hull) for p in self.phases),
                self.h0_phase, self.hook, self.lever, self.torque_candidate)


def _facet(world: np.ndarray, heights: np.ndarray, com: np.ndarray, scale: float) -> tuple:
    contacts = np.flatnonzero(heights <= 1e-9 * scale + 1e-12)
    best, best_score = None, -np.inf
    for tri in itertools.combinations(contacts.tolist(), 3):
        a, b, c = world[list(tri), :2]
        area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        if abs(area) < 1e-12:
            continue
        lam = np.array([
            ((b[0] - com[0]) * (c[1] - com[1]) - (b[1] - com[1]) * (c[0] - com[0])) / area,
            ((c[0] - com[0]) * (a[1] - com[1]) - (c[1] - com[1]) * (a[0] - com[0])) / area,
            ((a[0] - com[0]) * (b[1] - com[1]) - (a[1] - com[1]) * (b[0] - com[0])) / area])
        score = lam.min()
        if score > best_score:
            best_score = score
            best = tri if area > 0 else (tri[0], tri[2], tri[1])
    if best is None:
        raise ValueError("the rest has fewer than three non-collinear contacts")
    return tuple(int(i) for i in best)


def _walk(trace: np.ndarray):
    """(first, steps, beyond) from a walk record of :func:`climbcap.rest.rest_on_ground`."""
    first = (int(trace[0, 0]), int(trace[0, 1]))
    steps = tuple((int(a), int(b), int(c)) for a, b, c in trace[1:] if c >= 0)
    if first[1] < 0 or not steps:
        raise ValueError("the rest did not end on a contact triangle")
    beyond = []
    for (a, b, c), (a2, b2, _) in zip(steps, steps[1:]):
        beyond.append(0 if (a2, b2) == (b, c) else 1 if (a2, b2) == (a, c) else 2)
    return first, steps, tuple(beyond)


def _hull(xy: np.ndarray, ids: np.ndarray) -> tuple[int, ...]:
    from scipy.spatial import ConvexHull, QhullError
    if len(ids) < 3:
        return ()
    try:
        hull = ConvexHull(xy[ids])
    except QhullError:
        return ()
    return tuple(int(ids[v]) for v in hull.vertices)      # counter-clockwise in 2-D


def active_set(design: RobotDesign, gait: GaitParameters, *, samples: int = 24,
               head_pitch: float | None = 0.0) -> ActiveSet:
    """The :class:`ActiveSet` of ``design`` walking with ``gait`` (numbers from Pinocchio)."""
    robot = model_for(design)
    N = design.n_segments
    pose, kin, rest = _rest_cycle(robot, gait, samples, head_pitch)
    supports = kin.supports()
    world = rest.transform(supports)
    heights = rest.heights
    phases = []
    for s, tau in enumerate(pose.phase):
        scale = float(np.ptp(supports[s], axis=0).max())
        facet = _facet(world[s], heights[s], rest.com[s], scale)
        first, steps, beyond = _walk(rest.walk[s])
        stance = pose.stance[s].reshape(-1)
        stance_feet = np.flatnonzero(stance)
        contact = heights[s] <= CONTACT_TOLERANCE
        gap_ok = np.zeros(len(contact), bool)
        gap_ok[:2 * N] = stance & (heights[s, :2 * N] <= STANCE_GAP_TOLERANCE)
        support = np.flatnonzero(contact | gap_ok)
        phases.append(PhaseState(
            tau=float(tau),
            branches=tuple(tuple(row) for row in leg_branches(gait, N, float(tau))),
            first=first, steps=steps, beyond=beyond, facet=facet, support=tuple(int(i) for i in support),
            stance_feet=tuple(int(i) for i in stance_feet),
            hull=_hull(world[s, :, :2], support)))
    head_height = rest.transform(kin.head_joint)[:, 2]
    hook_r = _axis_distance(kin.hooks - kin.head_joint[:, None, :], kin.head_axis[:, None, :])
    i, side = np.unravel_index(int(np.argmax(hook_r)), hook_r.shape)
    from ..bounds import _nominal_lengths
    L_c, _ = _nominal_lengths(robot)
    mass, lever = _front_masses(robot, np.array([1]))   # from the head joint, at the origin
    top = min(math.pi / 2, design.limits.body_pitch[1])
    _, angle = _max_gravity_torque(lever, np.array([[0.0, 1.0, 0.0]]), 9.81 * mass, top)
    candidate = 0 if angle[0] == 0.0 else (1 if angle[0] == top else 2)
    return ActiveSet(phases=tuple(phases), h0_phase=int(np.argmax(head_height)),
                     hook=(int(i), int(side)), lever="L_h" if hook_r.max() >= L_c else "L_c",
                     torque_candidate=candidate)


def branches_from(phase: PhaseState) -> list:
    return [list(row) for row in phase.branches]


__all__ += ["branches_from", "LegBranch"]
