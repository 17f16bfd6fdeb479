"""Wave templates of the paper (section II, eqs. 1-3), vectorized over phase.

The gait phase ``tau_b`` (rad, ``2 pi`` per gait cycle) drives everything:

* body yaw wave (eq. 2): ``theta_body(i) = Theta_body cos(tau_b - 2 pi xi (i-1) / N)``,
  body joint ``i = 1 .. N-1`` (joint ``i`` joins segment ``i`` and ``i+1``);
* vertical wave (eq. 3): ``theta_v(i) = A_v cos(2 tau_b - 4 pi xi (i-1) / N)``;
* contact phase ``tau_c = tau_b - (xi / N + 1/2) pi``; leg ``i = 1 .. N`` on the left
  has ``phi = mod(tau_c - 2 pi xi (i-1) / N, 2 pi)`` and the right leg ``phi + pi``;
* shoulder (eq. 1): ``Theta_leg cos(phi / (2D))`` in stance (``phi < 2 pi D``: the leg
  retracts from ``+Theta_leg`` to ``-Theta_leg``), ``-Theta_leg cos((phi - 2 pi D) /
  (2 (1 - D)))`` in swing. The paper writes ``tau_c`` where ``phi`` is meant.
* lift (our choice; the paper gives only the shoulder angle): 0 in stance, and
  ``lift_amplitude sin(pi (phi - 2 pi D) / (2 pi (1 - D)))`` in swing, so a foot is on
  the ground exactly in stance and leaves it smoothly in swing. The default peak,
  pi/3, raises the paper preset's foot 7.7 cm at mid-swing. It was pi/4 (5.6 cm, a step
  as high as the robot) until 2026-12-18: in the simulator the head's feet then land
  on the face of a 20 cm box or of the bundled cylinders' top tube, below its edge or
  bulge, instead of on the top, and push the robot back (docs/sim_model.md, "The swing
  lift"). At pi/6 the foot rises 3.7 cm and stubs on a 5 cm box. h0 and L_c do not
  depend on it; L_h (the front foot's largest reach over the cycle) does only when a
  lifted foot reaches farther than a stance one: not for the paper's gait, by 0.2 cm
  with Theta_leg = pi/3.

Sign conventions (tested against the Pinocchio model): a positive body pitch raises
the part ahead of the joint; a positive body yaw turns the part ahead to the left; a
positive shoulder angle swings the foot forward; a positive lift raises the foot.
``mirror=True`` reflects the gait left/right (yaw negated, left and right legs swap).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .design import _number, _non_negative, _positive, _set
from .errors import DesignError

__all__ = ["GaitParameters", "GaitPose", "GaitTemplate", "gait_pose", "in_stance", "phase_grid", "PAPER_GAIT", "STANCE_TIE",
           "AMPLITUDE_JOINTS", "amplitude_limit", "check_gait_fits", "MAX_WAVE_NUMBER"]


MAX_WAVE_NUMBER = 1e6
"""Largest accepted xi: far beyond any gait (the paper's is 1.5), and below the values
whose phases along the body overflow to NaN."""


@dataclass(frozen=True)
class GaitParameters:
    """Gait template parameters (angles rad, period s)."""

    leg_amplitude: float = math.pi / 6
    """Theta_leg: shoulder amplitude."""
    body_amplitude: float = math.pi / 18
    """Theta_body: horizontal body-wave amplitude."""
    vertical_amplitude: float = math.pi / 9
    """A_v: vertical body-wave amplitude."""
    wave_number: float = 1.5
    """xi: spatial waves along the body (same for legs and body, xi^b = xi)."""
    duty_factor: float = 0.5
    """D: fraction of the cycle each leg is in stance."""
    lift_amplitude: float = math.pi / 3
    """Peak lift-joint angle in swing (not in the paper; see module docs)."""
    period: float = 3.0
    """Gait cycle duration, s (the paper: 3 s)."""
    mirror: bool = False
    """Reflect the gait left/right."""

    def __post_init__(self) -> None:
        for name in ("leg_amplitude", "body_amplitude", "vertical_amplitude", "lift_amplitude"):
            _set(self, name, _non_negative("gait", name, getattr(self, name), "rad"))
        xi = _positive("gait", "wave_number", self.wave_number, "")
        if xi > MAX_WAVE_NUMBER:
            raise DesignError("gait.wave_number", f"must be <= {MAX_WAVE_NUMBER:g} (waves along the body), "
                              f"got {xi:g}", xi)
        _set(self, "wave_number", xi)
        _set(self, "period", _positive("gait", "period", self.period, "s"))
        d = _number("gait", "duty_factor", self.duty_factor, "")
        if not 0.0 < d < 1.0:
            raise DesignError("gait.duty_factor", f"must be in (0, 1), got {d:g}", d)
        _set(self, "duty_factor", d)
        if not isinstance(self.mirror, bool):
            raise DesignError("gait.mirror", f"must be true or false, got {self.mirror!r}",
                              self.mirror)

    def replace(self, **changes) -> "GaitParameters":
        return dataclasses.replace(self, **changes)

    def mirrored(self) -> "GaitParameters":
        return dataclasses.replace(self, mirror=not self.mirror)


PAPER_GAIT = GaitParameters()
"""The gait of the paper's feedback experiments (Theta_leg = pi/6, Theta_body = pi/18,
A_v = pi/9, xi = 1.5, D = 0.5)."""

AMPLITUDE_JOINTS = {"vertical_amplitude": "body_pitch", "body_amplitude": "body_yaw",
                    "leg_amplitude": "shoulder", "lift_amplitude": "lift"}
"""The joint (a :class:`climbcap.design.JointLimits` field) each gait amplitude drives."""


def amplitude_limit(limits, name: str) -> float:
    """The largest value of gait amplitude ``name`` that ``limits`` (a
    :class:`climbcap.design.JointLimits`) let its joint reach, rad: the nearer end of a
    joint swung +-amplitude, the upper end for the lift (0 in stance, up in swing)."""
    lo, hi = getattr(limits, AMPLITUDE_JOINTS[name])
    return hi if name == "lift_amplitude" else min(-lo, hi)


_FIT_TOLERANCE = 1e-6
"""rad an amplitude may exceed its joint's limit by: an optimizer's bound relaxation (IPOPT
moves bounds by about 1e-8 relative) is not a gait past the limit."""


def check_gait_fits(gait: GaitParameters, limits) -> None:
    """:class:`DesignError` naming the first amplitude of ``gait`` that would drive its
    joint past ``limits`` (a :class:`climbcap.design.JointLimits`)."""
    for name, joint in AMPLITUDE_JOINTS.items():
        value, top = getattr(gait, name), amplitude_limit(limits, name)
        if value > top + _FIT_TOLERANCE:
            raise DesignError(f"gait.{name}", f"must be <= {top:g} rad ({math.degrees(top):.1f} deg), the "
                              f"design's {joint} limit; got {value:g} rad ({math.degrees(value):.1f} deg)",
                              value)


@dataclass(frozen=True)
class GaitPose:
    """Joint angles over ``S`` phases for an ``N``-segment robot (rad).

    ``body_yaw`` and ``body_pitch``: (S, N-1); ``shoulder``, ``lift`` and ``stance``:
    (S, N, 2) with side 0 = left, 1 = right; ``phase``: (S,).
    """

    phase: np.ndarray
    body_yaw: np.ndarray
    body_pitch: np.ndarray
    shoulder: np.ndarray
    lift: np.ndarray
    stance: np.ndarray

    def __len__(self) -> int:
        return len(self.phase)


STANCE_TIE = 1e-9
"""rad: a leg phase this close to a stance/swing boundary is classed by the boundary, not by
rounding: the phase where stance ends (2 pi D) is swing and the one where it begins
(0, or 2 pi) is stance. The pose is the same either way (the lift is 0 and the shoulder
at its extreme there), but the stance flag picks the bounds' supports, and phases at a
boundary are exact where the wave number and D are round numbers. The CasADi bounds use
the same rule (:mod:`climbcap.optimize`)."""


def _wrap_tie(phi):
    """Leg phases in [0, 2 pi) with the tie at 2 pi (within :data:`STANCE_TIE`) moved to 0."""
    return np.where(phi > 2.0 * np.pi - STANCE_TIE, phi - 2.0 * np.pi, phi)


def in_stance(phi, duty_factor):
    """Stance flag of leg phases ``phi`` in [0, 2 pi) (rad) for duty factor ``duty_factor``
    (eq. 1: stance while phi < 2 pi D), with :data:`STANCE_TIE` at the boundaries."""
    return _stance_of_wrapped(_wrap_tie(phi), duty_factor)


def _stance_of_wrapped(phi, duty_factor):
    """:func:`in_stance` of phases already through :func:`_wrap_tie`."""
    return phi < 2.0 * np.pi * duty_factor - STANCE_TIE


def phase_grid(samples: int) -> np.ndarray:
    """``samples`` gait phases evenly covering one cycle, rad."""
    if samples < 1:
        raise ValueError(f"samples must be >= 1, got {samples}")
    return np.arange(samples) * (2.0 * np.pi / samples)


class GaitTemplate:
    """The wave templates of one gait for an ``n_segments`` robot, with the per-joint phase
    offsets precomputed: :meth:`pose` evaluates many phases at once, :meth:`vector` one
    phase straight into the joint-vector order of :class:`controller.plant.JointLayout`
    (yaw, pitch, shoulder, lift; the antenna is left to the caller)."""

    def __init__(self, gait: GaitParameters, n_segments: int):
        self.gait = gait
        self.n_segments = N = n_segments
        xi = gait.wave_number
        shift = 2.0 * np.pi * xi / N
        self._yaw_offset = -shift * np.arange(N - 1)
        self._pitch_offset = -2.0 * shift * np.arange(N - 1)
        left, right = (np.pi, 0.0) if gait.mirror else (0.0, np.pi)
        base = -(xi / N + 0.5) * np.pi - shift * np.arange(N)          # tau_c - tau_b per leg
        self._leg_offset = np.stack([base + left, base + right], axis=1)  # (N, 2)
        self._leg_offset_flat = self._leg_offset.reshape(-1)
        self._yaw_sign = -1.0 if gait.mirror else 1.0
        from ._kernels import gait_vector       # numba loads with the first template, not
        self._kernel = gait_vector               # with climbcap.gait (the CLI parser imports it)
        self.kernel_args = (self._yaw_offset, self._pitch_offset, self._leg_offset_flat,
                            self._yaw_sign * gait.body_amplitude, gait.vertical_amplitude,
                            gait.leg_amplitude, gait.lift_amplitude, gait.duty_factor)
        """The arguments of :func:`climbcap._kernels.gait_vector` after the phase (fixed
        per template), for compiled callers that evaluate the template themselves."""

    def _legs(self, phi: np.ndarray):
        g = self.gait
        D = g.duty_factor
        phi = _wrap_tie(phi)                       # the shoulder formula needs it too
        stance = _stance_of_wrapped(phi, D)
        swing = (phi - 2.0 * np.pi * D) / (2.0 * np.pi * (1.0 - D))      # 0..1 in swing
        shoulder = np.where(stance, g.leg_amplitude * np.cos(phi / (2.0 * D)),
                            -g.leg_amplitude * np.cos(np.pi * swing))
        lift = np.where(stance, 0.0, g.lift_amplitude * np.sin(np.pi * np.clip(swing, 0.0, 1.0)))
        return shoulder, lift, stance

    def pose(self, phase) -> GaitPose:
        """Joint angles at gait phases ``phase`` (rad, scalar or 1-D array)."""
        tau = np.atleast_1d(np.asarray(phase, dtype=float))
        if tau.ndim != 1:
            raise ValueError("phase must be a scalar or a 1-D array")
        if not np.all(np.isfinite(tau)):
            raise ValueError("phase must be finite")
        g = self.gait
        yaw = self._yaw_sign * g.body_amplitude * np.cos(tau[:, None] + self._yaw_offset)
        pitch = g.vertical_amplitude * np.cos(2.0 * tau[:, None] + self._pitch_offset)
        phi = np.mod(tau[:, None, None] + self._leg_offset, 2.0 * np.pi)
        shoulder, lift, stance = self._legs(phi)
        return GaitPose(tau, yaw, pitch, shoulder, lift, stance)

    def vector(self, phase: float) -> np.ndarray:
        """Template angles at one phase in joint-vector order (a fresh array, rad; the
        antenna entry is 0). Compiled (:func:`climbcap._kernels.gait_vector`): a controller
        calls it at every tick. Tested equal to :meth:`pose`."""
        return self._kernel(float(phase), *self.kernel_args)


def gait_pose(gait: GaitParameters, n_segments: int, phase) -> GaitPose:
    """Evaluate the wave templates at gait phases ``phase`` (rad, scalar or array)."""
    return GaitTemplate(gait, n_segments).pose(phase)
