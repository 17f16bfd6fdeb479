"""Sweep specifications and the plan of trials they expand to.

A spec is a TOML file (:func:`load_spec`) or a dict (:func:`spec_from_dict`)::

    name = "box heights"                # optional; default: the file's name
    design = "paper"                    # built-in preset, or a design TOML (relative to the spec)
    scenario = "box"                    # obstacle spec string (sim/obstacles.py); "none": flat ground
    rng = 0                             # seed of the per-trial draws of distribution axes
    trials = 5                          # trials per grid point: seeds 0 .. 4 (or axes.seed)

    [axes]
    height = [0.05, 0.10, 0.15]         # a list: one dimension of the grid
    controller = ["feedback", "open-loop"]
    seed = "range(5)"                   # seeds 0 .. 4 (or a list of integers)
    cycles = 14                         # one value: a constant
    mu = "uniform(0.45,0.55)"           # a distribution: drawn once per trial
    "legs.length" = [0.07, 0.08]        # design fields by dotted path

    [settings]                          # MuJoCo settings (sim.mjcf.SimSettings), constants
    timestep = 0.002

    [bound]                             # the report's probabilistic bound (optional)
    mu = "uniform(0.45,0.55)"           # design fields: distributions (or constants)
    samples = 500
    rng = 0

Axes. ``height`` sets the obstacle's height field (box, cylinders: ``height``; pile:
``max_height``); ``controller`` takes :data:`controller.CONTROLLER_NAMES`; ``seed`` (the
trial's rng: obstacle draws, start, sensor noise), ``cycles``, ``start_offset``, ``yaw``,
``control_rate`` and any other scalar field of :class:`sim.trial.TrialConfig`; every
field of :class:`climbcap.gait.GaitParameters` (``vertical_amplitude``, ``duty_factor``,
...; ``gait.`` prefix optional); design fields by dotted path (``mu``, ``stall_torque``,
``legs.length``, ``body.segment_pitch``, ...; ``design.`` prefix optional); MuJoCo
settings as ``settings.<field>``. Values: a list (a grid dimension), one value (a
constant), or for real-valued axes a distribution in :mod:`sim.distributions` text form
(``uniform(a,b)``, ``normal(m,s[,lo,hi])``, ``choice(a,b,...)``), drawn once per trial
from a generator seeded by the trial's grid point and ``rng``, so a rerun (or a sweep
with more grid points) draws the same values for the same point.

The plan is the product of the list axes, in spec order; each trial gets its draws and
its full configuration (:mod:`sim.sweep.keys`), whose hash is the trial's key.

Checked before any trial starts (:class:`SweepSpecError`, naming the field): the layout
(unknown keys and axes, empty or duplicate values, wrong types), the scenario, the
controller names, the ranges of the axes the sweep applies itself (height, cycles,
control rate > 0, seed an integer >= 0, start offset beyond the 5 cm gap) and the base
design. Values of design, gait and settings fields are checked by those classes when a
trial is built: a trial they reject is recorded as an ``error`` and the sweep goes on
(:attr:`PlannedTrial.problem` says so beforehand); a spec none of whose trials is valid
is a :class:`SweepSpecError`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from climbcap.errors import ClimbcapError

__all__ = ["SweepSpecError", "Axis", "BoundSpec", "SweepSpec", "PlannedTrial", "Plan",
           "load_spec", "load_base_design", "spec_from_dict", "SIM_AXES"]

TOP_KEYS = ("name", "design", "scenario", "rng", "trials", "axes", "settings", "bound")
_OBJECT_FIELDS = ("design", "obstacle", "gait", "settings")
SIM_AXES = {
    "height": "obstacle height, m (> 0): the scenario's height field",
    "controller": "controller name",
    "seed": "the trial's random seed (integer >= 0)",
    "cycles": "gait cycles to run (> 0)",
    "start_offset": "extra distance to the obstacle, m (> -0.05: beyond the 5 cm gap)",
    "yaw": "initial heading, rad",
    "control_rate": "controller rate, Hz (> 0)",
}
_POSITIVE = ("height", "cycles", "control_rate")
_RANGE = re.compile(r"^\s*range\(\s*(\d+)\s*(?:,\s*(\d+)\s*)?\)\s*$")


class SweepSpecError(ClimbcapError, ValueError):
    """A sweep spec is malformed. ``field`` is the dotted name (``"axes.height"``,
    ``"scenario"``, ``"design"``); ``path`` the spec file, if any."""

    def __init__(self, field: str, message: str, path: object = None):
        self.field = field
        self.path = path
        self.message = message
        prefix = f"{path}: " if path is not None else ""
        text = message if field == "spec" and path is not None else f"{field} {message}"
        super().__init__(f"{prefix}{text}")


# ---------------------------------------------------------------- axes
@dataclass(frozen=True)
class Axis:
    """One swept parameter. ``target`` is ``"trial"`` (TrialConfig and ``height``),
    ``"design"``, ``"gait"`` or ``"settings"``; ``field`` the name inside it (a dotted
    path for the design); ``kind`` float, int, bool or str. Exactly one of ``values``
    (the grid values, a tuple) and ``distribution`` is set."""

    name: str
    target: str
    field: str
    kind: str
    values: tuple | None = None
    distribution: Any = None

    @property
    def drawn(self) -> bool:
        return self.distribution is not None

    def describe(self) -> str:
        if self.drawn:
            return f"{self.name} ~ {self.distribution.to_spec()}"
        if len(self.values) == 1:
            return f"{self.name} = {self.values[0]!r}"
        return f"{self.name} x {len(self.values)}"

    def as_dict(self) -> dict:
        return {"name": self.name, "target": self.target, "field": self.field, "kind": self.kind,
                "values": None if self.values is None else list(self.values),
                "distribution": None if self.distribution is None else self.distribution.to_spec()}


def _kind_of(annotation, default=dataclasses.MISSING) -> str | None:
    text = annotation if isinstance(annotation, str) else getattr(annotation, "__name__", str(annotation))
    text = text.replace(" ", "")
    if text in ("float", "int", "bool", "str"):
        return text
    if default is not dataclasses.MISSING and isinstance(default, (bool, int, float, str)):
        return type(default).__name__
    return None


def _default(f: dataclasses.Field):
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return dataclasses.MISSING


def _design_fields() -> dict[str, str]:
    """Dotted design path -> kind, for every scalar field of RobotDesign and its parts."""
    from climbcap.design import RobotDesign
    out = {}
    for f in dataclasses.fields(RobotDesign):
        if f.name == "name":
            continue
        kind = _kind_of(f.type)
        if kind is not None:
            out[f.name] = kind
            continue
        cls = _part_class(f.name)
        if cls is None:
            continue
        for g in dataclasses.fields(cls):
            k = _kind_of(g.type)
            if k in ("float", "int"):
                out[f"{f.name}.{g.name}"] = k
    return out


def _part_class(name: str):
    from climbcap import design as d
    return {"body": d.BodyGeometry, "head": d.HeadGeometry, "legs": d.LegGeometry,
            "antenna": d.AntennaGeometry, "masses": d.MassDistribution,
            "limits": d.JointLimits}.get(name)


def _gait_fields() -> dict[str, str]:
    from climbcap.gait import GaitParameters
    return {f.name: _kind_of(f.type, f.default) for f in dataclasses.fields(GaitParameters)}


def _settings_fields() -> dict[str, str]:
    from sim.mjcf import SimSettings
    return {f.name: _kind_of(f.type, _default(f)) for f in dataclasses.fields(SimSettings)}


def _trial_fields() -> dict[str, tuple[str, object]]:
    """Scalar TrialConfig fields (other than the design, obstacle, gait, settings) ->
    (kind, default)."""
    from sim.trial import TrialConfig
    out = {}
    for f in dataclasses.fields(TrialConfig):
        if f.name in _OBJECT_FIELDS:
            continue
        default = _default(f)
        if default is dataclasses.MISSING or not (default is None or isinstance(default, (bool, int, float, str))):
            continue
        kind = _kind_of(f.type, default) or "float"
        out[f.name] = (kind, default)
    return out


def _resolve_axis_name(name: str, where: str) -> tuple[str, str, str, str]:
    """(canonical name, target, field, kind) of an axis name, or SweepSpecError."""
    trial = _trial_fields()
    if name == "height":
        return "height", "trial", "height", "float"
    if name in trial:
        kind = trial[name][0]
        if name in ("cycles", "start_offset", "yaw", "control_rate"):
            kind = "float"
        return name, "trial", name, kind
    if name.startswith("settings."):
        sub = name.split(".", 1)[1]
        fields = _settings_fields()
        if sub not in fields:
            raise SweepSpecError(where, f"is not a MuJoCo setting (sim.mjcf.SimSettings fields: "
                                 f"{', '.join(fields)})")
        if fields[sub] is None:
            raise SweepSpecError(where, "is not a scalar setting and cannot be swept")
        return name, "settings", sub, fields[sub]
    gait = _gait_fields()
    design = _design_fields()
    bare = name
    for prefix in ("gait.", "design."):
        if name.startswith(prefix):
            bare = name[len(prefix):]
            if prefix == "gait." and bare not in gait:
                raise SweepSpecError(where, f"is not a gait field (known: {', '.join(gait)})")
            if prefix == "design." and bare not in design:
                break
    if bare in gait and not name.startswith("design."):
        return bare, "gait", bare, gait[bare]
    if bare in design:
        return bare, "design", bare, design[bare]
    part = bare.split(".")[0]
    if part == "limits" or bare == "limits":
        raise SweepSpecError(where, "names a joint limit, a [lower, upper] pair: only scalar "
                             "design fields can be swept")
    if part in ("body", "head", "legs", "antenna", "masses") and "." in bare:
        cls = _part_class(part)
        known = ", ".join(f"{part}.{f.name}" for f in dataclasses.fields(cls))
        raise SweepSpecError(where, f"is not a design field (the [{part}] fields: {known})")
    known = ", ".join([*SIM_AXES, *[n for n in trial if n not in SIM_AXES], "<gait field>",
                       "<design path, e.g. legs.length>", "settings.<field>"])
    raise SweepSpecError(where, f"is not a known axis (known: {known})")


def _scalar(where: str, kind: str, value, *, item: int | None = None):
    at = where if item is None else f"{where}[{item}]"
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SweepSpecError(at, f"must be a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise SweepSpecError(at, f"must be finite, got {value!r}")
        return value
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise SweepSpecError(at, f"must be an integer, got {value!r}")
        return int(value)
    if kind == "bool":
        if not isinstance(value, bool):
            raise SweepSpecError(at, f"must be true or false, got {value!r}")
        return value
    if not isinstance(value, str) or not value.strip():
        raise SweepSpecError(at, f"must be a non-empty string, got {value!r}")
    return value.strip()


def _parse_axis(raw_name, raw, names_seen: set) -> Axis:
    if not isinstance(raw_name, str) or not raw_name.strip():
        raise SweepSpecError("axes", f"has an empty axis name {raw_name!r}")
    where = f"axes.{raw_name}"
    name, target, fname, kind = _resolve_axis_name(raw_name.strip(), where)
    if name in names_seen:
        raise SweepSpecError(where, f"is given twice (as {name})")
    names_seen.add(name)
    from sim.distributions import Distribution, parse_value
    values = distribution = None
    if isinstance(raw, list):
        if not raw:
            raise SweepSpecError(where, "has no values (an empty list)")
        vals = [_scalar(where, kind, v, item=i) for i, v in enumerate(raw)]
        for i, v in enumerate(vals):
            if v in vals[:i]:
                raise SweepSpecError(where, f"lists {v!r} twice")
        values = tuple(vals)
    elif isinstance(raw, dict):
        raise SweepSpecError(where, "must be a value, a list of values or a distribution string, "
                             "got a table")
    elif isinstance(raw, str) and name == "seed":
        m = _RANGE.match(raw)
        if m is None:
            raise SweepSpecError(where, f"must be an integer, a list of integers or 'range(N)' / "
                                 f"'range(A,B)', got {raw!r}")
        a, b = (0, int(m.group(1))) if m.group(2) is None else (int(m.group(1)), int(m.group(2)))
        if b <= a:
            raise SweepSpecError(where, f"{raw!r} is empty (no seeds)")
        values = tuple(range(a, b))
    elif isinstance(raw, str) and kind == "float":
        try:
            parsed = parse_value(raw)
        except ValueError as exc:
            raise SweepSpecError(where, f"cannot be read from {raw!r}: {exc}") from None
        if isinstance(parsed, Distribution):
            distribution = parsed
        else:
            values = (float(parsed),)
    elif isinstance(raw, str) and kind != "str":
        raise SweepSpecError(where, f"is a{'n' if kind == 'int' else ''} {kind} axis: it takes "
                             f"{'integers' if kind == 'int' else 'true/false'}, not a distribution "
                             f"or text, got {raw!r}")
    else:
        values = (_scalar(where, kind, raw),)
    axis = Axis(name, target, fname, kind, values, distribution)
    _check_axis_range(axis, where)
    return axis


def _flatten(table: dict, prefix: str = "") -> dict:
    """TOML's unquoted dotted keys (``legs.length = [...]`` is ``{"legs": {"length": [...]}}``)
    back to dotted names; a table under a name that is an axis itself stays (and is refused)."""
    out = {}
    for k, v in table.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict) and name not in SIM_AXES and name not in ("samples", "rng"):
            out.update(_flatten(v, f"{name}."))
        else:
            out[name] = v
    return out


def _check_axis_range(axis: Axis, where: str) -> None:
    name = axis.name
    if name == "controller":
        from controller import CONTROLLER_NAMES
        for v in axis.values:
            if v not in CONTROLLER_NAMES:
                raise SweepSpecError(where, f"must be one of {', '.join(CONTROLLER_NAMES)}, got {v!r}")
    if name == "seed":
        for v in axis.values:
            if v < 0:
                raise SweepSpecError(where, f"must be an integer >= 0, got {v!r}")
    if name in _POSITIVE:
        if axis.drawn:
            lo, _ = axis.distribution.support()
            if not lo > 0:
                raise SweepSpecError(where, f"must be > 0, and {axis.distribution.to_spec()} can draw "
                                     f"values <= 0 (clip it, e.g. normal(m,s,LOW,none) with LOW > 0)")
        else:
            for v in axis.values:
                if not v > 0:
                    raise SweepSpecError(where, f"must be > 0, got {v!r}")


# ---------------------------------------------------------------- the spec
@dataclass(frozen=True)
class BoundSpec:
    """The report's probabilistic bound: design field -> distribution (or constant)."""

    distributions: dict
    samples: int = 200
    rng: int = 0

    def as_dict(self) -> dict:
        from sim.distributions import format_value
        return {"distributions": {k: format_value(v) for k, v in self.distributions.items()},
                "samples": self.samples, "rng": self.rng}


