"""Bad input: malformed sensor frames are rejected with a SensorError naming the field;
out-of-order frames are held, flagged, and leave the controller's state untouched."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller import (FeedbackController, JointLayout, OpenLoopController, SensorError,
                        SensorFrame)
from controller.plant import CAPACITANCE_MAX, FSR_MAX


@pytest.fixture(scope="module")
def layout(paper):
    return JointLayout.from_design(paper)


def _ok(layout):
    return dict(time=1.0, phase=2.0, joints=np.zeros(len(layout)), fsr=[0, 0],
                capacitance=[0] * (2 * layout.n_segments))


def _check(layout, **changes):
    args = _ok(layout)
    args.update(changes)
    return SensorFrame.checked(layout, **args)


# ---------------------------------------------------------------------------------------
# SensorFrame.checked
# ---------------------------------------------------------------------------------------

def test_valid_frame_is_normalised(layout):
    n = 2 * layout.n_segments
    f = _check(layout, time=np.float32(1.5), phase=3, joints=[0.1] * len(layout),
               fsr=np.array([300, 1023], np.uint16), capacitance=[49.0, 50.0] * (n // 2))
    assert isinstance(f.time, float) and isinstance(f.phase, float)
    assert f.joints.dtype == float and f.joints.shape == (len(layout),)
    assert f.fsr.dtype == np.int64 and f.fsr.tolist() == [300, 1023]
    assert f.capacitance.dtype == np.int64 and f.capacitance.tolist() == [49, 50] * (n // 2)


@given(data=st.data(), bad=st.sampled_from([math.nan, math.inf, -math.inf]))
def test_non_finite_joint_names_the_joint(layout, data, bad):
    idx = data.draw(st.sets(st.integers(0, len(layout) - 1), min_size=1, max_size=3), label="joints")
    q = np.zeros(len(layout))
    q[list(idx)] = bad
    with pytest.raises(SensorError) as err:
        _check(layout, joints=q)
    msg = str(err.value)
    assert "joints" in msg
    for i in idx:
        assert layout.names[i] in msg
    named = msg.split("non-finite ", 1)[1].split(", ")          # exactly the bad joints
    assert named == [layout.names[i] for i in sorted(idx)]


@pytest.mark.parametrize("field", ["time", "phase"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, np.float64("nan")])
def test_non_finite_time_or_phase(layout, field, bad):
    with pytest.raises(SensorError, match=field):
        _check(layout, **{field: bad})


@pytest.mark.parametrize("field", ["time", "phase"])
@pytest.mark.parametrize("bad", ["1.0", None, True, [1.0], np.array([1.0])])
def test_non_number_time_or_phase(layout, field, bad):
    with pytest.raises(SensorError, match=field):
        _check(layout, **{field: bad})


def _counts_field(layout, field, values):
    size = 2 if field == "fsr" else 2 * layout.n_segments
    arr = [0] * size
    arr[: len(values)] = values
    return arr


@pytest.mark.parametrize("field, top", [("fsr", FSR_MAX), ("capacitance", CAPACITANCE_MAX)])
@given(data=st.data())
def test_counts_out_of_range(layout, field, top, data):
    bad = data.draw(st.one_of(st.integers(-10**6, -1), st.integers(top + 1, 10**6)), label="count")
    as_float = data.draw(st.booleans(), label="as float")
    values = _counts_field(layout, field, [float(bad) if as_float else bad])
    with pytest.raises(SensorError, match=field):
        _check(layout, **{field: values})


@pytest.mark.parametrize("field, top", [("fsr", FSR_MAX), ("capacitance", CAPACITANCE_MAX)])
def test_counts_range_boundaries(layout, field, top):
    for good in (0, top):
        _check(layout, **{field: _counts_field(layout, field, [good])})
    for bad in (-1, top + 1):
        with pytest.raises(SensorError, match=field):
            _check(layout, **{field: _counts_field(layout, field, [bad])})


@pytest.mark.parametrize("field", ["fsr", "capacitance"])
@given(value=st.floats(0.0, 1023.0).filter(lambda v: v != round(v)))
def test_non_integer_float_counts(layout, field, value):
    with pytest.raises(SensorError, match=field):
        _check(layout, **{field: _counts_field(layout, field, [value])})


@pytest.mark.filterwarnings("ignore:invalid value encountered in cast:RuntimeWarning")
@pytest.mark.parametrize("field", ["fsr", "capacitance"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 1e300])
def test_non_finite_or_huge_float_counts(layout, field, bad):
    with pytest.raises(SensorError, match=field):
        _check(layout, **{field: _counts_field(layout, field, [bad])})


@pytest.mark.parametrize("field", ["fsr", "capacitance"])
@pytest.mark.parametrize("bad", ["bool", "300", None])
def test_non_numeric_counts(layout, field, bad):
    values = _counts_field(layout, field, [bad])
    if bad == "bool":
        values = np.zeros(len(values), bool)   # an all-bool array is not counts
    with pytest.raises(SensorError, match=field):
        _check(layout, **{field: values})


def test_wrong_shapes(layout):
    n, J = 2 * layout.n_segments, len(layout)
    cases = {
        "joints": [np.zeros(J - 1), np.zeros(J + 1), np.zeros((1, J)), np.zeros((J, 1)), 0.0, []],
        "fsr": [[0], [0, 0, 0], [[0, 0]], [[0], [0]], 0, []],
        "capacitance": [[0] * (n - 1), [0] * (n + 1), [[0] * n], 0, []],
    }
    for field, bads in cases.items():
        for bad in bads:
            with pytest.raises(SensorError, match=field):
                _check(layout, **{field: bad})


@pytest.mark.parametrize("field, bad", [
    ("joints", "ragged"), ("joints", "strings"), ("joints", None), ("fsr", [[0, 0], [0]]),
    ("fsr", ["a", "b"]), ("capacitance", "ragged"), ("capacitance", object()),
])
def test_ragged_or_non_numeric_input_is_sensor_error(layout, field, bad):
    size = len(layout) if field == "joints" else 2 * layout.n_segments
    if bad == "ragged":
        bad = [[0, 0]] + [[0]] * (size - 1)
    elif bad == "strings":
        bad = ["a"] * len(layout)
    with pytest.raises(SensorError, match=field):
        _check(layout, **{field: bad})


@pytest.mark.parametrize("field", ["time", "phase"])
def test_clock_range(layout, field):
    """Time and phase beyond MAX_CLOCK are rejected (the controllers' trigonometry needs
    them far from overflow); the limit itself is accepted."""
    from controller.plant import MAX_CLOCK
    for good in (MAX_CLOCK, -MAX_CLOCK):
        _check(layout, **{field: good})
    for bad in (math.nextafter(MAX_CLOCK, math.inf), -1e308, 1e308):
        with pytest.raises(SensorError, match=field):
            _check(layout, **{field: bad})


def test_sensor_error_is_a_value_error():
    assert issubclass(SensorError, ValueError)


# ---------------------------------------------------------------------------------------
# Out-of-order frames.
# ---------------------------------------------------------------------------------------

@st.composite
def frames(draw, layout, min_frames=2, max_frames=30):
    """Valid frames, time and phase increasing; joints and counts from a drawn seed
    (head pitch, antenna and FSR drawn directly), to keep the input small."""
    n = draw(st.integers(min_frames, max_frames))
    t, p = draw(st.floats(-10, 10)), draw(st.floats(-10, 10))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    fsr_count = st.one_of(st.integers(0, 1023), st.integers(290, 310))
    out = []
    for _ in range(n):
        q = rng.uniform(-1.5, 1.5, len(layout))
        q[layout.pitch_index(1)] = draw(st.floats(-1.5, 1.5))
        q[layout.antenna] = draw(st.floats(-1.5, 1.5))
        cap = np.where(rng.random(2 * layout.n_segments) < 0.5, rng.integers(0, 60, 2 * layout.n_segments),
                       rng.integers(0, 1024, 2 * layout.n_segments))
        out.append(SensorFrame.checked(layout, t, p, q, list(draw(st.tuples(fsr_count, fsr_count))), cap))
        t += draw(st.floats(1e-3, 0.3))
        p += draw(st.floats(1e-3, 1.0))
    return out


@st.composite
def out_of_order(draw, layout, previous: SensorFrame):
    """A valid frame that is not later than ``previous``: earlier or equal time, or a later
    time with an earlier phase."""
    kind = draw(st.sampled_from(["same time", "earlier time", "earlier phase"]))
    if kind == "same time":
        t, p = previous.time, draw(st.floats(previous.phase - 5, previous.phase + 5))
    elif kind == "earlier time":
        t, p = previous.time - draw(st.floats(1e-6, 5)), draw(st.floats(previous.phase - 5, previous.phase + 5))
    else:
        t, p = previous.time + draw(st.floats(1e-6, 5)), previous.phase - draw(st.floats(1e-6, 5))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    return SensorFrame.checked(layout, t, p, rng.uniform(-1.5, 1.5, len(layout)),
                               rng.integers(0, 1024, 2), rng.integers(0, 1024, 2 * layout.n_segments))


def _state(ctrl):
    if isinstance(ctrl, FeedbackController):
        H, Z = ctrl.estimator.history
        return (H.tolist(), Z.tolist(), ctrl.duty.duty_factors().tolist(), ctrl.duty.full,
                ctrl._head_angle, ctrl._pitch_joint, ctrl._next_decision)
    return ()


@settings(max_examples=40)
@given(data=st.data(), cls=st.sampled_from([FeedbackController, OpenLoopController]))
def test_out_of_order_frame_is_held_and_changes_nothing(paper, layout, data, cls):
    seq = data.draw(frames(layout), label="frames")
    i = data.draw(st.integers(1, len(seq) - 1), label="insert before")
    n_bad = data.draw(st.integers(1, 3), label="bad frames")
    a, b = cls(paper), cls(paper)
    for frame in seq[:i]:
        ta, tb = a.update(frame), b.update(frame)
        assert np.array_equal(ta.positions, tb.positions)
    previous = ta
    state = _state(a)
    for _ in range(n_bad):
        bad = data.draw(out_of_order(layout, seq[i - 1]), label="bad frame")
        held = a.update(bad)
        assert held.held is True
        assert np.array_equal(held.positions, previous.positions)
        assert held.positions is not previous.positions
        row = a.log.records()[-1]
        assert row["flag"] == "out-of-order"
        assert row["time"] == bad.time and row["decision"] == False      # noqa: E712
        np.testing.assert_equal(_state(a), state)       # NaN == NaN here
    for frame in seq[i:]:
        ta, tb = a.update(frame), b.update(frame)
        assert not ta.held
        assert np.array_equal(ta.positions, tb.positions)
        np.testing.assert_equal(_state(a), _state(b))
    rows_a = [r for r in a.log.records() if r["flag"] != "out-of-order"]
    rows_b = b.log.records()
    assert len(rows_a) == len(rows_b) == len(seq)
    for ra, rb in zip(rows_a, rows_b):
        for key in ("time", "phase", "decision", "branch", "floating", "pitch_joint", "flag"):
            assert ra[key] == rb[key]
        np.testing.assert_array_equal(ra["duty"], rb["duty"])
        np.testing.assert_array_equal([ra["head_angle"], ra["z_max"], ra["z_min"], ra["pitch_angle"]],
                                      [rb["head_angle"], rb["z_max"], rb["z_min"], rb["pitch_angle"]])


def test_out_of_order_held_after_decisions(paper, layout):
    """A concrete run: feedback controller past warm-up, then a stale frame."""
    ctrl = FeedbackController(paper)
    n = 2 * paper.n_segments
    q = np.zeros(len(layout))
    q[layout.pitch_index(1)] = 0.3
    last = None
    for k in range(60):
        last = ctrl.update(SensorFrame.checked(layout, 0.05 * k, 0.1 * k, q, [1000, 0], [0] * n))
    assert ctrl.log.records()[-1]["branch"] == "raise"
    stale = SensorFrame.checked(layout, 0.05 * 59, 0.1 * 59 + 1.0, q, [0, 0], [1023] * n)
    held = ctrl.update(stale)
    assert held.held and np.array_equal(held.positions, last.positions)
    assert ctrl.log.records()[-1]["flag"] == "out-of-order"
    assert len(ctrl.log) == 61


@pytest.mark.parametrize("cls", [FeedbackController, OpenLoopController])
def test_a_paused_gait_is_in_order(paper, layout, cls):
    """The documented rule: time must increase, phase must not decrease; a later frame at
    the same phase (the gait paused) is used, an earlier phase is held."""
    ctrl = cls(paper)
    n = 2 * paper.n_segments
    for k in range(5):
        ctrl.update(SensorFrame.checked(layout, 0.1 * k, 0.2 * k, np.zeros(len(layout)), [0, 0], [0] * n))
    paused = ctrl.update(SensorFrame.checked(layout, 1.0, 0.2 * 4, np.zeros(len(layout)), [1000, 0], [0] * n))
    assert not paused.held and ctrl.log.records()[-1]["flag"] == ""
    back = ctrl.update(SensorFrame.checked(layout, 1.1, 0.2 * 3, np.zeros(len(layout)), [1000, 0], [0] * n))
    assert back.held and ctrl.log.records()[-1]["flag"] == "out-of-order"


def test_reset_then_any_first_frame_is_in_order(paper, layout):
    n = 2 * paper.n_segments
    for cls in (FeedbackController, OpenLoopController):
        ctrl = cls(paper)
        ctrl.update(SensorFrame.checked(layout, 5.0, 5.0, np.zeros(len(layout)), [0, 0], [0] * n))
        ctrl.reset()
        t = ctrl.update(SensorFrame.checked(layout, -5.0, -5.0, np.zeros(len(layout)), [0, 0], [0] * n))
        assert not t.held and len(ctrl.log) == 1 and ctrl.log.records()[0]["flag"] == ""


def test_log_rows_and_keywords_agree_and_a_short_row_is_refused():
    from controller.log import COLUMNS, DecisionLog
    values = dict(time=0.1, phase=0.2, decision=True, branch="raise", z_max=0.05, z_min=math.nan, hits=3,
                  samples=8, duty=np.array([1.0, 0.5]), floating=2, pitch_joint=1, head_angle=0.3,
                  pitch_angle=-0.5, flag="")
    by_name, by_row = DecisionLog(), DecisionLog()
    by_name.append(**values)
    by_row.append_row(*(values[name] for name in COLUMNS))
    assert by_name.records() == by_row.records()
    assert by_row.arrays()["duty"].shape == (1, 2) and len(by_row) == 1
    with pytest.raises(ValueError, match="14 values"):
        by_row.append_row(0.1, 0.2)
    assert DecisionLog().arrays()["time"].size == 0
