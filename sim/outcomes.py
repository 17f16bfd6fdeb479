"""What a trial's outcome means: the names, the rules' revision, and the stuck rule.

Kept apart from :mod:`sim.trial` (which loads MuJoCo) so that ``climbcap sim --help``
describes the outcomes from the same constants the trials are judged by; numpy only.
"""

from __future__ import annotations

import numpy as np

__all__ = ["OUTCOMES", "OUTCOME_RULES", "STUCK_CYCLES", "STUCK_ADVANCE", "net_advance"]

STUCK_CYCLES = 3
"""Gait cycles over which a trial without success must have advanced to be a ``timeout``."""
STUCK_ADVANCE = 0.01
"""Net advance per gait cycle below which such a trial is ``stuck``, m."""

OUTCOMES = {
    "success": "the head fully passed the far side (the head joint beyond the obstacle's far edge, "
               "over the obstacle), with the time it happened; the trial stops there",
    "detour": "the head passed the far edge beside the obstacle, never having been over its top: the "
              "robot walked around it, a failure to climb; the trial stops there",
    "side-exit": "the head passed the far edge beside the obstacle after having been over its top (for "
                 "two boxes, the second's; on the pile, its settled summit): the robot climbed on, turned "
                 "and left the top by a side, a failure (the head did not pass the far side); the trial "
                 "stops there",
    "stuck": f"no success, and the robot's centre advanced less than {100 * STUCK_ADVANCE:g} cm per gait "
             f"cycle over the last {STUCK_CYCLES} cycles (cycle means: swaying in place is not progress)",
    "timeout": "no success, but still advancing at the end",
    "diverged": "the simulation broke down (NaN, a MuJoCo warning, runaway motion); not a failure of "
                "the robot",
    "walked": "flat ground (no obstacle to climb)",
}
"""Every outcome a trial can have, in words."""

OUTCOME_RULES = 4
"""Revision of what a trial's outcome and metrics mean. It is part of every trial's
versions (:func:`sim.trial.versions`), and so of every sweep key: a stored result is never
reused under rules it was not judged by. 1: any head past the far edge was a success; 2
(from 2026-12-18): a head past it beside the obstacle is a ``detour``, and trials on a
loose heap record the summit; 3 (from 2026-12-22): ``stuck`` is judged on the net advance
over the last :data:`STUCK_CYCLES` cycles (:func:`net_advance`), not on the centre's range
over the last one (the body's sway alone spans more than 1 cm, so a robot pinned at a face
read ``timeout``); 4 (from 2026-12-23): a head past the far edge beside the obstacle after
it was over the top is a ``side-exit``, no longer a ``detour``."""


def net_advance(time, x, period: float, cycles: float = STUCK_CYCLES) -> tuple[float, float]:
    """How far ``x`` (m, sampled at ``time``, s) advanced over the last ``cycles`` gait
    cycles of ``period`` s, and over how many cycles that is (fewer if the trial is
    shorter): the mean over the last cycle minus the mean over the cycle ``cycles``
    earlier, so that motion within a cycle (the body's sway) cancels. A trial of one
    cycle or less compares its last sample with its first."""
    time, x = np.asarray(time, float), np.asarray(x, float)
    span = float(time[-1] - time[0])
    window = min(float(cycles) * period, span - period)
    if window <= 0.0:
        return float(x[-1] - x[0]), span / period
    end = float(time[-1])
    last = x[time >= end - period].mean()
    before = x[(time >= end - period - window) & (time <= end - window)].mean()
    return float(last - before), window / period
