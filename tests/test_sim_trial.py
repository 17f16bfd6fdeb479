"""Trial runner: the simulated robot through the controller's plant interface."""

from __future__ import annotations

import numpy as np
import pytest

from sim.trial import TrialConfig, make_controller, run_trial


@pytest.fixture(scope="module")
def walk(paper):
    return run_trial(TrialConfig(paper, None, controller="open-loop", cycles=2))


def test_open_loop_walks_forward_on_flat_ground(walk):
    assert walk.outcome == "walked" and walk.reason == ""
    assert walk.series.forward_displacement()[-1] > 0.1           # m in two cycles
    assert 0.05 < walk.body_lengths_per_cycle() < 0.5
    assert abs(walk.series.centre[-1, 1]) < 0.05                  # no large drift sideways


def test_series_and_log_cover_the_trial(walk, paper):
    n = len(walk.series.time)
    assert n == len(walk.log) and walk.series.head.shape == (n, 3)
    assert walk.series.time[-1] == pytest.approx(2 * 3.0, abs=0.02)
    assert np.all(np.isfinite(walk.series.centre))
    assert walk.versions["mujoco"] and walk.config.seed == 0


def test_same_seed_same_trial(paper):
    a = run_trial(TrialConfig(paper, None, controller="feedback", cycles=0.5, seed=3))
    b = run_trial(TrialConfig(paper, None, controller="feedback", cycles=0.5, seed=3))
    assert np.array_equal(a.series.centre, b.series.centre)


def test_bad_trial_configuration_is_a_clear_error(paper):
    with pytest.raises(ValueError, match="controller must be one of"):
        TrialConfig(paper, controller="pid")
    with pytest.raises(ValueError, match="cycles must be > 0"):
        TrialConfig(paper, cycles=0)
    with pytest.raises(ValueError, match="controller must be one of"):
        make_controller("nope", paper)


def test_sim_frames_would_pass_the_checks(paper):
    """SimPlant builds frames without SensorFrame.checked; they must be valid anyway."""
    import mujoco
    from controller import SensorFrame
    from sim import SimPlant, make_controller, scene_spec
    spec, _ = scene_spec(paper)
    model = spec.compile()
    data = mujoco.MjData(model)
    plant = SimPlant(model, data, paper, 3.0, rng=0)
    ctrl = make_controller("feedback", paper)
    for _ in range(50):
        frame = plant.read()
        checked = SensorFrame.checked(plant.layout, frame.time, frame.phase, frame.joints,
                                      frame.fsr, frame.capacitance)
        assert np.array_equal(checked.fsr, frame.fsr) and np.array_equal(checked.capacitance, frame.capacitance)
        plant.write(ctrl.update(frame))
        mujoco.mj_step(model, data, nstep=5)


def test_the_replay_cli_offers_exactly_the_controllers_there_are():
    from controller import CONTROLLER_NAMES
    from controller.cli import CONTROLLERS
    assert tuple(CONTROLLERS) == CONTROLLER_NAMES
