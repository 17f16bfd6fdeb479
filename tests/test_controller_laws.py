"""Laws of the control laws (controller.laws) and of the controllers' commands
(controller.controllers): eq. 5 and its unit conversion, eq. 6 and its joint choice,
the pitch-down priority on the head joint, every command finite and within limits."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from climbcap import PAPER_GAIT
from controller import (CM_PER_DEG, FeedbackConfig, FeedbackController, HeadController,
                        JointLayout, OpenLoopController, PitchDownController, SensorFrame)

import strategies

finite = st.floats(allow_nan=False, allow_infinity=False)
gains = st.floats(1e-3, 1e3)
heights_a = st.floats(0.0, 1.0)


# ---------------------------------------------------------------------------------------
# Head controller (eq. 5).
# ---------------------------------------------------------------------------------------

def test_cm_per_deg_conversion_constant():
    assert CM_PER_DEG == pytest.approx(100 * math.pi / 180, rel=1e-15)


def test_raise_conversion_paper_example():
    """z_max = 4 cm, a = 6 cm, K_p1 = 2: 2 (4 + 6) = 20 degrees."""
    head = HeadController(k_raise=2.0, a=0.06)
    cmd = head.command(0.04, None)
    assert cmd.branch == "raise"
    assert cmd.angle == pytest.approx(math.radians(20.0), abs=1e-12)


def test_follow_conversion_paper_example():
    """|z_min| = 10 cm, a = 6 cm, K_p2 = 1: down by 1 (10 - 6) = 4 degrees; level at |z_min| = a."""
    head = HeadController(k_follow=1.0, a=0.06)
    cmd = head.command(None, -0.10)
    assert cmd.branch == "follow"
    assert cmd.angle == pytest.approx(-math.radians(4.0), abs=1e-12)
    assert head.command(None, -0.06).angle == pytest.approx(0.0, abs=1e-15)


def test_no_hit_pitches_down_two_ninths_pi(paper):
    for head in (HeadController(), HeadController.for_design(paper)):
        cmd = head.command(None, None)
        assert cmd.branch == "no-hit"
        assert cmd.angle == -2 * math.pi / 9


def test_for_design_uses_design_height_and_range(paper):
    head = HeadController.for_design(paper)
    assert head.a == paper.head_joint_height
    assert (head.lower, head.upper) == paper.limits.body_pitch
    assert (head.k_raise, head.k_follow) == (2.0, 1.0)


@given(z1=st.floats(1e-9, 10.0), z2=st.floats(1e-9, 10.0), k1=gains, k2=gains, a=heights_a)
def test_head_angle_non_decreasing_in_zmax_without_zmin(z1, z2, k1, k2, a):
    lo, hi = sorted((z1, z2))
    head = HeadController(k_raise=k1, k_follow=k2, a=a)
    assert head.command(lo, None).angle <= head.command(hi, None).angle


@given(zmin=st.floats(-5.0, -1e-9), d1=st.floats(0.0, 5.0), d2=st.floats(0.0, 5.0),
       k1=gains, k2=gains, a=heights_a)
def test_head_angle_non_decreasing_in_zmax_with_dominant_zmax(zmin, d1, d2, k1, k2, a):
    lo, hi = sorted((abs(zmin) + d1, abs(zmin) + d2))
    head = HeadController(k_raise=k1, k_follow=k2, a=a)
    low, high = head.command(lo, zmin), head.command(hi, zmin)
    assert low.branch == high.branch == "raise"
    assert low.angle <= high.angle


@given(z1=st.floats(1e-9, 1.0), z2=st.floats(1e-9, 1.0), zmin=st.floats(-1.0, -1e-9))
def test_paper_gains_monotone_in_zmax_across_branches(paper, z1, z2, zmin):
    """With K_p1 >= K_p2 crossing from "follow" to "raise" never lowers the head."""
    lo, hi = sorted((z1, z2))
    head = HeadController.for_design(paper)
    assert head.command(lo, zmin).angle <= head.command(hi, zmin).angle


@given(z_max=st.one_of(st.none(), finite), z_min=st.one_of(st.none(), finite),
       k1=gains, k2=gains, a=heights_a, theta_0=st.floats(0.0, 10.0),
       limits=st.tuples(st.floats(-3.0, 0.0), st.floats(0.0, 3.0)))
def test_head_angle_always_finite_and_within_range(z_max, z_min, k1, k2, a, theta_0, limits):
    head = HeadController(k_raise=k1, k_follow=k2, a=a, theta_0=theta_0, lower=limits[0], upper=limits[1])
    cmd = head.command(z_max, z_min)
    assert math.isfinite(cmd.angle)
    assert limits[0] <= cmd.angle <= limits[1]
    assert cmd.branch in ("raise", "follow", "no-hit")


@given(z_max=st.floats(1e-9, 10.0), z_min=st.floats(-10.0, -1e-9))
def test_head_branch_choice(z_max, z_min):
    head = HeadController()
    expected = "raise" if z_max >= abs(z_min) else "follow"
    assert head.command(z_max, z_min).branch == expected
    assert head.command(z_max, None).branch == "raise"
    assert head.command(None, z_min).branch == "follow"


# ---------------------------------------------------------------------------------------
# Pitch-down controller (eq. 6).
# ---------------------------------------------------------------------------------------

@given(floating=st.lists(st.integers(1, 8), max_size=8, unique=True), phase=st.floats(-100, 100))
def test_pitch_down_picks_smallest_floating_index_at_least_2(floating, phase):
    pd = PitchDownController()
    segment, joint = pd.select(np.array(floating, dtype=int))
    candidates = [i for i in floating if i >= 2]
    if candidates:
        assert segment == min(candidates) and joint == segment - 1
    else:
        assert segment is None and joint is None
    cmd = pd.command(floating, phase)
    assert (cmd.segment, cmd.joint) == (segment, joint)
    assert (cmd.angle is None) == (joint is None)


@given(floating=st.lists(st.integers(1, 8), max_size=8, unique=True), phase=st.floats(-100, 100))
def test_rearmost_supported_serves_the_rearmost_segment_hanging_from_a_standing_one(floating, phase):
    pd = PitchDownController(selection="rearmost-supported")
    segment, joint = pd.select(np.array(floating, dtype=int))
    hanging = [i for i in floating if i == 2 or (i > 2 and i - 1 not in floating)]
    if not hanging:
        assert segment is None and joint is None
    else:
        assert segment in floating and segment >= 2 and joint == segment - 1
        assert segment == 2 or segment - 1 not in floating        # the head counts as standing
        assert all(i <= segment for i in hanging)
    cmd = pd.command(floating, phase)
    assert (cmd.segment, cmd.joint) == (segment, joint)


@given(front=st.integers(2, 8), length=st.integers(1, 7))
def test_the_two_selections_agree_on_one_run_behind_a_standing_segment(front, length):
    """The paper's picture: the floating segments are one run hanging off the edge behind a
    standing segment; there "smallest" and "rearmost-supported" serve the same segment."""
    floating = list(range(front, front + length))
    paper, sim = PitchDownController(), PitchDownController(selection="rearmost-supported")
    assert paper.select(floating) == sim.select(floating) == (front, front - 1)


def test_the_selections_differ_where_a_segment_on_top_floats_too():
    paper, sim = PitchDownController(), PitchDownController(selection="rearmost-supported")
    assert paper.select([2, 4]) == (2, 1) and sim.select([2, 4]) == (4, 3)
    assert paper.select([2, 3, 5]) == (2, 1) and sim.select([2, 3, 5]) == (5, 4)
    assert paper.select([1, 2]) == sim.select([1, 2]) == (2, 1)      # D_1 is not read
    assert paper.select([1]) == sim.select([1]) == (None, None)


def test_an_unknown_selection_is_rejected():
    with pytest.raises(ValueError, match="selection"):
        PitchDownController(selection="largest")


def test_segment_1_floating_alone_selects_nothing():
    pd = PitchDownController()
    assert pd.select([1]) == (None, None)
    assert pd.command(np.array([1]), 0.3).joint is None
    assert pd.select([1, 3, 2]) == (2, 1)


@given(phase=st.floats(-1e3, 1e3), lo=st.floats(-3.0, 0.0), hi=st.floats(0.0, 3.0))
def test_pitch_down_angle_law_clamped(phase, lo, hi):
    pd = PitchDownController(lower=lo, upper=hi)
    raw = math.pi / 12 * math.sin(4 * phase) - math.pi / 6
    assert pd.angle(phase) == pytest.approx(min(max(raw, lo), hi), abs=1e-15)
    assert lo <= pd.angle(phase) <= hi


def test_pitch_down_bias_is_downward():
    pd = PitchDownController()
    phases = np.linspace(0, 2 * math.pi, 101)
    angles = np.array([pd.angle(p) for p in phases])
    assert angles.max() <= -math.pi / 6 + math.pi / 12 + 1e-15 < 0
    assert angles.mean() == pytest.approx(-math.pi / 6, abs=1e-2)


# ---------------------------------------------------------------------------------------
# Priority: the pitch-down law wins on the head joint.
# ---------------------------------------------------------------------------------------

def _drive(design, segment_off, n_frames=120, dphase=2 * math.pi / 40, head_measured=0.3,
           config=FeedbackConfig()):
    """Frames where the feet of ``segment_off`` never touch (capacitance 200), every other
    foot always (0), and the antenna always hits (FSR 1000) above the head joint."""
    layout = JointLayout.from_design(design)
    ctrl = FeedbackController(design, config=config)
    out = []
    for k in range(n_frames):
        q = np.zeros(len(layout))
        q[layout.pitch_index(1)] = head_measured
        cap = [0] * (2 * design.n_segments)
        if segment_off:
            cap[2 * (segment_off - 1):2 * segment_off] = [200, 200]
        frame = SensorFrame.checked(layout, 0.075 * k, k * dphase, q, [1000, 1000], cap)
        out.append((frame, ctrl.update(frame)))
    return ctrl, layout, out


def test_pitch_down_has_priority_on_head_joint(paper):
    ctrl, layout, out = _drive(paper, segment_off=2)
    rows = ctrl.log.records()
    head = layout.pitch_index(1)
    engaged = [(f, t, r) for (f, t), r in zip(out, rows) if r["pitch_joint"] == 1]
    assert engaged, "segment 2 never selected"
    # never before a full duty window
    assert all(f.phase - out[0][0].phase >= 2 * math.pi for f, _, _ in engaged)
    for f, t, r in engaged:
        assert r["floating"] == 2
        assert r["branch"] == "raise"                       # the head law wanted to raise
        assert t.positions[head] == ctrl.pitch_down.angle(f.phase)
        assert r["pitch_angle"] == t.positions[head] == r["head_angle"]
        assert t.positions[head] < 0 < ctrl.head.command(*_est(ctrl)).angle


def test_with_raise_priority_the_raise_keeps_the_head_joint(paper):
    """feedback-sim's exception: while the head law raises the head, a floating segment 2
    does not take the head joint; the head follows the raise law."""
    ctrl, layout, out = _drive(paper, segment_off=2, config=FeedbackConfig(raise_priority=True))
    rows = ctrl.log.records()
    head = layout.pitch_index(1)
    decided = [r for r in rows if r["branch"] == "raise"]
    assert decided, "the head law never raised"
    assert all(r["pitch_joint"] == 0 and math.isnan(r["pitch_angle"]) for r in decided)
    for (f, t), r in zip(out, rows):
        if r["branch"] == "raise":
            assert t.positions[head] == r["head_angle"] > 0
    # on another joint the pitch-down still acts during the raise
    ctrl3, layout3, _ = _drive(paper, segment_off=3, config=FeedbackConfig(raise_priority=True))
    assert any(r["pitch_joint"] == 2 and r["branch"] == "raise" for r in ctrl3.log.records())


def test_with_pitch_after_raise_the_pitch_down_waits_for_the_first_raise(paper):
    """feedback-sim's pipe choice: a segment that floats before the head law has raised the
    head is not served; from the first raise on it is, as in the paper's drag phase."""
    layout = JointLayout.from_design(paper)
    runs = {}
    for wait in (False, True):
        ctrl = FeedbackController(paper, config=FeedbackConfig(pitch_after_raise=wait))
        for k in range(160):
            q = np.zeros(len(layout))
            q[layout.pitch_index(1)] = 0.3
            cap = [0] * (2 * paper.n_segments)
            cap[4:6] = [200, 200]                                   # segment 3 never touches
            fsr = [0, 0] if k < 80 else [1000, 1000]                # hits only from frame 80
            ctrl.update(SensorFrame.checked(layout, 0.075 * k, k * 2 * math.pi / 40, q, fsr, cap))
        runs[wait] = ctrl.log.records()
    for wait, rows in runs.items():
        first_raise = next(i for i, r in enumerate(rows) if r["branch"] == "raise")
        before, after = rows[:first_raise], rows[first_raise:]
        assert any(r["branch"] == "no-hit" for r in before)
        assert any(r["pitch_joint"] == 2 and r["floating"] == 3 for r in after)
        served_before = any(r["pitch_joint"] for r in before)
        assert served_before is (not wait)


