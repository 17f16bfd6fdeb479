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
* ``solref`` time constant 0.01 s, at least twice the 2.5 ms timestep (MuJoCo's stability
  rule), damping ratio 1;
* robot geoms carry the design's mu with geom ``priority`` 1, so mu is the friction of
  every robot contact, on the ground and on obstacles alike (MuJoCo takes the
  higher-priority geom's friction; between equal priorities it takes the max). An
  obstacle's own ``friction`` governs its contacts with other obstacle pieces and the
  ground; a surface that should override the robot's mu (the metal beams of
  :class:`sim.obstacles.TwoBoxes`) has priority 2.

Every hinge has a position servo with the design's stall torque as its force limit and
its motor's back-EMF as joint damping (stall torque / ``servo_no_load_speed``: the torque
falls linearly with speed, as a DC motor's does), except the antenna: the real antenna's
tip rides on springs so that it deforms instead of jamming (paper, Fig. 3). The sim
models that with a soft, weak antenna servo (``antenna_kp``, ``antenna_torque``) and a
passive sprung slide joint along the antenna (:data:`ANTENNA_SPRING`, ``antenna_travel``,
``antenna_spring``) that lets a probe wedged between the ground and a wall be pushed back
instead of stopping the robot.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from climbcap.design import RobotDesign
from climbcap.errors import ClimbcapError
from climbcap.model import ANTENNA_RADIUS, SIDES, RobotModel, build_model

__all__ = ["ANTENNA_SPRING", "LEG_YIELD_PREFIX", "TOE_PREFIX", "TOUCH_PREFIX", "ROBOT_PRIORITY", "SimSettings", "SimModelError", "robot_spec", "scene_spec", "add_robot", "compile_model", "ROBOT_ROOT"]

ROBOT_ROOT = "segment_1"
"""Name of the robot's root (head) body."""
ANTENNA_TIP_GEOM = "antenna_tip"
"""The antenna's contact geom with ``antenna_contact="tip"``."""
ANTENNA_SPRING = "antenna_spring"
"""Passive slide joint along the antenna (sim only; 0 = fully out, as in Pinocchio)."""
LEG_YIELD_PREFIX = "leg_yield_"
"""Passive shoulder hinges of the directionally compliant legs (sim only), one per leg:
``leg_yield_<k>_<side>``; 0 = on the stop (the design's leg), negative = folded back
(see :attr:`SimSettings.leg_yield_stiffness`)."""
_LEG_YIELD_DAMPING = 0.01                # N m s/rad
TOE_PREFIX = "toe_"
"""Passive sprung toe slides (sim only), one per foot: ``toe_<k>_<side>``; 0 = the design's
foot position, positive = pushed up toward the leg."""
ROBOT_PRIORITY = 1
"""Geom priority of the robot: its friction (the design's mu) governs its contacts."""
TOUCH_PREFIX = "touch_"
"""MuJoCo touch sensors of the sensor synthesis (:mod:`sim.sensors`): ``touch_antenna``,
then ``touch_foot_<k>_<side>`` in foot order, consecutive in ``sensordata``. Each zone (a
site in sensor-only group 5) encloses its body's colliding geoms, so a sensor reads the
summed normal force of the body's contacts, what the sensor synthesis computed from the
contact list (tested equal)."""
_TOUCH_GROUP = 5


_SOLVERS = {"PGS": mujoco.mjtSolver.mjSOL_PGS, "CG": mujoco.mjtSolver.mjSOL_CG,
            "Newton": mujoco.mjtSolver.mjSOL_NEWTON}
_JACOBIANS = {"dense": mujoco.mjtJacobian.mjJAC_DENSE, "sparse": mujoco.mjtJacobian.mjJAC_SPARSE}


class SimModelError(ClimbcapError, ValueError):
    """The design, obstacle, start pose or settings cannot make a valid MuJoCo scene."""


