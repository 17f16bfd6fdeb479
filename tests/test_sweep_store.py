"""The sweep store: one committed SQLite row per trial, its npz series, resume."""

from __future__ import annotations

import sqlite3

import numpy as np
import pytest

from sim.sweep.spec import spec_from_dict
from sim.sweep.store import METRICS, ResultStore, SweepStoreError

FLAT = {"scenario": "none", "axes": {"seed": [0, 1, 2], "cycles": 0.2}}


def _record(key, outcome="stuck", n=50, seed=0):
    g = np.random.default_rng(seed)
    return {"key": key, "outcome": outcome, "reason": "", "wall_time": 0.1, "versions": {"mujoco": "x"},
            "metrics": {"time_to_success": None, "max_head_height": 0.07, "speed_bl_per_cycle": 0.2,
                        "final_head_x": 0.3, "far_x": 0.4, "top_height": 0.1, "sim_time": 1.0, "ticks": n},
            "series": {"time": np.linspace(0, 1, n), "head": g.normal(size=(n, 3)),
                       "centre": g.normal(size=(n, 3))}}


def test_record_commits_a_row_and_an_npz_series(tmp_path):
    db = tmp_path / "r.db"
    with ResultStore(db) as store:
        assert store.conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        rec = _record("k1")
        assert store.record(rec, grid={"height": 0.1}, draws={"mu": 0.5}, config={"a": 1}, run=1) == "inserted"
        row = store.row("k1")
        assert row["outcome"] == "stuck" and row["success"] == 0 and row["attempt"] == 1
        assert row["grid"] == {"height": 0.1} and row["draws"] == {"mu": 0.5} and row["config"] == {"a": 1}
        assert row["series"] == "r.db.series/k1.npz" and row["wall_time"] == 0.1
        assert all(k in row for k in METRICS)
        series = store.series("k1")
        for k in ("time", "head", "centre"):
            assert np.array_equal(series[k], rec["series"][k])
    assert sorted(p.name for p in (tmp_path / "r.db.series").iterdir()) == ["k1.npz"]   # no temp files
    # committed: another connection sees it at once
    assert sqlite3.connect(db).execute("SELECT COUNT(*) FROM trials").fetchone()[0] == 1


def test_a_repeated_key_keeps_the_first_result_and_counts_the_attempt(tmp_path):
    with ResultStore(tmp_path / "r.db") as store:
        store.record(_record("k", "stuck"), grid={}, draws={}, config={})
        assert store.record(_record("k", "success", seed=1), grid={}, draws={}, config={}) == "repeated"
        row = store.row("k")
        assert row["outcome"] == "stuck" and row["attempt"] == 2 and len(store) == 1


def test_errors_have_no_series_and_can_be_replaced(tmp_path):
    from sim.sweep.worker import error_record
    with ResultStore(tmp_path / "r.db") as store:
        store.record(error_record("k", "DesignError: bad"), grid={}, draws={}, config={})
        row = store.row("k")
        assert row["outcome"] == "error" and row["reason"] == "DesignError: bad" and row["series"] is None
        assert store.error_keys() == {"k"} and store.series("k") is None
        assert store.record(_record("k"), grid={}, draws={}, config={}, replace_error=True) == "replaced"
        row = store.row("k")
        assert row["outcome"] == "stuck" and row["attempt"] == 2 and store.error_keys() == set()


