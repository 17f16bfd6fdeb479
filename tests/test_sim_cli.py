"""``climbcap sim``: one simulated trial from the command line (short trials: 0.5 cycles)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import pytest

from cli_run import assert_one_error_line, run

SHORT = ("--cycles", "0.5")


def _no_constants(name: str):
    raise AssertionError(f"JSON output contains the non-standard constant {name}")


def _sim_json(capsys, *argv: str) -> dict:
    code, out, err = run(capsys, "sim", *SHORT, "--json", *argv)
    assert code == 0, err
    return json.loads(out, parse_constant=_no_constants)


_assert_one_error_line = assert_one_error_line


def _no_trial(*args, **kwargs):
    raise AssertionError("the trial ran before the bad input was reported")


# ------------------------------------------------------------------ happy paths
@pytest.fixture(scope="module")
def box_json():
    """``climbcap sim --cycles 0.5 --json`` (default: feedback, box 0.10 m), run once."""
    import contextlib
    import io

    from climbcap.cli import main
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["sim", *SHORT, "--json"]) == 0
    return json.loads(buf.getvalue(), parse_constant=_no_constants)


def test_json_summary_of_the_default_trial(box_json, paper):
    s = box_json
    length = paper.head.length + (paper.n_segments - 1) * paper.body.segment_pitch
    assert s["outcome"] in ("success", "stuck", "timeout", "diverged")
    assert s["obstacle"] == "box:height=0.1" and s["design"] == "paper" and s["n_segments"] == 5
    assert s["controller"] == "feedback" and s["cycles"] == 0.5 and s["seed"] == 0
    assert s["top_height_m"] == pytest.approx(0.10) and s["far_x_m"] == pytest.approx(0.45)
    assert s["duration_s"] == pytest.approx(1.5, abs=0.011) and s["ticks"] == 150
    assert s["vertical_amplitude_rad"] == pytest.approx(math.pi / 9)
    assert 0.0 < s["max_head_height_m"] < 0.5
    assert len(s["final_head_m"]) == 3 and s["final_head_m"][0] < s["far_x_m"]
    assert s["success"] is (s["outcome"] == "success") and s["head_past_far_edge"] is s["success"]
    assert s["body_lengths_per_cycle"] == pytest.approx(s["speed_m_per_cycle"] / length, rel=1e-9)
    assert s["wall_time_s"] > 0 and s["real_time_factor"] == pytest.approx(1.5 / s["wall_time_s"], rel=0.02)
    assert s["versions"]["mujoco"] and s["plot"] is None and s["video"] is None


def test_human_summary(capsys):
    code, out, err = run(capsys, "sim", *SHORT, "--obstacle", "box:0.12")
    assert code == 0, err
    assert out.startswith('sim: feedback controller on design "paper" (5 segments), box:height=0.12, '
                          '0.5 cycles, seed 0')
    for needle in ("outcome", "max head height", "obstacle top 12.00 cm", "final head x",
                   "far edge 45.00 cm", "body lengths per cycle", "s wall", "x real time"):
        assert needle in out, needle


def test_flat_ground(capsys):
    s = _sim_json(capsys, "--obstacle", "none", "--controller", "open-loop")
    assert s["outcome"] == "walked" and s["obstacle"] is None
    assert s["far_x_m"] is None and s["top_height_m"] is None and s["head_past_far_edge"] is False
    assert s["forward_displacement_m"] > 0.02                 # it walks forward
    code, out, err = run(capsys, "sim", *SHORT, "--obstacle", "flat")
    assert code == 0 and "flat ground" in out and "walked" in out


def test_controller_mapping(capsys):
    flat = _sim_json(capsys, "--obstacle", "none", "--controller", "open-loop")
    wave = _sim_json(capsys, "--obstacle", "none", "--controller", "open-loop", "--vertical-wave")
    amp = _sim_json(capsys, "--obstacle", "none", "--controller", "open-loop", "--vertical-wave",
                    "--vertical-amplitude", "0.2")
    feedback = _sim_json(capsys, "--obstacle", "none", "--vertical-wave")
    assert (flat["controller"], flat["vertical_amplitude_rad"]) == ("open-loop-flat", 0.0)
    assert wave["controller"] == "open-loop" and wave["vertical_amplitude_rad"] == pytest.approx(math.pi / 9)
    assert amp["controller"] == "open-loop" and amp["vertical_amplitude_rad"] == 0.2
    assert feedback["controller"] == "feedback"                 # --vertical-wave is ignored
    assert len({tuple(s["final_centre_m"]) for s in (flat, wave, amp)}) == 3


def test_obstacle_height_and_kinds(capsys):
    assert _sim_json(capsys, "--height", "0.15")["obstacle"] == "box:height=0.15"
    s = _sim_json(capsys, "--obstacle", "cylinders", "--height", "0.2")
    assert s["obstacle"] == "cylinders:height=0.2" and s["top_height_m"] == pytest.approx(0.168, abs=1e-3)
    assert _sim_json(capsys, "--obstacle", "Box:length=0.3")["obstacle"] == "box:height=0.1,length=0.3"
    pile = _sim_json(capsys, "--obstacle", "pile", "--cycles", "0.1")
    assert pile["obstacle"] == "pile" and pile["summit_time_s"] is None
    assert pile["summit_height_m"] == pytest.approx(0.18, abs=0.005) and s["summit_height_m"] is None
    code, text, _ = run(capsys, "sim", "--obstacle", "pile", "--cycles", "0.1")
    assert code == 0 and "over the summit  never (the settled heap's top layer, 17.9" in text
    assert "over the top" not in text                             # a heap's top is its summit
    two = _sim_json(capsys, "--obstacle", "two-boxes", "--cycles", "0.1")
    assert two["top_time_s"] is None and (two["top_height_m"], two["exit_top_m"]) == (0.15, 0.13)
    code, text, _ = run(capsys, "sim", "--obstacle", "two-boxes", "--cycles", "0.1")
    assert "over the top     never (the top the head leaves by the far edge, 13.00 cm)" in text


def test_plot_and_video(tmp_path, capsys):
    pytest.importorskip("av")
    png, mp4 = tmp_path / "trial.png", tmp_path / "trial.mp4"
    code, out, err = run(capsys, "sim", "--cycles", "0.2", "--obstacle", "none", "--json",
                         "--plot", str(png), "--video", str(mp4))
    if code == 2 and "cannot render video" in err:
        pytest.skip(f"no OpenGL backend here: {err}")
    assert code == 0, err
    s = json.loads(out)
    decisions = tmp_path / "trial_decisions.png"
    assert s["plot"] == [str(png), str(decisions)] and s["video"] == str(mp4)
    for path in (png, decisions):
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert mp4.stat().st_size > 1000
    assert f"wrote {mp4}" in err


# ------------------------------------------------------------------ errors
@pytest.mark.parametrize("argv, needles", [
    (["--obstacle", "wall"], ["'wall' is not a known obstacle", "box, cylinders", "none"]),
    (["--obstacle", "box:height=-0.1"], ["box.height must be > 0 m"]),
    (["--obstacle", "box:0.1,,"], ["empty parameter"]),
    (["--obstacle", "flat:0.1"], ["takes no parameters"]),
    (["--height", "-0.1"], ["--height must be a finite number > 0 m", "'-0.1'"]),
    (["--height", "nan"], ["--height", "'nan'"]),
    (["--height", "tall"], ["--height", "'tall'"]),
    (["--height", "0.2", "--obstacle", "box:0.15"], ["both set box.height"]),
    (["--height", "0.1", "--obstacle", "pipe"], ["pipe has no height"]),
    (["--height", "0.1", "--obstacle", "two-boxes"], ["first", "second"]),
    (["--height", "0.1", "--obstacle", "none"], ["flat ground"]),
    (["--obstacle", "cylinders", "--height", "0.05"], ["cylinders.height must be >= tube_diameter"]),
    (["--controller", "pid"], ["--controller must be feedback, feedback-sim or open-loop", "'pid'"]),
    (["--controller", "open-loop-flat"], ["without --vertical-wave runs it"]),
    (["--controller", "open-loop", "--vertical-amplitude", "0.3"], ["add --vertical-wave"]),
    (["--vertical-amplitude", "-0.1"], ["--vertical-amplitude must be a finite number >= 0 rad"]),
    (["--vertical-amplitude", "inf"], ["--vertical-amplitude"]),
    (["--cycles", "0"], ["--cycles must be a finite number > 0"]),
    (["--cycles", "nan"], ["--cycles"]),
    (["--cycles", "1e7"], ["1e+07 cycles of 3 s at 100 Hz are 3e+09 control ticks, more than a trial logs"]),
    (["--seed", "-3"], ["--seed must be an integer >= 0"]),
    (["--seed", "1.5"], ["--seed"]),
    (["--yaw", "nan"], ["--yaw must be a finite number"]),
    (["--start-offset", "-0.05"], ["--start-offset must be > -0.05 m"]),
    (["--design", "no-such-design.toml"], ["no-such-design.toml"]),
    (["--plot", "out.xyz"], ["out.xyz", "--plot needs an image file"]),
    (["--plot", "no/such/dir/out.png"], ["no/such/dir/out.png", "does not exist"]),
    (["--video", "out.avi"], ["out.avi", ".mp4"]),
    (["--video", "no/such/dir/out.mp4"], ["no/such/dir/out.mp4", "does not exist"]),
])
def test_bad_input_is_one_line_before_the_trial(capsys, monkeypatch, argv, needles):
    monkeypatch.setattr("sim.trial.run_trial", _no_trial)
    monkeypatch.setattr("sim.video.record_video", _no_trial)
    _assert_one_error_line(*run(capsys, "sim", *argv), *needles)


@pytest.mark.parametrize("argv, needles", [
    (["--yaw", "3.14"], ["the robot starts inside the obstacle", "cm into obstacle/box", "yaw +3.14 rad"]),
    (["--obstacle", "pile:density=1e-12"], ["MuJoCo cannot compile", "piece_0"]),
])
def test_a_scene_mujoco_cannot_start_is_one_line(capsys, argv, needles):
    """Input that passes the option checks but makes no valid scene (a robot turned onto
    the box, pieces too light for MuJoCo): one line, exit 2, no traceback."""
    _assert_one_error_line(*run(capsys, "sim", "--cycles", "0.1", *argv), *needles)


def test_output_path_that_is_a_directory(capsys, tmp_path, monkeypatch):
    monkeypatch.setattr("sim.trial.run_trial", _no_trial)
    (tmp_path / "v.mp4").mkdir()
    (tmp_path / "p.png").mkdir()
    _assert_one_error_line(*run(capsys, "sim", "--video", str(tmp_path / "v.mp4")), "is a directory")
    _assert_one_error_line(*run(capsys, "sim", "--plot", str(tmp_path / "p.png")), "is a directory")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="displays are env vars on Linux")
def test_view_without_a_display(capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sim.trial.run_trial", _no_trial)
    _assert_one_error_line(*run(capsys, "sim", "--view"), "--view needs a display", "DISPLAY",
                           "--video")


def test_broken_mujoco_gl_is_one_line():
    env = dict(os.environ, MUJOCO_GL="no-such-backend")
    proc = subprocess.run([sys.executable, "-m", "climbcap.cli", "sim", "--cycles", "0.1"], env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and proc.stdout == ""
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("climbcap: error: MuJoCo cannot load"), proc.stderr
    assert "MUJOCO_GL=egl" in lines[0]


# ------------------------------------------------------------------ help and registration
def test_help_explains_obstacles_controllers_and_outcomes(capsys):
    from controller import CONTROLLER_NAMES
    from sim.cli import _NO_HEIGHT, CONTROLLERS, HEIGHT_FIELDS
    from sim.obstacles import OBSTACLES
    code, out, _ = run(capsys, "sim", "--help")
    assert code == 0
    for word in ("success", "stuck", "timeout", "diverged", "walked", "--vertical-wave",
                 "--view", "--video", "--plot", "--json", "none, flat", *OBSTACLES, *CONTROLLERS):
        assert word in out, word
    assert "ignores" in out and "open-loop-flat" in out
    assert {"open-loop-flat", "open-loop", "feedback"} <= set(CONTROLLER_NAMES)
    for kind, field in HEIGHT_FIELDS.items():               # --height maps to a real parameter
        assert field in OBSTACLES[kind].parameters()
    assert set(HEIGHT_FIELDS) | set(_NO_HEIGHT) == set(OBSTACLES)


def test_help_lists_each_obstacles_parameters_in_positional_order(capsys):
    """The help's table (static, so the parser loads no MuJoCo) is the obstacles' own."""
    from sim.cli import OBSTACLE_PARAMETERS
    from sim.obstacles import OBSTACLES
    assert {kind: list(names) for kind, names in OBSTACLE_PARAMETERS.items()} == \
        {kind: cls.parameters() for kind, cls in OBSTACLES.items()}
    code, out, _ = run(capsys, "sim", "--help")
    assert code == 0 and "    box        height, length, width, friction" in out


def test_top_level_help_lists_sim_and_stays_light(capsys):
    code, out, _ = run(capsys, "--help")
    assert code == 0 and "sim" in out and "simulate one climbing trial" in out
    probe = ("import sys; from climbcap.cli import build_parser; build_parser(); "
             "print(sorted(m for m in ('mujoco', 'pinocchio', 'scipy', 'matplotlib', 'av') "
             "if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout.strip() == "[]", proc.stdout + proc.stderr


class _FakeViewer:
    """Stands in for ``mujoco.viewer.launch_passive``'s handle. The user "closes" it after
    ``limit`` syncs, or once the trial is over (is_running asked twice without a sync)."""

    def __init__(self, limit=None):
        self.limit, self.syncs, self.closed, self.launched, self.asked = limit, 0, False, 0, 0

    def launch_passive(self, model, data):
        self.launched += 1
        return self

    def is_running(self):
        self.asked += 1
        return self.asked < 2 and (self.limit is None or self.syncs < self.limit)

    def sync(self):
        self.syncs += 1
        self.asked = 0

    def close(self):
        self.closed = True


@pytest.mark.parametrize("limit", [None, 10])
def test_view_runs_the_trial_in_the_viewer(capsys, monkeypatch, limit):
    """With a display: the passive viewer is synced once per tick and once before the first;
    closing it early stops the trial without a result."""
    import mujoco.viewer
    fake = _FakeViewer(limit)
    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(mujoco.viewer, "launch_passive", fake.launch_passive)
    code, out, err = run(capsys, "sim", "--cycles", "0.1", "--view", "--obstacle", "none", "--json")
    assert code == 0, err
    assert fake.launched == 1 and fake.closed
    if limit is not None:
        assert fake.syncs == 10 and out == "" and "viewer closed at t = 0.10 s" in err
    else:
        assert fake.syncs == json.loads(out)["ticks"] + 1
        assert "close the viewer window to exit" in err