@dataclass(frozen=True)
class PlannedTrial:
    """One trial of a plan: its key, full configuration (a JSON-ready dict), the grid
    values and draws that made it, and ``problem`` (``(field, message)``) when its
    design, gait, settings or obstacle are invalid (it will be recorded as an error)."""

    key: str
    config: dict
    grid: dict
    draws: dict
    problem: tuple | None = None

    @property
    def values(self) -> dict:
        return {**self.grid, **self.draws}


@dataclass(frozen=True)
class Plan:
    spec: "SweepSpec"
    trials: tuple
    versions: dict
    duplicates: int = 0
    """Grid points whose configuration equals an earlier one's (left out)."""

    def __len__(self) -> int:
        return len(self.trials)

    def __iter__(self):
        return iter(self.trials)

    @property
    def keys(self) -> list[str]:
        return [t.key for t in self.trials]

    @property
    def problems(self) -> list[PlannedTrial]:
        return [t for t in self.trials if t.problem]

    def describe(self) -> str:
        grid = [a for a in self.spec.axes if not a.drawn and len(a.values) > 1]
        dims = " x ".join(f"{a.name} {len(a.values)}" for a in grid) or "a single point"
        text = f"{len(self)} trial{'s' if len(self) != 1 else ''} ({dims})"
        drawn = [a.describe() for a in self.spec.axes if a.drawn]
        if drawn:
            text += "; drawn per trial: " + ", ".join(drawn)
        if self.duplicates:
            text += f"; {self.duplicates} duplicate grid point{'s' if self.duplicates != 1 else ''} left out"
        return text


