"""Pinocchio model of a :class:`~climbcap.design.RobotDesign`.

Kinematic tree (free-flyer root = the head segment, frame origin at the head joint):

* body joint ``i = 1 .. N-1`` between segment ``i`` and ``i+1`` (the child is the part
  behind): ``body_yaw_i`` (axis -z, so a positive angle turns the part ahead to the left
  of the part behind) followed at the same point by ``body_pitch_i`` (axis +y, so a
  positive angle raises the part ahead: the two parts form a V);
* per segment ``k`` and side ``left``/``right`` a hip with ``shoulder_k_side`` (axis -z
  on the left, +z on the right: positive swings the foot forward) and ``lift_k_side``
  (axis +x on the left, -x on the right: positive raises the foot);
* ``antenna_pitch`` at the front of the head (axis -y: positive raises the tip).

Named frames: ``head_joint``, ``antenna_tip``, ``foot_k_side`` (the sole, on the
ground at the nominal pose), ``hook_1_side`` (distal tip of the front feet),
``belly_k_{front,rear}_{left,right}`` (bottom corners of every body box).
The free-flyer is always present: Pinocchio leaves mass fixed to the universe out of
centre-of-mass computations.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from .design import RobotDesign
from .gait import GaitPose

__all__ = ["RobotModel", "build_model", "SIDES", "ANTENNA_RADIUS"]

SIDES = ("left", "right")
_SIDE_SIGN = (1.0, -1.0)
ANTENNA_RADIUS = 0.003
"""Radius of the antenna rod, m (inertia here, collision capsule in the simulator)."""


_EYE = np.eye(3)


def _translation(x: float, y: float, z: float) -> pin.SE3:
    return pin.SE3(_EYE, np.array([x, y, z], dtype=float))


def _box_inertia(mass: float, size, center) -> pin.Inertia:
    inertia = pin.Inertia.FromBox(mass, *size)
    return pin.SE3(np.eye(3), np.asarray(center, dtype=float)).act(inertia)


def _rod_inertia(mass: float, start, end, radius: float) -> pin.Inertia:
    """A solid cylinder of ``radius`` from ``start`` to ``end`` (positive-definite inertia,
    as MuJoCo requires)."""
    start, end = np.asarray(start, float), np.asarray(end, float)
    axis = end - start
    length = float(np.linalg.norm(axis))
    u = axis / length
    axial = 0.5 * mass * radius**2
    transverse = mass * (3.0 * radius**2 + length**2) / 12.0
    rot = transverse * (np.eye(3) - np.outer(u, u)) + axial * np.outer(u, u)
    return pin.Inertia(mass, 0.5 * (start + end), rot)


def _body_frame(model: pin.Model, name: str, joint: int) -> int:
    """A BODY frame ``name`` at the origin of ``joint`` (it names the link in the URDF)."""
    return model.addBodyFrame(name, joint, pin.SE3.Identity(), 0)


@dataclass
class RobotModel:
    """A Pinocchio model with the index maps climbcap needs.

    ``q_index`` arrays give configuration-vector positions; ``joint_id`` arrays give
    Pinocchio joint ids. Shapes: body joints (N-1,), legs (N, 2) with side 0 = left.
    """

    design: RobotDesign
    model: pin.Model
    data: pin.Data
    q_yaw: np.ndarray
    q_pitch: np.ndarray
    q_shoulder: np.ndarray
    q_lift: np.ndarray
    q_antenna: int
    joint_pitch: np.ndarray
    joint_yaw: np.ndarray
    joint_shoulder: np.ndarray
    joint_lift: np.ndarray
    segment_joint: np.ndarray
    """Joint carrying each segment's body: root for the head, ``body_pitch_{k-1}`` after."""
    sole_offset: np.ndarray
    """(N, 2, 3) foot sole position in its lift-joint frame."""
    hook_offset: np.ndarray
    """(2, 3) front-foot hook point in its lift-joint frame."""
    belly_offset: np.ndarray
    """(N, 4, 3) belly corners in their segment-joint frame: front-left, front-right,
    rear-left, rear-right."""
    frame_ids: dict[str, int] = field(default_factory=dict)

    @property
    def n_segments(self) -> int:
        return self.design.n_segments

    @property
    def total_mass(self) -> float:
        return float(sum(i.mass for i in self.model.inertias))

    def neutral(self) -> np.ndarray:
        """Nominal configuration: free-flyer at identity, every joint at 0."""
        return pin.neutral(self.model)

    def configurations(self, pose: GaitPose, antenna=0.0) -> np.ndarray:
        """(S, nq) configurations for a gait pose, free-flyer at identity."""
        S = len(pose)
        q = np.zeros((S, self.model.nq))
        q[:, 6] = 1.0
        q[:, self.q_yaw] = pose.body_yaw
        q[:, self.q_pitch] = pose.body_pitch
        q[:, self.q_shoulder] = pose.shoulder
        q[:, self.q_lift] = pose.lift
        q[:, self.q_antenna] = antenna
        return q

    def frame_position(self, name: str, q: np.ndarray) -> np.ndarray:
        """World position of a named frame at configuration ``q``, m."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.model.getFrameId(name)].translation.copy()

    def frame_names(self) -> list[str]:
        return [f.name for f in self.model.frames if f.type == pin.FrameType.OP_FRAME]


def build_model(design: RobotDesign) -> RobotModel:
    """Build the Pinocchio model of ``design`` (free-flyer root at the head joint)."""
    N, b, h, lg = design.n_segments, design.body, design.head, design.legs
    m = design.masses
    model = pin.Model()
    model.name = design.name
    jh = b.joint_height
    box_z = -jh + b.height / 2.0

    root = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root")
    head_box_x = h.length - h.box_length / 2          # the head box sits against the antenna
    head_inertia = _box_inertia(m.head, (h.box_length, b.width, b.height), (head_box_x, 0, box_z))
    model.appendBodyToJoint(root, head_inertia, pin.SE3.Identity())
    _body_frame(model, "segment_1", root)
    model.addFrame(pin.Frame("head_joint", root, pin.SE3.Identity(), pin.FrameType.OP_FRAME))

    segment_joint = [root]
    yaw_ids, pitch_ids = [], []
    for k in range(2, N + 1):
        parent = segment_joint[-1]
        back = 0.0 if k == 2 else -b.segment_pitch
        yaw = model.addJoint(parent, pin.JointModelRevoluteUnaligned(0.0, 0.0, -1.0),
                             _translation(back, 0, 0), f"body_yaw_{k - 1}",
                             np.array([0.0]), np.array([0.0]),
                             np.array([design.limits.body_yaw[0]]), np.array([design.limits.body_yaw[1]]))
        _body_frame(model, f"body_yaw_link_{k - 1}", yaw)
        pitch = model.addJoint(yaw, pin.JointModelRevoluteUnaligned(0.0, 1.0, 0.0),
                               pin.SE3.Identity(), f"body_pitch_{k - 1}",
                               np.array([0.0]), np.array([0.0]),
                               np.array([design.limits.body_pitch[0]]), np.array([design.limits.body_pitch[1]]))
        model.appendBodyToJoint(pitch, _box_inertia(m.segment, (b.length, b.width, b.height),
                                                     (-b.segment_pitch / 2, 0, box_z)), pin.SE3.Identity())
        _body_frame(model, f"segment_{k}", pitch)
        yaw_ids.append(yaw)
        pitch_ids.append(pitch)
        segment_joint.append(pitch)

    # electronics box: 60 % of the body box, centred on its segment
    if m.electronics > 0.0:
        k = m.electronics_segment
        cx = head_box_x if k == 1 else -b.segment_pitch / 2
        size = (0.6 * (h.box_length if k == 1 else b.length), 0.6 * b.width, 0.6 * b.height)
        model.appendBodyToJoint(segment_joint[k - 1], _box_inertia(m.electronics, size, (cx, 0, box_z)),
                                pin.SE3.Identity())

    # antenna
    antenna = model.addJoint(root, pin.JointModelRevoluteUnaligned(0.0, -1.0, 0.0),
                             _translation(h.length, 0, 0), "antenna_pitch",
                             np.array([0.0]), np.array([0.0]),
                             np.array([design.limits.antenna[0]]), np.array([design.limits.antenna[1]]))
    La = design.antenna.length
    model.appendBodyToJoint(antenna, _rod_inertia(m.antenna, (0, 0, 0), (La, 0, 0), ANTENNA_RADIUS),
                            pin.SE3.Identity())
    _body_frame(model, "antenna_link", antenna)
    model.addFrame(pin.Frame("antenna_tip", antenna, _translation(La, 0, 0), pin.FrameType.OP_FRAME))

    # legs
    droop = design.leg_droop
    shoulder_ids = np.zeros((N, 2), int)
    lift_ids = np.zeros((N, 2), int)
    sole = np.zeros((N, 2, 3))
    hook = np.zeros((2, 3))
    for k in range(1, N + 1):
        parent = segment_joint[k - 1]
        front = h.length if k == 1 else 0.0
        for s, side in enumerate(SIDES):
            sign = _SIDE_SIGN[s]
            hip = (front - lg.setback, sign * b.width / 2, -jh + lg.attach_height)
            shoulder = model.addJoint(parent, pin.JointModelRevoluteUnaligned(0.0, 0.0, -sign),
                                      _translation(*hip), f"shoulder_{k}_{side}",
                                      np.array([0.0]), np.array([0.0]),
                                      np.array([design.limits.shoulder[0]]),
                                      np.array([design.limits.shoulder[1]]))
            _body_frame(model, f"shoulder_link_{k}_{side}", shoulder)
            lift = model.addJoint(shoulder, pin.JointModelRevoluteUnaligned(sign, 0.0, 0.0),
                                  pin.SE3.Identity(), f"lift_{k}_{side}",
                                  np.array([0.0]), np.array([0.0]),
                                  np.array([design.limits.lift[0]]), np.array([design.limits.lift[1]]))
            centre = np.array([0.0, sign * lg.length * np.cos(droop), -lg.length * np.sin(droop)])
            model.appendBodyToJoint(lift, _rod_inertia(m.leg, (0, 0, 0), centre, 0.5 * lg.foot_radius),
                                    pin.SE3.Identity())
            _body_frame(model, f"leg_{k}_{side}", lift)
            sole[k - 1, s] = centre + np.array([0, 0, -lg.foot_radius])
            model.addFrame(pin.Frame(f"foot_{k}_{side}", lift, _translation(*sole[k - 1, s]),
                                     pin.FrameType.OP_FRAME))
            if k == 1:
                hook[s] = centre * (1.0 + lg.foot_radius / lg.length)
                model.addFrame(pin.Frame(f"hook_1_{side}", lift, _translation(*hook[s]),
                                         pin.FrameType.OP_FRAME))
            shoulder_ids[k - 1, s] = shoulder
            lift_ids[k - 1, s] = lift

    # belly corners
    belly = np.zeros((N, 4, 3))
    corners = (("front", 0), ("front", 1), ("rear", 0), ("rear", 1))
    for k in range(1, N + 1):
        cx, length = (head_box_x, h.box_length) if k == 1 else (-b.segment_pitch / 2, b.length)
        for c, (end, s) in enumerate(corners):
            x = cx + length / 2 if end == "front" else cx - length / 2
            belly[k - 1, c] = (x, _SIDE_SIGN[s] * b.width / 2, -jh)
            model.addFrame(pin.Frame(f"belly_{k}_{end}_{SIDES[s]}", segment_joint[k - 1],
                                     _translation(*belly[k - 1, c]), pin.FrameType.OP_FRAME))

    def qidx(ids):
        return np.vectorize(lambda j: model.joints[int(j)].idx_q, otypes=[int])(np.asarray(ids))

    data = model.createData()
    return RobotModel(
        design=design, model=model, data=data,
        q_yaw=qidx(yaw_ids) if yaw_ids else np.zeros(0, int),
        q_pitch=qidx(pitch_ids) if pitch_ids else np.zeros(0, int),
        q_shoulder=qidx(shoulder_ids), q_lift=qidx(lift_ids),
        q_antenna=int(model.joints[antenna].idx_q),
        joint_pitch=np.asarray(pitch_ids, int), joint_yaw=np.asarray(yaw_ids, int),
        joint_shoulder=shoulder_ids, joint_lift=lift_ids,
        segment_joint=np.asarray(segment_joint, int),
        sole_offset=sole, hook_offset=hook, belly_offset=belly,
        frame_ids={f.name: i for i, f in enumerate(model.frames)},
    )
