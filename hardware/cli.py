"""``climbcap hw``: check, run and emulate the real robot.

Registered by :func:`climbcap.cli.build_parser` through :func:`add_hw_parser`. This module
imports only argparse at load time; the driver, numpy and (for ``emulate --sim``) MuJoCo
load when a command runs.
"""

from __future__ import annotations

import argparse
import sys
import textwrap

__all__ = ["add_hw_parser"]

_DESCRIPTION = """\
Drive the robot's Dynamixel servos (Protocol 2.0, dynamixel-sdk) and read its sensor
board with the same controllers the simulator runs. The robot configuration file (TOML;
docs/hardware.md, hardware/robot_example.toml) maps every joint to a servo ID, direction,
zero and limits."""

_RUN_EPILOG = """\
The loop runs at [loop] rate_hz (default 100 Hz). Safety: no sensor frame or no servo
reply for the configured time holds the pose, then switches the torque off; a servo
hardware error, an overload, SIGINT/SIGTERM or any exception switches the torque off at
once; the end of the trial switches it off too. --log writes frames.jsonl (climbcap
replay reads it), decisions.csv, timing.json, trial.json. Exit 0 after a complete
trial, 2 with one line saying why otherwise (the log is written either way).

controllers (--controller):
{controllers}"""


def add_hw_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``hw check``, ``hw run`` and ``hw emulate`` to ``subparsers``."""
    p = subparsers.add_parser("hw", help="check, run or emulate the real robot (Dynamixel bus, sensor board)",
                              description=_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="hw_command", metavar="ACTION", required=True)

    c = sub.add_parser("check", help="ping every servo, check models, voltages and the sensor stream",
                       description="Ping every configured servo ID, compare its model number with the "
                                   "configuration, read its input voltage and hardware error status, and "
                                   "measure the sensor board's frame rate. Changes nothing on the servos "
                                   "(unless --reboot).")
    _common(c)
    c.add_argument("--seconds", type=_positive, default=1.0, help="how long to measure the sensor stream, s (default 1)")
    c.add_argument("--reboot", action="store_true", help="REBOOT servos that report a hardware error")
    c.set_defaults(func=_cmd_check)

    from controller.cli import CONTROLLERS      # light: numpy, no MuJoCo or Pinocchio
    described = "\n".join(textwrap.fill(text, 88, initial_indent=f"  {name:<16}", subsequent_indent=" " * 18)
                          for name, text in CONTROLLERS.items())
    r = sub.add_parser("run", help="run a controller on the robot for a number of gait cycles",
                       description="Start the servos (ping, models, return delay, operating mode, limits, "
                                   "torque on) and run a controller at a fixed rate.",
                       epilog=_RUN_EPILOG.format(controllers=described),
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    _common(r)
    r.add_argument("--controller", choices=tuple(CONTROLLERS), default="feedback",
                   help="controller (default feedback, the paper's; see below)")
    r.add_argument("--cycles", type=_positive, default=14.0, help="gait cycles to run (default 14)")
    r.add_argument("--log", metavar="DIR", help="write the trial log into DIR, a new folder or one without a "
                                                "trial log (created before the robot moves)")
    r.add_argument("--obstacle", metavar="SPEC", help="what the robot climbs, for the log (e.g. box:0.15)")
    r.add_argument("--lockstep", action="store_true",
                   help="for `hw emulate --sim`: wait for the board's frame every tick and run ticks back to "
                        "back (the simulation sets the pace)")
    r.set_defaults(func=_cmd_run)

    e = sub.add_parser("emulate", help="start the servo/sensor emulator on pseudo-terminals",
                       description="Start the protocol-level emulator (Dynamixel Protocol 2.0 bus and sensor "
                                   "board) on two pseudo-terminals and print their device paths, one per line "
                                   "(\"bus PATH\", \"board PATH\"); serve until SIGINT/SIGTERM. With --sim the "
                                   "servos and sensors are the MuJoCo simulation of a trial, stepped once per "
                                   "goal SYNC_WRITE (lock-step HIL; run the host with `hw run --lockstep`).")
    e.add_argument("--config", metavar="ROBOT_TOML", help="robot configuration (default: hardware/robot_example.toml)")
    e.add_argument("--sim", metavar="OBSTACLE", help="back the emulator with a simulated trial, e.g. box:0.15 "
                                                     "or none for flat ground")
    e.add_argument("--cycles", type=_positive, default=14.0, help="cycles of the simulated trial (with --sim; default 14)")
    e.add_argument("--seed", type=int, default=0, help="seed of the simulated trial (with --sim; default 0)")
    e.add_argument("--pace", action="store_true", help="delay replies by the time their bytes take on the wire "
                                                       "at [bus] baudrate")
    e.set_defaults(func=_cmd_emulate)
    return p


def _common(p) -> None:
    p.add_argument("--port", required=True, help="servo bus serial port (e.g. /dev/ttyUSB0)")
    p.add_argument("--config", required=True, metavar="ROBOT_TOML", help="robot configuration file")
    p.add_argument("--board", metavar="PORT", help="sensor board serial port (default: no board)")


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not value > 0 or value != value or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


def _example_path():
    from pathlib import Path
    return Path(__file__).with_name("robot_example.toml")


# ---------------------------------------------------------------- check
def _cmd_check(args) -> int:
    from .board import SensorBoard
    from .bus import ServoBus
    from .config import load_config
    from .control_table import describe_hardware_error

    config = load_config(args.config)
    board = SensorBoard(args.board, config.board.baudrate).open() if args.board else None
    try:
        with ServoBus(config, args.port) as bus:
            report = bus.check()
            errors = {}
            for j in config.joints:
                bits = bus.hardware_error(j.id)
                if bits and args.reboot:
                    bus.reboot(j.id)
                    bits = bus.hardware_error(j.id)
                errors[j.id] = bits
        rate = board.measure_rate(args.seconds) if board is not None else None
    finally:
        if board is not None:
            board.close()
    lines = [f"{args.port}: {len(report.pings)} servos answered, models match ({report.seconds * 1000:.0f} ms)"]
    for p, j in zip(report.pings, config.joints):
        v = report.voltages[j.id]
        err = errors[j.id]
        lines.append(f"  ID {j.id:3d}  {j.name:18} {j.model.name:12} {v:5.1f} V  "
                     f"{'hardware error: ' + describe_hardware_error(err) if err else 'ok'}")
    if board is not None:
        lines.append(f"{args.board}: sensor board {rate:.1f} frames/s ({board.stats.bad} bad, "
                     f"{board.stats.lost} lost)")
        if board.latest is not None:
            f = board.latest
            lines.append(f"  FSR {f.fsr[0]} {f.fsr[1]}, electrodes {' '.join(map(str, f.electrodes))}")
    print("\n".join(lines))
    bad = [j for j in config.joints if errors[j.id]]
    if bad:
        from .errors import ServoError
        j = bad[0]
        raise ServoError(j.name, j.id, f"hardware error ({describe_hardware_error(errors[j.id])}); "
                         f"{len(bad)} servo(s) in error; clear with --reboot after removing the cause")
    if board is not None and rate == 0:
        from .errors import BoardError
        raise BoardError(f"{args.board}: no frames from the sensor board in {args.seconds:g} s; check its "
                         f"firmware (hardware/firmware/) and baud rate ({config.board.baudrate})")
    return 0


# ---------------------------------------------------------------- run
def _prepare_log_folder(folder: str) -> None:
    """Create the ``--log`` folder now, so that a path that cannot take the log fails
    before the trial runs; a folder that already holds a trial's log is refused (a new
    trial would overwrite it)."""
    from pathlib import Path

    from climbcap.errors import ClimbcapError

    from .trial_log import LOG_FILES
    path = Path(folder)
    if path.exists() and not path.is_dir():
        raise ClimbcapError(f"--log {folder}: exists and is not a folder")
    held = [name for name in LOG_FILES if (path / name).exists()]
    if held:
        raise ClimbcapError(f"--log {folder}: already holds a trial log ({', '.join(held)}); "
                            f"give a new folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ClimbcapError(f"--log {folder}: cannot create the folder ({exc.strerror})") from None


def _cmd_run(args) -> int:
    from .board import SensorBoard
    from .bus import ServoBus
    from .config import load_config
    from .errors import SafetyStop
    from .loop import LoopConfig, SignalReceived, run_loop, signals_raise
    from .plant import HardwarePlant

    if args.obstacle is not None:
        from sim.obstacles import obstacle_kind, parse_obstacle    # the obstacle table; no MuJoCo model built
        if obstacle_kind(args.obstacle, "--obstacle") is not None:
            parse_obstacle(args.obstacle)         # every parameter checked, as `climbcap sim` does
    if args.log:
        _prepare_log_folder(args.log)             # before the robot moves, not after its trial
    config = load_config(args.config)
    if args.lockstep:
        from .hil import lockstep_config         # no MuJoCo here: that is the emulator's side
        config = lockstep_config(config, config.loop.rate_hz, overload_check=True)
    from controller import make_controller
    controller = make_controller(args.controller, config.design, config.gait)
    board = SensorBoard(args.board, config.board.baudrate).open() if args.board else None
    if board is None:
        print("climbcap: warning: no --board: FSR 0 and suspended feet on every frame", file=sys.stderr)
    bus = ServoBus(config, args.port)
    try:
        with signals_raise():               # from the first Torque Enable on; the loop has its own
            bus.open()
            report = bus.startup()
            print(f"started {len(config.joints)} servos in {report.seconds * 1000:.0f} ms "
                  f"({len(report.changed)} EEPROM values set)", file=sys.stderr)
            plant = HardwarePlant(config, bus, board, lockstep=args.lockstep)
            result = run_loop(plant, controller, LoopConfig(rate_hz=config.loop.rate_hz, cycles=args.cycles,
                                                            realtime=not args.lockstep))
    except SignalReceived as exc:           # outside the loop's ticks: start-up, mostly
        ok, message = bus.torque_off_all() if bus.port is not None else (True, "port not open")
        raise SafetyStop(f"{exc} outside the control loop's ticks (start-up); {message}", reason="signal",
                         torque_off=ok) from None
    except BaseException:
        if bus.port is not None:
            bus.torque_off_all()
        raise
    finally:
        bus.close()
        if board is not None:
            board.close()
    log_failed = None
    if args.log:
        from .trial_log import write_trial_log
        try:
            write_trial_log(args.log, result, config, source="hardware", controller=args.controller,
                            cycles=args.cycles, obstacle=args.obstacle)
        except OSError as exc:       # a full disk, a pulled USB stick: the trial's ending is still told
            log_failed = (f"its log could not be written to {args.log} "
                          f"({exc.strerror or exc}{f': {exc.filename}' if exc.filename else ''})")
    t = result.timing.as_dict()
    summary = (f"{result.end}: {result.message}; {result.torque_message}; {t['ticks']} ticks, "
               f"{t['missed_ticks']} missed, period error median {t['period_error_median_ms'] or 0:.3f} ms, "
               f"bus {t['bus_median_ms'] or 0:.2f} ms/tick")
    if not result.ok:
        when = f" at t = {result.frames[-1].time:.2f} s" if result.frames else ""
        log = f"; {log_failed}" if log_failed else f"; log in {args.log}" if args.log else ""
        raise SafetyStop(f"trial stopped{when}: {result.message}; {result.torque_message}{log}",
                         reason=result.end, torque_off=result.torque_off, result=result)
    print(summary)
    if log_failed:
        from climbcap.errors import ClimbcapError
        raise ClimbcapError(f"the trial completed, but {log_failed}")
    return 0


# ---------------------------------------------------------------- emulate
def _cmd_emulate(args) -> int:
    import signal
    import threading

    from .config import load_config

    config = load_config(args.config or _example_path())
    baud = config.bus.baudrate if args.pace else None
    if args.sim is not None:
        from sim.obstacles import parse_obstacle, obstacle_kind
        from sim.trial import TrialConfig

        from .hil import sim_emulator
        obstacle = None if obstacle_kind(args.sim, "--sim") is None else parse_obstacle(args.sim)
        trial = TrialConfig(config.design, obstacle, gait=config.gait, cycles=args.cycles, seed=args.seed,
                            control_rate=config.loop.rate_hz)
        emu = sim_emulator(config, trial, baudrate=baud)
    else:
        from .emulator import Emulator
        emu = Emulator.for_config(config, baudrate=baud)
    done = threading.Event()
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda *_: done.set())
    with emu:
        print(f"bus {emu.bus_path}", flush=True)
        print(f"board {emu.board_path}", flush=True)
        print(f"emulating {len(config.joints)} servos (IDs {min(config.ids)}..{max(config.ids)}) and the sensor "
              f"board{' backed by the simulation of ' + args.sim if args.sim else ''}; Ctrl-C to stop",
              file=sys.stderr, flush=True)
        while not done.wait(0.2):
            if emu.error is not None:
                raise emu.error
    if args.sim is not None:
        p = emu.physics
        outcome, reason = p.ending()
        print(f"simulation: {outcome} after {p.steps} ticks"
              + (f" (success at {p.time_to_success:.2f} s)" if p.time_to_success else "")
              + (f" ({reason})" if reason else ""), file=sys.stderr)
    return 0