@dataclass(frozen=True)
class SweepSpec:
    """A parsed, checked sweep spec (see module docs). :meth:`plan` expands it."""

    name: str
    design: Any
    """The base :class:`climbcap.design.RobotDesign`."""
    design_source: str
    gait: Any
    """The base :class:`climbcap.gait.GaitParameters` (the design file's [gait], or the paper's)."""
    scenario: str | None
    """The obstacle spec string as given, or None for flat ground."""
    axes: tuple
    settings: dict = field(default_factory=dict)
    rng: int = 0
    bound: BoundSpec | None = None
    path: Path | None = None

    def axis(self, name: str) -> Axis | None:
        return next((a for a in self.axes if a.name == name), None)

    def as_dict(self) -> dict:
        """JSON-ready description (stored with every run in the results database)."""
        from climbcap.design_io import design_to_dict
        return {"name": self.name, "design_source": self.design_source,
                "design": design_to_dict(self.design), "gait": dataclasses.asdict(self.gait),
                "scenario": self.scenario, "axes": [a.as_dict() for a in self.axes],
                "settings": dict(self.settings), "rng": self.rng,
                "bound": None if self.bound is None else self.bound.as_dict(),
                "path": None if self.path is None else str(self.path)}

    # ------------------------------------------------------------ expansion
    def plan(self) -> Plan:
        """Every trial, in grid order (list axes in spec order), with its draws and key.
        Raises :class:`SweepSpecError` when no trial is valid."""
        import numpy as np

        from .keys import current_versions, normalized, trial_key
        versions = current_versions()
        grid_axes = [a for a in self.axes if not a.drawn]
        drawn = sorted((a for a in self.axes if a.drawn), key=lambda a: a.name)
        defaults = {k: v for k, (_, v) in _trial_fields().items()}
        trials, seen, duplicates = [], set(), 0
        for combo in itertools.product(*(a.values for a in grid_axes)):
            grid = {a.name: v for a, v in zip(grid_axes, combo)}
            draws = {}
            if drawn:
                g = np.random.default_rng(_draw_seed(grid, self.rng))
                for a in drawn:
                    draws[a.name] = float(a.distribution.sample(g))
            config, problem = self._config({**grid, **draws}, defaults)
            config = normalized(config)
            key = trial_key(config, versions)
            if key in seen:
                duplicates += 1
                continue
            seen.add(key)
            trials.append(PlannedTrial(key, config, grid, draws, problem))
        if trials and all(t.problem for t in trials):
            where, message = trials[0].problem
            raise SweepSpecError(where, f"gives no valid trial: {message}", self.path)
        return Plan(self, tuple(trials), versions, duplicates)

    def _config(self, values: dict, defaults: dict) -> tuple[dict, tuple | None]:
        problem = None
        by_target: dict[str, dict] = {"trial": {}, "design": {}, "gait": {}, "settings": {}}
        for a in self.axes:
            by_target[a.target][a.field] = values[a.name]
        design, p = _apply_design(self.design, by_target["design"])
        problem = problem or p
        gait, p = _apply_gait(self.gait, by_target["gait"])
        problem = problem or p
        settings, p = _build_settings({**self.settings, **by_target["settings"]})
        problem = problem or p
        trial = dict(defaults)
        trial.update({k: v for k, v in by_target["trial"].items() if k != "height"})
        obstacle, p = _obstacle_for(self.scenario, by_target["trial"].get("height"))
        problem = problem or p
        return {"design": design, "gait": gait, "obstacle": obstacle, "settings": settings, **trial}, problem


