"""The paper's climbing bounds (section IV-B3) and static stability, from the Pinocchio model.

Definitions (all lengths in m, computed from the model, never typed in):

* ``h0``: maximum over the gait cycle of the head-joint height above flat ground, with
  the robot resting quasi-statically (:mod:`climbcap.rest`) at every sampled phase;
* ``L_c``: distance from the head-joint pitch axis to the centre of mass of everything
  ahead of the head joint (head segment, its legs, antenna) at the nominal pose;
* ``L_h``: the largest distance, over the gait cycle, from the head-joint pitch axis to
  a front-leg hook point (the distal tip of a front foot);
* ``L``: distance along the body between the hips of the head and the tail segments at
  the nominal pose;
* ``H' = sin(0.8 atan mu) L``, ``b1 = h0 + max(L_c, L_h)``, ``b2 = H'``,
  ``H_max = min(b1, b2)``.

Distances to the head joint are measured from its pitch axis: they are the radii of the
arcs the points sweep when the head joint pitches, which is what lifts them over an edge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import pinocchio as pin

from .design import RobotDesign
from .gait import PAPER_GAIT, GaitParameters, check_gait_fits, gait_pose, phase_grid
from .model import RobotModel, build_model
from .rest import RestPose, axis_rotations, rest_on_ground
from .sampling import KinematicSamples, sample_kinematics
from .support import support_margin

__all__ = [
    "ClimbingBounds", "GaitStability", "HeadRaiseCase", "HeadRaiseAnalysis", "ClimbingReport",
    "analyze", "climbing_bounds", "friction_bound", "model_for",
]

GRAVITY = 9.81
"""m s^-2."""


def friction_bound(mu, length):
    """H' = sin(0.8 atan(mu)) L, m: the obstacle height at which the body's slope reaches
    80 % of the friction angle (paper, bound b2)."""
    return np.sin(0.8 * np.arctan(mu)) * length


@lru_cache(maxsize=64)
def model_for(design: RobotDesign) -> RobotModel:
    """The (cached) Pinocchio model of ``design``."""
    return build_model(design)


@dataclass(frozen=True)
class ClimbingBounds:
    """Every term of the paper's bounds, m (angles rad). ``binding`` is ``"b1"`` or ``"b2"``."""

    h0: float
    h0_phase: float
    L_c: float
    L_h: float
    L_h_phase: float
    L: float
    mu: float
    H_prime: float
    b1: float
    b2: float
    H_max: float
    binding: str
    pivot: str
    """``"leg"`` when L_h >= L_c (the front legs hook the edge), else ``"belly"``."""
    units: str = "m"

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


@dataclass(frozen=True)
class GaitStability:
    """Static stability at the sampled phases of one gait cycle.

    The support polygon holds the stance feet (by the gait schedule) that the rigid rest
    leaves at most ``stance_gap_tolerance`` above the ground (legs and toes are
    compliant), and every support the rest puts on the ground. ``margin`` (S,) is the
    signed distance of the centre of mass's ground projection to that polygon, m.
    ``contacts`` counts the supports in it; ``stance_gap`` is the largest height of a
    stance foot above the ground in the rigid rest, m.
    """

    phase: np.ndarray
    margin: np.ndarray
    contacts: np.ndarray
    stance_gap: np.ndarray
    head_joint_height: np.ndarray
    stance_gap_tolerance: float
    margin_tolerance: float

    @property
    def min_margin(self) -> float:
        return float(self.margin.min())

    @property
    def min_margin_phase(self) -> float:
        return float(self.phase[int(np.argmin(self.margin))])

    @property
    def stable(self) -> bool:
        """True when the margin exceeds ``margin_tolerance`` at every sampled phase."""
        return self.min_margin > self.margin_tolerance

    def as_dict(self) -> dict:
        return {"min_margin": self.min_margin, "min_margin_phase": self.min_margin_phase,
                "stable": self.stable, "stance_gap_tolerance": self.stance_gap_tolerance,
                "margin_tolerance": self.margin_tolerance, "phase": self.phase.tolist(),
                "margin": self.margin.tolist(), "contacts": self.contacts.tolist(),
                "stance_gap": self.stance_gap.tolist(),
                "head_joint_height": self.head_joint_height.tolist()}


