"""Recorded sensor frames on disk: the ``climbcap-frames`` JSON Lines format, version 1.

A recording is UTF-8 text, one JSON object per line (``.gz`` paths are read and written
gzip-compressed). Line 1 is the header::

    {"format": "climbcap-frames", "version": 1,
     "joint_names": ["body_yaw_1", ..., "antenna_pitch"], "n_segments": 6,
     "design": {...} | null, "gait": {...} | null, "source": "sim"}

* ``format`` (required) the string ``"climbcap-frames"``; ``version`` (required) the
  integer 1;
* ``joint_names`` (required) the joint vector order of every frame's ``q``; it must be
  :class:`controller.plant.JointLayout` order for ``n_segments`` (and for the design);
* ``n_segments`` (required) the number of body segments N;
* ``design`` (optional, may be null) the robot design as
  :func:`climbcap.design_io.design_to_dict` writes it (the TOML layout);
* ``gait`` (optional, may be null) the gait parameters (the ``[gait]`` table's fields);
* ``source`` (optional) where the frames came from: ``"sim"``, ``"hardware"``, ...

Every further line is one :class:`controller.plant.SensorFrame`::

    {"t": 0.01, "phase": 0.0209, "q": [...], "fsr": [0, 512], "cap": [3, 250, ...]}

``t`` time, s; ``phase`` gait phase, rad (not wrapped); ``q`` measured joint angles in
``joint_names`` order, rad; ``fsr`` the two raw antenna FSR counts (0..1023); ``cap`` one
raw MPR121 count per foot (0..1023), foot_1_left, foot_1_right, foot_2_left, ... Other
keys in a frame line are ignored, and so are other keys in the header and blank lines
after the header. Numbers may be JSON ints or floats (counts must be whole); the
non-standard ``NaN`` / ``Infinity`` tokens parse, and are then rejected as non-finite.

Frames are read with :meth:`SensorFrame.checked`: a malformed value raises
:class:`RecordingFrameError`, which is both a :class:`controller.plant.SensorError` and a
:class:`RecordingError`. Every other problem (missing file, a line that is not JSON, a
wrong format or version, joint names that do not match, a frame without a key) raises
:class:`RecordingError`. Both are :class:`climbcap.errors.ClimbcapError` (the CLI prints
one line and exits 2) and :class:`ValueError`, and their messages read
``PATH: line L: cause``.

Floats are written with ``repr`` precision, so a recording reads back exactly the frames
that were written. The file is written in time order as given; frames out of order are
kept (a controller holds its targets on them, see :mod:`controller.controllers`).
"""

from __future__ import annotations

import dataclasses
import gzip
import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Iterable, TextIO

from climbcap.design import MAX_SEGMENTS, JointLimits, RobotDesign
from climbcap.errors import ClimbcapError, DesignError
from climbcap.gait import GaitParameters

from .plant import JointLayout, SensorError, SensorFrame

__all__ = ["FORMAT", "VERSION", "Recording", "RecordingError", "RecordingFrameError",
           "write_frames", "read_frames", "layout_for"]

FORMAT = "climbcap-frames"
VERSION = 1
_FRAME_KEYS = ("t", "phase", "q", "fsr", "cap")
_HEADER_KEYS = ("format", "version", "joint_names", "n_segments")


class RecordingError(ClimbcapError, ValueError):
    """A recording is missing, unreadable or malformed; ``path`` and ``line`` (1-based,
    None for the whole file) say where."""

    def __init__(self, path: object, message: str, line: int | None = None):
        self.path = path
        self.line = line
        where = f"{path}: line {line}" if line is not None else f"{path}"
        super().__init__(f"{where}: {message}")


class RecordingFrameError(RecordingError, SensorError):
    """A frame line holds a bad value (non-finite angle, count out of range, wrong length)."""


@dataclass
class Recording:
    """A recording read back: the header fields, the layout the frames were checked
    against, the stored design (or None) and the frames."""

    path: Path | None
    format: str
    version: int
    joint_names: tuple[str, ...]
    n_segments: int
    source: str
    design: RobotDesign | None
    gait: GaitParameters | None
    layout: JointLayout
    frames: list[SensorFrame] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.frames)

    def __iter__(self):
        return iter(self.frames)


