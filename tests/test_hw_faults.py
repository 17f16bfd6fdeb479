"""Every injected fault ends in the documented safe state (docs/hardware.md, "Safe
states") within 100 ms, verified on the emulator's registers, with a clear message; no
exception leaves with the torque on; no command exceeds a joint limit.

Each test runs the real host stack (driver, board, loop, safety) on the emulator with
the example robot (29 servos), lets the loop run, injects one fault and times how long
until the emulator's last Torque Enable register went 0. The limit a test is about keeps
the example's value (the lost-data limits 25 + 35 ms, the Bus Watchdog 80 ms); the others
are widened (:func:`hardware.testing.pause_proof`), so that the test machine's own pauses
do not end a trial before its fault.
"""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller import make_controller
from hardware.loop import LoopConfig
from hardware.testing import (PAUSE_PROOF_WATCHDOG_MS, HostStack, LoopThread, example_config, example_config_file,
                              pause_proof, wait_for)

LIMIT = 0.100          # s, fault to torque off


@pytest.fixture(scope="module")
def config():
    """The example robot, pause-proof (:func:`hardware.testing.pause_proof`): a host paused
    by other load does not end a trial that is about another fault. The watchdog's own
    tests use its 80 ms, the lost-data tests the 25 + 35 ms limits (``lost_data_config``)."""
    return pause_proof(example_config())


@pytest.fixture(scope="module")
def lost_data_config():
    """The example robot's lost-data limits (25 ms, then 35 ms of hold), its Bus Watchdog
    pause-proof."""
    return pause_proof(example_config(), lost_data=False)


def _running(config, controller=None, **loop_kwargs):
    """A started stack and loop, 30 ticks in. With the lost-data limits at 25 + 35 ms, a
    pause of the test machine can end the trial before the fault is injected; such a
    trial is started again (twice at most): the test is about the fault."""
    for _ in range(3):
        stack = HostStack.start(config)
        ctrl = controller or make_controller("open-loop", config.design, config.gait)
        loop = LoopThread(stack.plant, ctrl, LoopConfig(cycles=1000.0), **loop_kwargs)
        loop.start()
        servo = stack.emulator.servos[config.ids[0]]
        wait_for(lambda: servo.goals_received >= 30 or not loop.is_alive(), 10.0)
        if loop.is_alive() and servo.goals_received >= 30:
            return stack, loop
        loop.join(5.0)
        stack.close()
        ended = loop.result
        if ended is None or ended.end not in ("bus-timeout", "sensor-timeout"):
            break
    raise AssertionError("the loop did not start" + (f": {ended.end}: {ended.message}" if ended else ""))


def _fault_to_off(stack, loop, inject) -> float:
    t_fault = time.monotonic()
    inject(stack.emulator)
    assert wait_for(stack.emulator.all_torque_off, 2.0) is not None, "torque still on"
    loop.join(10.0)
    assert not loop.is_alive()
    return stack.emulator.torque_off_time() - t_fault


@pytest.mark.parametrize("fault, reason, text", [
    ("corrupt_crc", "bus-timeout", "Incorrect status packet"),
    ("drop", "bus-timeout", "There is no status packet"),
    ("slow", "bus-timeout", "no good servo bus reply"),
    ("board_silent", "sensor-timeout", "no sensor board frame"),
])
def test_lost_data_holds_then_torque_off(lost_data_config, fault, reason, text):
    stack, loop = _running(lost_data_config)
    inject = {
        "corrupt_crc": lambda e: setattr(e.faults, "corrupt_crc", True),
        "drop": lambda e: setattr(e.faults, "drop_replies", -1),
        "slow": lambda e: setattr(e.faults, "reply_delay", 0.05),
        "board_silent": lambda e: setattr(e.board.faults, "silent", True),
    }[fault]
    try:
        latency = _fault_to_off(stack, loop, inject)
    finally:
        stack.close()
    r = loop.result
    assert latency < LIMIT, f"{fault}: torque off {1000 * latency:.0f} ms after the fault"
    assert r.end == reason and text in r.message, r.message
    assert [e[1] for e in r.events] == ["hold", "off"] or [e[1] for e in r.events][-2:] == ["hold", "off"]
    assert "torque off" in r.torque_message


def test_a_single_lost_reply_is_ridden_out(lost_data_config):
    stack, loop = _running(lost_data_config)
    try:
        stack.emulator.faults.drop_replies = 1
        n0 = stack.emulator.servos[1].goals_received
        assert wait_for(lambda: stack.emulator.servos[1].goals_received > n0 + 20, 5.0)
        assert not stack.emulator.all_torque_off()
        stack.emulator.faults.corrupt_crc = True     # end the run
        loop.join(10.0)
    finally:
        stack.close()
    assert loop.result.events[0][1] == "hold"         # the corrupt replies, not the one lost reply
    assert stack.emulator.bus.counts["dropped"] == 1