def _est(ctrl):
    e = ctrl.estimator.estimate()
    return e.z_max, e.z_min


def test_pitch_down_on_other_joint_leaves_head_law(paper):
    ctrl, layout, out = _drive(paper, segment_off=3)
    rows = ctrl.log.records()
    engaged = [(f, t, r) for (f, t), r in zip(out, rows) if r["pitch_joint"] == 2]
    assert engaged
    for f, t, r in engaged:
        assert r["floating"] == 3
        assert t.positions[layout.pitch_index(2)] == ctrl.pitch_down.angle(f.phase)
        assert t.positions[layout.pitch_index(1)] > 0          # head law: raise
        assert t.positions[layout.pitch_index(1)] == r["head_angle"]


def test_no_floating_segment_no_pitch_down(paper):
    ctrl, layout, out = _drive(paper, segment_off=0)
    assert all(r["pitch_joint"] == 0 and r["floating"] == 0 for r in ctrl.log.records())
    assert all(math.isnan(r["pitch_angle"]) for r in ctrl.log.records())


def test_head_holds_level_during_warm_up_then_decides_every_quarter_cycle(paper):
    ctrl, layout, out = _drive(paper, segment_off=0, n_frames=60)
    rows = ctrl.log.records()
    start = out[0][0].phase
    head = layout.pitch_index(1)
    for (f, t), r in zip(out, rows):
        if f.phase - start < math.pi / 2:
            assert r["branch"] == "warm-up" and t.positions[head] == 0.0 and not r["decision"]
    decision_phases = [f.phase for (f, _), r in zip(out, rows) if r["decision"]]
    assert decision_phases and decision_phases[0] >= start + math.pi / 2
    np.testing.assert_allclose(np.diff(decision_phases), math.pi / 2, atol=2 * math.pi / 40 + 1e-12)


