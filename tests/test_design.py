"""Construction-time validation of the design dataclasses and the gait parameters."""

from __future__ import annotations

import contextlib
import dataclasses
import math

import pytest

from climbcap.design import PAPER_ANTENNA_AMPLITUDE, BodyGeometry, JointLimits, RobotDesign
from climbcap.errors import DesignError
from climbcap.gait import GaitParameters
from climbcap.presets import preset

PAPER = preset("paper")

NAN, INF = math.nan, math.inf


def with_field(design: RobotDesign, dotted: str, value) -> RobotDesign:
    """Rebuild ``design`` with one (possibly dotted) field replaced; validation runs."""
    part, _, name = dotted.rpartition(".")
    if not part:
        return dataclasses.replace(design, **{name: value})
    return dataclasses.replace(design, **{part: dataclasses.replace(getattr(design, part),
                                                                    **{name: value})})


def get_field(design: RobotDesign, dotted: str):
    obj = design
    for name in dotted.split("."):
        obj = getattr(obj, name)
    return obj


@contextlib.contextmanager
def expect_error(dotted: str, *fragments: str):
    """A DesignError on field ``dotted`` whose message names it and has every fragment."""
    with pytest.raises(DesignError) as info:
        yield info
    err = info.value
    assert err.field == dotted, f"field {err.field!r} != {dotted!r}: {err}"
    message = str(err)
    assert dotted in message
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"


# ---------------------------------------------------------------- the preset itself
def test_paper_preset_is_valid_and_consistent():
    assert PAPER.name == "paper"
    assert PAPER.n_segments == 5            # the paper's duty factors D_1..D_5 (docs/paper_preset.md)
    assert PAPER.n_legs == 10
    assert PAPER.head.length + (PAPER.n_segments - 2) * PAPER.body.segment_pitch == pytest.approx(0.95)
    assert PAPER.head_joint_height == pytest.approx(0.06)
    # every float field is stored as float (ints are converted)
    assert isinstance(with_field(PAPER, "mu", 1).mu, float)
    assert isinstance(with_field(PAPER, "legs.setback", 0).legs.setback, float)


# ---------------------------------------------------------------- scalar field rules
POSITIVE_FIELDS = [
    ("body.segment_pitch", "m"), ("body.width", "m"), ("body.height", "m"),
    ("head.length", "m"), ("head.box_length", "m"),
    ("legs.length", "m"), ("legs.foot_radius", "m"),
    ("antenna.length", "m"),
    ("masses.head", "kg"), ("masses.segment", "kg"), ("masses.leg", "kg"),
    ("masses.antenna", "kg"),
    ("stall_torque", "N m"), ("mu", "(dimensionless)"), ("belly_clearance", "m"),
]
NON_NEGATIVE_FIELDS = [
    ("body.joint_height", "m"), ("legs.setback", "m"), ("legs.attach_height", "m"),
    ("masses.electronics", "kg"),
]
ALL_FLOAT_FIELDS = [f for f, _ in POSITIVE_FIELDS + NON_NEGATIVE_FIELDS]


@pytest.mark.parametrize("dotted", ALL_FLOAT_FIELDS)
@pytest.mark.parametrize("value, shown", [(NAN, "nan"), (INF, "inf"), (-INF, "-inf")])
def test_non_finite_rejected(dotted, value, shown):
    with expect_error(dotted, "must be finite", f"got {shown}"):
        with_field(PAPER, dotted, value)


@pytest.mark.parametrize("dotted, unit", POSITIVE_FIELDS)
@pytest.mark.parametrize("value, shown", [(0.0, "0"), (0, "0"), (-0.1, "-0.1"), (-1e-12, "-1e-12")])
def test_positive_fields_reject_zero_and_negative(dotted, unit, value, shown):
    with expect_error(dotted, f"must be > 0 {unit}", f"got {shown}"):
        with_field(PAPER, dotted, value)


@pytest.mark.parametrize("dotted, unit", NON_NEGATIVE_FIELDS)
def test_non_negative_fields_reject_negative(dotted, unit):
    with expect_error(dotted, f"must be >= 0 {unit}", "got -0.004"):
        with_field(PAPER, dotted, -0.004)


@pytest.mark.parametrize("dotted", ["body.joint_height", "legs.setback", "legs.attach_height",
                                    "masses.electronics"])
def test_non_negative_fields_accept_zero(dotted):
    assert get_field(with_field(PAPER, dotted, 0.0), dotted) == 0.0


