"""Sweep reports: simulated success rate against the predicted bound.

:func:`build_report` reads a results database and groups its trials by every grid axis
with more than one value other than ``height`` and ``seed`` (``controller``, ``mu``, a
design path, ...; ``by=`` picks the axes; trials are pooled over the rest). For each group:

* success rate per obstacle height with its Wilson 95 % interval (``error`` and
  ``diverged`` trials are not results and are counted apart; heights drawn from a
  distribution are binned);
* the simulated limit, the highest height with at least 50 % success, and a logistic
  fit's H50 (:func:`sim.sweep.stats.fit_logistic`, which says when it is degenerate);
* the predicted H_max of :func:`climbcap.bounds.analyze` for the group's design and
  the gait its controller walks (:func:`controller.walked_gait`; several designs, e.g.
  mu drawn per trial: their range, and the share of trial designs with H_max >= h);
* the probabilistic bound P(climb h) = P(H_max >= h) (:mod:`sim.sweep.probabilistic`)
  when distributions are given: ``bound=`` here, the spec's ``[bound]`` table, or else
  the sweep's own design axes drawn from distributions.

:meth:`SweepReport.markdown`, :meth:`SweepReport.as_dict` (JSON, SI units) and
:meth:`SweepReport.plot` (PNG: rate with intervals, the fit, P(climb h) and H_max, per
group, in one figure) render it; :meth:`SweepReport.write` writes all three.
"""

from __future__ import annotations

import functools
import json
import math
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from climbcap.errors import ClimbcapError

from .stats import LogisticFit, fit_logistic, simulated_limit, wilson_interval

__all__ = ["SweepReport", "GroupReport", "HeightRow", "build_report", "ReportError", "NOT_RESULTS"]

NOT_RESULTS = ("error", "diverged")
_MAX_EXACT_HEIGHTS = 20
_BINS = 10


class ReportError(ClimbcapError, ValueError):
    """A report cannot be made as asked (an unknown grouping axis, a bad bound)."""


@dataclass(frozen=True)
class HeightRow:
    height: float
    """The height (m); for binned heights, the mean of the bin's trials."""
    n: int
    successes: int
    excluded: int
    """error and diverged trials at this height (not counted in n)."""
    interval: tuple
    span: tuple | None = None
    """(low, high) of the bin, when heights are binned."""
    p_climb: float | None = None
    """P(H_max >= h): the probabilistic bound, else the trial designs' share, else the step."""

    @property
    def rate(self) -> float | None:
        return self.successes / self.n if self.n else None

    def as_dict(self) -> dict:
        return {"height": self.height, "n": self.n, "successes": self.successes, "rate": self.rate,
                "ci95": list(self.interval), "excluded": self.excluded,
                "bin": None if self.span is None else list(self.span), "p_climb": self.p_climb}


@dataclass
class GroupReport:
    axes: dict
    trials: int
    outcomes: Counter
    rows: list = field(default_factory=list)
    limit: float | None = None
    fit: LogisticFit | None = None
    predicted: dict | None = None
    bound: object = None
    """A :class:`~sim.sweep.probabilistic.BoundDistribution`, or None."""
    p_source: str = ""
    trial_h_max: np.ndarray | None = None
    speed: dict | None = None

    @property
    def title(self) -> str:
        if not self.axes:
            return "all trials"
        return ", ".join(f"{k} = {_value_text(v)}" for k, v in self.axes.items())

    def p_climb(self, h):
        """The group's P(climb h) curve (NaN if there is no prediction)."""
        h = np.asarray(h, dtype=float)
        if self.bound is not None:
            return self.bound.p_climb(h)
        if self.trial_h_max is not None and self.trial_h_max.size > 1:
            from .probabilistic import p_climb
            return p_climb(self.trial_h_max, h)
        if self.predicted is not None and self.predicted.get("H_max") is not None:
            from .probabilistic import step
            return step(self.predicted["H_max"], h)
        return np.full(h.shape, np.nan)

    def as_dict(self) -> dict:
        return {"axes": dict(self.axes), "trials": self.trials, "outcomes": dict(self.outcomes),
                "heights": [r.as_dict() for r in self.rows], "simulated_limit": self.limit,
                "fit": None if self.fit is None else self.fit.as_dict(), "predicted": self.predicted,
                "bound": None if self.bound is None else self.bound.as_dict(),
                "p_climb_source": self.p_source or None, "speed_bl_per_cycle": self.speed}


def _value_text(v) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