def _draw_seed(grid: dict, rng: int) -> int:
    from .keys import canonical_json
    digest = hashlib.sha256(canonical_json({"grid": grid, "rng": rng}).encode("ascii")).digest()
    return int.from_bytes(digest[:8], "little")


def _apply_design(base, changes: dict) -> tuple[dict, tuple | None]:
    from climbcap.errors import DesignError
    if not changes:
        return dataclasses.asdict(base), None
    try:
        design = base.replace(**{k.replace(".", "__"): v for k, v in changes.items()})
        return dataclasses.asdict(design), None
    except DesignError as exc:
        raw = dataclasses.asdict(base)
        for path, v in changes.items():
            part, _, name = path.rpartition(".")
            (raw[part] if part else raw)[name] = v
        where = f"axes.{exc.field}" if exc.field in changes else "design"
        return raw, (where, str(exc))


def _apply_gait(base, changes: dict) -> tuple[dict, tuple | None]:
    from climbcap.errors import DesignError
    try:
        return dataclasses.asdict(base.replace(**changes)), None
    except DesignError as exc:
        raw = {**dataclasses.asdict(base), **changes}
        name = exc.field.split(".", 1)[-1]
        return raw, (f"axes.{name}" if name in changes else "gait", str(exc))


def _build_settings(overrides: dict) -> tuple[dict, tuple | None]:
    from sim.mjcf import SimSettings
    try:
        return dataclasses.asdict(SimSettings(**overrides)), None
    except (ValueError, TypeError) as exc:
        raw = {f.name: _default(f) for f in dataclasses.fields(SimSettings)}
        raw.update(overrides)
        return raw, ("settings", str(exc))


