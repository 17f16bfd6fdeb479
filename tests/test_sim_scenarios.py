"""The paper's experiments as scenarios: each one builds and runs, and the reproduction's
randomization stays within its stated ranges and replays from the seed."""

from __future__ import annotations

import dataclasses
import math

import pytest

from climbcap.gait import PAPER_GAIT
from cli_run import run
from sim.mjcf import SimSettings
from sim.scenarios import SCENARIOS, ScenarioError, scenario
from sim.trial import run_trial


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_every_scenario_builds_and_runs(paper, name):
    config = dataclasses.replace(SCENARIOS[name].trial(paper, PAPER_GAIT, seed=1, randomize=True), cycles=0.1)
    result = run_trial(config)
    assert result.outcome in ("timeout", "stuck") and result.far_x > 0 and result.top_height > 0


def test_randomization_is_within_its_ranges_and_replays(paper):
    box = scenario("box-15")
    configs = [box.trial(paper, PAPER_GAIT, seed=s, randomize=True) for s in range(40)]
    assert all(abs(c.start_offset) <= 0.02 and abs(c.yaw) <= math.radians(3) for c in configs)
    assert all(0.9 * paper.mu <= c.design.mu <= 1.1 * paper.mu for c in configs)
    assert len({c.design.mu for c in configs}) == 40                 # really drawn
    assert box.trial(paper, PAPER_GAIT, seed=7, randomize=True) == configs[7]
    plain = box.trial(paper, PAPER_GAIT, seed=7)
    assert plain.start_offset == 0.0 and plain.yaw == 0.0 and plain.design == paper


def test_scenarios_carry_the_papers_protocol(paper):
    assert scenario("box-20").trial(paper, PAPER_GAIT).cycles == 14
    assert scenario("cylinders-25").trial(paper, PAPER_GAIT).cycles == 10
    assert scenario("pipe").trial(paper, PAPER_GAIT).cycles * PAPER_GAIT.period == pytest.approx(80.0)
    wave = scenario("open-loop-wave-box-10").trial(paper, PAPER_GAIT)
    assert wave.controller == "open-loop" and wave.gait.vertical_amplitude == pytest.approx(2 * math.pi / 9)
    assert scenario("open-loop-box-10").trial(paper, PAPER_GAIT).controller == "open-loop-flat"


def test_unknown_scenario_names_the_known_ones():
    with pytest.raises(ScenarioError, match="known: box-15"):
        scenario("box-99")


@pytest.mark.parametrize("argv, message", [
    (["sim", "--scenario", "box-99"], "unknown scenario"),
    (["sim", "--scenario", "box-15", "--height", "0.2"], "drop --height"),
    (["sim", "--scenario", "box-15", "--controller", "open-loop"], "drop --controller"),
    (["sim", "--scenario", "open-loop-box-5", "--controller", "feedback-sim"], "drop --controller"),
    (["sim", "--scenario", "box-15", "--randomize", "--yaw", "0.1"], "--randomize draws"),
    (["sim", "--randomize"], "--randomize goes with --scenario"),
])
def test_scenario_cli_errors_are_one_line(capsys, argv, message):
    code, out, err = run(capsys, *argv)
    assert code == 2 and err.count("\n") == 1 and message in err, err


def test_scenario_cli_runs_and_reports_the_paper(capsys):
    import json
    code, out, _ = run(capsys, "sim", "--scenario", "open-loop-box-5", "--randomize", "--seed", "2", "--json")
    summary = json.loads(out)
    assert code == 0 and summary["scenario"] == "open-loop-box-5" and summary["paper"] == "passes"
    assert summary["controller"] == "open-loop-flat" and summary["cycles"] == 10


def test_feedback_sim_climbs_the_20_cm_box_where_the_papers_values_do_not(capsys):
    """Seed 0 of the 20 cm box: with the paper's pitch-down selection the robot gets its
    head onto the top and stalls there, segment 2 served while segment 4 hangs off the
    near edge, and turns (docs/sim_model.md, "Why the other selection"); feedback-sim
    climbs it. A real 14-cycle trial each (about 2 s)."""
    import json
    runs = {}
    for extra in ([], ["--controller", "feedback-sim"]):
        code, out, err = run(capsys, "sim", "--scenario", "box-20", "--randomize", "--seed", "0", "--json", *extra)
        assert code == 0, err
        summary = json.loads(out)
        runs[summary["controller"]] = summary
    assert set(runs) == {"feedback", "feedback-sim"}
    assert runs["feedback"]["outcome"] == "stuck" and 0.0 < runs["feedback"]["final_head_m"][0] < 0.45
    assert runs["feedback-sim"]["outcome"] == "success" and runs["feedback-sim"]["scenario"] == "box-20"