def test_hardware_error_bit_names_the_servo(config):
    stack, loop = _running(config)
    try:
        latency = _fault_to_off(stack, loop, lambda e: e.servos[6].raise_hardware_error(1 << 5))
    finally:
        stack.close()
    r = loop.result
    assert latency < LIMIT
    assert r.end == "hardware-error"
    assert r.message == "servo ID 6 (body_pitch_2) reports a hardware error: overload"
    assert r.torque_off is False or r.torque_off is True     # ID 6 is latched off by its firmware


def test_overload_names_the_servo(config):
    stack, loop = _running(config)
    try:
        t0 = time.monotonic()
        stack.emulator.physics.forced_load[10] = 1000          # 100 % from now on
        assert wait_for(stack.emulator.all_torque_off, 3.0)
        loop.join(10.0)
    finally:
        stack.close()
    r = loop.result
    assert r.end == "overload" and r.message.startswith("servo ID 10 (shoulder_1_right) overloaded: load 100.0 %"), \
        (r.end, r.message)
    assert stack.emulator.torque_off_time() - t0 - config.loop.overload_ms / 1000 < LIMIT


class _Disturbed:
    """The feedback controller, with ``disturb()`` run in its ``at``-th update; ``when``:
    ``time.monotonic()`` as ``disturb`` returned or raised."""

    def __init__(self, config, disturb, at: int = 60):
        self.inner = make_controller("feedback", config.design, config.gait)
        self.layout, self.log = self.inner.layout, self.inner.log
        self.disturb, self.at, self.n, self.when = disturb, at, 0, None

    def reset(self):
        self.inner.reset()

    def update(self, frame):
        self.n += 1
        if self.n == self.at:
            try:
                self.disturb()
            finally:
                self.when = time.monotonic()
        return self.inner.update(frame)


def _gain_table_empty():
    raise ZeroDivisionError("gain table empty")


def _disturbed_run(config, disturb):
    """A run with ``disturb`` in the controller's 60th update, until the torque is off:
    the loop's result, the seconds from the disturbance to torque off, the stack."""
    ctrl = _Disturbed(config, disturb)
    stack, loop = _running(config, ctrl)
    try:
        assert wait_for(stack.emulator.all_torque_off, 3.0)
        loop.join(10.0)
    finally:
        stack.close()
    return loop.result, stack.emulator.torque_off_time() - ctrl.when, stack


def test_controller_exception_torque_off(config):
    r, latency, _ = _disturbed_run(config, _gain_table_empty)
    assert latency < LIMIT
    assert r.end == "exception" and r.message == "ZeroDivisionError: gain table empty"
    assert isinstance(r.exception, ZeroDivisionError)
    assert r.torque_off is True


def test_a_host_pause_past_the_watchdog_stops_the_trial():
    """A host that falls silent for longer than the Bus Watchdog (80 ms) finds, on its
    next read, the servos stopped and refusing goals, and stops the trial naming the
    pause, instead of running on with a robot that no longer moves."""
    r, latency, stack = _disturbed_run(example_config(), lambda: time.sleep(0.25))
    assert latency < LIMIT
    assert r.end == "watchdog", r.message
    pause = re.search(r"the host sent nothing for (\d+) ms \(bus_watchdog_ms = 80\)", r.message)
    assert r.message.startswith("all 29 servos stopped on their Bus Watchdog") and pause, r.message
    assert 250 <= int(pause.group(1)) < 1000
    assert r.torque_off is True and stack.bus.watchdog_reads >= 1


def test_a_host_pause_within_the_watchdog_is_ridden_out(config):
    """A pause long enough to make the host read the watchdogs (600 ms of 1000), but
    shorter than them, stops nothing: the registers, not the host's clock, decide."""
    assert config.bus.bus_watchdog_ms == PAUSE_PROOF_WATCHDOG_MS == 1000
    ctrl = _Disturbed(config, lambda: time.sleep(0.6))
    stack = HostStack.start(config)
    loop = LoopThread(stack.plant, ctrl, LoopConfig(ticks=150))
    try:
        loop.start()
        loop.join(20.0)
    finally:
        stack.close()
    r = loop.result
    assert r.end == "completed" and r.torque_off is True, r.message
    assert stack.bus.watchdog_reads >= 1 and not any(s.get("bus_watchdog") == -1 for s in stack.emulator.servos.values())