def _obstacle_text(scenario: str, height: float | None) -> str:
    if height is None:
        return scenario
    from sim.cli import HEIGHT_FIELDS
    name, sep, rest = scenario.partition(":")
    extra = f"{HEIGHT_FIELDS[name.strip().lower()]}={float(height)!r}"
    return f"{name}:{rest},{extra}" if sep and rest.strip() else f"{name}:{extra}"


def _obstacle_for(scenario: str | None, height) -> tuple[str | None, tuple | None]:
    """(canonical obstacle spec string, problem) for one trial."""
    if scenario is None:
        return None, None
    from sim.obstacles import ObstacleError, parse_obstacle
    text = _obstacle_text(scenario, height)
    try:
        return parse_obstacle(text).to_spec(), None
    except ObstacleError as exc:
        return text, ("axes.height" if height is not None else "scenario", str(exc))


# ---------------------------------------------------------------- reading
def load_base_design(value, base_dir: Path | None = None, path=None):
    """The base design, gait and source of a spec's ``design`` entry (a preset name, a
    design file, or None for the paper's robot); :class:`SweepSpecError` names the entry
    if it is neither. ``base_dir`` resolves a relative file; ``path`` is the spec file."""
    from climbcap.design_io import load_design_and_gait
    from climbcap.errors import DesignFileError
    from climbcap.gait import PAPER_GAIT
    from climbcap.presets import PRESETS, preset
    if value is None:
        return preset("paper"), PAPER_GAIT, "paper"
    if not isinstance(value, str) or not value.strip():
        raise SweepSpecError("design", f"must be a preset name or a design file path, got {value!r}", path)
    value = value.strip()
    file = Path(value).expanduser()
    if not file.is_absolute() and base_dir is not None:
        file = base_dir / file
    if value in PRESETS and not file.exists():
        return preset(value), PAPER_GAIT, value
    if not file.exists():
        raise SweepSpecError("design", f"{value!r} is neither a built-in preset ({', '.join(sorted(PRESETS))}) "
                             f"nor a design file (no {file})", path)
    try:
        return (*load_design_and_gait(file), str(file))
    except DesignFileError as exc:
        raise SweepSpecError("design", f"is invalid: {exc}", path) from None