@dataclass
class SweepReport:
    db: Path
    name: str
    trials: int
    outcomes: Counter
    by: list
    groups: list
    versions: list
    notes: list = field(default_factory=list)

    # ------------------------------------------------------------ renderers
    def as_dict(self) -> dict:
        from climbcap.cli import _jsonable
        return _jsonable({"db": str(self.db), "name": self.name, "trials": self.trials,
                          "outcomes": dict(self.outcomes), "by": list(self.by),
                          "versions": self.versions, "notes": list(self.notes),
                          "groups": [g.as_dict() for g in self.groups], "units": "SI (m)"})

    def markdown(self, plot_name: str | None = None) -> str:
        out = [f"# Sweep report: {self.name}", ""]
        counts = ", ".join(f"{k} {v}" for k, v in sorted(self.outcomes.items()))
        out.append(f"`{self.db.name}`: {self.trials} trials ({counts or 'none'}). "
                   f"`error` and `diverged` trials are not results: they are left out of the rates.")
        if self.versions:
            out.append("Versions: " + "; ".join(", ".join(f"{k} {v}" for k, v in sorted(vs.items()))
                                                for vs in self.versions) + ".")
        for note in self.notes:
            out += ["", f"Note: {note}"]
        if plot_name:
            out += ["", f"![success rate vs height]({plot_name})"]
        for g in self.groups:
            out += ["", f"## {g.title}", ""]
            if g.rows:
                p_head = " P(H_max >= h) |" if g.p_source else ""
                p_rule = "---:|" if g.p_source else ""
                out.append(f"| height (cm) | trials | successes | rate | 95 % CI (Wilson) | not results |{p_head}")
                out.append(f"|---:|---:|---:|---:|---|---:|{p_rule}")
                for r in g.rows:
                    h = f"{100 * r.height:.1f}"
                    if r.span is not None:
                        h += f" ({100 * r.span[0]:.1f}-{100 * r.span[1]:.1f})"
                    rate = "n/a" if r.rate is None else f"{r.rate:.2f}"
                    ci = "n/a" if not r.n else f"{r.interval[0]:.2f} - {r.interval[1]:.2f}"
                    p = (f" {r.p_climb:.2f} |" if r.p_climb is not None else " n/a |") if g.p_source else ""
                    out.append(f"| {h} | {r.n} | {r.successes} | {rate} | {ci} | {r.excluded} |{p}")
                out.append("")
                out.append(f"- simulated limit (highest height with >= 50 % success): "
                           f"{'none (no height reached 50 %)' if g.limit is None else f'{100 * g.limit:.1f} cm'}")
                if g.fit is not None:
                    out.append(f"- {g.fit.message}")
            else:
                counts = ", ".join(f"{k} {v}" for k, v in sorted(g.outcomes.items()))
                out.append(f"- {g.trials} trials without an obstacle height ({counts})")
                if g.speed:
                    out.append(f"- speed {g.speed['mean']:.3f} body lengths per cycle (mean of {g.speed['n']}; "
                               f"{g.speed['min']:.3f} to {g.speed['max']:.3f})")
            if g.predicted is not None:
                pr = g.predicted
                if pr.get("H_max") is not None:
                    out.append(f"- predicted H_max (climbcap.bounds.analyze): {100 * pr['H_max']:.2f} cm "
                               f"({pr['binding']} binds: b1 {100 * pr['b1']:.2f} cm, b2 {100 * pr['b2']:.2f} cm; "
                               f"{'statically stable' if pr['stable'] else 'NOT statically stable'})")
                else:
                    out.append(f"- predicted H_max over the {pr['designs']} trial designs: "
                               f"{100 * pr['H_max_min']:.2f} to {100 * pr['H_max_max']:.2f} cm "
                               f"(median {100 * pr['H_max_median']:.2f} cm)")
                if pr.get("invalid"):
                    out.append(f"- {pr['invalid']} trial design(s) are invalid and have no prediction")
            if g.bound is not None:
                out.append(f"- probabilistic bound: {g.bound.describe()}")
            if g.p_source:
                out.append(f"- P(H_max >= h) column: {g.p_source}")
        return "\n".join(out) + "\n"

    def plot(self, path: str | Path | None = None):
        """The figure (matplotlib, Agg); saved to ``path`` when given."""
        import matplotlib
        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(7.5, 4.8), constrained_layout=True)
        colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        drawn = False
        xs = [r.height for g in self.groups for r in g.rows]
        for g in self.groups:                      # the predictions belong in view too
            pr = g.predicted or {}
            xs += [v for v in (pr.get("H_max"), pr.get("H_max_min"), pr.get("H_max_max")) if v is not None]
            if g.bound is not None:
                xs += [float(v) for v in g.bound.quantile([0.0, 1.0])]
        lo, hi = min(xs, default=0.0), max(xs, default=0.3)
        pad = 0.1 * (hi - lo or 0.1)
        grid = np.linspace(max(0.0, lo - pad), hi + pad, 600)
        span = 100 * (grid[-1] - grid[0])
        groups = [g for g in self.groups if any(r.n for r in g.rows)]
        for i, g in enumerate(groups):
            c = colours[i % len(colours)]
            rows = [r for r in g.rows if r.n]
            drawn = True
            dodge = (i - (len(groups) - 1) / 2) * 0.006 * span      # side by side at equal heights
            h = np.array([r.height for r in rows]) * 100 + dodge
            rate = np.array([r.rate for r in rows])
            err = np.array([[r.rate - r.interval[0] for r in rows], [r.interval[1] - r.rate for r in rows]])
            ax.errorbar(h, rate, yerr=err, fmt="o", color=c, capsize=3, label=f"{g.title}: simulated (95 % CI)")
            if g.fit is not None and g.fit.ok:
                ax.plot(grid * 100, g.fit.probability(grid), "-", color=c, lw=1.2,
                        label=f"{g.title}: logistic fit, H50 {100 * g.fit.h50:.1f} cm")
            if g.p_source:
                ax.plot(grid * 100, g.p_climb(grid), "--", color=c, lw=1.2, label=f"{g.title}: predicted P(H_max >= h)")
            if g.predicted is not None and g.predicted.get("H_max") is not None:
                ax.axvline(100 * g.predicted["H_max"], color=c, ls=":", lw=1)
        if not drawn:
            ax.text(0.5, 0.5, "no trials with an obstacle height", ha="center", va="center",
                    transform=ax.transAxes)
        ax.set_xlabel("obstacle height (cm)")
        ax.set_ylabel("success rate / P(climb h)")
        ax.set_ylim(-0.05, 1.05)
        ax.set_title(f"{self.name}: simulated success vs predicted bound (dotted: H_max)")
        if drawn:
            ax.legend(fontsize=7, loc="best")
        ax.grid(alpha=0.3)
        if path is not None:
            fig.savefig(path, dpi=120)
            plt.close(fig)
        return fig

    def write(self, prefix: str | Path, *, plot: bool = True) -> list[Path]:
        """Write ``PREFIX.md``, ``PREFIX.json`` and ``PREFIX.png``; the paths."""
        prefix = Path(prefix)
        md, js, png = (prefix.with_name(prefix.name + ext) for ext in (".md", ".json", ".png"))
        paths = []
        if plot:
            self.plot(png)
            paths.append(png)
        md.write_text(self.markdown(png.name if plot else None), encoding="utf-8")
        js.write_text(json.dumps(self.as_dict(), indent=2, allow_nan=False), encoding="utf-8")
        return [md, js, *paths]


