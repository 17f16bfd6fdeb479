"""Sensor synthesis: MuJoCo contact forces -> the raw counts a real robot's sensors give.

The controller (:mod:`controller.sensing`) only ever sees raw integer counts 0..1023, on the
robot and in simulation alike. This module turns simulated contact forces into those counts,
so the paper's thresholds (antenna FSR count > 300 = hit, foot capacitance count < 50 =
contact) are exercised unchanged by simulated trials.

Antenna FSR (:class:`FsrModel`)
    A 0..10 N force sensing resistor read by a 10-bit ADC. The paper gives two points of its
    curve: nothing at 0 N, and the hit threshold 300 counts at about 1 N; the sensor's range
    ends at 10 N. We use a stretched exponential (Weibull) saturating curve through all three::

        counts(F) = max_count * (1 - exp(-(F / F0) ** p))

    with ``p`` and ``F0`` solved so that counts(hit_force) == hit_count exactly and the
    unrounded curve equals max_count - 1/4 at saturation_force (so the *rounded* count is
    max_count there; round-half-to-even makes "- 1/2" read one short)::

        a  = -ln(1 - hit_count / max_count)                            (0.3471 with the defaults)
        b  = ln(4 max_count)                                           (8.317)
        p  = ln(b / a) / ln(saturation_force / hit_force)              (1.380)
        F0 = hit_force * a ** (-1 / p)                                 (2.153 N)

    With the defaults: 0 N -> 0, 0.5 N -> 128, 1 N -> 300, 2 N -> 608, 5 N -> 981, and
    1023 from 9.39 N on. ``p == 1`` would be the plain exponential; the data the paper gives
    cannot pin the shape further, and this is the simplest monotone curve that honours every
    published number (the plain exponential through the hit point reads only 991 at the end
    of the 10 N range, and a ``saturation_force`` parameter would do nothing).

Foot capacitance (:class:`CapacitanceModel`)
    An MPR121 electrode count: above 200 with the foot suspended, below 5 grounded. We use a
    logistic in the foot's normal force, rescaled so that 0 N reads exactly ``suspended``::

        s(F)      = 1 / (1 + exp((F - contact_force) / width))
        counts(F) = grounded + (suspended - grounded) * s(F) / s(0)

    Defaults (230, 2, 0.05 N, 0.02 N): 0 N -> 230, 0.022 N -> 200, 0.05 N -> 125,
    0.079 N -> 49 (the controller's contact threshold: below 50 from 0.0787 N on),
    0.142 N -> 4 (below 5), 0.2 N -> 2. A real
    capacitive foot senses proximity, not force; here contact force is the proxy (a foot
    touching without load reads suspended-ish). The chip's own baseline tracking (which on
    hardware slowly absorbs a foot planted for a long time) is *not* modelled: a planted foot
    reads grounded for as long as it carries load.

Noise
    Both models take ``noise_std`` (Gaussian, in counts), added before rounding and clipping
    to 0..1023 (so noise near the ends of the range is one-sided). ``rng`` in ``counts`` is
    an int seed or a numpy Generator (used as is); None draws fresh OS entropy. Without noise
    ``rng`` is ignored and the counts are deterministic.

MuJoCo contact forces (:func:`geom_normal_forces`)
    The normal component (N) of every active contact, summed per geom. It reproduces
    ``mujoco.mj_contactForce`` (first contact-frame component) for all contacts at once from
    ``data.efc_force``: elliptic cones and frictionless contacts store the normal force in the
    contact's first constraint row; pyramidal cones store 2 (dim - 1) pyramid edge forces whose
    sum is the normal force. Contacts without constraint rows (``efc_address < 0``: excluded,
    in the margin gap) or with ``exclude != 0`` carry no force. Call it after ``mj_step`` or
    ``mj_forward`` (the values belong to the contacts in ``data.contact``).

Antenna FSR split (:class:`SensorSynthesizer`)
    The antenna carries two FSRs; the paper uses them only as "either above 300 is a hit".
    ``fsr_split="same"`` (default): both FSRs read the antenna's total contact normal force,
    so hit detection is exactly "total force above ~1 N". ``fsr_split="updown"``: the whole
    force goes to FSR 0 when the net contact force on the antenna pushes it up along its
    body's z axis (e.g. the tip touching the ground or a box top below it) and to FSR 1 when it
    pushes it down (touching an overhang); the other FSR reads 0 N. A contact pushing purely
    sideways (zero z component) counts as "up". Either way max(fsr) is the same function of the
    total force, so the controller's hit decision does not depend on the choice.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Sequence

import mujoco
import numpy as np
from scipy.special import expit

from ._kernels import contact_counts, elliptic_contact_loads, noiseless_counts, touch_counts

__all__ = ["FsrModel", "CapacitanceModel", "SensorSynthesizer", "geom_normal_forces",
           "COUNT_MAX"]

COUNT_MAX = 1023
"""Largest raw count of either sensor (10-bit)."""

FSR_SPLITS = ("same", "updown")
_FORCE_CAP = 1e9
"""Forces above this (N) are evaluated at it: both curves are flat there; avoids overflow."""


def _forces(name: str, value) -> np.ndarray:
    """Forces (N) as a float array; ValueError for non-numbers, NaN, inf or negative values."""
    try:
        f = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be forces in N, got {value!r}") from None
    if not np.all(np.isfinite(f)):
        raise ValueError(f"{name} must be finite, got {f.tolist()}")
    if np.any(f < 0.0):
        raise ValueError(f"{name} must be >= 0 N, got {f.tolist()}")
    return f


def _generator(rng) -> np.random.Generator:
    """A Generator from an int seed, a Generator (used as is) or None (fresh entropy)."""
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None or (isinstance(rng, numbers.Integral) and not isinstance(rng, bool)):
        return np.random.default_rng(rng)
    raise TypeError(f"rng must be an int seed, a numpy Generator or None, got {rng!r}")


def resolve_rng(rng) -> tuple[np.random.Generator, int]:
    """(generator, seed) such that ``np.random.default_rng(seed)`` replays the generator.

    An int is the seed itself; None draws a seed from OS entropy; a Generator is asked for a
    seed (consuming one draw from it), so the recorded seed always reproduces the stream.
    """
    if isinstance(rng, bool):
        raise TypeError(f"rng must be an int seed, a numpy Generator or None, got {rng!r}")
    if rng is None:
        seed = int(np.random.SeedSequence().entropy)
    elif isinstance(rng, np.random.Generator):
        seed = int(rng.integers(0, 2**63))
    elif isinstance(rng, numbers.Integral):
        seed = int(rng)
        if seed < 0:
            raise ValueError(f"rng seed must be >= 0, got {seed}")
    else:
        raise TypeError(f"rng must be an int seed, a numpy Generator or None, got {rng!r}")
    return np.random.default_rng(seed), seed


def _to_counts(raw: np.ndarray, noise_std: float, rng) -> np.ndarray:
    if noise_std > 0.0:
        raw = raw + _generator(rng).normal(0.0, noise_std, size=raw.shape)
        raw = np.minimum(np.maximum(raw, 0.0), COUNT_MAX)
    return np.rint(raw).astype(np.int64)


def _check_finite(name: str, value: float, low: float | None = None, *, strict: bool = True) -> None:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if low is not None and (value <= low if strict else value < low):
        raise ValueError(f"{name} must be {'>' if strict else '>='} {low:g}, got {value}")


@dataclass(frozen=True)
class FsrModel:
    """Antenna FSR: contact force (N) -> raw count 0..1023 (see the module docs for the curve).

    ``counts(hit_force) == hit_count`` exactly, ``counts(0) == 0``, and the rounded count reaches
    ``max_count`` at ``saturation_force``; monotone non-decreasing in force.
    """

    hit_force: float = 1.0
    hit_count: int = 300
    max_count: int = COUNT_MAX
    saturation_force: float = 10.0
    noise_std: float = 0.0
    """Gaussian noise, counts (0: noiseless)."""

    def __post_init__(self):
        _check_finite("hit_force", self.hit_force, 0.0)
        _check_finite("saturation_force", self.saturation_force, self.hit_force)
        _check_finite("noise_std", self.noise_std, 0.0, strict=False)
        for name in ("hit_count", "max_count"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, numbers.Integral):
                raise ValueError(f"{name} must be an integer count, got {v!r}")
        if not 1 <= self.max_count <= COUNT_MAX:
            raise ValueError(f"max_count must be in 1..{COUNT_MAX}, got {self.max_count}")
        if not 0 < self.hit_count < self.max_count:
            raise ValueError(f"hit_count must be in 1..{self.max_count - 1}, got {self.hit_count}")

        a = -math.log1p(-self.hit_count / self.max_count)
        p = math.log(math.log(4.0 * self.max_count) / a) / math.log(self.saturation_force / self.hit_force)
        object.__setattr__(self, "_a", a)
        object.__setattr__(self, "_p", p)

    @property
    def exponent(self) -> float:
        """Shape ``p`` of the curve (1: plain exponential)."""
        return self._p

    @property
    def scale_force(self) -> float:
        """Scale ``F0`` (N) of the curve."""
        return self.hit_force * self._a ** (-1.0 / self._p)

    def expected(self, force_N) -> np.ndarray:
        """The noiseless, unrounded curve (float counts)."""
        return self._curve(_forces("force_N", force_N))

    def _curve(self, f: np.ndarray) -> np.ndarray:
        f = np.minimum(f, _FORCE_CAP)                                # no overflow in the power
        return -self.max_count * np.expm1(-self._a * (f / self.hit_force) ** self._p)

    def counts(self, force_N, rng=None) -> np.ndarray:
        """Raw FSR counts (int64, same shape as ``force_N``); ValueError for NaN/inf/negative."""
        return _to_counts(self.expected(force_N), self.noise_std, rng)


@dataclass(frozen=True)
class CapacitanceModel:
    """MPR121 foot electrode: foot normal force (N) -> raw count 0..1023 (see the module docs).

    Exactly ``suspended`` at 0 N, monotone non-increasing, approaching ``grounded`` once the foot
    presses with a few ``width`` more than ``contact_force``. The chip's baseline tracking is not
    modelled.
    """

    suspended: int = 230
    grounded: int = 2
    contact_force: float = 0.05
    """Centre of the logistic, N."""
    width: float = 0.02
    """Scale of the logistic, N."""
    noise_std: float = 0.0
    """Gaussian noise, counts (0: noiseless)."""

    def __post_init__(self):
        _check_finite("contact_force", self.contact_force, 0.0, strict=False)
        _check_finite("width", self.width, 0.0)
        _check_finite("noise_std", self.noise_std, 0.0, strict=False)
        for name in ("suspended", "grounded"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, numbers.Integral):
                raise ValueError(f"{name} must be an integer count, got {v!r}")
            if not 0 <= v <= COUNT_MAX:
                raise ValueError(f"{name} must be in 0..{COUNT_MAX}, got {v}")
        if not self.grounded < self.suspended:
            raise ValueError(f"grounded ({self.grounded}) must be below suspended ({self.suspended})")
        object.__setattr__(self, "_s0", float(expit(self.contact_force / self.width)))

    def expected(self, normal_force_N) -> np.ndarray:
        """The noiseless, unrounded curve (float counts)."""
        return self._curve(_forces("normal_force_N", normal_force_N))

    def _curve(self, f: np.ndarray) -> np.ndarray:
        s = expit((self.contact_force - np.minimum(f, _FORCE_CAP)) / self.width)
        return self.grounded + (self.suspended - self.grounded) / self._s0 * s

    def counts(self, normal_force_N, rng=None) -> np.ndarray:
        """Raw electrode counts (int64, same shape as the input); ValueError for NaN/inf/negative."""
        return _to_counts(self.expected(normal_force_N), self.noise_std, rng)


def _contact_normal_forces(model: mujoco.MjModel, data: mujoco.MjData):
    """(normal force (ncon,), geom pairs (ncon, 2), unit normals (ncon, 3)) of every contact.

    Same values as ``mj_contactForce(...)[0]``; inactive contacts get 0.
    """
    ncon = data.ncon
    if ncon == 0:
        return np.zeros(0), np.zeros((0, 2), dtype=int), np.zeros((0, 3))
    con = data.contact
    adr = con.efc_address
    geom = con.geom.reshape(ncon, 2)
    normal = con.frame.reshape(ncon, 9)[:, :3]
    active = (adr >= 0) & (con.exclude == 0)
    efc = data.efc_force
    if not active.any():
        return np.zeros(ncon), geom, normal
    if model.opt.cone != mujoco.mjtCone.mjCONE_PYRAMIDAL:
        # elliptic: the first row of each contact is its normal force
        return np.where(active, efc[np.where(active, adr, 0)], 0.0), geom, normal
    # pyramidal: the normal force is the sum of the contact's 2 (dim - 1) edge forces
    dim = con.dim
    rows = np.where(dim > 1, 2 * (dim - 1), 1) * active
    idx = np.flatnonzero(active)
    n = rows[idx]
    owner = np.repeat(idx, n)
    offset = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
    return np.bincount(owner, weights=efc[adr[owner] + offset], minlength=ncon), geom, normal


def _geom_ids(model: mujoco.MjModel, geoms, what: str) -> np.ndarray:
    ids = []
    for g in geoms:
        if isinstance(g, str):
            i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, g)
            if i < 0:
                raise ValueError(f"{what}: no geom named {g!r}")
        elif isinstance(g, numbers.Integral) and not isinstance(g, bool):
            i = int(g)
            if not 0 <= i < model.ngeom:
                raise ValueError(f"{what}: geom id {i} outside 0..{model.ngeom - 1}")
        else:
            raise ValueError(f"{what}: geoms are names or ids, got {g!r}")
        ids.append(i)
    return np.asarray(ids, dtype=int)


def geom_normal_forces(model: mujoco.MjModel, data: mujoco.MjData, geom_ids) -> np.ndarray:
    """(len(geom_ids),) sum of the normal forces (N) of all active contacts involving each geom.

    ``geom_ids`` are geom ids or names. A geom counts whether it is a contact's geom1 or geom2;
    a contact between two listed geoms counts for both.
    """
    ids = _geom_ids(model, geom_ids, "geom_normal_forces")
    return _per_geom(model, _contact_normal_forces(model, data), ids)


def _per_geom(model, contacts, ids: np.ndarray) -> np.ndarray:
    fn, geom, _ = contacts
    per = np.zeros(model.ngeom)
    for side in (0, 1):
        g = geom[:, side]
        ok = g >= 0                                     # flex contacts have geom -1
        per += np.bincount(g[ok], weights=fn[ok], minlength=model.ngeom)
    return per[ids]


class SensorSynthesizer:
    """Raw antenna FSR and foot capacitance counts from a MuJoCo state.

    ``antenna_geoms``: the antenna's collision geoms (ids or names); their contacts with anything
    else load the FSRs (contacts between two antenna geoms are internal and ignored).
    ``foot_geoms``: one geom per foot, in the controller's order (foot_1_left, foot_1_right,
    foot_2_left, ...). ``fsr_split``: "same" or "updown" (see the module docs). ``rng``: int
    seed, Generator or None; the seed used is recorded as ``.seed`` and the noise stream is
    ``np.random.default_rng(seed)``. Contact with *anything* counts (ground, obstacles, other
    robot parts), so keep self-collisions filtered in the model.
    """

    def __init__(self, model: mujoco.MjModel, antenna_geoms: Sequence, foot_geoms: Sequence,
                 fsr: FsrModel = FsrModel(), capacitance: CapacitanceModel = CapacitanceModel(),
                 rng=None, fsr_split: str = "same", touch_adr: int | None = None):
        if fsr_split not in FSR_SPLITS:
            raise ValueError(f"fsr_split must be one of {FSR_SPLITS}, got {fsr_split!r}")
        self.model = model
        self.antenna_geoms = _geom_ids(model, antenna_geoms, "antenna_geoms")
        if self.antenna_geoms.size == 0:
            raise ValueError("antenna_geoms must name at least one geom")
        self.foot_geoms = _geom_ids(model, foot_geoms, "foot_geoms")
        self.fsr = fsr
        self.capacitance = capacitance
        self.fsr_split = fsr_split
        self.rng, self.seed = resolve_rng(rng)
        self._antenna_body = int(model.geom_bodyid[self.antenna_geoms[0]])
        self._is_antenna = np.zeros(model.ngeom + 1, dtype=bool)   # last slot: geom -1 (flex)
        self._is_antenna[self.antenna_geoms] = True
        # geom id -> foot slot, for one bincount per read (distinct feet only; the last
        # entry is geom -1, a flex)
        self._foot_slot = None
        if np.unique(self.foot_geoms).size == self.foot_geoms.size:
            self._foot_slot = np.full(model.ngeom + 1, self.foot_geoms.size, dtype=np.intp)
            self._foot_slot[self.foot_geoms] = np.arange(self.foot_geoms.size)
        # one compiled pass over the contacts where it applies (tested equal to numpy's)
        self._compiled = (self._foot_slot is not None and fsr_split == "same"
                          and model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC)
        self._fused_for = (fsr, capacitance)       # the models the fused parameters are of
        self._fused = None
        # MuJoCo touch sensors of the same loads (sim.mjcf.TOUCH_PREFIX), read where given
        self.touch_adr = touch_adr
        if touch_adr is not None and not 0 <= touch_adr <= model.nsensordata - 1 - self.foot_geoms.size:
            raise ValueError(f"touch_adr {touch_adr} leaves no room for 1 + {self.foot_geoms.size} touch "
                             f"values in sensordata ({model.nsensordata})")
        if self._compiled and fsr.noise_std == 0.0 and capacitance.noise_std == 0.0:
            self._fused = np.array([self.foot_geoms.size, fsr.max_count, fsr._a, fsr._p, fsr.hit_force,
                                    capacitance.grounded, capacitance.suspended, capacitance._s0,
                                    capacitance.contact_force, capacitance.width, _FORCE_CAP], dtype=float)

    @property
    def n_feet(self) -> int:
        return int(self.foot_geoms.size)

    def forces(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """(force on each FSR (2,), normal force on each foot (n_feet,)), N, clipped at 0."""
        if self._compiled and data.ncon:
            con = data.contact
            total, feet = elliptic_contact_loads(con.efc_address, con.exclude, con.geom, data.efc_force,
                                                 self._foot_slot, self._is_antenna, self.foot_geoms.size)
            total = max(total, 0.0)
            return np.array([total, total]), np.maximum(feet, 0.0)
        contacts = _contact_normal_forces(self.model, data)
        fn, geom, normal = contacts
        if self._foot_slot is None:
            feet = _per_geom(self.model, contacts, self.foot_geoms)
        else:      # each contact's force to its geoms' foot slots (slot n_feet: not a foot)
            n = self.foot_geoms.size
            feet = np.bincount(self._foot_slot[geom].ravel(), weights=np.repeat(fn, 2), minlength=n + 1)[:n]
        feet = np.maximum(feet, 0.0)
        a1, a2 = self._is_antenna[geom[:, 0]], self._is_antenna[geom[:, 1]]
        mask = a1 ^ a2                                   # antenna against something else
        total = max(float(fn[mask].sum()), 0.0)
        if self.fsr_split == "same":
            fsr = np.array([total, total])
        else:
            # the normal points from geom1 to geom2: the force on geom2 is +fn n, on geom1 -fn n
            sign = np.where(a2[mask], 1.0, -1.0)
            net = (sign * fn[mask]) @ normal[mask] if mask.any() else np.zeros(3)
            z_axis = data.xmat[self._antenna_body].reshape(3, 3)[:, 2]
            fsr = np.array([total, 0.0]) if net @ z_axis >= 0.0 else np.array([0.0, total])
        return fsr, feet

    def read(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """(fsr_counts (2,), capacitance_counts (n_feet,)), int64 raw counts 0..1023."""
        if (self._fused is not None and self.fsr is self._fused_for[0]
                and self.capacitance is self._fused_for[1]):     # _fused is set only where _compiled
            if self.touch_adr is not None:       # the same sums, made by MuJoCo in mj_step
                fsr_c, cap_c, ok = touch_counts(data.sensordata, self.touch_adr, self._fused)
                if ok:
                    return fsr_c, cap_c
            # no ncon check: with no contact the arrays are empty and the loads 0 N, as below
            con = data.contact
            fsr_c, cap_c, ok = contact_counts(con.efc_address, con.exclude, con.geom, data.efc_force,
                                              self._foot_slot, self._is_antenna, self._fused)
            if ok:
                return fsr_c, cap_c
        fsr_f, feet_f = self.forces(data)          # clipped at 0 N
        if self._compiled and self.fsr.noise_std == 0.0 and self.capacitance.noise_std == 0.0:
            fsr, cap = self.fsr, self.capacitance
            fsr_c, cap_c, ok = noiseless_counts(
                float(fsr_f[0]), feet_f, float(fsr.max_count), fsr._a, fsr._p, fsr.hit_force,
                float(cap.grounded), float(cap.suspended), cap._s0, cap.contact_force, cap.width, _FORCE_CAP)
            if ok:
                return fsr_c, cap_c
        if not (np.isfinite(fsr_f).all() and np.isfinite(feet_f).all()):
            raise ValueError(f"contact forces must be finite, got fsr {fsr_f.tolist()}, "
                             f"feet {feet_f.tolist()}")
        return (_to_counts(self.fsr._curve(fsr_f), self.fsr.noise_std, self.rng),
                _to_counts(self.capacitance._curve(feet_f), self.capacitance.noise_std, self.rng))
