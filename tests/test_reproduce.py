"""climbcap reproduce: the paper's experiments as sweeps into one store, a table and plots;
a rerun resumes without running a finished trial again."""

from __future__ import annotations

import json

import pytest

from cli_run import run


def test_reproduce_writes_the_table_and_resumes(tmp_path, capsys):
    out = tmp_path / "rep"
    code, text, err = run(capsys, "reproduce", "--trials", "2", "--scenarios", "open-loop-box-5",
                          "--out", str(out), "--no-plots", "--json")
    assert code == 0, err
    summary = json.loads(text)
    (row,) = summary["scenarios"]
    assert row["name"] == "open-loop-box-5" and row["trials"] == 2 and row["paper"] == "passes"
    assert 0 <= row["successes"] <= 2 and sum(row["outcomes"].values()) == 2
    assert summary["ran"] == 2 and summary["skipped"] == 0
    table = (out / "reproduce.md").read_text()
    assert "| open-loop-box-5" in table and "Wilson" in table
    assert json.loads((out / "reproduce.json").read_text())["scenarios"][0]["trials"] == 2
    code, text, _ = run(capsys, "reproduce", "--trials", "2", "--scenarios", "open-loop-box-5",
                        "--out", str(out), "--no-plots", "--json")
    again = json.loads(text)
    assert code == 0 and again["ran"] == 0 and again["skipped"] == 2
    assert again["scenarios"][0]["successes"] == row["successes"]


@pytest.mark.parametrize("argv, needle", [
    (["--scenarios", "box-99"], "unknown scenario"),
    (["--trials", "0"], "--trials"),
    (["--trials", "2.5"], "--trials"),
    (["--trials", "1e10"], "--trials must be an integer from 1 to 100000 (per scenario)"),
    (["--workers", "0"], "--workers"),
    (["--scenarios", ","], "names no scenario"),
    (["--scenarios", "open-loop-box-5,box-15,open-loop-box-5"], "names open-loop-box-5 more than once"),
    (["--feedback", "open-loop"], "--feedback"),
])
def test_bad_input_is_one_line(tmp_path, capsys, argv, needle):
    code, _, err = run(capsys, "reproduce", "--out", str(tmp_path / "x"), *argv)
    assert code == 2 and err.count("\n") == 1 and needle in err, err
    assert not (tmp_path / "x").exists()


def test_a_diverged_trial_is_kept_apart_from_the_rate(tmp_path, capsys):
    """mu = 1e308 makes the simulation run away: that trial is no result, so the table
    counts 0 trials (not a failure of 1) and gives no head position for it."""
    import json
    design = tmp_path / "runaway.toml"
    design.write_text('base = "paper"\nmu = 1e308\n')
    code, text, err = run(capsys, "reproduce", "--trials", "1", "--scenarios", "box-15", "--no-plots", "--json",
                          "--out", str(tmp_path / "r"), "--design", str(design))
    assert code == 0, err
    row = json.loads(text)["scenarios"][0]
    assert row["outcomes"] == {"diverged": 1}
    assert (row["trials"], row["successes"], row["not_results"], row["failed_heads_x_m"]) == (0, 0, 1, None)
    assert "| 0 / 0 (+1 not results) |" in (tmp_path / "r" / "reproduce.md").read_text()


def test_a_pile_exit_that_never_went_over_the_summit_is_not_the_papers_success():
    """The paper's pile result is "reached the peak and exited": the table counts an exit
    as a success only where the head also went over the settled summit."""
    from sim.reproduce import paper_outcome
    from sim.scenarios import scenario
    pile, box = scenario("pile"), scenario("box-15")
    assert pile.needs_summit and not box.needs_summit
    heap = {"summit_height": 0.18}
    assert paper_outcome(pile, {"outcome": "success", "summit_time": 41.8, **heap}) == "success"
    assert paper_outcome(pile, {"outcome": "success", "summit_time": None, **heap}) == "exit, not over the summit"
    assert paper_outcome(pile, {"outcome": "timeout", "summit_time": 12.0, **heap}) == "timeout"
    assert paper_outcome(pile, {"outcome": "success", "summit_time": None, "summit_height": None}) == \
        "exit, summit not recorded"                      # a row from an older store
    assert paper_outcome(box, {"outcome": "success", "summit_time": None, "summit_height": None}) == "success"


def test_the_fig8_trial_is_of_the_reproduced_design(tmp_path, monkeypatch):
    """--design reaches the Fig. 8 trial too (it ran the built-in preset before)."""
    import dataclasses

    import sim.trial
    from climbcap.design_io import save_design
    from climbcap.presets import preset
    from sim.reproduce import reproduce
    seen, real = [], sim.trial.run_trial

    def shortened(config, *args, **kwargs):
        seen.append(config.design.n_segments)
        return real(dataclasses.replace(config, cycles=0.3), *args, **kwargs)

    monkeypatch.setattr(sim.trial, "run_trial", shortened)
    four = save_design(dataclasses.replace(preset("paper"), n_segments=4), tmp_path / "four.toml")
    result = reproduce(tmp_path / "rep", trials=1, scenarios=("open-loop-box-5", "box-15"), design=str(four),
                       progress=False)
    assert result.files["fig8"].exists() and seen[-1] == 4


