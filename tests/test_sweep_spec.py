"""Sweep specs: expansion into a plan, every malformed spec rejected naming its field,
and trial keys (hash stability and sensitivity). No trial runs here."""

from __future__ import annotations

import copy
import dataclasses
import math

import pytest

from sim.sweep.keys import canonical_json, trial_key
from sim.sweep.spec import SweepSpecError, load_spec, spec_from_dict

BOX = {"scenario": "box", "axes": {"height": [0.05, 0.10], "cycles": 0.3}}


def _spec(**changes):
    data = copy.deepcopy(BOX)
    axes = changes.pop("axes", None)
    if axes is not None:
        data["axes"].update(axes)
    data.update(changes)
    return data


# ------------------------------------------------------------------ expansion
def test_plan_is_the_grid_product_in_spec_order():
    spec = spec_from_dict(_spec(axes={"controller": ["feedback", "open-loop"], "seed": "range(3)"}))
    plan = spec.plan()
    assert len(plan) == 2 * 2 * 3 and plan.duplicates == 0
    points = [(t.grid["height"], t.grid["controller"], t.grid["seed"]) for t in plan]
    assert points[:4] == [(0.05, "feedback", 0), (0.05, "feedback", 1), (0.05, "feedback", 2),
                          (0.05, "open-loop", 0)]
    assert len({t.key for t in plan}) == len(plan)
    t = plan.trials[0]
    assert t.config["obstacle"] == "box:height=0.05" and t.config["controller"] == "feedback"
    assert t.config["cycles"] == 0.3 and t.config["seed"] == 0 and t.problem is None
    assert plan.describe() == "12 trials (height 2 x controller 2 x seed 3)"


def test_axes_reach_the_trial_config_design_gait_and_settings(paper):
    from climbcap.gait import PAPER_GAIT
    from sim.sweep.worker import build_trial_config
    spec = spec_from_dict(_spec(axes={"mu": 0.3, "legs.length": 0.09, "design.body.segment_pitch": 0.19,
                                      "vertical_amplitude": 0.4, "gait.duty_factor": 0.6,
                                      "settings.timestep": 0.001, "yaw": 0.1, "start_offset": 0.02,
                                      "controller": "open-loop"},
                                settings={"kp": 25.0}))
    config = build_trial_config(spec.plan().trials[1].config)
    assert config.design == paper.replace(mu=0.3, legs__length=0.09, body__segment_pitch=0.19)
    assert config.gait == PAPER_GAIT.replace(vertical_amplitude=0.4, duty_factor=0.6)
    assert config.settings.timestep == 0.001 and config.settings.kp == 25.0
    assert (config.yaw, config.start_offset, config.controller, config.cycles) == (0.1, 0.02, "open-loop", 0.3)
    assert config.obstacle.height == 0.10 and config.obstacle.kind == "box"


def test_flat_ground_and_height_fields_of_other_obstacles():
    flat = spec_from_dict({"scenario": "none", "axes": {"seed": [0, 1], "cycles": 0.2}}).plan()
    assert [t.config["obstacle"] for t in flat] == [None, None]
    pile = spec_from_dict({"scenario": "pile", "axes": {"height": [0.15]}}).plan()
    assert "max_height=0.15" in pile.trials[0].config["obstacle"]
    cyl = spec_from_dict({"scenario": "cylinders:layers=nearest", "axes": {"height": [0.25]}}).plan()
    assert "height=0.25" in cyl.trials[0].config["obstacle"]


def test_draws_are_reproducible_per_grid_point():
    data = _spec(axes={"seed": [0, 1], "mu": "uniform(0.45,0.55)"})
    a = spec_from_dict(data).plan()
    b = spec_from_dict(data).plan()
    assert [t.key for t in a] == [t.key for t in b]
    mus = [t.draws["mu"] for t in a]
    assert all(0.45 <= m < 0.55 for m in mus) and len(set(mus)) == len(mus)
    assert all(t.config["design"]["mu"] == t.draws["mu"] for t in a)
    # more grid points: the old points keep their draws (and so their keys)
    more = spec_from_dict(_spec(axes={"seed": [0, 1, 2], "mu": "uniform(0.45,0.55)"})).plan()
    assert {t.key for t in a} <= {t.key for t in more}
    other = spec_from_dict({**data, "rng": 7}).plan()
    assert not {t.key for t in a} & {t.key for t in other}


def test_grid_points_with_equal_configurations_run_once():
    plan = spec_from_dict(_spec(axes={"mu": [0.5, 0.3], "controller": "feedback"})).plan()
    assert len(plan) == 4
    from climbcap.presets import preset
    assert preset("paper").mu == 0.5
    plan2 = spec_from_dict({"scenario": "box", "design": "paper",
                            "axes": {"height": [0.1], "mu": [0.5], "seed": [0]}}).plan()
    assert len(plan2) == 1


