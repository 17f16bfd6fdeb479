"""Execution engines: where a sweep's trials run. None of them stores anything.

Every engine has one method, ``run(tasks, handle)``: it runs each :class:`Task` (a
key and a configuration dict) through :func:`sim.sweep.worker.run_one` and calls
``handle(record)`` in the calling (parent) process as each trial finishes, in completion
order; ``close()`` frees what the engine started.

* :class:`SerialEngine`: in-process, one trial after another (``workers=1``).
* :class:`ProcessEngine`: a ``concurrent.futures.ProcessPoolExecutor`` (``workers`` as
  in scipy: a count, or -1 for every core). Workers are forked from the sweep process
  (Linux, when it runs no other thread) or from a fork server that has the simulator
  loaded, and exit if the sweep process dies. A worker that dies (a crash, the
  OOM killer) breaks the pool: the engine makes a new pool, reruns the trials that were
  in flight one at a time to find the one that kills it, and records that one as an
  ``error`` once it has killed ``max_crashes`` workers on its own; the rest go on.
* :class:`DaskEngine`: Dask distributed, on a ``LocalCluster`` it starts
  (``local_workers``, one thread each) or a running scheduler (``scheduler="tcp://..."``).
  Dask reruns the tasks of a worker that died (the nanny restarts it); ``retries`` more
  tries for a task that raised; a trial that keeps killing workers is an ``error``.
"""

from __future__ import annotations

import os
import sys
from collections import Counter, deque
from typing import Callable, Iterable, NamedTuple

from climbcap.errors import ClimbcapError

__all__ = ["Task", "SerialEngine", "ProcessEngine", "DaskEngine", "make_engine", "cpu_count",
           "EngineError"]


class EngineError(ClimbcapError, RuntimeError):
    """An engine cannot start (bad worker count, no Dask scheduler at the address, ...)."""


class Task(NamedTuple):
    key: str
    config: dict


def cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _workers(workers) -> int:
    if isinstance(workers, bool) or not isinstance(workers, int) or not (workers >= 1 or workers == -1):
        raise EngineError(f"workers must be an integer >= 1, or -1 for every core, got {workers!r}")
    return cpu_count() if workers == -1 else workers


def _crash_record(key: str, crashes: int, what: str) -> dict:
    from .worker import error_record
    return error_record(key, f"WorkerCrash: the {what} died each time it ran this trial "
                             f"({crashes} time{'s' if crashes != 1 else ''})")