def _check_scenario(value, path) -> str | None:
    if value is None:
        raise SweepSpecError("scenario", "is missing: give an obstacle spec string (e.g. 'box', "
                             "'box:0.15', 'cylinders:height=0.25', 'two-boxes') or 'none' for flat ground",
                             path)
    if not isinstance(value, str) or not value.strip():
        raise SweepSpecError("scenario", f"must be an obstacle spec string or 'none', got {value!r}", path)
    from sim.obstacles import ObstacleError, obstacle_kind
    try:
        kind = obstacle_kind(value, "scenario")
    except ObstacleError as exc:
        raise SweepSpecError("scenario", exc.message, path) from None
    return None if kind is None else value.strip()


def _probe_heights(axis: Axis) -> list[float]:
    if not axis.drawn:
        return list(axis.values)
    lo, hi = axis.distribution.support()
    mean = getattr(axis.distribution, "mean", None)
    probes = [v for v in (mean, (lo + hi) / 2 if math.isfinite(lo + hi) else None, lo, hi)
              if v is not None and math.isfinite(v) and v > 0]
    return probes or [0.1]


def _check_obstacle(scenario: str | None, height_axis: Axis | None, path) -> None:
    from sim.cli import HEIGHT_FIELDS
    if scenario is None:
        if height_axis is not None:
            raise SweepSpecError("axes.height", "needs an obstacle, but the scenario is flat ground "
                                 "(none)", path)
        return
    kind = scenario.partition(":")[0].strip().lower()
    if height_axis is None:
        _, problem = _obstacle_for(scenario, None)
        if problem:
            raise SweepSpecError("scenario", f"{scenario!r}: {problem[1]}", path)
        return
    if kind not in HEIGHT_FIELDS:
        from sim.obstacles import OBSTACLES
        raise SweepSpecError("axes.height", f"cannot be swept: {kind} has no single height parameter "
                             f"(its parameters: {', '.join(OBSTACLES[kind].parameters())}); set them in "
                             f"the scenario string, e.g. \"{kind}:{OBSTACLES[kind].parameters()[0]}=...\"", path)
    problems = [_obstacle_for(scenario, h)[1] for h in _probe_heights(height_axis)]
    if all(problems):
        raise SweepSpecError("scenario", f"{scenario!r} with the height axis: {problems[0][1]}", path)


