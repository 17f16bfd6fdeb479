"""Helpers for testing code against the emulator: a robot configuration, a started
emulator with a host stack on it, and a control loop in a background thread that a test
can disturb (inject a fault) while it runs.

Used by ``tests/test_hw_*.py`` and ``benchmarks/bench_hardware.py``; nothing here is
a mock: the host side is the real driver on the real pseudo-terminals.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from pathlib import Path

__all__ = ["EXAMPLE_CONFIG", "example_config", "example_config_file", "pause_proof", "HostStack", "LoopThread",
           "wait_for", "PAUSE_PROOF_WATCHDOG_MS", "PAUSE_PROOF_LOSS_MS"]

EXAMPLE_CONFIG = Path(__file__).with_name("robot_example.toml")

PAUSE_PROOF_WATCHDOG_MS = 1000
"""A Bus Watchdog (ms) for tests about something else: a host paused by other load for
longer than the example's 80 ms would trip the emulated servos and end the trial
("watchdog"), which is right on a robot and noise in such a test."""

PAUSE_PROOF_LOSS_MS = 500.0
"""Lost-data limits (``[loop]`` sensor_timeout_ms, bus_timeout_ms, hold_ms) for tests
about something else: with the example's 25 + 35 ms, a test machine that pauses its
virtual CPU for 60 ms (steal time) ends the trial first ("bus-timeout")."""

_LOSS_LIMITS = ("sensor_timeout_ms", "bus_timeout_ms", "hold_ms")


def pause_proof(config, *, lost_data: bool = True):
    """``config`` with the Bus Watchdog at :data:`PAUSE_PROOF_WATCHDOG_MS` and, with
    ``lost_data``, the lost-data limits at :data:`PAUSE_PROOF_LOSS_MS`."""
    import dataclasses
    config = config.replace(bus=dataclasses.replace(config.bus, bus_watchdog_ms=PAUSE_PROOF_WATCHDOG_MS))
    if lost_data:
        config = config.replace(loop=dataclasses.replace(config.loop, **dict.fromkeys(_LOSS_LIMITS,
                                                                                     PAUSE_PROOF_LOSS_MS)))
    return config


def example_config(bus: dict | None = None, **loop_overrides):
    """The example robot (the paper's, 29 servos), ``[bus]`` fields from ``bus`` and
    ``[loop]`` fields overridden."""
    import dataclasses

    from .config import load_config
    config = load_config(EXAMPLE_CONFIG)
    if loop_overrides:
        config = config.replace(loop=dataclasses.replace(config.loop, **loop_overrides))
    if bus:
        config = config.replace(bus=dataclasses.replace(config.bus, **bus))
    return config


def example_config_file(directory, old: str | None = None, new: str | None = None) -> Path:
    """A copy of the example configuration file, ``robot.toml`` in ``directory``: with the
    first ``old`` (which must be there) replaced by ``new``, or by default made pause-proof
    (:func:`pause_proof`: the Bus Watchdog and the lost-data limits widened). Its path."""
    import re
    text = EXAMPLE_CONFIG.read_text()
    if old is None:
        changes = {"bus_watchdog_ms": PAUSE_PROOF_WATCHDOG_MS} | dict.fromkeys(_LOSS_LIMITS, PAUSE_PROOF_LOSS_MS)
        for name, value in changes.items():
            text, n = re.subn(rf"^{name} = [0-9.]+", f"{name} = {value:g}", text, count=1, flags=re.M)
            assert n == 1, f"{name} is not in {EXAMPLE_CONFIG.name}"
    else:
        assert old in text, f"{old!r} is not in {EXAMPLE_CONFIG.name}"
        text = text.replace(old, new, 1)
    path = Path(directory) / "robot.toml"
    path.write_text(text)
    return path


def wait_for(predicate, timeout: float = 5.0, poll: float = 0.001) -> float | None:
    """Poll ``predicate()`` until true; the ``time.monotonic()`` it became true, or None."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return time.monotonic()
        time.sleep(poll)
    return None


@dataclass
class HostStack:
    """An emulator and the host stack on it: ``bus`` (started), ``board``, ``plant``."""

    config: object
    emulator: object
    bus: object
    board: object
    plant: object

    @classmethod
    def start(cls, config=None, *, emulator=None, board: bool = True, lockstep: bool = False, startup: bool = True):
        from .board import SensorBoard
        from .bus import ServoBus
        from .emulator import Emulator
        from .plant import HardwarePlant
        config = config or example_config()
        emu = emulator or Emulator.for_config(config)
        emu.start()
        b = SensorBoard(emu.board_path, config.board.baudrate).open() if board else None
        bus = ServoBus(config, emu.bus_path).open()
        if startup:
            bus.startup()
        return cls(config, emu, bus, b, HardwarePlant(config, bus, b, lockstep=lockstep))

    def close(self) -> None:
        self.bus.close()
        if self.board is not None:
            self.board.close()
        self.emulator.stop()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class LoopThread(threading.Thread):
    """:func:`hardware.loop.run_loop` in a thread (no signal handlers); ``result`` once
    joined."""

    def __init__(self, plant, controller, loop_config=None, **kwargs):
        super().__init__(name="control-loop", daemon=True)
        from .loop import LoopConfig
        import dataclasses
        lc = loop_config or LoopConfig(cycles=1000.0)
        self.loop_config = dataclasses.replace(lc, handle_signals=False)
        self.plant, self.controller, self.kwargs = plant, controller, kwargs
        self.result = None

    def run(self) -> None:
        from .loop import run_loop
        self.result = run_loop(self.plant, self.controller, self.loop_config, **self.kwargs)
