"""The safety layer: when to stop commanding the gait and when to switch the torque off.

States (see docs/hardware.md, "Safe states"):

``run``
    every check passes; the controller's targets go out.
``hold``
    no fresh sensor frame for ``sensor_timeout_ms``, or no good bus reply for
    ``bus_timeout_ms``: the controller is not run, the last goals are re-sent every
    tick (the robot holds its pose, the servos' Bus Watchdog stays fed). Three good
    ticks in a row within ``hold_ms`` go back to ``run`` (one good reply amid failures
    may be a stale one arriving late, so it does not count).
``off``
    torque off on every servo: still no data ``hold_ms`` after entering ``hold``; a
    servo status with the hardware-error alert bit (the servo is named, with the bits of
    its Hardware Error Status); servos whose Bus Watchdog tripped (a gap in the host's
    packets longer than ``bus_watchdog_ms``: they stopped where they were and refuse
    goals); Present Load at or above ``overload_percent`` for ``overload_ms`` (servo
    named); SIGINT / SIGTERM; any exception (controller, driver); the end of the trial.
    Final.

:class:`SafetyMonitor` decides; the loop (:mod:`hardware.loop`) acts. Times are
``time.monotonic()`` seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import LoopSettings, RobotConfig

__all__ = ["SafetyMonitor", "Verdict", "RUN", "HOLD", "OFF"]

RUN, HOLD, OFF = "run", "hold", "off"


@dataclass(frozen=True)
class Verdict:
    """``state`` (run / hold / off), ``reason`` (a short tag: "sensor-timeout",
    "bus-timeout", "hardware-error", "overload", ...), ``message`` (one sentence)."""

    state: str
    reason: str = ""
    message: str = ""


class SafetyMonitor:
    """Checks one tick's bus state and sensor age against the ``[loop]`` settings."""

    def __init__(self, config: RobotConfig, settings: LoopSettings | None = None, recover_ticks: int = 3):
        self.config = config
        s = settings or config.loop
        self.sensor_timeout = s.sensor_timeout_ms / 1000.0
        self.bus_timeout = s.bus_timeout_ms / 1000.0
        self.hold_time = s.hold_ms / 1000.0
        self.overload_limit = 10.0 * s.overload_percent        # Present Load unit: 0.1 %
        self.overload_time = s.overload_ms / 1000.0
        self._load_model = np.array([j.model.effort == "load" for j in config.joints])
        self.last_bus_ok: float | None = None
        self.hold_since: float | None = None
        self.hold_reason = ""
        self._over_since: np.ndarray = np.full(len(config.joints), np.nan)
        self.holds = 0
        self.state = RUN
        self.recover_ticks = recover_ticks
        self._streak = 0
        self.hold_detail = ""

    def start(self, now: float) -> None:
        self.last_bus_ok = now

    def check(self, now: float, bus_ok: bool, bus_result: str, alerts, effort: np.ndarray,
              sensor_age: float, hardware_error=None, tripped=(), silence: float = 0.0) -> Verdict:
        """The verdict for this tick. ``hardware_error(dxl_id) -> (bits, text)`` is asked
        for the first alerting servo; ``tripped``: IDs whose Bus Watchdog reads -1 after a
        gap of ``silence`` s in the host's packets."""
        if bus_ok:
            self.last_bus_ok = now
        if alerts:
            dxl_id = alerts[0]
            j = self.config.joint_for_id(dxl_id)
            bits, text = hardware_error(dxl_id) if hardware_error is not None else (None, "unknown")
            return self._off("hardware-error", f"servo ID {dxl_id} ({j.name}) reports a hardware error: {text}")
        if tripped:
            return self._off("watchdog", self._watchdog_message(tripped, silence))
        if bus_ok:
            over = self._load_model & (np.abs(effort) >= self.overload_limit)
            self._over_since[~over] = np.nan
            start = over & np.isnan(self._over_since)
            self._over_since[start] = now
            long = over & (now - self._over_since >= self.overload_time)
            if long.any():
                k = int(np.flatnonzero(long)[0])
                j = self.config.joints[k]
                return self._off("overload", f"servo ID {j.id} ({j.name}) overloaded: load "
                                 f"{abs(int(effort[k])) / 10:.1f} % for {self.overload_time * 1000:.0f} ms")
        problem = ""
        if now - (self.last_bus_ok if self.last_bus_ok is not None else now) > self.bus_timeout:
            problem = "bus-timeout"
            detail = (f"no good servo bus reply for {1000 * (now - self.last_bus_ok):.0f} ms "
                      f"(last: {bus_result or 'ok'})")
        elif sensor_age > self.sensor_timeout:
            problem = "sensor-timeout"
            detail = ("no sensor board frame yet" if sensor_age == float("inf") else
                      f"no sensor board frame for {1000 * sensor_age:.0f} ms")
        if not problem:
            self._streak += 1
            if self.hold_since is None or self._streak >= self.recover_ticks:
                self.hold_since = None
                self.state = RUN
                return Verdict(RUN)
            # back from a hold only after recover_ticks good ticks in a row: a stale reply
            # that lands in a later read window must not end the hold
            problem, detail = self.hold_reason, f"{self.hold_detail} (then only {self._streak} good tick(s))"
        else:
            self._streak = 0
            self.hold_detail = detail
        if self.hold_since is None:
            self.hold_since = now
            self.hold_reason = problem
            self.holds += 1
        if now - self.hold_since >= self.hold_time:
            return self._off(problem, f"{detail}; held the pose {1000 * (now - self.hold_since):.0f} ms")
        self.state = HOLD
        return Verdict(HOLD, problem, detail)

    def _watchdog_message(self, tripped, silence: float) -> str:
        n = len(self.config.joints)
        if len(tripped) == n:
            who = f"all {n} servos"
        else:
            names = ", ".join(f"ID {i} ({self.config.joint_for_id(i).name})" for i in tripped[:4])
            who = f"{len(tripped)} of {n} servos ({names}{', ...' if len(tripped) > 4 else ''})"
        return (f"{who} stopped on their Bus Watchdog: the host sent nothing for {1000 * silence:.0f} ms "
                f"(bus_watchdog_ms = {self.config.bus.bus_watchdog_ms}), so they hold their pose and refuse goals")

    def _off(self, reason: str, message: str) -> Verdict:
        self.state = OFF
        return Verdict(OFF, reason, message)
