"""Laws of the antenna estimator (controller.estimator): the tip-height formula against
Pinocchio, and Z_max / Z_min over the sliding window of gait phase."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from controller import AntennaEstimator, extreme_means, probe_angle, tip_height
from controller.estimator import ANTENNA_AMPLITUDE, ANTENNA_FREQUENCY

import strategies

# ---------------------------------------------------------------------------------------
# 1. z = L1 sin(theta_v1) + La sin(theta_v1 + theta_a) is the tip height above the head
#    joint in the frame of segment 2 (the level body behind the head joint).
# ---------------------------------------------------------------------------------------


def _within(limits):
    lo, hi = limits
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


@settings(max_examples=40)
@given(design=strategies.designs(), data=st.data())
def test_tip_height_is_pinocchio_tip_height_in_segment_2_frame(design, data):
    pin = pytest.importorskip("pinocchio")
    from climbcap.model import build_model

    theta_v1 = data.draw(_within(design.limits.body_pitch), label="theta_v1")
    theta_a = data.draw(_within(design.limits.antenna), label="theta_a")
    robot = build_model(design)
    q = robot.neutral()
    q[robot.q_pitch[0]] = theta_v1
    q[robot.q_antenna] = theta_a
    pin.framesForwardKinematics(robot.model, robot.data, q)
    segment_2 = robot.data.oMi[int(robot.segment_joint[1])]
    tip = segment_2.actInv(robot.data.oMf[robot.model.getFrameId("antenna_tip")]).translation
    joint = segment_2.actInv(robot.data.oMf[robot.model.getFrameId("head_joint")]).translation
    expected = tip[2] - joint[2]

    z = tip_height(theta_v1, theta_a, design.head.length, design.antenna.length)
    assert z == pytest.approx(expected, abs=1e-9)

    estimator = AntennaEstimator(design.head.length, design.antenna.length)
    assert estimator.add(0.0, True, theta_v1, theta_a) == pytest.approx(float(z), abs=1e-12)


def test_tip_height_sign_convention_raising_either_joint_raises_tip(paper):
    L1, La = paper.head.length, paper.antenna.length
    assert tip_height(0.0, 0.0, L1, La) == 0.0
    assert tip_height(0.2, 0.0, L1, La) > 0.0
    assert tip_height(0.0, 0.2, L1, La) > 0.0
    assert tip_height(0.0, -0.2, L1, La) < 0.0


@given(tv=st.lists(st.floats(-3, 3), min_size=1, max_size=8),
       ta=st.floats(-3, 3), L1=st.floats(0.01, 1), La=st.floats(0.01, 1))
def test_tip_height_broadcasts_like_scalar_calls(tv, ta, L1, La):
    zs = tip_height(np.array(tv), ta, L1, La)
    assert zs.shape == (len(tv),)
    for v, z in zip(tv, zs):
        assert z == pytest.approx(float(tip_height(v, ta, L1, La)), abs=1e-15)


@given(phase=st.floats(-1e3, 1e3))
def test_probe_angle_is_paper_oscillation(phase):
    assert ANTENNA_AMPLITUDE == pytest.approx(5 * math.pi / 18) and ANTENNA_FREQUENCY == 4.0
    a = probe_angle(phase)
    assert a == pytest.approx(5 * math.pi / 18 * math.sin(4 * phase), abs=1e-15)
    assert abs(a) <= ANTENNA_AMPLITUDE


@given(phase=st.floats(-1e3, 1e3))
def test_probe_angle_four_oscillations_per_gait_cycle(phase):
    """Period pi/2 of gait phase; half a period flips the sign."""
    assert probe_angle(phase + math.pi / 2) == pytest.approx(probe_angle(phase), abs=1e-11)
    assert probe_angle(phase + math.pi / 4) == pytest.approx(-probe_angle(phase), abs=1e-11)


# ---------------------------------------------------------------------------------------
# 2. extreme_means: Z_max / Z_min laws.
# ---------------------------------------------------------------------------------------

heights = st.one_of(st.floats(-1.0, 1.0, allow_nan=False), st.sampled_from([0.0, -0.0, 0.05, -0.05]))
height_lists = st.lists(heights, max_size=20)


def _ulps(values) -> float:
    """A few ulps of the largest magnitude (the mean of three floats rounds)."""
    top = max((abs(v) for v in values), default=0.0)
    return 4 * math.ulp(top) if top else 0.0


def _reference(z, count=3):
    pos = sorted(v for v in z if v > 0)
    neg = sorted(v for v in z if v < 0)
    z_max = math.fsum(pos[-count:]) / len(pos[-count:]) if pos else None
    z_min = math.fsum(neg[:count]) / len(neg[:count]) if neg else None
    return z_max, z_min


@given(z=height_lists, data=st.data())
def test_extreme_means_invariant_to_order(z, data):
    perm = data.draw(st.permutations(z), label="permutation")
    assert extreme_means(np.array(perm)) == extreme_means(np.array(z))


@given(z=height_lists)
def test_extreme_means_empty_exactly_when_no_hit_of_that_sign(z):
    z_max, z_min = extreme_means(np.array(z))
    assert (z_max is None) == (not any(v > 0 for v in z))
    assert (z_min is None) == (not any(v < 0 for v in z))
    if z_max is not None:
        assert z_max > 0
    if z_min is not None:
        assert z_min < 0


@given(z=height_lists)
def test_extreme_means_inside_range_of_hits(z):
    z_max, z_min = extreme_means(np.array(z))
    tol = _ulps(z)
    for value in (z_max, z_min):
        if value is not None:
            assert min(z) - tol <= value <= max(z) + tol


def test_extreme_means_never_outside_hits_exactly():
    z_max, _ = extreme_means(np.array([0.1, 0.1, 0.1]))
    assert z_max <= 0.1


@given(z=height_lists)
def test_extreme_means_equals_reference_mean_of_three_extremes(z):
    z_max, z_min = extreme_means(np.array(z))
    ref_max, ref_min = _reference(z)
    for got, ref in ((z_max, ref_max), (z_min, ref_min)):
        if ref is None:
            assert got is None
        else:
            assert got == pytest.approx(ref, rel=1e-12, abs=1e-300)


@given(pos=st.lists(st.floats(1e-6, 1.0), min_size=3, max_size=12))
def test_zmax_with_three_or_more_positive_hits_is_mean_of_three_largest(pos):
    top3 = sorted(pos)[-3:]
    z_max, z_min = extreme_means(np.array(pos))
    assert z_min is None
    assert z_max == pytest.approx(math.fsum(top3) / 3, rel=1e-12)


@given(pos=st.lists(st.floats(1e-6, 1.0), min_size=1, max_size=2),
       neg=st.lists(st.floats(-1.0, -1e-6), min_size=1, max_size=2))
def test_fewer_than_three_hits_mean_of_those_available(pos, neg):
    z_max, z_min = extreme_means(np.array(pos + neg + [0.0]))
    assert z_max == pytest.approx(math.fsum(pos) / len(pos), rel=1e-12)
    assert z_min == pytest.approx(math.fsum(neg) / len(neg), rel=1e-12)


def test_zero_height_hit_counts_for_neither():
    assert extreme_means(np.array([0.0, -0.0, 0.0])) == (None, None)
    assert extreme_means(np.zeros(0)) == (None, None)
    assert extreme_means(np.array([0.0, 0.03])) == (0.03, None)


# ---------------------------------------------------------------------------------------
# AntennaEstimator: window of gait phase, order inside the window.
# ---------------------------------------------------------------------------------------

WINDOW = math.pi / 2
samples = st.tuples(st.booleans(), st.floats(-1.5, 1.5), st.floats(-1.5, 1.5))   # (hit, tv1, ta)


def _feed(estimator, phases, rows):
    for phase, (hit, tv1, ta) in zip(phases, rows):
        estimator.add(phase, hit, tv1, ta)
    return estimator.estimate()


@given(rows=st.lists(samples, min_size=1, max_size=12), data=st.data(),
       start=st.floats(-50, 50))
def test_estimate_invariant_to_order_inside_window(paper, rows, data, start):
    # every sample inside one window: phases spread over less than the window
    phases = [start + WINDOW * 0.9 * k / len(rows) for k in range(len(rows))]
    perm = data.draw(st.permutations(rows), label="permutation")
    a = _feed(AntennaEstimator(paper.head.length, paper.antenna.length), phases, rows)
    b = _feed(AntennaEstimator(paper.head.length, paper.antenna.length), phases, perm)
    assert a == b
    assert a.samples == len(rows) and a.hits == sum(r[0] for r in rows)


@given(rows=st.lists(samples, min_size=1, max_size=12))
def test_estimate_is_extreme_means_of_hit_heights(paper, rows):
    est = AntennaEstimator(paper.head.length, paper.antenna.length)
    zs = [est.add(0.01 * k, hit, tv1, ta) for k, (hit, tv1, ta) in enumerate(rows)]
    e = est.estimate()
    assert (e.z_max, e.z_min) == extreme_means(np.array([z for z, r in zip(zs, rows) if r[0]]))
    assert e.any_hit == any(r[0] for r in rows)
    H, Z = est.history
    assert H.tolist() == [r[0] for r in rows] and Z.tolist() == zs


@given(p=st.one_of(st.floats(-100, 100), st.sampled_from([0.0, 1.0, -2.5, 0.125])),
       age=st.one_of(st.floats(0.0, 3.0), st.sampled_from([WINDOW, math.nextafter(WINDOW, 4.0)])),
       hit_angle=st.floats(0.05, 1.0))
def test_hit_forgotten_once_a_sample_a_window_later_arrives(paper, p, age, hit_angle):
    est = AntennaEstimator(paper.head.length, paper.antenna.length, WINDOW)
    est.add(p, True, hit_angle, 0.0)             # z > 0
    q = p + age
    assume(q >= p)
    est.add(q, False, 0.0, 0.0)
    e = est.estimate()
    exact_age = Fraction(q) - Fraction(p)
    if exact_age >= Fraction(WINDOW):
        assert e.hits == 0 and e.z_max is None and e.samples == 1
    elif exact_age <= Fraction(WINDOW) * (1 - Fraction(1, 10**9)):
        assert e.hits == 1 and e.z_max is not None and e.samples == 2


@pytest.mark.parametrize("p", [0.0, 1.0, 0.125, -3.0])
def test_hit_forgotten_exactly_one_window_later(paper, p):
    est = AntennaEstimator(paper.head.length, paper.antenna.length, WINDOW)
    est.add(p, True, 0.3, 0.0)
    q = p + WINDOW
    while Fraction(q) - Fraction(p) < Fraction(WINDOW):     # the first float at least a window later
        q = math.nextafter(q, math.inf)
    est.add(p + WINDOW * (1 - 1e-9), False, 0.0, 0.0)
    assert est.estimate().hits == 1                         # just inside the window: kept
    est.add(q, False, 0.0, 0.0)
    assert est.estimate().hits == 0 and est.estimate().z_max is None


@given(old=st.lists(samples, max_size=8), recent=st.lists(samples, min_size=1, max_size=8))
def test_estimate_depends_only_on_samples_inside_window(paper, old, recent):
    """Two histories that differ only before the window give the same estimate."""
    start = 10.0
    old_phases = [start - 0.01 * (len(old) - k) for k in range(len(old))]
    recent_phases = [start + WINDOW + 0.1 * k for k in range(len(recent))]   # evicts all <= start
    a = AntennaEstimator(paper.head.length, paper.antenna.length, WINDOW)
    b = AntennaEstimator(paper.head.length, paper.antenna.length, WINDOW)
    _feed(a, old_phases, old)
    assert _feed(a, recent_phases, recent) == _feed(b, recent_phases, recent)


def test_estimator_rejects_bad_window():
    for window in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ValueError):
            AntennaEstimator(0.2, 0.1, window)


def test_reset_clears_history(paper):
    est = AntennaEstimator(paper.head.length, paper.antenna.length)
    est.add(0.0, True, 0.3, 0.0)
    est.reset()
    e = est.estimate()
    assert (e.z_max, e.z_min, e.hits, e.samples) == (None, None, 0, 0)