@dataclass(frozen=True)
class HeadRaiseCase:
    """The first ``n_lifted`` segments lifted off the ground by body pitch joint ``n_lifted``."""

    n_lifted: int
    joint: str
    lifted_mass: float
    """Mass ahead of the joint, kg."""
    torque: float
    """Largest gravity torque about the joint while it raises the part from 0 to the top
    angle (exact, not sampled), N m."""
    torque_angle: float
    torque_ratio: float
    """torque / stall torque."""
    margin: float
    """Smallest stability margin over the sampled raise angles with every remaining foot
    down, m."""
    margin_angle: float
    walking_margin: float
    """Smallest margin over raise angles and gait phases with only the stance feet down, m."""
    walking_margin_angle: float
    liftable: bool
    """torque <= stall torque."""
    stable: bool
    """Both margins exceed the margin tolerance."""

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


@dataclass(frozen=True)
class HeadRaiseAnalysis:
    """The paper's argument: the servo can lift one segment stably, not two."""

    cases: tuple[HeadRaiseCase, ...]
    stall_torque: float
    angles: np.ndarray

    def case(self, n_lifted: int) -> HeadRaiseCase:
        return next(c for c in self.cases if c.n_lifted == n_lifted)

    def as_dict(self) -> dict:
        return {"stall_torque": self.stall_torque, "angles": self.angles.tolist(),
                "cases": [c.as_dict() for c in self.cases]}


@dataclass(frozen=True)
class ClimbingReport:
    """Bounds, gait-cycle stability and head-raise analysis of one design and gait."""

    design: RobotDesign
    gait: GaitParameters
    bounds: ClimbingBounds
    stability: GaitStability
    head_raise: HeadRaiseAnalysis
    versions: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        from .design_io import design_to_dict
        return {"design": design_to_dict(self.design), "gait": dict(vars(self.gait)),
                "bounds": self.bounds.as_dict(), "stability": self.stability.as_dict(),
                "head_raise": self.head_raise.as_dict(), "versions": self.versions}


# ------------------------------------------------------------------ computation
def _rest_cycle(robot: RobotModel, gait: GaitParameters, samples: int, head_pitch: float | None):
    pose = gait_pose(gait, robot.n_segments, phase_grid(samples))
    q = robot.configurations(pose)
    if head_pitch is not None:
        q[:, robot.q_pitch[0]] = head_pitch
    kin = sample_kinematics(robot, q)
    up = kin.segment_up.mean(axis=1)
    rest = rest_on_ground(kin.supports(), kin.com, up)
    return pose, kin, rest


def _nominal_lengths(robot: RobotModel) -> tuple[float, float]:
    """(L_c, L) at the nominal pose."""
    data = robot.data
    _, fronts = _front_masses(robot, np.array([1]))     # leaves the nominal pose in data
    c_front = fronts[0]
    head = data.oMi[int(robot.joint_pitch[0])]
    axis = head.rotation[:, 1]                       # body_pitch_1 turns about +y
    L_c = _axis_distance(c_front[None] - head.translation[None], axis[None])[0]
    hips = [data.oMi[int(j)].translation for j in robot.joint_shoulder[[0, -1]].reshape(-1)]
    front, tail = 0.5 * (hips[0] + hips[1]), 0.5 * (hips[2] + hips[3])
    return float(L_c), float(np.linalg.norm(front - tail))


def _axis_distance(r: np.ndarray, axis: np.ndarray) -> np.ndarray:
    along = (r * axis).sum(axis=-1)
    return np.linalg.norm(r - along[..., None] * axis, axis=-1)


def _bounds(robot: RobotModel, pose, kin: KinematicSamples, rest: RestPose, mu: float) -> ClimbingBounds:
    phase = pose.phase
    head_height = rest.transform(kin.head_joint)[:, 2]
    i_h0 = int(np.argmax(head_height))
    hook_r = _axis_distance(kin.hooks - kin.head_joint[:, None, :], kin.head_axis[:, None, :])
    hook_max = hook_r.max(axis=1)
    i_lh = int(np.argmax(hook_max))
    L_c, L = _nominal_lengths(robot)
    h0, L_h = float(head_height[i_h0]), float(hook_max[i_lh])
    H_prime = float(friction_bound(mu, L))
    b1 = h0 + max(L_c, L_h)
    b2 = H_prime
    return ClimbingBounds(
        h0=h0, h0_phase=float(phase[i_h0]), L_c=L_c, L_h=L_h, L_h_phase=float(phase[i_lh]), L=L,
        mu=mu, H_prime=H_prime, b1=b1, b2=b2, H_max=min(b1, b2),
        binding="b1" if b1 <= b2 else "b2", pivot="leg" if L_h >= L_c else "belly")