# ---------------------------------------------------------------------------------------
# Commands: finite and within limits for any valid frame sequence.
# ---------------------------------------------------------------------------------------

def _biased_counts(rng, size):
    """Counts on both sides of the thresholds (0..60, 290..310) and anywhere in 0..1023."""
    kind = rng.integers(0, 3, size)
    return np.where(kind == 0, rng.integers(0, 1024, size),
                    np.where(kind == 1, rng.integers(0, 61, size), rng.integers(290, 311, size)))


@st.composite
def frame_sequences(draw, layout, max_frames=50):
    """Valid frames, time and phase increasing. Hypothesis draws what the controllers read
    closely (head pitch, antenna angle, FSR, the steps); the other joints and the foot
    counts come from a drawn seed, to keep the input small."""
    n = draw(st.integers(1, max_frames))
    t = draw(st.floats(-100, 100))
    p = draw(st.floats(-100, 100))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    head, antenna = layout.pitch_index(1), layout.antenna
    fsr_count = st.one_of(st.integers(0, 1023), st.integers(290, 310))
    frames = []
    for _ in range(n):
        q = rng.uniform(-3.0, 3.0, len(layout))
        q[head] = draw(st.floats(-3.0, 3.0))
        q[antenna] = draw(st.floats(-3.0, 3.0))
        fsr = draw(st.tuples(fsr_count, fsr_count))
        cap = _biased_counts(rng, 2 * layout.n_segments)
        frames.append(SensorFrame.checked(layout, t, p, q, list(fsr), cap))
        t += draw(st.floats(1e-4, 0.5))
        p += draw(st.floats(1e-4, 1.5))
    return frames


