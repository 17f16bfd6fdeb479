"""``climbcap replay``: run a recording of sensor frames through a controller offline.

Registered by :func:`climbcap.cli.build_parser` through :func:`add_replay_parser`. This
module imports only argparse at load time; the work is imported when the command runs.
"""

from __future__ import annotations

import argparse
import math
import sys

from .controllers import SIM_FEEDBACK_CHOICES

__all__ = ["add_replay_parser", "CONTROLLERS"]

CONTROLLERS = {
    "feedback": "the paper's tactile feedback controller (head and pitch-down laws)",
    "open-loop": "the wave templates with the vertical wave, antenna probing",
    "open-loop-flat": "the wave templates without the vertical wave (A_v = 0)",
    "feedback-sim": f"the feedback controller with the simulator's choices: {SIM_FEEDBACK_CHOICES} "
                    "(docs/sim_model.md)",
}

_DESCRIPTION = """\
Feed every frame of a recording (the climbcap-frames JSON Lines format of
controller.recording: a header line, then one sensor frame per line) to a controller
and report what it commanded: frames, duration, gait cycles, quarter-cycle decisions,
the head-law branches in order, the segments the pitch-down controller chose, the range
of the commanded head angle and the frames it held. The replay is exact: the controller
commands what it would have commanded live on those frames."""

_EPILOG = """\
controllers:
{controllers}

--out writes one CSV row per frame: time (s), phase (rad), every joint target by name
(rad), held (0/1), then the decision-log columns decision (0/1), branch, z_max, z_min (m),
hits, samples, duty_1..duty_N, floating, pitch_joint, head_angle, pitch_angle (rad),
flag; an empty value is nan. Exit 2 with one line naming the file and the line when the
recording is missing or malformed."""


def add_replay_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``replay`` command to ``subparsers`` (from ``add_subparsers``)."""
    controllers = "\n".join(f"  {name:15} {text}" for name, text in CONTROLLERS.items())
    p = subparsers.add_parser(
        "replay", help="replay recorded sensor frames through a controller",
        description=_DESCRIPTION, epilog=_EPILOG.format(controllers=controllers),
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("log", metavar="LOG", help="recording to replay (.jsonl, or .jsonl.gz)")
    p.add_argument("--design", metavar="DESIGN",
                   help="design file (TOML) or built-in preset name; default: the design stored "
                        "in the recording's header, else the paper's robot (preset 'paper')")
    p.add_argument("--controller", choices=tuple(CONTROLLERS), default="feedback",
                   help="controller to run (default: feedback)")
    p.add_argument("--out", metavar="CSV",
                   help="write the commands and the decision log, one row per frame, as CSV")
    p.add_argument("--json", action="store_true",
                   help="print the summary as JSON (SI units; angles in the _deg fields in deg)")
    p.set_defaults(func=_cmd_replay)
    return p


def _sequence(values: list, limit: int = 12) -> str:
    if not values:
        return "none"
    shown = " -> ".join(str(v) for v in values[:limit])
    return shown if len(values) <= limit else f"{shown} -> ... ({len(values) - limit} more)"


def _format_summary(path: str, design, kind: str, s: dict) -> str:
    flags = ", ".join(f"{n} {f}" for f, n in s["flags"].items())
    lines = [
        f"replay of {path}" + (f" (source {s['source']})" if s["source"] else "")
        + f": {kind} controller on design \"{design.name}\" ({design.n_segments} segments)",
        f"  frames          {s['frames']}",
        f"  duration        {s['duration_s']:.3f} s, {s['gait_cycles']:.3f} gait cycles",
        f"  decisions       {s['decisions']}",
        f"  head branches   {_sequence(s['head_branches'])}",
        f"  floating        {_sequence(s['floating_segments'])}",
        f"  pitch joints    {_sequence(s['pitch_joints'])}",
    ]
    if s["head_angle_max_deg"] is None:
        lines.append("  head angle      (no frames)")
    else:
        lines.append(f"  head angle      {s['head_angle_min_deg']:.1f} .. {s['head_angle_max_deg']:.1f} deg")
    lines.append(f"  held frames     {s['held']}" + (f" (flagged: {flags})" if flags else ""))
    return "\n".join(lines)


def _write_csv(path: str, result) -> int:
    import csv
    rows = result.rows()
    with open(path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(result.columns())
        writer.writerows(rows)
    return len(rows)


def _cmd_replay(args) -> int:
    import json

    from climbcap.cli import _load
    from climbcap.errors import ClimbcapError
    from climbcap.gait import PAPER_GAIT
    from climbcap.presets import preset

    from .controllers import make_controller
    from .recording import RecordingError, read_frames
    from .replay import replay

    if args.design is not None:
        design, gait = _load(args.design)
        recording = read_frames(args.log, design)
        if gait is PAPER_GAIT and recording.gait is not None:   # the file has no [gait]
            gait = recording.gait
    else:
        recording = read_frames(args.log)
        design = recording.design
        if design is None:
            design = preset("paper")
            if recording.joint_names != _layout_names(design):
                raise RecordingError(args.log, f"the header stores no design and its joint_names "
                                     f"({recording.n_segments} segments) do not match the paper "
                                     f"preset's ({design.n_segments}); give --design")
        gait = recording.gait or PAPER_GAIT
    try:
        result = replay(recording, make_controller(args.controller, design, gait))
    except ValueError as exc:
        # read_frames has checked every frame, but a controller can still fail on one,
        # e.g. a finite phase so large that 4 * phase overflows (controller.laws)
        raise ClimbcapError(f"{args.log}: {exc}") from None
    summary = result.summary()
    summary["design"] = design.name
    if args.out is not None:
        count = _write_csv(args.out, result)
        print(f"wrote {args.out} ({count} rows)", file=sys.stderr)
    if args.json:
        summary = {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                   for k, v in summary.items()}
        print(json.dumps(summary, indent=2, allow_nan=False))
    else:
        print(_format_summary(args.log, design, args.controller, summary))
    return 0


def _layout_names(design) -> tuple[str, ...]:
    from .plant import JointLayout
    return JointLayout.from_design(design).names
