"""CasADi expressions of the robot's kinematics, from the same design as the Pinocchio model.

The pip wheel of ``pin`` has no ``pinocchio.casadi``, so the chain of
:mod:`climbcap.model` is written here as CasADi expressions of the design and gait
parameters: every length, mass and gait amplitude can be a symbol, so the optimizer and
the sensitivities differentiate through design and gait alike. ``tests/test_symbolic.py``
checks every point and the centre of mass against Pinocchio on random designs and
configurations (1e-9 relative to the robot's length).

Parameters are named by their dotted design path (``legs.length``) or gait field
(``vertical_amplitude``); :data:`PARAMETERS` lists them all, in the order of the flat
parameter vector.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .design import RobotDesign
from .gait import GaitParameters

__all__ = ["DESIGN_PARAMETERS", "GAIT_PARAMETERS", "PARAMETERS", "parameter_values",
           "with_parameters", "Chain", "chain_kinematics"]

DESIGN_PARAMETERS = (
    "body.segment_pitch", "body.length", "body.width", "body.height", "body.joint_height",
    "head.length", "head.box_length", "legs.setback", "legs.attach_height", "legs.length",
    "legs.foot_radius", "antenna.length", "masses.head", "masses.segment", "masses.leg",
    "masses.antenna", "masses.electronics", "belly_clearance", "mu", "stall_torque",
)
"""Continuous design parameters (m, kg, N m; mu dimensionless)."""
GAIT_PARAMETERS = ("vertical_amplitude", "leg_amplitude", "body_amplitude", "wave_number",
                   "duty_factor", "lift_amplitude")
"""Continuous gait parameters (rad; wave number and duty factor dimensionless)."""
PARAMETERS = DESIGN_PARAMETERS + GAIT_PARAMETERS


def _get(design: RobotDesign, gait: GaitParameters, name: str) -> float:
    if name in GAIT_PARAMETERS:
        return float(getattr(gait, name))
    obj = design
    for part in name.split("."):
        obj = getattr(obj, part)
    return float(obj)


def parameter_values(design: RobotDesign, gait: GaitParameters, names=PARAMETERS) -> np.ndarray:
    """The values of parameters ``names`` for ``design`` and ``gait``."""
    return np.array([_get(design, gait, n) for n in names])


def with_parameters(design: RobotDesign, gait: GaitParameters, values: dict[str, float]):
    """(design, gait) with the named parameters replaced (validated by the dataclasses)."""
    from .design_io import with_overrides
    gait_changes = {k: float(v) for k, v in values.items() if k in GAIT_PARAMETERS}
    design_changes = {k: float(v) for k, v in values.items() if k not in GAIT_PARAMETERS}
    if design_changes:
        design = with_overrides(design, design_changes)
    return design, dataclasses.replace(gait, **gait_changes) if gait_changes else gait


# ------------------------------------------------------------------ rotations
def _rz(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def _ry(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))


def _rx(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))


def _v(x, y, z):
    return ca.vertcat(x, y, z)


# ------------------------------------------------------------------ the chain
@dataclass
class Chain:
    """Kinematic points of one configuration, in the free-flyer (head) frame, as CasADi
    column vectors (3x1), m. Shapes mirror :class:`climbcap.sampling.KinematicSamples`."""

    soles: list          # [k][side]
    hooks: list          # [side]
    belly: list          # [k][corner]: front-left, front-right, rear-left, rear-right
    com: object
    head_axis: object
    up: object           # mean of the segments' z axes (the rest's starting "up")
    segment_rotation: list
    segment_origin: list
    bodies: list         # (segment, mass, centre) of every lumped body
    hips: list           # [k][side]

    def front_com(self):
        """(mass, centre) of everything ahead of the head joint (the head segment's parts)."""
        front = [(m, c) for k, m, c in self.bodies if k == 1]
        mass = sum((m for m, _ in front[1:]), front[0][0])
        return mass, sum((m * c for m, c in front[1:]), front[0][0] * front[0][1]) / mass

    def supports(self) -> list:
        """Candidate ground supports in the order of ``KinematicSamples.supports()``."""
        return ([s for leg in self.soles for s in leg] + [c for seg in self.belly for c in seg])


def chain_kinematics(p: dict, n_segments: int, electronics_segment: int, angles: dict) -> Chain:
    """Forward kinematics of the chain of :func:`climbcap.model.build_model`.

    ``p`` maps :data:`DESIGN_PARAMETERS` names to CasADi scalars (or floats); ``angles``
    holds ``yaw`` and ``pitch`` (N-1 each), ``shoulder`` and ``lift`` ([k][side]) and
    ``antenna`` (rad). Joint axes as in :mod:`climbcap.model`: yaw about -z, pitch about
    +y, shoulder about -z (left) / +z (right), lift about +x (left) / -x (right),
    antenna about -y.
    """
    N = n_segments
    pitch_len, blen, width, height = (p["body.segment_pitch"], p["body.length"],
                                      p["body.width"], p["body.height"])
    jh, L1, head_box = p["body.joint_height"], p["head.length"], p["head.box_length"]
    setback, attach, leg_len, foot_r = (p["legs.setback"], p["legs.attach_height"],
                                        p["legs.length"], p["legs.foot_radius"])
    box_z = -jh + height / 2
    head_box_x = L1 - head_box / 2
    hip_height = p["belly_clearance"] + attach
    droop = ca.asin((hip_height - foot_r) / leg_len)

    R = [ca.SX.eye(3) if isinstance(pitch_len, ca.SX) else ca.DM.eye(3)]
    t = [_v(0, 0, 0)]
    for k in range(2, N + 1):
        back = 0 if k == 2 else -pitch_len
        t.append(t[-1] + R[-1] @ _v(back, 0, 0))
        R.append(R[-1] @ _rz(-angles["yaw"][k - 2]) @ _ry(angles["pitch"][k - 2]))

    masses, centres, segments = [], [], []

    def body(mass, k, centre):
        masses.append(mass)
        centres.append(t[k - 1] + R[k - 1] @ centre)
        segments.append(k)

    body(p["masses.head"], 1, _v(head_box_x, 0, box_z))
    for k in range(2, N + 1):
        body(p["masses.segment"], k, _v(-pitch_len / 2, 0, box_z))
    e = electronics_segment
    body(p["masses.electronics"], e, _v(head_box_x if e == 1 else -pitch_len / 2, 0, box_z))
    Ra = _ry(-angles["antenna"])
    masses.append(p["masses.antenna"])
    centres.append(_v(L1, 0, 0) + Ra @ _v(p["antenna.length"] / 2, 0, 0))
    segments.append(1)

    soles, hooks, hips = [], [], []
    for k in range(1, N + 1):
        front = L1 if k == 1 else 0
        leg_soles, leg_hips = [], []
        for s, sign in enumerate((1.0, -1.0)):
            hip = t[k - 1] + R[k - 1] @ _v(front - setback, sign * width / 2, -jh + attach)
            leg_hips.append(hip)
            R_leg = R[k - 1] @ _rz(-sign * angles["shoulder"][k - 1][s]) @ _rx(sign * angles["lift"][k - 1][s])
            centre = _v(0, sign * leg_len * ca.cos(droop), -leg_len * ca.sin(droop))
            masses.append(p["masses.leg"])
            centres.append(hip + R_leg @ (centre / 2))
            segments.append(k)
            leg_soles.append(hip + R_leg @ (centre + _v(0, 0, -foot_r)))
            if k == 1:
                hooks.append(hip + R_leg @ (centre * (1 + foot_r / leg_len)))
        soles.append(leg_soles)
        hips.append(leg_hips)

    belly = []
    for k in range(1, N + 1):
        cx, length = (head_box_x, head_box) if k == 1 else (-pitch_len / 2, blen)
        corners = []
        for x in (cx + length / 2, cx - length / 2):
            for sign in (1.0, -1.0):
                corners.append(t[k - 1] + R[k - 1] @ _v(x, sign * width / 2, -jh))
        belly.append(corners)

    total = sum(masses[1:], masses[0])
    com = sum((m * c for m, c in zip(masses[1:], centres[1:])), masses[0] * centres[0]) / total
    up = sum((Rk[:, 2] for Rk in R[1:]), R[0][:, 2]) / N
    head_axis = R[1][:, 1]
    return Chain(soles, hooks, belly, com, head_axis, up, R, t, list(zip(segments, masses, centres)), hips)
