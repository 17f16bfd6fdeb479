"""Robot design description: frozen, validated dataclasses in SI units.

A :class:`RobotDesign` is the single source every consumer builds from (the
Pinocchio model, the URDF export, the MuJoCo model, the controller geometry).
All lengths are metres, masses kilograms, angles radians, torques N m.

Body coordinates at the nominal pose (all joint angles zero): x forward, y left,
z up, origin at the *head joint* (the body joint between segment 1, the head,
and segment 2). The head segment spans ``0 <= x <= head.length``; segment
``k >= 2`` spans ``-(k-1) p <= x <= -(k-2) p`` with ``p = body.segment_pitch``.
The belly (bottom of every body box) lies ``body.joint_height`` below the body
joint axes.

Construction validates every field; errors name the field, the value and the
rule, e.g. ``body.segment_pitch must be > 0 m, got -0.1``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from .errors import DesignError

__all__ = [
    "PAPER_ANTENNA_AMPLITUDE",
    "MAX_SEGMENTS",
    "BodyGeometry",
    "HeadGeometry",
    "LegGeometry",
    "AntennaGeometry",
    "MassDistribution",
    "JointLimits",
    "RobotDesign",
]

#: Antenna probing amplitude A_a of the paper (5 pi / 18 rad). A valid design's
#: antenna must reach the ground on flat terrain at this amplitude (section IV-B1).
PAPER_ANTENNA_AMPLITUDE = 5.0 * math.pi / 18.0


#: Largest number of segments climbcap models (80 legs); the support-polygon margin's cost
#: grows with the cube of the number of contacts.
MAX_SEGMENTS = 40


# ---------------------------------------------------------------- validation helpers
def _in_unit(unit: str) -> str:
    """" in m", " (dimensionless)" or "" (no unit) for a rule's wording."""
    return "" if not unit else f" {unit}" if unit.startswith("(") else f" in {unit}"


def _number(section: str, name: str, value: Any, unit: str) -> float:
    where = f"{section}.{name}" if section else name
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise DesignError(where, f"must be a number{_in_unit(unit)}, got {value!r}", value)
    try:
        value = float(value)
    except OverflowError:               # an integer past the float range (TOML and JSON allow it)
        raise DesignError(where, f"must be finite, got an integer of {len(str(abs(value)))} digits", None) from None
    if not math.isfinite(value):
        raise DesignError(where, f"must be finite, got {value}", value)
    return value


def _positive(section: str, name: str, value: Any, unit: str) -> float:
    value = _number(section, name, value, unit)
    if value <= 0.0:
        where = f"{section}.{name}" if section else name
        raise DesignError(where, f"must be > 0{' ' + unit if unit else ''}, got {value:g}", value)
    return value


def _non_negative(section: str, name: str, value: Any, unit: str) -> float:
    value = _number(section, name, value, unit)
    if value < 0.0:
        where = f"{section}.{name}" if section else name
        raise DesignError(where, f"must be >= 0{' ' + unit if unit else ''}, got {value:g}", value)
    return value


def _set(obj: object, name: str, value: object) -> None:
    object.__setattr__(obj, name, value)


def _check_fields(obj: object, section: str, rules: dict[str, tuple]) -> None:
    for name, (check, unit) in rules.items():
        _set(obj, name, check(section, name, getattr(obj, name), unit))


# ---------------------------------------------------------------- parts
@dataclass(frozen=True)
class BodyGeometry:
    """Body segments: spacing of the body joints and the box of each segment."""

    segment_pitch: float
    """Distance between consecutive body joints (and leg pairs), m."""
    length: float
    """Length of each body box along x, m (at most the pitch)."""
    width: float
    """Width of each body box along y; the legs attach at its sides, m."""
    height: float
    """Height of each body box, m; its bottom is the belly."""
    joint_height: float
    """Height of the body joint axes above the belly plane, m."""

    def __post_init__(self) -> None:
        _check_fields(self, "body", {
            "segment_pitch": (_positive, "m"), "length": (_positive, "m"),
            "width": (_positive, "m"), "height": (_positive, "m"),
            "joint_height": (_non_negative, "m"),
        })
        if self.length > self.segment_pitch:
            raise DesignError("body.length", f"must be <= body.segment_pitch "
                              f"({self.segment_pitch:g} m) so boxes do not overlap, "
                              f"got {self.length:g}", self.length)
        if self.joint_height > self.height:
            raise DesignError("body.joint_height", f"must be <= body.height "
                              f"({self.height:g} m), got {self.joint_height:g}",
                              self.joint_height)


@dataclass(frozen=True)
class HeadGeometry:
    """Head segment (segment 1): from the head joint forward to the antenna joint."""

    length: float
    """L_1: head joint to antenna joint, m."""
    box_length: float
    """Length of the head's body box, which sits against the antenna joint, m."""

    def __post_init__(self) -> None:
        _check_fields(self, "head", {"length": (_positive, "m"), "box_length": (_positive, "m")})
        if self.box_length > self.length:
            raise DesignError("head.box_length", f"must be <= head.length ({self.length:g} m), "
                              f"got {self.box_length:g}", self.box_length)


