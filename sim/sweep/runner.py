"""Run a sweep: plan it, skip what the store already has, run the rest on an engine,
and commit each finished trial as it comes back (the parent process alone writes).

A killed or interrupted sweep resumes by running the same command again: every trial
whose key is in the database is skipped, so no finished trial is lost or repeated.
"""

from __future__ import annotations

import sys
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

__all__ = ["SweepRun", "run_sweep", "run_sweeps"]


@dataclass
class SweepRun:
    """What one :func:`run_sweep` call did."""

    name: str
    db: Path
    engine: str
    planned: int
    skipped: int
    ran: int = 0
    outcomes: Counter = field(default_factory=Counter)
    errors: list = field(default_factory=list)
    """(key, reason) of the trials recorded as errors in this run."""
    wall_time: float = 0.0
    run_id: int | None = None
    interrupted: bool = False

    @property
    def failed(self) -> int:
        return self.outcomes.get("error", 0) + self.outcomes.get("diverged", 0)

    def as_dict(self) -> dict:
        return {"name": self.name, "db": str(self.db), "engine": self.engine, "planned": self.planned,
                "skipped": self.skipped, "ran": self.ran, "outcomes": dict(self.outcomes),
                "errors": [{"key": k, "reason": r} for k, r in self.errors],
                "wall_time_s": self.wall_time, "run": self.run_id, "interrupted": self.interrupted}


def run_sweep(spec, db: str | Path, *, engine=None, workers: int = 1, progress: bool | None = False,
              retry_errors: bool = False, on_record: Callable[[dict], None] | None = None,
              plan=None) -> SweepRun:
    """Run every trial of ``spec`` (a :class:`~sim.sweep.spec.SweepSpec`) that
    ``db`` does not hold yet.

    ``engine``: an engine of :mod:`sim.sweep.engines` (closed by the caller), or
    None for :func:`~sim.sweep.engines.make_engine(workers)` (closed here);
    ``progress``: a tqdm bar on stderr (None: only where stderr is a terminal);
    ``retry_errors``: run again the trials recorded as errors (their rows are replaced);
    ``on_record(record)``: called after each trial is committed.
    """
    return run_sweeps([spec], db, engine=engine, workers=workers, progress=progress,
                      retry_errors=retry_errors, on_record=on_record,
                      plans=None if plan is None else [plan])[0]


def run_sweeps(specs, db: str | Path, *, engine=None, workers: int = 1, progress: bool | None = False,
               retry_errors: bool = False, on_record: Callable[[dict], None] | None = None,
               plans=None) -> list[SweepRun]:
    """:func:`run_sweep` for several sweeps into one ``db`` on one engine, as one batch:
    their trials go to the workers together, the longest first (simulated time), so no
    worker waits for the last trial of one sweep while the next sweep's are ready. Each
    sweep is its own run in the store and gets its own :class:`SweepRun` (in ``specs``
    order, ``wall_time`` the batch's); the progress bar counts them all."""
    from .engines import Task, make_engine
    from .store import ResultStore
    plans = [spec.plan() for spec in specs] if plans is None else list(plans)
    store = ResultStore(db)
    own_engine = engine is None
    summaries: list[SweepRun] = []
    try:
        done = store.keys()
        if retry_errors:
            done -= store.error_keys()
        if own_engine:
            engine = make_engine(workers)
        owner: dict[str, tuple[SweepRun, object, object]] = {}     # key -> (summary, trial, plan)
        for spec, plan in zip(specs, plans):
            # a trial an earlier sweep of the batch already runs is neither run twice nor "skipped"
            todo = [t for t in plan.trials if t.key not in done and t.key not in owner]
            skipped = sum(t.key in done for t in plan.trials)
            summary = SweepRun(spec.name, Path(db), engine.description, len(plan), skipped)
            summaries.append(summary)
            if todo:
                summary.run_id = store.begin_run(name=spec.name, spec=spec.as_dict(),
                                                 engine=engine.description, planned=len(plan),
                                                 skipped=summary.skipped, versions=plan.versions)
                owner.update((t.key, (summary, t, plan)) for t in todo)
        if not owner:
            return summaries
        bar = _progress(len(owner), progress)
        t0 = time.perf_counter()

        def handle(record: dict) -> None:
            summary, trial, plan = owner[record["key"]]
            if record["outcome"] != "error" and record.get("versions") != plan.versions:
                from .worker import error_record
                record = {**error_record(trial.key, f"VersionMismatch: the worker runs "
                                         f"{record.get('versions')}, the sweep was planned with "
                                         f"{plan.versions}; not stored under this key"),
                          "retries": record.get("retries", 0), "wall_time": record.get("wall_time")}
            store.record(record, grid=trial.grid, draws=trial.draws, config=trial.config,
                         run=summary.run_id, retries=record.get("retries", 0), replace_error=retry_errors)
            summary.ran += 1
            summary.outcomes[record["outcome"]] += 1
            if record["outcome"] == "error":
                summary.errors.append((trial.key, record["reason"]))
            if bar is not None:
                bar.set_postfix(failed=sum(s.failed for s in summaries), refresh=False)
                bar.update(1)
            if on_record is not None:
                on_record(record)

        tasks = sorted((Task(key, trial.config) for key, (_, trial, _) in owner.items()),
                       key=lambda task: -_simulated_time(task.config))      # stable: plan order
        status = "finished"
        try:
            engine.run(tasks, handle)
        except KeyboardInterrupt:
            for summary in summaries:
                summary.interrupted = summary.run_id is not None
            status = "interrupted"
            raise
        except BaseException:
            status = "failed"
            raise
        finally:
            wall = time.perf_counter() - t0
            if bar is not None:
                bar.close()
            for summary in summaries:
                if summary.run_id is not None:
                    summary.wall_time = wall
                    store.end_run(summary.run_id, status)
        return summaries
    finally:
        if own_engine and engine is not None:
            engine.close()
        store.close()


def _simulated_time(config: dict) -> float:
    """Seconds of simulation a trial asks for (its budget: cycles x gait period)."""
    try:
        return float(config["cycles"]) * float(config["gait"]["period"])
    except (KeyError, TypeError, ValueError):
        return 0.0


def _progress(total: int, progress: bool | None):
    if progress is False:
        return None
    if progress is None and not sys.stderr.isatty():
        return None
    import tqdm
    tqdm.tqdm.monitor_interval = 0          # no monitor thread in a process that forks workers
    return tqdm.tqdm(total=total, unit="trial", file=sys.stderr, dynamic_ncols=True, smoothing=0.1,
                     postfix={"failed": 0})
