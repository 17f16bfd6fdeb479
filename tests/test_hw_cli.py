"""``climbcap hw``: check, run and emulate end to end on the emulator's pseudo-terminals,
and the one-line errors (missing port, wrong ID, model mismatch, malformed config)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from cli_run import assert_one_error_line, run
from hardware.emulator import Emulator
from hardware.testing import EXAMPLE_CONFIG, example_config, example_config_file

CLIMBCAP = str(Path(sys.executable).with_name("climbcap"))


@pytest.fixture
def emu():
    e = Emulator.for_config(example_config()).start()
    yield e
    e.stop()


def test_check_lists_servos_and_the_sensor_stream(emu, capsys):
    code, out, err = run(capsys, "hw", "check", "--port", emu.bus_path, "--config", str(EXAMPLE_CONFIG),
                         "--board", emu.board_path, "--seconds", "0.3")
    assert code == 0, err
    lines = out.splitlines()
    assert lines[0].startswith(f"{emu.bus_path}: 29 servos answered, models match")
    assert "ID   6  body_pitch_2       2XL430-W250   11.1 V  ok" in out
    rate = float(next(l for l in lines if "sensor board" in l).split("sensor board ")[1].split()[0])
    assert 150 < rate < 250          # the emulated board sends 200 frames/s
    assert emu.all_torque_off()      # check changes nothing


def test_check_reports_and_reboots_a_hardware_error(emu, capsys):
    emu.servos[8].raise_hardware_error(1 << 2)
    code, out, err = run(capsys, "hw", "check", "--port", emu.bus_path, "--config", str(EXAMPLE_CONFIG))
    assert "ID   8  body_pitch_4       2XL430-W250   11.1 V  hardware error: overheating" in out
    assert_one_error_line(code, "", err, "servo ID 8 (body_pitch_4)", "overheating", "--reboot")
    code, out, err = run(capsys, "hw", "check", "--port", emu.bus_path, "--config", str(EXAMPLE_CONFIG),
                         "--reboot")
    assert code == 0, err
    assert emu.servos[8].reboots == 1 and "hardware error" not in out


def test_missing_port(capsys, tmp_path):
    code, out, err = run(capsys, "hw", "check", "--port", str(tmp_path / "ttyUSB7"), "--config", str(EXAMPLE_CONFIG))
    assert_one_error_line(code, out, err, "ttyUSB7: no such serial port", "is the USB adapter plugged in?")


def test_wrong_id(emu, capsys, tmp_path):
    cfg = example_config_file(tmp_path, "body_yaw_3 = { id = 3,", "body_yaw_3 = { id = 42,")
    code, out, err = run(capsys, "hw", "check", "--port", emu.bus_path, "--config", str(cfg))
    assert_one_error_line(code, out, err, "servo ID 42 (body_yaw_3): no reply to PING",
                          "28 of 29 configured IDs answered", "check this ID")


def test_model_mismatch(emu, capsys, tmp_path):
    cfg = example_config_file(tmp_path, 'antenna_pitch = { id = 29, model = "XL430-W250"',
                       'antenna_pitch = { id = 29, model = "XC330-T288"')
    code, out, err = run(capsys, "hw", "run", "--port", emu.bus_path, "--config", str(cfg), "--cycles", "1")
    assert err.splitlines()[0].startswith("climbcap: warning: no --board")
    assert_one_error_line(code, out, "\n".join(err.splitlines()[1:]),
                          "servo ID 29 (antenna_pitch): is model 1060 (XL430-W250)",
                          "the configuration says XC330-T288 (1220)", "fix joints.antenna_pitch.model")
    assert emu.all_torque_off()


@pytest.mark.parametrize("old, new, needles", [
    ("[bus]", "[bus", ("is not valid TOML",)),
    ("body_yaw_2 = { id = 2,", "body_yaw_2 = { id = 1,", ("joints.body_yaw_2.id", "ID 1 is also the servo of body_yaw_1")),
    ("lift_5_right = {", "lift_6_right = {", ("has no servo for 1 joint(s)", "lift_5_right")),
    ("min_deg = -45, max_deg = 45 }", "min_deg = -45, max_deg = 60 }", ("joints.body_yaw_1.max_deg", "above the design's limit 45 deg")),
    ("rate_hz = 100", 'rate_hz = "fast"', ("loop.rate_hz must be a number",)),
    ("rate_hz = 100", "rate_hz = nan", ("loop.rate_hz must be in 1..1000 Hz, got nan",)),
    ("rate_hz = 100", "rate_hz = 5000", ("loop.rate_hz must be in 1..1000 Hz, got 5000",)),
    ("min_deg = -45, max_deg = 45 }", "min_deg = nan, max_deg = 45 }", ("joints.body_yaw_1.min_deg must be finite, got nan",)),
    ("baudrate = 1000000", "baudrate = 1000001", ("bus.baudrate must be a rate dynamixel-sdk can open",)),
    ('model = "2XL430-W250"', 'model = "AX-12"', ("unknown servo model 'AX-12'",)),
    ('design = "paper"', 'design = ["paper"]', ("robot.design must be a preset name or a design file path",)),
    ("rate_hz = 100", "rate_hz = 1" + "0" * 400, ("loop.rate_hz must be in 1..1000 Hz, got 100000000000... (401 digits)",)),
    ("baudrate = 115200", "baudrate = " + "9" * 30, ("board.baudrate must be in 1200..12000000 baud",)),
    ("bus_watchdog_ms = 80 ", "bus_watchdog_ms = 50 ", ("bus.bus_watchdog_ms must be a multiple of 20 ms",)),
])
def test_malformed_config(capsys, tmp_path, old, new, needles):
    cfg = example_config_file(tmp_path, old, new)
    code, out, err = run(capsys, "hw", "check", "--port", "/dev/null", "--config", str(cfg))
    assert_one_error_line(code, out, err, str(cfg), *needles)


@pytest.mark.parametrize("drained", [True, False])
def test_the_sensor_rate_counts_the_measured_window_not_the_backlog(emu, monkeypatch, drained):
    """Frames that waited in the port since it was opened (as while `hw check` talks to
    the servos) inflated the rate: about 490 frames/s from a 200 frames/s board after 1 s
    unread, and after longer they read as lost. They are drained first; and where some
    still arrive in the window (here: not drained at all), the board's own clock holds
    the rate to the frames' real pace."""
    import time

    from hardware.board import SensorBoard
    with SensorBoard(emu.board_path, example_config().board.baudrate) as board:
        if not drained:
            monkeypatch.setattr(board, "drain", lambda: 0)
        time.sleep(1.0)
        rate = board.measure_rate(0.3)
    assert 0.7 * emu.board.rate < rate < 1.3 * emu.board.rate, (rate, board.stats)
    assert board.stats.bad == 0 and board.stats.frames > 0
    if drained:
        assert board.stats.lost == 0


