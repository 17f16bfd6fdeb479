"""MuJoCo model of a :class:`~climbcap.design.RobotDesign`, built with ``mujoco.MjSpec``.

The bodies, joint placements, axes, limits and inertias are read from the design's
Pinocchio model (:func:`climbcap.model.build_model`), so the two models agree by
construction (tested: total mass, centre of mass and every named frame on random
configurations). MuJoCo allows several joints in one body, so each pair of joints that
Pinocchio chains through a massless link (body yaw + pitch, shoulder + lift) is one
MuJoCo body here; the joint and site names are Pinocchio's joint and frame names.

Collision geometry comes from the design: a box per segment, a capsule and a sphere
(the foot) per leg, a capsule for the antenna. Default classes ``robot`` (the contact
filter), ``segment``, ``leg``, ``foot`` and ``antenna``. Robot geoms have contype 2 and
conaffinity 1: they touch the world (contype 1) but not each other.

Contact settings, for a robot that pushes its feet and belly on edges:

* elliptic friction cones with ``impratio`` 10, so friction is not traded for
  penetration and feet do not creep off an edge (MuJoCo's soft pyramidal default lets
  them slide under sustained tangential load);
* ``solref`` time constant 0.01 s, at least twice the 2 ms timestep (MuJoCo's stability
  rule), damping ratio 1;
* foot friction is the design's mu (MuJoCo combines friction of a geom pair with max).

Every hinge has a position servo with the design's stall torque as its force limit.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from climbcap.design import RobotDesign
from climbcap.model import ANTENNA_RADIUS, SIDES, RobotModel, build_model

__all__ = ["SimSettings", "SimModelError", "robot_spec", "scene_spec", "add_robot", "compile_model", "ROBOT_ROOT"]

ROBOT_ROOT = "segment_1"
"""Name of the robot's root (head) body."""


class SimModelError(ValueError):
    """The design or settings cannot make a valid MuJoCo model."""


