"""Trial logs in the simulator's formats, so hardware trials go through the same tools.

:func:`write_trial_log` writes into a folder:

``frames.jsonl``
    every sensor frame the controller ran on, in the ``climbcap-frames`` format of
    :mod:`controller.recording` (header with the design and gait; ``source`` is
    "hardware" or "hil"): ``climbcap replay out/frames.jsonl`` reproduces the run's
    decisions exactly;
``decisions.csv``
    the commands and the decision log, one row per frame, in the columns of
    ``climbcap replay --out`` (:meth:`controller.replay.ReplayResult.rows`);
``timing.json``
    the loop's timing statistics (:class:`hardware.loop.TimingStats`), the safety events
    and how the trial ended;
``trial.json``
    a record like a sweep worker's (:mod:`sim.sweep.worker`): outcome, reason, metrics,
    versions, the trial configuration (design, gait, obstacle, controller, cycles) and
    ``source``;
``series.npz``
    ``time``, ``head`` (T, 3), ``centre`` (T, 3) as the sweep store keeps them, when the
    positions are known (HIL: from the simulation; a real robot has no ground truth
    unless motion capture supplies it).

:func:`store_trial` records such a folder in a sweep results database
(:class:`sim.sweep.store.ResultStore`), so ``climbcap report`` and ``climbcap results
export`` list hardware trials beside simulated ones.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from pathlib import Path

import numpy as np

__all__ = ["LOG_FILES", "write_trial_log", "read_trial_record", "store_trial", "trial_config_dict"]

LOG_FILES = ("frames.jsonl", "decisions.csv", "timing.json", "trial.json", "series.npz")
"""The files :func:`write_trial_log` may write into its folder."""


def _finite(x):
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def trial_config_dict(config, *, controller: str, cycles: float, obstacle: str | None, source: str) -> dict:
    """The trial's configuration as a sweep configuration dict (design and gait as the
    TOML layout, obstacle spec string or None, controller, cycles, control rate, source)."""
    from climbcap.design_io import design_to_dict
    return {"design": design_to_dict(config.design), "gait": dataclasses.asdict(config.gait),
            "obstacle": obstacle, "controller": controller, "cycles": float(cycles),
            "control_rate": float(config.loop.rate_hz), "source": source}


def write_trial_log(folder, result, config, *, source: str = "hardware", controller: str = "feedback",
                    cycles: float = 14.0, obstacle: str | None = None, outcome: str | None = None,
                    series: dict | None = None, extra: dict | None = None) -> dict[str, Path]:
    """Write ``result`` (a :class:`hardware.loop.LoopResult`) into ``folder`` (created);
    the paths written, by name. ``outcome``: the trial's outcome when known (HIL: the
    simulation's), else "completed" / "aborted" from how the loop ended."""
    from climbcap import __version__
    from controller.recording import write_frames
    from controller.replay import ReplayResult

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = {}
    layout = config.layout
    paths["frames"] = write_frames(folder / "frames.jsonl", layout, result.frames, design=config.design,
                                   source=source, gait=config.gait)
    n = len(result.frames)
    log = getattr(result, "log", None)
    replay = ReplayResult(layout, np.array([f.time for f in result.frames]), np.array([f.phase for f in result.frames]),
                          result.target_array().reshape(n, len(layout)), np.array(result.held, bool), log,
                          controller=result.controller, source=source)
    import csv
    with open(folder / "decisions.csv", "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(replay.columns())
        w.writerows(replay.rows())
    paths["decisions"] = folder / "decisions.csv"
    timing = result.timing.as_dict() if result.timing is not None else {}
    timing.update(end=result.end, message=result.message, torque_off=result.torque_off,
                  torque_message=result.torque_message,
                  events=[{"time": t, "state": s, "reason": r, "message": m} for t, s, r, m in result.events])
    (folder / "timing.json").write_text(json.dumps(timing, indent=2), encoding="utf-8")
    paths["timing"] = folder / "timing.json"
    if outcome is None:
        outcome = "completed" if result.end in ("completed", "stopped") else "aborted"
    cfg = trial_config_dict(config, controller=controller, cycles=cycles, obstacle=obstacle, source=source)
    metrics = {"ticks": int(result.ticks), "sim_time": _finite(result.frames[-1].time) if n else 0.0}
    if series is not None and len(series["time"]):
        head = np.asarray(series["head"])
        metrics.update(max_head_height=_finite(head[:, 2].max()), final_head_x=_finite(head[-1, 0]))
    record = {"outcome": outcome, "reason": "" if result.ok else result.message, "metrics": metrics,
              "versions": {"climbcap": __version__}, "config": cfg, "source": source,
              "summary": replay.summary(), "end": result.end}
    if extra:
        record.update(extra)
    (folder / "trial.json").write_text(json.dumps(record, indent=2, default=_json_default), encoding="utf-8")
    paths["trial"] = folder / "trial.json"
    if series is not None:
        np.savez_compressed(folder / "series.npz", **{k: np.asarray(series[k], float) for k in ("time", "head", "centre")})
        paths["series"] = folder / "series.npz"
    return paths


def _json_default(obj):
    if isinstance(obj, (np.integer, np.floating, np.bool_)):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")


def read_trial_record(folder) -> dict:
    return json.loads((Path(folder) / "trial.json").read_text(encoding="utf-8"))


def store_trial(folder, db, *, outcome: str | None = None, height: float | None = None) -> str:
    """Record the trial log in ``folder`` in the sweep results database ``db`` (created
    if missing); its key (SHA-256 of the configuration, the log's frames and the source,
    so the same log is never recorded twice). ``outcome`` overrides the log's (an operator
    judging a real trial); ``height`` the obstacle height for reports (default: parsed
    from a ``box:H`` obstacle)."""
    from sim.sweep.keys import canonical_json
    from sim.sweep.store import ResultStore

    folder = Path(folder)
    record = read_trial_record(folder)
    config = record["config"]
    digest = hashlib.sha256((folder / "frames.jsonl").read_bytes()).hexdigest()
    key = hashlib.sha256(canonical_json({"config": config, "frames": digest}).encode()).hexdigest()
    series = None
    if (folder / "series.npz").exists():
        with np.load(folder / "series.npz") as data:
            series = {k: data[k] for k in ("time", "head", "centre")}
    if height is None and isinstance(config.get("obstacle"), str) and config["obstacle"].startswith("box:"):
        try:
            height = float(config["obstacle"].split(":", 1)[1].split(",")[0])
        except ValueError:
            height = None
    grid = {"controller": config["controller"], "source": record.get("source", "hardware")}
    if height is not None:
        grid["height"] = height
    rec = {"key": key, "outcome": outcome or record["outcome"], "reason": record.get("reason", ""),
           "metrics": record.get("metrics", {}), "series": series, "versions": record.get("versions", {})}
    with ResultStore(db) as store:
        store.record(rec, grid=grid, draws={}, config=config)
    return key
