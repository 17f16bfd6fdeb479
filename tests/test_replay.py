"""Recorded sensor frames (controller.recording), offline replay (controller.replay) and
``climbcap replay`` (controller.cli): round trip, exact replay, summary, CSV, bad input."""

from __future__ import annotations

import csv
import gzip
import json
import math

import numpy as np
import pytest

from climbcap.design_io import save_design
from climbcap.gait import PAPER_GAIT, GaitTemplate
from controller import FeedbackController, JointLayout, OpenLoopController, SensorError, SensorFrame
from controller import probe_angle, tip_height
from controller.recording import (FORMAT, RecordingError, RecordingFrameError, read_frames,
                                  write_frames)
from controller.replay import replay
from cli_run import run

RATE = 100.0          # Hz
CYCLES = 3
HIT, VOID = 600, 0     # FSR counts
STANCE, SWING = 3, 250  # capacitance counts


def synthetic_frames(design, cycles: int = CYCLES, lifted_segment: int | None = None):
    """Frames of the open-loop gait on flat ground: template angles, the antenna probing,
    FSR hits when the tip is below the ground, capacitance from the stance pattern.
    ``lifted_segment``: that segment's feet never touch (it floats)."""
    layout = JointLayout.from_design(design)
    N = design.n_segments
    template = GaitTemplate(PAPER_GAIT, N)
    a = design.head_joint_height
    head = layout.pitch_index(1)
    frames = []
    for i in range(int(cycles * PAPER_GAIT.period * RATE)):
        t = i / RATE
        phase = 2.0 * math.pi * t / PAPER_GAIT.period
        q = template.vector(phase)
        q[layout.antenna] = probe_angle(phase)
        z = tip_height(q[head], q[layout.antenna], design.head.length, design.antenna.length)
        fsr = [HIT, HIT] if z < -a else [VOID, VOID]
        stance = template.pose(phase).stance[0]                   # (N, 2)
        cap = np.where(stance, STANCE, SWING).reshape(-1)
        if lifted_segment is not None:
            cap[2 * (lifted_segment - 1): 2 * lifted_segment] = SWING
        frames.append(SensorFrame.checked(layout, t, phase, q, fsr, cap))
    return layout, frames


@pytest.fixture(scope="module")
def flat(paper):
    return synthetic_frames(paper)


@pytest.fixture
def log_path(tmp_path, paper, flat):
    layout, frames = flat
    return write_frames(tmp_path / "flat.jsonl", layout, frames, design=paper, source="sim")


_run = run


def _one_error(code, out, err, *needles):
    assert code == 2
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("climbcap: error: ")
    for needle in needles:
        assert needle in lines[0], (needle, err)


def _frames_equal(a: SensorFrame, b: SensorFrame) -> bool:
    return (a.time == b.time and a.phase == b.phase and np.array_equal(a.joints, b.joints)
            and np.array_equal(a.fsr, b.fsr) and np.array_equal(a.capacitance, b.capacitance))


# ------------------------------------------------------------------ file format
def test_round_trip(log_path, paper, flat):
    layout, frames = flat
    rec = read_frames(log_path)
    assert rec.format == FORMAT and rec.version == 1 and rec.source == "sim"
    assert rec.n_segments == paper.n_segments and rec.joint_names == layout.names
    assert rec.design == paper and rec.layout.names == layout.names
    assert len(rec.frames) == len(frames) == CYCLES * 300
    assert all(_frames_equal(a, b) for a, b in zip(rec.frames, frames))
    lines = log_path.read_text(encoding="utf-8").splitlines()
    header = json.loads(lines[0])
    assert header["format"] == FORMAT and header["joint_names"] == list(layout.names)
    assert set(json.loads(lines[1])) == {"t", "phase", "q", "fsr", "cap"}


def test_round_trip_without_design_and_gzip(tmp_path, flat):
    layout, frames = flat
    path = write_frames(tmp_path / "f.jsonl.gz", layout, frames[:50], gait=PAPER_GAIT)
    with gzip.open(path, "rt", encoding="utf-8") as fh:
        assert json.loads(fh.readline())["design"] is None
    rec = read_frames(path)
    assert rec.design is None and rec.gait == PAPER_GAIT and rec.source == ""
    assert all(_frames_equal(a, b) for a, b in zip(rec.frames, frames[:50]))


