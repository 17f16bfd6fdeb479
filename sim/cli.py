"""``climbcap sim``: one simulated climbing trial (the paper's protocol, :mod:`sim.trial`).

Registered by :func:`climbcap.cli.build_parser` through :func:`add_sim_parser`. This
module imports only the standard library at load time (``sim/__init__`` loads its names
lazily); MuJoCo and the rest load when the command runs, so ``climbcap --help`` stays fast.

Every bad value (obstacle, number, controller, output path, no display for ``--view``)
is a :class:`climbcap.errors.ClimbcapError`: exit status 2 and one line on stderr, found
before the trial runs.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

from controller import SIM_FEEDBACK_CHOICES

__all__ = ["add_sim_parser", "CONTROLLERS", "HEIGHT_FIELDS"]

CONTROLLERS = {
    "feedback": "the paper's tactile feedback controller (head and pitch-down laws); "
                "ignores --vertical-wave",
    "open-loop": "the wave templates only: without --vertical-wave A_v = 0 (runs "
                 "open-loop-flat), with it the vertical wave (runs open-loop)",
    "feedback-sim": "the feedback controller with the choices the simulated robot needs on the "
                    f"20 cm box, the two obstacles and in the pipe: {SIM_FEEDBACK_CHOICES} (docs/sim_model.md); "
                    "with --scenario it replaces a feedback scenario's controller",
}

HEIGHT_FIELDS = {"box": "height", "cylinders": "height", "pile": "max_height"}
"""The parameter ``--height`` sets, by obstacle kind."""
_NO_HEIGHT = {
    "two-boxes": "two-boxes has two heights, first and second: set them in the spec, e.g. "
                 "--obstacle two-boxes:first=0.15,second=0.13",
    "pipe": "pipe has no height parameter (it is a pipe of inner radius 'radius' with rocks "
            "of 'rock_size'): drop --height or set them in the spec, e.g. --obstacle pipe:radius=0.25",
}
DEFAULT_OBSTACLE = "box"
DEFAULT_HEIGHT = 0.10
DEFAULT_CYCLES = 10.0

_DESCRIPTION = """\
Run one climbing trial in MuJoCo with the paper's protocol: the robot (the design, built
from the same Pinocchio model as the bounds) starts with its antenna tip 5 cm before the
obstacle's near face at x = 0 and walks toward +x for --cycles gait cycles (3 s each)
under a controller that reads simulated FSR and capacitance counts. Prints the outcome,
the time to success, the highest head height, where the head ended vs the obstacle's
far edge, the speed, and the wall time; --plot, --video and --view show the trial."""

OBSTACLE_PARAMETERS = {
    "box": ("height", "length", "width", "friction"),
    "cylinders": ("height", "tube_diameter", "base_tubes", "tube_length", "friction", "layers"),
    "two-boxes": ("first", "second", "gap", "length", "width", "beams", "beam_width", "beam_thickness",
                  "beam_pitch", "beam_friction", "friction"),
    "pile": ("width", "length", "max_height", "diameter", "piece_length", "count", "density", "jitter",
             "friction", "rolling_friction"),
    "pipe": ("length", "radius", "rocks", "rock_size", "staves", "thickness", "full", "rock_shape", "rock_rest",
             "free_rocks", "rock_density", "lateral", "friction", "rock_friction"),
}
"""Each obstacle kind's spec parameters in positional order, for ``--help`` without loading
MuJoCo (a test holds it to :meth:`sim.obstacles.Box.parameters` and the others)."""

_EPILOG = """\
obstacles (--obstacle NAME or a spec string NAME:PARAMS, see sim/obstacles.py):
  box        the paper's box, 45 cm long; --height sets height (default 0.10 m)
  cylinders  bundled tubes, 9 cm, stacked; --height sets height (the layers fit below it)
  two-boxes  two boxes with metal beams; heights first=0.15, second=0.13 (no --height)
  pile       a heap of free cylinders; --height sets max_height (default 0.2 m)
  pipe       a pipe with rocks (no --height)
  none, flat flat ground
  e.g. --obstacle box:0.15, --obstacle "cylinders:height=0.25,layers=nearest",
       --obstacle "pile:piece_length=uniform(0.05,0.15)"
  PARAMS: positional values first, in this order, then key=value pairs:
{parameters}

