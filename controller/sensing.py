"""Tactile sensing: antenna hit/void, foot contact, per-segment duty factor, floating segments.

Thresholds (paper, section III): an antenna FSR count *above* 300 (about 1 N) is a hit;
a foot capacitance count *below* 50 is contact; a segment whose duty factor is *below*
0.2 floats. The boundary values themselves (300, 50, 0.2) are not hits, contacts or
floating.

Duty factor: the fraction of time a segment's feet touch the ground, averaged over its
two feet, over a sliding window of the last ``window`` rad of gait phase (default
2 pi: one gait cycle, so a leg that steps normally with duty factor D reads D). Until a
full window has been seen no segment is reported floating.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

__all__ = ["SensingConfig", "antenna_hit", "foot_contact", "DutyFactorTracker"]


@dataclass(frozen=True)
class SensingConfig:
    """Sensor thresholds and the duty-factor window."""

    fsr_hit_above: int = 300
    contact_below: int = 50
    floating_below: float = 0.2
    window: float = 2.0 * math.pi
    """Duty-factor window, rad of gait phase."""

    def __post_init__(self):
        if not 0 <= self.fsr_hit_above < 1023:
            raise ValueError(f"fsr_hit_above must be in 0..1022, got {self.fsr_hit_above}")
        if not 0 < self.contact_below <= 1023:
            raise ValueError(f"contact_below must be in 1..1023, got {self.contact_below}")
        if not 0.0 < self.floating_below < 1.0:
            raise ValueError(f"floating_below must be in (0, 1), got {self.floating_below}")
        if not (math.isfinite(self.window) and self.window > 0):
            raise ValueError(f"window must be > 0 rad, got {self.window}")


def antenna_hit(fsr: np.ndarray, config: SensingConfig = SensingConfig()) -> bool:
    """True when either FSR count is above the hit threshold."""
    return bool(fsr[0] > config.fsr_hit_above or fsr[1] > config.fsr_hit_above)


def foot_contact(capacitance: np.ndarray, config: SensingConfig = SensingConfig()) -> np.ndarray:
    """Per-foot contact (bool array): count below the contact threshold."""
    return capacitance < config.contact_below


class DutyFactorTracker:
    """Sliding-window duty factor of every segment from per-foot contact samples.

    Samples are weighted by the phase they cover (the phase step since the previous
    sample), so an uneven sample rate does not bias the result.
    """

    def __init__(self, n_segments: int, config: SensingConfig = SensingConfig()):
        self.n_segments = n_segments
        self.config = config
        self.reset()

    def reset(self) -> None:
        self._samples: deque[tuple[float, float, np.ndarray]] = deque()   # (phase, weight, contact)
        self._sum = np.zeros(2 * self.n_segments)
        self._weight = 0.0
        self._start: float | None = None
        self._last: float | None = None

    def add(self, phase: float, contact: np.ndarray) -> None:
        """Record per-foot contact (2N,) at gait phase ``phase`` (rad, increasing)."""
        if self._last is None:
            self._start = phase
            step = 0.0
        else:
            step = phase - self._last
        self._last = phase
        c = contact.astype(float)
        self._samples.append((phase, step, c))
        self._sum += step * c
        self._weight += step
        horizon = phase - self.config.window
        while self._samples and self._samples[0][0] <= horizon:
            _, w, old = self._samples.popleft()
            self._sum -= w * old
            self._weight -= w

    @property
    def full(self) -> bool:
        """True once a whole window of phase has been seen."""
        return self._last is not None and self._last - self._start >= self.config.window

    def duty_factors(self) -> np.ndarray:
        """(N,) duty factor of every segment over the window (NaN before any step)."""
        if self._weight <= 0.0:
            return np.full(self.n_segments, np.nan)
        per_foot = self._sum / self._weight
        np.maximum(per_foot, 0.0, out=per_foot)      # clip to [0, 1] (rounding), without
        np.minimum(per_foot, 1.0, out=per_foot)      # np.clip's per-call overhead
        return (per_foot[0::2] + per_foot[1::2]) * 0.5     # feet are (left, right) per segment

    def floating(self) -> np.ndarray:
        """Indices (1-based) of the floating segments; empty until the window is full."""
        if not self.full:
            return np.zeros(0, dtype=int)
        return np.flatnonzero(self.duty_factors() < self.config.floating_below) + 1
