"""The fixed-rate control loop: read sensors, check safety, run the controller, write goals.

Tick ``k`` is scheduled at ``t0 + k / rate``; the loop sleeps until shortly before it
and spins the last :data:`SPIN_S`. A tick that starts a whole period or more late is
*missed*: its slot is skipped (never run twice to catch up) and counted. The frame time
the controller sees is the schedule time ``k / rate`` (see :mod:`hardware.plant`).

Before the first tick the controller is warmed up (one update on the current state,
then ``reset()``; nothing is sent) and the servos' Bus Watchdog is armed.

Each tick: ``plant.read()`` (one bus read, the board), :class:`SafetyMonitor` verdict;
``run`` -> ``controller.update(frame)`` and ``plant.write`` (one SYNC_WRITE); ``hold`` ->
the last goals again; ``off`` -> leave the loop. Leaving the loop for any reason (the last
tick, a safety verdict, SIGINT/SIGTERM, an exception anywhere, ``stop()``) switches the
torque off first (:meth:`ServoBus.torque_off_all`), in a ``finally``: no exception leaves
with the torque on. Exceptions are caught and reported in :class:`LoopResult`
(``exception``), not raised, so the caller can still write the trial log.

Timing statistics (:class:`TimingStats`): period error (start-to-start minus the
period), lateness against the schedule, missed ticks, time on the bus and in the
controller per tick.
"""

from __future__ import annotations

import contextlib
import gc
import math
import os
import signal
import threading
import time
import traceback
from dataclasses import dataclass, field

import numpy as np

from .safety import HOLD, OFF, RUN, SafetyMonitor

__all__ = ["LoopConfig", "LoopResult", "TimingStats", "run_loop", "signals_raise", "SignalReceived", "SPIN_S"]

SPIN_S = 0.0004
"""Seconds before a deadline that the loop stops sleeping and spins."""


@dataclass(frozen=True)
class LoopConfig:
    """``rate_hz``; trial length as ``ticks`` or, when None, ``cycles`` gait cycles;
    ``realtime`` False runs ticks back to back (lock-step HIL: the simulation, not the
    clock, sets the pace); ``handle_signals`` installs SIGINT/SIGTERM handlers (main
    thread only)."""

    rate_hz: float = 100.0
    cycles: float = 14.0
    ticks: int | None = None
    realtime: bool = True
    handle_signals: bool = True
    priority: int | None = None
    """SCHED_FIFO priority (1..99) for the loop's thread while it runs, if the OS allows
    it (root or CAP_SYS_NICE); None keeps the normal scheduler. :attr:`LoopResult.priority`
    says what was obtained."""

    def n_ticks(self, gait_period: float) -> int:
        if self.ticks is not None:
            return int(self.ticks)
        return int(math.ceil(round(self.cycles * gait_period * self.rate_hz, 9)))


@dataclass
class TimingStats:
    """Per-tick timing arrays (s) and their summary (:meth:`as_dict`, ms)."""

    rate_hz: float
    starts: np.ndarray
    lateness: np.ndarray
    bus: np.ndarray
    compute: np.ndarray
    missed: int

    @property
    def period_error(self) -> np.ndarray:
        """|start-to-start interval - period| per tick after the first, s."""
        if len(self.starts) < 2:
            return np.zeros(0)
        return np.abs(np.diff(self.starts) - 1.0 / self.rate_hz)

    def as_dict(self) -> dict:
        def ms(a, q):
            return float(np.percentile(a, q) * 1e3) if len(a) else None
        pe = self.period_error
        return {
            "rate_hz": self.rate_hz, "ticks": int(len(self.starts)), "missed_ticks": int(self.missed),
            "period_error_median_ms": ms(pe, 50), "period_error_p99_ms": ms(pe, 99),
            "period_error_max_ms": ms(pe, 100),
            "lateness_median_ms": ms(self.lateness, 50), "lateness_max_ms": ms(self.lateness, 100),
            "bus_median_ms": ms(self.bus, 50), "bus_p99_ms": ms(self.bus, 99), "bus_max_ms": ms(self.bus, 100),
            "compute_median_ms": ms(self.compute, 50), "compute_max_ms": ms(self.compute, 100),
        }