def _check_start_offset(scenario, axis: Axis | None, path) -> None:
    if axis is None or scenario is None:
        return
    from sim.trial import START_GAP
    lows = [axis.distribution.support()[0]] if axis.drawn else list(axis.values)
    for v in lows:
        if not v > -START_GAP:
            raise SweepSpecError("axes.start_offset", f"must be > {-START_GAP:g} m (the antenna tip "
                                 f"would start at or inside the obstacle's near face), got "
                                 f"{axis.distribution.to_spec() if axis.drawn else repr(v)}", path)


def _check_settings(raw, path) -> dict:
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise SweepSpecError("settings", f"must be a table of MuJoCo settings, got {raw!r}", path)
    fields = _settings_fields()
    out = {}
    for k, v in raw.items():
        where = f"settings.{k}"
        if k not in fields:
            raise SweepSpecError(where, f"is not a MuJoCo setting (sim.mjcf.SimSettings fields: "
                                 f"{', '.join(fields)})", path)
        if fields[k] is None:
            raise SweepSpecError(where, "is not a scalar setting", path)
        try:
            out[k] = _scalar(where, fields[k], v)
        except SweepSpecError as exc:
            raise SweepSpecError(exc.field, exc.message, path) from None
    return out


def _check_bound(raw, path) -> BoundSpec | None:
    if raw is None:
        return None
    if not isinstance(raw, dict):
        raise SweepSpecError("bound", f"must be a table (design field = distribution, samples, rng), "
                             f"got {raw!r}", path)
    from sim.distributions import parse_value
    design = _design_fields()
    samples, rng, dists = 200, 0, {}
    for k, v in _flatten(raw).items():
        where = f"bound.{k}"
        if k == "samples":
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise SweepSpecError(where, f"must be an integer >= 1, got {v!r}", path)
            samples = v
        elif k == "rng":
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise SweepSpecError(where, f"must be an integer >= 0, got {v!r}", path)
            rng = v
        else:
            name = k[len("design."):] if k.startswith("design.") else k
            if name not in design or design[name] != "float":
                raise SweepSpecError(where, "is not a real-valued design field (e.g. mu, legs.length, "
                                     "body.segment_pitch) nor samples/rng", path)
            if isinstance(v, str):
                try:
                    dists[name] = parse_value(v)
                except ValueError as exc:
                    raise SweepSpecError(where, f"cannot be read from {v!r}: {exc}", path) from None
            elif isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
                dists[name] = float(v)
            else:
                raise SweepSpecError(where, f"must be a distribution string or a number, got {v!r}", path)
    if not dists:
        raise SweepSpecError("bound", "names no design field to draw (e.g. mu = \"uniform(0.45,0.55)\")",
                             path)
    return BoundSpec(dists, samples, rng)


