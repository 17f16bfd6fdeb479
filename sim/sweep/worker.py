"""Run one planned trial from its configuration dict (in a worker process or in-process).

:func:`run_one` never raises for a trial's own failure: an exception while building or
running the trial (an invalid design value, an obstacle that does not build, a MuJoCo
error) becomes a record with outcome ``"error"`` and the message; a diverged simulation
is ``"diverged"`` (:func:`sim.trial.run_trial` says so). The record is a plain dict of
numbers, strings and numpy arrays, cheap to send back to the parent, which alone writes
the store.
"""

from __future__ import annotations

import math
import os
import threading
import time

__all__ = ["build_trial_config", "run_one", "error_record", "init_process_worker"]

_OBJECTS = ("design", "gait", "obstacle", "settings")


def build_trial_config(config: dict):
    """The :class:`sim.trial.TrialConfig` of a trial's configuration dict."""
    from climbcap.design_io import design_from_dict
    from climbcap.gait import GaitParameters
    from sim.mjcf import SimSettings
    from sim.obstacles import parse_obstacle
    from sim.trial import TrialConfig
    design = design_from_dict(config["design"])
    gait = GaitParameters(**config["gait"])
    obstacle = None if config["obstacle"] is None else parse_obstacle(config["obstacle"])
    settings = SimSettings(**config["settings"])
    rest = {k: v for k, v in config.items() if k not in _OBJECTS}
    return TrialConfig(design, obstacle, gait=gait, settings=settings, **rest)


def _finite(x):
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _metrics(result) -> dict:
    s = result.series
    n = len(s.time)
    moved = n >= 2 and s.time[-1] > s.time[0]
    return {
        "time_to_success": _finite(result.time_to_success),
        "max_head_height": _finite(result.max_head_height()) if n else None,
        "speed_bl_per_cycle": _finite(result.body_lengths_per_cycle()) if moved else None,
        "final_head_x": _finite(s.head[-1, 0]) if n else None,
        "far_x": _finite(result.far_x),
        "top_height": _finite(result.top_height),
        "summit_height": _finite(result.summit_height),
        "summit_time": _finite(result.summit_time),
        "top_time": _finite(result.top_time),
        "sim_time": _finite(s.time[-1]) if n else 0.0,
        "ticks": int(n),
    }


def error_record(key: str, message: str, *, wall_time: float | None = None) -> dict:
    """The record of a trial that could not run (outcome ``"error"``)."""
    return {"key": key, "outcome": "error", "reason": message, "metrics": {}, "series": None,
            "versions": {}, "wall_time": wall_time}


def run_one(key: str, config: dict) -> dict:
    """Build and run one trial; its record (see module docs)."""
    import numpy as np
    t0 = time.perf_counter()
    try:
        from sim.trial import run_trial
        result = run_trial(build_trial_config(config))
        s = result.series
        record = {
            "key": key,
            "outcome": str(result.outcome),
            "reason": str(result.reason or ""),
            "metrics": _metrics(result),
            "series": {"time": np.asarray(s.time, dtype=float), "head": np.asarray(s.head, dtype=float),
                       "centre": np.asarray(s.centre, dtype=float)},
            "versions": dict(result.versions),
        }
    except Exception as exc:  # noqa: BLE001 - every failure of a trial is recorded, not raised
        text = " ".join(str(exc).split()) or "(no message)"
        record = error_record(key, f"{type(exc).__name__}: {text}")
    record["wall_time"] = time.perf_counter() - t0
    return record


# ---------------------------------------------------------------- process-pool workers
def _watch(lifeline) -> None:
    """Block until the sweep process's end of ``lifeline`` closes (it died: the kernel
    closes its files even while it is a zombie), then leave at once."""
    try:
        while True:
            lifeline.recv_bytes()
    except (EOFError, OSError):
        pass
    os._exit(1)


def init_process_worker(lifeline=None, keep=None) -> None:
    """Initializer of a process-pool worker: load the simulator, and exit when the
    sweep process dies (``lifeline``: the read end of a pipe whose write end ``keep``
    only the sweep process holds; the worker closes its own copy), so a killed sweep
    leaves no worker behind."""
    import sim.trial  # noqa: F401 - import once, before the first trial
    if keep is not None:
        keep.close()
    if lifeline is not None:
        threading.Thread(target=_watch, args=(lifeline,), daemon=True,
                         name="climbcap-sweep-lifeline").start()
