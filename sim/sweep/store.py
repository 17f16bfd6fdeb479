"""The durable store of a sweep: one SQLite row per finished trial, keyed by its hash.

``results.db`` (WAL mode, ``synchronous=NORMAL``: a committed row survives the sweep
process being killed at any point) holds the table ``trials``: the key, outcome, reason,
the metrics (``time_to_success``, ``max_head_height``, ``speed_bl_per_cycle``,
``final_head_x``, ``far_x``, ``top_height``, ``summit_height``, ``summit_time``,
``top_time``, ``sim_time``, ``ticks``, ``wall_time``), the
trial's grid values and draws (JSON), its full configuration and versions (JSON), the
path of its time series (relative to the database's folder), the run that recorded it,
``attempt`` (how many times the key was recorded: 1 unless a finished trial ran again)
and ``retries`` (resubmissions after a crashed worker). The table ``runs`` has one row per
``climbcap sweep`` invocation (the spec, the engine, counts, times). A database written
before a metric existed gets its column (empty for the old rows) when a sweep opens it;
readers see such a column as empty.

Time series go to ``<db>.series/<key>.npz`` (compressed: ``time`` (T,), ``head`` (T, 3),
``centre`` (T, 3)), written to a temporary file and renamed before the row is committed,
so a committed row always has its file and a killed sweep leaves no half-written one.

Only the sweep's parent process writes; readers (reports, exports) may read while a
sweep runs.
"""

from __future__ import annotations

import json
import os
import sqlite3
import time
from pathlib import Path

from climbcap.errors import ClimbcapError

__all__ = ["ResultStore", "SweepStoreError", "METRICS", "SCHEMA_VERSION"]

SCHEMA_VERSION = "1"
METRICS = ("time_to_success", "max_head_height", "speed_bl_per_cycle", "final_head_x", "far_x",
           "top_height", "summit_height", "summit_time", "top_time", "sim_time", "ticks", "wall_time")
