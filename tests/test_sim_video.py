"""Offscreen video of a trial (sim.video): a short trial becomes an mp4 PyAV reads back;
bad paths and parameters fail before the trial runs; no OpenGL is a clear error."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

av = pytest.importorskip("av")

from climbcap.errors import ClimbcapError  # noqa: E402
from sim.trial import TrialConfig  # noqa: E402
from sim.video import VideoError, check_video_path, record_video  # noqa: E402

FPS, WIDTH, HEIGHT, CYCLES = 10, 160, 120, 0.5     # 1.5 s of simulated time


def _no_trial(*args, **kwargs):
    raise AssertionError("the trial ran before the bad input was reported")


@pytest.fixture(scope="module")
def clip(paper, tmp_path_factory):
    """(result, path, observer calls) of a short flat-ground trial recorded small."""
    path = tmp_path_factory.mktemp("video") / "walk.mp4"
    calls = []
    try:
        result = record_video(TrialConfig(paper, None, controller="open-loop", cycles=CYCLES), path,
                              fps=FPS, width=WIDTH, height=HEIGHT, progress=False,
                              observer=lambda model, data: calls.append(data.time))
    except VideoError as exc:           # a machine without any OpenGL: the message says so
        pytest.skip(f"no OpenGL backend here: {exc}")
    return result, path, calls


def test_video_reads_back_with_the_expected_frames(clip):
    result, path, _ = clip
    assert path.stat().st_size > 1000
    duration = result.series.time[-1]
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        assert stream.codec_context.name == "h264"
        assert (stream.width, stream.height) == (WIDTH, HEIGHT)
        assert stream.average_rate == FPS
        frames = [f.to_ndarray(format="rgb24") for f in container.decode(video=0)]
        assert container.streams.video[0].format.name == "yuv420p"
    # frame k shows the tick nearest k / fps: frames at 0, 0.1, ..., 1.5 s
    assert len(frames) == int(np.floor(duration * FPS + 1e-6)) + 1
    assert abs(len(frames) - FPS * duration) <= 2
    assert frames[0].shape == (HEIGHT, WIDTH, 3)
    assert frames[0].mean() > 40                                    # a lit scene, not black
    assert np.abs(frames[0].astype(int) - frames[-1]).mean() > 1    # the robot moved


def test_video_leaves_no_temporary_file_and_the_trial_is_unchanged(clip, paper):
    from sim.trial import run_trial
    result, path, _ = clip
    assert sorted(p.name for p in path.parent.iterdir()) == ["walk.mp4"]
    plain = run_trial(result.config)
    assert result.outcome == plain.outcome == "walked"
    assert np.array_equal(result.series.centre, plain.series.centre)   # rendering changes no physics


def test_extra_observer_sees_every_tick(clip):
    result, _, calls = clip
    assert len(calls) == len(result.series.time) + 1          # once before the first tick
    assert calls[1:] == list(result.series.time)


@pytest.mark.parametrize("name, needle", [
    ("walk.avi", ".mp4"),
    ("walk", ".mp4"),
    ("missing/walk.mp4", "does not exist"),
    ("adir.mp4", "is a directory"),
])
def test_bad_path_fails_before_the_trial(tmp_path, monkeypatch, paper, name, needle):
    (tmp_path / "adir.mp4").mkdir()
    monkeypatch.setattr("sim.trial.run_trial", _no_trial)
    path = tmp_path / name
    with pytest.raises(VideoError, match=needle) as info:
        record_video(TrialConfig(paper, None, cycles=0.1), path, progress=False)
    assert str(path) in str(info.value)
    assert isinstance(info.value, ClimbcapError)
    assert not os.path.exists(tmp_path / "missing")


def test_file_in_place_of_a_directory(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(VideoError, match="not a directory"):
        check_video_path(tmp_path / "file" / "walk.mp4")


@pytest.mark.parametrize("kwargs, needle", [
    ({"width": 161}, "width must be an even integer"),
    ({"height": 8}, "height must be an even integer"),
    ({"width": 320.0}, "width must be an even integer"),
    ({"fps": 0}, "fps must be a number"),
    ({"fps": float("nan")}, "fps must be a number"),
    ({"fps": "30"}, "fps must be a number"),
])
def test_bad_parameters_fail_before_the_trial(tmp_path, monkeypatch, paper, kwargs, needle):
    monkeypatch.setattr("sim.trial.run_trial", _no_trial)
    with pytest.raises(VideoError, match=needle):
        record_video(TrialConfig(paper, None, cycles=0.1), tmp_path / "x.mp4", progress=False, **kwargs)
    assert not (tmp_path / "x.mp4").exists()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="GLFW without a display: Linux")
def test_no_working_gl_backend_is_a_clear_error(tmp_path):
    """MUJOCO_GL=glfw without a display: VideoError naming the fix, and no file."""
    out = tmp_path / "x.mp4"
    code = textwrap.dedent(f"""
        from climbcap.presets import preset
        from sim.trial import TrialConfig
        from sim.video import VideoError, record_video
        try:
            record_video(TrialConfig(preset("paper"), None, cycles=0.1), {str(out)!r}, progress=False)
        except VideoError as exc:
            print("VideoError:", exc)
    """)
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["MUJOCO_GL"] = "glfw"
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("VideoError: cannot render video"), proc.stdout
    assert "MUJOCO_GL=egl" in proc.stdout and "osmesa" in proc.stdout
    assert "Traceback" not in proc.stderr
    assert not out.exists() and list(tmp_path.iterdir()) == []
