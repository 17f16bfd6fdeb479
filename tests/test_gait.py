"""Wave templates (paper eqs. 1-3): the conventions, and the scalar fast path vs the vectorized one."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from climbcap import PAPER_GAIT, GaitParameters, gait_pose, phase_grid
import pytest

from climbcap.design import JointLimits
from climbcap.errors import DesignError
from climbcap.gait import AMPLITUDE_JOINTS, GaitTemplate, amplitude_limit, check_gait_fits

gaits = st.builds(GaitParameters, leg_amplitude=st.floats(0, 1), body_amplitude=st.floats(0, 1),
                  vertical_amplitude=st.floats(0, 1), wave_number=st.floats(0.2, 3),
                  duty_factor=st.floats(0.05, 0.95), lift_amplitude=st.floats(0, 1),
                  mirror=st.booleans())


@settings(max_examples=200)
@given(gaits, st.integers(2, 10), st.floats(-50, 50))
def test_vector_equals_pose(gait, n, phase):
    template = GaitTemplate(gait, n)
    pose = template.pose(phase)
    expected = np.concatenate([pose.body_yaw[0], pose.body_pitch[0], pose.shoulder[0].ravel(),
                               pose.lift[0].ravel(), [0.0]])
    assert np.allclose(template.vector(phase), expected, atol=1e-12)


def test_stance_retracts_from_plus_to_minus_amplitude():
    pose = gait_pose(PAPER_GAIT, 6, np.linspace(0, 2 * np.pi, 721))
    sh, stance = pose.shoulder[:, 0, 0], pose.stance[:, 0, 0]
    onsets = np.flatnonzero(stance[1:] & ~stance[:-1]) + 1
    assert len(onsets) and np.allclose(sh[onsets], PAPER_GAIT.leg_amplitude, atol=1e-2)
    runs = np.split(np.arange(len(sh)), np.flatnonzero(np.diff(stance.astype(int))) + 1)
    for run in runs:
        if stance[run[0]] and len(run) > 2:
            assert np.all(np.diff(sh[run]) < 0)          # retracting in stance
    assert np.all(pose.lift[pose.stance] == 0.0) and np.all(pose.lift[~pose.stance] >= 0.0)


def test_duty_factor_is_the_stance_fraction():
    for D in (0.3, 0.5, 0.7):
        pose = gait_pose(PAPER_GAIT.replace(duty_factor=D), 6, phase_grid(3600))
        assert np.allclose(pose.stance.mean(axis=0), D, atol=1e-3)


def test_right_legs_lag_left_by_half_a_cycle_and_mirror_swaps_them():
    phase = phase_grid(64)
    pose = gait_pose(PAPER_GAIT, 6, phase)
    shifted = gait_pose(PAPER_GAIT, 6, phase + np.pi)
    assert np.allclose(pose.shoulder[:, :, 1], shifted.shoulder[:, :, 0])
    mirrored = gait_pose(PAPER_GAIT.mirrored(), 6, phase)
    assert np.allclose(mirrored.shoulder[:, :, 0], pose.shoulder[:, :, 1])
    assert np.allclose(mirrored.body_yaw, -pose.body_yaw)


def test_waves_travel_from_head_to_tail():
    N, xi = 6, PAPER_GAIT.wave_number
    lag = 2 * math.pi * xi / N
    phase = phase_grid(32)
    pose = gait_pose(PAPER_GAIT, N, phase)
    later = gait_pose(PAPER_GAIT, N, phase - lag)
    assert np.allclose(pose.body_yaw[:, 1:], later.body_yaw[:, :-1])    # joint i+1 lags joint i
    assert np.allclose(pose.shoulder[:, 1:], later.shoulder[:, :-1])
    assert np.allclose(pose.body_pitch[:, 1:], later.body_pitch[:, :-1])


def test_coordination_of_contact_and_body_phase():
    # tau_c = tau_b - (xi / N + 1/2) pi: leg 1 starts stance when tau_b = (xi / N + 1/2) pi
    N = 6
    start = (PAPER_GAIT.wave_number / N + 0.5) * np.pi
    pose = gait_pose(PAPER_GAIT, N, np.array([start - 1e-6, start + 1e-6]))
    assert not pose.stance[0, 0, 0] and pose.stance[1, 0, 0]


def _limits(draw_pairs):
    return JointLimits(**{joint: (-lo, hi) for joint, (lo, hi) in draw_pairs.items()})


limit_sets = st.fixed_dictionaries({joint: st.tuples(st.floats(0.01, 2), st.floats(0.01, 2))
                                    for joint in ("body_yaw", "body_pitch", "shoulder", "lift")}).map(_limits)


@settings(max_examples=200)
@given(gaits, limit_sets)
def test_a_gait_fits_its_joints_exactly_when_every_amplitude_is_within_reach(gait, limits):
    """Law: check_gait_fits passes iff each amplitude is at most what its joint can reach
    (the nearer end of a joint swung +-amplitude; the upper end for the lift), and when it
    fails it names the first amplitude (in AMPLITUDE_JOINTS order) that is past it."""
    over = [name for name in AMPLITUDE_JOINTS if getattr(gait, name) > amplitude_limit(limits, name) + 1e-6]
    if not over:
        check_gait_fits(gait, limits)
    else:
        with pytest.raises(DesignError) as info:
            check_gait_fits(gait, limits)
        assert info.value.field == f"gait.{over[0]}" and AMPLITUDE_JOINTS[over[0]] in str(info.value)


def test_the_paper_gait_fits_the_paper_limits_and_a_doubled_lift_does_not():
    check_gait_fits(PAPER_GAIT, JointLimits())
    with pytest.raises(DesignError, match="gait.lift_amplitude must be <= 1.5708 rad"):
        check_gait_fits(PAPER_GAIT.replace(lift_amplitude=2 * PAPER_GAIT.lift_amplitude), JointLimits())


def test_a_wave_number_past_any_gait_names_the_field():
    """xi = 1e308 overflowed the phases along the body into NaN warnings and an error
    about support points that named no field."""
    from climbcap.gait import MAX_WAVE_NUMBER
    PAPER_GAIT.replace(wave_number=MAX_WAVE_NUMBER)
    with pytest.raises(DesignError, match=r"gait.wave_number must be <= 1e\+06 \(waves along the body\), got 1e\+308"):
        PAPER_GAIT.replace(wave_number=1e308)
