"""Decision log: one record per controller update, for plots like the paper's Fig. 8.

Columns (SI units; NaN or 0 where a value is empty):

``time`` s, ``phase`` rad, ``decision`` (True at the updates where the controller took
its quarter-cycle decision), ``branch`` (head law branch: "raise", "follow", "no-hit",
or "warm-up" before the first decision), ``z_max``/``z_min`` m (NaN when empty),
``hits`` and ``samples`` (antenna history H: hits and length), ``duty`` (N duty
factors), ``floating`` (segment chosen by the pitch-down controller, 0 for none),
``pitch_joint`` (body pitch joint it drives, 0 for none), ``head_angle`` and
``pitch_angle`` rad (commanded), ``flag`` ("" or the reason an update was held, e.g.
"out-of-order").
"""

from __future__ import annotations

import numpy as np

__all__ = ["DecisionLog", "COLUMNS"]

COLUMNS = ("time", "phase", "decision", "branch", "z_max", "z_min", "hits", "samples", "duty",
           "floating", "pitch_joint", "head_angle", "pitch_angle", "flag")


class DecisionLog:
    """Append-only rows; :meth:`arrays` and :meth:`records` for analysis."""

    def __init__(self):
        self._rows: list[tuple] = []

    def __len__(self) -> int:
        return len(self._rows)

    def append(self, **values) -> None:
        """One update's values, every column of :data:`COLUMNS` by name."""
        self._rows.append(tuple(values[name] for name in COLUMNS))

    def append_row(self, *values) -> None:
        """One update's values in :data:`COLUMNS` order (what a controller calls at every
        tick: no keyword dict to build)."""
        if len(values) != len(COLUMNS):
            raise ValueError(f"a row has {len(COLUMNS)} values ({', '.join(COLUMNS)}), got {len(values)}")
        self._rows.append(values)

    def arrays(self) -> dict[str, np.ndarray]:
        """Every column as a numpy array (``duty`` is (updates, N))."""
        if not self._rows:
            return {name: np.zeros(0) for name in COLUMNS}
        return {name: np.array(values) for name, values in zip(COLUMNS, zip(*self._rows))}

    def records(self) -> list[dict]:
        """One dict per update (``duty`` as a list), e.g. for ``pandas.DataFrame``."""
        rows = []
        for values in self._rows:
            row = dict(zip(COLUMNS, values))
            row["duty"] = np.asarray(row["duty"]).tolist()
            rows.append(row)
        return rows

    def decisions(self) -> dict[str, np.ndarray]:
        """The columns at decision updates only."""
        arrays = self.arrays()
        keep = arrays["decision"].astype(bool) if len(self) else np.zeros(0, bool)
        return {name: column[keep] for name, column in arrays.items()}
