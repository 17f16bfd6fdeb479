"""The seam between controllers and the world: sensor frames in, joint targets out.

A simulator and the real robot both implement :class:`Plant` with *raw* counts, so the
paper's thresholds live in one place (:mod:`controller.sensing`) and both exercise it.

Joint vector order (:class:`JointLayout`, names as in the Pinocchio and MuJoCo models):
``body_yaw_1 .. body_yaw_{N-1}``, ``body_pitch_1 .. body_pitch_{N-1}``, then
``shoulder_k_left, shoulder_k_right`` for k = 1..N, ``lift_k_left, lift_k_right`` for
k = 1..N, and ``antenna_pitch``. Angles in rad; signs as in :mod:`climbcap.model`
(positive body pitch raises the part ahead of the joint).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from climbcap.design import RobotDesign

__all__ = ["JointLayout", "SensorFrame", "JointTargets", "Plant", "Controller", "SensorError",
           "FSR_MAX", "CAPACITANCE_MAX", "MAX_CLOCK", "SIDES"]

FSR_MAX = 1023
"""Largest raw antenna FSR count (10-bit ADC)."""
CAPACITANCE_MAX = 1023
"""Largest raw MPR121 electrode count (10-bit)."""
SIDES = ("left", "right")
MAX_CLOCK = 1e9
"""Largest |time| (s) and |phase| (rad) a frame may carry (about 50 years of gait)."""


class SensorError(ValueError):
    """A sensor frame is malformed: wrong shape, non-finite angle, count out of range."""


@dataclass(frozen=True)
class JointLayout:
    """Names, order and limits (rad) of the joint vector for an ``n_segments`` robot."""

    n_segments: int
    names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray

    @classmethod
    def from_design(cls, design: RobotDesign) -> "JointLayout":
        N, lim = design.n_segments, design.limits
        names: list[str] = []
        ranges: list[tuple[float, float]] = []
        for kind, rng in (("body_yaw", lim.body_yaw), ("body_pitch", lim.body_pitch)):
            names += [f"{kind}_{i}" for i in range(1, N)]
            ranges += [rng] * (N - 1)
        for kind, rng in (("shoulder", lim.shoulder), ("lift", lim.lift)):
            names += [f"{kind}_{k}_{s}" for k in range(1, N + 1) for s in SIDES]
            ranges += [rng] * (2 * N)
        names.append("antenna_pitch")
        ranges.append(lim.antenna)
        lo, hi = np.array(ranges).T
        return cls(N, tuple(names), lo, hi)

    def __len__(self) -> int:
        return len(self.names)

    @property
    def yaw(self) -> slice:
        return slice(0, self.n_segments - 1)

    @property
    def pitch(self) -> slice:
        return slice(self.n_segments - 1, 2 * (self.n_segments - 1))

    @property
    def shoulder(self) -> slice:
        start = 2 * (self.n_segments - 1)
        return slice(start, start + 2 * self.n_segments)

    @property
    def lift(self) -> slice:
        start = 2 * (self.n_segments - 1) + 2 * self.n_segments
        return slice(start, start + 2 * self.n_segments)

    @property
    def antenna(self) -> int:
        return len(self.names) - 1

    def pitch_index(self, joint: int) -> int:
        """Index of ``body_pitch_{joint}`` (joint 1 = the head joint)."""
        if not 1 <= joint <= self.n_segments - 1:
            raise ValueError(f"body pitch joint must be in 1..{self.n_segments - 1}, got {joint}")
        return self.pitch.start + joint - 1

    def index(self, name: str) -> int:
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f"no joint named {name!r}") from None

    def clamp(self, angles: np.ndarray) -> np.ndarray:
        """Angles clamped to the joint limits."""
        return np.minimum(np.maximum(angles, self.lower), self.upper)


def _counts(name: str, value, size: int, top: int) -> np.ndarray:
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):
        raise SensorError(f"{name} must be {size} counts, got {value!r}") from None
    if arr.shape != (size,):
        raise SensorError(f"{name} must have {size} values, got shape {arr.shape}")
    if arr.dtype.kind == "f":
        if not np.all(np.isfinite(arr)):
            raise SensorError(f"{name} must be finite counts, got {arr.tolist()}")
        if not np.all(arr == np.round(arr)):
            raise SensorError(f"{name} must be whole counts, got {arr.tolist()}")
        if np.any(np.abs(arr) > top):
            raise SensorError(f"{name} must be counts in 0..{top}, got {arr.tolist()}")
    elif arr.dtype.kind not in "iu":
        raise SensorError(f"{name} must be integer counts, got {arr.dtype}")
    arr = arr.astype(np.int64)
    if np.any(arr < 0) or np.any(arr > top):
        raise SensorError(f"{name} must be counts in 0..{top}, got {arr.tolist()}")
    return arr


@dataclass(frozen=True)
class SensorFrame:
    """One reading of the robot's sensors.

    ``time`` s; ``phase`` gait phase in rad (2 pi per gait cycle, increasing, not wrapped);
    ``joints`` measured joint angles in :class:`JointLayout` order, rad; ``fsr`` the two raw
    antenna FSR counts (0..1023); ``capacitance`` one raw MPR121 count per foot (0..1023), in
    the order foot_1_left, foot_1_right, foot_2_left, ...
    """

    time: float
    phase: float
    joints: np.ndarray
    fsr: np.ndarray
    capacitance: np.ndarray

    @classmethod
    def checked(cls, layout: JointLayout, time: float, phase: float, joints, fsr, capacitance) -> "SensorFrame":
        """A validated frame; :class:`SensorError` names the field and the cause."""
        for name, value in (("time", time), ("phase", phase)):
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise SensorError(f"{name} must be a number, got {value!r}")
            try:
                v = float(value)
            except OverflowError:               # an integer past the float range
                raise SensorError(f"{name} must be finite, got an integer of {len(str(abs(value)))} digits") from None
            if not math.isfinite(v):
                raise SensorError(f"{name} must be finite, got {value}")
            if abs(v) > MAX_CLOCK:
                raise SensorError(f"{name} must be within +/-{MAX_CLOCK:g}, got {value}")
        try:
            q = np.asarray(joints, dtype=float)
        except (TypeError, ValueError, OverflowError):
            raise SensorError(f"joints must be {len(layout)} numbers, got {joints!r}") from None
        if q.shape != (len(layout),):
            raise SensorError(f"joints must have {len(layout)} angles, got shape {q.shape}")
        if not np.all(np.isfinite(q)):
            bad = [layout.names[i] for i in np.flatnonzero(~np.isfinite(q))]
            raise SensorError(f"joints must be finite, got non-finite {', '.join(bad)}")
        return cls(float(time), float(phase), q,
                   _counts("fsr", fsr, 2, FSR_MAX),
                   _counts("capacitance", capacitance, 2 * layout.n_segments, CAPACITANCE_MAX))


@dataclass(frozen=True)
class JointTargets:
    """Joint position targets (rad) in :class:`JointLayout` order, for time ``time`` (s)."""

    time: float
    positions: np.ndarray
    held: bool = False
    """True when the controller repeated its previous targets (see the controller docs)."""


@runtime_checkable
class Plant(Protocol):
    """A robot, real or simulated, that a controller drives."""

    layout: JointLayout

    def read(self) -> SensorFrame: ...

    def write(self, targets: JointTargets) -> None: ...


@runtime_checkable
class Controller(Protocol):
    """Maps sensor frames to joint targets."""

    def reset(self) -> None: ...

    def update(self, frame: SensorFrame) -> JointTargets: ...
