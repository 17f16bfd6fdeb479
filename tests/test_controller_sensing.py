"""Laws of tactile sensing (controller.sensing): exact thresholds, the phase-weighted
duty factor over one gait cycle, floating segments only after a full window."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from controller import (DutyFactorTracker, FeedbackController, JointLayout, SensingConfig,
                        SensorFrame, antenna_hit, foot_contact)

TWO_PI = 2.0 * math.pi
STEP = TWO_PI / 10


# ---------------------------------------------------------------------------------------
# Thresholds, exactly at the boundary.
# ---------------------------------------------------------------------------------------

def test_fsr_threshold_strictly_above_300():
    assert not antenna_hit(np.array([300, 300]))
    assert not antenna_hit(np.array([0, 0]))
    assert antenna_hit(np.array([301, 0]))
    assert antenna_hit(np.array([0, 301]))
    assert antenna_hit(np.array([1023, 1023]))


@given(a=st.integers(0, 1023), b=st.integers(0, 1023))
def test_fsr_hit_is_either_count_above_300(a, b):
    assert antenna_hit(np.array([a, b])) == (a > 300 or b > 300)


def test_contact_threshold_strictly_below_50():
    c = foot_contact(np.array([50, 49, 0, 51, 1023, 48]))
    assert c.tolist() == [False, True, True, False, False, True]
    assert c.dtype == bool


@given(counts=st.lists(st.integers(0, 1023), min_size=2, max_size=16))
def test_contact_is_count_below_50(counts):
    assert foot_contact(np.array(counts)).tolist() == [c < 50 for c in counts]


def test_thresholds_through_checked_frames(paper):
    """The boundary holds for the int64 arrays SensorFrame.checked produces (from floats too)."""
    layout = JointLayout.from_design(paper)
    n = 2 * paper.n_segments
    for fsr, hit in (([300.0, 300.0], False), ([301.0, 0.0], True), ([300, 301], True)):
        f = SensorFrame.checked(layout, 0.0, 0.0, np.zeros(len(layout)), fsr, [50] * n)
        assert antenna_hit(f.fsr) is hit
    f = SensorFrame.checked(layout, 0.0, 0.0, np.zeros(len(layout)), [0, 0], [50.0, 49.0] * (n // 2))
    assert foot_contact(f.capacitance).tolist() == [False, True] * (n // 2)


def test_sensing_config_validates():
    for bad in (dict(fsr_hit_above=-1), dict(fsr_hit_above=1023), dict(contact_below=0),
                dict(contact_below=1024), dict(floating_below=0.0), dict(floating_below=1.0),
                dict(window=0.0), dict(window=math.inf), dict(window=math.nan)):
        with pytest.raises(ValueError):
            SensingConfig(**bad)


# ---------------------------------------------------------------------------------------
# Duty factor: exactly 0.2 is not floating, slightly below is.
# ---------------------------------------------------------------------------------------

def _two_of_ten(n_segments, segment, offset=0, shrink=0.0):
    """Phases 0, 2pi/10, ..., 2pi (one full window of 10 steps; the sample at phase k
    2pi/10 covers the step ending there); the feet of ``segment`` touch in 2 of the 10
    steps, every other foot always. ``shrink`` moves one sample so that a contact step
    gets shorter and a neighbouring no-contact step longer by the same amount (the
    window stays full)."""
    tracker = DutyFactorTracker(n_segments)
    contact_steps = {(offset % 10) + 1, ((offset + 1) % 10) + 1}
    phases = [k * STEP for k in range(11)]
    if shrink:
        k = next(k for k in sorted(contact_steps) if k + 1 <= 10 and k + 1 not in contact_steps
                 or k - 1 >= 1 and k - 1 not in contact_steps)
        if k + 1 <= 10 and k + 1 not in contact_steps:
            phases[k] -= shrink          # step k (contact) shorter, step k+1 longer
        else:
            phases[k - 1] += shrink      # step k (contact) shorter, step k-1 longer
    for k, phase in enumerate(phases):
        c = np.ones(2 * n_segments, bool)
        c[2 * (segment - 1):2 * segment] = k in contact_steps
        tracker.add(phase, c)
    return tracker


@pytest.mark.parametrize("offset", range(10))
def test_duty_factor_exactly_0_2_is_not_floating(offset):
    tracker = _two_of_ten(4, 2, offset)
    duty = tracker.duty_factors()
    assert tracker.full
    assert duty[1] == 0.2, "precondition: the sequence gives exactly 0.2 in floating point"
    assert duty[[0, 2, 3]].tolist() == [1.0, 1.0, 1.0]
    assert tracker.floating().tolist() == []


@pytest.mark.parametrize("offset", range(10))
def test_duty_factor_slightly_below_0_2_is_floating(offset):
    tracker = _two_of_ten(4, 2, offset, shrink=1e-9)
    duty = tracker.duty_factors()
    assert tracker.full
    assert 0.2 - 1e-8 < duty[1] < 0.2
    assert tracker.floating().tolist() == [2]


def test_one_foot_of_a_segment_does_not_decide_alone():
    """Duty factor is the mean over the two feet: left 0.3 and right 0.1 read 0.2."""
    tracker = DutyFactorTracker(3)
    for k in range(11):
        c = np.ones(6, bool)
        c[2] = k in (1, 2, 3)      # segment 2 left: 3 of 10
        c[3] = k == 4              # segment 2 right: 1 of 10
        tracker.add(k * STEP, c)
    assert tracker.duty_factors()[1] == pytest.approx(0.2, abs=1e-12)


# ---------------------------------------------------------------------------------------
# No floating segment before a full window; every silent segment floats after one.
# ---------------------------------------------------------------------------------------

@given(start=st.floats(-100, 100), steps=st.lists(st.floats(1e-3, 1.0), min_size=1, max_size=40),
       n=st.integers(3, 8))
def test_no_floating_segment_before_a_full_window(start, steps, n):
    tracker = DutyFactorTracker(n)
    tracker.add(start, np.zeros(2 * n, bool))
    phase = start
    for step in steps:
        phase += step
        tracker.add(phase, np.zeros(2 * n, bool))     # no foot ever touches
        if phase - start < TWO_PI:
            assert not tracker.full
            assert tracker.floating().size == 0
        else:
            assert tracker.full
            assert tracker.floating().tolist() == list(range(1, n + 1))


def test_duty_factor_is_nan_before_any_step_and_nothing_floats():
    tracker = DutyFactorTracker(3)
    assert np.isnan(tracker.duty_factors()).all()
    tracker.add(1.0, np.zeros(6, bool))
    assert np.isnan(tracker.duty_factors()).all()
    assert tracker.floating().size == 0


contacts = st.lists(st.booleans(), min_size=6, max_size=6)


@given(start=st.floats(-10, 10),
       rows=st.lists(st.tuples(st.floats(1e-3, 0.5), contacts), min_size=2, max_size=60))
def test_duty_factor_equals_phase_weighted_reference(start, rows):
    tracker = DutyFactorTracker(3)
    phases, cs = [start], [np.zeros(6, bool)]
    tracker.add(start, cs[0])
    for step, c in rows:
        phases.append(phases[-1] + step)
        cs.append(np.array(c))
        tracker.add(phases[-1], cs[-1])
    last = phases[-1]
    horizon = last - TWO_PI
    num, den = np.zeros(6), 0.0
    for i in range(1, len(phases)):
        if phases[i] > horizon:                   # the step ending at phases[i] is in the window
            w = phases[i] - phases[i - 1]
            num += w * cs[i]
            den += w
    expected = (num / den).reshape(3, 2).mean(axis=1)
    np.testing.assert_allclose(tracker.duty_factors(), expected, atol=1e-9)
    assert np.all((tracker.duty_factors() >= 0) & (tracker.duty_factors() <= 1))


@given(start=st.floats(-10, 10),
       rows=st.lists(st.tuples(st.floats(0.01, 0.2), contacts), min_size=2, max_size=20),
       split=st.data())
def test_splitting_a_step_with_the_same_contact_leaves_duty_unchanged(start, rows, split):
    """Phase weighting: an extra sample inside a step, with that step's contact state,
    changes nothing (inside one window, before any sample leaves it)."""
    i = split.draw(st.integers(0, len(rows) - 1), label="split step")
    frac = split.draw(st.floats(0.1, 0.9), label="where")
    a, b = DutyFactorTracker(3), DutyFactorTracker(3)
    for t in (a, b):
        t.add(start, np.zeros(6, bool))
    phase = start
    for k, (step, c) in enumerate(rows):
        c = np.array(c)
        if k == i:
            b.add(phase + frac * step, c)
        phase += step
        a.add(phase, c)
        b.add(phase, c)
    np.testing.assert_allclose(a.duty_factors(), b.duty_factors(), atol=1e-12)


class _DequeTracker:
    """The duty-factor window as it was first written (a deque of samples and numpy
    sums): the arithmetic the compiled ring buffer must repeat bit for bit."""

    def __init__(self, n, window=TWO_PI):
        from collections import deque
        self.samples, self.sum, self.weight, self.last, self.window = deque(), np.zeros(2 * n), 0.0, None, window

    def add(self, phase, contact):
        step = 0.0 if self.last is None else phase - self.last
        self.last = phase
        c = contact.astype(float)
        self.samples.append((phase, step, c))
        self.sum += step * c
        self.weight += step
        while self.samples and self.samples[0][0] <= phase - self.window:
            _, w, old = self.samples.popleft()
            self.sum -= w * old
            self.weight -= w

    def duty_factors(self):
        if self.weight <= 0.0:
            return np.full(self.sum.size // 2, np.nan)
        per_foot = np.minimum(np.maximum(self.sum / self.weight, 0.0), 1.0)
        return (per_foot[0::2] + per_foot[1::2]) * 0.5


@given(start=st.floats(-10, 10), window=st.floats(0.05, 20.0),
       rows=st.lists(st.tuples(st.floats(1e-3, 0.5), contacts), min_size=1, max_size=80))
def test_duty_factor_is_bit_equal_to_the_deque_window(start, window, rows):
    tracker, reference = DutyFactorTracker(3, SensingConfig(window=window)), _DequeTracker(3, window)
    phase = start
    for step, c in rows:
        phase += step
        tracker.add(phase, np.array(c))
        reference.add(phase, np.array(c))
        np.testing.assert_array_equal(tracker.duty_factors(), reference.duty_factors())


@given(start=st.floats(-10, 10), window=st.floats(0.05, 20.0), below=st.integers(1, 1023),
       rows=st.lists(st.tuples(st.floats(1e-3, 0.5), st.lists(st.integers(0, 1023), min_size=6, max_size=6)),
                     min_size=1, max_size=80))
def test_duty_from_raw_counts_is_bit_equal_to_duty_from_foot_contact(start, window, below, rows):
    """add_counts (the threshold inside the compiled call) equals add(foot_contact(counts))."""
    config = SensingConfig(window=window, contact_below=below)
    from_counts, from_contact = DutyFactorTracker(3, config), DutyFactorTracker(3, config)
    phase = start
    for step, counts in rows:
        phase += step
        counts = np.array(counts, dtype=np.int64)
        from_counts.add_counts(phase, counts)
        from_contact.add(phase, foot_contact(counts, config))
        np.testing.assert_array_equal(from_counts.latest, from_contact.duty_factors())
        assert from_counts.floating().tolist() == from_contact.floating().tolist()


def test_the_window_grows_past_its_first_capacity_and_keeps_every_sample():
    """Sparse samples first (the ring wraps round), then dense ones (more samples in the
    window than the first capacity holds: it grows while wrapped)."""
    tracker, reference = DutyFactorTracker(2, SensingConfig(window=6.0)), _DequeTracker(2, 6.0)
    rng = np.random.default_rng(0)
    steps = [0.05] * 1000 + [0.004] * 2000
    phase = 0.0
    for step in steps:
        phase += step
        c = rng.random(4) < 0.3
        tracker.add(phase, c)
        reference.add(phase, c)
        np.testing.assert_array_equal(tracker.duty_factors(), reference.duty_factors())
    assert tracker._phases.size > DutyFactorTracker._INITIAL_CAPACITY


def test_reset_forgets_everything():
    tracker = _two_of_ten(3, 2, shrink=1e-9)
    assert tracker.floating().size
    tracker.reset()
    assert not tracker.full and tracker.floating().size == 0
    assert np.isnan(tracker.duty_factors()).all()


# ---------------------------------------------------------------------------------------
# The controller sees the same boundaries (feet through raw counts).
# ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("count, floats", [(50, True), (49, False)])
def test_feedback_controller_duty_from_raw_counts(paper, count, floats):
    """Capacitance 50 is not contact, 49 is: a segment whose feet read 50 floats."""
    layout = JointLayout.from_design(paper)
    n = 2 * paper.n_segments
    ctrl = FeedbackController(paper)
    for k in range(50):
        cap = [0] * n
        cap[2:4] = [count, count]                      # segment 2
        ctrl.update(SensorFrame.checked(layout, 0.075 * k, k * math.pi / 20,
                                        np.zeros(len(layout)), [0, 0], cap))
    assert ctrl.duty.full
    duty = ctrl.log.arrays()["duty"][-1]
    assert duty[1] == (0.0 if floats else 1.0)
    assert (ctrl.duty.floating().tolist() == [2]) is floats


# ---------------------------------------------------------------------------------------
# The controller package stays light.
# ---------------------------------------------------------------------------------------

def test_import_controller_loads_no_simulator_or_solver():
    code = ("import sys, controller\n"
            "heavy = sorted(m for m in sys.modules if m.split('.')[0] in ('mujoco', 'pinocchio', 'casadi'))\n"
            "print(','.join(heavy))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