@dataclass(frozen=True)
class SimSettings:
    """Simulation parameters (SI units)."""

    timestep: float = 0.0025
    """MuJoCo's step, s. 2.5 ms runs a trial 1.2 times faster than MuJoCo's default 2 ms;
    every count of the reproduction and of the open-loop table but one, and the preset's
    limit at mu = 0.5, came out as at 2 ms (docs/sim_model.md, "Timestep"). The contact
    time constant stays at least twice it."""
    impratio: float = 10.0
    noslip_iterations: int = 0
    sleep: bool = True
    """Let free obstacle pieces that have come to rest sleep (MuJoCo's island sleeping)
    until something touches them; the robot never sleeps. A settled pile the robot has
    not reached adds 8 us per step to the robot's 145 asleep, 147 awake (Newton, measured
    2026-12-18); once touched, the pile is awake again. Trials without free pieces are
    bit-identical either way."""
    solver: str = "auto"
    """MuJoCo constraint solver: "auto" (default), "PGS", "CG" or "Newton". "auto" takes
    PGS for the robot alone or with fixed obstacles and Newton for a scene with free
    obstacle pieces (the shifting pile, free rocks). Measured with MuJoCo 4.1 on the 15 cm
    box, with the dense Jacobian and the 2.5 ms step, PGS is 1.5 times faster (12.0 vs
    8.0 x real time over 14 cycles; with the sparse one they cost the same at 2 ms); PGS
    walks the same trajectory (tested: flat-ground displacement within 1 cm of Newton's).
    On the pile, whose stacked condim-6 pieces PGS does not converge on within its 100
    iterations, Newton needs 3 to 5 and runs the trial 3.9 times faster
    (``python benchmarks/bench_solver.py``)."""
    jacobian: str = "auto"
    """Constraint Jacobian storage: "auto" (default), "dense" or "sparse". "auto" takes
    dense where "auto" takes PGS (MuJoCo's own rule switches at nv 60, and the robot has
    nv 66) and sparse where obstacle pieces are free (each adds 6 dof). Dense runs the
    robot's step 11 % faster (109 vs 123 us on the 15 cm box, 6 cycles, 2026-12-18) and
    35 % slower on the pile's 192 dof; the two differ only by rounding (1e-13 m after
    18 s of the same trial)."""
    solref_timeconst: float = 0.01
    kp: float = 20.0
    """Servo stiffness, N m / rad."""
    kv: float = 0.2
    """Servo damping, N m s / rad."""
    armature: float = 0.002
    """Reflected rotor inertia per joint, kg m^2."""
    damping: float = 0.02
    """Passive joint damping, N m s / rad."""
    servo_no_load_speed: float = 5.97
    """No-load speed of the body and leg servos, rad/s (the 2XL430-W250's 57 rpm at the
    11.1 V of the design's 1.4 N m stall torque). Each of those joints gets the motor's
    back-EMF as a passive damping of stall torque / no-load speed (0.23 N m s/rad), so a
    servo driving at its force limit loses torque linearly with speed, to none at this
    speed: the DC motor's torque-speed line. ``inf``: servos without a speed limit (the
    model until 2026-12-19, which climbed the 24.6 cm bundled cylinders in 3 of 40 draws
    instead of 20; docs/sim_model.md, "The servos' speed"). The antenna's servo is not
    one of them: its probe swings at up to 7 rad/s."""
    antenna_radius: float = ANTENNA_RADIUS
    antenna_tip_radius: float = 0.015
    """Radius of the antenna's tip sphere, m (with ``antenna_contact="tip"``, the part
    that touches the world)."""
    antenna_kp: float = 20.0
    """Antenna servo stiffness, N m / rad: the antenna is compliant (the paper's springs)."""
    antenna_torque: float = 0.3
    """Antenna servo torque limit, N m: at most about 3 N at the 10 cm tip, so a probe
    that meets a wall is pushed aside instead of holding the robot back."""
    toe_travel: float = 0.015
    """Half-range of each foot's sprung toe slide, m (the paper's toe "has a slight range
    of linear motion"); it lets all stance feet of the rigid body share the load."""
    toe_stiffness: float = 1500.0
    """Toe spring stiffness, N/m. With the default gait, under the feedback controller on
    flat ground, toes of 2000 N/m (the value until 2026-12-18) let a segment's duty factor
    dip below the 0.2 floating threshold; the pitch-down then bends the joint ahead of it,
    which lifts it further, and the head joint stays pitched down 49 to 65 % of the time.
    1500 N/m is the stiffest value that ends that (20 seeds, 20 cycles: every duty factor
    of segments 2 to 5 at 0.20 or more). Softer toes keep more feet down but cost the open
    loop its 10 cm climb with the 2 pi/9 wave (0 / 8 at 1250 and 1000 N/m), and much softer
    ones (400 N/m) let a segment sag and tilt under the head-raise torque, which biases the
    antenna estimate (it assumes segment 2 level). docs/sim_model.md, "The toe stiffness"."""
    toe_damping: float = 10.0
    """Toe damping, N s/m."""
    toe_mass_fraction: float = 0.1
    """Share of each leg's mass carried by its toe (the foot sphere)."""
    antenna_contact: str = "tip"
    """Which part of the antenna touches the world: "tip" (a sphere at the tip; the shaft
    is visual only) or "shaft" (the whole capsule)."""
    antenna_fold: float = 2.8
    """Upper end of the sim antenna hinge's range, rad (above the design's limit, which
    still bounds its commands): a probe pushed up and back by an edge folds over the head
    instead of bracing the robot against the edge at its joint stop."""
    antenna_travel: float = 0.9
    """How far the sprung antenna can be pushed back along its axis, as a fraction of its
    length (0.9: nearly all the way into the head, so it cannot brace the robot)."""
    antenna_spring: float = 10.0
    """Stiffness of the antenna's axial spring, N/m."""
    antenna_preload: float = 3.0
    """Axial force at which the antenna starts to give, N: above what probing the ground
    with ``antenna_torque`` presses along it (so probe angles stay true), below the
    robot's thrust (so a wedged probe cannot stop the robot)."""
    ground_friction: float = 1.0
    leg_yield_stiffness: float = 0.2
    """Directionally compliant legs (the paper, section IV-A, after Ozkan-Aydin et al.
    2020): each shoulder has a passive hinge that lets the leg fold backward, toward the
    tail, against a preloaded spring of this stiffness, N m/rad, while a stop keeps it
    rigid the other way. In stance the ground pushes the foot forward, onto the stop, so
    the leg drives as a rigid one; a foot that meets a wall in swing folds back instead of
    bracing the robot against it. 0: rigid legs. With rigid legs the front feet press
    on the face of a 15 cm box with up to 7 N once the head is on top, and the robot
    climbs it in 0 to 3 of 10 seeds; with these, 10 of 10."""
    leg_yield_preload: float = 0.05
    """Torque at which a leg starts to fold back, N m (0.6 N at the preset's 8 cm foot)."""
    leg_yield_range: float = 1.0
    """How far a leg can fold back, rad."""

    def __post_init__(self):
        for name in ("timestep", "impratio", "solref_timeconst", "kp", "antenna_radius", "antenna_tip_radius", "antenna_kp",
                     "antenna_torque", "antenna_fold", "antenna_travel", "antenna_spring", "antenna_preload", "ground_friction",
                     "toe_travel", "toe_stiffness"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise SimModelError(f"settings.{name} must be > 0, got {value}")
        if self.solver not in _SOLVERS and self.solver != "auto":
            raise SimModelError(f"settings.solver must be auto or one of {', '.join(_SOLVERS)}, "
                                f"got {self.solver!r}")
        if self.jacobian not in _JACOBIANS and self.jacobian != "auto":
            raise SimModelError(f"settings.jacobian must be auto or one of {', '.join(_JACOBIANS)}, "
                                f"got {self.jacobian!r}")
        if self.antenna_contact not in ("tip", "shaft"):
            raise SimModelError(f"settings.antenna_contact must be 'tip' or 'shaft', got {self.antenna_contact!r}")
        if not 0.0 < self.toe_mass_fraction < 1.0:
            raise SimModelError(f"settings.toe_mass_fraction must be in (0, 1), got {self.toe_mass_fraction}")
        for name in ("kv", "armature", "damping", "toe_damping", "leg_yield_stiffness"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise SimModelError(f"settings.{name} must be >= 0, got {value}")
        if not (self.servo_no_load_speed > 0):          # NaN fails too; inf is allowed
            raise SimModelError(f"settings.servo_no_load_speed must be > 0 rad/s (inf: no speed limit), "
                                f"got {self.servo_no_load_speed}")
        if not self.antenna_travel < 1.0:
            raise SimModelError(f"settings.antenna_travel must be < 1 (a fraction of the antenna "
                                f"length), got {self.antenna_travel}")
        if self.leg_yield_stiffness > 0:
            for name in ("leg_yield_preload", "leg_yield_range"):
                value = getattr(self, name)
                if not (np.isfinite(value) and value > 0):
                    raise SimModelError(f"settings.{name} must be > 0, got {value}")
        if self.solref_timeconst < 2 * self.timestep:
            raise SimModelError(f"settings.solref_timeconst must be >= 2 x timestep "
                                f"({2 * self.timestep:g} s), got {self.solref_timeconst:g}")


def _servo_back_emf(stall_torque: float, settings: SimSettings) -> float:
    """The back-EMF damping of a servo of ``stall_torque`` (N m), N m s/rad: the slope of
    its torque-speed line, stall torque / :attr:`SimSettings.servo_no_load_speed`."""
    return stall_torque / settings.servo_no_load_speed


def _defaults(spec: mujoco.MjSpec, design: RobotDesign, settings: SimSettings) -> dict:
    robot = spec.add_default("robot", spec.default)
    robot.geom.contype, robot.geom.conaffinity, robot.geom.condim = 2, 1, 3
    robot.geom.friction = [design.mu, 0.005, 0.0001]
    robot.geom.priority = ROBOT_PRIORITY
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


def _add_hinge(body, spec, robot: RobotModel, joint_id: int, settings: SimSettings, classes,
               kp: float | None = None, torque: float | None = None, upper: float | None = None) -> None:
    """A hinge with its position servo; ``upper`` widens the joint's range (not the servo's).
    A servo of the design's stall torque (``torque`` None) also gets its motor's back-EMF
    damping (:attr:`SimSettings.servo_no_load_speed`)."""
    model = robot.model
    name = model.names[joint_id]
    q = model.joints[joint_id].idx_q
    lo, hi = float(model.lowerPositionLimit[q]), float(model.upperPositionLimit[q])
    joint = body.add_joint(default=classes["robot"], name=name, type=mujoco.mjtJoint.mjJNT_HINGE,
                           axis=_axis(model, joint_id), range=[lo, max(hi, upper or hi)],
                           limited=mujoco.mjtLimited.mjLIMITED_TRUE)
    if torque is None:
        joint.damping = [settings.damping + _servo_back_emf(robot.design.stall_torque, settings), 0.0, 0.0]
    act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.set_to_position(kp=settings.kp if kp is None else kp, kv=settings.kv)
    act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    act.ctrlrange = [lo, hi]
    act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    limit = robot.design.stall_torque if torque is None else torque
    act.forcerange = [-limit, limit]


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
    root.sleep = mujoco.mjtSleepPolicy.mjSLEEP_NEVER        # its servos hold it "at rest" too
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
    _add_hinge(ant, spec, robot, ant_id, settings, classes, kp=settings.antenna_kp,
               torque=settings.antenna_torque, upper=settings.antenna_fold)
    ant.add_joint(default=classes["robot"], name=ANTENNA_SPRING, type=mujoco.mjtJoint.mjJNT_SLIDE,
                  axis=[1.0, 0.0, 0.0], range=[-settings.antenna_travel * design.antenna.length, 0.0],
                  limited=mujoco.mjtLimited.mjLIMITED_TRUE, stiffness=[settings.antenna_spring, 0.0, 0.0],
                  springref=settings.antenna_preload / settings.antenna_spring, damping=[2.0, 0.0, 0.0])
    _add_inertial(ant, model.inertias[ant_id])
    shaft = ant.add_geom(default=classes["antenna"], name="antenna", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                         fromto=[0, 0, 0, design.antenna.length, 0, 0], size=[settings.antenna_radius, 0, 0])
    if settings.antenna_contact == "tip":
        shaft.contype = shaft.conaffinity = 0
        ant.add_geom(default=classes["antenna"], name=ANTENNA_TIP_GEOM, type=mujoco.mjtGeom.mjGEOM_SPHERE,
                     pos=[design.antenna.length, 0, 0], size=[settings.antenna_tip_radius, 0, 0])
    bodies[ant_id] = ant
    _add_touch(spec, ant, "antenna", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
               fromto=[0, 0, 0, design.antenna.length, 0, 0],
               size=[max(4.0 * settings.antenna_radius, 2.0 * settings.antenna_tip_radius), 0, 0])
    # legs, each with a sprung toe (TOE_JOINTS); the springs are preloaded so that, with
    # half the feet in stance, the robot stands at its design height
    droop = design.leg_droop
    toes = {}
    toe_preload = min(design.total_mass * 9.81 / design.n_segments / settings.toe_stiffness,
                      settings.toe_travel)
    for k in range(1, design.n_segments + 1):
        segment = bodies[int(robot.segment_joint[k - 1])]
        for s, side in enumerate(SIDES):
            sh_id, lift_id = int(robot.joint_shoulder[k - 1, s]), int(robot.joint_lift[k - 1, s])
            place = model.jointPlacements[sh_id]
            leg = segment.add_body(name=f"leg_{k}_{side}", pos=place.translation, quat=_quat(place.rotation))
            _add_hinge(leg, spec, robot, sh_id, settings, classes)
            if settings.leg_yield_stiffness > 0:       # folds back (-), stops forward (0)
                leg.add_joint(default=classes["robot"], name=f"{LEG_YIELD_PREFIX}{k}_{side}",
                              type=mujoco.mjtJoint.mjJNT_HINGE, axis=_axis(model, sh_id),
                              range=[-settings.leg_yield_range, 0.0], limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                              stiffness=[settings.leg_yield_stiffness, 0, 0],
                              springref=settings.leg_yield_preload / settings.leg_yield_stiffness,
                              damping=[_LEG_YIELD_DAMPING, 0, 0])
            _add_hinge(leg, spec, robot, lift_id, settings, classes)
            sign = 1.0 if s == 0 else -1.0
            centre = np.array([0.0, sign * lg.length * np.cos(droop), -lg.length * np.sin(droop)])
            leg_inertia, toe_inertia = _split_toe(model.inertias[lift_id], centre, lg.foot_radius,
                                                  settings.toe_mass_fraction)
            _add_inertial(leg, leg_inertia)
            leg.add_geom(default=classes["leg"], name=f"leg_{k}_{side}", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                         fromto=[0, 0, 0, *centre], size=[0.4 * lg.foot_radius, 0, 0])
            toe = leg.add_body(name=f"toe_{k}_{side}")
            toe.add_joint(default=classes["robot"], name=f"toe_{k}_{side}", type=mujoco.mjtJoint.mjJNT_SLIDE,
                          axis=[0.0, 0.0, 1.0], range=[-settings.toe_travel, settings.toe_travel],
                          limited=mujoco.mjtLimited.mjLIMITED_TRUE, stiffness=[settings.toe_stiffness, 0, 0],
                          springref=-toe_preload, damping=[settings.toe_damping, 0.0, 0.0])
            _add_inertial(toe, toe_inertia)
            toe.add_geom(default=classes["foot"], name=f"foot_{k}_{side}", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                         pos=centre, size=[lg.foot_radius, 0, 0])
            _add_touch(spec, toe, f"foot_{k}_{side}", type=mujoco.mjtGeom.mjGEOM_SPHERE, pos=centre,
                       size=[2.0 * lg.foot_radius, 0, 0])
            bodies[lift_id] = leg
            toes[f"foot_{k}_{side}"] = toe
    # named frames as sites
    for frame in model.frames:
        if frame.type != pin.FrameType.OP_FRAME:
            continue
        body = toes.get(frame.name) or bodies[int(frame.parentJoint)]
        body.add_site(name=frame.name, pos=np.asarray(frame.placement.translation, float),
                      quat=_quat(frame.placement.rotation), size=[0.004, 0, 0])
    return root


def _add_touch(spec: mujoco.MjSpec, body: mujoco.MjsBody, name: str, **zone) -> None:
    """A touch sensor ``TOUCH_PREFIX + name`` on a zone site of ``body`` (see TOUCH_PREFIX)."""
    body.add_site(name=TOUCH_PREFIX + name, group=_TOUCH_GROUP, rgba=[0, 0, 0, 0], **zone)
    spec.add_sensor(name=TOUCH_PREFIX + name, type=mujoco.mjtSensor.mjSENS_TOUCH,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname=TOUCH_PREFIX + name)


def _split_toe(leg: pin.Inertia, centre, radius: float, fraction: float):
    """(leg without its toe, toe): a solid-sphere toe of ``fraction`` of the leg's mass at
    ``centre``; the two sum exactly to ``leg`` (dynamic parameters are linear in mass)."""
    m = fraction * float(leg.mass)
    toe = pin.Inertia(m, np.asarray(centre, float), np.eye(3) * 0.4 * m * radius ** 2)
    rest = pin.Inertia.FromDynamicParameters(leg.toDynamicParameters() - toe.toDynamicParameters())
    return rest, toe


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
    spec.option.solver = _SOLVERS["PGS" if settings.solver == "auto" else settings.solver]
    spec.option.jacobian = _JACOBIANS["dense" if settings.jacobian == "auto" else settings.jacobian]
    if settings.sleep:
        spec.option.enableflags |= int(mujoco.mjtEnableBit.mjENBL_SLEEP)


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
        if _has_free_bodies(spec):      # "auto" choices for free obstacle pieces
            if settings.solver == "auto":
                spec.option.solver = _SOLVERS["Newton"]
            if settings.jacobian == "auto":
                spec.option.jacobian = _JACOBIANS["sparse"]
    add_robot(spec, design, settings, position=start, yaw=yaw)
    return spec, info


def _has_free_bodies(spec: mujoco.MjSpec) -> bool:
    return any(j.type == mujoco.mjtJoint.mjJNT_FREE for j in spec.joints)


def compile_model(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """Compile ``spec``; MuJoCo's compiler errors become :class:`SimModelError` naming the
    model and the element."""
    try:
        return spec.compile()
    except ValueError as exc:
        message = " ".join(str(exc).split())
        raise SimModelError(f"MuJoCo cannot compile model {spec.modelname!r}: {message}") from None