_JSON = ("grid", "draws", "config", "versions")
_COLUMNS = ("key", "outcome", "reason", "success", *METRICS, *_JSON, "series", "run", "attempt",
            "retries", "finished_at")

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (name TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    started_at REAL NOT NULL,
    finished_at REAL,
    name TEXT,
    spec TEXT,
    engine TEXT,
    planned INTEGER,
    skipped INTEGER,
    versions TEXT,
    status TEXT
);
CREATE TABLE IF NOT EXISTS trials (
    key TEXT PRIMARY KEY,
    outcome TEXT NOT NULL,
    reason TEXT NOT NULL DEFAULT '',
    success INTEGER NOT NULL,
    time_to_success REAL,
    max_head_height REAL,
    speed_bl_per_cycle REAL,
    final_head_x REAL,
    far_x REAL,
    top_height REAL,
    summit_height REAL,
    summit_time REAL,
    top_time REAL,
    sim_time REAL,
    ticks INTEGER,
    wall_time REAL,
    grid TEXT NOT NULL,
    draws TEXT NOT NULL,
    config TEXT NOT NULL,
    versions TEXT NOT NULL,
    series TEXT,
    run INTEGER,
    attempt INTEGER NOT NULL DEFAULT 1,
    retries INTEGER NOT NULL DEFAULT 0,
    finished_at REAL NOT NULL
);
"""


class SweepStoreError(ClimbcapError, RuntimeError):
    """A results database is missing, unreadable or not a climbcap sweep database."""

    def __init__(self, path: object, message: str):
        self.path = path
        super().__init__(f"{path}: {message}")


def _dumps(obj) -> str:
    from .keys import canonical_json
    return canonical_json(obj)


class ResultStore:
    """A sweep's results database (see module docs). ``create=False`` opens an existing
    one only (reports, exports); a context manager closes it."""

    def __init__(self, path: str | Path, *, create: bool = True):
        self.path = Path(path)
        if not create:
            if not self.path.exists():
                raise SweepStoreError(self.path, "no such results database")
            if self.path.is_dir():
                raise SweepStoreError(self.path, "is a directory, not a results database")
        elif self.path.is_dir():
            raise SweepStoreError(self.path, "is a directory; give a database file name, e.g. results.db")
        elif not self.path.parent.is_dir():
            raise SweepStoreError(self.path, f"directory {self.path.parent} does not exist")
        try:
            self.conn = sqlite3.connect(self.path, timeout=30.0, isolation_level=None)
            self.conn.execute("PRAGMA synchronous=NORMAL")
            self.conn.execute("PRAGMA busy_timeout=30000")
            names = {r[0] for r in self.conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        except sqlite3.DatabaseError as exc:
            raise SweepStoreError(self.path, f"is not a climbcap sweep database ({exc})") from None
        if names or not create:        # an existing database: ours, before anything is written to it
            self._refuse_foreign(names)
            row = self.conn.execute("SELECT value FROM meta WHERE name='schema'").fetchone() \
                if "meta" in names else None
            if row is not None and row[0] != SCHEMA_VERSION:
                self.conn.close()
                raise SweepStoreError(self.path, f"has schema {row[0]}, this climbcap reads {SCHEMA_VERSION}")
        if create:
            self.conn.execute("PRAGMA journal_mode=WAL")
            self.conn.executescript(_SCHEMA)
            self.conn.execute("INSERT OR IGNORE INTO meta(name, value) VALUES ('schema', ?)", (SCHEMA_VERSION,))
        have = {r[1] for r in self.conn.execute("PRAGMA table_info(trials)")}
        missing = [k for k in METRICS if k not in have]
        if create:
            for k in missing:          # a database from before the metric existed
                self.conn.execute(f"ALTER TABLE trials ADD COLUMN {k} {'INTEGER' if k == 'ticks' else 'REAL'}")
            missing = []
        self._select = ", ".join(f"NULL AS {k}" if k in missing else k for k in _COLUMNS)

    def _refuse_foreign(self, names: set) -> None:
        """Raise :class:`SweepStoreError` (connection closed) unless the tables ``names``
        hold a climbcap ``trials`` table (every column but metrics added since)."""
        problem = None
        if "trials" not in names:
            problem = "no trials table"
        else:
            have = {r[1] for r in self.conn.execute("PRAGMA table_info(trials)")}
            lacking = [c for c in _COLUMNS if c not in METRICS and c not in have]
            if lacking:
                problem = f"its trials table has no {', '.join(lacking)} column{'s' if len(lacking) > 1 else ''}"
        if problem is not None:
            self.conn.close()
            raise SweepStoreError(self.path, f"is not a climbcap sweep database ({problem})")

    # ------------------------------------------------------------ plumbing
    def close(self) -> None:
        self.conn.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    @property
    def series_dir(self) -> Path:
        return self.path.with_name(self.path.name + ".series")

    def __len__(self) -> int:
        return self.conn.execute("SELECT COUNT(*) FROM trials").fetchone()[0]

    def keys(self) -> set[str]:
        return {r[0] for r in self.conn.execute("SELECT key FROM trials")}

    def error_keys(self) -> set[str]:
        return {r[0] for r in self.conn.execute("SELECT key FROM trials WHERE outcome='error'")}

    # ------------------------------------------------------------ runs
    def begin_run(self, *, name: str, spec: dict, engine: str, planned: int, skipped: int,
                  versions: dict) -> int:
        cur = self.conn.execute(
            "INSERT INTO runs(started_at, name, spec, engine, planned, skipped, versions, status) "
            "VALUES (?, ?, ?, ?, ?, ?, ?, 'running')",
            (time.time(), name, json.dumps(spec), engine, planned, skipped, _dumps(versions)))
        return int(cur.lastrowid)

    def end_run(self, run: int, status: str = "finished") -> None:
        self.conn.execute("UPDATE runs SET finished_at=?, status=? WHERE id=?", (time.time(), status, run))

    def runs(self) -> list[dict]:
        cur = self.conn.execute("SELECT * FROM runs ORDER BY id")
        names = [d[0] for d in cur.description]
        out = []
        for r in cur.fetchall():
            row = dict(zip(names, r))
            for k in ("spec", "versions"):
                row[k] = json.loads(row[k]) if row[k] else None
            out.append(row)
        return out

    # ------------------------------------------------------------ trials
    def _write_series(self, key: str, series: dict) -> str:
        import numpy as np
        folder = self.series_dir
        folder.mkdir(exist_ok=True)
        final = folder / f"{key}.npz"
        tmp = folder / f".{key}.{os.getpid()}.tmp"
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, time=series["time"], head=series["head"], centre=series["centre"])
        os.replace(tmp, final)
        return f"{folder.name}/{final.name}"

    def record(self, record: dict, *, grid: dict, draws: dict, config: dict, run: int | None = None,
               retries: int = 0, replace_error: bool = False) -> str:
        """Commit one finished trial. Returns ``"inserted"``; ``"replaced"`` when it
        overwrote an ``error`` row (``replace_error``); ``"repeated"`` when the key was
        already recorded (the first result is kept and its ``attempt`` counts up)."""
        key = record["key"]
        c = self.conn
        c.execute("BEGIN IMMEDIATE")
        try:
            row = c.execute("SELECT outcome FROM trials WHERE key=?", (key,)).fetchone()
            if row is not None and not (replace_error and row[0] == "error"):
                c.execute("UPDATE trials SET attempt = attempt + 1 WHERE key=?", (key,))
                c.execute("COMMIT")
                return "repeated"
            series = self._write_series(key, record["series"]) if record.get("series") is not None else None
            m = record.get("metrics") or {}
            values = {
                "key": key, "outcome": record["outcome"], "reason": record.get("reason") or "",
                "success": int(record["outcome"] == "success"),
                **{k: m.get(k) for k in METRICS if k != "wall_time"},
                "wall_time": record.get("wall_time"),
                "grid": _dumps(grid), "draws": _dumps(draws), "config": _dumps(config),
                "versions": _dumps(record.get("versions") or {}), "series": series, "run": run,
                "retries": int(retries), "finished_at": time.time(),
            }
            if row is None:
                cols = list(values)
                c.execute(f"INSERT INTO trials({', '.join(cols)}) VALUES ({', '.join('?' * len(cols))})",
                          [values[k] for k in cols])
                status = "inserted"
            else:
                cols = [k for k in values if k != "key"]
                c.execute(f"UPDATE trials SET {', '.join(f'{k}=?' for k in cols)}, attempt = attempt + 1 "
                          f"WHERE key=?", [values[k] for k in cols] + [key])
                status = "replaced"
            c.execute("COMMIT")
            return status
        except BaseException:
            c.execute("ROLLBACK")
            raise

    def rows(self, where: str = "", params: tuple = ()) -> list[dict]:
        """Every trial row (JSON columns parsed), in the order they were recorded."""
        cur = self.conn.execute(f"SELECT {self._select} FROM trials {where} ORDER BY rowid", params)
        out = []
        for r in cur.fetchall():
            row = dict(zip(_COLUMNS, r))
            for k in _JSON:
                row[k] = json.loads(row[k])
            out.append(row)
        return out

    def row(self, key: str) -> dict | None:
        rows = self.rows("WHERE key=?", (key,))
        return rows[0] if rows else None

    def series(self, key: str) -> dict | None:
        """A trial's time series (``time``, ``head``, ``centre`` arrays), or None."""
        import numpy as np
        r = self.conn.execute("SELECT series FROM trials WHERE key=?", (key,)).fetchone()
        if r is None or r[0] is None:
            return None
        with np.load(self.path.parent / r[0]) as data:
            return {k: data[k] for k in data.files}
