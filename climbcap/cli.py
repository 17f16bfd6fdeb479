"""``climbcap`` command line. Exit status 0 on success, 2 on bad input (one line on stderr)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Sequence

from .errors import ClimbcapError

__all__ = ["main"]

_DESIGN_HELP = ("design file (TOML) or built-in preset name; default: the paper's robot "
                "(preset 'paper')")


def _load(design_arg: str | None):
    """(design, gait) from a path or preset name; the file's [gait] table if it has one."""
    from .design_io import load_design_and_gait
    from .gait import PAPER_GAIT
    from .presets import PRESETS, preset
    if design_arg is None:
        return preset("paper"), PAPER_GAIT
    if design_arg in PRESETS and not Path(design_arg).exists():
        return preset(design_arg), PAPER_GAIT
    return load_design_and_gait(design_arg)


def _cm(x: float) -> str:
    return f"{100 * x:7.2f} cm"


def _deg(x: float) -> str:
    return f"{math.degrees(x):.1f} deg"


def _format_report(report) -> str:
    d, g, b, st, hr = report.design, report.gait, report.bounds, report.stability, report.head_raise
    lines = [
        f'design "{d.name}": {d.n_segments} segments, {d.total_mass:.3f} kg, mu = {b.mu:.2f}',
        f"gait: Theta_leg {_deg(g.leg_amplitude)}, Theta_body {_deg(g.body_amplitude)}, "
        f"A_v {_deg(g.vertical_amplitude)}, xi {g.wave_number:g}, D {g.duty_factor:g}",
        "",
        f"  h0     {_cm(b.h0)}  max head-joint height over the gait cycle (phase {_deg(b.h0_phase)})",
        f"  L_c    {_cm(b.L_c)}  head joint to the centre of mass ahead of it",
        f"  L_h    {_cm(b.L_h)}  head joint to the farthest front-leg hook point",
        f"  L      {_cm(b.L)}  between the legs of the head and tail segments",
        f"  H'     {_cm(b.H_prime)}  sin(0.8 atan mu) L",
        f"  b1     {_cm(b.b1)}  h0 + max(L_c, L_h){'   <- binds' if b.binding == 'b1' else ''}",
        f"  b2     {_cm(b.b2)}  H'{'                   <- binds' if b.binding == 'b2' else ''}",
        f"  H_max  {_cm(b.H_max)}  min(b1, b2); pivot on the {b.pivot}",
        "",
        f"static stability over {len(st.phase)} phases: min margin {100 * st.min_margin:.2f} cm "
        f"at phase {_deg(st.min_margin_phase)} ({'stable' if st.stable else 'NOT stable'}; "
        f"stance feet up to {100 * st.stance_gap.max():.1f} cm above ground in the rigid rest)",
        f"head raise (stall torque {hr.stall_torque:.2f} N m):",
    ]
    for c in hr.cases:
        lines.append(
            f"  {c.n_lifted} segment{'s' if c.n_lifted > 1 else ' '} by {c.joint}: "
            f"{c.lifted_mass:.3f} kg, torque {c.torque:.2f} N m = {100 * c.torque_ratio:.0f} % of stall, "
            f"margin standing {100 * c.margin:.2f} cm / walking {100 * c.walking_margin:.2f} cm: "
            f"{'liftable' if c.liftable else 'NOT liftable'}, {'stable' if c.stable else 'NOT stable'}")
    return "\n".join(lines)


def _jsonable(obj):
    import numpy as np
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _cmd_bounds(args) -> int:
    from .bounds import analyze
    design, gait = _load(args.design)
    report = analyze(design, gait, mu=args.mu, samples=args.samples)
    sens = None
    if args.sensitivities:
        from .optimize import sensitivities
        sens = sensitivities(design if args.mu is None else design.replace(mu=args.mu), gait,
                             samples=args.samples)
    if args.json:
        data = report.as_dict()
        if sens is not None:
            data["sensitivities"] = sens.as_dict()
        print(json.dumps(_jsonable(data), indent=2))
    else:
        print(_format_report(report))
        if sens is not None:
            from .optimize.cli import format_sensitivities
            print()
            print(format_sensitivities(sens))
    return 0


def _cmd_design_validate(args) -> int:
    design, gait = _load(args.file)
    from .model import build_model
    robot = build_model(design)
    print(f"{args.file}: valid design \"{design.name}\" ({design.n_segments} segments, "
          f"{design.total_mass:.3f} kg, {robot.model.nq - 7} joints)")
    return 0