@dataclass
class LoopResult:
    """What a run did. ``frames``/``targets``/``held``/``goal_ticks``: the ticks the
    controller ran (what a replay of ``frames`` reproduces); ``events``: safety state
    changes ``(schedule time s, state, reason, message)``; ``end``: "completed",
    "stopped" (``stop()`` said so), a safety reason, "SIGINT"/"SIGTERM" or "exception";
    ``torque_off`` whether every servo confirmed torque off (None: not attempted);
    ``off_time``: ``time.monotonic()`` when the torque-off was sent."""

    layout: object
    frames: list = field(default_factory=list)
    targets: list = field(default_factory=list)
    held: list = field(default_factory=list)
    goal_ticks: list = field(default_factory=list)
    events: list = field(default_factory=list)
    ticks: int = 0
    end: str = ""
    message: str = ""
    torque_off: bool | None = None
    torque_message: str = ""
    off_time: float | None = None
    exception: BaseException | None = None
    timing: TimingStats | None = None
    controller: str = ""
    priority: str = "normal"
    log: object = None
    """The controller's :class:`controller.log.DecisionLog` (one row per frame)."""

    @property
    def ok(self) -> bool:
        """The trial ran to its end (or ``stop()``) and the torque went off."""
        return self.end in ("completed", "stopped") and bool(self.torque_off)

    def target_array(self) -> np.ndarray:
        return np.array(self.targets) if self.targets else np.zeros((0, len(self.layout)))


class _Signals:
    def __init__(self, enabled: bool):
        self.enabled = enabled and threading.current_thread() is threading.main_thread()
        self.received: int | None = None
        self._old = {}

    def __enter__(self):
        if self.enabled:
            for s in (signal.SIGINT, signal.SIGTERM):
                self._old[s] = signal.signal(s, self._handle)
        return self

    def _handle(self, signum, _frame):
        self.received = signum

    def __exit__(self, *exc):
        for s, h in self._old.items():
            signal.signal(s, h)


class SignalReceived(BaseException):
    """SIGINT or SIGTERM outside the control loop (:func:`signals_raise`); ``name``."""

    def __init__(self, signum: int):
        self.signum = signum
        self.name = signal.Signals(signum).name
        super().__init__(f"stopped by {self.name}")