def _assert_in_limits(layout, targets):
    x = targets.positions
    assert x.shape == (len(layout),)
    assert np.all(np.isfinite(x))
    assert np.all(x >= layout.lower) and np.all(x <= layout.upper)


@settings(max_examples=40)
@given(design=st.one_of(st.just(None), strategies.designs()), data=st.data(),
       vertical=st.booleans())
def test_every_command_finite_and_within_limits(paper, design, data, vertical):
    design = design or paper
    layout = JointLayout.from_design(design)
    frames = data.draw(frame_sequences(layout), label="frames")
    controllers = [FeedbackController(design), OpenLoopController(design, vertical=vertical)]
    for frame in frames:
        for ctrl in controllers:
            targets = ctrl.update(frame)
            _assert_in_limits(layout, targets)
            assert targets.time == frame.time and not targets.held
    for ctrl in controllers:
        assert len(ctrl.log) == len(frames)
        assert all(r["flag"] == "" for r in ctrl.log.records())


@settings(max_examples=15)
@given(data=st.data(), k1=st.floats(0.0, 1e6), ap=st.floats(0.0, 10.0), bias=st.floats(-10.0, 10.0),
       amp=st.floats(0.0, 10.0))
def test_commands_within_limits_for_any_gains(paper, data, k1, ap, bias, amp):
    """Extreme (finite) gains and amplitudes are clamped too."""
    layout = JointLayout.from_design(paper)
    cfg = FeedbackConfig(head=HeadController(k_raise=k1, k_follow=k1, a=paper.head_joint_height),
                         pitch_down=PitchDownController(amplitude=ap, bias=bias, lower=-10, upper=10),
                         antenna_amplitude=amp)
    gait = PAPER_GAIT.replace(vertical_amplitude=data.draw(st.floats(0.0, 5.0)))
    ctrl = FeedbackController(paper, gait, cfg)
    for frame in data.draw(frame_sequences(layout, max_frames=30), label="frames"):
        _assert_in_limits(layout, ctrl.update(frame))


