"""Trial runner: the simulated robot through the controller's plant interface."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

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
    from sim.trial import MAX_TICKS
    TrialConfig(paper, cycles=0.999 * MAX_TICKS / 300)         # 3 s at 100 Hz: just under the most ticks
    with pytest.raises(ValueError, match="more than a trial logs"):        # its arrays: 67 GB at 1e7 cycles
        TrialConfig(paper, cycles=1.001 * MAX_TICKS / 300)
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


def test_every_segment_keeps_its_stance_feet_down_on_flat_ground(walk):
    """The sprung toes let all stance feet of the rigid body share the load: no segment
    looks floating (duty factor < 0.2) to the feedback controller on flat ground."""
    duty = np.array([row for row in walk.log.decisions()["duty"][-4:]])
    assert np.all(duty > 0.3), duty


def test_robot_friction_is_the_designs_mu_on_the_ground(paper):
    import dataclasses

    import mujoco

    from sim.mjcf import compile_model, scene_spec
    slippery = dataclasses.replace(paper, mu=0.3)
    spec, _ = scene_spec(slippery)
    model = compile_model(spec)
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=50)
    feet = [c for c in data.contact[:data.ncon] if "foot" in (model.geom(c.geom1).name + model.geom(c.geom2).name)]
    assert feet and all(c.friction[0] == pytest.approx(0.3) for c in feet)


@pytest.mark.parametrize("height, passes", [(0.05, True), (0.10, False)])
def test_open_loop_without_vertical_wave_climbs_5cm_not_10cm(paper, height, passes):
    """The paper's section IV-A, one seed each (benchmarks/reproduce_open_loop.py runs
    every case over several seeds)."""
    from sim.obstacles import Box
    result = run_trial(TrialConfig(paper, Box(height=height), controller="open-loop-flat", cycles=10))
    assert result.success is passes, (result.outcome, result.series.head[-1])
    if not passes:
        assert result.outcome == "stuck"


def test_pgs_walks_the_same_trajectory_as_newton(paper, walk):
    from sim.mjcf import SimSettings
    newton = run_trial(TrialConfig(paper, None, controller="open-loop", cycles=2,
                                   settings=SimSettings(solver="Newton")))
    assert walk.config.settings.solver == "auto"          # PGS on flat ground
    assert np.allclose(newton.series.centre[-1], walk.series.centre[-1], atol=0.01)


@pytest.mark.parametrize("obstacle, solver, jacobian", [
    (None, "PGS", "dense"), ("box:0.1", "PGS", "dense"), ("pipe", "PGS", "dense"),
    ("pile", "Newton", "sparse"), ("pipe:free_rocks=true", "Newton", "sparse")])
def test_auto_solver_and_jacobian_change_only_where_obstacle_pieces_are_free(paper, obstacle, solver,
                                                                              jacobian):
    import mujoco

    from sim.mjcf import compile_model, scene_spec
    from sim.obstacles import parse_obstacle
    spec, _ = scene_spec(paper, obstacle=None if obstacle is None else parse_obstacle(obstacle),
                         rng=np.random.default_rng(0))
    model = compile_model(spec)
    assert model.opt.solver == getattr(mujoco.mjtSolver, f"mjSOL_{solver.upper()}")
    assert model.opt.jacobian == getattr(mujoco.mjtJacobian, f"mjJAC_{jacobian.upper()}")


def test_dense_and_sparse_jacobians_differ_only_by_rounding(paper):
    from sim.mjcf import SimSettings
    from sim.obstacles import Box
    dense = run_trial(TrialConfig(paper, Box(height=0.1), controller="feedback", cycles=0.5))
    sparse = run_trial(TrialConfig(paper, Box(height=0.1), controller="feedback", cycles=0.5,
                                   settings=SimSettings(jacobian="sparse")))
    assert np.allclose(dense.series.head, sparse.series.head, rtol=0, atol=1e-9)


def test_auto_solver_is_bit_identical_to_pgs_without_free_pieces(paper):
    from sim.mjcf import SimSettings
    from sim.obstacles import Box
    auto = run_trial(TrialConfig(paper, Box(height=0.1), controller="feedback", cycles=0.5))
    pgs = run_trial(TrialConfig(paper, Box(height=0.1), controller="feedback", cycles=0.5,
                                settings=SimSettings(solver="PGS")))
    assert np.array_equal(auto.series.head, pgs.series.head)


def test_tick_count_is_not_inflated_by_rounding(paper):
    from sim.trial import control_ticks
    assert control_ticks(TrialConfig(paper, None, cycles=0.1), 0.002) == (5, 30)
    assert control_ticks(TrialConfig(paper, None, cycles=14), 0.002) == (5, 4200)


def test_sleeping_changes_nothing_without_free_pieces(paper):
    from sim.mjcf import SimSettings
    from sim.obstacles import Box
    awake = run_trial(TrialConfig(paper, Box(height=0.1), controller="feedback", cycles=1,
                                  settings=SimSettings(sleep=False)))
    asleep = run_trial(TrialConfig(paper, Box(height=0.1), controller="feedback", cycles=1))
    assert asleep.config.settings.sleep and np.array_equal(awake.series.head, asleep.series.head)


def test_a_settled_pile_sleeps_but_the_robot_never_does(paper):
    import mujoco

    from sim.mjcf import compile_model, scene_spec
    from sim.obstacles import parse_obstacle, settle
    spec, _ = scene_spec(paper, obstacle=parse_obstacle("pile"), obstacle_x=0.5, rng=np.random.default_rng(0))
    model = compile_model(spec)
    data = mujoco.MjData(model)
    settle(model, data, 1.5)
    root = model.body("segment_1").id
    assert data.body_awake[root] and data.nbody_awake < model.nbody - 1    # pieces asleep


def _move_robot(world, dx, dy, dz=0.0):
    """Shift the whole robot (its root's free joint, not a pile piece's) by (dx, dy, dz),
    m, and recompute positions."""
    import mujoco
    model, data = world.model, world.data
    root = model.body("segment_1").jntadr[0]
    assert model.jnt_type[root] == mujoco.mjtJoint.mjJNT_FREE
    adr = model.jnt_qposadr[root]
    data.qpos[adr:adr + 3] += (dx, dy, dz)
    mujoco.mj_forward(model, data)


def _head(world):
    return world.data.site_xpos[world.model.site("head_joint").id].copy()


@pytest.mark.parametrize("ahead, sideways, outcome", [(1.2, 0.0, "success"), (0.05, 1.5, "detour")])
def test_the_head_must_pass_the_far_edge_over_the_obstacle_not_beside_it(paper, ahead, sideways, outcome):
    """A robot that walks around the box (its head past the far edge but outside the box's
    width) is a detour, not a climb. The robot is moved there, whole, and stepped once."""
    from sim.obstacles import Box
    from sim.trial import TrialWorld
    world = TrialWorld(TrialConfig(paper, Box(height=0.15, width=1.2), controller="open-loop", cycles=1))
    assert world.half_width == pytest.approx(0.6)
    _move_robot(world, world.far_x + ahead - _head(world)[0], sideways)   # the box spans y = +-0.6 m
    assert world.step()                                     # the trial ends at once
    result = world.result(log=None)
    assert result.outcome == outcome
    assert result.head_past_far_edge is (outcome == "success")
    if outcome == "detour":
        assert "beside the obstacle" in result.reason and result.time_to_success is None


@pytest.mark.parametrize("onto, outcome", [("first", "detour"), ("second", "side-exit")])
def test_a_head_that_was_over_the_last_top_and_leaves_it_by_a_side_is_a_side_exit(paper, onto, outcome):
    """Two boxes: the robot lifted whole over the middle of one box's top for one tick,
    then moved beside the course past the far edge. Over the second box's top it climbed
    on and left by a side (side-exit); over the first only, it went around the second
    (detour)."""
    from sim.obstacles import TwoBoxes
    from sim.trial import TrialWorld
    world = TrialWorld(TrialConfig(paper, TwoBoxes(), controller="open-loop", cycles=1))
    box = world.info.details["boxes"][0 if onto == "first" else 1]
    head = _head(world)
    _move_robot(world, (box["near_x"] + box["far_x"]) / 2 - head[0], 0.0, box["height"] + 0.1 - head[2])
    assert not world.step()
    assert (world.top_time is not None) is (onto == "second")
    _move_robot(world, world.far_x + 0.05 - _head(world)[0], 1.5)
    assert world.step()
    result = world.result(log=None)
    assert result.outcome == outcome and not result.head_past_far_edge
    assert "beside the obstacle" in result.reason
    assert ("over the top from" in result.reason) is (outcome == "side-exit")


def test_the_summit_time_is_when_the_head_first_goes_over_the_piles_top_layer(paper):
    """The robot, lifted whole above the settled pile with its head joint over a bridge of
    the top layer, is over the summit after one tick; at the start it is not."""
    from sim.obstacles import CylinderPile
    from sim.trial import TrialWorld
    world = TrialWorld(TrialConfig(paper, CylinderPile(), cycles=1))
    data = world.data
    assert world.summit.height == pytest.approx(0.18, abs=0.005)
    assert not world.step() and world.summit_time is None          # 5 cm before the pile
    piece, head = data.geom_xpos[world.summit.geoms[0]], _head(world)
    _move_robot(world, piece[0] - head[0], piece[1] - head[1], world.summit.height + 0.05)
    world.step()
    result = world.result(log=None)
    assert result.reached_summit is True and result.summit_time == pytest.approx(data.time)
    assert result.summit_height == world.summit.height
    assert (result.top_time, result.exit_top) == (result.summit_time, result.summit_height)  # the heap's top
    flat = TrialWorld(TrialConfig(paper, None, cycles=0.1))
    assert flat.summit is None and flat.result(log=None).summit_height is None
    assert flat.result(log=None).reached_summit is False


def _world_with_robot_root(paper, obstacle):
    import mujoco

    from sim.mjcf import ROBOT_ROOT
    from sim.trial import TrialWorld
    world = TrialWorld(TrialConfig(paper, obstacle, cycles=1))
    joint = world.model.body(ROBOT_ROOT).jntadr[0]
    assert world.model.jnt_type[joint] == mujoco.mjtJoint.mjJNT_FREE
    return world, int(world.model.jnt_dofadr[joint])


@pytest.mark.parametrize("kick, reason", [((0, 0, 20.0, 0, 0, 0), "runaway motion"),
                                          ((0, 0, 0, 0, 0, 150.0), "runaway motion"),
                                          ((np.nan, 0, 0, 0, 0, 0), "MuJoCo warning mjWARN_BADQVEL")])
def test_a_robot_flung_spun_or_broken_is_a_diverged_trial(paper, kick, reason):
    """20 m/s up, 150 rad/s about the vertical, or a NaN velocity (MuJoCo resets the state
    and warns): the trial ends at once as "diverged", with the cause."""
    world, dof = _world_with_robot_root(paper, None)
    world.data.qvel[dof:dof + 6] = kick
    assert world.step()
    result = world.result(log=None)
    assert (result.outcome, result.reason) == ("diverged", reason)


def test_divergence_watches_the_robot_not_the_first_free_body(paper):
    """In the pile the robot's free joint is not the scene's first; a pile piece flung at
    20 m/s is not the robot running away, the robot flung is."""
    from sim.obstacles import CylinderPile
    world, dof = _world_with_robot_root(paper, CylinderPile())
    assert dof != 0
    world.data.qvel[2] = 20.0                        # the first free joint: a pile piece
    assert not world.step() and world.outcome is None
    world.data.qvel[dof + 2] = 20.0
    assert world.step() and (world.outcome, world.reason) == ("diverged", "runaway motion")


@pytest.mark.parametrize("yaw, clear", [(0.0, True), (0.5, True), (-1.5, True), (2.5, False), (-math.pi, False)])
def test_a_robot_that_would_start_inside_the_box_is_refused(paper, yaw, clear):
    """Turned about its head segment, 5 cm + reach before the 10 cm box, the robot clears
    the box to past a right angle (about 2 rad); turned further, its body starts inside
    it: SimModelError naming the part, before any physics runs."""
    from sim.mjcf import SimModelError
    from sim.obstacles import Box
    from sim.trial import TrialWorld
    config = TrialConfig(paper, Box(height=0.1), cycles=0.1, yaw=yaw)
    if clear:
        assert TrialWorld(config).data.time == 0.0
    else:
        with pytest.raises(SimModelError, match=r"the robot starts inside the obstacle: \w+ is [\d.]+ cm into"):
            TrialWorld(config)


def test_world_series_grow_past_the_planned_ticks(paper):
    """The HIL emulator may step a world past its planned ticks: the preallocated series
    grow and keep every tick."""
    from sim.trial import TrialWorld
    world = TrialWorld(TrialConfig(paper, None, controller="feedback", cycles=0.05))
    for _ in range(world.ticks + 7):
        world.step()
    series = world.series()
    assert len(series.time) == world.ticks + 7 == len(world.heads) == len(world.centres)
    assert np.all(np.diff(series.time) > 0) and np.all(np.isfinite(series.centre))


def test_a_trial_run_through_keeps_its_first_end(paper):
    """through=True runs every cycle past the success (the rest of the climb, for Fig. 8):
    the outcome and its time are those of the first end, and the same as a stopped trial's."""
    from sim.obstacles import Box
    config = TrialConfig(paper, Box(height=0.05), controller="open-loop-flat", cycles=10)
    stopped, through = run_trial(config), run_trial(config, through=True)
    assert stopped.outcome == through.outcome == "success"
    assert through.time_to_success == stopped.time_to_success < through.series.time[-1]
    assert len(through.series.time) == 3000 > len(stopped.series.time)      # 10 cycles at 100 Hz
    n = len(stopped.series.time)
    assert np.array_equal(through.series.head[:n], stopped.series.head)


