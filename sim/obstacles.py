"""Obstacle library: the paper's test obstacles (section IV) as MuJoCo geometry.

Every obstacle is a frozen dataclass whose numeric fields are constants or
:mod:`sim.distributions` distributions. ``obstacle.resolve(rng)`` draws every
distribution (and, for the random layouts of :class:`CylinderPile` and
:class:`PipeWithRocks`, the layout) and returns the same class with constants;
``resolved.add_to(spec, x0)`` adds it to ``spec.worldbody`` and returns an
:class:`ObstacleInfo`. A constant-only obstacle without a random layout (box, cylinders,
two-boxes) can be added without resolving.

World convention: x forward (the robot walks toward +x), z up, ground plane z = 0. The
obstacle's near face (the first thing the robot meets) is at ``x = x0``, it is centred on
``y = 0``, and ``ObstacleInfo.far_x`` is the x the head must pass for success (the far
face of the last box, the far side of the bundle, the end of the pile's footprint, the
pipe's exit).

Names: everything added is named ``obstacle/<kind>/...`` (``add_to(..., name=...)``
replaces ``<kind>``, so two obstacles can share a scene). Geoms have contype and
conaffinity 1 (they touch the robot, contype 2 / conaffinity 1, and each other) and
friction ``[friction, 0.005, 0.0001]``. The robot's geoms have priority 1
(:data:`sim.mjcf.ROBOT_PRIORITY`), so against the robot the design's mu is in effect and
an obstacle's ``friction`` governs its contacts with the ground and other pieces; the
metal beams of :class:`TwoBoxes` have priority 2, so their low friction is the one the
robot feels on them.

Spec strings (CLI, sweep configs): ``parse_obstacle("box:0.15")``,
``parse_obstacle("cylinders:height=0.25,layers=nearest")``, ``parse_obstacle("two-boxes")``,
``parse_obstacle("pile:piece_length=uniform(0.05,0.15)")``; ``obstacle.to_spec()`` writes
the string back (``parse_obstacle(o.to_spec()) == o`` for every unresolved obstacle).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import MISSING, dataclass, field
from typing import ClassVar, NamedTuple, Union

import mujoco
import numpy as np

from climbcap.errors import ClimbcapError

from .distributions import (Distribution, Uniform, Value, as_generator, format_value,
                            parse_value)

__all__ = [
    "ObstacleError", "ObstacleInfo", "Obstacle",
    "Box", "BundledCylinders", "TwoBoxes", "CylinderPile", "PipeWithRocks",
    "PilePiece", "Rock",
    "OBSTACLES", "FLAT_GROUND", "obstacle_kind", "parse_obstacle", "settle", "obstacle_bounds",
]

PREFIX = "obstacle"
_ROT_Z_TO_Y = [math.sqrt(0.5), -math.sqrt(0.5), 0.0, 0.0]   # about x by -90 deg: local z -> +y
_ROT_Z_TO_X = [math.sqrt(0.5), 0.0, math.sqrt(0.5), 0.0]    # about y by +90 deg: local z -> +x
_EPS = 1e-9


class ObstacleError(ClimbcapError, ValueError):
    """An obstacle's parameters are impossible, or an obstacle spec string is malformed.

    ``field`` is the dotted name (``"box.height"``; ``"obstacle"`` for the spec string as
    a whole), ``value`` the value given.
    """

    def __init__(self, field: str, message: str, value: object = None):
        self.field = field
        self.value = value
        self.message = message
        super().__init__(f"{field}{'' if message.startswith('=') else ' '}{message}")


@dataclass
class ObstacleInfo:
    """Where an obstacle went in the scene.

    ``near_x``: x of the first face the robot meets (the ``x0`` given to ``add_to``);
    ``far_x``: x of the far side the head must pass for success; ``top_height``: height (m
    above the ground) of the highest point the robot climbs over (the pile: its nominal
    top before settling; the pipe: the highest rock top, not the pipe's roof);
    ``half_width``: the obstacle's extent to either side of ``y = 0``, m (a head that
    passes ``far_x`` farther out than this went around the obstacle, not over it);
    ``geoms``/``bodies``/``joints``: the names added (bodies and joints only for free
    pieces); ``heap``: the loose cylinder geoms whose settled top is the obstacle's peak
    (the pile; :class:`sim.summit.Summit`), empty where the peak is fixed; ``details``:
    obstacle-specific geometry (see each class); ``last_near_x`` and ``last_top``: where
    the top of the part the head leaves by ``far_x`` begins and how high it is (None: the
    whole obstacle's, ``near_x`` and ``top_height``; two boxes: the second's), for
    :meth:`over_top`.
    """

    name: str
    kind: str
    near_x: float
    far_x: float
    top_height: float
    half_width: float
    geoms: list[str] = dataclasses.field(default_factory=list)
    bodies: list[str] = dataclasses.field(default_factory=list)
    joints: list[str] = dataclasses.field(default_factory=list)
    heap: list[str] = dataclasses.field(default_factory=list)
    details: dict = dataclasses.field(default_factory=dict)
    last_near_x: float | None = None
    last_top: float | None = None

    def over_top(self, point) -> bool:
        """Whether ``point`` (world, m; the head joint) is over the top of the part the
        head leaves by ``far_x``: between its near face and ``far_x``, within
        ``half_width`` of the centre line and at least its top's height above the ground
        (a point there that high is above the top, not in the obstacle)."""
        near = self.near_x if self.last_near_x is None else self.last_near_x
        x, y, z = point[0], point[1], point[2]
        return near <= x <= self.far_x and abs(y) <= self.half_width and z >= self.exit_top

    @property
    def exit_top(self) -> float:
        """Height of the top the head leaves by ``far_x`` (``last_top``, else
        ``top_height``), m."""
        return self.top_height if self.last_top is None else self.last_top

    @property
    def names(self) -> list[str]:
        """Every geom and body name added."""
        return [*self.geoms, *self.bodies]

    @property
    def length(self) -> float:
        """``far_x - near_x``."""
        return self.far_x - self.near_x


class PilePiece(NamedTuple):
    """One cylinder of a :class:`CylinderPile` layout: centre (x relative to the pile's
    near edge, y, z above the ground), axis ``"x"`` or ``"y"``, length, and layer index."""

    x: float
    y: float
    z: float
    axis: str
    length: float
    layer: int


class Rock(NamedTuple):
    """One rock of a :class:`PipeWithRocks` layout: centre (x relative to the pipe's
    entrance, y, z above the ground), yaw (rad) and full extents along its own axes."""

    x: float
    y: float
    z: float
    yaw: float
    size_x: float
    size_y: float
    size_z: float

    @property
    def top(self) -> float:
        return self.z + self.size_z / 2


# ------------------------------------------------------------------ field declarations
# rule: (low, low_inclusive, high, high_inclusive)
_POS = (0.0, False, math.inf, False)
_NONNEG = (0.0, True, math.inf, False)


def _num(default=MISSING, *, rule=_POS, unit="m", per_item=False):
    return field(default=default, metadata={"kind": "num", "rule": rule, "unit": unit,
                                            "per_item": per_item})


def _int(default=MISSING, *, low=1, optional=False):
    return field(default=default, metadata={"kind": "int", "low": low, "optional": optional})


def _flag(default):
    return field(default=default, metadata={"kind": "bool"})


def _text(default, choices):
    return field(default=default, metadata={"kind": "str", "choices": tuple(choices)})


def _layout():
    return field(default=None, metadata={"kind": "layout"}, repr=False)


def _rule_text(rule, unit) -> str:
    lo, lo_inc, hi, hi_inc = rule
    u = f" {unit}" if unit else ""
    parts = []
    if lo > -math.inf:
        parts.append(f"{'>=' if lo_inc else '>'} {lo:g}{u}")
    if hi < math.inf:
        parts.append(f"{'<=' if hi_inc else '<'} {hi:g}{u}")
    return " and ".join(parts)


def _ok(x: float, rule) -> bool:
    lo, lo_inc, hi, hi_inc = rule
    return (x >= lo if lo_inc else x > lo) and (x <= hi if hi_inc else x < hi)


def _fmt(v) -> str:
    if isinstance(v, Distribution):
        return v.to_spec()
    if isinstance(v, float):
        return f"{v:g}"
    return repr(v)


class _Obstacle:
    """Shared machinery of the obstacle dataclasses (validation, resolve, add_to, specs)."""

    kind: ClassVar[str] = ""
    _random_layout: ClassVar[bool] = False
    _loose_heap: ClassVar[bool] = False
    """Its geoms are loose cylinders whose settled top is its peak (ObstacleInfo.heap)."""

    # ---------------------------------------------------------------- validation
    def _err(self, name: str, message: str, value=None) -> ObstacleError:
        return ObstacleError(f"{self.kind}.{name}", message, value)

    def __post_init__(self):
        for f in dataclasses.fields(self):
            meta = f.metadata
            kind = meta.get("kind")
            v = getattr(self, f.name)
            if kind == "num":
                object.__setattr__(self, f.name, self._check_num(f.name, v, meta))
            elif kind == "int":
                object.__setattr__(self, f.name, self._check_int(f.name, v, meta))
            elif kind == "bool":
                if not isinstance(v, (bool, np.bool_)):
                    raise self._err(f.name, f"must be true or false, got {v!r}", v)
                object.__setattr__(self, f.name, bool(v))
            elif kind == "str":
                if v not in meta["choices"]:
                    raise self._err(f.name, f"must be one of {', '.join(meta['choices'])}, "
                                    f"got {v!r}", v)
        if self._constant():
            self._check()

    def _check_num(self, name, v, meta, drawn_from=None):
        rule, unit = meta["rule"], meta["unit"]
        if isinstance(v, Distribution):
            lo, hi = v.support()
            need = _rule_text(rule, unit)
            if (math.isfinite(lo) and not _ok(lo, rule)) or (math.isfinite(hi) and not _ok(hi, rule)):
                raise self._err(name, f"must be {need}, got {v.to_spec()} which can draw "
                                f"values outside that", v)
            return v
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise self._err(name, f"must be a number or a distribution, got {v!r}", v)
        x = float(v)
        src = f" (drawn from {drawn_from.to_spec()})" if drawn_from is not None else ""
        if not math.isfinite(x):
            raise self._err(name, f"must be finite, got {x!r}{src}", v)
        if not _ok(x, rule):
            u = f" {unit}" if unit else ""
            raise self._err(name, f"must be {_rule_text(rule, unit)}, got {x:g}{u}{src}", v)
        return x

    def _check_int(self, name, v, meta):
        if v is None and meta["optional"]:
            return None
        if isinstance(v, Distribution):
            lo, _ = v.support()
            if math.isfinite(lo) and round(lo) < meta["low"]:
                raise self._err(name, f"must be >= {meta['low']}, got {v.to_spec()} which can "
                                f"draw values below that", v)
            return v
        if isinstance(v, (float, np.floating)) and float(v).is_integer():
            v = int(v)
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise self._err(name, f"must be an integer, got {v!r}", v)
        if v < meta["low"]:
            raise self._err(name, f"must be >= {meta['low']}, got {v}", v)
        return int(v)

    def _constant(self) -> bool:
        """True when no scalar field holds a distribution (per-item fields excepted)."""
        return not any(isinstance(getattr(self, f.name), Distribution)
                       for f in dataclasses.fields(self)
                       if f.metadata.get("kind") in ("num", "int")
                       and not f.metadata.get("per_item"))

    def _check(self) -> None:
        """Cross-field rules, run once every scalar field is a constant."""

    # ---------------------------------------------------------------- resolution
    @property
    def is_resolved(self) -> bool:
        """Every scalar field is a constant (and a random layout has been drawn)."""
        return self._constant() and (not self._random_layout or self.layout is not None)

    def resolve(self, rng=None):
        """The same obstacle with every distribution drawn from ``rng`` (an int seed, a
        numpy Generator or None), in field order, then the random layout if any.
        A resolved obstacle resolves to itself."""
        if self.is_resolved:
            return self
        g = as_generator(rng)
        values = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not isinstance(v, Distribution) or f.metadata.get("per_item"):
                continue
            x = v.sample(g)
            if f.metadata["kind"] == "int":
                x = int(round(x))
                self._check_int(f.name, x, f.metadata)
            else:
                x = self._check_num(f.name, x, f.metadata, drawn_from=v)
            values[f.name] = x
        obj = dataclasses.replace(self, **values) if values else self
        if self._random_layout and obj.layout is None:
            obj = dataclasses.replace(obj, layout=obj._make_layout(g))
        return obj

    def _make_layout(self, g: np.random.Generator):  # pragma: no cover - overridden
        raise NotImplementedError

    # ---------------------------------------------------------------- building
    def add_to(self, spec: mujoco.MjSpec, x0: float, *, name: str | None = None,
               solref=None) -> ObstacleInfo:
        """Add the (resolved) obstacle to ``spec.worldbody`` with its near face at ``x0``.

        ``name`` replaces the kind in the ``obstacle/<kind>/...`` names; ``solref``, if
        given, is set on every geom (MuJoCo mixes it with the robot's).
        """
        if not self.is_resolved:
            raise ObstacleError(self.kind, "has distributions or an undrawn layout: call "
                                ".resolve(rng) before .add_to()")
        if isinstance(x0, bool) or not isinstance(x0, (int, float, np.integer, np.floating)) \
                or not math.isfinite(float(x0)):
            raise ObstacleError(f"{self.kind}.x0", f"must be a finite number, got {x0!r}", x0)
        b = _Builder(spec, f"{PREFIX}/{name or self.kind}", solref)
        info = self._build(b, float(x0))
        info.geoms, info.bodies, info.joints = b.geoms, b.bodies, b.joints
        if self._loose_heap:
            info.heap = list(b.geoms)
        return info

    def _build(self, b: "_Builder", x0: float) -> ObstacleInfo:  # pragma: no cover
        raise NotImplementedError

    # ---------------------------------------------------------------- spec strings
    @classmethod
    def parameters(cls) -> list[str]:
        """Parameter names in positional order (what a spec string may set)."""
        return [f.name for f in dataclasses.fields(cls) if f.metadata.get("kind") != "layout"]

    def to_spec(self) -> str:
        """Spec string that :func:`parse_obstacle` reads back to an equal obstacle
        (fields at their default are left out; a drawn layout is not written)."""
        items = []
        for f in dataclasses.fields(self):
            kind = f.metadata.get("kind")
            if kind == "layout":
                continue
            v = getattr(self, f.name)
            if f.default is not MISSING and v == f.default and type(v) is type(f.default):
                continue
            if v is None:
                text = "none"
            elif kind == "bool":
                text = "true" if v else "false"
            elif kind == "str":
                text = v
            else:
                text = format_value(v)
            items.append(f"{f.name}={text}")
        return self.kind + (":" + ",".join(items) if items else "")


class _Builder:
    """Adds named geoms / free bodies to a spec and records the names."""

    def __init__(self, spec: mujoco.MjSpec, prefix: str, solref):
        if not isinstance(spec, mujoco.MjSpec):
            raise ObstacleError("obstacle", f"add_to needs a mujoco.MjSpec, got {type(spec).__name__}")
        self.spec, self.prefix, self.solref = spec, prefix, solref
        self.geoms: list[str] = []
        self.bodies: list[str] = []
        self.joints: list[str] = []

    def _name(self, suffix: str, finder) -> str:
        n = f"{self.prefix}/{suffix}"
        if finder(n) is not None:
            raise ObstacleError("obstacle", f"name {n!r} is already in the spec: give add_to a "
                                f"distinct name=")
        return n

    def geom(self, suffix: str, *, parent=None, friction: float, rgba, priority: int = 0,
             condim: int = 3, rolling: float = 0.0001, **kw):
        n = self._name(suffix, self.spec.geom)
        extra = {} if self.solref is None else {"solref": list(self.solref)}
        (parent or self.spec.worldbody).add_geom(
            name=n, contype=1, conaffinity=1, condim=condim, priority=priority,
            friction=[friction, 0.005, rolling], rgba=list(rgba), **extra, **kw)
        self.geoms.append(n)
        return n

    def free_body(self, suffix: str, pos, quat):
        n = self._name(suffix, self.spec.body)
        body = self.spec.worldbody.add_body(name=n, pos=list(pos), quat=list(quat))
        j = self._name(f"{suffix}/joint", self.spec.joint)
        body.add_freejoint(name=j)
        self.bodies.append(n)
        self.joints.append(j)
        return body


_WOOD = (0.72, 0.58, 0.40, 1.0)
_CARDBOARD = (0.76, 0.62, 0.42, 1.0)
_METAL = (0.62, 0.64, 0.68, 1.0)
_PIPE = (0.35, 0.45, 0.55, 1.0)
_ROCK = (0.45, 0.43, 0.40, 1.0)


# ====================================================================== obstacles

@dataclass(frozen=True)
class Box(_Obstacle):
    """The paper's box: ``length`` along x (the robot crosses 45 cm: "moving forward along
    the width direction", section IV-A), ``width`` across (120 cm), any ``height``. One
    static box geom; ``far_x = x0 + length``. (The other way round: docs/sim_model.md,
    "The boxes turned".)"""

    kind: ClassVar[str] = "box"

    height: Value = _num()
    length: Value = _num(0.45)
    width: Value = _num(1.2)
    friction: Value = _num(0.5, unit="")

    def _build(self, b, x0):
        b.geom("block", type=mujoco.mjtGeom.mjGEOM_BOX, friction=self.friction, rgba=_WOOD,
               size=[self.length / 2, self.width / 2, self.height / 2],
               pos=[x0 + self.length / 2, 0.0, self.height / 2])
        return ObstacleInfo(b.prefix, self.kind, x0, x0 + self.length, self.height, self.width / 2,
                            details={"length": self.length, "width": self.width})


@dataclass(frozen=True)
class BundledCylinders(_Obstacle):
    """Trapezoidal prism of stacked horizontal tubes (axes along y), ``base_tubes`` at the
    base and one fewer (centred, in the grooves, ``tube_diameter*sqrt(3)/2`` higher) per
    layer; the flanks are exactly 60 degrees.

    ``layers="fit"`` (default): as many layers as fit below ``height``; ``"nearest"``: the
    layer count whose top is nearest ``height``. ``top_height`` is the real top of the
    stack, ``tube_diameter * (1 + (n - 1) * sqrt(3) / 2)``: with 9 cm tubes 0.09, 0.168,
    0.246, 0.324 m for 1-4 layers, so ``cylinders:0.15`` is one layer (0.09 m) with "fit"
    and two (0.168 m) with "nearest"; ``cylinders:0.25`` is three layers (0.246 m) either way.
    ``near_x = x0`` (the first tube's front), ``far_x = x0 + base_tubes * tube_diameter``.
    Static geoms. ``details``: ``layers`` (tube count per layer), ``layer_tops``, ``flank_deg``.
    """

    kind: ClassVar[str] = "cylinders"

    height: Value = _num()
    tube_diameter: Value = _num(0.09)
    base_tubes: int | Distribution = _int(4)
    tube_length: Value = _num(0.7)
    friction: Value = _num(0.5, unit="")
    layers: str = _text("fit", ("fit", "nearest"))

    @staticmethod
    def stack_top(n_layers: int, tube_diameter: float) -> float:
        """Top of an ``n_layers`` groove-stacked bundle of tubes of that diameter."""
        return tube_diameter * (1.0 + (n_layers - 1) * math.sqrt(3.0) / 2.0)

    @property
    def n_layers(self) -> int:
        d, h = self.tube_diameter, self.height
        pitch = d * math.sqrt(3.0) / 2.0
        if self.layers == "fit":
            return int(math.floor((h - d) / pitch + _EPS)) + 1
        k = max(0, int(math.floor((h - d) / pitch)))
        cands = [n for n in (k + 1, k + 2) if n >= 1]
        return min(cands, key=lambda n: (abs(self.stack_top(n, d) - h), n))

    def _check(self):
        d, h = self.tube_diameter, self.height
        if self.layers == "fit" and h < d - _EPS:
            raise self._err("height", f"must be >= tube_diameter ({d:g} m, one layer of tubes) "
                            f"with layers=fit, got {h:g} m", h)
        if self.layers == "nearest" and h < d / 2:
            raise self._err("height", f"must be >= tube_diameter / 2 ({d / 2:g} m) with "
                            f"layers=nearest, got {h:g} m", h)
        n = self.n_layers
        if n > self.base_tubes:
            top = self.stack_top(self.base_tubes, d)
            raise self._err("height", f"={h:g} m needs {n} layers of {d:g} m tubes but "
                            f"base_tubes={self.base_tubes} allows at most {self.base_tubes} "
                            f"(top {top:.4g} m); raise base_tubes or lower height", h)

    def _build(self, b, x0):
        d, n = self.tube_diameter, self.n_layers
        pitch = d * math.sqrt(3.0) / 2.0
        counts = []
        for k in range(n):
            count = self.base_tubes - k
            counts.append(count)
            for j in range(count):
                b.geom(f"tube_{k}_{j}", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                       friction=self.friction, rgba=_CARDBOARD,
                       size=[d / 2, self.tube_length / 2, 0.0], quat=_ROT_Z_TO_Y,
                       pos=[x0 + d / 2 + k * d / 2 + j * d, 0.0, d / 2 + k * pitch])
        top = self.stack_top(n, d)
        return ObstacleInfo(b.prefix, self.kind, x0, x0 + self.base_tubes * d, top, self.tube_length / 2,
                            details={"layers": counts,
                                     "layer_tops": [self.stack_top(k + 1, d) for k in range(n)],
                                     "flank_deg": 60.0, "tube_length": self.tube_length})


@dataclass(frozen=True)
class TwoBoxes(_Obstacle):
    """Two boxes, heights ``first`` then ``second`` (each including its beams), ``gap``
    between the first's far face and the second's near face, each ``length`` along x.

    With ``beams`` the tops are covered by metal beams across the width (boxes of
    ``beam_width`` along x, ``beam_thickness`` high, about every ``beam_pitch``, the first
    flush with the near edge and the last with the far edge) with ``beam_friction`` and
    geom priority 2 (so their low friction governs, even against the robot). ``far_x`` is the second box's far
    face; ``details`` holds each box's ``near_x``/``far_x``/``height`` (``boxes``).
    """

    kind: ClassVar[str] = "two-boxes"

    first: Value = _num(0.15)
    second: Value = _num(0.13)
    gap: Value = _num(0.5, rule=_NONNEG)
    length: Value = _num(0.45)
    width: Value = _num(1.2)
    beams: bool = _flag(True)
    beam_width: Value = _num(0.03)
    beam_thickness: Value = _num(0.01)
    beam_pitch: Value = _num(0.075)
    beam_friction: Value = _num(0.3, unit="")
    friction: Value = _num(0.5, unit="")

    def _check(self):
        if self.beams:
            for name in ("first", "second"):
                h = getattr(self, name)
                if h <= self.beam_thickness:
                    raise self._err(name, f"must be > beam_thickness ({self.beam_thickness:g} m) "
                                    f"with beams, got {h:g} m", h)
            if self.beam_width > self.length:
                raise self._err("beam_width", f"must be <= length ({self.length:g} m), got "
                                f"{self.beam_width:g} m", self.beam_width)
            if self.beam_pitch < self.beam_width:
                raise self._err("beam_pitch", f"must be >= beam_width ({self.beam_width:g} m) "
                                f"so beams do not overlap, got {self.beam_pitch:g} m",
                                self.beam_pitch)

    def beam_offsets(self) -> list[float]:
        """Beam centres along x, relative to a box's near face."""
        span = self.length - self.beam_width
        n = int(math.floor(span / self.beam_pitch + _EPS)) + 1
        if n == 1:
            return [self.length / 2]
        return [self.beam_width / 2 + i * span / (n - 1) for i in range(n)]

    def _build(self, b, x0):
        boxes = []
        for i, (label, h, near) in enumerate((("first", self.first, x0),
                                              ("second", self.second,
                                               x0 + self.length + self.gap))):
            body_h = h - self.beam_thickness if self.beams else h
            b.geom(label, type=mujoco.mjtGeom.mjGEOM_BOX, friction=self.friction, rgba=_WOOD,
                   size=[self.length / 2, self.width / 2, body_h / 2],
                   pos=[near + self.length / 2, 0.0, body_h / 2])
            if self.beams:
                for j, off in enumerate(self.beam_offsets()):
                    b.geom(f"{label}/beam_{j}", type=mujoco.mjtGeom.mjGEOM_BOX,
                           friction=self.beam_friction, rgba=_METAL, priority=2,
                           size=[self.beam_width / 2, self.width / 2, self.beam_thickness / 2],
                           pos=[near + off, 0.0, h - self.beam_thickness / 2])
            boxes.append({"near_x": near, "far_x": near + self.length, "height": h})
        return ObstacleInfo(b.prefix, self.kind, x0, boxes[1]["far_x"],
                            max(self.first, self.second), self.width / 2, details={"boxes": boxes},
                            last_near_x=boxes[1]["near_x"], last_top=boxes[1]["height"])


@dataclass(frozen=True)
class CylinderPile(_Obstacle):
    """A heap of free (shifting) cylinders, ``diameter`` across and lengths drawn from
    ``piece_length`` (one draw per piece), over a ``length`` (x) by ``width`` (y) footprint.

    Layout (drawn by ``resolve``), at most two crossed layers of lying pieces:

    * layer 0: axes along y, in a grid of columns (across x, ``diameter + 2 jitter + 2 mm``
      apart, centred, each column shifted by up to ``jitter``) and cells (along y,
      ``max(piece_length) + 1 cm`` long, centred); each piece slides up to 1 cm in its cell;
    * layer 1 (when ``max_height >= 2 diameter``): axes along x, one row over each cell,
      each piece bridging two neighbouring columns (it reaches 1 cm past both axes; draws
      too short to bridge are redrawn, up to 20 times, then the groove stays empty), every
      other groove from a random first one, so the pieces of a row never touch.

    Crossed pieces touch at single points on top of each other, and every layer-1 piece
    rests on two supports, so the heap is at rest once settled and its top is
    ``2 * diameter`` (0.18 m with 9 cm tubes) <= ``max_height``. (Groove stacking of
    parallel tubes, like :class:`BundledCylinders`, creeps apart in MuJoCo.) ``count=None``
    keeps every piece, ``count=n`` the n nearest the centre, layer 0 first (so every piece
    stays supported; error if fewer fit).

    Each piece is a free body (freejoint) of ``density`` (kg/m^3 of the solid cylinder;
    150 gives 0.05-0.14 kg for 5-15 cm pieces, like cardboard tubes), condim 6 and
    ``rolling_friction`` (m): MuJoCo has no rolling resistance otherwise, and a lying
    cylinder rolls on from the slightest push. Pieces start 1-2 mm above their supports:
    let them settle (:func:`settle`, ~1 s) before the robot arrives. ``near_x = x0`` and
    ``far_x = x0 + length`` (the footprint; the outer pieces start about 5 cm inside it);
    ``top_height`` is the nominal top of the heap. ``piece_length`` must be bounded (a
    clipped normal needs ``high``).
    """

    kind: ClassVar[str] = "pile"
    _random_layout: ClassVar[bool] = True
    _loose_heap: ClassVar[bool] = True

    width: Value = _num(0.6)
    length: Value = _num(0.6)
    max_height: Value = _num(0.2)
    diameter: Value = _num(0.09)
    piece_length: Value = _num(Uniform(0.05, 0.15), per_item=True)
    count: int | Distribution | None = _int(None, optional=True)
    density: Value = _num(150.0, unit="kg/m^3")
    jitter: Value = _num(0.005, rule=_NONNEG)
    friction: Value = _num(0.5, unit="")
    rolling_friction: Value = _num(0.005, rule=_NONNEG)
    layout: tuple[PilePiece, ...] | None = _layout()

    END_GAP: ClassVar[float] = 0.01     # between pieces (cells along y)
    SLIDE: ClassVar[float] = 0.01       # a layer-0 piece's play in its cell
    REACH: ClassVar[float] = 0.01       # a bridge's reach past each support axis
    TRIES: ClassVar[int] = 20           # draws per bridge before giving up
    DROP: ClassVar[float] = 0.001       # start clearance per layer

    @property
    def column_pitch(self) -> float:
        return self.diameter + 2 * self.jitter + 0.002

    @property
    def n_columns(self) -> int:
        free = self.length - self.diameter - 2 * self.jitter
        return int(math.floor(free / self.column_pitch + _EPS)) + 1 if free >= -_EPS else 0

    def _max_length(self) -> float:
        v = self.piece_length
        return v.support()[1] if isinstance(v, Distribution) else v

    @property
    def cell_length(self) -> float:
        return self._max_length() + self.END_GAP

    @property
    def n_cells(self) -> int:
        return int(math.floor((self.width + self.END_GAP) / self.cell_length + _EPS))

    @property
    def n_layers(self) -> int:
        """Layers the layout tries to fill (1 or 2)."""
        return 2 if self.max_height >= 2 * self.diameter - _EPS and self.n_columns >= 2 else 1

    def _check(self):
        if self.max_height < self.diameter - _EPS:
            raise self._err("max_height", f"must be >= diameter ({self.diameter:g} m, one layer "
                            f"of pieces), got {self.max_height:g} m", self.max_height)
        if self.n_columns < 1:
            raise self._err("length", f"must be >= diameter + 2 jitter "
                            f"({self.diameter + 2 * self.jitter:g} m), got {self.length:g} m",
                            self.length)
        hi = self._max_length()
        if not math.isfinite(hi):
            raise self._err("piece_length", f"must be bounded above, got "
                            f"{_fmt(self.piece_length)}: give the normal a high bound",
                            self.piece_length)
        if hi > self.width:
            raise self._err("piece_length", f"must fit the footprint's width "
                            f"({self.width:g} m), got {_fmt(self.piece_length)}",
                            self.piece_length)

    def _draw_length(self, g):
        v = self.piece_length
        if not isinstance(v, Distribution):
            return v
        x = v.sample(g)
        if not (math.isfinite(x) and x > 0):
            raise self._err("piece_length", f"must be > 0 m, got {x:g} m (drawn from "
                            f"{v.to_spec()})", x)
        return x

    def _make_layout(self, g):
        d, jit, ncell, cell = self.diameter, self.jitter, self.n_cells, self.cell_length
        ncol, pitch = self.n_columns, self.column_pitch
        cell_y = [(i - (ncell - 1) / 2) * cell for i in range(ncell)]
        xs = [self.length / 2 + (j - (ncol - 1) / 2) * pitch + float(g.uniform(-jit, jit))
              for j in range(ncol)]
        pieces = []
        for x in xs:
            for cy in cell_y:
                L = self._draw_length(g)
                s = min(self.SLIDE, L / 4, max(0.0, (cell - self.END_GAP - L) / 2))
                pieces.append(PilePiece(float(x), cy + float(g.uniform(-s, s)),
                                        d / 2 + self.DROP, "y", float(L), 0))
        if self.n_layers >= 2:
            z = 1.5 * d + 2 * self.DROP
            for cy in cell_y:
                j, right = int(g.integers(2)), -math.inf
                while j + 1 < ncol:
                    a, b = xs[j], xs[j + 1]
                    need = b - a + 2 * self.REACH
                    for _ in range(self.TRIES):
                        L = self._draw_length(g)
                        if L >= need:
                            break
                    else:
                        j += 2
                        continue
                    c = (a + b) / 2 + float(g.uniform(-(L - need) / 2, (L - need) / 2))
                    if c - L / 2 >= right + self.END_GAP:
                        pieces.append(PilePiece(float(c), float(cy), z, "x", float(L), 1))
                        right = c + L / 2
                    j += 2
        if self.count is not None:
            if self.count > len(pieces):
                raise self._err("count", f"={self.count} exceeds the {len(pieces)} pieces that "
                                f"fit this footprint", self.count)
            cx = self.length / 2
            order = sorted(range(len(pieces)), key=lambda i: (
                pieces[i].layer, math.hypot(pieces[i].x - cx, pieces[i].y), i))
            pieces = [pieces[i] for i in sorted(order[:self.count])]
        return tuple(pieces)

    def _build(self, b, x0):
        r = self.diameter / 2
        masses = []
        for i, p in enumerate(self.layout):
            quat = _ROT_Z_TO_Y if p.axis == "y" else _ROT_Z_TO_X
            body = b.free_body(f"piece_{i}", [x0 + p.x, p.y, p.z], quat)
            b.geom(f"piece_{i}", parent=body, type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                   friction=self.friction, rgba=_CARDBOARD, size=[r, p.length / 2, 0.0],
                   density=self.density, condim=6, rolling=self.rolling_friction)
            masses.append(self.density * math.pi * r * r * p.length)
        per_layer = [sum(p.layer == k for p in self.layout) for k in range(2)]
        top = self.diameter * (2 if per_layer[1] else 1)
        return ObstacleInfo(b.prefix, self.kind, x0, x0 + self.length, top, self.width / 2, details={
            "pieces": len(self.layout), "pieces_per_layer": per_layer, "masses": masses,
            "footprint": (x0, x0 + self.length, -self.width / 2, self.width / 2)})


@dataclass(frozen=True)
class PipeWithRocks(_Obstacle):
    """A ``length`` pipe along x of inner ``radius``, resting on the ground, with rocks.

    The wall is ``staves`` flat boxes (``thickness`` thick) around the axis whose inner
    faces are tangent to the circle of ``radius`` (a polygon, one stave flat at the
    bottom); ``full=False`` keeps only the lower half (open top, easier to watch). The
    axis is at ``z = radius + thickness``, so the inner floor is at ``z = thickness``:
    the entrance is a ``thickness`` step at ``x0``.

    ``rocks`` rocks (``rock_shape`` ellipsoid or box), each extent drawn from ``rock_size``
    (three draws per rock), random yaw, one per equal stretch of the pipe (away from the
    ends), within ``lateral * radius`` of the centre line, resting on the curved floor
    (fixed ones sunk by a quarter of their height or half the wall, whichever is less;
    free ones, ``free_rocks``, start 2 mm above it, with ``rock_density``).
    ``rock_rest="flattest"`` stands each rock on its flattest side, the smallest of its
    three extents vertical, as a loose rock comes to rest (its lowest centre of mass);
    ``"drawn"`` keeps the extents in the order drawn (x, y, z), which stands some rocks on
    end: a 7 by 7 cm post 11 cm tall, say (the layout until 2026-12-21).
    ``near_x = x0`` (entrance), ``far_x = x0 + length`` (exit); ``top_height`` is the
    highest rock top (the floor without rocks), not the roof; ``details``: ``axis_z``,
    ``inner_radius``, ``floor_z``, ``ceiling_z`` (None if half), ``staves``, ``rocks``
    (:class:`Rock` with world x).
    """

    kind: ClassVar[str] = "pipe"
    _random_layout: ClassVar[bool] = True

    length: Value = _num(3.0)
    radius: Value = _num(0.2)
    rocks: int | Distribution = _int(6, low=0)
    rock_size: Value = _num(Uniform(0.05, 0.12), per_item=True)
    staves: int | Distribution = _int(24, low=8)
    thickness: Value = _num(0.01)
    full: bool = _flag(True)
    rock_shape: str = _text("ellipsoid", ("ellipsoid", "box"))
    rock_rest: str = _text("flattest", ("flattest", "drawn"))
    free_rocks: bool = _flag(False)
    rock_density: Value = _num(2500.0, unit="kg/m^3")
    lateral: Value = _num(0.5, rule=(0.0, True, 1.0, False), unit="")
    friction: Value = _num(0.5, unit="")
    rock_friction: Value = _num(0.7, unit="")
    layout: tuple[Rock, ...] | None = _layout()

    @property
    def axis_z(self) -> float:
        return self.radius + self.thickness

    def _check(self):
        lo, hi = (self.rock_size.support() if isinstance(self.rock_size, Distribution)
                  else (self.rock_size, self.rock_size))
        if math.isfinite(hi) and hi >= self.radius:
            raise self._err("rock_size", f"must be < radius ({self.radius:g} m) so rocks fit "
                            f"the pipe, got {_fmt(self.rock_size)}", self.rock_size)

    def _draw_size(self, g):
        v = self.rock_size
        x = v.sample(g) if isinstance(v, Distribution) else v
        if not (math.isfinite(x) and 0 < x < self.radius):
            raise self._err("rock_size", f"must be > 0 and < radius ({self.radius:g} m), got "
                            f"{x:g} m" + (f" (drawn from {v.to_spec()})"
                                          if isinstance(v, Distribution) else ""), x)
        return x

    def _floor_z(self, y):
        """Height of the inner circle of the wall below lateral offset ``y``."""
        R = self.radius
        return self.axis_z - math.sqrt(max(R * R - y * y, 0.0))

    def _make_layout(self, g):
        n = self.rocks
        margin = min(0.3, self.length / 6)
        span = self.length - 2 * margin
        rocks = []
        for i in range(n):
            sx, sy, sz = (self._draw_size(g) for _ in range(3))
            if self.rock_rest == "flattest":
                extents = [sx, sy, sz]
                sz = extents.pop(int(np.argmin(extents)))       # the smallest one vertical
                sx, sy = extents
            x = margin + (i + float(g.uniform(0.0, 1.0))) * span / n
            a, bb, c = sx / 2, sy / 2, sz / 2
            lim = max(0.0, min(self.lateral * self.radius, self.radius - max(a, bb) - 0.005))
            y = float(g.uniform(-lim, lim)) if lim > 0 else 0.0
            yaw = float(g.uniform(-math.pi, math.pi))
            if self.rock_shape == "box":
                pts = [(sa * a, sb * bb, -c) for sa in (-1, 1) for sb in (-1, 1)]
            else:
                pts = [(a * math.sin(t) * math.cos(p), bb * math.sin(t) * math.sin(p),
                        -c * math.cos(t))
                       for t in np.linspace(0.0, math.pi / 2, 10)
                       for p in np.linspace(0.0, 2 * math.pi, 24, endpoint=False)]
            cy, sy_ = math.cos(yaw), math.sin(yaw)
            need = max(self._floor_z(y + px * sy_ + py * cy) - pz for px, py, pz in pts)
            z = need + (0.002 if self.free_rocks else -min(0.25 * c, self.thickness / 2))
            rocks.append(Rock(float(x), float(y), float(z), yaw, sx, sy, sz))
        return tuple(rocks)

    def _build(self, b, x0):
        R, t, N, L = self.radius, self.thickness, self.staves, self.length
        w = 2 * (R + t) * math.tan(math.pi / N)
        zc = self.axis_z
        k = 0
        for i in range(N):
            th = -math.pi / 2 + 2 * math.pi * i / N
            if not self.full and math.sin(th) > _EPS:
                continue
            phi = th - math.pi / 2
            b.geom(f"stave_{k}", type=mujoco.mjtGeom.mjGEOM_BOX, friction=self.friction,
                   rgba=_PIPE, size=[L / 2, w / 2, t / 2],
                   quat=[math.cos(phi / 2), math.sin(phi / 2), 0.0, 0.0],
                   pos=[x0 + L / 2, (R + t / 2) * math.cos(th), zc + (R + t / 2) * math.sin(th)])
            k += 1
        gtype = (mujoco.mjtGeom.mjGEOM_BOX if self.rock_shape == "box"
                 else mujoco.mjtGeom.mjGEOM_ELLIPSOID)
        for i, r in enumerate(self.layout):
            quat = [math.cos(r.yaw / 2), 0.0, 0.0, math.sin(r.yaw / 2)]
            pos = [x0 + r.x, r.y, r.z]
            size = [r.size_x / 2, r.size_y / 2, r.size_z / 2]
            if self.free_rocks:
                body = b.free_body(f"rock_{i}", pos, quat)
                b.geom(f"rock_{i}", parent=body, type=gtype, friction=self.rock_friction,
                       rgba=_ROCK, size=size, density=self.rock_density)
            else:
                b.geom(f"rock_{i}", type=gtype, friction=self.rock_friction, rgba=_ROCK,
                       size=size, pos=pos, quat=quat)
        top = max([r.top for r in self.layout], default=t)
        return ObstacleInfo(b.prefix, self.kind, x0, x0 + L, top, R + self.thickness, details={
            "axis_z": zc, "inner_radius": R, "floor_z": t,
            "ceiling_z": zc + R if self.full else None, "staves": k,
            "rocks": [r._replace(x=x0 + r.x) for r in self.layout]})


Obstacle = Union[Box, BundledCylinders, TwoBoxes, CylinderPile, PipeWithRocks]

OBSTACLES: dict[str, type] = {"box": Box, "cylinders": BundledCylinders, "two-boxes": TwoBoxes,
                              "pile": CylinderPile, "pipe": PipeWithRocks}


# ====================================================================== spec strings

def _split_params(text: str, spec: str) -> list[str]:
    items, depth, cur = [], 0, []
    for ch in text:
        if ch == "(":
            depth += 1
        elif ch == ")":
            depth -= 1
            if depth < 0:
                raise ObstacleError("obstacle", f"spec {spec!r} has an unmatched ')'", spec)
        if ch == "," and depth == 0:
            items.append("".join(cur))
            cur = []
        else:
            cur.append(ch)
    if depth != 0:
        raise ObstacleError("obstacle", f"spec {spec!r} has an unclosed '('", spec)
    items.append("".join(cur))
    return items


def _convert(cls, f, text: str):
    kind, t = f.metadata.get("kind"), text.strip()
    where = f"{cls.kind}.{f.name}"
    if not t:
        raise ObstacleError(where, "has no value", text)
    if kind == "bool":
        low = t.lower()
        if low in ("true", "yes", "on", "1"):
            return True
        if low in ("false", "no", "off", "0"):
            return False
        raise ObstacleError(where, f"must be true or false, got {t!r}", text)
    if kind == "str":
        return t
    if kind == "int":
        if f.metadata["optional"] and t.lower() == "none":
            return None
        try:
            return int(t)
        except ValueError:
            pass
        if "(" not in t:
            raise ObstacleError(where, f"must be an integer, got {t!r}", text)
    try:
        return parse_value(t)
    except ValueError as e:
        raise ObstacleError(where, f"cannot be read from {t!r}: {e}", text) from None


FLAT_GROUND = ("none", "flat")
"""Spec strings that mean no obstacle (flat ground)."""


def obstacle_kind(spec: str, field: str = "obstacle") -> str | None:
    """The obstacle kind a spec string names (lower case), or None for flat ground
    (:data:`FLAT_GROUND`, which takes no parameters). :class:`ObstacleError` on ``field``
    for an unknown kind or parameters given to flat ground."""
    name, sep, _ = spec.strip().partition(":")
    kind = name.strip().lower()
    if kind in FLAT_GROUND:
        if sep:
            raise ObstacleError(field, f"{kind} (flat ground) takes no parameters, got {spec!r}", spec)
        return None
    if kind not in OBSTACLES:
        raise ObstacleError(field, f"{kind!r} is not a known obstacle; known: {', '.join(OBSTACLES)}, "
                            f"or none (flat ground)", spec)
    return kind


def parse_obstacle(spec: str) -> Obstacle:
    """An obstacle from ``NAME`` or ``NAME:PARAMS``.

    PARAMS is a comma-separated list of positional values (in :meth:`parameters` order,
    e.g. ``box:0.15`` sets the height) followed by ``key=value`` pairs; values are
    numbers, distributions (``uniform(a,b)``, ``normal(m,s[,lo,hi])``, ``choice(a,b,..)``),
    ``true``/``false`` or words (``layers=nearest``). Raises :class:`ObstacleError`.
    """
    known = ", ".join(OBSTACLES)
    if not isinstance(spec, str):
        raise ObstacleError("obstacle", f"spec must be a string like 'box:0.15', got {spec!r}", spec)
    text = spec.strip()
    if not text:
        raise ObstacleError("obstacle", f"spec is empty; expected NAME or NAME:PARAMS with NAME "
                            f"one of {known}", spec)
    name, sep, rest = text.partition(":")
    name = name.strip().lower()
    if name not in OBSTACLES:
        raise ObstacleError("obstacle", f"{name!r} is not a known obstacle; known: {known}", spec)
    cls = OBSTACLES[name]
    fields = {f.name: f for f in dataclasses.fields(cls) if f.metadata.get("kind") != "layout"}
    order = list(fields)
    kwargs: dict = {}
    if sep:
        if not rest.strip():
            raise ObstacleError("obstacle", f"spec {spec!r} has nothing after ':'; give e.g. "
                                f"{name}:{order[0]}=VALUE or drop the ':'", spec)
        seen_kw = False
        for pos, item in enumerate(_split_params(rest, spec)):
            if not item.strip():
                raise ObstacleError("obstacle", f"spec {spec!r} has an empty parameter "
                                    f"(stray ',')", spec)
            depth_free = item.split("(")[0]
            if "=" in depth_free:
                key, _, val = item.partition("=")
                key = key.strip()
                if key not in fields:
                    raise ObstacleError("obstacle", f"{name} has no parameter {key!r}; "
                                        f"parameters: {', '.join(order)}", spec)
                seen_kw = True
            else:
                if seen_kw:
                    raise ObstacleError("obstacle", f"positional value {item.strip()!r} after "
                                        f"key=value parameters in {spec!r}", spec)
                if pos >= len(order):
                    raise ObstacleError("obstacle", f"too many positional values in {spec!r}: "
                                        f"{name} takes at most {len(order)} ({', '.join(order)})",
                                        spec)
                key, val = order[pos], item
            if key in kwargs:
                raise ObstacleError("obstacle", f"{name}.{key} is given twice in {spec!r}", spec)
            kwargs[key] = _convert(cls, fields[key], val)
    missing = [k for k, f in fields.items()
               if f.default is MISSING and f.default_factory is MISSING and k not in kwargs]
    if missing:
        raise ObstacleError("obstacle", f"{name} needs {', '.join(missing)}: e.g. "
                            f"{name}:0.15 or {name}:{missing[0]}=0.15", spec)
    return cls(**kwargs)


# ====================================================================== helpers

def settle(model: mujoco.MjModel, data: mujoco.MjData, seconds: float = 1.0) -> float:
    """Step ``seconds`` of simulated time (free pieces come to rest), then ``mj_forward``
    so positions are current. Returns ``data.time``."""
    if not (math.isfinite(seconds) and seconds >= 0):
        raise ValueError(f"seconds must be >= 0, got {seconds!r}")
    n = int(round(seconds / model.opt.timestep))
    if n:
        mujoco.mj_step(model, data, nstep=n)
    mujoco.mj_forward(model, data)
    return float(data.time)


def _geom_aabb(model, data, gid: int) -> tuple[np.ndarray, np.ndarray]:
    R = data.geom_xmat[gid].reshape(3, 3)
    p = data.geom_xpos[gid]
    s = model.geom_size[gid]
    t = model.geom_type[gid]
    if t == mujoco.mjtGeom.mjGEOM_CYLINDER or t == mujoco.mjtGeom.mjGEOM_CAPSULE:
        a = R[:, 2]
        r, h = s[0], s[1]
        half = r * np.sqrt(np.clip(1.0 - a * a, 0.0, 1.0)) + h * np.abs(a)
        if t == mujoco.mjtGeom.mjGEOM_CAPSULE:
            half = r + h * np.abs(a)
    elif t == mujoco.mjtGeom.mjGEOM_SPHERE:
        half = np.full(3, s[0])
    elif t == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        half = np.sqrt((R * s[None, :]) ** 2 @ np.ones(3))
    else:  # box and anything else: the geom's own local AABB, rotated
        c, hl = model.geom_aabb[gid, :3], model.geom_aabb[gid, 3:]
        p = p + R @ c
        half = np.abs(R) @ hl
    return p - half, p + half


def obstacle_bounds(model: mujoco.MjModel, data: mujoco.MjData,
                    info: ObstacleInfo) -> tuple[np.ndarray, np.ndarray]:
    """World axis-aligned bounds ``(lo, hi)`` (xyz) of the obstacle's geoms in the current
    state (call after ``mj_forward``); ``hi[2]`` is the obstacle's current top."""
    los, his = [], []
    for n in info.geoms:
        gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n)
        if gid < 0:
            raise ObstacleError("obstacle", f"geom {n!r} is not in this model")
        lo, hi = _geom_aabb(model, data, gid)
        los.append(lo)
        his.append(hi)
    return np.min(los, axis=0), np.max(his, axis=0)
