"""The paper's numbers come out of the model, and each moves with what it depends on."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from climbcap import PAPER_GAIT, gait_pose, phase_grid
from climbcap.bounds import analyze, climbing_bounds, friction_bound

CM = 0.01


@pytest.fixture(scope="module")
def report(paper):
    return analyze(paper)


def test_preset_reproduces_the_papers_bounds(report):
    b = report.bounds
    # 7.54 cm: five segments of 24.7 cm (L = 95 cm) lift the head joint more on the
    # vertical wave than six of 18.5 cm did (7.00); the deviation is in docs/paper_preset.md
    assert b.h0 == pytest.approx(7 * CM, abs=0.6 * CM)
    assert b.L_c == pytest.approx(15 * CM, abs=0.5 * CM)
    assert b.L_h == pytest.approx(17 * CM, abs=0.5 * CM)
    assert b.L == pytest.approx(95 * CM, abs=1 * CM)
    assert b.H_prime == pytest.approx(34 * CM, abs=1 * CM)
    assert b.H_max == pytest.approx(24 * CM, abs=1 * CM)
    assert b.binding == "b1" and b.pivot == "leg"


def test_low_friction_makes_b2_bind(paper):
    b = climbing_bounds(paper, mu=0.3)
    assert b.binding == "b2"
    assert b.H_max == pytest.approx(22 * CM, abs=1 * CM)
    assert b.H_max == b.b2 < b.b1


def test_friction_bound_formula():
    assert friction_bound(0.5, 0.95) == pytest.approx(math.sin(0.8 * math.atan(0.5)) * 0.95)


def test_head_raise_one_segment_yes_two_no(report, paper):
    """The paper: the servo lifts one segment, not two, and two would be severely unstable.
    On ten legs the raised head tips at the worst stance pattern while walking (margin
    -1.3 cm); lifting two segments tips even with every foot down."""
    one, two = report.head_raise.case(1), report.head_raise.case(2)
    assert one.liftable and not two.liftable
    assert one.torque < paper.stall_torque < two.torque
    assert two.margin < 0 < one.margin
    assert two.walking_margin < one.walking_margin


def test_a_gait_with_every_foot_down_walks_on_the_standing_margin(paper):
    """At D = 0.999 no sampled phase has a foot in swing: the head raise's walking margin
    is its standing one (it was a reduction over no stance pattern: a ValueError)."""
    r = analyze(paper, PAPER_GAIT.replace(duty_factor=0.999))
    assert all(c.walking_margin == c.margin for c in r.head_raise.cases)
    assert r.head_raise.case(1).margin == pytest.approx(analyze(paper).head_raise.case(1).margin, abs=0.02)


def test_gait_cycle_is_statically_stable(report):
    st = report.stability
    assert st.stable and st.min_margin > 0
    assert st.min_margin == st.margin.min()
    assert st.min_margin_phase == st.phase[np.argmin(st.margin)]
    assert len(st.phase) == 24 and np.all(st.contacts >= 3)


def _moves(paper, field, factor, attr, gait=PAPER_GAIT):
    part, _, name = field.rpartition(".")
    if part:
        changed = dataclasses.replace(paper, **{part: dataclasses.replace(getattr(paper, part),
                                                                          **{name: getattr(getattr(paper, part), name) * factor})})
    else:
        changed = dataclasses.replace(paper, **{name: getattr(paper, name) * factor})
    before = getattr(climbing_bounds(paper, gait), attr)
    after = getattr(climbing_bounds(changed, gait), attr)
    return before, after


@pytest.mark.parametrize("field, attr, direction", [
    ("belly_clearance", "h0", +1),
    ("body.joint_height", "h0", +1),
    ("masses.antenna", "L_c", +1),
    ("head.length", "L_c", +1),
    ("legs.length", "L_h", +1),
    ("legs.setback", "L_h", -1),
    ("body.segment_pitch", "L", +1),
    ("head.length", "L", +1),
    ("mu", "H_prime", +1),
    ("body.segment_pitch", "H_prime", +1),
])
def test_each_figure_moves_with_its_parameter(paper, field, attr, direction):
    before, after = _moves(paper, field, 1.1, attr)
    assert direction * (after - before) > 1e-4, (field, attr, before, after)


def test_vertical_amplitude_moves_h0(paper):
    low = climbing_bounds(paper, PAPER_GAIT.replace(vertical_amplitude=0.0))
    high = climbing_bounds(paper, PAPER_GAIT.replace(vertical_amplitude=2 * math.pi / 9))
    assert low.h0 == pytest.approx(paper.head_joint_height, abs=1e-9)   # no wave: a = 6 cm
    assert high.h0 > climbing_bounds(paper).h0 > low.h0


def test_leg_amplitude_moves_L_h(paper):
    assert (climbing_bounds(paper, PAPER_GAIT.replace(leg_amplitude=math.pi / 4)).L_h
            > climbing_bounds(paper).L_h)


def test_n_segments_moves_L(paper):
    assert climbing_bounds(dataclasses.replace(paper, n_segments=8)).L > climbing_bounds(paper).L


def test_head_raise_torque_follows_head_mass(paper):
    heavy = dataclasses.replace(paper, masses=dataclasses.replace(paper.masses, head=2 * paper.masses.head))
    assert analyze(heavy).head_raise.case(1).torque > analyze(paper).head_raise.case(1).torque


def test_report_as_dict_is_plain(report):
    import json
    from climbcap.cli import _jsonable
    text = json.dumps(_jsonable(report.as_dict()))
    assert '"H_max"' in text and "NaN" not in text


@pytest.mark.parametrize("n_lifted", [1, 2])
def test_head_raise_torque_is_the_maximum_over_a_dense_sweep(paper, n_lifted):
    """The analytic maximum equals the gravity torque computed by Pinocchio on a fine
    sweep of the raise angle (rear segments held level)."""
    import pinocchio as pin
    from climbcap.bounds import GRAVITY, model_for
    robot = model_for(paper)
    model, data = robot.model, robot.data
    case = analyze(paper).head_raise.case(n_lifted)
    rear = int(robot.segment_joint[n_lifted])
    pitch = int(robot.joint_pitch[n_lifted - 1])
    behind = int(robot.joint_yaw[n_lifted - 1])
    torques = []
    pin.forwardKinematics(model, data, robot.neutral())
    nominal = pin.SE3(data.oMi[rear])
    for theta in np.linspace(0.0, np.pi / 2, 721):
        q = robot.neutral()
        q[robot.q_pitch[n_lifted - 1]] = theta
        pin.centerOfMass(model, data, q, True)
        to_world = nominal * data.oMi[rear].inverse()
        total, m_behind = data.mass[0], data.mass[behind]
        c_front = (total * data.com[0] - m_behind * data.oMi[behind].act(data.com[behind])) / (total - m_behind)
        joint = to_world * data.oMi[pitch]
        lever = to_world.act(c_front) - joint.translation
        torques.append(abs(np.cross(lever, [0, 0, -GRAVITY * (total - m_behind)]) @ joint.rotation[:, 1]))
    assert case.torque == pytest.approx(max(torques), rel=1e-5)


@pytest.mark.parametrize("n_lifted", [1, 2])
def test_head_raise_margins_match_pinocchio_at_every_angle(paper, n_lifted):
    """The analytic turn of the front part agrees with Pinocchio's kinematics of the
    raised configuration (rear segments held level)."""
    import pinocchio as pin
    from climbcap.bounds import _head_raise, model_for
    from climbcap.support import support_margin
    robot = model_for(paper)
    model, data = robot.model, robot.data
    rear = int(robot.segment_joint[n_lifted])
    pose = gait_pose(PAPER_GAIT, paper.n_segments, phase_grid(4))
    for theta in np.linspace(0.0, np.pi / 2, 5):
        pin.forwardKinematics(model, data, robot.neutral())
        nominal = pin.SE3(data.oMi[rear])
        q = robot.neutral()
        q[robot.q_pitch[n_lifted - 1]] = theta
        pin.centerOfMass(model, data, q)
        to_world = nominal * data.oMi[rear].inverse()
        soles = np.array([(to_world * data.oMi[int(robot.joint_lift[j, s])]).act(robot.sole_offset[j, s])
                          for j in range(n_lifted, paper.n_segments) for s in range(2)])
        com = to_world.act(data.com[0])
        expected = support_margin(soles[None, :, :2], np.ones((1, len(soles)), bool), com[None, :2])[0]
        analysis = _head_raise(robot, pose, np.array([theta]), 1e-3)
        assert analysis.case(n_lifted).margin == pytest.approx(expected, abs=1e-12)