def test_missing_config(capsys, tmp_path):
    code, out, err = run(capsys, "hw", "check", "--port", "/dev/null", "--config", str(tmp_path / "robot.toml"))
    assert_one_error_line(code, out, err, "no such robot configuration file", "robot_example.toml")


def test_run_writes_a_log_replay_reads(emu, capsys, tmp_path):
    # a long Bus Watchdog: a host paused by other load would end the trial ("watchdog")
    code, out, err = run(capsys, "hw", "run", "--port", emu.bus_path, "--board", emu.board_path,
                         "--config", str(example_config_file(tmp_path)), "--controller", "open-loop",
                         "--cycles", "0.2", "--log", str(tmp_path / "out"), "--obstacle", "box:0.15")
    assert code == 0, err
    # 0.2 cycles at 100 Hz is 60 ticks; on a loaded machine a few may be missed (the run
    # says so), which is timing, not behaviour: ran + missed must still be 60.
    summary = re.match(r"completed: ran (\d+) ticks; torque off on all 29 servos \(confirmed\); "
                       r"(\d+) ticks, (\d+) missed", out)
    assert summary, out
    ran, logged, missed = map(int, summary.groups())
    assert ran == logged and ran + missed == 60 and ran > 0
    assert emu.all_torque_off()
    timing = json.loads((tmp_path / "out" / "timing.json").read_text())
    assert timing["missed_ticks"] == missed
    code, out, err = run(capsys, "replay", str(tmp_path / "out" / "frames.jsonl"), "--controller", "open-loop",
                         "--json")
    assert code == 0, err
    # a tick the safety monitor holds (a late bus on a loaded machine) writes no frame
    assert 0 < json.loads(out)["frames"] <= ran and json.loads(out)["source"] == "hardware"
    header = (tmp_path / "out" / "decisions.csv").read_text().splitlines()[0]
    assert header.startswith("time,phase,body_yaw_1")


def test_a_log_that_cannot_be_written_still_tells_how_the_trial_ended(emu, capsys, tmp_path, monkeypatch):
    """A full disk when the trial is over: the summary still prints, and the one error
    line names the folder and the cause (exit code 2)."""
    import errno

    import controller.recording

    def full(path, *args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))
    monkeypatch.setattr(controller.recording, "write_frames", full)
    code, out, err = run(capsys, "hw", "run", "--port", emu.bus_path, "--board", emu.board_path,
                         "--config", str(example_config_file(tmp_path)), "--controller", "open-loop",
                         "--cycles", "0.05", "--log", str(tmp_path / "out"))
    assert out.startswith("completed: ran ") and "torque off on all 29 servos (confirmed)" in out
    assert code == 2 and "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith("climbcap: error: the trial completed, but its log could not be written to "
                           f"{tmp_path / 'out'} (No space left on device: "), err
    assert last.endswith("frames.jsonl)"), err