# ---------------------------------------------------------------- building
def _values(row: dict) -> dict:
    return {**row["grid"], **row["draws"]}


def _height(row: dict):
    """The trial's obstacle height (m): its ``height`` axis or draw, else its obstacle's
    height field (a sweep of one fixed ``box:0.15``); None without one."""
    v = _values(row).get("height")
    if v is not None:
        return float(v)
    obstacle = (row.get("config") or {}).get("obstacle")
    return _obstacle_height(obstacle) if isinstance(obstacle, str) else None


@functools.lru_cache(maxsize=256)
def _obstacle_height(spec: str) -> float | None:
    """The height field (:data:`sim.cli.HEIGHT_FIELDS`) of an obstacle spec string; None
    for an obstacle without one (two-boxes, pipe) or a spec that does not parse."""
    from sim.cli import HEIGHT_FIELDS
    from sim.obstacles import ObstacleError, parse_obstacle
    name = HEIGHT_FIELDS.get(spec.partition(":")[0].strip().lower())
    if name is None:
        return None
    try:
        return float(getattr(parse_obstacle(spec), name))
    except (ObstacleError, AttributeError, TypeError, ValueError):
        return None


def _sort_key(v):
    return (0, v, "") if isinstance(v, (int, float)) and not isinstance(v, bool) else (1, 0, str(v))


