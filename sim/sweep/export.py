"""Export a results database to a table: CSV or Parquet (pandas; pyarrow for Parquet).

One row per trial; the columns are the trial's axis values (``height``, ``controller``,
``seed``, ``mu``, ``legs.length``, ... from its grid and draws), then ``key``,
``outcome``, ``reason``, ``success`` and the metrics of :mod:`sim.sweep.store`, the
bookkeeping (``run``, ``attempt``, ``retries``, ``finished_at``, ``series``: the npz
path relative to the database's folder) and ``config`` / ``versions`` as JSON text.
"""

from __future__ import annotations

import json
from pathlib import Path

from climbcap.errors import ClimbcapError

from .store import METRICS, ResultStore

__all__ = ["results_frame", "export_results", "ExportError"]


class ExportError(ClimbcapError, ValueError):
    """An export cannot be written (bad format, missing pyarrow, bad path)."""


def results_frame(db):
    """The trials of ``db`` as a :class:`pandas.DataFrame` (see module docs)."""
    import pandas as pd
    with ResultStore(db, create=False) as store:
        rows = store.rows()
    axes: list[str] = []
    for r in rows:
        for k in (*r["grid"], *r["draws"]):
            if k not in axes:
                axes.append(k)
    fixed = ["key", "outcome", "reason", "success", *METRICS, "run", "attempt", "retries",
             "finished_at", "series", "config", "versions"]
    axes = [a if a not in fixed else f"axis.{a}" for a in axes]
    records = []
    for r in rows:
        values = {**r["grid"], **r["draws"]}
        rec = {(k if k not in fixed else f"axis.{k}"): v for k, v in values.items()}
        for k in fixed:
            v = r[k]
            rec[k] = json.dumps(v, sort_keys=True) if k in ("config", "versions") else v
        rec["success"] = bool(rec["success"])
        records.append(rec)
    frame = pd.DataFrame.from_records(records, columns=[*axes, *fixed])
    for k in METRICS:                     # numbers even where every value is missing
        frame[k] = frame[k].astype("Int64" if k == "ticks" else "float64")
    frame["success"] = frame["success"].astype(bool)
    return frame


def export_results(db, *, csv: str | Path | None = None, parquet: str | Path | None = None) -> Path:
    """Write ``db``'s trials to ``csv`` or ``parquet`` (exactly one); the path written."""
    if (csv is None) == (parquet is None):
        raise ExportError("give exactly one of --csv FILE and --parquet FILE")
    out = Path(csv if csv is not None else parquet)
    if out.is_dir():
        raise ExportError(f"{out}: is a directory")
    if not out.parent.is_dir():
        raise ExportError(f"{out}: directory {out.parent} does not exist")
    if parquet is not None:
        try:
            import pyarrow  # noqa: F401
        except ImportError:  # pragma: no cover - pyarrow is a dependency
            raise ExportError("--parquet needs pyarrow (pip install pyarrow)") from None
    frame = results_frame(db)
    tmp = out.with_name(f".{out.name}.tmp")
    if csv is not None:
        frame.to_csv(tmp, index=False)
    else:
        frame.to_parquet(tmp, index=False, engine="pyarrow")
    tmp.replace(out)
    return out