@pytest.mark.parametrize("make, argv, needles", [
    (lambda d: (d / "afile").write_text("x"), ["--log", "{d}/afile"], ["afile: exists and is not a folder"]),
    (lambda d: (d / "old").mkdir() or (d / "old" / "frames.jsonl").write_text("{}"), ["--log", "{d}/old"],
     ["already holds a trial log (frames.jsonl)", "new folder"]),
    (lambda d: None, ["--obstacle", "box:-1"], ["box.height must be > 0 m"]),
    (lambda d: None, ["--obstacle", "box:0.15,frob=1"], ["frob"]),
    (lambda d: None, ["--obstacle", "wall"], ["'wall' is not a known obstacle"]),
])
def test_run_refuses_a_bad_log_folder_or_obstacle_before_the_robot_moves(capsys, tmp_path, make, argv, needles):
    """The log folder and the obstacle are checked before the port is opened (here a path
    that is no port at all), so a finished trial's log is never lost to them."""
    make(tmp_path)
    argv = [a.format(d=tmp_path) for a in argv]
    code, out, err = run(capsys, "hw", "run", "--port", str(tmp_path / "no-port"), "--config",
                         str(EXAMPLE_CONFIG), *argv)
    assert_one_error_line(code, out, err, *needles)


def test_emulate_prints_its_ports_and_serves_a_host(capsys, tmp_path):
    proc = subprocess.Popen([CLIMBCAP, "hw", "emulate"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        bus = proc.stdout.readline().split()
        board = proc.stdout.readline().split()
        assert bus[0] == "bus" and board[0] == "board" and Path(bus[1]).exists()
        code, out, err = run(capsys, "hw", "check", "--port", bus[1], "--board", board[1],
                             "--config", str(EXAMPLE_CONFIG), "--seconds", "0.2")
        assert code == 0, err
    finally:
        proc.terminate()
        proc.wait(10)
    assert proc.returncode == 0


def test_emulate_sim_runs_a_lockstep_trial(tmp_path):
    proc = subprocess.Popen([CLIMBCAP, "hw", "emulate", "--sim", "box:0.15", "--cycles", "0.3"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        bus = proc.stdout.readline().split()[1]
        board = proc.stdout.readline().split()[1]
        host = subprocess.run([CLIMBCAP, "hw", "run", "--port", bus, "--board", board, "--config",
                               str(EXAMPLE_CONFIG), "--cycles", "0.3", "--lockstep", "--log", str(tmp_path / "o")],
                              capture_output=True, text=True, timeout=120)
        assert host.returncode == 0, host.stderr
        assert host.stdout.startswith("completed: ran 90 ticks")
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=20)
    assert "simulation: timeout after 90 ticks" in err


def test_hw_help_stays_light(capsys):
    code, out, _ = run(capsys, "hw", "--help")
    assert code == 0 and "check" in out and "emulate" in out
    probe = ("import sys; from climbcap.cli import main\n"
             "try:\n    main(['hw', 'run', '--help'])\nexcept SystemExit:\n    pass\n"
             "print(sorted(m for m in ('mujoco', 'pinocchio', 'casadi', 'dynamixel_sdk', 'serial', 'hardware.bus') "
             "if m in sys.modules), file=sys.stderr)")
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and proc.stderr.strip() == "[]", proc.stderr


def test_hardware_never_imports_pinocchio_or_casadi():
    probe = ("import sys, hardware.bus, hardware.loop, hardware.plant, hardware.board, hardware.emulator, "
             "hardware.trial_log, hardware.cli; "
             "print(sorted(m for m in ('mujoco', 'pinocchio', 'casadi') if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout.strip() == "[]", proc.stdout + proc.stderr


def test_hw_run_offers_every_controller_the_simulator_runs(capsys):
    """The robot runs the same controllers as the simulator, feedback-sim included."""
    import argparse

    from controller import CONTROLLER_NAMES
    from hardware.cli import add_hw_parser
    parser = argparse.ArgumentParser()
    add_hw_parser(parser.add_subparsers(dest="command"))
    for name in CONTROLLER_NAMES:
        args = parser.parse_args(["hw", "run", "--port", "/dev/null", "--config", "robot.toml", "--controller", name])
        assert args.controller == name
    code, out, _ = run(capsys, "hw", "run", "--help")
    assert all(name in out for name in CONTROLLER_NAMES)


def test_feedback_sim_runs_on_the_emulated_robot(emu, capsys, tmp_path):
    code, out, err = run(capsys, "hw", "run", "--port", emu.bus_path, "--board", emu.board_path,
                         "--config", str(example_config_file(tmp_path)), "--controller", "feedback-sim",
                         "--cycles", "0.2")
    assert code == 0, err
    assert out.startswith("completed: ran ") and emu.all_torque_off()