def test_the_default_swing_lift_puts_the_heads_feet_on_the_bundle(paper):
    """Seed 1 of the 16.8 cm cylinders with the paper's controller: with the old swing
    lift of pi/4 the head's feet hang on the upper tube's front and the robot stalls before
    the bundle; with the default pi/3 they step onto it and the robot climbs it
    (docs/sim_model.md, "The swing lift"; seeds 0-9 stall in 8 with pi/4 and climb in 7
    with pi/3). Two real 10-cycle trials (about 2 s)."""
    assert PAPER_GAIT.lift_amplitude == pytest.approx(math.pi / 3)
    outcomes = {}
    for lift in (math.pi / 4, PAPER_GAIT.lift_amplitude):
        config = scenario("cylinders-15").trial(paper, PAPER_GAIT.replace(lift_amplitude=lift), seed=1, randomize=True)
        result = run_trial(config)
        outcomes[lift] = (result.outcome, float(result.series.head[-1, 0]))
    assert outcomes[math.pi / 4][0] == "stuck" and outcomes[math.pi / 4][1] < 0.0
    assert outcomes[PAPER_GAIT.lift_amplitude][0] == "success"


def test_the_default_toes_keep_every_segment_standing_on_flat_ground(paper):
    """On flat ground the feedback controller must walk like the open loop: no segment may
    read as floating. (The paper's controller: feedback-sim's pitch-down waits for a raise,
    which flat ground never gives.) With the default toes (1500 N/m) no segment's duty factor goes
    below 0.2; with the old 2000 N/m a segment dips under it (seed 1), the pitch-down bends
    the joint ahead of it, which lifts it further, and the head joint stays pitched down
    (docs/sim_model.md, "The toe stiffness"). Two real 8-cycle trials (about 1 s)."""
    default = SimSettings().toe_stiffness
    assert default == 1500.0
    locked = {}
    for stiffness in (2000.0, default):
        config = scenario("box-15").trial(paper, PAPER_GAIT, seed=1, randomize=True,
                                          settings=SimSettings(toe_stiffness=stiffness))
        config = dataclasses.replace(config, obstacle=None, controller="feedback", cycles=8)
        log = run_trial(config).log.arrays()
        walking = log["time"] > 2 * PAPER_GAIT.period          # the duty window is full
        locked[stiffness] = float((log["pitch_joint"][walking] == 1).mean())
        if stiffness == default:
            assert (log["floating"][walking] == 0).all()
            assert log["duty"][walking][:, 1:].min() >= 0.2      # the head's own is not read
    assert locked[2000.0] > 0.3 and locked[default] == 0.0


def test_the_servos_back_emf_climbs_the_tall_bundle(paper):
    """Seed 2 of the 24.6 cm cylinders with feedback-sim: with the servos' back-EMF (the
    default) the robot creeps onto the bundle after its no-hit descent and climbs it;
    with servos that have no top speed it stays in front of the bundle, bridged from the
    tubes to the ground (docs/sim_model.md, "The servos' speed"). Two real 10-cycle
    trials (about 2 s)."""
    outcomes = {}
    for speed in (SimSettings().servo_no_load_speed, math.inf):
        config = scenario("cylinders-25").trial(paper, PAPER_GAIT, seed=2, randomize=True,
                                                settings=SimSettings(servo_no_load_speed=speed))
        result = run_trial(dataclasses.replace(config, controller="feedback-sim"))
        outcomes[speed] = (result.outcome, float(result.series.head[-1, 0]))
    assert outcomes[SimSettings().servo_no_load_speed][0] == "success"
    assert outcomes[math.inf][0] == "stuck" and outcomes[math.inf][1] < 0.1


def test_the_antennas_tip_does_not_wedge_under_the_lowest_tube(paper):
    """Seed 0 of the 16.8 cm cylinders (it starts 1.4 cm farther than the nominal 5 cm),
    the paper's controller: with the old 6 mm tip the antenna slides along the ground under
    the lowest tube, where the gap's 40 deg opening is under twice the friction angle, and
    stays pinned there to the end, the head never raised; the default 1.5 cm tip meets the
    tube's front instead, and the robot climbs (docs/sim_model.md, "The antenna's tip").
    Two real 10-cycle trials (about 2 s)."""
    from sim.mjcf import ANTENNA_TIP_GEOM
    assert SimSettings().antenna_tip_radius == 0.015
    ends = {}
    for radius in (0.006, SimSettings().antenna_tip_radius):
        config = scenario("cylinders-15").trial(paper, PAPER_GAIT, seed=0, randomize=True,
                                                settings=SimSettings(antenna_tip_radius=radius))
        tip = []

        def record(model, data):
            tip.append(data.geom_xpos[model.geom(ANTENNA_TIP_GEOM).id].copy())
        result = run_trial(config, observer=record)
        ends[radius] = (result.outcome, tip[len(tip) // 2:])
    outcome, late = ends[0.006]
    assert outcome == "stuck"
    assert all(0.0 < x < 0.045 and z < 0.012 for x, _, z in late)    # under the tube's front half
    assert ends[SimSettings().antenna_tip_radius][0] == "success"
