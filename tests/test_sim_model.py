"""The MuJoCo model agrees with the Pinocchio model and is healthy (MuJoCo Menagerie style)."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from climbcap.model import build_model
from sim.mjcf import LEG_YIELD_PREFIX, ROBOT_ROOT, SimModelError, SimSettings, compile_model, robot_spec, scene_spec
from strategies import designs


def _configurations(robot, mj, draw):
    """A Pinocchio q and the same configuration as MuJoCo qpos."""
    model = robot.model
    q = pin.neutral(model)
    pos = [draw(st.floats(-1, 1)) for _ in range(3)]
    quat = np.array([draw(st.floats(-1, 1)) for _ in range(4)])
    quat = quat / np.linalg.norm(quat) if np.linalg.norm(quat) > 1e-3 else np.array([0, 0, 0, 1.0])
    q[:3], q[3:7] = pos, quat                                   # Pinocchio: x y z w
    qpos = np.zeros(mj.nq)
    qpos[:3], qpos[3:7] = pos, [quat[3], quat[0], quat[1], quat[2]]   # MuJoCo: w x y z
    for j in range(2, model.njoints):
        idx = model.joints[j].idx_q
        value = draw(st.floats(float(model.lowerPositionLimit[idx]), float(model.upperPositionLimit[idx])))
        q[idx] = value
        qpos[mj.jnt_qposadr[mj.joint(model.names[j]).id]] = value
    return q, qpos


@settings(max_examples=50)
@given(designs(), st.data())
def test_mujoco_matches_pinocchio(design, data):
    robot = build_model(design)
    mj = robot_spec(design).compile()
    d = mujoco.MjData(mj)
    scale = design.body.segment_pitch * design.n_segments
    assert mj.body_mass.sum() == pytest.approx(robot.total_mass, rel=1e-9)
    for _ in range(3):
        q, qpos = _configurations(robot, mj, data.draw)
        d.qpos[:] = qpos
        mujoco.mj_forward(mj, d)
        pin.framesForwardKinematics(robot.model, robot.data, q)
        com = pin.centerOfMass(robot.model, robot.data, q)
        assert np.allclose(d.subtree_com[mj.body(ROBOT_ROOT).id], com, atol=1e-6 * scale)
        for name in robot.frame_names():
            expected = robot.data.oMf[robot.model.getFrameId(name)].translation
            assert np.allclose(d.site(name).xpos, expected, atol=1e-6 * scale), name


def _warnings(data):
    return {mujoco.mjtWarning(i).name: w.number for i, w in enumerate(data.warning) if w.number}


@pytest.mark.parametrize("n_segments", [4, 5, 8])
def test_robot_and_scene_compile_step_and_raise_no_warning(paper, n_segments):
    import dataclasses
    design = dataclasses.replace(paper, n_segments=n_segments)
    assert robot_spec(design).compile().nu == len(build_model(design).model.names) - 2
    spec, _ = scene_spec(design)
    model = spec.compile()
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)                      # deterministic pseudo-random control
    lo, hi = model.actuator_ctrlrange.T
    steps = int(2.0 / model.opt.timestep)
    for i in range(steps):
        if i % 25 == 0:
            data.ctrl[:] = lo + (hi - lo) * (0.5 + 0.3 * (rng.random(model.nu) - 0.5))
        mujoco.mj_step(model, data)
    assert not _warnings(data)
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    assert data.qpos[2] > -0.05                          # did not fall through the ground


def test_robot_stands_on_its_feet(paper):
    spec, _ = scene_spec(paper)
    model = spec.compile()
    data = mujoco.MjData(model)
    data.ctrl[:] = 0.0
    mujoco.mj_step(model, data, nstep=int(1.0 / model.opt.timestep))
    assert data.qpos[2] == pytest.approx(paper.head_joint_height, abs=0.005)
    feet = [model.geom(f"foot_{k}_{s}").id for k in range(1, paper.n_segments + 1) for s in ("left", "right")]
    soles = data.geom_xpos[feet, 2] - model.geom_size[feet, 0]
    assert np.all(soles < 0.0005), soles          # every foot on the ground (within 0.5 mm)
    touching = {int(g) for c in data.contact[:data.ncon] for g in (c.geom1, c.geom2) if int(g) in feet}
    assert len(touching) >= len(feet) - 2         # ... and all but at most one pair in contact


def _push_foot(design, force_x: float) -> float:
    """Angle of the head's left leg-yield hinge (rad) after its foot is pushed along x
    with ``force_x`` N for 0.5 s, servos holding zero, no gravity."""
    model = robot_spec(design).compile()
    model.opt.gravity[:] = 0.0
    data = mujoco.MjData(model)
    data.xfrc_applied[model.body("toe_1_left").id, 0] = force_x
    mujoco.mj_step(model, data, nstep=int(0.5 / model.opt.timestep))
    return float(data.qpos[model.jnt_qposadr[model.joint(f"{LEG_YIELD_PREFIX}1_left").id]])


def test_legs_fold_back_and_are_rigid_forward(paper):
    """Directionally compliant legs: a foot pushed back (as by a wall met in swing) folds
    the leg back once the push exceeds the preload; pushed forward (as by the ground in
    stance) the leg stays on its stop; rigid legs have no such hinge."""
    folds = [_push_foot(paper, -f) for f in (2.0, 3.0, 5.0)]
    assert folds[0] < -0.1 and folds[0] > folds[1] > folds[2]      # harder push, further back
    assert abs(_push_foot(paper, -0.6)) < 0.01      # below the preload (0.05 N m): no fold
    assert abs(_push_foot(paper, +5.0)) < 0.01      # forward: on the stop
    rigid = robot_spec(paper, SimSettings(leg_yield_stiffness=0.0)).compile()
    assert not any(rigid.joint(j).name.startswith(LEG_YIELD_PREFIX) for j in range(rigid.njnt))


def _peak_servo_speed(design, settings, joint="body_pitch_1") -> float:
    """Peak speed, rad/s, of ``joint`` in the floating robot (no gravity, no ground) over
    0.5 s of a command across its whole range."""
    model = robot_spec(design, settings).compile()
    model.opt.gravity[:] = 0.0
    data = mujoco.MjData(model)
    actuator, dof = model.actuator(joint).id, model.jnt_dofadr[model.joint(joint).id]
    data.ctrl[actuator] = model.actuator_ctrlrange[actuator, 1]
    peak = 0.0
    for _ in range(int(0.5 / model.opt.timestep)):
        mujoco.mj_step(model, data)
        peak = max(peak, abs(float(data.qvel[dof])))
    return peak


@pytest.mark.parametrize("joint", ["body_pitch_1", "lift_3_left"])
def test_a_servo_at_its_force_limit_runs_no_faster_than_its_no_load_speed(paper, joint):
    """The servos' back-EMF (stall torque / no-load speed as joint damping): driven across
    its range, a servo's speed stays under its no-load speed (the 2XL430's 57 rpm) and
    moves with it; without it the same servo runs more than twice as fast."""
    limited = _peak_servo_speed(paper, SimSettings(), joint)
    assert 0.5 * SimSettings().servo_no_load_speed < limited < SimSettings().servo_no_load_speed
    slower = _peak_servo_speed(paper, SimSettings(servo_no_load_speed=3.0), joint)
    assert slower < 3.0 and slower < limited
    assert _peak_servo_speed(paper, SimSettings(servo_no_load_speed=float("inf")), joint) > 2.0 * limited


def test_settings_are_validated():
    with pytest.raises(SimModelError, match="settings.leg_yield_stiffness must be >= 0"):
        SimSettings(leg_yield_stiffness=float("nan"))
    with pytest.raises(SimModelError, match="settings.leg_yield_preload must be > 0"):
        SimSettings(leg_yield_preload=0.0)
    with pytest.raises(SimModelError, match="solref_timeconst must be >= 2 x timestep"):
        SimSettings(timestep=0.01, solref_timeconst=0.01)
    with pytest.raises(SimModelError, match="settings.kp"):
        SimSettings(kp=-1.0)
    with pytest.raises(SimModelError, match="settings.solver must be auto or one of PGS, CG, Newton"):
        SimSettings(solver="pgs")
    with pytest.raises(SimModelError, match="settings.jacobian must be auto or one of dense, sparse"):
        SimSettings(jacobian="Dense")
    for speed in (0.0, -1.0, float("nan")):
        with pytest.raises(SimModelError, match="settings.servo_no_load_speed must be > 0 rad/s"):
            SimSettings(servo_no_load_speed=speed)


def test_a_model_mujoco_rejects_is_a_clear_error(paper):
    spec = robot_spec(paper)
    spec.body("segment_3").mass = -1.0                  # something MuJoCo refuses
    with pytest.raises(SimModelError, match="MuJoCo cannot compile model 'paper'"):
        compile_model(spec)