@pytest.mark.parametrize("cls", [FeedbackController, OpenLoopController])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_largest_accepted_phase_gives_finite_commands(paper, cls, sign):
    """Phases up to the frame's clock limit keep every command finite and clamped (phase
    1e308 used to crash math.cos with a domain error; it is now refused at the frame)."""
    from controller.plant import MAX_CLOCK
    layout = JointLayout.from_design(paper)
    ctrl = cls(paper)
    phases = (MAX_CLOCK - 10.0, MAX_CLOCK - 5.0, MAX_CLOCK) if sign > 0 else \
        (-MAX_CLOCK, -MAX_CLOCK + 5.0, -MAX_CLOCK + 10.0)
    for k, phase in enumerate(phases):
        frame = SensorFrame.checked(layout, float(k), phase, np.zeros(len(layout)), [1000, 0],
                                    [0] * (2 * paper.n_segments))
        _assert_in_limits(layout, ctrl.update(frame))


@given(phase=st.floats(-50, 50), angles=st.lists(st.floats(-4, 4) | st.just(math.nan), min_size=3, max_size=3),
       pitch=st.integers(-1, 3))
def test_template_targets_are_the_template_then_the_overrides_then_the_limits(paper, phase, angles, pitch):
    """The feedback controller's one compiled call per tick equals the steps it replaced:
    GaitTemplate.vector, the antenna / head / pitch-down entries, np.maximum then np.minimum."""
    from climbcap.gait import PAPER_GAIT, GaitTemplate
    from controller import JointLayout
    from controller._kernels import template_targets
    template, layout = GaitTemplate(PAPER_GAIT, paper.n_segments), JointLayout.from_design(paper)
    rows = [layout.antenna, layout.pitch_index(1), layout.pitch_index(pitch + 1) if pitch >= 0 else -1]
    overrides = np.array([[i, a] for i, a in zip(rows, angles)], dtype=float)
    got = template_targets(phase, *template.kernel_args, overrides, layout.lower, layout.upper)
    q = template.vector(phase)
    for i, a in zip(rows, angles):
        if i >= 0:
            q[i] = a
    np.maximum(q, layout.lower, out=q)
    np.minimum(q, layout.upper, out=q)
    np.testing.assert_array_equal(got, q)