scenarios (--scenario NAME; the paper's result in brackets):
{scenarios}

controllers (--controller):
{controllers}

outcomes:
{outcomes}

On a heap of loose pieces (the pile) the summary also says when the head joint first went
over the settled heap's top layer ("over the summit"): the paper's pile result is "reached
the peak and exited", and an exit after the top layer was pushed off is not that.

The summary prints cm; --json gives SI units (m, s, rad). Bad input exits with status 2
and one line on stderr, before the trial runs."""


def add_sim_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``sim`` command to ``subparsers`` (from ``add_subparsers``)."""
    import textwrap
    controllers = "\n".join(textwrap.fill(text, 88, initial_indent=f"  {name:13} ",
                                          subsequent_indent=" " * 16, break_on_hyphens=False)
                            for name, text in CONTROLLERS.items())
    from .outcomes import OUTCOMES
    width = max(map(len, OUTCOMES)) + 1
    outcomes = "\n".join(textwrap.fill(text, 88, initial_indent=f"  {name:{width}} ",
                                        subsequent_indent=" " * (width + 3))
                         for name, text in OUTCOMES.items())
    parameters = "\n".join(textwrap.fill(", ".join(names), 88, initial_indent=f"    {kind:11}",
                                          subsequent_indent=" " * 15)
                            for kind, names in OBSTACLE_PARAMETERS.items())
    from .scenarios import SCENARIOS
    scenarios = "\n".join(textwrap.fill(f"{sc.description} [{sc.paper}]", 88,
                                         initial_indent=f"  {name:22} ", subsequent_indent=" " * 25)
                           for name, sc in SCENARIOS.items())
    p = subparsers.add_parser(
        "sim", help="simulate one climbing trial (MuJoCo)",
        description=_DESCRIPTION, epilog=_EPILOG.format(controllers=controllers, scenarios=scenarios, outcomes=outcomes,
                                                       parameters=parameters),
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--design", metavar="DESIGN",
                   help="design file (TOML) or built-in preset name; default: the paper's robot "
                        "(preset 'paper'); the file's [gait] table, if any, is the gait")
    p.add_argument("--scenario", metavar="NAME",
                   help="run one of the paper's experiments (see below): it sets the obstacle, the "
                        "controller, A_v and the cycles")
    p.add_argument("--randomize", action="store_true",
                   help="draw the start offset (+-2 cm), heading (+-3 deg) and friction (+-10 %%) "
                        "from --seed, as climbcap reproduce does")
    p.add_argument("--obstacle", metavar="SPEC", default=None,
                   help="obstacle kind or spec string (see below), or none/flat for flat ground "
                        f"(default: {DEFAULT_OBSTACLE})")
    p.add_argument("--height", metavar="M",
                   help="the obstacle's height, m (box, cylinders: height; pile: max_height; "
                        f"default {DEFAULT_HEIGHT:g} where the kind needs one)")
    p.add_argument("--controller", metavar="NAME", default=None,
                   help="feedback, feedback-sim or open-loop (default: feedback; see below)")
    p.add_argument("--vertical-wave", action="store_true",
                   help="open-loop with the vertical body wave (A_v, controller open-loop); "
                        "without it open-loop runs with A_v = 0 (open-loop-flat); feedback "
                        "ignores it")
    p.add_argument("--vertical-amplitude", metavar="RAD",
                   help="A_v, the vertical wave's amplitude, rad (default: the gait's, pi/9 "
                        "for the paper's)")
    p.add_argument("--cycles", metavar="N", default=None,
                   help=f"gait cycles to run, 3 s each (default {DEFAULT_CYCLES:g}, the paper's "
                        "open-loop protocol)")
    p.add_argument("--seed", metavar="S", default="0",
                   help="random seed (obstacle draws, start, sensor noise; default 0)")
    p.add_argument("--start-offset", metavar="M", default=None,
                   help="extra distance to the obstacle (+) or overlap (-) at the start, m, "
                        "added to the 5 cm gap (default 0)")
    p.add_argument("--yaw", metavar="RAD", default=None, help="initial heading, rad (default 0)")
    p.add_argument("--plot", metavar="PNG",
                   help="save the Fig. 5 style displacement plot there and the Fig. 8 style "
                        "decision plot next to it (NAME_decisions.png); .png, .pdf, .svg ...")
    p.add_argument("--video", metavar="MP4",
                   help="record the trial offscreen to an H.264 mp4 (30 fps, 640 x 480; "
                        "headless needs MUJOCO_GL=egl or osmesa, egl is the default)")
    p.add_argument("--json", action="store_true",
                   help="print the summary as JSON (SI units: m, s, rad)")
    p.add_argument("--view", action="store_true",
                   help="watch the trial live in MuJoCo's viewer, in real time (needs a "
                        "display; mouse perturbations act on the robot)")
    p.set_defaults(func=_cmd_sim)
    return p


# ------------------------------------------------------------------ input checks
def _error(message: str):
    from climbcap.errors import ClimbcapError
    return ClimbcapError(message)


def _number(flag: str, text, *, low: float | None = None, inclusive: bool = False,
            unit: str = "") -> float:
    rule = ""
    if low is not None:
        rule = f" {'>=' if inclusive else '>'} {low:g}{' ' + unit if unit else ''}"
    try:
        value = float(text)
    except (TypeError, ValueError):
        value = math.nan
    ok = math.isfinite(value) and (low is None or (value >= low if inclusive else value > low))
    if not ok:
        raise _error(f"{flag} must be a finite number{rule}, got {text!r}")
    return value


def _seed(text) -> int:
    try:
        value = int(text)
    except (TypeError, ValueError):
        value = -1
    if value < 0:
        raise _error(f"--seed must be an integer >= 0, got {text!r}")
    return value


def _sets_param(cls, rest: str, spec: str, name: str) -> bool:
    """Whether the PARAMS part of a spec string sets parameter ``name`` (by key or position)."""
    from .obstacles import _split_params
    if not rest.strip():
        return False
    position = cls.parameters().index(name)
    for i, item in enumerate(_split_params(rest, spec)):
        if "=" in item.split("(")[0]:
            if item.partition("=")[0].strip() == name:
                return True
        elif i == position:
            return True
    return False


def _obstacle(spec: str, height_text):
    """(obstacle or None, its canonical spec string) from ``--obstacle`` and ``--height``."""
    from .obstacles import OBSTACLES, obstacle_kind, parse_obstacle
    text = spec.strip()
    name, sep, rest = text.partition(":")
    kind = obstacle_kind(text, "--obstacle")
    if kind is None:
        if height_text is not None:
            raise _error(f"--height needs an obstacle, but --obstacle {name.strip().lower()} is flat ground")
        return None, None
    cls = OBSTACLES[kind]
    field = HEIGHT_FIELDS.get(kind)
    if height_text is not None:
        if field is None:
            raise _error(f"--height: {_NO_HEIGHT.get(kind, f'{kind} has no height parameter')}")
        height = _number("--height", height_text, low=0.0, unit="m")
        if _sets_param(cls, rest, text, field):
            raise _error(f"--height {height_text} and --obstacle {spec!r} both set {kind}.{field}; "
                         f"give one of them")
    else:
        import dataclasses
        default = next(f.default for f in dataclasses.fields(cls) if f.name == field) if field else None
        needs = field is not None and default is dataclasses.MISSING
        if not needs or _sets_param(cls, rest, text, field):
            obstacle = parse_obstacle(text)
            return obstacle, obstacle.to_spec()
        height = DEFAULT_HEIGHT
    extra = f"{field}={height!r}"
    obstacle = parse_obstacle(f"{name}:{rest},{extra}" if sep and rest.strip() else f"{name}:{extra}")
    return obstacle, obstacle.to_spec()


def _controller(args) -> str:
    name = args.controller.strip().lower()
    if name in ("feedback", "feedback-sim"):
        return name
    if name == "open-loop":
        return "open-loop" if args.vertical_wave else "open-loop-flat"
    hint = " (open-loop without --vertical-wave runs it)" if name == "open-loop-flat" else ""
    raise _error(f"--controller must be feedback, feedback-sim or open-loop, got {args.controller!r}{hint}")


def _check_plot_path(path: str):
    from pathlib import Path

    from matplotlib.backend_bases import FigureCanvasBase
    p = Path(path)
    kinds = FigureCanvasBase.get_supported_filetypes()
    if p.suffix.lower().lstrip(".") not in kinds:
        raise _error(f"{p}: --plot needs an image file name ending in one of "
                     f"{', '.join('.' + k for k in sorted(kinds))}, e.g. trial.png")
    decisions = p.with_name(f"{p.stem}_decisions{p.suffix}")
    for q in (p, decisions):
        if q.is_dir():
            raise _error(f"{q}: is a directory")
    parent = p.parent
    if not parent.is_dir():
        raise _error(f"{p}: directory {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK) or any(q.exists() and not os.access(q, os.W_OK)
                                                      for q in (p, decisions)):
        raise _error(f"{p}: not writable")
    return p, decisions


def _has_display() -> bool:
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _import_mujoco():
    """Import MuJoCo; a broken ``MUJOCO_GL`` (it is read at import) is a one-line error."""
    try:
        import mujoco  # noqa: F401
    except Exception as exc:  # noqa: BLE001 - MuJoCo's GL set-up fails with many types
        gl = os.environ.get("MUJOCO_GL")
        if not gl:
            raise
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise _error(f"MuJoCo cannot load its OpenGL backend MUJOCO_GL={gl!r} ({reason}); "
                     f"set MUJOCO_GL=egl (headless GPU) or osmesa (software, needs libOSMesa), "
                     f"or unset it") from None


# ------------------------------------------------------------------ viewer
class _ViewerClosed(Exception):
    pass


class _Viewer:
    """Observer that shows the trial in ``mujoco.viewer``'s passive viewer, in real time."""

    def __init__(self):
        self.viewer = None

    def __call__(self, model, data):
        if self.viewer is None:
            import mujoco.viewer
            self.viewer = mujoco.viewer.launch_passive(model, data)
            self.wall0, self.sim0 = time.perf_counter(), data.time
        if not self.viewer.is_running():
            raise _ViewerClosed(data.time)
        self.viewer.sync()
        ahead = (data.time - self.sim0) - (time.perf_counter() - self.wall0)
        if ahead > 0:
            time.sleep(ahead)

    def wait(self):
        if self.viewer is None:
            return
        print("trial finished; close the viewer window to exit", file=sys.stderr)
        while self.viewer.is_running():
            time.sleep(0.05)
        self.viewer.close()


# ------------------------------------------------------------------ output
def _summary(result, obstacle_spec: str | None, wall: float, plots, video) -> dict:
    import numpy as np
    config = result.config
    s = result.series
    duration = float(s.time[-1]) if len(s.time) else 0.0
    moved = len(s.time) >= 2 and s.time[-1] > s.time[0]
    decisions = result.log.decisions() if len(result.log) else {}
    branches = decisions.get("branch", np.zeros(0))
    vertical = 0.0 if config.controller == "open-loop-flat" else config.gait.vertical_amplitude
    return {
        "outcome": result.outcome,
        "reason": result.reason,
        "success": result.success,
        "time_to_success_s": result.time_to_success,
        "design": config.design.name,
        "n_segments": config.design.n_segments,
        "obstacle": obstacle_spec,
        "top_height_m": result.top_height,
        "far_x_m": result.far_x,
        "summit_height_m": result.summit_height,
        "summit_time_s": result.summit_time,
        "top_time_s": result.top_time,
        "exit_top_m": result.exit_top,
        "controller": config.controller,
        "vertical_amplitude_rad": vertical,
        "cycles": config.cycles,
        "seed": config.seed,
        "start_offset_m": config.start_offset,
        "yaw_rad": config.yaw,
        "control_rate_hz": config.control_rate,
        "duration_s": duration,
        "ticks": int(len(s.time)),
        "max_head_height_m": result.max_head_height() if len(s.time) else None,
        "final_head_m": s.head[-1].tolist() if len(s.time) else None,
        "final_centre_m": s.centre[-1].tolist() if len(s.time) else None,
        "head_past_far_edge": result.head_past_far_edge,
        "forward_displacement_m": float(s.forward_displacement()[-1]) if len(s.time) else 0.0,
        "speed_m_per_cycle": result.speed() if moved else None,
        "body_lengths_per_cycle": result.body_lengths_per_cycle() if moved else None,
        "decisions": int(len(branches)),
        "head_branches": {str(b): int(n) for b, n in zip(*np.unique(branches, return_counts=True))},
        "wall_time_s": wall,
        "real_time_factor": duration / wall if wall > 0 else None,
        "versions": dict(result.versions),
        "plot": [str(p) for p in plots] if plots else None,
        "video": str(video) if video else None,
    }


def _cm(x) -> str:
    return "n/a" if x is None else f"{100 * x:.2f} cm"


def _format(s: dict) -> str:
    where = "flat ground" if s["obstacle"] is None else s["obstacle"]
    outcome = {
        "success": f"success at {s['time_to_success_s']:.2f} s (head past the far edge)"
        if s["time_to_success_s"] is not None else "success",
        "stuck": f"stuck ({s['reason']})",
        "timeout": f"timeout ({s['reason']})",
        "detour": f"detour ({s['reason']}): walked around, not over",
        "side-exit": f"side exit ({s['reason']}): climbed on, then left the top by a side",
        "diverged": f"diverged ({s['reason'] or 'simulation broke down'}): not a result",
        "walked": "walked (flat ground)",
    }.get(s["outcome"], s["outcome"])
    lines = [
        f"sim: {s['controller']} controller on design \"{s['design']}\" ({s['n_segments']} segments), "
        f"{where}, {s['cycles']:g} cycle{'' if s['cycles'] == 1 else 's'}, seed {s['seed']}",
        f"  outcome          {outcome}",
    ]
    if s.get("scenario"):
        lines.insert(1, f"  scenario         {s['scenario']} (the paper: {s['paper']}), mu {s['mu']:.3f}")
    top = f" (obstacle top {_cm(s['top_height_m'])})" if s["top_height_m"] is not None else ""
    lines.append(f"  max head height  {_cm(s['max_head_height_m'])}{top}")
    if s["top_height_m"] is not None and s["summit_height_m"] is None:     # a heap: its summit, below
        when = "never" if s["top_time_s"] is None else f"first at {s['top_time_s']:.2f} s"
        which = "" if s["exit_top_m"] == s["top_height_m"] else \
            f" (the top the head leaves by the far edge, {_cm(s['exit_top_m'])})"
        lines.append(f"  over the top     {when}{which}")
    if s["summit_height_m"] is not None:
        when = "never" if s["summit_time_s"] is None else f"at {s['summit_time_s']:.2f} s"
        lines.append(f"  over the summit  {when} (the settled heap's top layer, "
                     f"{_cm(s['summit_height_m'])} high)")
    head_x = s["final_head_m"][0] if s["final_head_m"] else None
    far = f" (far edge {_cm(s['far_x_m'])})" if s["far_x_m"] is not None else ""
    lines.append(f"  final head x     {_cm(head_x)}{far}")
    if s["body_lengths_per_cycle"] is not None:
        lines.append(f"  speed            {s['body_lengths_per_cycle']:.3f} body lengths per cycle "
                     f"({_cm(s['speed_m_per_cycle'])} per cycle)")
    else:
        lines.append("  speed            n/a (too short)")
    rtf = f", {s['real_time_factor']:.1f}x real time" if s["real_time_factor"] else ""
    lines.append(f"  simulated        {s['duration_s']:.2f} s in {s['wall_time_s']:.2f} s wall{rtf}")
    return "\n".join(lines)


def _cmd_sim(args) -> int:
    import dataclasses
    import json

    video_path = None
    if args.video is not None:
        from .video import check_video_path     # first: it picks MUJOCO_GL before MuJoCo loads
        video_path = check_video_path(args.video)
    _import_mujoco()
    from climbcap.cli import _jsonable, _load
    from controller import CONTROLLER_NAMES

    from .trial import START_GAP, TrialConfig, run_trial

    # every check before the trial runs
    chosen = None
    if args.scenario is not None:
        from .scenarios import scenario
        chosen = scenario(args.scenario)
        variant = args.controller is not None and args.controller.strip().lower() == "feedback-sim" \
            and chosen.controller == "feedback"
        given = [flag for flag, value in (("--obstacle", args.obstacle), ("--height", args.height),
                                          ("--controller", None if variant else args.controller),
                                          ("--cycles", args.cycles),
                                          ("--vertical-amplitude", args.vertical_amplitude))
                 if value is not None] + (["--vertical-wave"] if args.vertical_wave else [])
        if given:
            raise _error(f"--scenario {chosen.name} sets the obstacle, controller, A_v and cycles "
                         f"(a feedback scenario takes --controller feedback-sim); drop {', '.join(given)}")
        if args.randomize and (args.start_offset is not None or args.yaw is not None):
            raise _error("--randomize draws the start offset and heading; drop --start-offset/--yaw")
        obstacle, obstacle_spec = _obstacle(chosen.obstacle, None)
        controller, cycles = ("feedback-sim" if variant else chosen.controller), float(chosen.cycles)
    else:
        if args.randomize:
            raise _error("--randomize goes with --scenario")
        obstacle, obstacle_spec = _obstacle(args.obstacle or DEFAULT_OBSTACLE, args.height)
        args.controller = args.controller or "feedback"
        controller = _controller(args)
        cycles = _number("--cycles", args.cycles if args.cycles is not None else str(DEFAULT_CYCLES), low=0.0)
    assert controller in CONTROLLER_NAMES
    seed = _seed(args.seed)
    start_offset = _number("--start-offset", args.start_offset or "0", unit="m")
    if obstacle is not None and start_offset <= -START_GAP:
        raise _error(f"--start-offset must be > {-START_GAP:g} m (the antenna tip would start at or "
                     f"inside the obstacle's near face), got {args.start_offset!r}")
    yaw = _number("--yaw", args.yaw or "0", unit="rad")
    design, gait = _load(args.design)
    if args.vertical_amplitude is not None:
        if controller == "open-loop-flat":
            raise _error("--vertical-amplitude has no effect with --controller open-loop without "
                         "--vertical-wave (A_v = 0); add --vertical-wave")
        gait = gait.replace(vertical_amplitude=_number("--vertical-amplitude", args.vertical_amplitude,
                                                       low=0.0, inclusive=True, unit="rad"))
    plots = _check_plot_path(args.plot) if args.plot is not None else None
    if args.view and not _has_display():
        raise _error("--view needs a display, and neither DISPLAY nor WAYLAND_DISPLAY is set; "
                     "record the trial with --video out.mp4 instead")
    try:
        if chosen is not None:
            config = dataclasses.replace(chosen.trial(design, gait, seed, randomize=args.randomize),
                                         controller=controller)
            if not args.randomize:
                config = dataclasses.replace(config, start_offset=start_offset, yaw=yaw)
        else:
            config = TrialConfig(design, obstacle, controller=controller, gait=gait, cycles=cycles,
                                 seed=seed, start_offset=start_offset, yaw=yaw)
    except ValueError as exc:
        raise _error(str(exc)) from None

    viewer = _Viewer() if args.view else None
    start = time.perf_counter()
    try:
        if video_path is not None:
            from .video import record_video
            result = record_video(config, video_path, progress=sys.stderr.isatty(), observer=viewer)
        else:
            result = run_trial(config, observer=viewer)
    except _ViewerClosed as closed:
        viewer.viewer.close()
        print(f"viewer closed at t = {closed.args[0]:.2f} s; no result", file=sys.stderr)
        return 0
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    wall = time.perf_counter() - start
    if video_path is not None:
        print(f"wrote {video_path}", file=sys.stderr)
    if plots:
        from .plots import plot_decisions, plot_displacement, save
        displacement, decisions = plots
        save(plot_displacement([result]), displacement)
        save(plot_decisions(result.log, result.series), decisions)
        print(f"wrote {displacement} and {decisions}", file=sys.stderr)
    summary = _summary(result, obstacle_spec, wall, plots, video_path)
    summary["scenario"] = None if chosen is None else chosen.name
    summary["paper"] = None if chosen is None else chosen.paper
    summary["mu"] = result.config.design.mu
    if args.json:
        print(json.dumps(_jsonable(summary), indent=2, allow_nan=False))
    else:
        print(_format(summary))
    if viewer is not None:
        viewer.wait()
    return 0



# ------------------------------------------------------------------ climbcap reproduce
_REPRODUCE_DESCRIPTION = """\
Run the paper's experiments (section IV-C: boxes, bundled cylinders, two obstacles,
the shifting pile, the pipe; and the open loop on the same boxes) over --trials seeds
each, with the start offset (+-2 cm), heading (+-3 deg) and friction (+-10 %) drawn per
trial, and write a paper-vs-simulation table. All trials go to the workers as one
batch, the longest first (the 90 of --trials 10 took 107 s on 2 workers). Every
finished trial is committed to OUT/reproduce.db at once: rerun the same command to
resume after an interruption (a finished trial is never run twice)."""

_REPRODUCE_EPILOG = """\
writes:
  OUT/reproduce.md, OUT/reproduce.json   the table: the paper's result, successes with a
                                         Wilson 95 % interval, mean time to cross, outcomes
  OUT/fig9_displacement.png              forward displacement vs time of every box and
                                         cylinder trial (Fig. 9B style)
  OUT/fig8_box15.png                     decision log of one 15 cm box trial (Fig. 8 style),
                                         all 14 cycles, the success marked
  OUT/reproduce.db                       every trial (climbcap report / results export read it)

scenarios (--scenarios a,b,...; default: all of the first group):
{scenarios}"""


def add_reproduce_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``reproduce`` command to ``subparsers``."""
    from .scenarios import SCENARIOS
    from .reproduce import DEFAULT_SCENARIOS
    lines = [f"  {name:22} {SCENARIOS[name].description} [{SCENARIOS[name].paper}]" for name in DEFAULT_SCENARIOS]
    lines.append("  others: " + ", ".join(n for n in SCENARIOS if n not in DEFAULT_SCENARIOS))
    p = subparsers.add_parser(
        "reproduce", help="the paper's experiments over many seeds, paper vs simulation",
        description=_REPRODUCE_DESCRIPTION, epilog=_REPRODUCE_EPILOG.format(scenarios="\n".join(lines)),
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--trials", metavar="N", default="10", help="seeds per scenario (default 10)")
    p.add_argument("--workers", metavar="W", default="1",
                   help="worker processes (default 1; -1: one per core), as in scipy")
    p.add_argument("--out", metavar="DIR", default="reproduce",
                   help="output folder (default ./reproduce)")
    p.add_argument("--scenarios", metavar="LIST", help="comma-separated scenario names (default: see below)")
    p.add_argument("--design", metavar="DESIGN", default="paper",
                   help="design file (TOML) or preset name (default: paper)")
    p.add_argument("--feedback", metavar="NAME", default="feedback",
                   help="controller of the feedback scenarios: feedback (the paper's, default) or "
                        f"feedback-sim (the paper's with {SIM_FEEDBACK_CHOICES}; docs/sim_model.md)")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument("--json", action="store_true", help="print the table as JSON")
    p.set_defaults(func=_cmd_reproduce)
    return p


MAX_REPRODUCE_TRIALS = 100_000
"""Most ``reproduce --trials`` per scenario (the acceptance counts use 240)."""


def _cmd_reproduce(args) -> int:
    import json

    from .reproduce import DEFAULT_SCENARIOS, reproduce
    from .scenarios import scenario
    trials = _number("--trials", args.trials, low=0.0)
    if trials != int(trials) or not 1 <= trials <= MAX_REPRODUCE_TRIALS:
        raise _error(f"--trials must be an integer from 1 to {MAX_REPRODUCE_TRIALS} (per scenario), "
                     f"got {args.trials!r}")
    try:
        workers = int(args.workers)
    except ValueError:
        workers = 0
    if workers == 0 or workers < -1:
        raise _error(f"--workers must be an integer >= 1 or -1 (one per core), got {args.workers!r}")
    names = DEFAULT_SCENARIOS if args.scenarios is None else [n.strip() for n in args.scenarios.split(",") if n.strip()]
    if not names:
        raise _error("--scenarios names no scenario")
    for name in names:
        scenario(name)                      # unknown names fail before anything runs
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise _error(f"--scenarios names {', '.join(repeated)} more than once")
    from .reproduce import FEEDBACK_CONTROLLERS
    if args.feedback not in FEEDBACK_CONTROLLERS:
        raise _error(f"--feedback must be one of {', '.join(FEEDBACK_CONTROLLERS)}, got {args.feedback!r}")
    try:
        result = reproduce(args.out, trials=int(trials), workers=workers, scenarios=names, design=args.design,
                           plots=not args.no_plots, progress=None, feedback=args.feedback)
    except KeyboardInterrupt:
        print(f"interrupted: the finished trials are in {args.out}/reproduce.db; run the same command again "
              f"to resume", file=sys.stderr)
        return 130
    if args.json:
        print(json.dumps(result.as_dict(), indent=2))
    else:
        print(result.markdown())
        print(f"\n{result.ran} trials run, {result.skipped} already in {args.out}/reproduce.db, "
              f"{result.wall_time:.0f} s; wrote " + ", ".join(str(p) for p in result.files.values()))
    return 0
