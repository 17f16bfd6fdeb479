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
    sample), so an uneven sample rate does not bias the result. The window is a ring
    buffer that grows as needed, updated by one compiled call per sample
    (:func:`controller._kernels.window_add`).
    """

    _INITIAL_CAPACITY = 512      # samples; one 3 s gait cycle at 100 Hz is 300

    def __init__(self, n_segments: int, config: SensingConfig = SensingConfig()):
        self.n_segments = n_segments
        self.config = config
        from ._kernels import window_add, window_add_counts   # numba loads with the first
        self._window_add = window_add                          # tracker, not with controller.sensing
        self._window_add_counts = window_add_counts            # (the CLI parser imports it)
        self.reset()

    def reset(self) -> None:
        feet, cap = 2 * self.n_segments, self._INITIAL_CAPACITY
        self._phases = np.empty(cap)
        self._weights = np.empty(cap)
        self._contacts = np.empty((cap, feet))
        self._ring = np.zeros(2, dtype=np.int64)           # first slot, count
        self._totals = np.array([0.0, np.nan])              # weight sum, last phase
        self._sum = np.zeros(feet)
        self._start: float | None = None
        self._duty = np.full(self.n_segments, np.nan)

    def add(self, phase: float, contact: np.ndarray) -> None:
        """Record per-foot contact (2N,) at gait phase ``phase`` (rad, increasing)."""
        self._make_room(phase)
        self._duty = self._window_add(self._phases, self._weights, self._contacts, self._ring,
                                      self._totals, self._sum, contact, float(phase), self.config.window)

    def add_counts(self, phase: float, capacitance: np.ndarray) -> None:
        """:meth:`add` from the feet's raw capacitance counts (2N,), contact where a count is
        below ``config.contact_below`` (:func:`foot_contact`), in the same compiled call."""
        self._make_room(phase)
        self._duty = self._window_add_counts(self._phases, self._weights, self._contacts, self._ring,
                                             self._totals, self._sum, capacitance, self.config.contact_below,
                                             float(phase), self.config.window)

    def _make_room(self, phase: float) -> None:
        if self._start is None:
            self._start = phase
        if self._ring[1] == self._phases.size:
            self._grow()

    def _grow(self) -> None:
        order = (self._ring[0] + np.arange(self._ring[1])) % self._phases.size   # oldest first
        extra = self._phases.size
        self._phases = np.concatenate([self._phases[order], np.empty(extra)])
        self._weights = np.concatenate([self._weights[order], np.empty(extra)])
        self._contacts = np.concatenate([self._contacts[order], np.empty_like(self._contacts)])
        self._ring[0] = 0

    @property
    def full(self) -> bool:
        """True once a whole window of phase has been seen."""
        return self._start is not None and self._totals[1] - self._start >= self.config.window

    def duty_factors(self) -> np.ndarray:
        """(N,) duty factor of every segment over the window (NaN before any step)."""
        return self._duty.copy()

    @property
    def latest(self) -> np.ndarray:
        """:meth:`duty_factors` without the copy: each sample replaces the array, so a
        reference kept from one sample does not change; do not write to it."""
        return self._duty

    def floating(self) -> np.ndarray:
        """Indices (1-based) of the floating segments; empty until the window is full."""
        if not self.full:
            return np.zeros(0, dtype=int)
        return np.flatnonzero(self._duty < self.config.floating_below) + 1