# ---------------------------------------------------------------------------------------
# The controllers by name.
# ---------------------------------------------------------------------------------------

def test_feedback_sim_is_the_papers_controller_with_five_choices_changed(paper):
    from controller import SIM_RAISE_GAIN, make_controller
    ours, theirs = make_controller("feedback-sim", paper), make_controller("feedback", paper)
    assert ours.head.k_raise == SIM_RAISE_GAIN == 2.5 and theirs.head.k_raise == 2.0
    assert ours.pitch_down.selection == "rearmost-supported" and theirs.pitch_down.selection == "smallest"
    assert ours.config.raise_priority and not theirs.config.raise_priority
    assert ours.config.pitch_after_raise and not theirs.config.pitch_after_raise
    assert not ours.config.body_wave and theirs.config.body_wave
    assert ours.gait == PAPER_GAIT.replace(body_amplitude=0.0) and theirs.gait == PAPER_GAIT
    assert ours.head.a == theirs.head.a == paper.head_joint_height
    assert dataclasses.replace(ours.head, k_raise=2.0) == theirs.head
    assert dataclasses.replace(ours.pitch_down, selection="smallest") == theirs.pitch_down
    assert ours.config.sensing == theirs.config.sensing
    assert ours.config.decision_interval == theirs.config.decision_interval
    assert ours.config.antenna_window == theirs.config.antenna_window


@settings(max_examples=40, deadline=None)
@given(phase=st.floats(0.0, 40.0), body=st.floats(0.05, 0.5), vertical=st.floats(0.05, 0.6))
def test_without_the_body_wave_the_yaw_joints_stay_straight_and_nothing_else_changes(paper, phase, body, vertical):
    """FeedbackConfig(body_wave=False) zeroes every body yaw target at every phase, and
    every other target is the paper's controller's for the same frames."""
    gait = PAPER_GAIT.replace(body_amplitude=body, vertical_amplitude=vertical)
    layout = JointLayout.from_design(paper)
    frame = SensorFrame.checked(layout, 1.0, phase, np.zeros(len(layout)), [0, 0], [0] * (2 * paper.n_segments))
    straight = FeedbackController(paper, gait, FeedbackConfig(body_wave=False)).update(frame).positions
    paper_s = FeedbackController(paper, gait).update(frame).positions
    yaw = [layout.index(f"body_yaw_{k}") for k in range(1, paper.n_segments)]
    assert np.all(straight[yaw] == 0.0) and np.any(paper_s[yaw] != 0.0)
    rest = np.setdiff1d(np.arange(straight.size), yaw)
    np.testing.assert_array_equal(straight[rest], paper_s[rest])


@pytest.mark.parametrize("name", ["feedback", "feedback-sim", "open-loop", "open-loop-flat"])
def test_walked_gait_is_the_gait_each_named_controller_drives(paper, name):
    from controller import CONTROLLER_NAMES, make_controller, walked_gait
    assert name in CONTROLLER_NAMES
    gait = PAPER_GAIT.replace(body_amplitude=0.2, vertical_amplitude=0.5)
    assert make_controller(name, paper, gait).gait == walked_gait(name, gait)
    assert (walked_gait(name, gait) == gait) == (name in ("feedback", "open-loop"))


def test_walked_gait_names_an_unknown_controller():
    from controller import walked_gait
    with pytest.raises(ValueError, match="controller must be one of .*got 'feedbak'"):
        walked_gait("feedbak")