def test_write_validates(tmp_path, paper, flat):
    layout, frames = flat
    bad = SensorFrame(0.0, 0.0, frames[0].joints, np.array([0, 2000]), frames[0].capacitance)
    with pytest.raises(SensorError, match="frame 1: fsr"):
        write_frames(tmp_path / "x.jsonl", layout, [frames[0], bad])
    with pytest.raises(ValueError, match="segments"):
        write_frames(tmp_path / "x.jsonl", layout, frames, design=paper.replace(n_segments=4))


def _lines(path):
    return path.read_text(encoding="utf-8").splitlines()


def _rewrite(path, lines):
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def test_read_errors(tmp_path, log_path, paper):
    with pytest.raises(RecordingError, match="no such file"):
        read_frames(tmp_path / "nope.jsonl")
    lines = _lines(log_path)

    p = _rewrite(tmp_path / "a.jsonl", lines[:5] + ["{not json"] + lines[5:])
    with pytest.raises(RecordingError, match=r"a\.jsonl: line 6: not JSON"):
        read_frames(p)

    frame = json.loads(lines[3])
    del frame["cap"]
    p = _rewrite(tmp_path / "b.jsonl", lines[:3] + [json.dumps(frame)])
    with pytest.raises(RecordingError, match=r"line 4: frame has no 'cap'"):
        read_frames(p)

    header = json.loads(lines[0])
    header["version"] = 2
    p = _rewrite(tmp_path / "c.jsonl", [json.dumps(header)] + lines[1:])
    with pytest.raises(RecordingError, match="line 1: unsupported version 2"):
        read_frames(p)

    header = json.loads(lines[0])
    header["version"] = 1.0                                    # "the integer 1"
    p = _rewrite(tmp_path / "c1.jsonl", [json.dumps(header)] + lines[1:])
    with pytest.raises(RecordingError, match=r"line 1: unsupported version 1\.0"):
        read_frames(p)

    # numbers JSON allows but a float cannot hold, or the parser refuses: each a one-line error
    big = "1" + "0" * 400
    frame = json.loads(lines[3])
    p = _rewrite(tmp_path / "e.jsonl", lines[:3] + [json.dumps(frame).replace('"t": ', f'"t": {big}, "x": ', 1)])
    with pytest.raises(RecordingError, match=r"line 4: t \(time\) must be finite, got an integer of 401 digits"):
        read_frames(p)
    p = _rewrite(tmp_path / "f.jsonl", lines[:3] + ['{"t": 1' + "0" * 5000 + "}"])
    with pytest.raises(RecordingError, match=r"line 4: not JSON this reader takes: Exceeds the limit"):
        read_frames(p)
    p = _rewrite(tmp_path / "g.jsonl", lines[:3] + ["[" * 100000 + "]" * 100000])
    with pytest.raises(RecordingError, match=r"line 4: not JSON this reader takes: maximum recursion depth"):
        read_frames(p)
    header = json.loads(lines[0])
    header["design"]["mu"] = 0
    p = _rewrite(tmp_path / "h.jsonl", [json.dumps(header).replace('"mu": 0', f'"mu": {big}')] + lines[1:])
    with pytest.raises(RecordingError, match=r"line 1: design: mu must be finite, got an integer of 401 digits"):
        read_frames(p)

    header = json.loads(lines[0])
    header["joint_names"][0] = "yaw_1"
    p = _rewrite(tmp_path / "d.jsonl", [json.dumps(header)] + lines[1:])
    with pytest.raises(RecordingError, match="joint_names do not match.*'yaw_1'"):
        read_frames(p)
    # the layout of a design given by the caller
    with pytest.raises(RecordingError, match="joint_names do not match"):
        read_frames(log_path, paper.replace(n_segments=4))

    frame = json.loads(lines[2])
    frame["cap"][3] = 2000
    p = _rewrite(tmp_path / "e.jsonl", lines[:2] + [json.dumps(frame)])
    with pytest.raises(RecordingFrameError, match=r"line 3: cap \(capacitance\) must be counts in 0..1023") as info:
        read_frames(p)
    assert isinstance(info.value, SensorError) and isinstance(info.value, RecordingError)

    p = tmp_path / "f.jsonl"
    p.write_bytes(b"")
    with pytest.raises(RecordingError, match="empty"):
        read_frames(p)


