"""Antenna obstacle-height estimator (paper, section IV-B1).

The antenna joint probes with ``A_a sin(w_a tau)`` (A_a = 5 pi/18, w_a = 4, tau the gait
phase: four oscillations per gait cycle). The antenna tip's height relative to the head
joint is ``z = L_1 sin(theta_v1) + L_a sin(theta_v1 + theta_a)`` from the *measured* head
pitch and antenna angles and the design's L_1 (head joint to antenna joint) and L_a.

The histories H (hit or void) and Z (tip height) cover the last ``window`` rad of gait
phase (default pi/2: one antenna oscillation, the interval between the controller's
decisions). Z_max is the mean of the three highest *positive* hit heights and Z_min the
mean of the three lowest *negative* ones; with fewer than three such hits the mean is
over those there are, and with none the value is empty (None). A hit exactly at z = 0
counts for neither.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

__all__ = ["ANTENNA_AMPLITUDE", "ANTENNA_FREQUENCY", "probe_angle", "tip_height",
           "AntennaEstimate", "AntennaEstimator", "extreme_means"]

ANTENNA_AMPLITUDE = 5.0 * math.pi / 18.0
"""A_a, rad."""
ANTENNA_FREQUENCY = 4.0
"""w_a, oscillations per gait cycle (rad of antenna phase per rad of gait phase)."""


def probe_angle(phase: float, amplitude: float = ANTENNA_AMPLITUDE,
                frequency: float = ANTENNA_FREQUENCY) -> float:
    """Antenna joint target A_a sin(w_a tau), rad."""
    return amplitude * math.sin(frequency * phase)


def tip_height(theta_v1, theta_a, head_length: float, antenna_length: float):
    """z = L_1 sin(theta_v1) + L_a sin(theta_v1 + theta_a), m (scalars or arrays)."""
    return head_length * np.sin(theta_v1) + antenna_length * np.sin(np.add(theta_v1, theta_a))


def extreme_means(z: np.ndarray, count: int = 3) -> tuple[float | None, float | None]:
    """(Z_max, Z_min) from hit heights ``z``: means of the ``count`` highest positive and
    the ``count`` lowest negative values; None where there are none."""
    z = np.asarray(z, dtype=float)
    pos = z[z > 0.0]
    neg = z[z < 0.0]
    return _mean_within(np.sort(pos)[-count:]), _mean_within(np.sort(neg)[:count])


def _mean_within(values: np.ndarray) -> float | None:
    """Mean of ``values``, clipped to their range (rounding can step outside it)."""
    if not values.size:
        return None
    return float(min(max(values.mean(), values.min()), values.max()))


@dataclass(frozen=True)
class AntennaEstimate:
    """Obstacle heights relative to the head joint, m (None: empty)."""

    z_max: float | None
    z_min: float | None
    hits: int
    samples: int

    @property
    def any_hit(self) -> bool:
        return self.hits > 0


class AntennaEstimator:
    """Histories H and Z over a window of gait phase, and Z_max / Z_min from them."""

    def __init__(self, head_length: float, antenna_length: float, window: float = math.pi / 2):
        if not (math.isfinite(window) and window > 0):
            raise ValueError(f"window must be > 0 rad, got {window}")
        self.head_length = head_length
        self.antenna_length = antenna_length
        self.window = window
        self.reset()

    def reset(self) -> None:
        self._history: deque[tuple[float, bool, float]] = deque()   # (phase, hit, z)

    def add(self, phase: float, hit: bool, theta_v1: float, theta_a: float) -> float:
        """Record one sample; returns its tip height z, m."""
        z = self.head_length * math.sin(theta_v1) + self.antenna_length * math.sin(theta_v1 + theta_a)
        self._history.append((phase, bool(hit), z))
        horizon = phase - self.window
        while self._history and self._history[0][0] <= horizon:
            self._history.popleft()
        return z

    @property
    def history(self) -> tuple[np.ndarray, np.ndarray]:
        """(H, Z): hit flags and tip heights in the window, oldest first."""
        if not self._history:
            return np.zeros(0, bool), np.zeros(0)
        _, h, z = zip(*self._history)
        return np.array(h, bool), np.array(z)

    def estimate(self) -> AntennaEstimate:
        H, Z = self.history
        z_max, z_min = extreme_means(Z[H])
        return AntennaEstimate(z_max, z_min, int(H.sum()), len(H))
