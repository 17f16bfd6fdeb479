"""CasADi kinematics and bounds against Pinocchio, their derivatives against finite
differences, and the gait and design optimizers (climbcap.optimize)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from climbcap import PAPER_GAIT, ClimbcapError, RestPoseError
from climbcap.bounds import analyze, climbing_bounds, model_for
from climbcap.optimize import (PAPER_VERTICAL_LIMIT, OptimizationError, SensitivityError, optimize_design,
                               optimize_gait, sensitivities)
from climbcap.optimize._exact import bounds_function
from climbcap.sampling import sample_kinematics
from climbcap.symbolic import (DESIGN_PARAMETERS, GAIT_PARAMETERS, PARAMETERS, chain_kinematics,
                               parameter_values, with_parameters)
from cli_run import assert_one_error_line, run
from strategies import designs

import casadi as ca


def gaits():
    return st.builds(PAPER_GAIT.replace,
                     vertical_amplitude=st.floats(0.0, 0.6), leg_amplitude=st.floats(0.2, 0.9),
                     body_amplitude=st.floats(0.0, 0.5), wave_number=st.floats(0.8, 2.2),
                     duty_factor=st.floats(0.35, 0.7), mirror=st.booleans())


def _vec(v) -> np.ndarray:
    return np.asarray(ca.DM(ca.evalf(v)) if isinstance(v, ca.SX) else v, float).ravel()


# ------------------------------------------------------------------ kinematics
@settings(max_examples=40)
@given(designs(), st.integers(0, 2**32 - 1))
def test_casadi_chain_equals_pinocchio_on_random_configurations(design, seed):
    robot = model_for(design)
    N = design.n_segments
    q = robot.neutral()
    q[7:] = np.random.default_rng(seed).uniform(-0.8, 0.8, robot.model.nq - 7)
    kin = sample_kinematics(robot, q[None])
    p = dict(zip(DESIGN_PARAMETERS, parameter_values(design, PAPER_GAIT, DESIGN_PARAMETERS)))
    angles = {"yaw": list(q[robot.q_yaw]), "pitch": list(q[robot.q_pitch]),
              "shoulder": [[q[robot.q_shoulder[k, s]] for s in range(2)] for k in range(N)],
              "lift": [[q[robot.q_lift[k, s]] for s in range(2)] for k in range(N)],
              "antenna": q[robot.q_antenna]}
    ch = chain_kinematics(p, N, design.masses.electronics_segment, angles)
    tol = 1e-9 * (design.head.length + N * design.body.segment_pitch)
    supports = np.array([_vec(v) for v in ch.supports()])
    assert np.abs(supports - kin.supports()[0]).max() < tol
    assert np.abs(_vec(ch.com) - kin.com[0]).max() < tol
    assert np.abs(np.array([_vec(h) for h in ch.hooks]) - kin.hooks[0]).max() < tol
    assert np.abs(_vec(ch.head_axis) - kin.head_axis[0]).max() < 1e-9
    assert np.abs(_vec(ch.up) - kin.segment_up[0].mean(axis=0)).max() < 1e-9


# ------------------------------------------------------------------ the bounds
def _exact(design, gait, samples=24):
    F = bounds_function(design.n_segments, design.masses.electronics_segment, gait.mirror,
                        samples, min(math.pi / 2, design.limits.body_pitch[1]))
    out = F(parameter_values(design, gait, DESIGN_PARAMETERS),
            parameter_values(design, gait, GAIT_PARAMETERS))
    return {k: np.asarray(v).ravel() for k, v in zip(F.name_out(), out)}


@settings(max_examples=40)
@given(designs(), gaits())
def test_casadi_bounds_equal_pinocchio_for_random_designs_and_gaits(design, gait):
    try:
        report = analyze(design, gait)
    except RestPoseError:
        assume(False)
    out = _exact(design, gait)
    assume(out["settled"][0] == 1)         # walks longer than the replayed steps are flagged
    b = report.bounds
    tol = 1e-9 * b.L
    for name in ("H_max", "b1", "H_prime", "h0", "L_c", "L_h", "L"):
        assert abs(out[name][0] - getattr(b, name)) < tol, name
    assert np.abs(out["margins"] - report.stability.margin).max() < tol
    assert abs(out["torque"][0] - report.head_raise.case(1).torque) < 1e-9
    assert abs(out["total_mass"][0] - design.total_mass) < 1e-12


def test_the_paper_numbers_come_out_of_the_casadi_bounds(paper):
    out = _exact(paper, PAPER_GAIT)
    assert out["h0"][0] == pytest.approx(0.070, abs=6e-3)      # 7.54 cm, as test_bounds says
    assert out["L_h"][0] == pytest.approx(0.17, abs=5e-3)
    assert out["H_max"][0] == pytest.approx(0.24, abs=1e-2)


def _kinked(f, x, h) -> bool:
    """A kink or jump of ``f`` within ``x +/- h``: the second difference is not tiny."""
    lo, mid, hi = f(x - h), f(x), f(x + h)
    return abs(lo - 2 * mid + hi) > 1e-7 * h


@settings(max_examples=40)
@given(designs(), gaits(), st.sampled_from(PARAMETERS))
def test_sensitivities_match_central_differences_of_the_pinocchio_bounds(design, gait, name):
    try:
        sens = sensitivities(design, gait)
    except (RestPoseError, SensitivityError):
        assume(False)
    assert sens.values["H_max"] == pytest.approx(climbing_bounds(design, gait).H_max, abs=1e-9)
    value = sens.parameters[name]
    h = 1e-6 * max(abs(value), 1e-2)

    def H(v):
        try:
            d, g = with_parameters(design, gait, {name: v})
            return climbing_bounds(d, g).H_max
        except (ClimbcapError, RestPoseError):
            return math.nan
    lo, hi = H(value - h), H(value + h)
    assume(math.isfinite(lo) and math.isfinite(hi) and not _kinked(H, value, h))
    assume(not _between_pieces(design, gait, name, value, h, sens.of("H_max")[name]))
    fd = (hi - lo) / (2 * h)
    assert sens.of("H_max")[name] == pytest.approx(fd, rel=1e-5, abs=1e-7), name


def _between_pieces(design, gait, name, value, h, slope) -> bool:
    """Whether ``value`` is a point where pieces meet without a kink in H_max: the
    symbolic slope there differs from the one just beside it on both sides, as at a foot
    exactly at lift-off (xi = 1, D = 0.5: a swing foot with zero lift ties with the
    stance feet as a support; the slope is that tie's, on neither side's piece)."""
    def slope_at(v):
        d, g = with_parameters(design, gait, {name: v})
        return sensitivities(d, g).of("H_max")[name]
    try:
        beside = slope_at(value - h), slope_at(value + h)
    except (ClimbcapError, RestPoseError):
        return True
    near = [abs(b - slope) <= 1e-5 * max(abs(b), abs(slope)) + 1e-7 for b in beside]
    return not any(near)


def test_no_sensitivities_of_a_pose_the_differentiable_bounds_do_not_settle(tmp_path):
    """Six segments walking a tall vertical wave: the rest needs more tips to settle than
    the differentiable bounds replay, whose H_max (37.4 cm) is then not the model's
    (30.9 cm); the derivatives would be of that other pose, so there are none."""
    from climbcap.design_io import load_design_and_gait
    path = tmp_path / "six.toml"
    path.write_text('base = "paper"\nn_segments = 6\n[body]\nsegment_pitch = 0.455\nlength = 0.13\n'
                    '[gait]\nleg_amplitude = 0.3\nbody_amplitude = 0.65\nvertical_amplitude = 1.45\n'
                    'wave_number = 0.74\n')
    design, gait = load_design_and_gait(path)
    assert climbing_bounds(design, gait).H_max == pytest.approx(0.3093, abs=1e-4)
    with pytest.raises(SensitivityError, match="cannot be differentiated .* more than 3 tips"):
        sensitivities(design, gait)


def test_sensitivities_name_the_dimensions_that_buy_height(paper):
    ranked = [name for name, _, _ in sensitivities(paper).ranked()]
    assert ranked[0] == "head.length"              # L_h grows with the head segment
    assert sensitivities(paper).of("H_max")["legs.setback"] < 0


# ------------------------------------------------------------------ optimization
def _grid_best(design, margin, step_deg=5.0):
    best = -np.inf
    for a in np.radians(np.arange(0, 40.01, step_deg)):
        for t in np.radians(np.arange(0, 60.01, step_deg)):
            r = analyze(design, PAPER_GAIT.replace(vertical_amplitude=a, leg_amplitude=t))
            if r.stability.min_margin >= margin:
                best = max(best, r.bounds.H_max)
    return best


def test_gait_optimum_is_verified_feasible_and_beats_a_grid(paper):
    result = optimize_gait(paper)
    assert result.success and result.status == "optimal"
    assert result.min_margin >= result.required_margin
    assert result.x["vertical_amplitude"] <= PAPER_VERTICAL_LIMIT            # not a rounding error past it
    assert result.x["leg_amplitude"] <= paper.limits.shoulder[1]              # the joint range
    again = climbing_bounds(result.design, result.gait)
    assert again.H_max == pytest.approx(result.H_max, abs=1e-12)   # the figure is Pinocchio's
    assert result.H_max > result.H_max_start + 0.02
    assert result.H_max >= _grid_best(paper, result.required_margin) - 1e-9
    assert "b1" in result.binding


@pytest.mark.parametrize("margin", [0.02, 0.04])
def test_the_binding_constraints_are_those_of_the_point_returned(paper, margin):
    """At 4 cm the optimum is found by bisection (on a jump of the margin): the IPOPT
    solution at hand is the far end's, whose A_v bound was reported binding at 34 deg."""
    result = optimize_gait(paper, margin=margin)
    assert result.success
    for c in result.active:
        assert c.value == pytest.approx(c.bound, abs=1e-6), c
        name = c.name.split()[0]
        if name in result.x:
            assert c.value == pytest.approx(result.x[name], abs=1e-9), c
    assert ("bisection" in result.message) == (not result.active)


