"""Sweep engines and the store: a 40-trial sweep serial vs a 2-worker process pool vs a
Dask LocalCluster (2 workers, 1 thread each), and the store's cost per trial.

The sweep is the paper robot on flat ground, 3 to 6 gait cycles per trial (about 0.3 to
0.7 s each), 10 seeds per length. Each engine writes its own fresh database; the three
must agree bit for bit. Each measurement runs in a fresh process, as ``climbcap sweep``
runs it (a cold parent: imports and planning are not timed, the first trial in each
process loads numba's cache); rounds are interleaved (serial, pool, Dask) and medians
reported, as the CI machine is a VM whose speed drifts by 10 % and more. Wall times are
end to end: the pool's include starting its workers; Dask's exclude starting the cluster
(given apart). The store
cost is the median of ``ResultStore.record`` (npz written and renamed, row committed)
over 200 records with a 6-cycle series (1800 ticks).

    python benchmarks/bench_sweep.py [--trials 40] [--workers 2] [--repeat 3]

Targets (issue 6): pool >= 1.8 x serial with 2 workers on the 2-core machine; Dask within
15 % of the pool; store < 5 ms per trial.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from sim.sweep.engines import DaskEngine, ProcessEngine, SerialEngine
from sim.sweep.runner import run_sweep
from sim.sweep.spec import spec_from_dict
from sim.sweep.store import METRICS, ResultStore


def _spec(trials: int):
    seeds = max(1, trials // 4)
    return spec_from_dict({"name": "bench", "scenario": "none",
                           "axes": {"cycles": [3.0, 4.0, 5.0, 6.0], "seed": f"range({seeds})"}})


def _timed(spec, db, engine, plan):
    t0 = time.perf_counter()
    summary = run_sweep(spec, db, engine=engine, plan=plan)
    return time.perf_counter() - t0, summary


def _results(db):
    with ResultStore(db, create=False) as store:
        return {r["key"]: (r["outcome"], *[r[m] for m in METRICS if m != "wall_time"]) for r in store.rows()}


def _store_cost(folder: Path, n: int = 200) -> tuple[float, float, float]:
    """Median ms per record: all of record(); the npz alone; the commit alone."""
    g = np.random.default_rng(0)
    ticks = 1800
    series = {"time": np.linspace(0.01, 18.0, ticks), "head": g.normal(size=(ticks, 3)).cumsum(0) * 1e-3,
              "centre": g.normal(size=(ticks, 3)).cumsum(0) * 1e-3}
    config = _spec(4).plan().trials[0].config
    full, npz, commit = [], [], []
    with ResultStore(folder / "store.db") as store:
        for i in range(n):
            rec = {"key": f"{i:064x}", "outcome": "walked", "reason": "", "series": series, "wall_time": 1.0,
                   "versions": {}, "metrics": {"max_head_height": 0.07, "ticks": ticks, "sim_time": 18.0}}
            t0 = time.perf_counter()
            store.record(rec, grid={"seed": i}, draws={}, config=config, run=1)
            full.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            store._write_series(f"n{i:063x}", series)
            npz.append(time.perf_counter() - t0)
            rec = {**rec, "key": f"c{i:063x}", "series": None}
            t0 = time.perf_counter()
            store.record(rec, grid={"seed": i}, draws={}, config=config, run=1)
            commit.append(time.perf_counter() - t0)
    return tuple(1e3 * statistics.median(x) for x in (full, npz, commit))


def _one(engine_name: str, db: Path, trials: int, workers: int) -> dict:
    """One measurement in this (fresh) process, as ``climbcap sweep`` would run it."""
    spec = _spec(trials)
    plan = spec.plan()
    start = 0.0
    if engine_name == "serial":
        engine = SerialEngine()
    elif engine_name == "pool":
        engine = ProcessEngine(workers)
    else:
        t0 = time.perf_counter()
        engine = DaskEngine(local_workers=workers)          # a LocalCluster, 1 thread per worker
        start = time.perf_counter() - t0
    try:
        wall, summary = _timed(spec, db, engine, plan)
    finally:
        engine.close()
    return {"wall": wall, "start": start, "outcomes": dict(summary.outcomes),
            "method": getattr(engine, "method", None), "crashes": getattr(engine, "crashes", 0)}


def _run_one(engine_name: str, db: Path, args) -> dict:
    cmd = [sys.executable, __file__, "--one", engine_name, "--db", str(db), "--trials", str(args.trials),
           "--workers", str(args.workers)]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=40)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=3, help="interleaved rounds; medians are reported")
    parser.add_argument("--one", choices=("serial", "pool", "dask"), help=argparse.SUPPRESS)
    parser.add_argument("--db", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        print(json.dumps(_one(args.one, Path(args.db), args.trials, args.workers)))
        return
    med = statistics.median
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        print(f"{len(_spec(args.trials).plan())} trials: flat ground, 3-6 gait cycles, {args.workers} workers, "
              f"{args.repeat} interleaved rounds, each run in a fresh process as `climbcap sweep` runs it")
        rounds = []
        for i in range(args.repeat):
            r = {k: _run_one(k, tmp / f"{k}{i}.db", args) for k in ("serial", "pool", "dask")}
            r["same"] = _results(tmp / f"serial{i}.db") == _results(tmp / f"pool{i}.db") == \
                _results(tmp / f"dask{i}.db")
            p = r["pool"]
            print(f"  round {i + 1}: serial {r['serial']['wall']:6.2f} s, pool {p['wall']:6.2f} s "
                  f"({r['serial']['wall'] / p['wall']:.2f} x, {p['method']}"
                  f"{', %d crashes' % p['crashes'] if p['crashes'] else ''}), Dask {r['dask']['wall']:6.2f} s "
                  f"({100 * (r['dask']['wall'] / p['wall'] - 1):+.1f} % vs pool; cluster start "
                  f"{r['dask']['start']:.2f} s); bit-identical {r['same']}")
            rounds.append(r)
        per_trial = med(row["wall_time"] for row in ResultStore(tmp / "serial0.db", create=False).rows())
        t_serial, t_pool, t_dask = (med(r[k]["wall"] for r in rounds) for k in ("serial", "pool", "dask"))
        speedup = med(r["serial"]["wall"] / r["pool"]["wall"] for r in rounds)
        dask_vs = med(r["dask"]["wall"] / r["pool"]["wall"] - 1 for r in rounds)
        print(f"serial               {t_serial:7.2f} s   ({per_trial:.2f} s median per trial, "
              f"{rounds[0]['serial']['outcomes']})")
        print(f"process pool         {t_pool:7.2f} s   speed-up {speedup:4.2f} x (incl. starting workers)")
        print(f"Dask LocalCluster    {t_dask:7.2f} s   {100 * dask_vs:+5.1f} % vs pool "
              f"(+ {med(r['dask']['start'] for r in rounds):.2f} s to start the cluster)")
        print(f"bit-identical        {all(r['same'] for r in rounds)}")
        full, npz, commit = _store_cost(tmp)
        print(f"store per trial      {full:7.2f} ms  (npz write + rename {npz:.2f} ms, row commit {commit:.2f} ms; "
              f"1800-tick series, median of 200)")


if __name__ == "__main__":
    main()