def test_invalid_design_values_become_error_trials_not_spec_errors():
    plan = spec_from_dict(_spec(axes={"legs.length": [0.08, -0.01]})).plan()
    bad = [t for t in plan if t.problem]
    assert len(bad) == 2 and all(t.grid["legs.length"] == -0.01 for t in bad)
    assert bad[0].problem[0] == "axes.legs.length" and "legs.length must be > 0" in bad[0].problem[1]
    assert bad[0].config["design"]["legs"]["length"] == -0.01


def test_a_spec_with_no_valid_trial_is_rejected():
    with pytest.raises(SweepSpecError) as e:
        spec_from_dict(_spec(axes={"legs.length": -0.01})).plan()
    assert e.value.field == "axes.legs.length" and "no valid trial" in str(e.value)
    with pytest.raises(SweepSpecError) as e:
        spec_from_dict(_spec(settings={"timestep": 0.05})).plan()
    assert e.value.field == "settings"


def test_design_file_with_a_gait_table(tmp_path, paper):
    from climbcap.design_io import save_design
    from climbcap.gait import PAPER_GAIT
    gait = PAPER_GAIT.replace(vertical_amplitude=0.5)
    save_design(paper.replace(legs__length=0.09), tmp_path / "mine.toml", gait=gait)
    (tmp_path / "s.toml").write_text('design = "mine.toml"\nscenario = "box:0.1"\n[axes]\nseed = [0]\n')
    spec = load_spec(tmp_path / "s.toml")
    assert spec.design.legs.length == 0.09 and spec.gait == gait
    assert spec.plan().trials[0].config["gait"]["vertical_amplitude"] == 0.5
    assert spec.name == "s"