def spec_from_dict(data: dict, *, path: str | Path | None = None,
                   base_dir: str | Path | None = None) -> SweepSpec:
    """Parse and check a spec (see module docs); ``base_dir`` resolves a relative design
    path (default: the spec file's folder, or the current one)."""
    if path is not None:
        path = Path(path)
    if base_dir is None:
        base_dir = path.parent if path is not None else None
    base_dir = None if base_dir is None else Path(base_dir)
    if not isinstance(data, dict):
        raise SweepSpecError("spec", f"must be a table, got {type(data).__name__}", path)
    unknown = [k for k in data if k not in TOP_KEYS]
    if unknown:
        raise SweepSpecError(str(unknown[0]), f"is not a known spec key (known: {', '.join(TOP_KEYS)})", path)
    name = data.get("name", path.stem if path is not None else "sweep")
    if not isinstance(name, str) or not name.strip():
        raise SweepSpecError("name", f"must be a non-empty string, got {name!r}", path)
    rng = data.get("rng", 0)
    if isinstance(rng, bool) or not isinstance(rng, int) or rng < 0:
        raise SweepSpecError("rng", f"must be an integer >= 0, got {rng!r}", path)
    scenario = _check_scenario(data.get("scenario"), path)
    raw_axes = data.get("axes", {})
    if not isinstance(raw_axes, dict):
        raise SweepSpecError("axes", f"must be a table of axis = values, got {raw_axes!r}", path)
    axes, seen = [], set()
    for k, v in _flatten(raw_axes).items():
        try:
            axes.append(_parse_axis(k, v, seen))
        except SweepSpecError as exc:
            raise SweepSpecError(exc.field, exc.message, path) from None
    trials = data.get("trials")
    if trials is not None:
        if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
            raise SweepSpecError("trials", f"must be an integer >= 1 (seeds 0 .. trials-1 per grid point), "
                                 f"got {trials!r}", path)
        if "seed" in seen or any(a.name == "seed" for a in axes):
            raise SweepSpecError("trials", "and axes.seed both set the seeds; give one of them", path)
        axes.append(_parse_axis("seed", f"range({trials})", seen))
    axes = tuple(axes)
    by_name = {a.name: a for a in axes}
    settings = _check_settings(data.get("settings"), path)
    bound = _check_bound(data.get("bound"), path)
    design, gait, source = load_base_design(data.get("design"), base_dir, path)
    _check_obstacle(scenario, by_name.get("height"), path)
    _check_start_offset(scenario, by_name.get("start_offset"), path)
    return SweepSpec(name=name.strip(), design=design, design_source=source, gait=gait,
                     scenario=scenario, axes=axes, settings=settings, rng=rng, bound=bound, path=path)


def load_spec(path: str | Path) -> SweepSpec:
    """Read and check a spec TOML file; errors name the file and the field."""
    import tomllib
    path = Path(path)
    try:
        text = path.read_bytes()
    except FileNotFoundError:
        raise SweepSpecError("spec", "no such file", path) from None
    except IsADirectoryError:
        raise SweepSpecError("spec", "is a directory, not a sweep spec", path) from None
    except OSError as exc:
        raise SweepSpecError("spec", f"cannot be read: {exc.strerror}", path) from None
    try:
        data = tomllib.loads(text.decode("utf-8"))
    except UnicodeDecodeError:
        raise SweepSpecError("spec", "is not UTF-8 text", path) from None
    except tomllib.TOMLDecodeError as exc:
        raise SweepSpecError("spec", f"has a TOML syntax error: {exc}", path) from None
    return spec_from_dict(data, path=path)
