"""The paper's experiments as named scenarios (DESIGN.md section 4; paper, section IV).

A :class:`Scenario` is an obstacle spec, a controller, a gait change and a budget of gait
cycles, with the result the paper reports. ``climbcap sim --scenario NAME`` runs one;
:func:`Scenario.trial` gives the :class:`sim.trial.TrialConfig` for a seed, with the
paper's protocol (antenna tip 5 cm before the obstacle) and, when asked, the
randomization a reproduction uses: start offset within +-2 cm, heading within +-3 deg,
friction within +-10 %.

Budgets. The paper gives 14 cycles for the boxes, 10 for the bundled cylinders and the
open-loop runs, 150 s for the two obstacles and 80 s for the pipe; for the shifting pile
it gives none, so the pile gets 150 s like the other long course. A budget in seconds
stays in seconds when a design file changes the gait's period.

The bundled cylinders are stacked with ``layers=nearest``: with 9 cm tubes the paper's
"15 cm" and "25 cm" bundles are 2 and 3 layers (16.8 and 24.6 cm tops).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from climbcap.errors import ClimbcapError

__all__ = ["Scenario", "SCENARIOS", "scenario", "ScenarioError"]


class ScenarioError(ClimbcapError, ValueError):
    """Unknown scenario name."""


@dataclass(frozen=True)
class Scenario:
    name: str
    obstacle: str
    """Obstacle spec string (:func:`sim.obstacles.parse_obstacle`)."""
    controller: str
    cycles: float
    paper: str
    """The paper's result, in words."""
    paper_successes: tuple[int, int] | None = None
    """(successes, trials) the paper reports, where it gives counts."""
    vertical_amplitude: float | None = None
    """A_v for this experiment (None: the gait's own)."""
    description: str = ""
    needs_summit: bool = False
    """The paper's success also asks that the head went over the heap's summit first
    (the pile: "reached the peak and exited"); see :mod:`sim.summit`."""
    seconds: float | None = None
    """The budget in seconds, where the paper gives one (``cycles`` is then its value at
    the paper's 3 s period); :meth:`budget_cycles` turns it into cycles of the gait run."""

    def budget_cycles(self, gait) -> float:
        """The budget in cycles of ``gait``: ``seconds`` over its period, else ``cycles``."""
        return self.cycles if self.seconds is None else self.seconds / gait.period

    def trial(self, design, gait, seed: int = 0, *, randomize: bool = False, settings=None):
        """The :class:`sim.trial.TrialConfig` of this scenario for ``seed``. ``randomize``
        draws the start offset (+-2 cm), heading (+-3 deg) and friction (+-10 % of the
        design's mu) from ``seed``."""
        from .obstacles import parse_obstacle
        from .trial import TrialConfig
        if self.vertical_amplitude is not None:
            gait = gait.replace(vertical_amplitude=self.vertical_amplitude)
        offset = yaw = 0.0
        if randomize:
            rng = np.random.default_rng([seed, 2025])
            offset = float(rng.uniform(-0.02, 0.02))
            yaw = float(rng.uniform(-1.0, 1.0) * math.radians(3.0))
            design = dataclasses.replace(design, mu=float(design.mu * rng.uniform(0.9, 1.1)))
        extra = {} if settings is None else {"settings": settings}
        return TrialConfig(design, parse_obstacle(self.obstacle), controller=self.controller, gait=gait,
                           cycles=self.budget_cycles(gait), seed=seed, start_offset=offset, yaw=yaw, **extra)


_WAVE = 2.0 * math.pi / 9.0          # the paper's largest stable A_v for the open-loop runs

SCENARIOS: dict[str, Scenario] = {s.name: s for s in [
    Scenario("box-15", "box:0.15", "feedback", 14, "passes (10 / 10)", (10, 10),
             description="feedback controller, 15 cm box (120 x 45 cm), 14 cycles"),
    Scenario("box-20", "box:0.2", "feedback", 14, "passes (10 / 10)", (10, 10),
             description="feedback controller, 20 cm box, 14 cycles"),
    Scenario("cylinders-15", "cylinders:height=0.15,layers=nearest", "feedback", 10, "passes (10 / 10)",
             (10, 10), description="feedback controller, bundled 9 cm tubes, 2 layers (16.8 cm), 10 cycles"),
    Scenario("cylinders-25", "cylinders:height=0.25,layers=nearest", "feedback", 10, "passes (10 / 10)",
             (10, 10), description="feedback controller, bundled 9 cm tubes, 3 layers (24.6 cm), 10 cycles"),
    Scenario("two-obstacles", "two-boxes", "feedback", 50, "passes within 150 s (5 / 5)", (5, 5),
             description="feedback controller, boxes of 15 and 13 cm 0.5 m apart with metal beams, 150 s",
             seconds=150.0),
    Scenario("pile", "pile", "feedback", 50, "reaches the peak and exits (5 / 5)", (5, 5),
             description="feedback controller, pile of shifting 9 cm cylinders 5-15 cm long, "
                         "60 x 60 cm, up to 20 cm, 150 s; success: the head over the settled top "
                         "layer, then out", needs_summit=True, seconds=150.0),
    Scenario("pipe", "pipe", "feedback", 80.0 / 3.0, "traversed in 80 s", None,
             description="feedback controller, 3 m pipe of 0.2 m radius with robot-sized rocks, 80 s",
             seconds=80.0),
    Scenario("open-loop-box-5", "box:0.05", "open-loop-flat", 10, "passes", None, 0.0,
             "open loop without the vertical wave, 5 cm box, 10 cycles"),
    Scenario("open-loop-box-10", "box:0.1", "open-loop-flat", 10, "stuck after two segments", None, 0.0,
             "open loop without the vertical wave, 10 cm box, 10 cycles"),
    Scenario("open-loop-wave-box-5", "box:0.05", "open-loop", 10, "passes", None, _WAVE,
             "open loop with the vertical wave (A_v = 2 pi/9), 5 cm box, 10 cycles"),
    Scenario("open-loop-wave-box-10", "box:0.1", "open-loop", 10, "passes", None, _WAVE,
             "open loop with the vertical wave (A_v = 2 pi/9), 10 cm box, 10 cycles"),
    Scenario("open-loop-wave-box-15", "box:0.15", "open-loop", 10, "fully blocked", None, _WAVE,
             "open loop with the vertical wave (A_v = 2 pi/9), 15 cm box, 10 cycles"),
    Scenario("open-loop-box-15-14", "box:0.15", "open-loop", 14, "fails (Fig. 9)", None, _WAVE,
             "open loop with the vertical wave, 15 cm box, 14 cycles (the feedback runs' budget)"),
    Scenario("open-loop-box-20-14", "box:0.2", "open-loop", 14, "fails (Fig. 9)", None, _WAVE,
             "open loop with the vertical wave, 20 cm box, 14 cycles"),
]}
"""Every scenario by name."""


def scenario(name: str) -> Scenario:
    """The scenario called ``name``; :class:`ScenarioError` naming the known ones."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ScenarioError(f"unknown scenario {name!r}; known: {', '.join(SCENARIOS)}") from None
