"""The paper's two vertical-joint control laws (section IV-B2, eqs. 5 and 6), in SI.

Head controller (eq. 5). The paper's gains map centimetres to degrees: theta [deg] =
K (Z [cm] + a [cm]). Converted once here: theta [rad] = K * CM_PER_DEG * (Z + a) [m] with
``CM_PER_DEG = 100 * pi / 180`` rad per metre per unit gain. Directions follow the text
(positive raises the head):

* ``Z_max >= |Z_min|`` (or only Z_max): raise the head by ``K_p1 (Z_max + a)``;
* otherwise (only Z_min, or it dominates): pitch the head *down* by ``K_p2 (|Z_min| - a)``,
  keeping the head joint at ``a`` above the contour (at |Z_min| = a it holds level);
* no hit at all: pitch the head down by ``theta_0`` (the robot is descending).

The result is clamped to the head joint's range.

Pitch-down controller (eq. 6). The floating segment with the smallest index ``i >= 2``
selects the vertical joint ahead of it, body pitch joint ``i - 1``, which is commanded
``A_p sin(4 tau) - theta_p`` (the paper lists theta_p = pi/6 and calls it a negative
constant: the bias is downward). When that joint is the head joint, this controller
has priority.

Which floating segment it serves is :attr:`PitchDownController.selection`. The paper's
rule, ``"smallest"``, takes the smallest index: the segment nearest the edge when the
floating segments are the ones hanging off it. ``"rearmost-supported"`` takes the
rearmost floating segment whose segment ahead stands (the one hanging from a standing
segment); the head counts as standing, since, as in the paper, the head's own duty
factor is not read. The two agree when the floating segments from index 2 on form one
run; they differ when a segment on top floats too (in the simulator, segment 2 lifted
off the top of a 20 cm box by segment 3, high-centred on its near edge: docs/sim_model.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


__all__ = ["CM_PER_DEG", "HeadController", "HeadCommand", "PitchDownController", "PitchDownCommand",
           "PITCH_SELECTIONS"]

CM_PER_DEG = 100.0 * math.pi / 180.0
"""rad per metre for a paper gain of 1 (degrees per centimetre)."""

PITCH_SELECTIONS = ("smallest", "rearmost-supported")
"""Rules for :attr:`PitchDownController.selection`; the first is the paper's."""


@dataclass(frozen=True)
class HeadCommand:
    angle: float
    """Head joint (body_pitch_1) target, rad."""
    branch: str
    """"raise" (Z_max), "follow" (Z_min) or "no-hit"."""


@dataclass(frozen=True)
class HeadController:
    """Eq. 5 with the paper's gains (K_p1 = 2, K_p2 = 1, a = 6 cm, theta_0 = 2 pi/9)."""

    k_raise: float = 2.0
    """K_p1, paper units (deg per cm)."""
    k_follow: float = 1.0
    """K_p2, paper units (deg per cm)."""
    a: float = 0.06
    """Head joint height above ground at rest, m (the design's, see :meth:`for_design`)."""
    theta_0: float = 2.0 * math.pi / 9.0
    """Downward pitch with no hit, rad."""
    lower: float = -math.pi / 2
    upper: float = math.pi / 2

    @classmethod
    def for_design(cls, design, **gains) -> "HeadController":
        lo, hi = design.limits.body_pitch
        return cls(a=design.head_joint_height, lower=lo, upper=hi, **gains)

    def command(self, z_max: float | None, z_min: float | None) -> HeadCommand:
        if z_max is None and z_min is None:
            angle, branch = -self.theta_0, "no-hit"
        elif z_max is not None and (z_min is None or z_max >= abs(z_min)):
            angle, branch = self.k_raise * CM_PER_DEG * (z_max + self.a), "raise"
        else:
            angle, branch = -self.k_follow * CM_PER_DEG * (abs(z_min) - self.a), "follow"
        return HeadCommand(min(max(angle, self.lower), self.upper), branch)


@dataclass(frozen=True)
class PitchDownCommand:
    joint: int | None
    """Body pitch joint driven (1 = head joint), or None when no segment floats."""
    segment: int | None
    """The floating segment nearest the edge that selected it."""
    angle: float | None
    """Its target, rad."""


@dataclass(frozen=True)
class PitchDownController:
    """Eq. 6 with the paper's A_p = pi/12, theta_p = pi/6 (downward), 4 oscillations a cycle."""

    amplitude: float = math.pi / 12.0
    bias: float = math.pi / 6.0
    """theta_p: magnitude of the downward bias, rad."""
    frequency: float = 4.0
    lower: float = -math.pi / 2
    upper: float = math.pi / 2
    selection: str = "smallest"
    """Which floating segment is served: ``"smallest"`` (the paper) or
    ``"rearmost-supported"`` (the rearmost one whose segment ahead is the head or does not
    float; see the module docs)."""

    def __post_init__(self):
        if self.selection not in PITCH_SELECTIONS:
            raise ValueError(f"selection must be one of {', '.join(PITCH_SELECTIONS)}, got {self.selection!r}")

    @classmethod
    def for_design(cls, design, **params) -> "PitchDownController":
        lo, hi = design.limits.body_pitch
        return cls(lower=lo, upper=hi, **params)

    def select(self, floating) -> tuple[int | None, int | None]:
        """(segment, joint) chosen from floating segment indices (1-based)."""
        floating = {int(i) for i in floating}
        if self.selection == "smallest":
            candidates = [i for i in floating if i >= 2]
            segment = min(candidates, default=None)
        else:
            candidates = [i for i in floating if i == 2 or (i > 2 and i - 1 not in floating)]
            segment = max(candidates, default=None)
        if segment is None:
            return None, None
        return segment, segment - 1

    def angle(self, phase: float) -> float:
        angle = self.amplitude * math.sin(self.frequency * phase) - self.bias
        return min(max(angle, self.lower), self.upper)

    def command(self, floating, phase: float) -> PitchDownCommand:
        segment, joint = self.select(floating)
        if joint is None:
            return PitchDownCommand(None, None, None)
        return PitchDownCommand(joint, segment, self.angle(phase))