@dataclass(frozen=True)
class SimSettings:
    """Simulation parameters (SI units)."""

    timestep: float = 0.002
    impratio: float = 10.0
    noslip_iterations: int = 0
    solref_timeconst: float = 0.01
    kp: float = 20.0
    """Servo stiffness, N m / rad."""
    kv: float = 0.2
    """Servo damping, N m s / rad."""
    armature: float = 0.002
    """Reflected rotor inertia per joint, kg m^2."""
    damping: float = 0.02
    """Passive joint damping, N m s / rad."""
    antenna_radius: float = ANTENNA_RADIUS
    ground_friction: float = 1.0

    def __post_init__(self):
        for name in ("timestep", "impratio", "solref_timeconst", "kp", "antenna_radius", "ground_friction"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise SimModelError(f"settings.{name} must be > 0, got {value}")
        for name in ("kv", "armature", "damping"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise SimModelError(f"settings.{name} must be >= 0, got {value}")
        if self.solref_timeconst < 2 * self.timestep:
            raise SimModelError(f"settings.solref_timeconst must be >= 2 x timestep "
                                f"({2 * self.timestep:g} s), got {self.solref_timeconst:g}")


def _defaults(spec: mujoco.MjSpec, design: RobotDesign, settings: SimSettings) -> dict:
    robot = spec.add_default("robot", spec.default)
    robot.geom.contype, robot.geom.conaffinity, robot.geom.condim = 2, 1, 3
    robot.geom.friction = [design.mu, 0.005, 0.0001]
    robot.geom.solref = [settings.solref_timeconst, 1.0]
    robot.joint.armature = settings.armature
    robot.joint.damping = [settings.damping, 0.0, 0.0]     # MuJoCo 4: polynomial coefficients
    classes = {"robot": robot}
    for name, rgba in (("segment", [0.25, 0.4, 0.7, 1]), ("leg", [0.2, 0.2, 0.2, 1]),
                       ("foot", [0.1, 0.6, 0.3, 1]), ("antenna", [0.8, 0.3, 0.2, 1])):
        d = spec.add_default(name, robot)
        d.geom.rgba = rgba
        classes[name] = d
    return classes


def _add_inertial(body: mujoco.MjsBody, inertia) -> None:
    body.explicitinertial = True
    body.mass = float(inertia.mass)
    body.ipos = np.asarray(inertia.lever, float)
    I = np.asarray(inertia.inertia, float)
    body.fullinertia = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]


def _axis(model, joint_id: int) -> np.ndarray:
    return np.asarray(model.joints[joint_id].extract().axis, float)


def _add_hinge(body, spec, robot: RobotModel, joint_id: int, settings: SimSettings, classes) -> None:
    model = robot.model
    name = model.names[joint_id]
    q = model.joints[joint_id].idx_q
    lo, hi = float(model.lowerPositionLimit[q]), float(model.upperPositionLimit[q])
    body.add_joint(default=classes["robot"], name=name, type=mujoco.mjtJoint.mjJNT_HINGE,
                   axis=_axis(model, joint_id), range=[lo, hi], limited=mujoco.mjtLimited.mjLIMITED_TRUE)
    act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.set_to_position(kp=settings.kp, kv=settings.kv)
    act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    act.ctrlrange = [lo, hi]
    act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    act.forcerange = [-robot.design.stall_torque, robot.design.stall_torque]


def add_robot(spec: mujoco.MjSpec, design: RobotDesign, settings: SimSettings = SimSettings(),
              position=(0.0, 0.0, None), yaw: float = 0.0) -> mujoco.MjsBody:
    """Add the robot to ``spec.worldbody``; its head joint at ``position`` (z default:
    standing on the ground), heading ``yaw`` rad. Returns the root body."""
    robot = build_model(design)
    model = robot.model
    classes = _defaults(spec, design, settings)
    b, h, lg = design.body, design.head, design.legs
    box_z = -b.joint_height + b.height / 2.0
    x, y, z = position
    z = design.head_joint_height if z is None else z
    root = spec.worldbody.add_body(name=ROBOT_ROOT, pos=[x, y, z],
                                   quat=[np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
    root.add_freejoint(name="root")
    bodies = {int(robot.segment_joint[0]): root}
    _add_inertial(root, model.inertias[int(robot.segment_joint[0])])
    root.add_geom(default=classes["segment"], name="segment_1_box", type=mujoco.mjtGeom.mjGEOM_BOX,
                  size=[h.box_length / 2, b.width / 2, b.height / 2],
                  pos=[h.length - h.box_length / 2, 0.0, box_z])
    parent = root
    for k in range(2, design.n_segments + 1):
        yaw_id, pitch_id = int(robot.joint_yaw[k - 2]), int(robot.joint_pitch[k - 2])
        place = model.jointPlacements[yaw_id]
        seg = parent.add_body(name=f"segment_{k}", pos=place.translation,
                              quat=_quat(place.rotation))
        _add_hinge(seg, spec, robot, yaw_id, settings, classes)
        _add_hinge(seg, spec, robot, pitch_id, settings, classes)
        _add_inertial(seg, model.inertias[pitch_id])
        seg.add_geom(default=classes["segment"], name=f"segment_{k}_box", type=mujoco.mjtGeom.mjGEOM_BOX,
                     size=[b.length / 2, b.width / 2, b.height / 2], pos=[-b.segment_pitch / 2, 0.0, box_z])
        bodies[pitch_id] = seg
        parent = seg
    # antenna
    ant_id = int(model.getJointId("antenna_pitch"))
    place = model.jointPlacements[ant_id]
    ant = root.add_body(name="antenna", pos=place.translation, quat=_quat(place.rotation))
    _add_hinge(ant, spec, robot, ant_id, settings, classes)
    _add_inertial(ant, model.inertias[ant_id])
    ant.add_geom(default=classes["antenna"], name="antenna", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                 fromto=[0, 0, 0, design.antenna.length, 0, 0], size=[settings.antenna_radius, 0, 0])
    bodies[ant_id] = ant
    # legs
    droop = design.leg_droop
    for k in range(1, design.n_segments + 1):
        segment = bodies[int(robot.segment_joint[k - 1])]
        for s, side in enumerate(SIDES):
            sh_id, lift_id = int(robot.joint_shoulder[k - 1, s]), int(robot.joint_lift[k - 1, s])
            place = model.jointPlacements[sh_id]
            leg = segment.add_body(name=f"leg_{k}_{side}", pos=place.translation, quat=_quat(place.rotation))
            _add_hinge(leg, spec, robot, sh_id, settings, classes)
            _add_hinge(leg, spec, robot, lift_id, settings, classes)
            _add_inertial(leg, model.inertias[lift_id])
            sign = 1.0 if s == 0 else -1.0
            centre = [0.0, sign * lg.length * np.cos(droop), -lg.length * np.sin(droop)]
            leg.add_geom(default=classes["leg"], name=f"leg_{k}_{side}", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                         fromto=[0, 0, 0, *centre], size=[0.4 * lg.foot_radius, 0, 0])
            leg.add_geom(default=classes["foot"], name=f"foot_{k}_{side}", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                         pos=centre, size=[lg.foot_radius, 0, 0])
            bodies[lift_id] = leg
    # named frames as sites
    for frame in model.frames:
        if frame.type != pin.FrameType.OP_FRAME:
            continue
        body = bodies[int(frame.parentJoint)]
        body.add_site(name=frame.name, pos=np.asarray(frame.placement.translation, float),
                      quat=_quat(frame.placement.rotation), size=[0.004, 0, 0])
    return root


def _quat(R: np.ndarray) -> list[float]:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.asarray(R, float).reshape(-1))
    return q.tolist()


def _options(spec: mujoco.MjSpec, settings: SimSettings) -> None:
    spec.compiler.degree = False
    spec.option.timestep = settings.timestep
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = settings.impratio
    spec.option.noslip_iterations = settings.noslip_iterations


def robot_spec(design: RobotDesign, settings: SimSettings = SimSettings()) -> mujoco.MjSpec:
    """The robot alone (no ground), standing at the origin."""
    spec = mujoco.MjSpec()
    spec.modelname = design.name
    _options(spec, settings)
    add_robot(spec, design, settings)
    return spec


def scene_spec(design: RobotDesign, settings: SimSettings = SimSettings(), *, obstacle=None,
               obstacle_x: float = 0.0, start=(0.0, 0.0, None), yaw: float = 0.0, rng=None):
    """Ground plane, lights, the robot, and optionally an obstacle (a :mod:`sim.obstacles`
    object, resolved with ``rng``) whose near face is at ``obstacle_x``.

    Returns ``(spec, info)`` with ``info`` the obstacle's placement (None without one).
    """
    spec = mujoco.MjSpec()
    spec.modelname = f"{design.name}_scene"
    _options(spec, settings)
    spec.worldbody.add_light(name="sun", pos=[0, 0, 3], dir=[0, 0, -1],
                             type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    spec.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[20, 20, 0.1],
                            friction=[settings.ground_friction, 0.005, 0.0001],
                            solref=[settings.solref_timeconst, 1.0], rgba=[0.6, 0.6, 0.55, 1])
    info = None
    if obstacle is not None:
        resolved = obstacle.resolve(rng) if hasattr(obstacle, "resolve") else obstacle
        info = resolved.add_to(spec, obstacle_x)
    add_robot(spec, design, settings, position=start, yaw=yaw)
    return spec, info


def compile_model(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """Compile ``spec``; MuJoCo's compiler errors become :class:`SimModelError` naming the
    model and the element."""
    try:
        return spec.compile()
    except ValueError as exc:
        message = " ".join(str(exc).split())
        raise SimModelError(f"MuJoCo cannot compile model {spec.modelname!r}: {message}") from None
