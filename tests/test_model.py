"""The Pinocchio model: structure, sign conventions, and the array fast path vs named frames."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from climbcap import PAPER_GAIT, gait_pose
from climbcap.model import SIDES, build_model
from climbcap.sampling import sample_kinematics


@pytest.fixture(scope="module")
def robot(paper):
    return build_model(paper)


def _in_frame(robot, q, point_frame, frame_joint):
    """Position of named frame ``point_frame`` in the frame of joint ``frame_joint``."""
    model, data = robot.model, robot.data
    pin.framesForwardKinematics(model, data, q)
    world = data.oMf[model.getFrameId(point_frame)].translation
    return data.oMi[frame_joint].actInv(world)


def _q(robot, **angles):
    q = robot.neutral()
    for name, value in angles.items():
        q[robot.model.joints[robot.model.getJointId(name)].idx_q] = value
    return q


def test_structure(robot, paper):
    N = paper.n_segments
    assert robot.model.joints[1].shortname() == "JointModelFreeFlyer"
    assert robot.model.nv == 6 + 2 * (N - 1) + 4 * N + 1
    assert robot.total_mass == pytest.approx(paper.total_mass, rel=1e-12)
    names = set(robot.frame_names())
    expected = {"head_joint", "antenna_tip", "hook_1_left", "hook_1_right"}
    expected |= {f"foot_{k}_{s}" for k in range(1, N + 1) for s in SIDES}
    expected |= {f"belly_{k}_{e}_{s}" for k in range(1, N + 1) for e in ("front", "rear") for s in SIDES}
    assert expected <= names


def test_nominal_pose_rests_on_its_feet(robot, paper):
    q = robot.neutral()
    for k in range(1, paper.n_segments + 1):
        for s in SIDES:
            assert robot.frame_position(f"foot_{k}_{s}", q)[2] == pytest.approx(-paper.head_joint_height)
    assert robot.frame_position("belly_3_front_left", q)[2] == pytest.approx(-paper.body.joint_height)


@pytest.mark.parametrize("joint", [1, 2, 4])
def test_positive_body_pitch_raises_the_part_ahead(robot, joint):
    behind = int(robot.segment_joint[joint])
    z0 = _in_frame(robot, robot.neutral(), "antenna_tip", behind)[2]
    z1 = _in_frame(robot, _q(robot, **{f"body_pitch_{joint}": 0.3}), "antenna_tip", behind)[2]
    assert z1 > z0 + 0.01


@pytest.mark.parametrize("joint", [1, 3])
def test_positive_body_yaw_turns_the_part_ahead_left(robot, joint):
    behind = int(robot.segment_joint[joint])
    y1 = _in_frame(robot, _q(robot, **{f"body_yaw_{joint}": 0.3}), "antenna_tip", behind)[1]
    assert y1 > 0.01


@pytest.mark.parametrize("side", SIDES)
def test_positive_shoulder_swings_forward_and_lift_raises(robot, side):
    seg = int(robot.segment_joint[2])
    x0, _, z0 = _in_frame(robot, robot.neutral(), f"foot_3_{side}", seg)
    assert _in_frame(robot, _q(robot, **{f"shoulder_3_{side}": 0.3}), f"foot_3_{side}", seg)[0] > x0 + 0.005
    assert _in_frame(robot, _q(robot, **{f"lift_3_{side}": 0.3}), f"foot_3_{side}", seg)[2] > z0 + 0.005


def test_positive_antenna_raises_the_tip(robot):
    assert robot.frame_position("antenna_tip", _q(robot, antenna_pitch=0.4))[2] > 0.03


def test_stance_feet_are_down_and_swing_feet_up(robot, paper):
    pose = gait_pose(PAPER_GAIT, paper.n_segments, np.linspace(0, 2 * np.pi, 37))
    kin = sample_kinematics(robot, robot.configurations(pose))
    # in each segment's own frame a stance foot is at its nominal height, a swing foot above
    seg_R, seg_t = kin.segment_rotation, kin.segment_origin
    local = np.einsum("snji,snkj->snki", seg_R, kin.soles - seg_t[:, :, None, :])
    nominal = -paper.head_joint_height
    assert np.allclose(local[..., 2][pose.stance], nominal, atol=1e-12)
    assert np.all(local[..., 2][~pose.stance & (pose.lift > 1e-3)] > nominal)


@settings(max_examples=40)
@given(st.data())
def test_fast_path_points_equal_named_frames(robot, paper, data):
    lo, hi = robot.model.lowerPositionLimit[7:], robot.model.upperPositionLimit[7:]
    q = robot.neutral()
    q[7:] = [data.draw(st.floats(float(a), float(b))) for a, b in zip(lo, hi)]
    kin = sample_kinematics(robot, q[None])
    pin.framesForwardKinematics(robot.model, robot.data, q)

    def frame(name):
        return robot.data.oMf[robot.model.getFrameId(name)].translation

    for k in range(1, paper.n_segments + 1):
        for s, side in enumerate(SIDES):
            assert np.allclose(kin.soles[0, k - 1, s], frame(f"foot_{k}_{side}"), atol=1e-12)
            for c, (end, cs) in enumerate((("front", 0), ("front", 1), ("rear", 0), ("rear", 1))):
                assert np.allclose(kin.belly[0, k - 1, c], frame(f"belly_{k}_{end}_{SIDES[cs]}"), atol=1e-12)
    for s, side in enumerate(SIDES):
        assert np.allclose(kin.hooks[0, s], frame(f"hook_1_{side}"), atol=1e-12)
    assert np.allclose(kin.head_joint[0], frame("head_joint"), atol=1e-12)
    assert np.allclose(kin.com[0], pin.centerOfMass(robot.model, robot.data, q), atol=1e-12)


def test_package_import_is_light():
    code = "import sys, climbcap; print(any(m in sys.modules for m in ('pinocchio', 'casadi', 'mujoco')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
