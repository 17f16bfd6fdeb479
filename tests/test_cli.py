"""Tests of the ``climbcap`` command line (``climbcap.cli.main`` and the real console entry)."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
import tomllib

import pytest

from climbcap.bounds import climbing_bounds
from climbcap.cli import main
from climbcap.design_io import design_from_dict, save_design, with_overrides
from climbcap.gait import PAPER_GAIT
from climbcap.presets import preset
from cli_run import assert_one_error_line, run


# ------------------------------------------------------------------ helpers
_run = run


def _no_constants(name: str):
    raise AssertionError(f"JSON output contains the non-standard constant {name}")


def _json(text: str):
    """Strict JSON: NaN / Infinity are rejected."""
    return json.loads(text, parse_constant=_no_constants)


def _walk_numbers(obj):
    if isinstance(obj, dict):
        for v in obj.values():
            yield from _walk_numbers(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from _walk_numbers(v)
    elif isinstance(obj, float):
        yield obj


_assert_one_error_line = assert_one_error_line


def _assert_usage_error(code: int, out: str, err: str, *needles: str) -> None:
    """argparse: the usage (wrapped onto indented lines when long), then one
    ``climbcap ...: error: ...`` line."""
    assert code == 2
    assert out == ""
    lines = err.splitlines()
    assert lines[0].startswith("usage: climbcap")
    assert all(line.startswith(" ") for line in lines[1:-1]), err
    assert re.match(r"climbcap( \S+)*: error: ", lines[-1]), err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in lines[-1], (needle, err)


@pytest.fixture(scope="module")
def default_json() -> dict:
    """``climbcap bounds --json`` of the paper preset (computed once)."""
    import contextlib
    import io
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["bounds", "--json"]) == 0
    return _json(buf.getvalue())


def _write(tmp_path, text: str, name: str = "design.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# ------------------------------------------------------------------ 1. bounds (text)
def test_bounds_text_default(capsys):
    code, out, err = _run(capsys, "bounds")
    assert code == 0
    assert err == ""
    assert 'design "paper"' in out
    lines = {m.group(1): m.group(0) for m in
             (re.match(r"\s*(h0|L_c|L_h|L|H'|b1|b2|H_max)\s+-?\d+\.\d+ cm.*", ln)
              for ln in out.splitlines()) if m}
    assert set(lines) == {"h0", "L_c", "L_h", "L", "H'", "b1", "b2", "H_max"}
    assert "<- binds" in lines["b1"]
    assert "<- binds" not in lines["b2"]
    assert out.count("<- binds") == 1
    h_max = float(re.search(r"H_max\s+(\d+\.\d+) cm", out).group(1))
    assert 23.0 < h_max < 25.0
    assert "static stability" in out and "head raise" in out


def test_bounds_text_low_mu_binds_b2(capsys):
    code, out, err = _run(capsys, "bounds", "--mu", "0.3")
    assert code == 0 and err == ""
    b1 = next(ln for ln in out.splitlines() if ln.strip().startswith("b1"))
    b2 = next(ln for ln in out.splitlines() if ln.strip().startswith("b2"))
    assert "<- binds" in b2 and "<- binds" not in b1
    assert "mu = 0.30" in out


# ------------------------------------------------------------------ 2. bounds --json
def test_bounds_json(default_json):
    d = default_json
    b = d["bounds"]
    assert 0.23 < b["H_max"] < 0.25
    assert b["binding"] == "b1"
    assert b["H_max"] == pytest.approx(min(b["b1"], b["b2"]), abs=1e-15)
    assert b["b1"] == pytest.approx(b["h0"] + max(b["L_c"], b["L_h"]), abs=1e-15)
    assert b["b2"] == pytest.approx(math.sin(0.8 * math.atan(b["mu"])) * b["L"], abs=1e-15)
    assert b["units"] == "m"
    for key in ("design", "gait", "bounds", "stability", "head_raise", "versions"):
        assert key in d
    assert {"min_margin", "stable", "margin", "phase"} <= set(d["stability"])
    assert len(d["stability"]["phase"]) == 24
    assert {"stall_torque", "cases"} <= set(d["head_raise"])
    assert [c["n_lifted"] for c in d["head_raise"]["cases"]] == [1, 2]
    numbers = list(_walk_numbers(d))
    assert numbers and all(math.isfinite(x) for x in numbers)


def test_bounds_json_output_is_strict(capsys):
    code, out, err = _run(capsys, "bounds", "--json", "--mu", "0.3", "--samples", "8")
    assert code == 0 and err == ""
    assert "NaN" not in out and "Infinity" not in out
    d = _json(out)
    assert d["bounds"]["binding"] == "b2"
    assert d["bounds"]["mu"] == 0.3
    assert len(d["stability"]["phase"]) == 8


# ------------------------------------------------------------------ 3. bounds FILE / preset
def test_bounds_file_matches_api(tmp_path, capsys):
    design = with_overrides(preset(), {"name": "mine", "legs.length": 0.08, "mu": 0.6})
    gait = PAPER_GAIT.replace(leg_amplitude=0.4, wave_number=1.0)
    path = save_design(design, tmp_path / "mine.toml", gait)
    code, out, err = _run(capsys, "bounds", str(path), "--json")
    assert code == 0 and err == ""
    d = _json(out)
    assert d["design"]["name"] == "mine"
    assert d["gait"]["leg_amplitude"] == 0.4 and d["gait"]["wave_number"] == 1.0
    api = climbing_bounds(design, gait).as_dict()
    assert set(d["bounds"]) == set(api)
    for key, value in api.items():
        if isinstance(value, str):
            assert d["bounds"][key] == value, key
        else:
            assert d["bounds"][key] == pytest.approx(value, abs=1e-12, rel=0), key
    # the file's gait matters: the paper's gait gives different bounds
    assert climbing_bounds(design).h0 != pytest.approx(api["h0"], abs=1e-9)


def test_bounds_file_without_gait_uses_paper_gait(tmp_path, capsys, default_json):
    path = save_design(preset(), tmp_path / "paper.toml")
    code, out, err = _run(capsys, "bounds", str(path), "--json")
    assert code == 0 and err == ""
    assert _json(out)["bounds"] == default_json["bounds"]


def test_bounds_partial_file_inherits_base(tmp_path, capsys):
    path = _write(tmp_path, 'base = "paper"\nmu = 0.3\n')
    code, out, err = _run(capsys, "bounds", str(path), "--json")
    assert code == 0 and err == ""
    d = _json(out)
    assert d["bounds"]["mu"] == 0.3 and d["bounds"]["binding"] == "b2"
    assert d["design"]["n_segments"] == preset().n_segments


def test_bounds_preset_name(capsys, default_json):
    code, out, err = _run(capsys, "bounds", "paper", "--json")
    assert code == 0 and err == ""
    assert _json(out)["bounds"] == default_json["bounds"]
    code, text_named, _ = _run(capsys, "bounds", "paper")
    code2, text_default, _ = _run(capsys, "bounds")
    assert code == code2 == 0 and text_named == text_default


# ------------------------------------------------------------------ 4. bad inputs
@pytest.mark.parametrize("command", ["bounds", "design validate", "design show", "export-urdf"])
def test_missing_file(tmp_path, capsys, command):
    missing = tmp_path / "nope.toml"
    code, out, err = _run(capsys, *command.split(), str(missing))
    _assert_one_error_line(code, out, err, str(missing), "no such file")


def test_directory_instead_of_file(tmp_path, capsys):
    code, out, err = _run(capsys, "bounds", str(tmp_path))
    _assert_one_error_line(code, out, err, str(tmp_path), "directory")


def test_toml_syntax_error(tmp_path, capsys):
    path = _write(tmp_path, 'base = "paper"\n[body\nsegment_pitch = 0.2\n')
    code, out, err = _run(capsys, "bounds", str(path))
    _assert_one_error_line(code, out, err, str(path), "TOML syntax error", "line 2")


def test_not_utf8(tmp_path, capsys):
    path = tmp_path / "design.toml"
    path.write_bytes(b"\xff\xfe\x00name")
    code, out, err = _run(capsys, "bounds", str(path))
    _assert_one_error_line(code, out, err, str(path), "UTF-8")


@pytest.mark.parametrize("text, field", [
    ('base = "paper"\n[body]\nsegment_pitch = -0.1\n', "body.segment_pitch"),
    ('base = "paper"\n[legs]\nlength = "long"\n', "legs.length"),
    ('base = "paper"\nn_segments = 1\n', "n_segments"),
    ('base = "paper"\nmu = nan\n', "mu"),
    ('base = "paper"\n[limits]\nbody_yaw = [1, 2, 3]\n', "limits.body_yaw"),
    ('base = "paper"\n[masses]\nelectronics_segment = 9\n', "masses.electronics_segment"),
    ('base = "paper"\n[gait]\nduty_factor = 1.5\n', "gait.duty_factor"),
    ('base = "robot"\n', "base"),
    ('name = "x"\n', "body"),                       # no base: required tables missing
])
def test_invalid_field(tmp_path, capsys, text, field):
    path = _write(tmp_path, text)
    code, out, err = _run(capsys, "bounds", str(path))
    _assert_one_error_line(code, out, err, str(path), f": {field} ")


@pytest.mark.parametrize("text, field", [
    ('base = "paper"\ncolour = "red"\n', "colour"),
    ('base = "paper"\n[body]\ncolour = "red"\n', "body.colour"),
    ('base = "paper"\n[gait]\nspeed = 2.0\n', "gait.speed"),
])
def test_unknown_field(tmp_path, capsys, text, field):
    path = _write(tmp_path, text)
    code, out, err = _run(capsys, "bounds", str(path))
    _assert_one_error_line(code, out, err, f": {field} is not a known field")


@pytest.mark.parametrize("argv, needle", [
    (["--mu", "-1"], "argument --mu"),
    (["--mu=-1"], "argument --mu"),
    (["--mu", "0"], "argument --mu"),
    (["--mu", "nan"], "argument --mu"),
    (["--mu", "inf"], "argument --mu"),
    (["--mu", "abc"], "argument --mu"),
    (["--samples", "2"], "argument --samples"),
    (["--samples", "100000"], "must be in 4..3600"),
    (["--samples", "4.5"], "argument --samples"),
    (["--samples", "many"], "argument --samples"),
    (["--frobnicate"], "unrecognized arguments"),
])
def test_bad_flags(capsys, argv, needle):
    code, out, err = _run(capsys, "bounds", *argv)
    _assert_usage_error(code, out, err, needle)
    if needle.startswith("argument"):      # reported by the subcommand's parser
        assert err.splitlines()[-1].startswith("climbcap bounds: error: ")


def test_missing_command(capsys):
    code, out, err = _run(capsys)
    _assert_usage_error(code, out, err, "COMMAND")
    code, out, err = _run(capsys, "design")
    _assert_usage_error(code, out, err, "ACTION")


def test_export_urdf_unwritable_output(tmp_path, capsys):
    target = tmp_path / "no" / "such" / "dir" / "out.urdf"
    code, out, err = _run(capsys, "export-urdf", "-o", str(target))
    _assert_one_error_line(code, out, err, str(target))
    assert not target.exists()


# ------------------------------------------------------------------ 5. design validate / show
def test_design_validate_valid(tmp_path, capsys):
    path = save_design(preset(), tmp_path / "paper.toml", PAPER_GAIT)
    code, out, err = _run(capsys, "design", "validate", str(path))
    assert code == 0 and err == ""
    assert out.count("\n") == 1
    assert str(path) in out and "valid" in out and '"paper"' in out and "5 segments" in out


def test_design_validate_partial(tmp_path, capsys):
    path = _write(tmp_path, 'base = "paper"\nname = "short"\nn_segments = 4\n'
                            '[masses]\nelectronics_segment = 1\n')
    code, out, err = _run(capsys, "design", "validate", str(path))
    assert code == 0 and err == ""
    assert '"short"' in out and "4 segments" in out


def test_design_validate_invalid(tmp_path, capsys):
    path = _write(tmp_path, 'base = "paper"\n[body]\nsegment_pitch = 0\n')
    code, out, err = _run(capsys, "design", "validate", str(path))
    _assert_one_error_line(code, out, err, "body.segment_pitch")


def test_design_show_toml_roundtrip(capsys):
    code, out, err = _run(capsys, "design", "show")
    assert code == 0 and err == ""
    data = tomllib.loads(out)
    assert design_from_dict(data) == preset()
    assert {"body", "head", "legs", "antenna", "masses", "limits"} <= set(data)


def test_design_show_json_roundtrip(capsys):
    code, out, err = _run(capsys, "design", "show", "--json")
    assert code == 0 and err == ""
    assert design_from_dict(_json(out)) == preset()


def test_design_show_file_prints_every_field(tmp_path, capsys):
    path = _write(tmp_path, 'base = "paper"\nname = "mine"\n[legs]\nlength = 0.08\n')
    code, out, err = _run(capsys, "design", "show", str(path))
    assert code == 0 and err == ""
    data = tomllib.loads(out)
    assert "base" not in data
    expected = with_overrides(preset(), {"name": "mine", "legs.length": 0.08})
    assert design_from_dict(data) == expected
    # what it prints is itself a complete, loadable design file
    copy = _write(tmp_path, out, "copy.toml")
    code, out, err = _run(capsys, "design", "validate", str(copy))
    assert code == 0 and '"mine"' in out


# ------------------------------------------------------------------ 6. export-urdf
def test_export_urdf_file_loads_in_pinocchio(tmp_path, capsys):
    pin = pytest.importorskip("pinocchio")
    target = tmp_path / "out.urdf"
    code, out, err = _run(capsys, "export-urdf", "-o", str(target))
    assert code == 0
    assert out == ""
    assert str(target) in err
    model = pin.buildModelFromUrdf(str(target), pin.JointModelFreeFlyer())
    assert pin.computeTotalMass(model) == pytest.approx(preset().total_mass, rel=1e-9)
    assert model.nq - 7 > 0


def test_export_urdf_stdout(tmp_path, capsys):
    pin = pytest.importorskip("pinocchio")
    code, out, err = _run(capsys, "export-urdf")
    assert code == 0 and err == ""
    assert out.startswith("<?xml") and "<robot" in out and out.rstrip().endswith("</robot>")
    path = _write(tmp_path, out, "stdout.urdf")
    model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    assert pin.computeTotalMass(model) == pytest.approx(preset().total_mass, rel=1e-9)
    # the same text as -o writes
    target = tmp_path / "o.urdf"
    assert _run(capsys, "export-urdf", "paper", "-o", str(target))[0] == 0
    assert target.read_text(encoding="utf-8") == out


# ------------------------------------------------------------------ 7. --help
@pytest.mark.parametrize("argv, needles", [
    ([], ["climbing capacity", "bounds", "design", "export-urdf"]),
    (["bounds"], ["H_max", "--mu", "--samples", "--json"]),
    (["design"], ["validate", "show"]),
    (["design", "validate"], ["valid design", "exit 2"]),
    (["design", "show"], ["TOML", "--json"]),
    (["export-urdf"], ["URDF", "--output"]),
])
def test_help(capsys, argv, needles):
    code, out, err = _run(capsys, *argv, "--help")
    assert code == 0
    assert err == ""
    assert out.startswith("usage: climbcap")
    for needle in needles:
        assert needle in out, needle


# ------------------------------------------------------------------ real process
def _subprocess(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "climbcap.cli", *argv],
                          capture_output=True, text=True, timeout=120)


def test_subprocess_success_and_design_error(tmp_path):
    ok = _subprocess("bounds", "--json", "--samples", "8")
    assert ok.returncode == 0, ok.stderr
    assert ok.stderr == ""
    assert _json(ok.stdout)["bounds"]["binding"] == "b1"

    path = _write(tmp_path, 'base = "paper"\n[body]\nsegment_pitch = -1\n')
    bad = _subprocess("bounds", str(path))
    assert bad.returncode == 2
    assert bad.stdout == ""
    assert "Traceback" not in bad.stderr
    lines = bad.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("climbcap: error: ")
    assert "body.segment_pitch" in lines[0]


def test_subprocess_missing_file_and_bad_flag(tmp_path):
    missing = _subprocess("design", "validate", str(tmp_path / "nope.toml"))
    assert missing.returncode == 2 and missing.stdout == ""
    assert missing.stderr.splitlines() == [f"climbcap: error: {tmp_path / 'nope.toml'}: no such file"]

    flag = _subprocess("bounds", "--mu", "nan")
    assert flag.returncode == 2 and flag.stdout == ""
    assert "Traceback" not in flag.stderr
    assert flag.stderr.splitlines()[-1].startswith("climbcap bounds: error: argument --mu")