def test_a_box_that_leaves_out_the_start_holds_the_result(paper):
    result = optimize_gait(paper, bounds={"vertical_amplitude": (0.5, 0.6)})
    assert 0.5 <= result.x["vertical_amplitude"] <= 0.6
    with pytest.raises(OptimizationError, match=r"the start moved into the bounds \(leg_amplitude 0.523599 -> "
                                                r"1.2\) cannot be analysed: gait.leg_amplitude must be <= 1.0472"):
        optimize_gait(paper, bounds={"leg_amplitude": (1.2, 1.5)})


def test_a_margin_no_gait_can_meet_is_an_infeasible_result_with_the_reason(paper):
    result = optimize_gait(paper, margin=0.2)
    assert not result.success and result.status == "infeasible"
    assert "largest margin" in result.message and "20.00 cm" in result.message
    assert result.min_margin < 0.2


def test_a_mass_budget_below_the_lightest_design_is_infeasible(paper):
    result = optimize_design(paper, vary=("masses.head", "legs.length"), mass_budget=0.5)
    assert result.status == "infeasible" and not result.success
    assert "mass budget" in result.message and "lightest" in result.message


def test_design_optimization_stays_within_budget_and_rules(paper):
    budget = paper.total_mass * 1.02
    result = optimize_design(paper, vary=("head.length", "legs.length", "legs.setback"),
                             mass_budget=budget)
    assert result.success, result.message
    assert result.design.total_mass <= budget + 1e-9
    assert result.H_max > result.H_max_start + 0.01
    assert result.min_margin >= result.required_margin
    assert climbing_bounds(result.design, result.gait).H_max == pytest.approx(result.H_max)