@contextlib.contextmanager
def signals_raise():
    """SIGINT and SIGTERM raise :class:`SignalReceived` inside the block (main thread
    only): start-up switches the torque on before the loop's own handlers (and the Bus
    Watchdog) are in place, and a SIGTERM's default would end the process with it on.
    :func:`run_loop` inside the block installs its own for its ticks."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handle(signum, _frame):
        raise SignalReceived(signum)
    old = {s: signal.signal(s, handle) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _wait_until(deadline: float) -> None:
    left = deadline - time.perf_counter()
    if left > SPIN_S:
        time.sleep(left - SPIN_S)
    while time.perf_counter() < deadline:
        pass


def run_loop(plant, controller, config: LoopConfig = LoopConfig(), *, safety: SafetyMonitor | None = None,
             stop=None) -> LoopResult:
    """Run ``controller`` on ``plant`` (a :class:`hardware.plant.HardwarePlant`) for
    ``config``'s ticks (see module docs). ``stop()`` is asked after every tick's read;
    a true value (e.g. a message) ends the trial as "stopped" before the controller runs."""
    rc = plant.config
    safety = safety or SafetyMonitor(rc)
    n = config.n_ticks(rc.gait.period)
    dt = 1.0 / config.rate_hz
    result = LoopResult(plant.layout, controller=type(controller).__name__)
    starts, late, bus_t, comp_t = [], [], [], []
    missed = 0
    board = plant.board
    gc.collect()
    gc.freeze()                 # existing objects leave the collector's view: shorter GC pauses
    old_policy = _raise_priority(config.priority, result)
    with _Signals(config.handle_signals) as sig:
        try:
            _warm_up(plant, controller)
            arm = getattr(plant.bus, "arm_watchdog", None)
            if arm is not None:
                arm()
            t0 = time.perf_counter()
            safety.start(time.monotonic())
            k = 0
            state = RUN
            while k < n:
                scheduled = t0 + k * dt
                if config.realtime:
                    _wait_until(scheduled)
                    now_p = time.perf_counter()
                    if now_p - scheduled >= dt:
                        skip = int((now_p - scheduled) // dt)
                        missed += skip
                        k += skip
                        if k >= n:
                            break
                        scheduled = t0 + k * dt
                else:
                    now_p = time.perf_counter()
                starts.append(now_p)
                late.append(now_p - scheduled)
                plant.time = k * dt
                if sig.received is not None:
                    name = signal.Signals(sig.received).name
                    result.end, result.message = name, f"stopped by {name}"
                    break
                frame = plant.read()
                if stop is not None:
                    why = stop()      # after the read: in lock-step HIL the read follows the last step
                    if why:
                        result.end, result.message = "stopped", str(why)
                        break
                st = plant.last_state
                now = time.monotonic()
                verdict = safety.check(now, st.ok, st.result, st.alerts, st.effort,
                                       board.age(now) if board is not None else 0.0,
                                       hardware_error=lambda i: _hw_error(plant.bus, i),
                                       tripped=st.tripped, silence=st.silence)
                if verdict.state != state:
                    result.events.append((plant.time, verdict.state, verdict.reason, verdict.message))
                    state = verdict.state
                if verdict.state == OFF:
                    result.end, result.message = verdict.reason, verdict.message
                    break
                c0 = time.perf_counter()
                if verdict.state == HOLD:
                    plant.hold()
                    write_s = time.perf_counter() - c0
                else:
                    targets = controller.update(frame)
                    c1 = time.perf_counter()
                    ticks = plant.write(targets)
                    write_s = time.perf_counter() - c1
                    result.frames.append(frame)
                    result.targets.append(np.array(targets.positions, dtype=float))
                    result.held.append(bool(targets.held))
                    result.goal_ticks.append(ticks)
                    comp_t.append(c1 - c0)
                bus_t.append(st.seconds + write_s)
                k += 1
                result.ticks += 1
            else:
                result.end, result.message = "completed", f"ran {result.ticks} ticks"
            if not result.end:
                result.end, result.message = "completed", f"ran {result.ticks} ticks"
        except BaseException as exc:   # noqa: BLE001 - every failure ends in torque off, reported
            result.exception = exc
            result.end = "exception"
            result.message = f"{type(exc).__name__}: {exc}".strip()
            result.events.append((plant.time, OFF, "exception", "".join(traceback.format_exception_only(exc)).strip()))
        finally:
            result.off_time = time.monotonic()
            result.torque_off, result.torque_message = plant.bus.torque_off_all()
            gc.unfreeze()
            _restore_priority(old_policy)
    result.log = getattr(controller, "log", None)
    result.timing = TimingStats(config.rate_hz, np.array(starts), np.array(late), np.array(bus_t),
                                np.array(comp_t), missed)
    return result


def _raise_priority(priority, result):
    if priority is None or not hasattr(os, "sched_setscheduler"):
        return None
    try:
        old = (os.sched_getscheduler(0), os.sched_getparam(0))
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(priority)))
        result.priority = f"SCHED_FIFO {int(priority)}"
        return old
    except (OSError, ValueError) as exc:
        result.priority = f"normal (SCHED_FIFO refused: {exc})"
        return None


def _restore_priority(old) -> None:
    if old is not None:
        try:
            os.sched_setscheduler(0, old[0], old[1])
        except OSError:
            pass


def _warm_up(plant, controller) -> None:
    """One update on the current state, then ``reset()``: the first real tick then does
    not pay for JIT compilation and first-call costs (tens of ms), and the controller
    starts from its initial state. Nothing is written to the servos."""
    frame = plant.read()
    controller.update(frame)
    controller.reset()


def _hw_error(bus, dxl_id: int):
    from .control_table import describe_hardware_error
    try:
        bits = bus.hardware_error(dxl_id)
    except Exception as exc:   # noqa: BLE001 - a servo in error may not answer
        return None, f"(Hardware Error Status unreadable: {exc})"
    return bits, describe_hardware_error(bits)