# ------------------------------------------------------------------ malformed specs
BAD = [
    ({"scenario": "box:0.1", "foo": 1}, "foo", "not a known spec key"),
    ({"scenario": "box:0.1", "name": ""}, "name", "non-empty"),
    ({"scenario": "box:0.1", "rng": -1}, "rng", ">= 0"),
    ({"scenario": "box:0.1", "rng": 1.5}, "rng", "integer"),
    ({"axes": {"height": [0.1]}}, "scenario", "missing"),
    ({"scenario": 5}, "scenario", "spec string"),
    ({"scenario": "boxx"}, "scenario", "not a known obstacle"),
    ({"scenario": "none:1"}, "scenario", "takes no parameters"),
    ({"scenario": "box"}, "scenario", "needs height"),
    ({"scenario": "box:foo=1"}, "scenario", "no parameter 'foo'"),
    ({"scenario": "box:0.15", "axes": {"height": [0.1]}}, "scenario", "given twice"),
    ({"scenario": "two-boxes", "axes": {"height": [0.1]}}, "axes.height", "no single height parameter"),
    ({"scenario": "none", "axes": {"height": [0.1]}}, "axes.height", "flat ground"),
    ({"scenario": "box:0.1", "axes": [1, 2]}, "axes", "table"),
    ({"scenario": "box:0.1", "axes": {"heigth": [0.1]}}, "axes.heigth", "not a known axis"),
    ({"scenario": "box", "axes": {"height": []}}, "axes.height", "no values"),
    ({"scenario": "box", "axes": {"height": ["0.1"]}}, "axes.height[0]", "must be a number"),
    ({"scenario": "box", "axes": {"height": [0.1, True]}}, "axes.height[1]", "must be a number"),
    ({"scenario": "box", "axes": {"height": [math.nan]}}, "axes.height[0]", "finite"),
    ({"scenario": "box", "axes": {"height": {"a": 1}}}, "axes.height", "got a table"),
    ({"scenario": "box", "axes": {"height": [0.1, 0.1]}}, "axes.height", "twice"),
    ({"scenario": "box", "axes": {"height": [-0.1]}}, "axes.height", "> 0"),
    ({"scenario": "box", "axes": {"height": "normal(0.1,0.05)"}}, "axes.height", "can draw"),
    ({"scenario": "box", "axes": {"height": "uniform(0.1)"}}, "axes.height", "2 arguments"),
    ({"scenario": "box:0.1", "axes": {"mu": "gauss(0,1)"}}, "axes.mu", "unknown distribution"),
    ({"scenario": "box:0.1", "axes": {"cycles": [0]}}, "axes.cycles", "> 0"),
    ({"scenario": "box:0.1", "axes": {"cycles": True}}, "axes.cycles", "must be a number"),
    ({"scenario": "box:0.1", "axes": {"control_rate": -1.0}}, "axes.control_rate", "> 0"),
    ({"scenario": "box:0.1", "axes": {"seed": [0.5]}}, "axes.seed[0]", "integer"),
    ({"scenario": "box:0.1", "axes": {"seed": [-1]}}, "axes.seed", ">= 0"),
    ({"scenario": "box:0.1", "axes": {"seed": "uniform(0,9)"}}, "axes.seed", "range(N)"),
    ({"scenario": "box:0.1", "axes": {"seed": "range(0)"}}, "axes.seed", "empty"),
    ({"scenario": "box:0.1", "axes": {"start_offset": [-0.06]}}, "axes.start_offset", "near face"),
    ({"scenario": "box:0.1", "axes": {"controller": ["feedback", "closed"]}}, "axes.controller", "one of"),
    ({"scenario": "box:0.1", "axes": {"controller": [1]}}, "axes.controller[0]", "string"),
    ({"scenario": "box:0.1", "axes": {"mirror": "yes"}}, "axes.mirror", "true/false"),
    ({"scenario": "box:0.1", "axes": {"n_segments": "choice(5,6)"}}, "axes.n_segments", "integers"),
    ({"scenario": "box:0.1", "axes": {"n_segments": [5.5]}}, "axes.n_segments[0]", "integer"),
    ({"scenario": "box:0.1", "axes": {"legs.lenght": [0.1]}}, "axes.legs.lenght", "[legs] fields"),
    ({"scenario": "box:0.1", "axes": {"limits.shoulder": [0.1]}}, "axes.limits.shoulder", "joint limit"),
    ({"scenario": "box:0.1", "axes": {"design.foo": [0.1]}}, "axes.design.foo", "not a known axis"),
    ({"scenario": "box:0.1", "axes": {"gait.foo": [0.1]}}, "axes.gait.foo", "not a gait field"),
    ({"scenario": "box:0.1", "axes": {"settings.foo": [0.1]}}, "axes.settings.foo", "not a MuJoCo setting"),
    ({"scenario": "box:0.1", "axes": {"vertical_amplitude": [0.1], "gait.vertical_amplitude": [0.2]}},
     "axes.gait.vertical_amplitude", "given twice"),
    ({"scenario": "box:0.1", "design": "nonexistent.toml"}, "design", "neither a built-in preset"),
    ({"scenario": "box:0.1", "design": 3}, "design", "preset name"),
    ({"scenario": "box:0.1", "settings": 3}, "settings", "table"),
    ({"scenario": "box:0.1", "settings": {"foo": 1}}, "settings.foo", "not a MuJoCo setting"),
    ({"scenario": "box:0.1", "settings": {"timestep": "x"}}, "settings.timestep", "number"),
    ({"scenario": "box:0.1", "bound": {}}, "bound", "names no design field"),
    ({"scenario": "box:0.1", "bound": {"foo": "uniform(0,1)"}}, "bound.foo", "design field"),
    ({"scenario": "box:0.1", "bound": {"mu": "uniform(1)"}}, "bound.mu", "2 arguments"),
    ({"scenario": "box:0.1", "bound": {"mu": "uniform(0.4,0.6)", "samples": 0}}, "bound.samples", ">= 1"),
]


@pytest.mark.parametrize("data, field, needle", BAD, ids=[f"{f}:{n}" for _, f, n in BAD])
def test_malformed_specs_are_rejected_naming_the_field(data, field, needle):
    with pytest.raises(SweepSpecError) as e:
        spec_from_dict(data).plan()
    assert e.value.field == field, str(e.value)
    assert needle in str(e.value), str(e.value)
    assert str(e.value).startswith(field), str(e.value)


def test_a_malformed_design_file_is_a_spec_error(tmp_path):
    (tmp_path / "bad.toml").write_text("[legs]\nlength = -1\n")
    with pytest.raises(SweepSpecError) as e:
        spec_from_dict({"scenario": "box:0.1", "design": "bad.toml"}, base_dir=tmp_path)
    assert e.value.field == "design" and "bad.toml" in str(e.value)


def test_spec_file_errors_name_the_file(tmp_path):
    with pytest.raises(SweepSpecError) as e:
        load_spec(tmp_path / "missing.toml")
    assert e.value.field == "spec" and str(e.value) == f"{tmp_path / 'missing.toml'}: no such file"
    (tmp_path / "syntax.toml").write_text("scenario = \n")
    with pytest.raises(SweepSpecError) as e:
        load_spec(tmp_path / "syntax.toml")
    assert "TOML syntax error" in str(e.value) and str(e.value).startswith(str(tmp_path / "syntax.toml"))
    (tmp_path / "axis.toml").write_text('scenario = "box"\n[axes]\nheight = []\n')
    with pytest.raises(SweepSpecError) as e:
        load_spec(tmp_path / "axis.toml")
    assert str(e.value) == f"{tmp_path / 'axis.toml'}: axes.height has no values (an empty list)"