def _cmd_design_show(args) -> int:
    import dataclasses

    import tomli_w

    from .design_io import design_to_dict
    from .gait import PAPER_GAIT
    design, gait = _load(args.file)
    data = design_to_dict(design)
    if args.file is not None and gait is not PAPER_GAIT:
        data["gait"] = dataclasses.asdict(gait)
    if args.json:
        print(json.dumps(data, indent=2))
    else:
        print(tomli_w.dumps(data), end="")
    return 0


def _cmd_export_urdf(args) -> int:
    from .urdf import export_urdf
    design, _ = _load(args.design)
    text = export_urdf(design, args.output)
    if args.output is None:
        sys.stdout.write(text)
    else:
        print(f"wrote {args.output}", file=sys.stderr)
    return 0


def _mu(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return value


_MAX_SAMPLES = 3600
"""Most gait phases ``bounds --samples`` takes (memory grows about 10 kB per phase)."""


def _samples(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
    if not 4 <= value <= _MAX_SAMPLES:
        raise argparse.ArgumentTypeError(f"must be in 4..{_MAX_SAMPLES} (every 0.1 deg), got {value}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="climbcap",
        description="Vertical climbing capacity of elongate many-legged robots "
                    "(He et al., RSS 2025): bounds from a Pinocchio model of a robot design.",
        epilog="Lengths print in cm and angles in degrees; --json gives SI units (m, rad).")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = sub.add_parser("bounds", help="climbing bounds, stability and head-raise analysis",
                       description="Compute h0, L_c, L_h, L, H' = sin(0.8 atan mu) L, "
                                   "b1 = h0 + max(L_c, L_h), b2 = H', H_max = min(b1, b2), the "
                                   "static stability margin over the gait cycle and whether the "
                                   "body servo can lift one or two segments.")
    p.add_argument("design", nargs="?", help=_DESIGN_HELP)
    p.add_argument("--mu", type=_mu, help="foot/ground friction coefficient (default: the design's)")
    p.add_argument("--samples", type=_samples, default=24,
                   help="gait phases sampled per cycle, 4 to 3600 (default 24, every 15 deg)")
    p.add_argument("--sensitivities", action="store_true",
                   help="also dH_max/dp for every design and gait parameter (CasADi automatic "
                        "differentiation), largest effect first")
    p.add_argument("--json", action="store_true", help="machine-readable output in SI units")
    p.set_defaults(func=_cmd_bounds)

    p = sub.add_parser("design", help="validate or show a design file")
    dsub = p.add_subparsers(dest="design_command", metavar="ACTION", required=True)
    v = dsub.add_parser("validate", help="check a design file and build its model",
                        description="Exit 0 and a one-line summary when FILE is a valid design; "
                                    "exit 2 and the offending field otherwise.")
    v.add_argument("file", help="design file (TOML) or built-in preset name")
    v.set_defaults(func=_cmd_design_validate)
    s = dsub.add_parser("show", help="print a design (every field, and its [gait]) as TOML",
                        description="Print every field of a design, e.g. to start a new design "
                                    "file from the paper's robot: climbcap design show > mine.toml")
    s.add_argument("file", nargs="?", help=_DESIGN_HELP)
    s.add_argument("--json", action="store_true", help="JSON instead of TOML")
    s.set_defaults(func=_cmd_design_show)

    p = sub.add_parser("export-urdf", help="write the robot's URDF",
                       description="Write a URDF of the design's Pinocchio model; load it with "
                                   "pinocchio.buildModelFromUrdf(path, pinocchio.JointModelFreeFlyer()).")
    p.add_argument("design", nargs="?", help=_DESIGN_HELP)
    p.add_argument("-o", "--output", help="output file (default: standard output)")
    p.set_defaults(func=_cmd_export_urdf)

    from .optimize.cli import add_optimize_parser     # stdlib-only; CasADi loads when it runs
    add_optimize_parser(sub)
    from controller.cli import add_replay_parser     # numpy-only; the work loads when it runs
    add_replay_parser(sub)
    from sim.cli import add_reproduce_parser, add_sim_parser    # stdlib-only; MuJoCo loads when it runs
    add_sim_parser(sub)
    add_reproduce_parser(sub)
    from sim.sweep.cli import add_sweep_parsers         # stdlib-only; Dask, pandas load when they run
    add_sweep_parsers(sub)
    from hardware.cli import add_hw_parser
    add_hw_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ClimbcapError as exc:
        print(f"climbcap: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:                      # e.g. piped into `head`
        sys.stderr.close()
        return 0
    except OSError as exc:
        print(f"climbcap: error: {exc.filename or ''}: {exc.strerror}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
