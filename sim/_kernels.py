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


@njit(cache=True)
def noiseless_counts(antenna, feet, max_count, fsr_a, fsr_p, hit_force, grounded, suspended, s0,
                     contact_force, width, force_cap):
    """Raw counts without noise: (fsr (2,), capacitance (n_feet,)) int64, the curves of
    :class:`sim.sensors.FsrModel` and :class:`sim.sensors.CapacitanceModel`, rounded
    half to even like ``np.rint``. Forces are >= 0; a non-finite one returns ok=False."""
    ok = np.isfinite(antenna)
    f = min(antenna, force_cap)
    fsr_value = np.rint(-max_count * np.expm1(-fsr_a * (f / hit_force) ** fsr_p))
    fsr = np.empty(2, dtype=np.int64)
    fsr[0] = fsr[1] = np.int64(fsr_value) if ok else 0
    cap = np.empty(feet.size, dtype=np.int64)
    scale = (suspended - grounded) / s0
    for i in range(feet.size):
        x = feet[i]
        if not np.isfinite(x):
            ok = False
            cap[i] = 0
            continue
        s = 1.0 / (1.0 + np.exp(-(contact_force - min(x, force_cap)) / width))
        cap[i] = np.int64(np.rint(grounded + scale * s))
    return fsr, cap, ok


@njit(cache=True)
def contact_counts(efc_address, exclude, geom, efc_force, foot_slot, is_antenna, params):
    """:func:`elliptic_contact_loads` then :func:`noiseless_counts` in one call (one
    dispatch less per control tick). ``params``: n_feet, max_count, fsr_a, fsr_p,
    hit_force, grounded, suspended, s0, contact_force, width, force_cap."""
    antenna, feet = elliptic_contact_loads(efc_address, exclude, geom, efc_force, foot_slot, is_antenna,
                                           int(params[0]))
    return noiseless_counts(max(antenna, 0.0), np.maximum(feet, 0.0), params[1], params[2], params[3],
                            params[4], params[5], params[6], params[7], params[8], params[9], params[10])


@njit(cache=True)
def touch_counts(sensordata, start, params):
    """:func:`noiseless_counts` from MuJoCo touch sensors: ``sensordata[start]`` the
    antenna's summed normal force, then one per foot (``params`` as :func:`contact_counts`)."""
    n = int(params[0])
    feet = np.empty(n)
    for i in range(n):
        feet[i] = max(sensordata[start + 1 + i], 0.0)
    return noiseless_counts(max(sensordata[start], 0.0), feet, params[1], params[2], params[3], params[4],
                            params[5], params[6], params[7], params[8], params[9], params[10])


@njit(cache=True)
def cylinder_top(centre_z, axis_z, radius, half_length):
    """Height of a cylinder's highest point, m: its centre's height ``centre_z``, its
    axis's z component ``axis_z``, its ``radius`` and ``half_length``."""
    tilt = abs(axis_z)
    return centre_z + radius * np.sqrt(max(1.0 - tilt * tilt, 0.0)) + half_length * tilt


@njit(cache=True)
def cylinder_tops(geom_xpos, geom_xmat, geoms, radius, half_length):
    """:func:`cylinder_top` of each cylinder geom in ``geoms``, m."""
    tops = np.empty(geoms.size)
    for k in range(geoms.size):
        g = geoms[k]
        tops[k] = cylinder_top(geom_xpos[g, 2], geom_xmat[g, 8], radius[k], half_length[k])
    return tops


@njit(cache=True)
def summit_piece_under(point, geom_xpos, geom_xmat, geoms, radius, half_length, height, level):
    """Index (into ``geoms``) of the first cylinder that ``point`` is over, or -1: see
    :meth:`sim.summit.Summit.under` (a piece counts while its top is within its radius of
    ``height`` and its |axis z| is at most ``level``)."""
    px, py, pz = point[0], point[1], point[2]
    for k in range(geoms.size):
        g = geoms[k]
        ux, uy, uz = geom_xmat[g, 2], geom_xmat[g, 5], geom_xmat[g, 8]
        cx, cy, cz = geom_xpos[g, 0], geom_xpos[g, 1], geom_xpos[g, 2]
        r, h, tilt = radius[k], half_length[k], abs(uz)
        if tilt > level or cylinder_top(cz, uz, r, h) < height - r:
            continue
        along = (px - cx) * ux + (py - cy) * uy + (pz - cz) * uz
        if abs(along) > h:
            continue
        dx, dy = px - (cx + along * ux), py - (cy + along * uy)
        if dx * dx + dy * dy <= r * r and pz > cz + along * uz:
            return k
    return -1


@njit(cache=True)
def state_health(qpos, qvel, warnings, root_dof, max_speed, max_spin):
    """0 if the state is healthy; 1: a NaN or infinity in ``qpos``/``qvel``; 2: a MuJoCo
    warning was raised (``warnings``: ``data.warning.number``); 3: the free joint at
    ``root_dof`` moves faster than ``max_speed`` m/s or spins faster than ``max_spin``
    rad/s. See :class:`sim.trial.TrialWorld` (one call per control tick)."""
    total = 0.0
    for x in qpos:
        total += x
    for x in qvel:
        total += x
    if not np.isfinite(total):
        return 1
    for n in warnings:
        if n:
            return 2
    v = qvel[root_dof:root_dof + 6]
    if v[0] * v[0] + v[1] * v[1] + v[2] * v[2] > max_speed * max_speed \
            or v[3] * v[3] + v[4] * v[4] + v[5] * v[5] > max_spin * max_spin:
        return 3
    return 0


@njit(cache=True)
def record_tick(k, time, times, heads, centres, head, xpos, segments, qpos, qvel, warnings, root_dof,
                max_speed, max_spin):
    """A trial's bookkeeping of one control tick in one call: row ``k`` of ``times``,
    ``heads`` (the head joint's position ``head``) and ``centres`` (the mean of ``xpos``
    over ``segments``, as :func:`mean_of_rows`), then :func:`state_health`'s code."""
    times[k] = time
    for i in range(3):
        heads[k, i] = head[i]
    centres[k, :] = mean_of_rows(xpos, segments)
    return state_health(qpos, qvel, warnings, root_dof, max_speed, max_spin)


@njit(cache=True)
def mean_of_rows(array, rows):
    """Mean of ``array[rows]`` over the rows (3,), as ``numpy.mean`` sums then divides."""
    out = np.zeros(array.shape[1])
    for r in rows:
        out += array[r]
    return out / rows.size
