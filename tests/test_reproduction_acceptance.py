"""Issue 5's acceptance counts, from ``climbcap reproduce --trials 10`` itself: the rows the
simulated robot meets stay met. Each row is judged on the controller that meets it
(docs/reproduce_report*.md): the paper's ``feedback`` for the 24.6 cm bundle, the
simulator's ``feedback-sim`` for the rest. The two rows it does not meet (the two obstacles,
the pile) run too and are expected failures, so a change that meets them shows as XPASS.
And the limit check at mu = 0.5: the simulated box limit within 0.75 to 1.05 of H_max.

Two reproductions of 10 draws and 130 box trials (about 90 s on 2 cores), hence ``slow``.
"""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.slow

TRIALS = 10
RUNS = {
    "feedback-sim": ("box-15", "box-20", "cylinders-15", "two-obstacles", "pile", "pipe",
                     "open-loop-box-15-14", "open-loop-box-20-14"),
    "feedback": ("box-15", "cylinders-25"),
}
_UNMET = "issue 5: not met in the simulator (docs/sim_model.md, section {!r})"


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    """Scenario results by (controller, scenario name)."""
    from sim.reproduce import reproduce
    results = {}
    for feedback, names in RUNS.items():
        out = tmp_path_factory.mktemp(feedback)
        run = reproduce(out, trials=TRIALS, workers=2, scenarios=names, plots=False, progress=False,
                        feedback=feedback)
        results.update({(feedback, r.name): r for r in run.scenarios})
    return results


@pytest.mark.parametrize("feedback, name, at_least", [
    ("feedback", "box-15", 8),
    ("feedback-sim", "box-15", 8),
    ("feedback-sim", "box-20", 8),
    ("feedback-sim", "cylinders-15", 8),
    ("feedback", "cylinders-25", 8),
    ("feedback-sim", "pipe", 1),                     # the paper: traversed (once), within 80 s
    pytest.param("feedback-sim", "two-obstacles", 8, marks=pytest.mark.xfail(
        reason=_UNMET.format("The two obstacles over 120 draws"))),
    pytest.param("feedback-sim", "pile", 8, marks=pytest.mark.xfail(
        reason=_UNMET.format("The two obstacles, the pile and the pipe"))),
])
def test_the_feedback_controller_climbs_as_often_as_the_paper_says(reproduced, feedback, name, at_least):
    result = reproduced[(feedback, name)]
    assert result.trials == TRIALS
    assert result.successes >= at_least, f"{name}: {result.successes} / {TRIALS} ({result.outcomes})"


@pytest.mark.parametrize("name", ["open-loop-box-15-14", "open-loop-box-20-14"])
def test_the_open_loop_fails_where_the_paper_says_it_fails(reproduced, name):
    """Fig. 9: the open loop with the vertical wave does not cross the 15 and 20 cm boxes
    in the feedback runs' 14 cycles; at most 2 of 10 (the mirror of 8 of 10)."""
    result = reproduced[("feedback-sim", name)]
    assert result.trials == TRIALS and result.successes <= 2, f"{name}: {result.outcomes}"


def test_the_simulated_box_limit_at_mu_0_5_is_within_0_75_to_1_05_of_h_max(tmp_path):
    """The limit check (docs/limit_check_feedback_sim.toml) on the paper's robot at mu = 0.5
    only: boxes 10 to 40 cm in 2.5 cm steps, 10 draws each. The highest height climbed in
    at least half of them, over the core's H_max of the gait the controller walks."""
    import tomllib
    from pathlib import Path

    from sim.sweep import build_report, run_sweep, spec_from_dict
    docs = Path(__file__).resolve().parent.parent / "docs"
    data = tomllib.loads((docs / "limit_check_feedback_sim.toml").read_text())
    data["axes"].update(mu=[0.5], n_segments=[5])
    run = run_sweep(spec_from_dict(data, base_dir=docs), tmp_path / "limit.db", workers=2)
    assert run.ran == 130
    (group,) = build_report(tmp_path / "limit.db").groups
    h_max = group.predicted["H_max"]
    assert group.limit is not None and 0.75 <= group.limit / h_max <= 1.05, \
        f"simulated limit {group.limit} m against H_max {h_max:.3f} m"