class SerialEngine:
    """Trials one after another in this process."""

    workers = 1

    def __init__(self):
        self.description = "serial (in-process)"

    def run(self, tasks: Iterable[Task], handle: Callable[[dict], None]) -> None:
        from .worker import run_one
        for task in tasks:
            record = run_one(task.key, task.config)
            record["retries"] = 0
            handle(record)

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class ProcessEngine:
    """A process pool of ``workers`` processes (see module docs)."""

    def __init__(self, workers: int = -1, *, max_crashes: int = 2, start_method: str | None = None):
        self.workers = _workers(workers)
        self.max_crashes = int(max_crashes)
        self.start_method = start_method
        self.method = None
        """The start method in use (``fork``, ``forkserver`` or ``spawn``), once started."""
        self.crashes = 0
        """How many times the pool broke (a worker died) so far."""
        self.description = f"process pool ({self.workers} worker{'s' if self.workers != 1 else ''})"
        self._pool = None
        self._lifeline = None

    def _context(self):
        import multiprocessing as mp
        import threading
        method = self.start_method
        if method is None:
            # fork (workers start with the simulator already loaded) where it is safe: a
            # process with no other thread; else a fork server that has it loaded
            methods = mp.get_all_start_methods()
            if "fork" in methods and sys.platform.startswith("linux") and threading.active_count() == 1:
                method = "fork"
            else:
                method = "forkserver" if "forkserver" in methods else "spawn"
        self.method = method
        ctx = mp.get_context(method)
        if method == "forkserver":
            ctx.set_forkserver_preload(["sim.sweep.worker", "sim.trial"])
        return ctx

    def _new_pool(self):
        from concurrent.futures import ProcessPoolExecutor

        from .worker import init_process_worker
        ctx = self._context()
        if self._lifeline is None:
            self._lifeline = ctx.Pipe(duplex=False)      # (read end for workers, write end kept here)
        return ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx,
                                   initializer=init_process_worker, initargs=self._lifeline)

    def run(self, tasks: Iterable[Task], handle: Callable[[dict], None]) -> None:
        from concurrent.futures import FIRST_COMPLETED, wait
        from concurrent.futures.process import BrokenProcessPool

        from .worker import run_one
        pending = deque(tasks)
        suspects: deque = deque()       # in flight when a worker died: rerun one at a time
        crashes: Counter = Counter()
        inflight: dict = {}
        if self._pool is None:
            self._pool = self._new_pool()
        limit = 2 * self.workers

        def hand_over(task, record) -> None:
            record["retries"] = crashes[task.key]
            handle(record)

        def submit(task, source: deque) -> bool:
            try:
                inflight[self._pool.submit(run_one, task.key, task.config)] = task
                return True
            except BrokenProcessPool:       # a worker died since the last look
                source.appendleft(task)
                return False

        try:
            while pending or suspects or inflight:
                ok = True
                if suspects:
                    if not inflight:
                        ok = submit(suspects.popleft(), suspects)
                else:
                    while ok and pending and len(inflight) < limit:
                        ok = submit(pending.popleft(), pending)
                broken = []
                if inflight:
                    done, _ = wait(list(inflight), return_when=FIRST_COMPLETED)
                    for fut in done:
                        task = inflight.pop(fut)
                        try:
                            record = fut.result()
                        except BrokenProcessPool:
                            broken.append(task)
                            continue
                        hand_over(task, record)
                if ok and not broken:
                    continue
                # a worker died: every future still in flight fails too; keep what finished
                self._pool.shutdown(wait=True, cancel_futures=True)
                self._pool = None
                for fut, task in list(inflight.items()):
                    try:
                        record = fut.result()
                    except BaseException:  # noqa: BLE001 - broken or cancelled: rerun it
                        broken.append(task)
                        continue
                    hand_over(task, record)
                inflight.clear()
                self.crashes += 1
                alone = len(broken) == 1
                for task in broken:
                    crashes[task.key] += 1
                    if alone and crashes[task.key] >= self.max_crashes:
                        hand_over(task, _crash_record(task.key, crashes[task.key], "worker process"))
                    elif alone:
                        suspects.appendleft(task)
                    else:
                        suspects.append(task)
                self._pool = self._new_pool()
        except BaseException as exc:
            self._stop_now(inflight, hand_over if isinstance(exc, KeyboardInterrupt) else None)
            raise

    def _stop_now(self, inflight: dict, hand_over) -> None:
        """An interrupt or a failure: hand over the trials that have come back (with
        ``hand_over(task, record)``, when given), then end the workers at once: waiting for
        the running trials would only delay the exit (the pool drops their results on
        shutdown); they run again when the sweep resumes."""
        try:
            for fut, task in list(inflight.items()) if hand_over is not None else ():
                if fut.done() and not fut.cancelled() and fut.exception() is None:
                    inflight.pop(fut)
                    hand_over(task, fut.result())
        finally:
            pool, self._pool = self._pool, None
            if pool is not None:
                for process in list((getattr(pool, "_processes", None) or {}).values()):
                    process.terminate()
                pool.shutdown(wait=True, cancel_futures=True)

    def worker_pids(self) -> list[int]:
        """Process ids of the current pool's workers (empty before the first trial)."""
        if self._pool is None:
            return []
        return sorted(getattr(self._pool, "_processes", None) or {})

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        if self._lifeline is not None:
            for end in self._lifeline:
                end.close()
            self._lifeline = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