def _height_rows(rows: list[dict]) -> list[tuple[float, tuple | None, list[dict]]]:
    """(height, bin span or None, rows) in increasing height; heights drawn from a
    distribution are binned when there are more than :data:`_MAX_EXACT_HEIGHTS`, heights
    of a grid never."""
    hs = sorted({_height(r) for r in rows})
    drawn = any("height" in r["draws"] for r in rows)
    if len(hs) <= _MAX_EXACT_HEIGHTS or not drawn:
        return [(h, None, [r for r in rows if _height(r) == h]) for h in hs]
    edges = np.linspace(hs[0], hs[-1], _BINS + 1)
    out = []
    for i in range(_BINS):
        lo, hi = edges[i], edges[i + 1]
        members = [r for r in rows if lo <= _height(r) < hi or (i == _BINS - 1 and _height(r) == hi)]
        if members:
            out.append((float(np.mean([_height(r) for r in members])), (float(lo), float(hi)), members))
    return out


def _walked_gait(config: dict):
    """The gait a trial's controller walks (:func:`controller.walked_gait`: some walk the
    configured gait without a wave), which its predicted bound is for."""
    from climbcap.gait import GaitParameters
    from controller import walked_gait
    return walked_gait(config.get("controller", "feedback"), GaitParameters(**config["gait"]))


def _bound_key(config: dict, **extra) -> str:
    """What a trial's predicted bound depends on: its design and the gait it walks."""
    from .keys import canonical_json
    try:
        gait = asdict(_walked_gait(config))
    except (ClimbcapError, TypeError, ValueError):
        gait = config["gait"]                    # not a gait: the prediction records it as invalid
    return canonical_json({"design": config["design"], "gait": gait, **extra})


class _Predictor:
    """climbcap.bounds.analyze per distinct (design, walked gait), cached."""

    def __init__(self):
        self.cache = {}
        self.bounds = {}
        """Monte Carlo bounds by (nominal design, walked gait, distributions, draws, seed)."""

    def __call__(self, config: dict):
        key = _bound_key(config)
        if key not in self.cache:
            from climbcap.design_io import design_from_dict

            from .probabilistic import predicted_bound
            try:
                design = design_from_dict(config["design"])
                gait = _walked_gait(config)
                self.cache[key] = (design, gait, predicted_bound(design, gait))
            except (ClimbcapError, TypeError, ValueError):
                self.cache[key] = None
        return self.cache[key]


def _latest_spec(store) -> dict | None:
    runs = [r for r in store.runs() if r.get("spec")]
    return runs[-1]["spec"] if runs else None


def _default_bound(spec: dict | None):
    """The spec's [bound], else its design axes drawn from distributions."""
    if not spec:
        return None
    if spec.get("bound"):
        b = spec["bound"]
        return b["distributions"], b["samples"], b["rng"]
    drawn = {a["name"]: a["distribution"] for a in spec.get("axes", [])
             if a.get("distribution") and a.get("target") == "design"}
    if drawn:
        return drawn, 200, int(spec.get("rng", 0))
    return None