# ------------------------------------------------------------------ replay
def test_replay_equals_live_updates(paper, flat, log_path):
    layout, frames = flat
    live = FeedbackController(paper, PAPER_GAIT)
    direct = [live.update(f) for f in frames]
    result = replay(read_frames(log_path), FeedbackController(paper, PAPER_GAIT))
    assert result.targets.shape == (len(frames), len(layout))
    assert np.array_equal(result.targets, np.array([t.positions for t in direct]))
    assert np.array_equal(result.held, [t.held for t in direct])
    assert len(result.log) == len(frames)
    a, b = result.log.arrays(), live.log.arrays()
    for name in a:
        assert np.array_equal(a[name], b[name], equal_nan=a[name].dtype.kind == "f"), name
    # a used controller is reset first, so a second replay is identical
    controller = FeedbackController(paper, PAPER_GAIT)
    replay(frames, controller)
    again = replay(frames, controller)
    assert np.array_equal(again.targets, result.targets) and len(again.log) == len(frames)


def test_summary_flat_ground(paper, flat):
    layout, frames = flat
    s = replay(frames, FeedbackController(paper, PAPER_GAIT)).summary()
    assert s["frames"] == len(frames)
    assert s["duration_s"] == pytest.approx((len(frames) - 1) / RATE)
    assert s["gait_cycles"] == pytest.approx(CYCLES, abs=0.01)
    # one decision per quarter cycle after the first antenna window
    assert 4 * CYCLES - 2 <= s["decisions"] <= 4 * CYCLES
    assert s["head_branches"][0] == "warm-up"
    assert set(s["head_branches"][1:]) <= {"raise", "follow", "no-hit"} and len(s["head_branches"]) > 1
    assert all(a != b for a, b in zip(s["head_branches"], s["head_branches"][1:]))
    assert s["floating_segments"] == [] and s["pitch_joints"] == []   # every segment steps
    assert -90 <= s["head_angle_min_deg"] <= s["head_angle_max_deg"] <= 90
    assert s["held"] == 0 and s["flagged"] == 0
    json.dumps(s, allow_nan=False)


def test_summary_floating_and_out_of_order(paper):
    layout, frames = synthetic_frames(paper, cycles=2, lifted_segment=3)
    frames.insert(400, frames[399])                 # a repeated frame: not later than the last
    s = replay(frames, FeedbackController(paper, PAPER_GAIT)).summary()
    assert s["floating_segments"] == [3] and s["pitch_joints"] == [2]
    assert s["held"] == 1 and s["flagged"] == 1 and s["flags"] == {"out-of-order": 1}

    flat_s = replay(frames, OpenLoopController(paper, PAPER_GAIT, vertical=False)).summary()
    assert flat_s["head_branches"] == ["open-loop"] and flat_s["decisions"] == 0
    assert flat_s["head_angle_max_deg"] == flat_s["head_angle_min_deg"] == 0.0