LOCAL_CONFIG = {
    "distributed.worker.preload": ["sim.sweep.worker", "sim.trial"],
    "distributed.worker.profile.enabled": False,
    "distributed.nanny.pre-spawn-environ": {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1,
                                            "OPENBLAS_NUM_THREADS": 1},
}
"""Dask settings of the LocalCluster a :class:`DaskEngine` starts. Workers load the
simulator as they start (as the process pool's do), not in their first trial. The workers' sampling
profiler takes the GIL every 10 ms, which slowed the trials (a Python controller in the
loop) by about 8 % in benchmarks/bench_sweep.py; glibc's default heap trimming replaces
Dask's aggressive ``MALLOC_TRIM_THRESHOLD_=65536`` (a few % more). Set the same on the
workers of a long-running cluster used through ``--scheduler``."""


class DaskEngine:
    """Dask distributed (see module docs): an existing ``client``, a ``scheduler``
    address, or a new ``LocalCluster`` of ``local_workers`` single-thread workers."""

    def __init__(self, client=None, *, scheduler: str | None = None, local_workers: int | None = None,
                 retries: int = 2, timeout: float = 10.0):
        import logging

        import distributed
        self.retries = int(retries)
        self._cluster = None
        self._own_client = client is None
        if client is None:
            if scheduler is not None:
                try:
                    client = distributed.Client(scheduler, timeout=timeout)
                except (OSError, TimeoutError, ValueError) as exc:
                    text = " ".join(str(exc).split()) or type(exc).__name__
                    raise EngineError(f"cannot connect to the Dask scheduler at {scheduler!r}: {text}") from None
                self.description = f"Dask scheduler {scheduler}"
            else:
                import dask
                n = _workers(-1 if local_workers is None else local_workers)
                with dask.config.set(LOCAL_CONFIG):
                    self._cluster = distributed.LocalCluster(
                        n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                        silence_logs=logging.ERROR)
                client = distributed.Client(self._cluster)
                self.description = f"Dask LocalCluster ({n} worker{'s' if n != 1 else ''}, 1 thread each)"
        else:
            self.description = f"Dask client ({getattr(client.scheduler, 'address', client)})"
        self.client = client
        self.workers = max(1, len(client.scheduler_info().get("workers", {})))

    def run(self, tasks: Iterable[Task], handle: Callable[[dict], None]) -> None:
        from distributed import as_completed

        from .worker import error_record, run_one
        tasks = list(tasks)
        futures = {}
        for task in tasks:
            fut = self.client.submit(run_one, task.key, task.config, key=f"climbcap-trial-{task.key}",
                                     pure=False, retries=self.retries)
            futures[fut.key] = (fut, task)
        handled = set()

        def hand_over(fut) -> None:
            _, task = futures[fut.key]
            try:
                record = fut.result()
            except Exception as exc:  # noqa: BLE001 - KilledWorker, lost data, ...
                if type(exc).__name__ == "KilledWorker":
                    record = _crash_record(task.key, 3, "Dask worker")
                else:
                    text = " ".join(str(exc).split()) or "(no message)"
                    record = error_record(task.key, f"{type(exc).__name__}: {text}")
            record["retries"] = 0
            handled.add(fut.key)
            fut.release()
            handle(record)

        try:
            for fut in as_completed([f for f, _ in futures.values()]):
                hand_over(fut)
        except KeyboardInterrupt:
            # the trials that have come back are handed over; the rest are cancelled
            for fut, _ in list(futures.values()):
                if fut.key not in handled and fut.done() and not fut.cancelled():
                    hand_over(fut)
            raise
        finally:
            for fut, _ in futures.values():
                if not fut.done():
                    fut.cancel()

    def close(self) -> None:
        if self._own_client:
            self.client.close()
        if self._cluster is not None:
            self._cluster.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def make_engine(workers: int = 1, *, dask_local: int | None = None, scheduler: str | None = None):
    """The engine for ``climbcap sweep``'s options: Dask when ``dask_local`` or
    ``scheduler`` is given, else serial (``workers == 1``) or a process pool."""
    if dask_local is not None and scheduler is not None:
        raise EngineError("give --dask-local or --scheduler, not both")
    if dask_local is not None or scheduler is not None:
        if dask_local is not None:
            _workers(dask_local)
        return DaskEngine(scheduler=scheduler, local_workers=dask_local)
    n = _workers(workers)
    return SerialEngine() if n == 1 else ProcessEngine(n)