@pytest.mark.parametrize("kwargs, needle", [
    ({"vary": ("nope",)}, "'nope' is not a gait parameter"),
    ({"vary": ()}, "vary at least one"),
    ({"bounds": {"vertical_amplitude": (0.5, 0.1)}}, "lower < upper"),
    ({"bounds": {"duty_factor": (0.3, 0.6)}}, "not varied"),
    ({"margin": math.nan}, "margin must be a finite"),
])
def test_malformed_requests_name_the_cause(paper, kwargs, needle):
    with pytest.raises(OptimizationError, match=needle):
        optimize_gait(paper, **kwargs)


# ------------------------------------------------------------------ command line
def test_optimize_cli_json_and_save(capsys, tmp_path):
    out_file = tmp_path / "best.toml"
    code, out, err = run(capsys, "optimize", "gait", "--margin", "0.01", "--json",
                         "--save", str(out_file))
    assert code == 0, err
    data = json.loads(out)
    assert data["status"] == "optimal" and data["H_max"] > 0.27
    from climbcap.design_io import load_design, load_gait
    assert climbing_bounds(load_design(out_file), load_gait(out_file)).H_max == pytest.approx(data["H_max"])


def test_optimize_cli_infeasible_exits_1_with_the_reason(capsys):
    code, out, err = run(capsys, "optimize", "gait", "--margin", "0.2")
    assert code == 1
    assert "infeasible" in out and "largest margin" in out


def test_optimize_cli_bad_input_is_one_line(capsys):
    assert_one_error_line(*run(capsys, "optimize", "gait", "--vary", "nope"), "nope")
    code, out, err = run(capsys, "optimize", "gait", "--bounds", "A_v=1")
    assert code == 2 and "NAME=LOWER:UPPER" in err