@pytest.mark.parametrize("dotted", ALL_FLOAT_FIELDS)
@pytest.mark.parametrize("value, shown", [("0.1", "'0.1'"), (True, "True"), (False, "False"),
                                          (None, "None"), ([0.1], "[0.1]")])
def test_wrong_type_rejected(dotted, value, shown):
    with expect_error(dotted, "must be a number", f"got {shown}"):
        with_field(PAPER, dotted, value)


def test_error_message_format_matches_docs():
    with pytest.raises(DesignError) as info:
        with_field(PAPER, "body.segment_pitch", -0.1)
    assert str(info.value) == "body.segment_pitch must be > 0 m, got -0.1"
    assert info.value.field == "body.segment_pitch"
    assert info.value.value == -0.1


def test_design_error_is_a_value_error():
    with pytest.raises(ValueError):
        with_field(PAPER, "mu", -1.0)


# ---------------------------------------------------------------- integers and names
@pytest.mark.parametrize("value, shown", [(1, "1"), (0, "0"), (-3, "-3"), (2.0, "2.0"),
                                          (2.5, "2.5"), (True, "True"), ("6", "'6'"),
                                          (NAN, "nan"), (41, "41"), (200, "200")])
def test_n_segments_must_be_an_integer_from_2_to_40(value, shown):
    with expect_error("n_segments", "must be an integer from 2 to 40", f"got {shown}"):
        with_field(PAPER, "n_segments", value)


def test_two_segments_is_enough():
    design = dataclasses.replace(PAPER, n_segments=2,
                                 masses=dataclasses.replace(PAPER.masses, electronics_segment=2))
    assert design.n_legs == 4


@pytest.mark.parametrize("value, shown", [(0, "0"), (-1, "-1"), (1.0, "1.0"), (True, "True"),
                                          ("2", "'2'")])
def test_electronics_segment_must_be_an_index(value, shown):
    with expect_error("masses.electronics_segment", "must be a segment index >= 1",
                      f"got {shown}"):
        with_field(PAPER, "masses.electronics_segment", value)


@pytest.mark.parametrize("value", ["", 3, None])
def test_name_must_be_non_empty_string(value):
    with expect_error("name", "must be a non-empty string", f"got {value!r}"):
        with_field(PAPER, "name", value)


@pytest.mark.parametrize("part", ["body", "head", "legs", "antenna", "masses", "limits"])
def test_parts_must_have_their_type(part):
    with expect_error(part, "must be a", "got dict"):
        dataclasses.replace(PAPER, **{part: {}})


# ---------------------------------------------------------------- contradictions
def test_electronics_segment_beyond_last_segment():
    with expect_error("masses.electronics_segment", "must be <= n_segments (5)", "got 6"):
        with_field(PAPER, "masses.electronics_segment", 6)
    assert with_field(PAPER, "masses.electronics_segment", 5).masses.electronics_segment == 5
    with expect_error("masses.electronics_segment", "must be <= n_segments (2)", "got 3"):
        dataclasses.replace(PAPER, n_segments=2,
                            masses=dataclasses.replace(PAPER.masses, electronics_segment=3))


def _leg_drop(design: RobotDesign) -> float:
    return design.belly_clearance + design.legs.attach_height - design.legs.foot_radius


@pytest.mark.parametrize("shortfall", [0.0, 1e-4, 0.02])
def test_leg_too_short_to_reach_ground(shortfall):
    length = _leg_drop(PAPER) - shortfall
    with expect_error("legs.length", "so the feet reach the ground", f"got {length:g}",
                      "belly_clearance + legs.attach_height - legs.foot_radius"):
        with_field(PAPER, "legs.length", length)


def test_leg_just_long_enough_is_accepted():
    design = with_field(PAPER, "legs.length", _leg_drop(PAPER) * (1 + 1e-9))
    assert 0.0 < design.leg_droop < math.pi / 2


def test_raising_belly_makes_legs_too_short():
    # the leg stays short of the ground once the belly rises past the leg's vertical reach
    # (the antenna is lengthened so that only the legs are at fault)
    higher = PAPER.legs.length - PAPER.legs.attach_height + PAPER.legs.foot_radius + 0.005
    antenna = dataclasses.replace(PAPER.antenna, length=1.0)
    with expect_error("legs.length"):
        dataclasses.replace(PAPER, antenna=antenna, belly_clearance=higher)


