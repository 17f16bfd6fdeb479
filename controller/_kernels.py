"""Compiled inner loop (numba) of the duty-factor window: one call per control tick
instead of a dozen small numpy operations. Same arithmetic, in the same order, as the
deque version it replaced (tested bit-equal)."""

from __future__ import annotations

import numpy as np
from numba import njit

from climbcap._kernels import gait_vector


@njit(cache=True)
def window_add(phases, weights, contacts, ring, totals, per_foot, contact, phase, window):
    """Append one sample to the ring buffer and drop the samples that left the window.

    ``phases`` (cap,), ``weights`` (cap,) and ``contacts`` (cap, feet) hold the samples;
    ``ring`` = [first slot, count]; ``totals`` = [weight sum, last phase (NaN: none)];
    ``per_foot`` (feet,) the phase-weighted contact sums. The caller grows the buffer
    before it is full. Returns the duty factors (a new (feet / 2,) array; NaN while the
    window's weight is 0)."""
    cap = phases.size
    last = totals[1]
    step = 0.0 if np.isnan(last) else phase - last
    totals[1] = phase
    slot = (ring[0] + ring[1]) % cap
    phases[slot] = phase
    weights[slot] = step
    for i in range(per_foot.size):
        c = 1.0 if contact[i] else 0.0
        contacts[slot, i] = c
        per_foot[i] = per_foot[i] + step * c
    totals[0] = totals[0] + step
    ring[1] += 1
    horizon = phase - window
    while ring[1] > 0 and phases[ring[0]] <= horizon:
        old = ring[0]
        w = weights[old]
        for i in range(per_foot.size):
            per_foot[i] = per_foot[i] - w * contacts[old, i]
        totals[0] = totals[0] - w
        ring[0] = (old + 1) % cap
        ring[1] -= 1
    return duty_factors(per_foot, totals[0])


@njit(cache=True)
def window_add_counts(phases, weights, contacts, ring, totals, per_foot, counts, below, phase, window):
    """:func:`window_add` with the feet's raw capacitance ``counts``: a foot is in contact
    where its count is below ``below`` (:func:`controller.sensing.foot_contact`)."""
    return window_add(phases, weights, contacts, ring, totals, per_foot, counts < below, phase, window)


@njit(cache=True)
def template_targets(phase, yaw_offset, pitch_offset, leg_offset, yaw_amplitude, vertical_amplitude,
                     leg_amplitude, lift_amplitude, duty_factor, overrides, lower, upper):
    """A controller's joint targets in one call: the wave templates at ``phase``
    (:func:`climbcap._kernels.gait_vector`), then ``overrides`` rows (joint index, angle;
    rows with index < 0 are skipped, later rows win), clipped to [``lower``, ``upper``] as
    ``np.maximum`` then ``np.minimum`` would (NaN stays NaN)."""
    q = gait_vector(phase, yaw_offset, pitch_offset, leg_offset, yaw_amplitude, vertical_amplitude,
                    leg_amplitude, lift_amplitude, duty_factor)
    for k in range(overrides.shape[0]):
        index = int(overrides[k, 0])
        if index >= 0:
            q[index] = overrides[k, 1]
    for i in range(q.size):
        if q[i] < lower[i]:
            q[i] = lower[i]
        elif q[i] > upper[i]:
            q[i] = upper[i]
    return q


@njit(cache=True)
def duty_factors(per_foot, weight):
    """Mean over each segment's (left, right) feet of ``per_foot / weight`` clipped to
    [0, 1]; NaN for every segment while ``weight`` <= 0."""
    n = per_foot.size // 2
    out = np.empty(n)
    if weight <= 0.0:
        out[:] = np.nan
        return out
    for k in range(n):
        left = min(max(per_foot[2 * k] / weight, 0.0), 1.0)
        right = min(max(per_foot[2 * k + 1] / weight, 0.0), 1.0)
        out[k] = (left + right) * 0.5
    return out
