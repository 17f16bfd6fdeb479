"""Report numbers: Wilson intervals on known counts, the logistic fit on synthetic data
(and its degenerate cases), the simulated limit, and a report built from a store of
known outcomes (no simulation: the rows are written directly)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from sim.sweep.report import build_report
from sim.sweep.spec import spec_from_dict
from sim.sweep.stats import fit_logistic, simulated_limit, wilson_interval
from sim.sweep.store import ResultStore
from sim.sweep.worker import error_record


# ------------------------------------------------------------------ Wilson
@pytest.mark.parametrize("s, n, expected", [
    (8, 10, (0.4902, 0.9434)),
    (0, 10, (0.0, 0.2775)),
    (10, 10, (0.7225, 1.0)),
    (1, 2, (0.0945, 0.9055)),
    (50, 100, (0.4038, 0.5962)),
    (0, 0, (0.0, 1.0)),
])
def test_wilson_interval_on_known_counts(s, n, expected):
    lo, hi = wilson_interval(s, n)
    assert lo == pytest.approx(expected[0], abs=1e-4) and hi == pytest.approx(expected[1], abs=1e-4)


def test_wilson_interval_laws():
    for n in range(1, 30):
        for s in range(n + 1):
            lo, hi = wilson_interval(s, n)
            assert 0 <= lo <= s / n <= hi <= 1
            lo2, hi2 = wilson_interval(n - s, n)
            assert (lo, hi) == pytest.approx((1 - hi2, 1 - lo2), abs=1e-12)
    assert wilson_interval(5, 100)[1] - wilson_interval(5, 100)[0] < wilson_interval(1, 20)[1] - wilson_interval(1, 20)[0]
    with pytest.raises(ValueError):
        wilson_interval(3, 2)


# ------------------------------------------------------------------ logistic fit
def test_logistic_fit_recovers_a_known_curve():
    g = np.random.default_rng(0)
    h = np.repeat(np.linspace(0.05, 0.25, 11), 400)
    p = 1 / (1 + np.exp((h - 0.15) / 0.02))
    fit = fit_logistic(h, g.random(h.size) < p)
    assert fit.ok and fit.h50 == pytest.approx(0.15, abs=0.003) and fit.scale == pytest.approx(0.02, rel=0.1)
    assert 0 < fit.h50_se < 0.002 and abs(fit.h50 - 0.15) < 4 * fit.h50_se
    assert fit.probability(fit.h50) == pytest.approx(0.5)
    assert fit.message.startswith(f"logistic fit: H50 = {100 * fit.h50:.1f} cm +- ")


def test_logistic_fit_matches_the_empirical_rates_of_two_heights():
    h = [0.1] * 4 + [0.2] * 4
    y = [1, 1, 1, 0] + [1, 0, 0, 0]
    fit = fit_logistic(h, y)
    assert fit.ok and fit.h50 == pytest.approx(0.15, abs=1e-6)
    assert fit.scale == pytest.approx(0.05 / math.log(3), rel=1e-5)
    assert fit.probability([0.1, 0.2]) == pytest.approx([0.75, 0.25], abs=1e-6)


@pytest.mark.parametrize("h, y, status, words", [
    ([], [], "no-data", "no trials"),
    ([0.1, 0.2], [1, 1], "all-success", "all 2 trials succeeded"),
    ([0.1, 0.2], [0, 0], "all-failure", "all 2 trials failed"),
    ([0.1, 0.1], [1, 0], "one-height", "one height"),
    ([0.1, 0.15, 0.2, 0.25], [1, 1, 0, 0], "separated", "between 15.0 cm and 20.0 cm"),
    ([0.1, 0.15, 0.15, 0.2], [1, 1, 0, 0], "separated", "slope is unbounded"),
    ([0.1, 0.2], [0, 1], "increasing", "rises with height"),
    ([0.1, 0.1, 0.2, 0.2, 0.2], [1, 0, 1, 1, 0], "increasing", "does not fall"),
    # two scattered successes in 52 trials (a limit-check group): nearly flat, H50 far away
    (np.repeat(np.linspace(0.10, 0.40, 13), 4), np.isin(np.arange(52), [20, 28]), "outside",
     "below 50 % at every tested height (10.0 cm to 40.0 cm): H50 is below 10.0 cm"),
    ([0.1] * 4 + [0.2] * 4 + [0.3] * 4, [1, 0, 0, 0] + [1, 0, 0, 0] + [0] * 4, "outside",
     "the fit extrapolates to"),
])
def test_degenerate_fits_say_why(h, y, status, words):
    fit = fit_logistic(h, y)
    assert fit.status == status and not fit.ok and fit.h50 is None
    assert words in fit.message and (status == "no-data" or fit.message.startswith("degenerate"))
    assert np.isnan(fit.probability(0.1))


def test_simulated_limit_is_the_highest_height_at_half_success():
    assert simulated_limit([0.05, 0.10, 0.15], [1.0, 0.5, 0.4]) == 0.10
    assert simulated_limit([0.05, 0.10, 0.15], [0.2, 0.6, 0.0]) == 0.10
    assert simulated_limit([0.05, 0.10], [0.4, 0.0]) is None
    assert simulated_limit([0.05, 0.10], [None, 1.0]) == 0.10


# ------------------------------------------------------------------ a report of known outcomes
def _store_outcomes(db, spec, outcome):
    """``db`` holding every trial of ``spec``'s plan with the outcome ``outcome(trial)``
    ("error": an error record); no simulation. Its path."""
    plan = spec.plan()
    with ResultStore(db) as store:
        run = store.begin_run(name=spec.name, spec=spec.as_dict(), engine="test", planned=len(plan), skipped=0,
                              versions=plan.versions)
        for t in plan:
            result = outcome(t)
            rec = error_record(t.key, "RuntimeError: boom") if result == "error" else {
                "key": t.key, "outcome": result, "reason": "", "wall_time": 0.1, "series": None,
                "versions": plan.versions, "metrics": {"max_head_height": 0.1, "ticks": 10}}
            store.record(rec, grid=t.grid, draws=t.draws, config=t.config, run=run)
    return db


SUCCESSES = {("feedback", 0.05): 5, ("feedback", 0.10): 4, ("feedback", 0.15): 2, ("feedback", 0.20): 0,
             ("open-loop", 0.05): 5, ("open-loop", 0.10): 1, ("open-loop", 0.15): 0, ("open-loop", 0.20): 0}


@pytest.fixture(scope="module")
def known_db(tmp_path_factory):
    spec = spec_from_dict({"name": "known", "scenario": "box",
                           "axes": {"height": [0.05, 0.10, 0.15, 0.20], "controller": ["feedback", "open-loop"],
                                    "seed": "range(5)", "cycles": 0.3}})

    def outcome(t):
        c, h, seed = t.grid["controller"], t.grid["height"], t.grid["seed"]
        if (c, h, seed) == ("feedback", 0.20, 4):
            return "error"
        return "success" if seed < SUCCESSES[(c, h)] else ("stuck" if seed % 2 else "timeout")
    return _store_outcomes(tmp_path_factory.mktemp("report") / "known.db", spec, outcome)


def test_report_numbers_from_known_counts(known_db, paper):
    from climbcap.bounds import analyze
    rep = build_report(known_db)
    assert rep.name == "known" and rep.trials == 40 and rep.by == ["controller"]
    assert rep.outcomes["error"] == 1 and rep.outcomes["success"] == 17
    fb, ol = rep.groups
    assert fb.axes == {"controller": "feedback"} and ol.axes == {"controller": "open-loop"}
    for g, name in ((fb, "feedback"), (ol, "open-loop")):
        assert [r.height for r in g.rows] == [0.05, 0.10, 0.15, 0.20]
        for r in g.rows:
            s = SUCCESSES[(name, r.height)]
            n = 4 if (name, r.height) == ("feedback", 0.20) else 5
            assert (r.successes, r.n, r.excluded) == (s, n, 5 - n)
            assert r.interval == wilson_interval(s, n)
            assert r.p_climb == 1.0                                     # h <= H_max = 24.2 cm
        assert g.predicted["H_max"] == pytest.approx(analyze(paper).bounds.H_max, abs=1e-12)
        assert g.predicted["binding"] == "b1" and g.p_source.startswith("deterministic")
    assert fb.limit == 0.10 and ol.limit == 0.05
    assert fb.fit.ok and 0.10 < fb.fit.h50 < 0.17
    assert ol.fit.status == "separated" and ol.fit.bracket == (0.10, 0.10)
    md = rep.markdown()
    assert "| 10.0 | 5 | 4 | 0.80 | 0.38 - 0.96 | 0 | 1.00 |" in md
    assert "| 20.0 | 4 | 0 | 0.00 | 0.00 - 0.49 | 1 | 1.00 |" in md
    assert "simulated limit (highest height with >= 50 % success): 10.0 cm" in md
    assert "degenerate logistic fit" in md and "predicted H_max (climbcap.bounds.analyze): 24.84 cm" in md


def test_the_predicted_bound_is_for_the_gait_the_controller_walks(tmp_path, paper):
    """feedback-sim walks the paper's gait without the horizontal wave, so its trials are
    held to that gait's H_max (23.9 cm), the paper's controller's to the full gait's (24.8)."""
    from climbcap.bounds import analyze
    from climbcap.gait import PAPER_GAIT
    spec = spec_from_dict({"name": "walked", "scenario": "box",
                           "axes": {"height": [0.10], "controller": ["feedback", "feedback-sim"],
                                    "seed": "range(2)", "cycles": 0.3}})
    db = _store_outcomes(tmp_path / "walked.db", spec, lambda t: "success")
    groups = {g.axes["controller"]: g.predicted["H_max"] for g in build_report(db).groups}
    straight = analyze(paper, PAPER_GAIT.replace(body_amplitude=0.0)).bounds.H_max
    assert groups["feedback"] == pytest.approx(analyze(paper).bounds.H_max, abs=1e-12)
    assert groups["feedback-sim"] == pytest.approx(straight, abs=1e-12)
    assert groups["feedback-sim"] < groups["feedback"] - 0.005


def test_grid_heights_keep_their_rows_drawn_heights_are_binned(tmp_path):
    """25 heights of a grid are 25 rows (binning them put 13 cm, 2 of 2 climbed, in a bin
    of rate 0.33 and gave an untested 11.5 cm as the limit); 30 drawn heights are binned."""
    heights = [round(0.01 * k, 2) for k in range(1, 26)]
    grid = spec_from_dict({"name": "grid", "scenario": "box",
                           "axes": {"height": heights, "seed": "range(2)", "cycles": 0.3}})
    db = _store_outcomes(tmp_path / "grid.db", grid, lambda t: "success" if t.grid["height"] <= 0.13 else "stuck")
    g, = build_report(db).groups
    assert [r.height for r in g.rows] == heights and all(r.span is None and r.n == 2 for r in g.rows)
    assert g.limit == 0.13
    drawn = spec_from_dict({"name": "drawn", "scenario": "box",
                            "axes": {"height": "uniform(0.05,0.25)", "seed": "range(30)", "cycles": 0.3}})
    db = _store_outcomes(tmp_path / "drawn.db", drawn, lambda t: "success")
    g, = build_report(db).groups
    assert 1 < len(g.rows) <= 10 and all(r.span is not None for r in g.rows) and sum(r.n for r in g.rows) == 30


def test_a_fixed_obstacle_height_is_the_trials_height(tmp_path):
    """A sweep of one obstacle (``box:0.15``, no height axis) reports the rate at 15 cm."""
    spec = spec_from_dict({"name": "fixed", "scenario": "box:0.15",
                           "axes": {"controller": ["feedback", "open-loop"], "seed": "range(4)", "cycles": 0.3}})
    db = _store_outcomes(tmp_path / "fixed.db", spec, lambda t: "success" if t.grid["seed"] < 3 else "stuck")
    rep = build_report(db)
    assert [[(r.height, r.n, r.successes) for r in g.rows] for g in rep.groups] == [[(0.15, 4, 3)]] * 2
    assert "without an obstacle height" not in rep.markdown() and "| 15.0 | 4 | 3 | 0.75 |" in rep.markdown()


def test_report_files_json_and_grouping(known_db, tmp_path):
    rep = build_report(known_db, by=[])
    assert len(rep.groups) == 1 and rep.groups[0].title == "all trials"
    assert [r.n for r in rep.groups[0].rows] == [10, 10, 10, 9]
    paths = rep.write(tmp_path / "rep")
    assert [p.name for p in paths] == ["rep.md", "rep.json", "rep.png"]
    data = json.loads((tmp_path / "rep.json").read_text())
    assert data["groups"][0]["heights"][3] == {"height": 0.2, "n": 9, "successes": 0, "rate": 0.0,
                                               "ci95": list(wilson_interval(0, 9)), "excluded": 1, "bin": None,
                                               "p_climb": 1.0}
    assert "![success rate vs height](rep.png)" in (tmp_path / "rep.md").read_text()
    assert (tmp_path / "rep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_report_with_a_probabilistic_bound(known_db):
    rep = build_report(known_db, bound={"mu": "uniform(0.1,0.3)"}, samples=30, rng=1)
    g = rep.groups[0]
    assert g.bound is not None and g.bound.samples.size == 30 and g.p_source.startswith("Monte Carlo")
    ps = [r.p_climb for r in g.rows]
    assert ps == sorted(ps, reverse=True) and 0 <= ps[-1] <= ps[0] <= 1
    assert ps == [float(g.bound.p_climb(r.height)) for r in g.rows]
    assert "probabilistic bound: mu ~ uniform(0.1,0.3) (30 draws)" in rep.markdown()


def test_bad_grouping_axis(known_db):
    from sim.sweep.report import ReportError
    with pytest.raises(ReportError, match="--by mu: not a grid axis"):
        build_report(known_db, by=["mu"])
