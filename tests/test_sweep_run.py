"""Running sweeps: serial vs process pool bit for bit, trials that raise, a crashed worker,
a SIGKILLed sweep resumed, and the ``climbcap sweep / results export / report`` commands.
Trials are 0.2 to 1 gait cycles (0.05 to 0.2 s each)."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest

from cli_run import run
from sim.sweep.engines import ProcessEngine, SerialEngine
from sim.sweep.runner import run_sweep, run_sweeps
from sim.sweep.spec import spec_from_dict
from sim.sweep.store import METRICS, ResultStore

MIXED = {"scenario": "box", "axes": {"height": [0.03, 0.05], "controller": ["feedback", "open-loop-flat"],
                                     "seed": [0, 1], "cycles": 0.3, "mu": "uniform(0.45,0.55)"}}
_COMPARED = [m for m in METRICS if m != "wall_time"] + ["outcome", "reason", "config", "grid", "draws"]


def _rows(db):
    with ResultStore(db, create=False) as store:
        return {r["key"]: r for r in store.rows()}, store


def _assert_one_error_line(code, out, err, *needles):
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("climbcap: error: "), err
    for n in needles:
        assert n in lines[0], (n, err)


def test_serial_and_two_workers_give_bit_identical_results(tmp_path):
    spec = spec_from_dict(MIXED)
    serial = run_sweep(spec, tmp_path / "serial.db", engine=SerialEngine())
    with ProcessEngine(2) as engine:
        pooled = run_sweep(spec, tmp_path / "pool.db", engine=engine)
        assert engine.crashes == 0
    assert serial.ran == pooled.ran == 8 and serial.outcomes == pooled.outcomes
    a, sa = _rows(tmp_path / "serial.db")
    b, _ = _rows(tmp_path / "pool.db")
    assert set(a) == set(b) == set(spec.plan().keys)
    with ResultStore(tmp_path / "serial.db", create=False) as s1, \
            ResultStore(tmp_path / "pool.db", create=False) as s2:
        for k in a:
            assert {c: a[k][c] for c in _COMPARED} == {c: b[k][c] for c in _COMPARED}
            x, y = s1.series(k), s2.series(k)
            assert all(np.array_equal(x[n], y[n]) for n in ("time", "head", "centre"))


def test_sweeps_run_as_one_batch_longest_first_each_its_own_run(tmp_path):
    short = spec_from_dict({"name": "short", "scenario": "box", "axes": {"height": 0.03, "seed": [0, 1],
                                                                        "cycles": 0.2}})
    long = spec_from_dict({"name": "long", "scenario": "box", "axes": {"height": 0.03, "seed": [0, 1],
                                                                      "cycles": 0.4}})
    order = []
    db = tmp_path / "batch.db"
    runs = run_sweeps([short, long], db, engine=SerialEngine(), on_record=lambda r: order.append(r["key"]))
    assert [r.name for r in runs] == ["short", "long"] and [r.ran for r in runs] == [2, 2]
    assert order == long.plan().keys + short.plan().keys          # longest first, then plan order
    with ResultStore(db, create=False) as store:
        assert [(r["name"], r["status"]) for r in store.runs()] == [("short", "finished"), ("long", "finished")]
    again = run_sweeps([short, long], db, engine=SerialEngine())
    assert [(r.ran, r.skipped, r.run_id) for r in again] == [(0, 2, None), (0, 2, None)]


def test_a_trial_that_raises_is_an_error_and_the_sweep_goes_on(tmp_path):
    spec = spec_from_dict({"scenario": "none", "axes": {"legs.length": [0.08, -0.01, 0.085], "cycles": 0.2}})
    with ProcessEngine(2) as engine:
        summary = run_sweep(spec, tmp_path / "e.db", engine=engine)
    assert summary.outcomes == {"walked": 2, "error": 1}
    rows, _ = _rows(tmp_path / "e.db")
    bad = [r for r in rows.values() if r["outcome"] == "error"]
    assert len(bad) == 1 and bad[0]["grid"]["legs.length"] == -0.01
    assert bad[0]["reason"] == "DesignError: legs.length must be > 0 m, got -0.01"
    assert bad[0]["series"] is None and bad[0]["wall_time"] is not None
    assert summary.errors == [(bad[0]["key"], bad[0]["reason"])]
    # --retry-errors runs it again (still an error: the row is replaced, attempt counts up)
    again = run_sweep(spec, tmp_path / "e.db", retry_errors=True)
    assert again.ran == 1
    assert _rows(tmp_path / "e.db")[0][bad[0]["key"]]["attempt"] == 2


def test_a_killed_pool_worker_is_replaced_and_its_trials_rerun(tmp_path):
    spec = spec_from_dict({"scenario": "none", "axes": {"seed": "range(8)", "cycles": 1.0}})
    killed = []
    with ProcessEngine(2) as engine:
        def on_record(record):
            if not killed:
                pid = engine.worker_pids()[0]
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
        summary = run_sweep(spec, tmp_path / "k.db", engine=engine, on_record=on_record)
        assert engine.crashes >= 1
    assert killed and summary.ran == 8 and summary.outcomes == {"walked": 8}
    rows, _ = _rows(tmp_path / "k.db")
    assert set(rows) == set(spec.plan().keys)
    assert all(r["attempt"] == 1 and r["outcome"] == "walked" for r in rows.values())
    assert any(r["retries"] >= 1 for r in rows.values())


@pytest.mark.parametrize("stop, status", [(KeyboardInterrupt, "interrupted"), (RuntimeError, "failed")])
def test_a_stopped_sweep_keeps_what_came_back_and_ends_its_workers_at_once(tmp_path, stop, status):
    """Ctrl-C to the sweep process alone (``kill -INT``, a batch scheduler), or a failure
    in it: every trial that came back is stored, the workers end at once (not after
    finishing trials whose results the pool would drop), and each run says how it ended."""
    long = spec_from_dict({"name": "long", "scenario": "none", "axes": {"seed": 0, "cycles": 400.0}})
    short = spec_from_dict({"name": "short", "scenario": "none", "axes": {"seed": "range(5)", "cycles": 0.2}})
    seen, pids = [], []
    db = tmp_path / "stopped.db"
    with ProcessEngine(2) as engine:
        def on_record(record):
            seen.append(record["key"])
            pids[:] = pids or engine.worker_pids()
            if len(seen) == 2:
                time.sleep(1.5)            # the other worker finishes short trials meanwhile
                raise stop("stop")
        with pytest.raises(stop):
            run_sweeps([long, short], db, engine=engine, on_record=on_record)
        alive = []
        for pid in pids:
            try:
                os.kill(pid, 0)
                alive.append(pid)
            except ProcessLookupError:
                pass
        assert len(pids) == 2 and not alive, "the workers outlived the stopped sweep"
    rows, store = _rows(db)
    assert set(rows) == set(seen) and long.plan().keys[0] not in rows
    assert len(seen) > 2 if stop is KeyboardInterrupt else len(seen) == 2    # an interrupt hands over what came back
    with ResultStore(db, create=False) as store:
        assert [(r["name"], r["status"]) for r in store.runs()] == [("long", status), ("short", status)]


def _count(db) -> int:
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=5) as c:
            return c.execute("SELECT COUNT(*) FROM trials").fetchone()[0]
    except sqlite3.OperationalError:
        return 0


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
        return True
    except ProcessLookupError:
        return False


def test_sigkill_mid_sweep_then_rerun_loses_and_repeats_nothing(tmp_path):
    spec = tmp_path / "kill.toml"
    spec.write_text('scenario = "none"\n[axes]\nseed = "range(24)"\ncycles = 1.0\n')
    db = tmp_path / "kill.db"
    cmd = [sys.executable, "-m", "climbcap.cli", "sweep", str(spec), "--db", str(db), "--workers", "2",
           "--no-progress"]
    log = open(tmp_path / "killed.log", "wb")
    proc = subprocess.Popen(cmd, stdout=log, stderr=log, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while _count(db) < 4:
            assert proc.poll() is None, (tmp_path / "killed.log").read_text()
            assert time.monotonic() < deadline, "no trial committed in time"
            time.sleep(0.01)
        os.kill(proc.pid, signal.SIGKILL)
        assert proc.wait(timeout=30) == -signal.SIGKILL
        deadline = time.monotonic() + 20        # the orphaned workers notice and exit
        while _group_alive(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _group_alive(proc.pid), "pool workers outlived the killed sweep"
    finally:
        log.close()
        if _group_alive(proc.pid):
            os.killpg(proc.pid, signal.SIGKILL)
    before, _ = _rows(db)
    assert 4 <= len(before) < 24
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert f"{len(before)} already in" in done.stdout
    after, store = _rows(db)
    from sim.sweep.spec import load_spec
    assert set(after) == set(load_spec(spec).plan().keys) and len(after) == 24
    assert all(r["attempt"] == 1 for r in after.values())                 # none ran twice
    for k, r in before.items():                                           # none lost or redone
        assert (after[k]["run"], after[k]["finished_at"]) == (r["run"], r["finished_at"])
    new = [r for k, r in after.items() if k not in before]
    assert len(new) == 24 - len(before) and {r["run"] for r in new} == {max(r["run"] for r in before.values()) + 1}
    assert all((tmp_path / r["series"]).exists() for r in after.values())


# ------------------------------------------------------------------ the commands
SPEC = """\
name = "cli test"
scenario = "box"
[axes]
height = [0.03, 0.05]
controller = ["feedback", "open-loop"]
cycles = 0.3
seed = [0, 1]
[bound]
mu = "uniform(0.3,0.6)"
samples = 20
"""


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    """``climbcap sweep`` of SPEC (8 trials), serial, run once."""
    import contextlib
    import io

    from climbcap.cli import main
    d = tmp_path_factory.mktemp("cli")
    (d / "s.toml").write_text(SPEC)
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["sweep", str(d / "s.toml"), "--db", str(d / "r.db"), "--workers", "1", "--json"]) == 0
    return d, json.loads(buf.getvalue())


def test_sweep_command_json_summary_and_resume(swept, capsys):
    d, s = swept
    assert s["planned"] == 8 and s["ran"] == 8 and s["skipped"] == 0 and s["name"] == "cli test"
    assert sum(s["outcomes"].values()) == 8 and s["engine"] == "serial (in-process)"
    code, out, err = run(capsys, "sweep", str(d / "s.toml"), "--db", str(d / "r.db"), "--workers", "1")
    assert code == 0 and "8 already in" in out and "0 ran" in out, out + err
    code, out, _ = run(capsys, "sweep", str(d / "s.toml"), "--out", str(d / "r.db"), "--dry-run")   # --out = --db
    assert code == 0 and "8 trials (height 2 x controller 2 x seed 2)" in out and "8 already in" in out


def test_a_dry_run_counts_what_retry_errors_would_run(tmp_path, capsys):
    (tmp_path / "e.toml").write_text('scenario = "none"\n[axes]\n"legs.length" = [0.08, -0.01]\ncycles = 0.2\n')
    argv = ["sweep", str(tmp_path / "e.toml"), "--db", str(tmp_path / "e.db"), "--workers", "1", "--no-progress"]
    assert run(capsys, *argv)[0] == 0                       # one walks, one is an error
    code, out, _ = run(capsys, *argv, "--dry-run")
    assert code == 0 and "2 already in" in out and "0 to run" in out, out
    code, out, _ = run(capsys, *argv, "--dry-run", "--retry-errors")
    assert code == 0 and "1 already in" in out and "1 to run" in out, out
    code, out, _ = run(capsys, *argv, "--retry-errors")
    assert code == 0 and "1 already in" in out and "1 ran" in out, out


def test_export_csv_and_parquet_read_back_with_pandas(swept, capsys):
    import pandas as pd
    d, _ = swept
    assert run(capsys, "results", "export", str(d / "r.db"), "--csv", str(d / "r.csv"))[0] == 0
    assert run(capsys, "results", "export", str(d / "r.db"), "--parquet", str(d / "r.parquet"))[0] == 0
    for frame in (pd.read_csv(d / "r.csv"), pd.read_parquet(d / "r.parquet")):
        assert len(frame) == 8
        assert {"height", "controller", "seed", "cycles", "key", "outcome", "success", "max_head_height",
                "speed_bl_per_cycle", "far_x", "top_height", "wall_time", "attempt", "config"} <= set(frame.columns)
        assert sorted(frame["height"].unique()) == [0.03, 0.05]
        assert set(frame["controller"]) == {"feedback", "open-loop"}
        assert frame["max_head_height"].dtype == float and (frame["attempt"] == 1).all()
        assert json.loads(frame["config"].iloc[0])["obstacle"].startswith("box:height=")


def test_report_command_writes_markdown_json_and_png(swept, capsys):
    d, _ = swept
    code, out, err = run(capsys, "report", str(d / "r.db"), "-o", str(d / "rep"))
    assert code == 0, err
    assert "## controller = feedback" in out and "## controller = open-loop" in out
    assert "predicted H_max (climbcap.bounds.analyze): 24.84 cm" in out
    assert "probabilistic bound: mu ~ uniform(0.3,0.6) (20 draws)" in out
    for ext in (".md", ".json", ".png"):
        assert (d / f"rep{ext}").stat().st_size > 0
    data = json.loads((d / "rep.json").read_text())
    assert data["trials"] == 8 and [g["axes"] for g in data["groups"]] == [{"controller": "feedback"},
                                                                           {"controller": "open-loop"}]
    assert all(sum(h["n"] + h["excluded"] for h in g["heights"]) == 4 for g in data["groups"])
    code, out, _ = run(capsys, "report", str(d / "r.db"), "-o", str(d / "rep2"), "--by", "", "--mu",
                       "normal(0.5,0)", "--json", "--no-plot")
    data = json.loads(out)
    assert code == 0 and len(data["groups"]) == 1 and not (d / "rep2.png").exists()
    assert data["groups"][0]["bound"]["distributions"] == {"mu": "normal(0.5,0.0)"}


@pytest.mark.parametrize("argv, needles", [
    (["sweep", "{d}/missing.toml"], ["missing.toml: no such file"]),
    (["sweep", "{d}/bad.toml"], ["bad.toml: axes.height has no values"]),
    (["sweep", "{d}/s.toml", "--workers", "0"], ["--workers must be an integer >= 1, or -1"]),
    (["sweep", "{d}/s.toml", "--workers", "2", "--dask-local", "2"], ["--workers and --dask-local"]),
    (["sweep", "{d}/s.toml", "--dask-local", "x"], ["--dask-local must be an integer"]),
    (["sweep", "{d}/s.toml", "--db", "{d}/nowhere/r.db"], ["does not exist"]),
    (["results", "export", "{d}/r.db"], ["exactly one of --csv FILE and --parquet FILE"]),
    (["results", "export", "{d}/missing.db", "--csv", "{d}/x.csv"], ["missing.db: no such results database"]),
    (["report", "{d}/missing.db"], ["no such results database"]),
    (["report", "{d}/r.db", "--by", "mu"], ["--by mu: not a grid axis"]),
    (["report", "{d}/r.db", "--mu", "uniform(1)"], ["--mu: cannot read"]),
    (["report", "{d}/r.db", "--tolerance", "legs.lenght=normal(0.08,0.001)"], ["not a real-valued design field"]),
    (["report", "{d}/r.db", "--samples", "0"], ["--samples must be an integer >= 1"]),
])
def test_bad_input_is_one_error_line_before_anything_runs(swept, capsys, monkeypatch, argv, needles):
    d, _ = swept
    (d / "bad.toml").write_text('scenario = "box"\n[axes]\nheight = []\n')
    import sim.sweep.worker as worker
    monkeypatch.setattr(worker, "run_one", lambda *a: pytest.fail("a trial ran before the error"))
    code, out, err = run(capsys, *[a.format(d=d) for a in argv])
    _assert_one_error_line(code, out, err, *needles)
    assert not (d / "missing.db").exists()


def test_help_lists_the_commands_and_the_parser_stays_light(capsys):
    code, out, _ = run(capsys, "--help")
    assert code == 0 and all(c in out for c in ("sweep", "results", "report"))
    code, out, _ = run(capsys, "sweep", "--help")
    assert code == 0 and all(w in out for w in ("--workers", "--dask-local", "--scheduler", "resumes"))
    probe = ("import sys; from climbcap.cli import build_parser; build_parser(); "
             "print(sorted(m for m in ('mujoco', 'pinocchio', 'dask', 'distributed', 'pandas', 'pyarrow', "
             "'scipy', 'matplotlib', 'sim.trial') if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout.strip() == "[]", proc.stdout + proc.stderr
