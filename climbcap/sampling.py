"""Pinocchio forward kinematics over many configurations, gathered into arrays.

One ``pinocchio.centerOfMass`` call per configuration (it runs the forward kinematics),
then the placements of the few joints that carry the points the bounds need (segments
and legs) are read once each and the points are formed with numpy. The named frames of
:mod:`climbcap.model` sit at exactly these offsets (tested).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .model import RobotModel

__all__ = ["KinematicSamples", "sample_kinematics"]


@dataclass(frozen=True)
class KinematicSamples:
    """Body-frame (free-flyer at identity) quantities for ``S`` configurations, m."""

    soles: np.ndarray          # (S, N, 2, 3) foot soles
    belly: np.ndarray          # (S, N, 4, 3) belly corners
    hooks: np.ndarray          # (S, 2, 3) front-foot hook points
    com: np.ndarray            # (S, 3) whole-robot centre of mass
    head_joint: np.ndarray     # (S, 3) head-joint position
    head_axis: np.ndarray      # (S, 3) unit axis of body_pitch_1 (raising the head is positive)
    segment_rotation: np.ndarray  # (S, N, 3, 3) orientation of every segment's joint frame
    segment_origin: np.ndarray    # (S, N, 3) origin of every segment's joint frame

    @property
    def segment_up(self) -> np.ndarray:
        """(S, N, 3) z axis of every segment."""
        return self.segment_rotation[..., :, 2]

    def supports(self) -> np.ndarray:
        """(S, 6N, 3) candidate ground supports: soles first, then belly corners."""
        S = len(self.com)
        return np.concatenate([self.soles.reshape(S, -1, 3), self.belly.reshape(S, -1, 3)], axis=1)


def sample_kinematics(robot: RobotModel, q: np.ndarray, *, belly: bool = True) -> KinematicSamples:
    """Forward kinematics of ``robot`` at configurations ``q`` (S, nq); ``belly=False``
    skips the belly corners (left as an empty array)."""
    model, data = robot.model, robot.data
    q = np.atleast_2d(q)
    S, N = len(q), robot.n_segments
    seg_ids = robot.segment_joint.tolist()
    lift_ids = robot.joint_lift.reshape(-1).tolist()
    ids = seg_ids + lift_ids
    placements, coms = [], []
    oMi = data.oMi
    for qs in q:
        pin.centerOfMass(model, data, qs, False)
        coms.append(data.com[0].copy())      # data.com[0] is a view into data
        placements.append([oMi[j].homogeneous for j in ids])
    H = np.array(placements)
    com = np.array(coms)
    seg = H[:, :N]
    lift = H[:, N:].reshape(S, N, 2, 4, 4)
    R_seg, t_seg = seg[..., :3, :3], seg[..., :3, 3]
    R_lift, t_lift = lift[..., :3, :3], lift[..., :3, 3]
    soles = (R_lift @ robot.sole_offset[..., None])[..., 0] + t_lift
    hooks = (R_lift[:, 0] @ robot.hook_offset[..., None])[..., 0] + t_lift[:, 0]
    corners = (robot.belly_offset @ R_seg.transpose(0, 1, 3, 2) + t_seg[:, :, None, :] if belly
               else np.zeros((S, N, 0, 3)))
    if N > 1:
        head_joint = t_seg[:, 1]
        head_axis = R_seg[:, 1, :, 1]           # body_pitch_1 axis is +y of segment 2
    else:  # pragma: no cover - designs have >= 2 segments
        head_joint, head_axis = np.zeros((S, 3)), np.tile([0.0, 1.0, 0.0], (S, 1))
    return KinematicSamples(soles, corners, hooks, com, head_joint, head_axis, R_seg, t_seg)
