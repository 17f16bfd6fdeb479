"""``climbcap optimize gait|design`` and the sensitivity table of ``climbcap bounds``.

The parser needs only the standard library; CasADi loads when a command runs.
"""

from __future__ import annotations

import argparse
import json
import math

__all__ = ["add_optimize_parser", "format_sensitivities", "ALIASES"]

ALIASES = {"A_v": "vertical_amplitude", "Theta_leg": "leg_amplitude",
           "Theta_body": "body_amplitude", "xi": "wave_number", "D": "duty_factor",
           "lift": "lift_amplitude"}
"""The paper's names for the gait parameters."""
_SYMBOL = {v: k for k, v in ALIASES.items()}
_ANGLES = {"vertical_amplitude", "leg_amplitude", "body_amplitude", "lift_amplitude"}


def _names(text: str) -> tuple[str, ...]:
    names = tuple(ALIASES.get(n.strip(), n.strip()) for n in text.split(",") if n.strip())
    if not names:
        raise argparse.ArgumentTypeError("name at least one parameter")
    return names


def _box(text: str) -> tuple[str, tuple[float, float]]:
    try:
        name, rng = text.split("=", 1)
        lo, hi = (float(v) for v in rng.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected NAME=LOWER:UPPER (SI units), got {text!r}") from None
    return ALIASES.get(name.strip(), name.strip()), (lo, hi)


def _number(kind: str, positive: bool = False):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number ({kind}), got {text!r}") from None
        if not math.isfinite(value) or (positive and value <= 0):
            raise argparse.ArgumentTypeError(f"must be a finite number{' > 0' if positive else ''} "
                                             f"({kind}), got {text!r}")
        return value
    return parse


def _segments(text: str) -> tuple[int, ...]:
    try:
        if "-" in text:
            lo, hi = (int(v) for v in text.split("-"))
            return tuple(range(lo, hi + 1))
        return tuple(int(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a range 4-8 or a list 4,6,8, got {text!r}") from None


def _show(name: str, value: float) -> str:
    if name in _ANGLES:
        return f"{math.degrees(value):7.2f} deg"
    if name.startswith("masses."):
        return f"{1000 * value:7.1f} g"
    if name in ("wave_number", "duty_factor", "mu") or name == "stall_torque":
        return f"{value:7.3f}"
    return f"{100 * value:7.2f} cm"


def _label(name: str) -> str:
    return f"{_SYMBOL[name]} ({name})" if name in _SYMBOL else name


def format_result(result) -> str:
    b = result.bounds
    lines = [f'{result.kind} optimization of "{result.design.name}": {result.status} '
             f"({result.message}; {result.iterations} IPOPT iterations, {result.time:.2f} s)",
             f"  H_max: {100 * result.H_max_start:.2f} cm -> {100 * result.H_max:.2f} cm"
             + (f" (b1 {100 * b.b1:.2f} cm, H' {100 * b.H_prime:.2f} cm: {b.binding} binds)" if b else "")]
    if result.objective_name != "H_max":
        lines.append(f"  {result.objective_name}: {100 * result.objective:.2f} cm/kg "
                     f"({result.design.total_mass:.3f} kg)")
    if result.kind == "design":
        lines.append(f"  segments: {result.design.n_segments}, total mass "
                     f"{result.design.total_mass:.3f} kg")
    for name, value in result.x.items():
        lines.append(f"  {_label(name):32s} {_show(name, result.start[name])} -> {_show(name, value)}")
    lines.append(f"  smallest stability margin {100 * result.min_margin:.2f} cm "
                 f"(required {100 * result.required_margin:.2f} cm)")
    if result.active:
        lines.append("  binding constraints (shadow price d objective / d bound):")
        seen = set()
        for c in result.active:
            key = (c.name, c.detail)
            if key in seen:
                continue
            seen.add(key)
            lines.append(f"    {c.name} {c.detail}".rstrip() + f": {c.multiplier:.4g}")
    return "\n".join(lines)


def format_sensitivities(sens) -> str:
    lines = [f"sensitivities of H_max = {100 * sens.values['H_max']:.2f} cm (exact derivatives of "
             f"the current piece; largest effect first):",
             f"  {'parameter':24s} {'value':>12s} {'dH_max/dp':>14s}  {'+10 %':>9s}"]
    for name, dq, effect in sens.ranked("H_max", 0.1):
        unit = sens.units[name]
        per = f"m/{unit}" if unit else "m"
        dq = 0.0 if abs(dq) < 1e-12 else dq      # rounding of an exact zero
        lines.append(f"  {name:24s} {_show(name, sens.parameters[name]):>12s} "
                     f"{dq:10.4g} {per:5s} {100 * effect:+7.2f} cm")
    return "\n".join(lines)


def _cmd_optimize(args) -> int:
    from ..cli import _jsonable, _load
    from . import optimize_design, optimize_gait
    design, gait = _load(args.design)
    bounds = dict(args.bounds or [])
    kwargs = {} if args.vary is None else {"vary": args.vary}
    if args.what == "gait":
        ignored = [flag for flag, given in (("--mass-budget", args.mass_budget is not None),
                                            ("--per-kg", args.per_kg), ("--segments", args.segments is not None))
                   if given]
        if ignored:
            from ..errors import ClimbcapError
            raise ClimbcapError(f"{', '.join(ignored)}: for `climbcap optimize design`; a gait "
                                f"optimization keeps the design (and its {design.total_mass:.3f} kg) as it is")
        result = optimize_gait(design, gait, bounds=bounds, margin=args.margin,
                               paper_limit=not args.no_paper_limit,
                               torque_fraction=args.torque_fraction, **kwargs)
    else:
        result = optimize_design(design, gait, bounds=bounds, margin=args.margin,
                                 mass_budget=args.mass_budget, per_kg=args.per_kg,
                                 segments=args.segments,
                                 torque_fraction=0.8 if args.torque_fraction is None
                                 else args.torque_fraction, **kwargs)
    if args.save and result.success:
        from ..design_io import save_design
        save_design(result.design, args.save, result.gait)
    if args.json:
        print(json.dumps(_jsonable(result.as_dict()), indent=2))
    else:
        print(format_result(result))
        if args.save and result.success:
            print(f"  wrote {args.save}")
    return 0 if result.success else 1


def add_optimize_parser(sub) -> None:
    p = sub.add_parser(
        "optimize", help="CasADi/IPOPT: the gait or design that maximizes H_max",
        description="Maximize H_max = min(h0 + max(L_c, L_h), H') over gait or design "
                    "parameters with IPOPT and exact CasADi derivatives, keeping the static "
                    "stability margin at every sampled phase, the joint ranges and (design) "
                    "the mass budget and head-raise torque. The optimum is recomputed with "
                    "Pinocchio. Exit status 0: optimal; 1: infeasible or failed (the reason "
                    "is printed); 2: bad input.",
        epilog="Gait names: A_v, Theta_leg, Theta_body, xi, D, lift (or vertical_amplitude, "
               "...); design names are dotted paths (legs.length, head.length, masses.head, "
               "...). Values print in cm, deg and g; --json and --bounds use SI (m, rad, kg).")
    p.add_argument("what", choices=("gait", "design"), help="what to vary")
    p.add_argument("design", nargs="?", help="design file (TOML) or preset name; default: "
                                             "the paper's robot")
    p.add_argument("--vary", type=_names, metavar="NAMES",
                   help="comma-separated parameters (gait default: A_v,Theta_leg; design "
                        "default: body.segment_pitch,head.length,legs.setback,legs.length,"
                        "masses.head,masses.segment)")
    p.add_argument("--bounds", type=_box, action="append", metavar="NAME=LO:HI",
                   help="box of a varied parameter in SI units (repeatable)")
    p.add_argument("--margin", type=_number("m"), default=0.02,
                   help="required static stability margin at every phase, m (default 0.02)")
    p.add_argument("--no-paper-limit", action="store_true",
                   help="drop the paper's empirical limit A_v <= 2 pi/9")
    p.add_argument("--torque-fraction", type=_number("fraction of stall", positive=True),
                   help="head-raise torque at most this fraction of the servo's stall torque "
                        "(design default 0.8; gait: off)")
    p.add_argument("--mass-budget", type=_number("kg", positive=True), help="total mass cap, kg (design)")
    p.add_argument("--per-kg", action="store_true", help="maximize H_max per kg of robot (design)")
    p.add_argument("--segments", type=_segments, metavar="4-8",
                   help="segment counts to enumerate (design)")
    p.add_argument("--save", metavar="FILE.toml", help="write the optimized design and gait")
    p.add_argument("--json", action="store_true", help="machine-readable result in SI units")
    p.set_defaults(func=_cmd_optimize)