def layout_for(n_segments: int, design: RobotDesign | None = None) -> JointLayout:
    """The joint layout of ``design``, or of an ``n_segments`` robot with the default
    :class:`climbcap.design.JointLimits` when there is no design."""
    if design is not None:
        return JointLayout.from_design(design)
    # from_design reads only n_segments and limits
    return JointLayout.from_design(SimpleNamespace(n_segments=n_segments, limits=JointLimits()))


def _open_text(path: Path, mode: str) -> TextIO:
    if path.suffix == ".gz":
        return io.TextIOWrapper(gzip.open(path, mode + "b"), encoding="utf-8", newline="\n")
    return open(path, mode, encoding="utf-8", newline="\n")


# ------------------------------------------------------------------ writing
def _frame_line(frame: SensorFrame) -> str:
    return json.dumps({"t": frame.time, "phase": frame.phase,
                       "q": [float(x) for x in frame.joints],
                       "fsr": [int(x) for x in frame.fsr],
                       "cap": [int(x) for x in frame.capacitance]},
                      allow_nan=False, separators=(",", ":"))


def write_frames(path: str | Path, layout: JointLayout, frames: Iterable[SensorFrame],
                 design: RobotDesign | None = None, source: str = "",
                 gait: GaitParameters | None = None) -> Path:
    """Write ``frames`` (in ``layout`` order) as a recording; returns the path.

    Every frame is validated with :meth:`SensorFrame.checked` first (a bad one raises
    :class:`controller.plant.SensorError` naming its index). ``design``, when given, must
    have ``layout``; it is stored in the header so that a replay can rebuild the controller.
    """
    from climbcap.design_io import design_to_dict

    path = Path(path)
    if not isinstance(source, str):
        raise TypeError(f"source must be a string, got {source!r}")
    if design is not None and JointLayout.from_design(design).names != layout.names:
        raise ValueError(f"layout has {len(layout)} joints for {layout.n_segments} segments, "
                         f"but design {design.name!r} has {design.n_segments} segments")
    header = {"format": FORMAT, "version": VERSION, "joint_names": list(layout.names),
              "n_segments": layout.n_segments,
              "design": None if design is None else design_to_dict(design),
              "gait": None if gait is None else dataclasses.asdict(gait),
              "source": source}
    lines = [json.dumps(header, allow_nan=False, separators=(",", ":"))]
    for i, frame in enumerate(frames):
        try:
            checked = SensorFrame.checked(layout, frame.time, frame.phase, frame.joints,
                                          frame.fsr, frame.capacitance)
        except SensorError as exc:
            raise SensorError(f"frame {i}: {exc}") from None
        lines.append(_frame_line(checked))
    with _open_text(path, "w") as fh:
        fh.write("\n".join(lines))
        fh.write("\n")
    return path


# ------------------------------------------------------------------ reading
def _header(path: Path, data: Any, design: RobotDesign | None):
    """(n_segments, joint_names, source, stored design, gait, layout) from line 1."""
    from climbcap.design_io import design_from_dict, gait_from_dict

    def fail(message: str):
        raise RecordingError(path, message, 1)

    if not isinstance(data, dict):
        fail(f"the header must be a JSON object, got {type(data).__name__}")
    if data.get("format") != FORMAT:
        fail(f"not a recording: header format must be {FORMAT!r}, got {data.get('format')!r}")
    missing = [k for k in _HEADER_KEYS if k not in data]
    if missing:
        fail(f"the header has no {', '.join(repr(k) for k in missing)}")
    version = data["version"]
    if not isinstance(version, int) or isinstance(version, bool) or version != VERSION:
        fail(f"unsupported version {version!r} (this reader reads version {VERSION})")
    n = data["n_segments"]
    if isinstance(n, bool) or not isinstance(n, int) or not 2 <= n <= MAX_SEGMENTS:
        fail(f"n_segments must be an integer from 2 to {MAX_SEGMENTS}, got {n!r}")
    names = data["joint_names"]
    if not isinstance(names, list) or not all(isinstance(s, str) for s in names):
        fail("joint_names must be a list of strings")
    source = data.get("source", "")
    if source is None:
        source = ""
    if not isinstance(source, str):
        fail(f"source must be a string, got {source!r}")
    def optional(key, parse):
        if data.get(key) is None:
            return None
        try:
            return parse(data[key])
        except (DesignError, TypeError, OverflowError) as exc:
            fail(f"{key}: {exc}")

    stored = optional("design", design_from_dict)
    if stored is not None and stored.n_segments != n:
        fail(f"n_segments is {n} but the design has {stored.n_segments} segments")
    gait = optional("gait", gait_from_dict)
    used = design if design is not None else stored
    layout = layout_for(n, used)
    if tuple(names) != layout.names:
        expected = (f"design {used.name!r} ({used.n_segments} segments)" if used is not None
                    else f"a {n}-segment robot")
        wrong = next((f"joint {i + 1} is {a!r}, expected {b!r}"
                      for i, (a, b) in enumerate(zip(names, layout.names)) if a != b),
                     f"{len(names)} joints, expected {len(layout)}")
        fail(f"joint_names do not match the layout of {expected}: {wrong}")
    return n, tuple(names), source, stored, gait, layout