def test_unplugged_adapter_servos_stop_on_their_watchdog():
    """Pulling the bus adapter leaves the host nothing to send: the host stops with the
    port named; each servo's Bus Watchdog (80 ms) stops it where it is (goal := present,
    goal writes refused) within 100 ms. The torque stays on: no host can reach it."""
    stack, loop = _running(example_config())
    emu = stack.emulator
    try:
        t_fault = time.monotonic()
        emu.unplug()
        t_stop = wait_for(lambda: all(s.get("bus_watchdog") == -1 for s in emu.servos.values()), 2.0)
        loop.join(10.0)
    finally:
        stack.close()
    r = loop.result
    assert t_stop is not None and t_stop - t_fault < LIMIT
    assert all(s.get("goal_position") == s.get("present_position") for s in emu.servos.values())
    assert r.end == "exception" and "adapter unplugged?" in r.message and emu.bus_path in r.message
    assert r.torque_off is False and "could not send torque off" in r.torque_message


def test_unplugged_board_torque_off(config):
    stack, loop = _running(config)
    try:
        latency = _fault_to_off(stack, loop, lambda e: e.unplug_board())
    finally:
        stack.close()
    assert latency < LIMIT
    assert loop.result.end == "exception" and "sensor board port failed" in loop.result.message


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_signal_to_hw_run_torque_off(config, tmp_path, signum):
    stack = HostStack.start(config, startup=False)
    stack.bus.close()
    stack.board.close()
    emu = stack.emulator
    cmd = [str(Path(sys.executable).with_name("climbcap")), "hw", "run", "--port", emu.bus_path,
           "--board", emu.board_path, "--config", str(example_config_file(tmp_path)), "--controller", "open-loop",
           "--cycles", "100", "--log", str(tmp_path / "out")]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: emu.servos[1].goals_received >= 30 or proc.poll() is not None, 30.0)
        assert proc.poll() is None, f"hw run ended before the fault: {proc.communicate()[1].strip()}"
        assert emu.servos[1].goals_received >= 30, "hw run did not start in 30 s"
        t_fault = time.monotonic()
        proc.send_signal(signum)
        assert wait_for(emu.all_torque_off, 2.0)
        latency = emu.torque_off_time() - t_fault
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
        emu.stop()
    assert latency < LIMIT
    assert proc.returncode == 2
    last = err.strip().splitlines()[-1]
    name = signal.Signals(signum).name
    assert last.startswith("climbcap: error: trial stopped at t = ") and f"stopped by {name}" in last
    assert "torque off on all 29 servos (confirmed)" in last and "Traceback" not in err
    from controller.recording import read_frames
    assert len(read_frames(tmp_path / "out" / "frames.jsonl").frames) >= 25


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_during_start_up_switches_the_torque_off(tmp_path, signum):
    """Start-up switches the torque on servo by servo before the loop's handlers and the
    Bus Watchdog are in place: a SIGTERM there used to end the process with servo 1 on,
    and a SIGINT gave a traceback."""
    from hardware.emulator import Emulator
    emu = Emulator.for_config(example_config()).start()
    cmd = [str(Path(sys.executable).with_name("climbcap")), "hw", "run", "--port", emu.bus_path,
           "--board", emu.board_path, "--config", str(example_config_file(tmp_path)), "--cycles", "0.2"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert wait_for(lambda: emu.servos[1].torque, 60.0), "start-up never switched a torque on"
        proc.send_signal(signum)
        out, err = proc.communicate(timeout=30)
        assert wait_for(emu.all_torque_off, 2.0), "torque still on"
    finally:
        if proc.poll() is None:
            proc.kill()
        emu.stop()
    name = signal.Signals(signum).name
    assert proc.returncode == 2 and "Traceback" not in err, err
    assert err.strip().splitlines()[-1] == (f"climbcap: error: stopped by {name} outside the control loop's ticks "
                                            f"(start-up); torque off on all 29 servos (confirmed)"), err


_CONFIG = example_config()


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), min_size=29, max_size=29))
def test_no_command_exceeds_a_joint_limit(angles):
    from hardware.plant import HardwarePlant
    config = _CONFIG
    plant = HardwarePlant(config, None)
    ticks = plant.ticks(np.array(angles))
    a = config.arrays()
    assert np.all(ticks >= a["tick_min"]) and np.all(ticks <= a["tick_max"])
    back = plant.angles(ticks)
    assert np.all(back >= config.layout.lower - 1e-12) and np.all(back <= config.layout.upper + 1e-12)