def _benchmark(name: str):
    """The module ``benchmarks/<name>.py``, whose measurement a test shares (as
    ``story.py`` is shared the other way)."""
    import importlib.util
    import sys
    from pathlib import Path
    if name not in sys.modules:         # registered first: its dataclasses look themselves up there
        path = Path(__file__).resolve().parents[1] / "benchmarks" / f"{name}.py"
        spec = importlib.util.spec_from_file_location(name, path)
        sys.modules[name] = module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    return sys.modules[name]


def test_the_open_loop_stalls_on_an_incline_near_b2s_four_fifths_of_the_friction_angle():
    """b2 pictures the robot on an incline that stops it above 0.8 atan mu (21.3 deg at
    mu = 0.5): the open loop walks up 4 deg below that and slides back 4 deg above it."""
    import math
    incline_speed = _benchmark("incline_stall").incline_speed
    stall = math.degrees(0.8 * math.atan(0.5))
    assert incline_speed("open-loop", 0.5, stall - 4.0, cycles=3.0) > 0.01
    assert incline_speed("open-loop", 0.5, stall + 4.0, cycles=3.0) < 0.0


def test_the_contact_force_balance_of_a_steady_walk_closes(paper):
    """``benchmarks/stall_forces.py`` averages the contact forces at every physics step:
    over a cycle of a steady walk on flat ground they carry the robot's weight and net no
    force along x (sampled at the control ticks instead, every fourth step, it reads
    -0.64 N)."""
    balance = _benchmark("stall_forces").force_balance(
        TrialConfig(paper, None, controller="feedback", cycles=3.0), (3.0, 6.0))
    fx, fz = balance.net
    assert abs(fx) < 0.05
    assert fz == pytest.approx(balance.weight, rel=0.01)
    feet = [p for p in balance.parts if p.part.startswith("foot_") and p.surface == "ground"]
    assert len(feet) == 5 and all(p.fz > 0.5 and 0.0 < p.friction_use <= 1.0 + 1e-6 for p in feet)


