"""Designs to and from TOML: round trips, ``base = "paper"``, file errors, overrides."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import textwrap
import tomllib
from pathlib import Path

import pytest
import tomli_w
from hypothesis import given, reject, settings
from hypothesis import strategies as st

from climbcap.design import (AntennaGeometry, BodyGeometry, HeadGeometry, JointLimits,
                             LegGeometry, MassDistribution, RobotDesign)
from climbcap.design_io import (design_from_dict, design_to_dict, gait_from_dict, load_design,
                                load_design_and_gait, load_gait, save_design, with_overrides)
from climbcap.errors import DesignError, DesignFileError
from climbcap.gait import PAPER_GAIT, GaitParameters
from climbcap.presets import preset

PAPER = preset("paper")


# ---------------------------------------------------------------- helpers
def write_toml(tmp_path: Path, text: str, name: str = "design.toml") -> Path:
    """Write dedented TOML ``text`` to ``tmp_path / name``."""
    path = tmp_path / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def write_dict(tmp_path: Path, data: dict, name: str = "design.toml") -> Path:
    """Write ``data`` as TOML to ``tmp_path / name``."""
    path = tmp_path / name
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    return path


def paper_dict(**top) -> dict:
    """The paper preset in file layout, with top-level keys changed (``None`` deletes)."""
    data = design_to_dict(PAPER)
    for key, value in top.items():
        if value is None:
            del data[key]
        else:
            data[key] = value
    return data


def load_error(path: Path, *fragments: str) -> DesignFileError:
    """Load ``path``: a DesignFileError starting with the path and holding every fragment."""
    with pytest.raises(DesignFileError) as info:
        load_design(path)
    message = str(info.value)
    assert message.startswith(f"{path}: "), message
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"
    return info.value


def replace_part(design: RobotDesign, part: str, **changes) -> RobotDesign:
    return dataclasses.replace(design, **{part: dataclasses.replace(getattr(design, part),
                                                                    **changes)})


# ---------------------------------------------------------------- strategies
def _around(value: float, spread: float = 0.1):
    return st.floats(1 - spread, 1 + spread).map(lambda f: value * f)


_limit_pairs = st.tuples(st.floats(-3.0, 0.0),
                         st.floats(0.0, 3.0, exclude_min=True))
_names = st.text(st.characters(codec="utf-8"), min_size=1, max_size=12)


@st.composite
def perturbed_designs(draw) -> RobotDesign:
    """The paper preset with every field perturbed within (mostly) valid ranges."""
    p = PAPER
    n = draw(st.integers(2, 12))
    try:
        return RobotDesign(
            name=draw(_names),
            n_segments=n,
            body=BodyGeometry(segment_pitch=draw(_around(p.body.segment_pitch)),
                              length=draw(_around(p.body.length)),
                              width=draw(_around(p.body.width, 0.5)),
                              height=draw(_around(p.body.height)),
                              joint_height=draw(_around(p.body.joint_height, 1.0))),
            head=HeadGeometry(length=draw(_around(p.head.length)),
                              box_length=draw(_around(p.head.box_length))),
            legs=LegGeometry(setback=draw(_around(p.legs.setback, 1.0)),
                             attach_height=draw(_around(p.legs.attach_height)),
                             length=draw(_around(p.legs.length)),
                             foot_radius=draw(_around(p.legs.foot_radius))),
            antenna=AntennaGeometry(length=draw(_around(p.antenna.length))),
            masses=MassDistribution(head=draw(_around(p.masses.head, 0.9)),
                                    segment=draw(_around(p.masses.segment, 0.9)),
                                    leg=draw(_around(p.masses.leg, 0.9)),
                                    antenna=draw(_around(p.masses.antenna, 0.9)),
                                    electronics=draw(_around(p.masses.electronics, 1.0)),
                                    electronics_segment=draw(st.integers(1, n))),
            stall_torque=draw(st.floats(1e-3, 100.0)),
            mu=draw(st.floats(1e-3, 5.0)),
            belly_clearance=draw(_around(p.belly_clearance)),
            limits=JointLimits(**{name: draw(_limit_pairs) for name in
                                  ("body_yaw", "body_pitch", "shoulder", "lift", "antenna")}),
        )
    except DesignError:
        reject()


gaits = st.builds(
    GaitParameters,
    leg_amplitude=st.floats(0.0, 1.5), body_amplitude=st.floats(0.0, 1.5),
    vertical_amplitude=st.floats(0.0, 1.5), wave_number=st.floats(0.1, 5.0),
    duty_factor=st.floats(0.0, 1.0, exclude_min=True, exclude_max=True),
    lift_amplitude=st.floats(0.0, 1.5), period=st.floats(0.1, 30.0), mirror=st.booleans())


# ---------------------------------------------------------------- round trips
def test_preset_round_trip(tmp_path):
    path = save_design(PAPER, tmp_path / "paper.toml")
    assert path == tmp_path / "paper.toml"
    assert load_design(path) == PAPER
    assert load_design(str(path)) == PAPER
    assert load_gait(path) is None


def test_saved_file_has_documented_layout(tmp_path):
    data = tomllib.loads(save_design(PAPER, tmp_path / "d.toml").read_text(encoding="utf-8"))
    assert set(data) == {"name", "n_segments", "stall_torque", "mu", "belly_clearance",
                         "body", "head", "legs", "antenna", "masses", "limits"}
    assert data["legs"]["length"] == PAPER.legs.length
    assert data["limits"]["lift"] == list(PAPER.limits.lift)


def test_dict_round_trip_of_preset():
    data = design_to_dict(PAPER)
    assert design_from_dict(data) == PAPER
    assert design_to_dict(design_from_dict(data)) == data


def test_design_from_dict_does_not_mutate_its_input():
    data = paper_dict(base="paper", gait={"period": 2.0})
    data["legs"] = {"length": 0.09}
    snapshot = {k: (dict(v) if isinstance(v, dict) else v) for k, v in data.items()}
    design_from_dict(data)
    assert data == snapshot


@settings(max_examples=60, deadline=None)
@given(design=perturbed_designs(), gait=st.none() | gaits)
def test_save_load_round_trip_of_perturbed_designs(design, gait):
    assert design_from_dict(design_to_dict(design)) == design
    with tempfile.TemporaryDirectory() as tmp:
        path = save_design(design, Path(tmp) / "design.toml", gait=gait)
        assert load_design(path) == design
        assert load_gait(path) == gait


def test_non_ascii_name_round_trip(tmp_path):
    design = dataclasses.replace(PAPER, name="Tausendfüßler 蜈蚣")
    assert load_design(save_design(design, tmp_path / "d.toml")) == design


def test_save_design_writes_utf8_under_ascii_locale(tmp_path):
    script = textwrap.dedent("""
        import dataclasses, sys
        from climbcap.design_io import load_design, save_design
        from climbcap.presets import preset
        design = dataclasses.replace(preset(), name="Tausendf\\u00fc\\u00dfler")
        save_design(design, sys.argv[1])
        assert load_design(sys.argv[1]) == design
    """)
    env = dict(os.environ, LC_ALL="C", LANG="C", PYTHONCOERCECLOCALE="0", PYTHONUTF8="0")
    result = subprocess.run([sys.executable, "-X", "utf8=0", "-c", script,
                             str(tmp_path / "d.toml")], env=env, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


# ---------------------------------------------------------------- base = "paper"
def test_base_with_one_change(tmp_path):
    path = write_toml(tmp_path, """
        base = "paper"

        [legs]
        length = 0.09
    """)
    assert load_design(path) == replace_part(PAPER, "legs", length=0.09)


def test_base_alone_is_the_preset(tmp_path):
    assert load_design(write_toml(tmp_path, 'base = "paper"\n')) == PAPER


def test_base_with_top_level_and_limit_changes(tmp_path):
    path = write_toml(tmp_path, """
        base = "paper"
        name = "grippy"
        mu = 1
        n_segments = 8

        [limits]
        lift = [-0.1, 1.0]
    """)
    design = load_design(path)
    expected = dataclasses.replace(PAPER, name="grippy", mu=1.0, n_segments=8,
                                   limits=dataclasses.replace(PAPER.limits, lift=(-0.1, 1.0)))
    assert design == expected
    assert isinstance(design.limits.lift, tuple)


def test_base_change_is_validated(tmp_path):
    path = write_toml(tmp_path, """
        base = "paper"
        [legs]
        length = 0.05
    """)
    err = load_error(path, "legs.length", "so the feet reach the ground")
    assert isinstance(err.__cause__, DesignError) and err.__cause__.field == "legs.length"


def test_unknown_base(tmp_path):
    load_error(write_toml(tmp_path, 'base = "nope"\n'), "'nope'", "paper")


def test_non_string_base_is_a_design_error():
    with pytest.raises(DesignError):
        design_from_dict({"base": ["paper"]})


def test_full_file_without_name_is_custom_and_limits_default(tmp_path):
    data = paper_dict(name=None)
    del data["limits"]
    design = load_design(write_dict(tmp_path, data))
    assert design.name == "custom"
    assert design.limits == JointLimits()
    assert dataclasses.replace(design, name="paper") == PAPER


# ---------------------------------------------------------------- file errors
def test_missing_file(tmp_path):
    load_error(tmp_path / "absent.toml", "no such file")


def test_directory(tmp_path):
    load_error(tmp_path, "is a directory")


def test_toml_syntax_error(tmp_path):
    load_error(write_toml(tmp_path, """
        base = "paper"
        mu = = 0.5
    """), "TOML syntax error")


def test_a_json_design_is_named_as_such(tmp_path):
    """`climbcap design show --json` output given back as a design file."""
    path = tmp_path / "d.json"
    path.write_text(json.dumps(design_to_dict(PAPER)))
    with pytest.raises(DesignFileError, match=r"looks like JSON; design files are TOML"):
        load_design(path)


def test_not_utf8(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes('base = "paper"\nname = "Tausendfüßler"\n'.encode("latin-1"))
    load_error(path, "is not UTF-8 text")


@pytest.mark.parametrize("text, fragments", [
    ('mu = "high"', ["mu must be a number (dimensionless), got 'high'"]),
    ("mu = true", ["mu must be a number", "True"]),
    ("n_segments = 6.0", ["n_segments must be an integer from 2 to 40", "6.0"]),
    ('n_segments = "6"', ["n_segments must be an integer"]),
    ("name = 3", ["name must be a non-empty string"]),
    ("[legs]\nlength = \"long\"", ["legs.length must be a number", "'long'"]),
    ("[masses]\nelectronics_segment = 2.0", ["masses.electronics_segment", "2.0"]),
    ("[limits]\nlift = 0.5", ["limits.lift must be a [lower, upper] pair"]),
    ('[limits]\nlift = ["a", 1.0]', ["limits.lift[0] must be a number"]),
    ("legs = 5", ["legs must be a table", "int"]),
])
def test_wrong_type(tmp_path, text, fragments):
    load_error(write_toml(tmp_path, 'base = "paper"\n' + text + "\n"), *fragments)


@pytest.mark.parametrize("part, key", [("body", "segment_pitch"), ("legs", "length"),
                                       ("masses", "electronics_segment"),
                                       ("antenna", "length")])
def test_missing_required_field_without_base(tmp_path, part, key):
    data = paper_dict()
    del data[part][key]
    load_error(write_dict(tmp_path, data), f"{part}.{key} is a missing required field")


@pytest.mark.parametrize("part", ["body", "head", "legs", "antenna", "masses"])
def test_missing_required_table_without_base(tmp_path, part):
    load_error(write_dict(tmp_path, paper_dict(**{part: None})),
               f"{part} is a missing required table [{part}]")


@pytest.mark.parametrize("key", ["n_segments", "stall_torque", "mu", "belly_clearance"])
def test_missing_required_top_level_field_without_base(tmp_path, key):
    load_error(write_dict(tmp_path, paper_dict(**{key: None})),
               f"{key} is a missing required field")


def test_unknown_top_level_key(tmp_path):
    load_error(write_toml(tmp_path, """
        base = "paper"
        colour = "red"
    """), "colour is not a known field")


@pytest.mark.parametrize("part, key", [("legs", "lenght"), ("body", "pitch"),
                                       ("limits", "knee"), ("masses", "battery")])
def test_unknown_key_inside_table(tmp_path, part, key):
    load_error(write_toml(tmp_path, f"""
        base = "paper"
        [{part}]
        {key} = 0.1
    """), f"{part}.{key} is not a known field of [{part}]")


def test_unknown_key_in_full_file(tmp_path):
    data = paper_dict()
    data["head"]["colour"] = "red"
    load_error(write_dict(tmp_path, data), "head.colour is not a known field")


@pytest.mark.parametrize("part, key, value, fragments", [
    ("body", "segment_pitch", -0.1, ["body.segment_pitch must be > 0 m, got -0.1"]),
    ("body", "length", 0.3, ["body.length must be <= body.segment_pitch"]),
    ("head", "box_length", 0.5, ["head.box_length must be <= head.length"]),
    ("antenna", "length", 0.05, ["antenna.length must reach the ground"]),
    ("masses", "electronics_segment", 9, ["masses.electronics_segment must be <= n_segments"]),
    ("limits", "lift", [0.2, 0.5], ["limits.lift must contain the nominal angle 0 rad"]),
    ("limits", "shoulder", [0.5, -0.5], ["limits.shoulder lower must be < upper"]),
])
def test_invalid_value_in_full_file(tmp_path, part, key, value, fragments):
    data = paper_dict()
    data[part][key] = value
    path = write_dict(tmp_path, data)
    err = load_error(path, *fragments)
    assert isinstance(err.__cause__, DesignError)
    assert err.__cause__.field == f"{part}.{key}"


@pytest.mark.parametrize("key, value", [("mu", -0.5), ("belly_clearance", 0.0),
                                        ("stall_torque", float("nan")), ("mu", float("inf"))])
def test_invalid_top_level_value(tmp_path, key, value):
    err = load_error(write_dict(tmp_path, paper_dict(**{key: value})), key)
    assert err.__cause__.field == key


# ---------------------------------------------------------------- [gait]
def test_gait_table_is_read_by_load_gait_and_ignored_by_load_design(tmp_path):
    path = write_toml(tmp_path, """
        base = "paper"

        [gait]
        duty_factor = 0.6
        period = 2
        mirror = true
    """)
    assert load_design(path) == PAPER
    assert load_gait(path) == GaitParameters(duty_factor=0.6, period=2.0, mirror=True)


def test_save_design_with_gait(tmp_path):
    gait = GaitParameters(wave_number=2.0, duty_factor=0.7)
    path = save_design(PAPER, tmp_path / "d.toml", gait=gait)
    assert load_gait(path) == gait
    assert load_design(path) == PAPER


def test_no_gait_table(tmp_path):
    assert load_gait(write_toml(tmp_path, 'base = "paper"\n')) is None


@pytest.mark.parametrize("text, fragments", [
    ("[gait]\nstride = 0.1", ["gait.stride is not a known field of [gait]"]),
    ("[gait]\nduty_factor = 1.5", ["gait.duty_factor must be in (0, 1)"]),
    ("[gait]\nleg_amplitude = -0.2", ["gait.leg_amplitude must be >= 0 rad"]),
    ('[gait]\nwave_number = "x"', ["gait.wave_number must be a number, got 'x'"]),
    ("[gait]\nwave_number = 0", ["gait.wave_number must be > 0, got 0"]),
    ('[gait]\nmirror = "yes"', ["gait.mirror must be true or false"]),
    ("gait = 3", ["gait must be a table"]),
])
def test_gait_errors(tmp_path, text, fragments):
    path = write_toml(tmp_path, 'base = "paper"\n' + text + "\n")
    with pytest.raises(DesignFileError) as info:
        load_gait(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ")
    for fragment in fragments:
        assert fragment in message


@pytest.mark.parametrize("text, fragments", [
    ("[gait]\nvertical_amplitude = 100", ["gait.vertical_amplitude must be <= 1.5708 rad (90.0 deg)",
                                          "body_pitch limit", "5729.6 deg"]),
    ("[limits]\nlift = [-0.5, 0.9]\n[gait]\nlift_amplitude = 1.0", ["gait.lift_amplitude must be <= 0.9 rad",
                                                                  "lift limit"]),
])
def test_a_gait_past_the_designs_joint_limits_names_the_amplitude(tmp_path, text, fragments):
    path = write_toml(tmp_path, 'base = "paper"\n' + text + "\n")
    load_gait(path)                                  # the table alone is a valid gait
    with pytest.raises(DesignFileError) as info:
        load_design_and_gait(path)
    assert str(info.value).startswith(f"{path}: ") and all(f in str(info.value) for f in fragments)


def test_load_design_and_gait_defaults_to_the_papers_gait(tmp_path):
    assert load_design_and_gait(write_toml(tmp_path, 'base = "paper"\n')) == (PAPER, PAPER_GAIT)


def test_load_gait_file_errors(tmp_path):
    with pytest.raises(DesignFileError, match="no such file"):
        load_gait(tmp_path / "absent.toml")
    with pytest.raises(DesignFileError, match="TOML syntax error"):
        load_gait(write_toml(tmp_path, "[gait\n"))


def test_gait_from_dict_unknown_key_names_field():
    with pytest.raises(DesignError) as info:
        gait_from_dict({"stride": 1.0})
    assert info.value.field == "gait.stride"


# ---------------------------------------------------------------- with_overrides
def test_with_overrides_leg_length():
    design = with_overrides(PAPER, {"legs.length": 0.09})
    assert design == replace_part(PAPER, "legs", length=0.09)
    assert PAPER.legs.length == preset("paper").legs.length != 0.09  # the original is untouched


def test_with_overrides_several_and_top_level():
    design = with_overrides(PAPER, {"mu": 0.8, "n_segments": 9, "body.width": 0.1,
                                    "limits.lift": [-0.1, 1.0], "name": "wide"})
    assert (design.mu, design.n_segments, design.body.width, design.name) == (0.8, 9, 0.1, "wide")
    assert design.limits.lift == (-0.1, 1.0)


def test_with_overrides_empty_is_identity():
    assert with_overrides(PAPER, {}) == PAPER


def test_with_overrides_validates():
    with pytest.raises(DesignError) as info:
        with_overrides(PAPER, {"legs.length": -1.0})
    assert info.value.field == "legs.length"


@pytest.mark.parametrize("key", ["legs.lenght", "colour", "base"])
def test_with_overrides_unknown_field(key):
    with pytest.raises(DesignError) as info:
        with_overrides(PAPER, {key: 1.0})
    assert info.value.field == key
    assert "is not a known field" in str(info.value)


def test_with_overrides_non_table_prefix():
    with pytest.raises(DesignError) as info:
        with_overrides(PAPER, {"mu.value": 1.0})
    assert info.value.field == "mu.value"


@pytest.mark.parametrize("key", ["foo.bar", "gait.period", "legs.length.x"])
def test_with_overrides_unknown_table(key):
    with pytest.raises(DesignError) as info:
        with_overrides(PAPER, {key: 1.0})
    assert info.value.field == key