@pytest.mark.parametrize("factor", [1.0, 1.2])
def test_foot_radius_must_be_below_leg_length(factor):
    length = PAPER.legs.length
    with expect_error("legs.foot_radius", f"must be < legs.length ({length:g} m)"):
        with_field(PAPER, "legs.foot_radius", length * factor)


def _antenna_needed(design: RobotDesign) -> float:
    return (design.belly_clearance + design.body.joint_height) / math.sin(5 * math.pi / 18)


def test_antenna_amplitude_constant():
    assert PAPER_ANTENNA_AMPLITUDE == pytest.approx(5 * math.pi / 18)


@pytest.mark.parametrize("factor", [0.999, 0.9, 0.5])
def test_antenna_too_short_to_reach_ground(factor):
    length = _antenna_needed(PAPER) * factor
    assert length * math.sin(5 * math.pi / 18) < PAPER.belly_clearance + PAPER.body.joint_height
    with expect_error("antenna.length", "A_a = 5 pi/18", f"got {length:g}",
                      f"needs length >= {_antenna_needed(PAPER):.4g}"):
        with_field(PAPER, "antenna.length", length)


def test_antenna_just_long_enough_is_accepted():
    length = _antenna_needed(PAPER) * (1 + 1e-9)
    assert with_field(PAPER, "antenna.length", length).antenna.length == length


def test_raising_joint_height_makes_antenna_too_short():
    # 0.05 + 0.03 = 0.08 m needs an antenna of 0.104 m > 0.10 m
    with expect_error("antenna.length"):
        with_field(PAPER, "body.joint_height", 0.03)


def test_body_box_longer_than_pitch():
    short = with_field(PAPER, "body.segment_pitch", 0.185)
    with expect_error("body.length", "must be <= body.segment_pitch (0.185 m)", "got 0.19"):
        with_field(short, "body.length", 0.19)
    assert with_field(short, "body.length", 0.185).body.length == 0.185


def test_body_joint_above_box():
    with expect_error("body.joint_height", "must be <= body.height (0.035 m)", "got 0.04"):
        BodyGeometry(segment_pitch=0.185, length=0.15, width=0.08, height=0.035,
                     joint_height=0.04)


def test_head_box_longer_than_head():
    with expect_error("head.box_length", "must be <= head.length (0.21 m)", "got 0.22"):
        with_field(PAPER, "head.box_length", 0.22)
    assert with_field(PAPER, "head.box_length", 0.21).head.box_length == 0.21


def test_leg_setback_off_its_segment():
    short = with_field(PAPER, "body.segment_pitch", 0.185)
    with expect_error("legs.setback", "must lie on its segment (<= 0.185 m)", "got 0.19"):
        with_field(short, "legs.setback", 0.19)


# ---------------------------------------------------------------- joint limits
LIMIT_NAMES = ["body_yaw", "body_pitch", "shoulder", "lift", "antenna"]


@pytest.mark.parametrize("name", LIMIT_NAMES)
@pytest.mark.parametrize("pair", [(0.5, -0.5), (0.3, 0.3), (0.0, 0.0)])
def test_limit_lower_must_be_below_upper(name, pair):
    with expect_error(f"limits.{name}", "lower must be < upper",
                      f"got [{pair[0]:g}, {pair[1]:g}]"):
        JointLimits(**{name: pair})


@pytest.mark.parametrize("name", LIMIT_NAMES)
@pytest.mark.parametrize("pair", [(0.1, 0.5), (-0.5, -0.1)])
def test_limit_must_contain_zero(name, pair):
    with expect_error(f"limits.{name}", "must contain the nominal angle 0 rad",
                      f"got [{pair[0]:g}, {pair[1]:g}]"):
        JointLimits(**{name: pair})


@pytest.mark.parametrize("pair", [(0.0, 1.0), (-1.0, 0.0), [-0.2, 0.3]])
def test_limit_may_end_at_zero_and_lists_become_tuples(pair):
    limits = JointLimits(lift=pair)
    assert limits.lift == tuple(float(v) for v in pair)
    assert isinstance(limits.lift, tuple)


@pytest.mark.parametrize("value", [0.5, "ab", (0.1,), (-1.0, 0.0, 1.0), None])
def test_limit_must_be_a_pair(value):
    with expect_error("limits.lift", "must be a [lower, upper] pair in rad"):
        JointLimits(lift=value)


