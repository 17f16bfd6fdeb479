"""Compiled inner loop (numba) of the sensor read: contact normal forces summed per foot
and over the antenna, in one pass over MuJoCo's contact list (numpy needs a dozen tiny
array operations for it, which cost more than the physics step's share allows)."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def elliptic_contact_loads(efc_address, exclude, geom, efc_force, foot_slot, is_antenna, n_feet):
    """(antenna total N, per-foot N (n_feet,)) for elliptic cones, where a contact's
    first constraint row is its normal force. ``geom`` (ncon, 2); ``foot_slot`` maps a
    geom id (index -1: a flex) to its foot or ``n_feet``; ``is_antenna`` likewise."""
    feet = np.zeros(n_feet + 1)
    antenna = 0.0
    for i in range(efc_address.size):
        adr = efc_address[i]
        if adr < 0 or exclude[i] != 0:
            continue
        fn = efc_force[adr]
        g1, g2 = geom[i, 0], geom[i, 1]
        feet[foot_slot[g1]] += fn
        feet[foot_slot[g2]] += fn
        if is_antenna[g1] != is_antenna[g2]:
            antenna += fn
    return antenna, feet[:n_feet]