@dataclass(frozen=True)
class LegGeometry:
    """One leg per side on every segment; a shoulder (fore-aft) and a lift joint at the hip."""

    setback: float
    """Hip distance behind the front end of its segment, m (head: behind the antenna joint)."""
    attach_height: float
    """Hip height above the belly plane, m."""
    length: float
    """Hip to foot-sphere centre, m."""
    foot_radius: float
    """Foot sphere radius, m."""

    def __post_init__(self) -> None:
        _check_fields(self, "legs", {
            "setback": (_non_negative, "m"), "attach_height": (_non_negative, "m"),
            "length": (_positive, "m"), "foot_radius": (_positive, "m"),
        })
        if self.foot_radius >= self.length:
            raise DesignError("legs.foot_radius", f"must be < legs.length ({self.length:g} m), "
                              f"got {self.foot_radius:g}", self.foot_radius)


@dataclass(frozen=True)
class AntennaGeometry:
    """Tactile antenna on a pitch joint at the front of the head."""

    length: float
    """L_a: antenna joint to tip, m."""

    def __post_init__(self) -> None:
        _check_fields(self, "antenna", {"length": (_positive, "m")})


@dataclass(frozen=True)
class MassDistribution:
    """Per-part masses, kg (servos included in the part that carries them)."""

    head: float
    """Head body box (segment 1), kg."""
    segment: float
    """Every other body box, kg."""
    leg: float
    """Each leg, lumped as a uniform rod from hip to foot, kg."""
    antenna: float
    """Antenna, a uniform rod, kg."""
    electronics: float
    """Controller board and battery, a box on ``electronics_segment``, kg."""
    electronics_segment: int
    """Segment (1 = head) that carries the electronics."""

    def __post_init__(self) -> None:
        _check_fields(self, "masses", {
            "head": (_positive, "kg"), "segment": (_positive, "kg"),
            "leg": (_positive, "kg"), "antenna": (_positive, "kg"),
            "electronics": (_non_negative, "kg"),
        })
        seg = self.electronics_segment
        if isinstance(seg, bool) or not isinstance(seg, int) or seg < 1:
            raise DesignError("masses.electronics_segment",
                              f"must be a segment index >= 1, got {seg!r}", seg)

    def scaled(self, factor: float) -> "MassDistribution":
        """Every mass multiplied by ``factor``."""
        return dataclasses.replace(
            self, head=self.head * factor, segment=self.segment * factor,
            leg=self.leg * factor, antenna=self.antenna * factor,
            electronics=self.electronics * factor)


def _range(section: str, name: str, value: Any, unit: str) -> tuple[float, float]:
    where = f"{section}.{name}"
    if (not isinstance(value, (tuple, list))) or len(value) != 2:
        raise DesignError(where, f"must be a [lower, upper] pair in {unit}, got {value!r}", value)
    lo = _number(section, f"{name}[0]", value[0], unit)
    hi = _number(section, f"{name}[1]", value[1], unit)
    if not lo < hi:
        raise DesignError(where, f"lower must be < upper, got [{lo:g}, {hi:g}]", value)
    return (lo, hi)


@dataclass(frozen=True)
class JointLimits:
    """Joint ranges [lower, upper], rad. Sign conventions: see :mod:`climbcap.model`."""

    body_yaw: tuple[float, float] = (-math.pi / 4, math.pi / 4)
    body_pitch: tuple[float, float] = (-math.pi / 2, math.pi / 2)
    shoulder: tuple[float, float] = (-math.pi / 3, math.pi / 3)
    lift: tuple[float, float] = (-math.pi / 6, math.pi / 2)
    antenna: tuple[float, float] = (-math.pi / 2, math.pi / 2)

    def __post_init__(self) -> None:
        for name in ("body_yaw", "body_pitch", "shoulder", "lift", "antenna"):
            _set(self, name, _range("limits", name, getattr(self, name), "rad"))
            lo, hi = getattr(self, name)
            if not (lo <= 0.0 <= hi):
                raise DesignError(f"limits.{name}", f"must contain the nominal angle 0 rad, "
                                  f"got [{lo:g}, {hi:g}]", (lo, hi))


