"""Designs to and from TOML (and plain dicts).

A design file has top-level ``name``, ``n_segments``, ``stall_torque``, ``mu`` and
``belly_clearance`` and the tables ``[body]``, ``[head]``, ``[legs]``, ``[antenna]``,
``[masses]`` and optionally ``[limits]`` (pairs ``[lower, upper]`` in rad) and ``[gait]``.
Every field is required unless the file names a preset to start from with
``base = "paper"``; then it lists only what differs. Unknown keys are errors.
"""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path
from typing import Any

import tomli_w

from .design import (AntennaGeometry, BodyGeometry, HeadGeometry, JointLimits, LegGeometry,
                     MassDistribution, RobotDesign)
from .errors import DesignError, DesignFileError
from .gait import GaitParameters

__all__ = ["load_design", "load_design_and_gait", "save_design", "design_from_dict", "design_to_dict",
           "load_gait", "gait_from_dict", "with_overrides"]

_PARTS = {"body": BodyGeometry, "head": HeadGeometry, "legs": LegGeometry,
          "antenna": AntennaGeometry, "masses": MassDistribution, "limits": JointLimits}
_TOP = ("name", "n_segments", "stall_torque", "mu", "belly_clearance")
_OPTIONAL_PARTS = {"limits"}


def _fields(cls) -> list[dataclasses.Field]:
    return [f for f in dataclasses.fields(cls)]


def _required(f: dataclasses.Field) -> bool:
    return f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING


def design_to_dict(design: RobotDesign) -> dict[str, Any]:
    """Plain-dict form of ``design`` (the TOML layout)."""
    out: dict[str, Any] = {k: getattr(design, k) for k in _TOP}
    for part in _PARTS:
        values = dataclasses.asdict(getattr(design, part))
        out[part] = {k: list(v) if isinstance(v, tuple) else v for k, v in values.items()}
    return out


def _part_from_dict(part: str, cls, given: Any, base: Any | None):
    if not isinstance(given, dict):
        raise DesignError(part, f"must be a table, got {type(given).__name__}", given)
    names = {f.name for f in _fields(cls)}
    unknown = sorted(set(given) - names)
    if unknown:
        raise DesignError(f"{part}.{unknown[0]}", f"is not a known field of [{part}] "
                          f"(known: {', '.join(sorted(names))})", given[unknown[0]])
    kwargs = {}
    for f in _fields(cls):
        if f.name in given:
            value = given[f.name]
            kwargs[f.name] = tuple(value) if isinstance(value, list) else value
        elif base is not None:
            kwargs[f.name] = getattr(base, f.name)
        elif _required(f):
            raise DesignError(f"{part}.{f.name}", "is a missing required field", None)
    return cls(**kwargs)


def design_from_dict(data: dict[str, Any]) -> RobotDesign:
    """Build and validate a design from its dict form (see module docs)."""
    if not isinstance(data, dict):
        raise DesignError("design", f"must be a table, got {type(data).__name__}", data)
    data = dict(data)
    data.pop("gait", None)
    base = None
    if "base" in data:
        from .presets import PRESETS
        name = data.pop("base")
        if not isinstance(name, str) or name not in PRESETS:
            raise DesignError("base", f"must name a built-in preset ({', '.join(sorted(PRESETS))}), "
                              f"got {name!r}", name)
        base = PRESETS[name]
    allowed = set(_TOP) | set(_PARTS)
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise DesignError(unknown[0], f"is not a known field (known: {', '.join(sorted(allowed))}, "
                          f"base, gait)", data[unknown[0]])
    kwargs: dict[str, Any] = {}
    for part, cls in _PARTS.items():
        if part in data:
            kwargs[part] = _part_from_dict(part, cls, data[part], getattr(base, part, None))
        elif base is not None:
            kwargs[part] = getattr(base, part)
        elif part not in _OPTIONAL_PARTS:
            raise DesignError(part, f"is a missing required table [{part}]", None)
    for key in _TOP:
        if key in data:
            kwargs[key] = data[key]
        elif base is not None:
            kwargs[key] = getattr(base, key)
        elif key != "name":
            raise DesignError(key, "is a missing required field", None)
    return RobotDesign(**kwargs)


def gait_from_dict(data: dict[str, Any]) -> GaitParameters:
    if not isinstance(data, dict):
        raise DesignError("gait", f"must be a table, got {type(data).__name__}", data)
    names = {f.name for f in dataclasses.fields(GaitParameters)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise DesignError(f"gait.{unknown[0]}", f"is not a known field of [gait] "
                          f"(known: {', '.join(sorted(names))})", data[unknown[0]])
    return GaitParameters(**data)


def _read_toml(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    try:
        text = path.read_bytes()
    except FileNotFoundError:
        raise DesignFileError(path, "no such file") from None
    except IsADirectoryError:
        raise DesignFileError(path, "is a directory, not a design file") from None
    except OSError as exc:
        raise DesignFileError(path, f"cannot read: {exc.strerror}") from None
    try:
        return tomllib.loads(text.decode("utf-8"))
    except UnicodeDecodeError:
        raise DesignFileError(path, "is not UTF-8 text") from None
    except tomllib.TOMLDecodeError as exc:
        if text.lstrip().startswith(b"{"):
            raise DesignFileError(path, "looks like JSON; design files are TOML (`climbcap design "
                                        "show` without --json writes one)") from None
        raise DesignFileError(path, f"TOML syntax error: {exc}") from None


def load_design(path: str | Path) -> RobotDesign:
    """Read and validate a design file; errors name the file and the field."""
    data = _read_toml(path)
    try:
        return design_from_dict(data)
    except DesignError as exc:
        raise DesignFileError(path, str(exc)) from exc
    except TypeError as exc:  # pragma: no cover - every field is checked above
        raise DesignFileError(path, str(exc)) from exc


def load_gait(path: str | Path) -> GaitParameters | None:
    """The ``[gait]`` table of a design file, or None when it has none."""
    data = _read_toml(path)
    if "gait" not in data:
        return None
    try:
        return gait_from_dict(data["gait"])
    except DesignError as exc:
        raise DesignFileError(path, str(exc)) from exc


def load_design_and_gait(path: str | Path) -> tuple[RobotDesign, GaitParameters]:
    """A design file's design and its ``[gait]`` (the paper's gait if it has none),
    checked together: every gait amplitude within the design's joint limits
    (:func:`climbcap.gait.check_gait_fits`). Errors name the file and the field."""
    from .gait import PAPER_GAIT, check_gait_fits
    design = load_design(path)
    gait = load_gait(path) or PAPER_GAIT
    try:
        check_gait_fits(gait, design.limits)
    except DesignError as exc:
        raise DesignFileError(path, str(exc)) from exc
    return design, gait


def save_design(design: RobotDesign, path: str | Path, gait: GaitParameters | None = None) -> Path:
    """Write ``design`` (and optionally a ``[gait]`` table) as TOML; returns the path."""
    data = design_to_dict(design)
    if gait is not None:
        data["gait"] = dataclasses.asdict(gait)
    path = Path(path)
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    return path


def with_overrides(design: RobotDesign, overrides: dict[str, Any]) -> RobotDesign:
    """Copy of ``design`` with dotted-name overrides, e.g. ``{"legs.length": 0.09}``."""
    data = design_to_dict(design)
    for key, value in overrides.items():
        part, _, name = key.rpartition(".")
        if part and part not in _PARTS:
            raise DesignError(key, f"does not name a design table (known: {', '.join(_PARTS)})", value)
        target = data[part] if part else data
        if name not in target:
            raise DesignError(key, "is not a known field", value)
        target[name] = value
    return design_from_dict(data)