@pytest.mark.parametrize("index, pair, rule", [
    (0, (NAN, 1.0), "must be finite"), (1, (-1.0, INF), "must be finite"),
    (0, ("a", 1.0), "must be a number"), (1, (-1.0, True), "must be a number"),
])
def test_limit_elements_are_numbers(index, pair, rule):
    with expect_error(f"limits.shoulder[{index}]", rule):
        JointLimits(shoulder=pair)


def test_default_limits_contain_zero():
    for name in LIMIT_NAMES:
        lo, hi = getattr(JointLimits(), name)
        assert lo < 0.0 < hi


# ---------------------------------------------------------------- gait parameters
def test_default_gait_is_the_papers():
    gait = GaitParameters()
    assert gait.duty_factor == 0.5 and gait.wave_number == 1.5 and gait.period == 3.0
    assert gait.mirror is False


@pytest.mark.parametrize("value, shown", [(0.0, "0"), (1.0, "1"), (-0.2, "-0.2"), (1.5, "1.5")])
def test_duty_factor_in_open_unit_interval(value, shown):
    with expect_error("gait.duty_factor", "must be in (0, 1)", f"got {shown}"):
        GaitParameters(duty_factor=value)


@pytest.mark.parametrize("value, rule", [(NAN, "must be finite"), ("0.5", "must be a number"),
                                         (True, "must be a number")])
def test_duty_factor_type_and_finiteness(value, rule):
    with expect_error("gait.duty_factor", rule):
        GaitParameters(duty_factor=value)


@pytest.mark.parametrize("name", ["leg_amplitude", "body_amplitude", "vertical_amplitude",
                                  "lift_amplitude"])
def test_amplitudes_non_negative(name):
    with expect_error(f"gait.{name}", "must be >= 0 rad", "got -0.1"):
        GaitParameters(**{name: -0.1})
    assert getattr(GaitParameters(**{name: 0.0}), name) == 0.0
    with expect_error(f"gait.{name}", "must be finite"):
        GaitParameters(**{name: INF})


@pytest.mark.parametrize("name, unit", [("wave_number", ""), ("period", "s")])
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_wave_number_and_period_positive(name, unit, value):
    with expect_error(f"gait.{name}", "must be > 0", f"got {value:g}"):
        GaitParameters(**{name: value})


@pytest.mark.parametrize("value", [1, 0, "yes", None])
def test_mirror_must_be_bool(value):
    with expect_error("gait.mirror", "must be true or false", f"got {value!r}"):
        GaitParameters(mirror=value)


def test_gait_ints_become_floats():
    gait = GaitParameters(period=2, wave_number=1)
    assert isinstance(gait.period, float) and isinstance(gait.wave_number, float)


# ---------------------------------------------------------------- frozen
@pytest.mark.parametrize("obj, name", [
    (PAPER, "mu"), (PAPER, "n_segments"), (PAPER, "name"), (PAPER.body, "segment_pitch"),
    (PAPER.head, "length"), (PAPER.legs, "length"), (PAPER.antenna, "length"),
    (PAPER.masses, "electronics"), (PAPER.limits, "lift"), (GaitParameters(), "period"),
])
def test_frozen(obj, name):
    before = getattr(obj, name)
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(obj, name, before)
    with pytest.raises(dataclasses.FrozenInstanceError):
        delattr(obj, name)
    assert getattr(obj, name) == before


def test_designs_are_hashable_and_compare_by_value():
    copy = dataclasses.replace(PAPER)
    assert copy == PAPER and hash(copy) == hash(PAPER)
    assert with_field(PAPER, "mu", 0.6) != PAPER


# ---------------------------------------------------------------- transformations
def test_replace_with_double_underscore():
    design = PAPER.replace(legs__length=0.09, mu=0.7)
    assert design.legs.length == 0.09 and design.mu == 0.7
    assert design.legs.foot_radius == PAPER.legs.foot_radius
    with expect_error("legs.length"):
        PAPER.replace(legs__length=0.01)


def test_scaled_keeps_design_valid():
    big = PAPER.scaled(length=2.0, mass=3.0)
    assert big.legs.length == pytest.approx(2 * PAPER.legs.length)
    assert big.total_mass == pytest.approx(3 * PAPER.total_mass)
    assert big.stall_torque == pytest.approx(6 * PAPER.stall_torque)
    assert big.front_mass_fraction() == pytest.approx(PAPER.front_mass_fraction())