# ------------------------------------------------------------------ keys
def test_canonical_json_and_a_golden_key():
    assert canonical_json({"b": (1, -0.0), "a": 0.1}) == '{"a":0.1,"b":[1,0.0]}'
    with pytest.raises(ValueError):
        canonical_json({"x": math.inf})
    # the canonical form is part of every stored key: changing it orphans every database
    assert trial_key({"a": 1, "b": [1.5, "x", None, True]}, {"climbcap": "0.1.0", "mujoco": "3.0.0"}) == \
        "4211b770180c8035dd25e3f6f69eb73104d47d545f1835a496ba2f886b1d5757"


def test_key_is_stable_across_dict_order_and_plans():
    plan = spec_from_dict(BOX).plan()
    t = plan.trials[0]
    reordered = dict(reversed(list(t.config.items())))
    assert trial_key(reordered, plan.versions) == t.key
    assert trial_key(t.config, dict(reversed(list(plan.versions.items())))) == t.key
    assert spec_from_dict(copy.deepcopy(BOX)).plan().keys == plan.keys


def _leaves(obj, path=()):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _leaves(v, (*path, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _leaves(v, (*path, i))
    else:
        yield path, obj


def _perturbed(value):
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 1
    if isinstance(value, float):
        return value * (1 + 1e-12) if value else 1e-300
    if value is None:
        return "x"
    return value + "x"


def test_every_leaf_of_the_configuration_and_versions_changes_the_key():
    plan = spec_from_dict(BOX).plan()
    t = plan.trials[0]
    doc = {"config": t.config, "versions": plan.versions}
    leaves = list(_leaves(doc))
    assert len(leaves) > 60                         # design, gait, obstacle, settings, trial fields
    from controller import CONTROLLER_REVISION
    from sim.trial import OUTCOME_RULES
    assert plan.versions["trial_rules"] == OUTCOME_RULES       # new outcome rules: new trials
    assert plan.versions["controllers"] == CONTROLLER_REVISION   # a named controller changed: new trials
    assert {("versions", "trial_rules"), ("versions", "controllers")} <= {tuple(path) for path, _ in leaves}
    assert {path[1] for path, _ in leaves if path[0] == "config"} >= {"design", "gait", "obstacle", "settings",
                                                          "controller", "seed", "cycles", "start_offset",
                                                          "yaw", "control_rate"}
    for path, value in leaves:
        changed = copy.deepcopy(doc)
        node = changed
        for p in path[:-1]:
            node = node[p]
        node[path[-1]] = _perturbed(value)
        assert trial_key(changed["config"], changed["versions"]) != t.key, path


def test_config_holds_every_simsettings_and_trialconfig_field():
    from sim.mjcf import SimSettings
    from sim.trial import TrialConfig
    config = spec_from_dict(BOX).plan().trials[0].config
    assert set(config["settings"]) == {f.name for f in dataclasses.fields(SimSettings)}
    assert set(config) == {f.name for f in dataclasses.fields(TrialConfig)}


def test_trials_per_point_is_seeds_zero_to_n():
    plan = spec_from_dict(_spec(trials=3)).plan()
    assert len(plan) == 2 * 3 and sorted({t.grid["seed"] for t in plan.trials}) == [0, 1, 2]


@pytest.mark.parametrize("trials", [0, -2, "3", 2.5, True])
def test_bad_trials_per_point_names_the_field(trials):
    with pytest.raises(SweepSpecError) as info:
        spec_from_dict(_spec(trials=trials))
    assert info.value.field == "trials"


def test_trials_and_a_seed_axis_conflict():
    with pytest.raises(SweepSpecError, match="both set the seeds") as info:
        spec_from_dict(_spec(trials=2, axes={"seed": [4, 5]}))
    assert info.value.field == "trials"


@pytest.mark.parametrize("name", ["limit_check.toml", "limit_check_feedback_sim.toml"])
def test_the_documented_limit_checks_load_with_their_controller_and_seeds(name):
    from pathlib import Path
    docs = Path(__file__).resolve().parent.parent / "docs"
    spec = load_spec(docs / name)
    trials = spec.plan().trials
    assert {t.config["controller"] for t in trials} == {"feedback" if name == "limit_check.toml" else "feedback-sim"}
    per_point = 4 if name == "limit_check.toml" else 10
    assert len(trials) == 13 * 3 * 3 * per_point