# ---------------------------------------------------------------- the robot
@dataclass(frozen=True)
class RobotDesign:
    """An elongate many-legged robot: ``n_segments`` segments, two legs each, an antenna."""

    n_segments: int
    """Number of body segments (1 = the head), two legs each."""
    body: BodyGeometry
    head: HeadGeometry
    legs: LegGeometry
    antenna: AntennaGeometry
    masses: MassDistribution
    stall_torque: float
    """Stall torque of the body pitch servos, N m."""
    mu: float
    """Foot/ground Coulomb friction coefficient."""
    belly_clearance: float
    """Belly height above flat ground at the nominal pose, m."""
    limits: JointLimits = field(default_factory=JointLimits)
    name: str = "custom"

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise DesignError("name", f"must be a non-empty string, got {self.name!r}", self.name)
        n = self.n_segments
        if isinstance(n, bool) or not isinstance(n, int) or not 2 <= n <= MAX_SEGMENTS:
            raise DesignError("n_segments", f"must be an integer from 2 to {MAX_SEGMENTS}, got {n!r}", n)
        for name, kind in (("body", BodyGeometry), ("head", HeadGeometry), ("legs", LegGeometry),
                           ("antenna", AntennaGeometry), ("masses", MassDistribution),
                           ("limits", JointLimits)):
            if not isinstance(getattr(self, name), kind):
                raise DesignError(name, f"must be a {kind.__name__}, got "
                                  f"{type(getattr(self, name)).__name__}", getattr(self, name))
        _check_fields(self, "", {"stall_torque": (_positive, "N m"),
                                 "mu": (_positive, "(dimensionless)"),
                                 "belly_clearance": (_positive, "m")})
        if self.masses.electronics_segment > n:
            raise DesignError("masses.electronics_segment",
                              f"must be <= n_segments ({n}), got {self.masses.electronics_segment}",
                              self.masses.electronics_segment)
        drop = self.hip_height - self.legs.foot_radius
        if self.legs.length <= drop:
            raise DesignError("legs.length", f"must exceed the hip height above ground less the "
                              f"foot radius ({drop:g} m: belly_clearance + legs.attach_height - "
                              f"legs.foot_radius) so the feet reach the ground, got "
                              f"{self.legs.length:g}", self.legs.length)
        reach = self.antenna.length * math.sin(PAPER_ANTENNA_AMPLITUDE)
        if reach < self.head_joint_height:
            raise DesignError("antenna.length", f"must reach the ground at the paper's probing "
                              f"amplitude A_a = 5 pi/18: length * sin(A_a) >= antenna joint height "
                              f"{self.head_joint_height:g} m needs length >= "
                              f"{self.head_joint_height / math.sin(PAPER_ANTENNA_AMPLITUDE):.4g} m, "
                              f"got {self.antenna.length:g}", self.antenna.length)
        if self.legs.setback > min(self.body.segment_pitch, self.head.length):
            raise DesignError("legs.setback", f"must lie on its segment (<= "
                              f"{min(self.body.segment_pitch, self.head.length):g} m), got "
                              f"{self.legs.setback:g}", self.legs.setback)

    # ---- derived geometry (nominal pose, flat ground) ----
    @property
    def head_joint_height(self) -> float:
        """Height of the body joint axes above flat ground at the nominal pose (a), m."""
        return self.belly_clearance + self.body.joint_height

    @property
    def hip_height(self) -> float:
        """Height of the hips above flat ground at the nominal pose, m."""
        return self.belly_clearance + self.legs.attach_height

    @property
    def leg_droop(self) -> float:
        """Angle below horizontal of each leg at the nominal pose, rad (feet on the ground)."""
        return math.asin((self.hip_height - self.legs.foot_radius) / self.legs.length)

    @property
    def n_legs(self) -> int:
        return 2 * self.n_segments

    @property
    def total_mass(self) -> float:
        """Total mass, kg."""
        m = self.masses
        return (m.head + (self.n_segments - 1) * m.segment + self.n_legs * m.leg
                + m.antenna + m.electronics)

    def front_mass_fraction(self, n_front: int = 2) -> float:
        """Fraction of the mass in the first ``n_front`` segments (legs included) and the antenna."""
        m = self.masses
        front = m.head + (n_front - 1) * m.segment + 2 * n_front * m.leg + m.antenna
        if m.electronics_segment <= n_front:
            front += m.electronics
        return front / self.total_mass

    # ---- transformations used by users and property tests ----
    def scaled(self, length: float = 1.0, mass: float = 1.0) -> "RobotDesign":
        """Copy with every length multiplied by ``length`` and every mass by ``mass``.

        Torque scales as mass * length so that torque ratios are unchanged.
        """
        b, h, lg = self.body, self.head, self.legs
        return dataclasses.replace(
            self,
            body=BodyGeometry(b.segment_pitch * length, b.length * length, b.width * length,
                              b.height * length, b.joint_height * length),
            head=HeadGeometry(h.length * length, h.box_length * length),
            legs=LegGeometry(lg.setback * length, lg.attach_height * length, lg.length * length,
                             lg.foot_radius * length),
            antenna=AntennaGeometry(self.antenna.length * length),
            masses=self.masses.scaled(mass),
            stall_torque=self.stall_torque * mass * length,
            belly_clearance=self.belly_clearance * length,
        )

    def replace(self, **changes: Any) -> "RobotDesign":
        """Copy with fields replaced; dotted names reach into parts: ``legs__length=0.1``
        or ``{"legs.length": 0.1}`` via :func:`climbcap.design_io.with_overrides`."""
        parts: dict[str, dict[str, Any]] = {}
        top: dict[str, Any] = {}
        for key, value in changes.items():
            if "__" in key:
                part, sub = key.split("__", 1)
                parts.setdefault(part, {})[sub] = value
            else:
                top[key] = value
        for part, subs in parts.items():
            top[part] = dataclasses.replace(getattr(self, part), **subs)
        return dataclasses.replace(self, **top)