def _frame(path: Path, lineno: int, data: Any, layout: JointLayout) -> SensorFrame:
    if not isinstance(data, dict):
        raise RecordingError(path, f"a frame must be a JSON object, got {type(data).__name__}", lineno)
    missing = [k for k in _FRAME_KEYS if k not in data]
    if missing:
        raise RecordingError(path, f"frame has no {', '.join(repr(k) for k in missing)} "
                             f"(a frame needs {', '.join(_FRAME_KEYS)})", lineno)
    try:
        return SensorFrame.checked(layout, data["t"], data["phase"], data["q"], data["fsr"], data["cap"])
    except SensorError as exc:
        raise RecordingFrameError(path, _json_names(str(exc)), lineno) from None
    except (TypeError, ValueError, OverflowError) as exc:    # a string among the angles, 10**400
        raise RecordingFrameError(path, f"malformed frame: {exc}", lineno) from None


def _json_names(message: str) -> str:
    """SensorFrame's field names as the file spells them."""
    for py, js in (("time ", "t (time) "), ("joints ", "q (joints) "), ("capacitance ", "cap (capacitance) ")):
        if message.startswith(py):
            return js + message[len(py):]
    return message


def read_frames(path: str | Path, design: RobotDesign | None = None) -> Recording:
    """Read and validate a recording (see module docs).

    The frames are checked against ``design``'s joint layout when it is given, else the
    header's design's, else that of an ``n_segments`` robot with default limits; the
    header's ``joint_names`` must match it. Errors name the file and the line.
    """
    path = Path(path)
    try:
        fh = _open_text(path, "r")
        with fh:
            return _read(path, fh, design)
    except FileNotFoundError:
        raise RecordingError(path, "no such file") from None
    except IsADirectoryError:
        raise RecordingError(path, "is a directory, not a recording") from None
    except UnicodeDecodeError:
        raise RecordingError(path, "is not UTF-8 text") from None
    except (gzip.BadGzipFile, EOFError) as exc:
        raise RecordingError(path, f"is not a readable gzip file: {exc}") from None
    except OSError as exc:
        raise RecordingError(path, f"cannot read: {exc.strerror or exc}") from None


def _read(path: Path, fh: TextIO, design: RobotDesign | None) -> Recording:
    header = None
    frames: list[SensorFrame] = []
    for lineno, text in enumerate(fh, start=1):
        if not text.strip():
            if header is None:
                raise RecordingError(path, "is blank: the header must be the first line", lineno)
            continue
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise RecordingError(path, f"not JSON: {exc.msg} (column {exc.colno})", lineno) from None
        except (ValueError, RecursionError) as exc:    # a number of > 4300 digits, nesting too deep
            raise RecordingError(path, f"not JSON this reader takes: {exc}", lineno) from None
        if header is None:
            header = _header(path, data, design)
            layout = header[-1]
            continue
        frames.append(_frame(path, lineno, data, layout))
    if header is None:
        raise RecordingError(path, "is empty: no header line")
    n, names, source, stored, gait, layout = header
    return Recording(path, FORMAT, VERSION, names, n, source, stored, gait, layout, frames)
