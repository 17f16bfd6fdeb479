"""What moves the emulated servos and feeds the emulated board.

A physics object has ``lockstep`` (bool), ``attach(emulator)``, ``before_read(bus, group)``
(refresh Present registers), ``on_goal_sync_write(bus)`` and ``board_sample()`` ->
``(fsr (2,), electrodes (n,))``; a lock-step physics also returns from
``on_goal_sync_write`` the board frame values to publish for the new state (see
:mod:`hardware.hil`). :class:`KinematicPhysics` is the default: no simulator.
"""

from __future__ import annotations

import time

__all__ = ["KinematicPhysics"]


class KinematicPhysics:
    """Each servo with torque on moves toward its goal at ``speed`` ticks/s; Present Load
    is proportional to the remaining error (saturating at +/-1000, i.e. 100 %); the board
    reports fixed counts (``fsr``, ``electrodes``: settable at any time)."""

    lockstep = False

    def __init__(self, speed: float = 4000.0, fsr=(0, 0), electrodes=None, load_gain: float = 2.0):
        self.speed = speed
        self.fsr = list(fsr)
        self.electrodes = electrodes
        self.load_gain = load_gain
        self.forced_load: dict[int, int] = {}
        """Present Load to report for these IDs whatever the motion (fault injection)."""
        self._last = None

    def attach(self, emulator) -> None:
        if self.electrodes is None:
            self.electrodes = [3] * emulator.board.n_electrodes

    def before_read(self, bus, group: bool = True) -> None:
        now = time.monotonic()
        dt = 0.0 if self._last is None else min(now - self._last, 0.1)
        self._last = now
        step = self.speed * dt
        for s in bus.servos.values():
            pos, goal = s.get("present_position"), s.get("goal_position")
            if not s.torque:
                s.set("present_velocity", 0)
                s.set("present_load", 0)
                continue
            err = goal - pos
            move = max(-step, min(step, err))
            new = int(round(pos + move))
            s.set("present_position", new)
            s.set("present_velocity", int(round(move / dt / 15.63)) if dt > 0 else 0)   # unit 0.229 rpm = 15.63 ticks/s
            load = self.forced_load.get(s.dxl_id, int(self.load_gain * (goal - new)))
            s.set("present_load", max(-1000, min(1000, load)))

    def on_goal_sync_write(self, bus):
        return None

    def board_sample(self):
        return self.fsr, self.electrodes