def build_report(db, *, by: list[str] | None = None, bound: dict | None = None, samples: int | None = None,
                 rng: int | None = None) -> SweepReport:
    """The report of results database ``db`` (see module docs). ``bound``: design path ->
    distribution (text or :mod:`sim.distributions` value) for the probabilistic bound,
    replacing the spec's; ``samples`` and ``rng`` its Monte Carlo draws and seed."""
    from .store import ResultStore
    with ResultStore(db, create=False) as store:
        rows = store.rows()
        spec = _latest_spec(store)
    name = (spec or {}).get("name") or Path(db).stem
    outcomes = Counter(r["outcome"] for r in rows)
    versions = []
    for r in rows:
        if r["versions"] and r["versions"] not in versions:
            versions.append(r["versions"])
    notes = []
    grid_axes: list[str] = []
    distinct: dict[str, set] = {}
    for r in rows:
        for k, v in r["grid"].items():
            if k not in grid_axes:
                grid_axes.append(k)
            distinct.setdefault(k, set()).add(json.dumps(v))
    drawn_axes = sorted({k for r in rows for k in r["draws"]})
    if by is None:
        by = [a for a in grid_axes if a not in ("height", "seed") and len(distinct[a]) > 1]
    else:
        for a in by:
            if a not in grid_axes:
                hint = " (it is drawn per trial, not a grid axis)" if a in drawn_axes else ""
                raise ReportError(f"--by {a}: not a grid axis of this sweep{hint}; grid axes: "
                                  f"{', '.join(grid_axes) or 'none'}")
    groups: dict[tuple, list] = {}
    for r in rows:
        groups.setdefault(tuple(json.dumps(r["grid"].get(a)) for a in by), []).append(r)
    order = sorted(groups, key=lambda k: [_sort_key(json.loads(v)) for v in k])

    if bound is not None:
        bound_spec = (bound, samples or 200, 0 if rng is None else rng)
    else:
        bound_spec = _default_bound(spec)
        if bound_spec is not None and (samples or rng is not None):
            bound_spec = (bound_spec[0], samples or bound_spec[1], bound_spec[2] if rng is None else rng)
    predict = _Predictor()
    out = []
    for gk in order:
        grows = groups[gk]
        axes = {a: json.loads(v) for a, v in zip(by, gk)}
        g = GroupReport(axes=axes, trials=len(grows), outcomes=Counter(r["outcome"] for r in grows))
        _fill_prediction(g, grows, predict)
        if bound_spec is not None and g.predicted is not None:
            _fill_bound(g, grows, predict, bound_spec)
        with_h = [r for r in grows if _height(r) is not None]
        if with_h:
            counted = [r for r in with_h if r["outcome"] not in NOT_RESULTS]
            if g.bound is not None:
                g.p_source = "Monte Carlo of analyze over the bound's distributions"
            elif g.trial_h_max is not None and g.trial_h_max.size > 1:
                g.p_source = "share of the trials' designs with H_max >= h"
            elif g.predicted is not None and g.predicted.get("H_max") is not None:
                g.p_source = "deterministic: 1 where h <= H_max"
            for h, span, members in _height_rows(with_h):
                res = [m for m in members if m["outcome"] not in NOT_RESULTS]
                s = sum(1 for m in res if m["outcome"] == "success")
                p = float(g.p_climb(h)) if g.p_source else None
                g.rows.append(HeightRow(h, len(res), s, len(members) - len(res), wilson_interval(s, len(res)),
                                        span, None if p is None or math.isnan(p) else p))
            g.limit = simulated_limit([r.height for r in g.rows], [r.rate for r in g.rows])
            g.fit = fit_logistic([_height(r) for r in counted], [r["outcome"] == "success" for r in counted])
        speeds = [r["speed_bl_per_cycle"] for r in grows if r["speed_bl_per_cycle"] is not None]
        if speeds:
            g.speed = {"n": len(speeds), "mean": float(np.mean(speeds)), "min": float(np.min(speeds)),
                       "max": float(np.max(speeds))}
        out.append(g)
    if not rows:
        notes.append("the database holds no trials yet")
    return SweepReport(Path(db), name, len(rows), outcomes, list(by), out, versions, notes)


def _fill_prediction(g: GroupReport, rows: list[dict], predict: _Predictor) -> None:
    results, invalid = {}, 0
    for r in rows:
        k = _bound_key(r["config"])
        if k in results:
            continue
        p = predict(r["config"])
        if p is None:
            invalid += 1
        results[k] = p
    valid = [p for p in results.values() if p is not None]
    if not valid:
        g.predicted = {"invalid": invalid} if invalid else None
        return
    if len(valid) == 1:
        b = valid[0][2].bounds
        g.predicted = {"H_max": b.H_max, "binding": b.binding, "b1": b.b1, "b2": b.b2, "h0": b.h0,
                       "L_c": b.L_c, "L_h": b.L_h, "L": b.L, "H_prime": b.H_prime, "mu": b.mu,
                       "pivot": b.pivot, "stable": bool(valid[0][2].stability.stable),
                       "designs": 1, "invalid": invalid}
        return
    per_trial = []
    for r in rows:
        p = predict(r["config"])
        if p is not None:
            per_trial.append(p[2].bounds.H_max)
    hm = np.array([p[2].bounds.H_max for p in valid])
    g.trial_h_max = np.array(per_trial)
    g.predicted = {"H_max": None, "designs": len(valid), "H_max_min": float(hm.min()),
                   "H_max_max": float(hm.max()), "H_max_median": float(np.median(hm)), "invalid": invalid}


def _fill_bound(g: GroupReport, rows: list[dict], predict: _Predictor, bound_spec) -> None:
    """The Monte Carlo bound from the group's nominal design (its first valid trial's);
    groups with the same design and walked gait (say, one per controller) share one run."""
    from .probabilistic import bound_distribution
    dists, samples, seed = bound_spec
    nominal = next((r["config"] for r in sorted(rows, key=lambda r: r["key"])
                    if predict(r["config"]) is not None), None)
    if nominal is None:
        return
    design, gait, _ = predict(nominal)
    key = _bound_key(nominal, samples=samples, seed=seed, dists={k: str(v) for k, v in dists.items()})
    cache = predict.bounds
    if key not in cache:
        try:
            cache[key] = bound_distribution(design, gait, dists, samples=int(samples), rng=int(seed))
        except (ValueError, ClimbcapError) as exc:
            raise ReportError(f"probabilistic bound: {exc}") from None
    g.bound = cache[key]