def test_the_layout_check_changes_the_boxes_the_robot_walks_on():
    """``benchmarks/two_obstacles_layout.py`` runs the reproduction's two-obstacle draws
    with the beams' friction, their layout or the gap changed, or without beams: the built
    world has them so, and the draw is the same."""
    import mujoco

    from sim.reproduce import reproduction_configs
    from sim.trial import TrialWorld
    layout = _benchmark("two_obstacles_layout")
    (config,) = reproduction_configs("two-obstacles", trials=1)

    def beams_and_second_face(c):
        world = TrialWorld(c)
        model, data = world.model, world.data
        names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or "" for g in range(model.ngeom)]
        beams = {round(float(model.geom_friction[g, 0]), 6) for g, n in enumerate(names) if "/beam_" in n}
        second = names.index("obstacle/two-boxes/second")
        return beams, round(float(data.geom_xpos[second, 0] - model.geom_size[second, 0]), 6)

    assert beams_and_second_face(config) == ({0.3}, 0.95)
    assert beams_and_second_face(layout.with_boxes(config, {"beam_friction": 0.45})) == ({0.45}, 0.95)
    assert beams_and_second_face(layout.with_boxes(config, layout.NO_BEAMS)) == (set(), 0.95)
    wider = layout.with_boxes(config, {"gap": 0.6})
    assert beams_and_second_face(wider) == ({0.3}, 1.05)
    assert (wider.seed, wider.start_offset, wider.yaw, wider.design) == \
        (config.seed, config.start_offset, config.yaw, config.design)
    assert layout.label({"gap": 0.6}) == "gap 0.6 m" and layout.label(layout.NO_BEAMS) == "no beams"

    sparse = layout.beam_layout("0.02x0.02@0.15")
    world = TrialWorld(layout.with_boxes(config, sparse))
    model, data = world.model, world.data
    beams = [g for g in range(model.ngeom) if "/beam_" in (model.geom(g).name or "")]
    assert len(beams) == 6                              # 3 a box: 0.43 m of span at 0.15 m
    assert np.allclose(model.geom_size[beams], [0.01, 0.6, 0.01])
    assert sorted({round(float(data.geom_xpos[g, 2] + 0.01), 6) for g in beams}) == [0.13, 0.15]
    assert layout.label(sparse) == "beams 2 cm high, 2 cm wide, every 15 cm"
    with pytest.raises(ValueError, match="THICKNESSxWIDTH@PITCH"):
        layout.beam_layout("0.02x0.02")