def test_the_friction_is_drawn_around_the_designs_own_mu(tmp_path):
    import dataclasses

    from climbcap.design_io import save_design
    from climbcap.presets import preset
    from sim.reproduce import reproduction_specs
    from sim.scenarios import scenario
    grippy = save_design(dataclasses.replace(preset("paper"), mu=0.8), tmp_path / "grippy.toml")
    for design, mu in [("paper", 0.5), (str(grippy), 0.8)]:
        specs = reproduction_specs([scenario("box-15"), scenario("cylinders-25")], design, trials=20)
        for spec in specs:
            drawn = [trial.draws["mu"] for trial in spec.plan()]
            assert len(drawn) == 20 and 0.9 * mu <= min(drawn) < max(drawn) <= 1.1 * mu
            assert max(drawn) - min(drawn) > 0.1 * mu          # spread over the +-10 % band


def test_feedback_sim_replaces_the_controller_of_the_feedback_scenarios_only():
    from sim.reproduce import scenario_spec
    from sim.scenarios import scenario
    for name, paper, ours in [("box-20", "feedback", "feedback-sim"), ("pipe", "feedback", "feedback-sim"),
                              ("open-loop-box-20-14", "open-loop", "open-loop")]:
        assert scenario_spec(scenario(name))["axes"]["controller"] == [paper]
        assert scenario_spec(scenario(name), feedback="feedback-sim")["axes"]["controller"] == [ours]
    with pytest.raises(ValueError, match="feedback must be one of"):
        scenario_spec(scenario("box-20"), feedback="pid")


def test_reproduction_configs_are_the_trials_the_reproduction_plans():
    from sim.reproduce import reproduction_configs, reproduction_specs
    from sim.scenarios import scenario
    from sim.sweep.worker import build_trial_config
    configs = reproduction_configs("two-obstacles", trials=3, feedback="feedback-sim")
    (spec,) = reproduction_specs([scenario("two-obstacles")], trials=3, feedback="feedback-sim")
    planned = {t.config["seed"]: build_trial_config(t.config) for t in spec.plan()}
    assert [c.seed for c in configs] == [0, 1, 2]
    assert configs == [planned[s] for s in (0, 1, 2)]
    assert {c.controller for c in configs} == {"feedback-sim"}
    assert len({(c.start_offset, c.yaw, c.design.mu) for c in configs}) == 3      # drawn per trial


def test_the_table_says_how_the_failures_ended_and_where(tmp_path, capsys):
    """The paper's open loop without the vertical wave is "stuck after two segments" at a
    10 cm box: the table counts stuck trials (not timeouts: the body sways in place) and
    says where their heads ended, short of the far edge."""
    out = tmp_path / "rep"
    code, text, err = run(capsys, "reproduce", "--trials", "2", "--scenarios", "open-loop-box-10",
                          "--out", str(out), "--no-plots", "--json")
    assert code == 0, err
    (row,) = json.loads(text)["scenarios"]
    assert row["outcomes"] == {"stuck": 2}
    lo, hi = row["failed_heads_x_m"]
    assert lo <= hi < row["far_x_m"] == pytest.approx(0.45)
    table = (out / "reproduce.md").read_text()
    assert "failures: head ended at" in table and "(far edge 0.45 m)" in table


def test_a_budget_in_seconds_stays_in_seconds_for_another_gait_period(tmp_path):
    """The paper gives the pipe 80 s and the two obstacles 150 s; with a 6 s gait period
    they are 13.3 and 25 cycles (they were 26.7 and 50: 160 s and 300 s), while the boxes'
    14 cycles stay cycles."""
    from climbcap import PAPER_GAIT, preset
    from sim.reproduce import reproduction_specs
    from sim.scenarios import scenario
    design = tmp_path / "slow.toml"
    design.write_text('base = "paper"\n[gait]\nperiod = 6.0\n')
    pipe, box = reproduction_specs([scenario("pipe"), scenario("box-15")], str(design), trials=1)
    (pipe_trial,), (box_trial,) = pipe.plan().trials, box.plan().trials
    assert pipe_trial.config["cycles"] * pipe_trial.config["gait"]["period"] == pytest.approx(80.0)
    assert box_trial.config["cycles"] == 14.0
    assert scenario("two-obstacles").trial(preset("paper"), PAPER_GAIT.replace(period=6.0)).cycles == 25.0
    assert scenario("pipe").budget_cycles(PAPER_GAIT) == scenario("pipe").cycles            # 3 s: as before