def test_a_database_from_before_a_metric_existed_reads_and_takes_new_rows(tmp_path):
    from sim.sweep import store as store_module
    db = tmp_path / "old.db"
    old = store_module._SCHEMA.replace("    summit_height REAL,\n    summit_time REAL,\n", "")
    assert "summit" not in old
    conn = sqlite3.connect(db)
    conn.executescript(old)
    conn.execute("INSERT INTO meta(name, value) VALUES ('schema', ?)", (store_module.SCHEMA_VERSION,))
    conn.execute("INSERT INTO trials(key, outcome, success, grid, draws, config, versions, finished_at) "
                 "VALUES ('old', 'success', 1, '{}', '{}', '{}', '{}', 0.0)")
    conn.commit()
    conn.close()
    with ResultStore(db, create=False) as reader:
        row = reader.row("old")
        assert row["outcome"] == "success" and row["summit_time"] is None and row["summit_height"] is None
    with ResultStore(db) as writer:
        rec = _record("new")
        rec["metrics"].update(summit_height=0.18, summit_time=41.8)
        writer.record(rec, grid={}, draws={}, config={})
        assert writer.row("new")["summit_time"] == 41.8 and writer.row("old")["summit_time"] is None


def test_opening_what_is_not_a_results_database(tmp_path):
    with pytest.raises(SweepStoreError, match="no such results database"):
        ResultStore(tmp_path / "missing.db", create=False)
    (tmp_path / "text.db").write_text("not sqlite at all, just some text" * 100)
    with pytest.raises(SweepStoreError, match="not a climbcap sweep database"):
        ResultStore(tmp_path / "text.db", create=False)
    sqlite3.connect(tmp_path / "other.db").execute("CREATE TABLE x (a)")
    with pytest.raises(SweepStoreError, match="no trials table"):
        ResultStore(tmp_path / "other.db", create=False)
    c = sqlite3.connect(tmp_path / "foreign.db")
    c.execute("CREATE TABLE trials (x)")
    c.commit()
    c.close()
    before = (tmp_path / "foreign.db").read_bytes()
    for create in (True, False):       # refused before anything is written (a sweep would add columns)
        with pytest.raises(SweepStoreError, match=r"not a climbcap sweep database \(its trials table has no "
                                                  r"key, outcome, .* columns\)"):
            ResultStore(tmp_path / "foreign.db", create=create)
    assert (tmp_path / "foreign.db").read_bytes() == before
    with pytest.raises(SweepStoreError, match="no trials table"):
        ResultStore(tmp_path / "other.db")
    with ResultStore(tmp_path / "newer.db") as store:
        store.conn.execute("UPDATE meta SET value='99' WHERE name='schema'")
    for create in (True, False):
        with pytest.raises(SweepStoreError, match="has schema 99, this climbcap reads 1"):
            ResultStore(tmp_path / "newer.db", create=create)
    with pytest.raises(SweepStoreError, match="is a directory"):
        ResultStore(tmp_path)
    with pytest.raises(SweepStoreError, match="does not exist"):
        ResultStore(tmp_path / "nowhere" / "r.db")


def test_resume_skips_recorded_trials_and_runs_only_new_ones(tmp_path):
    from sim.sweep.runner import run_sweep
    db = tmp_path / "r.db"
    first = run_sweep(spec_from_dict(FLAT), db)
    assert (first.planned, first.skipped, first.ran) == (3, 0, 3) and first.outcomes == {"walked": 3}
    again = run_sweep(spec_from_dict(FLAT), db)
    assert (again.skipped, again.ran, again.run_id) == (3, 0, None)
    more = run_sweep(spec_from_dict({"scenario": "none", "axes": {"seed": [0, 1, 2, 3, 4], "cycles": 0.2}}), db)
    assert (more.skipped, more.ran) == (3, 2)
    with ResultStore(db, create=False) as store:
        rows = store.rows()
        assert len(rows) == 5 and all(r["attempt"] == 1 for r in rows)
        assert [r["run"] for r in rows] == [first.run_id] * 3 + [more.run_id] * 2
        runs = store.runs()
        assert [r["status"] for r in runs] == ["finished", "finished"]
        assert runs[0]["spec"]["axes"][0]["name"] == "seed" and runs[1]["skipped"] == 3
        assert all((tmp_path / r["series"]).exists() for r in rows)
        s = store.series(rows[0]["key"])
        assert s["time"].shape[0] == rows[0]["ticks"] and s["head"].shape == (rows[0]["ticks"], 3)
