"""The real robot as a :class:`controller.plant.Plant`: servo bus + sensor board in,
clamped goal positions out.

Angles: ``angle = direction * (ticks - zero) * 2 pi / 4096`` (rad), the inverse of
:meth:`hardware.config.JointServo.ticks`. Sensor counts: the two FSR counts and, per
foot, the electrode the configuration names (``[board] electrodes``), clipped to
0..1023. Frame time is the loop's schedule time (tick index / rate, s), not the moment
the bytes arrived, so the gait runs at its nominal rate however the ticks jitter; the
phase is ``2 pi time / gait period``.
"""

from __future__ import annotations

import math
import time

import numpy as np

from controller.plant import CAPACITANCE_MAX, FSR_MAX, JointTargets, SensorFrame

from .bus import BusState, ServoBus
from .config import TICKS_PER_RAD, RobotConfig

__all__ = ["HardwarePlant", "NO_BOARD_CAPACITANCE"]

NO_BOARD_CAPACITANCE = 250
"""Electrode count reported for every foot when the robot runs without a sensor board
(a suspended foot: the feedback controller then sees no stance; use open-loop)."""


class HardwarePlant:
    """``read()`` -> :class:`SensorFrame`; ``write(targets)`` -> one SYNC_WRITE.

    ``board`` may be None (no sensor board: FSR 0, electrodes
    :data:`NO_BOARD_CAPACITANCE`). ``lockstep`` is the HIL mode, where the simulation
    steps on each goal write and the board sends one frame per group read: a failed
    group read is read again (the state waits for the host), and every read waits, up
    to ``sensor_timeout`` in all, for the board frame of the state it read (board time
    past the last written state's). A host slowed by other load then sees exactly the
    states a fast one sees."""

    def __init__(self, config: RobotConfig, bus: ServoBus, board=None, *, lockstep: bool = False):
        self.config = config
        self.layout = config.layout
        self.bus = bus
        self.board = board
        self.lockstep = lockstep
        a = config.arrays()
        self._dir = a["direction"].astype(float)
        self._zero = a["zero"].astype(float)
        self._lo, self._hi = a["tick_min"], a["tick_max"]
        self._electrodes = np.array(config.board.electrodes, np.int64)
        self._period = config.gait.period
        self.time = 0.0
        """Schedule time of the next frame, s (the loop sets it every tick)."""
        self.last_state: BusState | None = None
        self.last_ticks: np.ndarray | None = None
        self.clamped = 0
        """Commands clamped to a joint limit so far (joint-ticks)."""
        self.bus_seconds = 0.0
        self._stepped_from: int | None = None    # board time (us) of the state the last goals moved on

    # ------------------------------------------------------------ conversions
    def angles(self, ticks: np.ndarray) -> np.ndarray:
        return self._dir * (ticks - self._zero) / TICKS_PER_RAD

    def ticks(self, angles: np.ndarray) -> np.ndarray:
        """Goal ticks of ``angles`` (rad), clamped to the joint limits; a non-finite
        angle keeps the previous goal (or the joint's zero clamped into its limits)."""
        q = np.asarray(angles, dtype=float)
        with np.errstate(over="ignore", invalid="ignore"):
            raw = self._zero + self._dir * q * TICKS_PER_RAD
        bad = ~np.isfinite(q)
        if bad.any():
            prev = self.last_ticks if self.last_ticks is not None else np.clip(self._zero, self._lo, self._hi)
            raw = np.where(bad, prev, raw)
        out = np.rint(np.clip(raw, self._lo, self._hi)).astype(np.int64)   # clip first: no overflow
        self.clamped += int(np.count_nonzero((raw < self._lo - 0.5) | (raw > self._hi + 0.5)))
        return out

    # ------------------------------------------------------------ Plant
    def counts(self) -> tuple[np.ndarray, np.ndarray]:
        """(fsr (2,), capacitance (2N,)) from the latest board frame."""
        n_feet = 2 * self.layout.n_segments
        b = self.board
        if b is None or b.latest is None:
            return np.zeros(2, np.int64), np.full(n_feet, NO_BOARD_CAPACITANCE, np.int64)
        f = b.latest
        fsr = np.clip(np.array(f.fsr, np.int64), 0, FSR_MAX)
        el = np.array(f.electrodes, np.int64)
        cap = np.full(n_feet, CAPACITANCE_MAX, np.int64)
        ok = self._electrodes < len(el)
        cap[ok] = np.clip(el[self._electrodes[ok]], 0, CAPACITANCE_MAX)
        return fsr, cap

    def read(self) -> SensorFrame:
        if self.lockstep:
            state = self._read_lockstep()
        else:
            state = self._read_bus()
            if self.board is not None:
                self.board.poll()
        fsr, cap = self.counts()
        t = self.time
        return SensorFrame(t, 2.0 * math.pi * t / self._period, self.angles(state.position), fsr, cap)

    def _read_bus(self) -> BusState:
        state = self.bus.read_state()
        self.last_state = state
        self.bus_seconds += state.seconds
        return state

    def _read_lockstep(self) -> BusState:
        deadline = time.monotonic() + self.config.loop.sensor_timeout_ms / 1000.0
        b = self.board
        if b is not None:
            b.poll()                     # drain: the frame of this state comes after the bus read
            count = b.stats.frames
        state = self._read_bus()
        reread = False
        while not state.ok and time.monotonic() < deadline:
            # the simulation steps only on the next goal write: a re-read reads the same state
            self.bus.drain()
            state = self._read_bus()
            reread = True
        if state.ok and reread:
            self.bus.drain()             # that may have been the late reply: the re-read's is to come
        if b is not None:
            self._wait_for_frame(count, deadline)
        return state

    def _wait_for_frame(self, count: int, deadline: float) -> None:
        """Until a frame after the ``count``-th, of a state after the last goal write,
        has arrived, or ``deadline`` (the safety monitor then sees the frame's age)."""
        b = self.board
        while True:
            f = b.latest
            if b.stats.frames != count and f is not None and (
                    self._stepped_from is None or 0 < (f.board_time_us - self._stepped_from) & 0xFFFFFFFF < 1 << 31):
                self._stepped_from = None
                return
            if not b.wait_new(max(0.0, deadline - time.monotonic())):
                return

    def write(self, targets: JointTargets) -> np.ndarray:
        ticks = self.ticks(targets.positions)
        self.last_ticks = ticks
        self._send(ticks)
        return ticks

    def _send(self, ticks: np.ndarray) -> None:
        f = self.board.latest if self.board is not None else None
        self._stepped_from = f.board_time_us if f is not None else None   # lock-step: these goals step it
        self.bus.write_goals(ticks)

    def hold(self) -> None:
        """Re-send the last goals (position held, the servos' bus watchdog fed)."""
        if self.last_ticks is None:
            self.last_ticks = np.clip(self.bus.last_position, self._lo, self._hi)
        self._send(self.last_ticks)
