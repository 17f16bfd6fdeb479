"""Sweeps on Dask distributed: a real LocalCluster (2 worker processes, 1 thread each);
a worker SIGKILLed mid-sweep leaves no hole, results equal the serial engine's, and
``climbcap sweep --scheduler`` runs on it."""

from __future__ import annotations

import json
import os
import signal

import pytest

from cli_run import run
from sim.sweep.engines import DaskEngine, SerialEngine
from sim.sweep.runner import run_sweep
from sim.sweep.spec import spec_from_dict
from sim.sweep.store import METRICS, ResultStore

distributed = pytest.importorskip("distributed")

FLAT = {"scenario": "none", "axes": {"seed": "range(10)", "cycles": 1.0}}


@pytest.fixture(scope="module")
def cluster():
    import logging
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                                  silence_logs=logging.CRITICAL) as c:
        yield c


@pytest.fixture(scope="module")
def client(cluster):
    with distributed.Client(cluster) as c:
        yield c


def _rows(db):
    with ResultStore(db, create=False) as store:
        return {r["key"]: r for r in store.rows()}


def test_a_killed_dask_worker_leaves_no_hole(tmp_path, client):
    spec = spec_from_dict(FLAT)
    engine = DaskEngine(client)
    killed = []

    def on_record(record):
        busy = [addr for addr, keys in client.processing().items() if keys] if not killed else []
        if busy:
            pid = client.run(os.getpid, workers=[busy[0]])[busy[0]]
            os.kill(pid, signal.SIGKILL)            # mid-trial: its task must run again elsewhere
            killed.append(busy[0])

    summary = run_sweep(spec, tmp_path / "d.db", engine=engine, on_record=on_record)
    assert killed and summary.ran == 10 and summary.outcomes == {"walked": 10}
    rows = _rows(tmp_path / "d.db")
    assert set(rows) == set(spec.plan().keys)
    assert all(r["attempt"] == 1 and r["outcome"] == "walked" for r in rows.values())
    # bit-identical to the serial engine
    serial = run_sweep(spec_from_dict({"scenario": "none", "axes": {"seed": [0, 7], "cycles": 1.0}}),
                       tmp_path / "s.db", engine=SerialEngine())
    assert serial.ran == 2
    for k, r in _rows(tmp_path / "s.db").items():
        assert {m: r[m] for m in METRICS if m != "wall_time"} == \
               {m: rows[k][m] for m in METRICS if m != "wall_time"}


def test_sweep_command_on_a_running_scheduler(tmp_path, cluster, capsys):
    (tmp_path / "s.toml").write_text('scenario = "box:0.05"\n[axes]\nseed = [0, 1, 2]\ncycles = 0.3\n'
                                     'legs.length = [0.08, -0.01]\n')
    code, out, err = run(capsys, "sweep", str(tmp_path / "s.toml"), "--db", str(tmp_path / "r.db"),
                         "--scheduler", cluster.scheduler_address, "--json")
    assert code == 0, err
    s = json.loads(out)
    assert s["ran"] == 6 and s["outcomes"]["error"] == 3 and s["engine"].startswith("Dask scheduler")
    assert "3 of 6 planned trials have invalid parameters" in err
    assert all(e["reason"].startswith("DesignError: legs.length") for e in s["errors"])


def test_dask_local_engine_starts_and_stops_a_cluster(tmp_path):
    engine = DaskEngine(local_workers=1)
    try:
        assert engine.description == "Dask LocalCluster (1 worker, 1 thread each)"
        summary = run_sweep(spec_from_dict({"scenario": "none", "axes": {"cycles": 0.2}}), tmp_path / "l.db",
                            engine=engine)
        assert summary.outcomes == {"walked": 1}
    finally:
        engine.close()


def test_an_interrupted_dask_sweep_keeps_what_came_back(tmp_path, client):
    """Ctrl-C while trials have come back but are not yet handed over: they are stored;
    the long trial still running is cancelled, and the run is "interrupted"."""
    import time

    from sim.sweep.runner import run_sweeps
    long = spec_from_dict({"name": "long", "scenario": "none", "axes": {"seed": 0, "cycles": 400.0}})
    short = spec_from_dict({"name": "short", "scenario": "none", "axes": {"seed": "range(5)", "cycles": 0.2}})
    seen = []

    def on_record(record):
        seen.append(record["key"])
        if len(seen) == 2:
            time.sleep(1.5)                # the other worker finishes short trials meanwhile
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweeps([long, short], tmp_path / "i.db", engine=DaskEngine(client), on_record=on_record)
    rows = _rows(tmp_path / "i.db")
    assert set(rows) == set(seen) and len(seen) > 2 and long.plan().keys[0] not in rows
    with ResultStore(tmp_path / "i.db", create=False) as store:
        assert {r["status"] for r in store.runs()} == {"interrupted"}