# ------------------------------------------------------------------ CLI
def test_cli_summary_json_csv(capsys, tmp_path, log_path, paper):
    code, out, err = _run(capsys, "replay", str(log_path))
    assert code == 0 and err == ""
    assert "900" in out and "decisions" in out and "head branches" in out and "warm-up" in out
    assert '"paper"' in out

    code, out, err = _run(capsys, "replay", str(log_path), "--json")
    assert code == 0
    s = json.loads(out)
    assert s["frames"] == 900 and s["design"] == "paper" and s["controller"] == "FeedbackController"

    target = tmp_path / "out.csv"
    code, out, err = _run(capsys, "replay", str(log_path), "--out", str(target),
                          "--controller", "open-loop")
    assert code == 0 and "wrote" in err and "open-loop" in out
    with open(target, newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        rows = list(reader)
    assert len(rows) == 900
    layout = JointLayout.from_design(paper)
    names = reader.fieldnames
    assert names[:2] == ["time", "phase"] and list(names[2:2 + len(layout)]) == list(layout.names)
    assert len(set(names)) == len(names)
    for col in ("held", "decision", "branch", "floating", "pitch_joint", "head_angle", "flag",
                *(f"duty_{k}" for k in range(1, paper.n_segments + 1))):
        assert col in names, col
    assert "duty" not in names
    assert float(rows[10]["time"]) == pytest.approx(0.1)
    assert rows[10]["branch"] == "open-loop"
    expected = OpenLoopController(paper, PAPER_GAIT).update(read_frames(log_path).frames[10])
    assert [float(rows[10][n]) for n in layout.names] == expected.positions.tolist()


def test_cli_design_option(capsys, tmp_path, flat, paper):
    layout, frames = flat
    path = write_frames(tmp_path / "nodesign.jsonl", layout, frames[:100])   # paper preset by default
    code, out, _ = _run(capsys, "replay", str(path), "--controller", "open-loop-flat")
    assert code == 0 and '"paper"' in out
    design_file = save_design(paper.replace(name="mine"), tmp_path / "mine.toml")
    code, out, _ = _run(capsys, "replay", str(path), "--design", str(design_file))
    assert code == 0 and '"mine"' in out
    code, out, err = _run(capsys, "replay", str(path), "--design", str(tmp_path / "nope.toml"))
    _one_error(code, out, err, "nope.toml", "no such file")
    short = save_design(paper.replace(n_segments=4), tmp_path / "short.toml")
    code, out, err = _run(capsys, "replay", str(path), "--design", str(short))
    _one_error(code, out, err, "line 1", "joint_names do not match")


def _frame_line(lines, index, **changes):
    frame = json.loads(lines[index])
    for key, (pos, value) in changes.items():
        frame[key][pos] = value
    return json.dumps(frame)          # float("nan") is written as the JSON NaN token


@pytest.mark.parametrize("case, needles", [
    ("missing", ["nope.jsonl", "no such file"]),
    ("not-json", ["line 7", "not JSON"]),
    ("nan", ["line 4", "q (joints) must be finite", "body_yaw_1"]),
    ("count", ["line 3", "fsr must be counts in 0..1023", "2000"]),
    ("format", ["line 1", "format", "climbcap-frames"]),
])
def test_cli_bad_input(capsys, tmp_path, log_path, case, needles):
    lines = _lines(log_path)[:20]
    path = tmp_path / "bad.jsonl"
    if case == "missing":
        path = tmp_path / "nope.jsonl"
    elif case == "not-json":
        _rewrite(path, lines[:6] + ['{"t": 1.0,'] + lines[6:])
    elif case == "nan":
        line = _frame_line(lines, 3, q=(0, float("nan")))
        assert "NaN" in line
        _rewrite(path, lines[:3] + [line] + lines[4:])
    elif case == "count":
        _rewrite(path, lines[:2] + [_frame_line(lines, 2, fsr=(1, 2000))] + lines[3:])
    elif case == "format":
        header = json.loads(lines[0])
        header["format"] = "climbcap-log"
        _rewrite(path, [json.dumps(header)] + lines[1:])
    code, out, err = _run(capsys, "replay", str(path))
    _one_error(code, out, err, str(path), *needles)


def test_cli_help(capsys):
    code, out, err = _run(capsys, "replay", "--help")
    assert code == 0 and err == ""
    for needle in ("LOG", "--design", "--controller", "open-loop-flat", "--out", "--json", "duty_1"):
        assert needle in out, needle
    code, out, _ = _run(capsys, "--help")
    assert "replay" in out


def test_replay_without_reset_keeps_only_its_rows(paper, flat):
    layout, frames = flat
    controller = FeedbackController(paper, PAPER_GAIT)
    first = replay(frames[:450], controller)
    rest = replay(frames[450:], controller, reset=False)
    whole = replay(frames, FeedbackController(paper, PAPER_GAIT))
    assert len(rest.log) == len(rest) == 450
    assert np.array_equal(np.vstack([first.targets, rest.targets]), whole.targets)
    assert rest.log.arrays()["branch"].tolist() == whole.log.arrays()["branch"][450:].tolist()


def test_cli_no_design_other_size_and_controller_failure(capsys, tmp_path, paper, flat):
    four = paper.replace(n_segments=4)
    layout, frames = synthetic_frames(four, cycles=0.2)
    path = write_frames(tmp_path / "four.jsonl", layout, frames)
    code, out, err = _run(capsys, "replay", str(path))
    _one_error(code, out, err, "no design", "give --design")
    assert _run(capsys, "replay", str(path), "--design", str(save_design(four, tmp_path / "4.toml")))[0] == 0

    layout, frames = flat
    lines = _lines(write_frames(tmp_path / "big.jsonl", layout, frames[:3]))
    frame = json.loads(lines[2])
    frame["phase"] = 1e308                     # finite, but beyond any clock a robot runs
    path = _rewrite(tmp_path / "big.jsonl", lines[:2] + [json.dumps(frame)])
    code, out, err = _run(capsys, "replay", str(path))
    _one_error(code, out, err, "line 3", "phase must be within", "1e+308")
