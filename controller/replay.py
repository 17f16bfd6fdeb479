"""Replay recorded sensor frames through a controller, offline.

:func:`replay` feeds every frame of a :class:`controller.recording.Recording` (or any
sequence of :class:`controller.plant.SensorFrame`) to ``controller.update`` in order and
collects what it commanded: the targets (frames, joints), the held flags and the
controller's :class:`controller.log.DecisionLog` rows for these frames. The result is
exactly what the controller would have commanded had it run on those frames live.
:meth:`ReplayResult.summary` condenses it; :meth:`ReplayResult.rows` gives one flat row
per frame (the CSV of ``climbcap replay --out``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

from .log import COLUMNS, DecisionLog
from .plant import JointLayout, SensorFrame

__all__ = ["ReplayResult", "replay"]


def _collapse(values: Iterable) -> list:
    """Consecutive duplicates collapsed: a a b b a -> a b a."""
    out: list = []
    for v in values:
        if not out or out[-1] != v:
            out.append(v)
    return out


def _episodes(values: Iterable[int]) -> list[int]:
    """Non-zero values in order, consecutive duplicates collapsed (0 = none chosen, so
    3 3 0 0 3 2 reads [3, 3, 2]: segment 3 chosen twice, then 2)."""
    return [int(v) for v in _collapse(int(v) for v in values) if v != 0]


@dataclass
class ReplayResult:
    """What a controller commanded on a sequence of frames.

    ``times``, ``phases`` (frames,); ``targets`` (frames, joints) rad in ``layout`` order;
    ``held`` (frames,) bool; ``log`` the decision-log rows of these frames (None when the
    controller keeps no log); ``controller`` its class name; ``source`` the recording's.
    """

    layout: JointLayout
    times: np.ndarray
    phases: np.ndarray
    targets: np.ndarray
    held: np.ndarray
    log: DecisionLog | None
    controller: str = ""
    source: str = ""

    def __len__(self) -> int:
        return len(self.times)

    def summary(self) -> dict:
        """Plain-Python summary (JSON-ready, SI units except the ``_deg`` fields):

        ``frames``; ``duration_s`` (last minus first frame time); ``gait_cycles`` (phase
        covered / 2 pi); ``decisions`` (quarter-cycle decisions taken); ``head_branches``
        (head-law branch at every frame, consecutive duplicates collapsed);
        ``floating_segments`` and ``pitch_joints`` (segments / body pitch joints chosen by
        the pitch-down controller, in order, each choice once); ``head_angle_max_deg`` /
        ``head_angle_min_deg`` (commanded body_pitch_1; None without frames); ``held``
        (frames whose targets were repeated); ``flagged`` (log rows with a flag) and
        ``flags`` (count per flag).
        """
        n = len(self)
        head = self.targets[:, self.layout.pitch_index(1)] if n else np.zeros(0)
        out = {
            "controller": self.controller,
            "source": self.source,
            "frames": n,
            "duration_s": float(self.times[-1] - self.times[0]) if n else 0.0,
            "gait_cycles": float((self.phases[-1] - self.phases[0]) / (2.0 * math.pi)) if n else 0.0,
            "decisions": 0,
            "head_branches": [],
            "floating_segments": [],
            "pitch_joints": [],
            "head_angle_max_deg": math.degrees(float(head.max())) if n else None,
            "head_angle_min_deg": math.degrees(float(head.min())) if n else None,
            "held": int(np.count_nonzero(self.held)),
            "flagged": 0,
            "flags": {},
        }
        if self.log is not None and len(self.log):
            cols = self.log.arrays()
            flags = [str(f) for f in cols["flag"] if f]
            out.update(
                decisions=int(np.count_nonzero(cols["decision"].astype(bool))),
                head_branches=[str(b) for b in _collapse(cols["branch"].tolist())],
                floating_segments=_episodes(cols["floating"]),
                pitch_joints=_episodes(cols["pitch_joint"]),
                flagged=len(flags),
                flags={f: flags.count(f) for f in dict.fromkeys(flags)},
            )
        return out

    def columns(self) -> list[str]:
        """Column names of :meth:`rows`: time, phase, every joint target by name, held,
        then the decision-log columns (``duty`` as duty_1 .. duty_N)."""
        cols = ["time", "phase", *self.layout.names, "held"]
        if self.log is not None:
            for name in COLUMNS:
                if name in ("time", "phase"):
                    continue
                if name == "duty":
                    cols += [f"duty_{k}" for k in range(1, self.layout.n_segments + 1)]
                else:
                    cols.append(name)
        return cols

    def rows(self) -> list[list]:
        """One row per frame in :meth:`columns` order (floats, ints, strings; booleans
        as 0/1; an empty log value stays NaN)."""
        records = self.log.records() if self.log is not None else None
        out = []
        for i in range(len(self)):
            row: list = [float(self.times[i]), float(self.phases[i]),
                         *(float(x) for x in self.targets[i]), int(bool(self.held[i]))]
            if records is not None:
                rec = records[i]
                for name in COLUMNS:
                    if name in ("time", "phase"):
                        continue
                    value = rec[name]
                    if name == "duty":
                        row += [float(x) for x in value]
                    elif name == "decision":
                        row.append(int(bool(value)))
                    elif isinstance(value, (bool, np.bool_)):
                        row.append(int(value))
                    elif isinstance(value, (np.integer, int)):
                        row.append(int(value))
                    elif isinstance(value, (np.floating, float)):
                        row.append(float(value))
                    else:
                        row.append(str(value))
            out.append(row)
        return out


def replay(recording_or_frames, controller, *, reset: bool = True) -> ReplayResult:
    """Run every frame through ``controller.update`` in order (see module docs).

    ``recording_or_frames``: a :class:`controller.recording.Recording` or a sequence of
    :class:`SensorFrame`; ``controller``: anything with ``update(frame) -> JointTargets``
    and a ``layout`` (the controllers of :mod:`controller.controllers`). With ``reset``
    (default) ``controller.reset()`` is called first, so the result depends only on the
    frames; otherwise the controller goes on from its state, and only the log rows of
    these frames are kept.
    """
    frames: Sequence[SensorFrame] = getattr(recording_or_frames, "frames", recording_or_frames)
    frames = list(frames)
    source = getattr(recording_or_frames, "source", "") or ""
    layout: JointLayout | None = getattr(controller, "layout", None)
    if layout is None:
        layout = getattr(recording_or_frames, "layout", None)
    if layout is None:
        raise TypeError("replay needs the joint layout: give a controller with .layout or a Recording")
    rec_layout = getattr(recording_or_frames, "layout", None)
    if rec_layout is not None and rec_layout.names != layout.names:
        raise ValueError(f"the recording has {len(rec_layout)} joints ({rec_layout.n_segments} segments) "
                         f"but the controller has {len(layout)} ({layout.n_segments} segments)")
    if reset:
        controller.reset()
    log: DecisionLog | None = getattr(controller, "log", None)
    start = len(log) if log is not None else 0
    n, J = len(frames), len(layout)
    times, phases = np.empty(n), np.empty(n)
    targets = np.empty((n, J))
    held = np.zeros(n, bool)
    for i, frame in enumerate(frames):
        try:
            command = controller.update(frame)
        except ValueError as exc:       # e.g. a finite phase so large that 4 * phase overflows
            raise ValueError(f"frame {i} (t = {frame.time} s, phase = {frame.phase} rad): "
                             f"the controller failed: {exc}") from exc
        times[i], phases[i] = frame.time, frame.phase
        targets[i] = command.positions
        held[i] = command.held
    if log is not None:
        log = getattr(controller, "log", log)      # the same object unless update() replaced it
        if start:
            trimmed = DecisionLog()
            for rec in log.records()[start:]:
                trimmed.append(**rec)
            log = trimmed
        if len(log) != n:
            raise RuntimeError(f"the controller logged {len(log)} rows for {n} frames")
    return ReplayResult(layout, times, phases, targets, held, log,
                        controller=type(controller).__name__, source=source)