# ------------------------------------------------------------------ stuck or still advancing
_PERIOD = 3.0


@settings(max_examples=60, deadline=None)
@given(speed=st.floats(-0.05, 0.2), sway=st.floats(0.0, 0.05), phase=st.floats(0.0, 2 * math.pi),
       cycles=st.floats(4.0, 20.0))
def test_net_advance_is_the_drift_whatever_the_sway(speed, sway, phase, cycles):
    """Law: over the last STUCK_CYCLES cycles the net advance of a drift of ``speed`` m per
    gait cycle is 3 x speed, whatever sway at the gait's period rides on it."""
    from sim.outcomes import STUCK_CYCLES, net_advance
    t = np.arange(0.0, cycles * _PERIOD + 1e-9, 0.01)
    x = speed * t / _PERIOD + sway * np.sin(2 * math.pi * t / _PERIOD + phase)
    advance, over = net_advance(t, x, _PERIOD)
    assert over == pytest.approx(STUCK_CYCLES)
    assert advance == pytest.approx(STUCK_CYCLES * speed, abs=1e-3)


@settings(max_examples=30, deadline=None)
@given(duration=st.floats(0.05, 4 * _PERIOD), speed=st.floats(-0.05, 0.2))
def test_a_trial_too_short_for_the_window_uses_what_it_has(duration, speed):
    """Law: a trial shorter than STUCK_CYCLES + 1 cycles is judged over all but its last
    cycle, and one of a cycle or less end to end; either way a steady drift comes out."""
    from sim.outcomes import net_advance
    t = np.linspace(0.0, duration, max(3, int(duration / 0.01)))
    advance, over = net_advance(t, speed * t / _PERIOD, _PERIOD)
    cycles = duration / _PERIOD
    assert over == pytest.approx(cycles if cycles <= 1 else min(cycles - 1, 3))
    assert advance == pytest.approx(speed * over, abs=1e-3)


def test_a_robot_pinned_at_a_face_is_stuck_though_it_sways(paper):
    """At a 40 cm box the body sways 3.7 cm within each cycle in place: the centre's range
    over the last cycle (the rule until 2026-12-22) read that as moving, a timeout."""
    from sim.obstacles import Box
    result = run_trial(TrialConfig(paper, Box(height=0.4), cycles=6))
    s = result.series
    last = s.time >= s.time[-1] - _PERIOD
    assert s.centre[last, 0].max() - s.centre[last, 0].min() > 0.01      # the sway alone
    assert result.outcome == "stuck", result.reason
    assert "short of the far edge" in result.reason