def _stability(robot, pose, kin, rest, stance_gap_tolerance, margin_tolerance) -> GaitStability:
    S = len(pose)
    heights = rest.heights
    stance = np.zeros(heights.shape, bool)
    stance[:, :2 * robot.n_segments] = pose.stance.reshape(S, -1)
    support = (heights <= 1e-6) | (stance & (heights <= stance_gap_tolerance))
    world = rest.transform(kin.supports())
    return GaitStability(phase=pose.phase, margin=support_margin(world[..., :2], support, rest.com[:, :2]),
                         contacts=support.sum(axis=1),
                         stance_gap=np.where(stance, heights, 0.0).max(axis=1),
                         head_joint_height=rest.transform(kin.head_joint)[:, 2],
                         stance_gap_tolerance=stance_gap_tolerance,
                         margin_tolerance=margin_tolerance)


def _front_masses(robot: RobotModel, ks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mass (kg) and root-frame CoM (m) of everything ahead of each body joint in ``ks`` at
    the nominal pose; that part is rigid in the root (head) frame whatever joint k does."""
    model, data = robot.model, robot.data
    pin.centerOfMass(model, data, robot.neutral(), True)   # data.com[j]: in joint j's frame
    total, c_all = data.mass[0], data.com[0]
    masses, coms = [], []
    for k in ks:
        behind = int(robot.joint_yaw[k - 1])
        m_behind = data.mass[behind]
        c_behind = data.oMi[behind].act(data.com[behind])
        masses.append(total - m_behind)
        coms.append((total * c_all - m_behind * c_behind) / (total - m_behind))
    return np.array(masses), np.array(coms)


def _head_raise(robot: RobotModel, pose, angles: np.ndarray, margin_tolerance: float,
                max_lifted: int = 2) -> HeadRaiseAnalysis:
    """Lift segments 1..k (k = 1, 2) with body pitch joint k while the rest stands level.

    With the segments behind joint k held at the nominal pose, everything ahead of it
    turns rigidly about the joint axis, so one forward-kinematics pass (the nominal
    pose) gives every raise angle: the front part's CoM moves on a circle about the axis.
    Torque: gravity torque of the front part about the axis (exact maximum over the
    range). Margins: of the whole robot's CoM over the feet of the segments left on the
    ground, all of them (standing) and, over the gait cycle, only those in stance
    (walking).
    """
    design, N, S, A = robot.design, robot.n_segments, len(pose), len(angles)
    ks = np.arange(1, min(max_lifted, N - 1) + 1)
    K = len(ks)
    front_mass, front_com = _front_masses(robot, ks)       # nominal pose, root frame = world
    kin = sample_kinematics(robot, robot.neutral()[None], belly=False)
    total = design.total_mass
    com0 = kin.com[0]
    joint = kin.segment_origin[0, ks]                       # (K, 3) body_pitch_k positions
    axis = kin.segment_rotation[0, ks, :, 1]                # (K, 3) their axes (+y)
    lever = front_com - joint
    torque, torque_angle = _max_gravity_torque(lever, axis, GRAVITY * front_mass, angles[-1])
    # raising the part ahead by theta turns it by -theta about the joint's axis
    turn = axis_rotations(np.repeat(axis, A, axis=0), -np.tile(angles, K)).reshape(K, A, 3, 3)
    raised = joint[:, None, :] + (turn @ lever[:, None, :, None])[..., 0]          # (K, A, 3)
    com = com0 + front_mass[:, None, None] / total * (raised - front_com[:, None, :])
    # one polygon per (case, stance pattern), the centre of mass at every angle;
    # pattern 0: every foot down
    stance = np.vstack([np.ones((1, 2 * N), bool), pose.stance.reshape(S, 2 * N)])
    codes = stance @ (1 << np.arange(2 * N, dtype=np.int64))         # one integer per pattern
    patterns = stance[np.sort(np.unique(codes, return_index=True)[1])]  # all-down stays first
    U = len(patterns)
    grounded = np.repeat(np.arange(N), 2)[None, :] >= ks[:, None]              # (K, 2N)
    mask = patterns[None, :, :] & grounded[:, None, :]                           # (K, U, 2N)
    soles = np.broadcast_to(kin.soles[0].reshape(2 * N, 3)[:, :2], (K * U, 2 * N, 2))
    margins = support_margin(soles, mask.reshape(-1, 2 * N), np.repeat(com[..., :2], U, axis=0))
    margins = margins.reshape(K, U, A).transpose(0, 2, 1)                          # (K, A, U)
    # walking: the gait's other patterns (with every foot down, as at D near 1, it is standing)
    standing = margins[:, :, 0]
    walking = margins[:, :, 1:].min(axis=2) if U > 1 else standing
    cases = []
    for c, k in enumerate(ks):
        im, iw = int(np.argmin(standing[c])), int(np.argmin(walking[c]))
        cases.append(HeadRaiseCase(
            n_lifted=int(k), joint=f"body_pitch_{k}", lifted_mass=float(front_mass[c]),
            torque=float(torque[c]), torque_angle=float(torque_angle[c]),
            torque_ratio=float(torque[c]) / design.stall_torque,
            margin=float(standing[c, im]), margin_angle=float(angles[im]),
            walking_margin=float(walking[c, iw]), walking_margin_angle=float(angles[iw]),
            liftable=bool(torque[c] <= design.stall_torque),
            stable=bool(min(standing[c, im], walking[c, iw]) > margin_tolerance)))
    return HeadRaiseAnalysis(tuple(cases), design.stall_torque, angles)


def _max_gravity_torque(lever: np.ndarray, axis: np.ndarray, weight: np.ndarray, top: float):
    """Largest gravity torque (N m) and its angle (rad) while a rigid part rotates by
    ``0 .. top`` about a horizontal ``axis`` (K, 3), raising it; ``lever`` (K, 3) runs from
    the axis to the part's CoM at angle 0, ``weight`` (K,) in N. The torque is
    ``weight * |horizontal lever|`` and the horizontal lever is ``u cos(a) - z sin(a)``
    (u: horizontal component normal to the axis, z: height), so its largest magnitude
    is at an end of the range or, inside it, at ``a = atan2(-z, u)`` (mod pi)."""
    forward = np.stack([axis[:, 1], -axis[:, 0], np.zeros(len(axis))], axis=1)  # axis x z
    forward /= np.linalg.norm(forward, axis=1, keepdims=True)
    u, z = (lever * forward).sum(axis=1), lever[:, 2]
    critical = np.mod(np.arctan2(-z, u), np.pi)
    candidates = np.stack([np.zeros_like(u), np.full_like(u, top), np.minimum(critical, top)], axis=1)
    arm = np.abs(u[:, None] * np.cos(candidates) - z[:, None] * np.sin(candidates))
    best = np.argmax(arm, axis=1)
    rows = np.arange(len(u))
    return weight * arm[rows, best], candidates[rows, best]


def climbing_bounds(design: RobotDesign, gait: GaitParameters = PAPER_GAIT, *, mu: float | None = None,
                    samples: int = 24, head_pitch: float | None = 0.0) -> ClimbingBounds:
    """The paper's bounds for ``design`` walking with ``gait`` (``mu`` overrides the design's).

    ``head_pitch`` (rad): the angle the head joint holds while every other joint follows
    the gait, as under the feedback controller, which commands the head joint itself;
    ``None`` lets the head joint follow the vertical wave too.
    """
    check_gait_fits(gait, design.limits)
    robot = model_for(design)
    pose, kin, rest = _rest_cycle(robot, gait, samples, head_pitch)
    return _bounds(robot, pose, kin, rest, design.mu if mu is None else _check_mu(mu))


def _check_mu(mu) -> float:
    from .design import _positive
    return _positive("", "mu", mu, "(dimensionless)")


def analyze(design: RobotDesign, gait: GaitParameters = PAPER_GAIT, *, mu: float | None = None,
            samples: int = 24, stance_gap_tolerance: float = 0.05, margin_tolerance: float = 1e-3,
            raise_angles: int = 7, head_pitch: float | None = 0.0) -> ClimbingReport:
    """Full report: bounds, stability over the gait cycle and the head-raise analysis.

    ``stance_gap_tolerance`` (m): a stance foot the rigid rest leaves at most this far
    above the ground still supports (see :class:`GaitStability`); ``margin_tolerance``
    (m): a margin must exceed it to count as stable; ``raise_angles``: head-raise angles sampled in [0, min(pi/2, upper limit)];
    ``head_pitch``: as in :func:`climbing_bounds`.
    """
    check_gait_fits(gait, design.limits)
    robot = model_for(design)
    mu = design.mu if mu is None else _check_mu(mu)
    pose, kin, rest = _rest_cycle(robot, gait, samples, head_pitch)
    top = min(math.pi / 2, design.limits.body_pitch[1])
    return ClimbingReport(
        design=design, gait=gait, bounds=_bounds(robot, pose, kin, rest, mu),
        stability=_stability(robot, pose, kin, rest, stance_gap_tolerance, margin_tolerance),
        head_raise=_head_raise(robot, pose, np.linspace(0.0, top, raise_angles), margin_tolerance),
        versions=_versions())


def _versions() -> dict:
    from . import __version__
    return {"climbcap": __version__, "pinocchio": pin.__version__}