@pytest.mark.parametrize("flags", [["--mass-budget", "0.1"], ["--per-kg"], ["--segments", "4-6"]])
def test_design_only_options_are_refused_by_a_gait_optimization(capsys, flags):
    """A gait optimization keeps the design: a mass budget below its 1.51 kg is not met by
    any gait, and was silently ignored."""
    assert_one_error_line(*run(capsys, "optimize", "gait", *flags), flags[0], "optimize design", "1.510 kg")


def test_bounds_sensitivities_text_and_json(capsys):
    code, out, _ = run(capsys, "bounds", "--sensitivities")
    assert code == 0 and "dH_max/dp" in out and "head.length" in out
    code, out, _ = run(capsys, "bounds", "--sensitivities", "--json")
    grad = json.loads(out)["sensitivities"]["gradient"]["H_max"]
    assert set(grad) == set(PARAMETERS)


def test_the_parser_does_not_load_casadi():
    code = ("import sys; from climbcap.cli import build_parser; build_parser(); "
            "print('casadi' in sys.modules, 'climbcap.optimize._exact' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_every_belly_point_on_the_ground_supports_alike(paper):
    """Without a yaw wave a segment's left and right belly corners touch the ground together.
    The settling walk ends on three contacts; the CasADi margin once took only those, the
    numerics every point on the ground, and the example Hypothesis found (2026-12-21) had
    four belly corners down at phase index 3 (segments 1 and 5, left and right) and margins
    3.3 cm apart. Both now take every belly point within 1e-6 m of the ground."""
    import dataclasses
    design = dataclasses.replace(
        paper, mu=1.0, belly_clearance=0.04375,
        body=dataclasses.replace(paper.body, length=0.12333333333333334),
        head=dataclasses.replace(paper.head, box_length=0.105),
        legs=dataclasses.replace(paper.legs, setback=0.105, length=0.05709375),
        antenna=dataclasses.replace(paper.antenna, length=0.10525456919060053),
        masses=dataclasses.replace(paper.masses, electronics_segment=1))
    gait = PAPER_GAIT.replace(vertical_amplitude=0.5, leg_amplitude=0.5, body_amplitude=0.0,
                              wave_number=2.125, mirror=True)
    report = analyze(design, gait)
    out = _exact(design, gait)
    assert out["settled"][0] == 1
    assert np.abs(out["margins"] - report.stability.margin).max() < 1e-9 * report.bounds.L
    assert report.stability.margin[3] == pytest.approx(0.0397, abs=1e-4)


def test_a_leg_exactly_at_the_stance_boundary_is_classed_alike(paper):
    """With round gait numbers a leg phase can land exactly on a stance/swing boundary.
    Both sides class it by the boundary (climbcap.gait.STANCE_TIE), not by their rounding,
    so the supports, and the margins, agree. The design and gait are the example
    Hypothesis found (2026-12-21): at phase index 10 one leg is at phi = pi = 2 pi D, 4.4 cm
    above the ground; the numerics took it for a stance foot within the stance gap and the
    CasADi function for a swing foot, and the margins were 4.4e-5 m apart."""
    import dataclasses
    from climbcap.gait import in_stance
    assert not in_stance(np.array([2 * np.pi * 0.5 - 1e-15]), 0.5)[0]       # stance ends: swing
    assert in_stance(np.array([2 * np.pi - 1e-15]), 0.5)[0]                 # stance begins
    design = dataclasses.replace(
        paper, n_segments=6, mu=1.0, belly_clearance=0.05,
        body=dataclasses.replace(paper.body, segment_pitch=0.24666666666666667, length=0.12333333333333334,
                                 width=0.08, height=0.035, joint_height=0.01),
        head=dataclasses.replace(paper.head, length=0.1575, box_length=0.07875),
        legs=dataclasses.replace(paper.legs, setback=0.07875, attach_height=0.015, length=0.064125,
                                 foot_radius=0.008),
        antenna=dataclasses.replace(paper.antenna, length=0.1174934725848564),
        masses=dataclasses.replace(paper.masses, head=0.25, segment=0.12, leg=0.06, antenna=0.03,
                                   electronics=0.15, electronics_segment=1))
    gait = PAPER_GAIT.replace(vertical_amplitude=0.5, leg_amplitude=0.5, body_amplitude=0.0, wave_number=2.0)
    report = analyze(design, gait)
    out = _exact(design, gait)
    assert np.abs(out["margins"] - report.stability.margin).max() < 1e-9 * report.bounds.L
