"""The robot configuration file: which servo drives which joint, and how the bus, the
sensor board and the loop are set up. Format: TOML, documented in ``docs/hardware.md``;
``hardware/robot_example.toml`` is the paper's robot (:func:`example_config_text` writes it).

Angles in the file are degrees (people calibrate in degrees); inside, radians. A joint's
servo position in ticks is ``zero + direction * angle * 4096 / (2 pi)``, rounded; its
limits (``min_deg``/``max_deg``, default the design's) must lie inside the design's joint
limits and map inside 0..4095 (position control mode). Every problem is a
:class:`hardware.errors.ConfigError` naming the file and the field.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from climbcap.design import RobotDesign
from climbcap.gait import GaitParameters
from controller.plant import JointLayout

from .control_table import MODELS, TICKS_PER_TURN, ServoModel, model_by_name
from .errors import ConfigError

__all__ = ["JointServo", "BusSettings", "BoardSettings", "LoopSettings", "RobotConfig", "load_config",
           "parse_config", "example_config_text", "TICKS_PER_RAD"]

TICKS_PER_RAD = TICKS_PER_TURN / (2.0 * math.pi)
_SDK_BAUDS = (9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 576000, 921600, 1000000,
              1152000, 2000000, 2500000, 3000000, 3500000, 4000000)


@dataclass(frozen=True)
class JointServo:
    """One joint's servo: ``name`` (JointLayout name), ``index`` in the joint vector, ``id``,
    ``model``, ``direction`` (+1 / -1), ``zero`` (ticks at angle 0), limits in rad."""

    name: str
    index: int
    id: int
    model: ServoModel
    direction: int
    zero: int
    min_rad: float
    max_rad: float

    def ticks(self, angle: float) -> int:
        return int(round(self.zero + self.direction * angle * TICKS_PER_RAD))

    @property
    def tick_min(self) -> int:
        """Smallest allowed tick value (the limits mapped and ordered)."""
        return min(self._limit_ticks())

    @property
    def tick_max(self) -> int:
        return max(self._limit_ticks())

    def _limit_ticks(self) -> tuple[int, int]:
        # rounded inward, so a limit in ticks never maps back outside the limit in rad
        a = self.zero + self.direction * self.min_rad * TICKS_PER_RAD
        b = self.zero + self.direction * self.max_rad * TICKS_PER_RAD
        lo, hi = min(a, b), max(a, b)
        return int(math.ceil(lo - 1e-9)), int(math.floor(hi + 1e-9))


@dataclass(frozen=True)
class BusSettings:
    """``[bus]``: baud rate (bit/s), dynamixel-sdk's ``LATENCY_TIMER`` (ms; match the USB
    adapter's latency timer), Return Delay Time to set (µs, 0..508), Bus Watchdog to set
    (ms, 0 = off, multiples of 20), FAST_SYNC_READ (else SYNC_READ)."""

    baudrate: int = 1_000_000
    latency_timer_ms: float = 2.0
    return_delay_us: int = 0
    bus_watchdog_ms: int = 80
    fast_sync_read: bool = True


@dataclass(frozen=True)
class BoardSettings:
    """``[board]``: baud rate and the MPR121 electrode index of every foot (foot_1_left,
    foot_1_right, foot_2_left, ...)."""

    baudrate: int = 115200
    electrodes: tuple[int, ...] = ()

    @property
    def n_electrodes(self) -> int:
        return max(self.electrodes) + 1 if self.electrodes else 12


@dataclass(frozen=True)
class LoopSettings:
    """``[loop]``: control rate (Hz) and the safety times (ms): no fresh sensor frame /
    no bus reply for ``*_timeout_ms`` -> hold position; still nothing ``hold_ms`` later
    -> torque off. Present Load at or above ``overload_percent`` % for ``overload_ms``
    -> torque off (servos whose address 126 is Present Load)."""

    rate_hz: float = 100.0
    sensor_timeout_ms: float = 25.0
    bus_timeout_ms: float = 25.0
    hold_ms: float = 35.0
    overload_percent: float = 100.0
    overload_ms: float = 1000.0


@dataclass(frozen=True)
class RobotConfig:
    """A parsed robot configuration (see module docs); ``joints`` in JointLayout order."""

    path: Path | None
    design: RobotDesign
    gait: GaitParameters
    layout: JointLayout
    joints: tuple[JointServo, ...]
    bus: BusSettings = field(default_factory=BusSettings)
    board: BoardSettings = field(default_factory=BoardSettings)
    loop: LoopSettings = field(default_factory=LoopSettings)

    @property
    def ids(self) -> tuple[int, ...]:
        return tuple(j.id for j in self.joints)

    def joint_for_id(self, dxl_id: int) -> JointServo:
        return next(j for j in self.joints if j.id == dxl_id)

    def arrays(self) -> dict[str, np.ndarray]:
        """Per-joint arrays in layout order: ``direction``, ``zero``, ``tick_min``,
        ``tick_max`` (int64)."""
        return {k: np.array([getattr(j, k) for j in self.joints], dtype=np.int64)
                for k in ("direction", "zero", "tick_min", "tick_max")}

    def replace(self, **sections) -> "RobotConfig":
        import dataclasses
        return dataclasses.replace(self, **sections)


# ---------------------------------------------------------------- parsing
def load_config(path: str | Path) -> RobotConfig:
    """Read and check a robot configuration file (see module docs)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(path, "no such robot configuration file (see docs/hardware.md; "
                          "hardware/robot_example.toml is a template)") from None
    except IsADirectoryError:
        raise ConfigError(path, "is a directory; give the robot configuration file (TOML)") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(path, f"cannot read: {exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(path, f"is not valid TOML: {exc}") from None
    return parse_config(data, path)


def _section(path, data: dict, name: str) -> dict:
    value = data.get(name, {})
    if not isinstance(value, dict):
        raise ConfigError(path, f"must be a table ([{name}])", name)
    return value


def _number(path, table: dict, section: str, key: str, default, lo=None, hi=None, integer=False, unit=""):
    value = table.get(key, default)
    name = f"{section}.{key}"
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (integer and not isinstance(value, int)):
        raise ConfigError(path, f"must be {'an integer' if integer else 'a number'}, got {value!r}", name)
    try:
        finite = math.isfinite(value)
    except OverflowError:               # TOML integers have no size limit
        finite = False
    if not finite or (lo is not None and value < lo) or (hi is not None and value > hi):
        rule = (f"in {lo}..{hi}" if lo is not None and hi is not None else f">= {lo}" if lo is not None
                else f"<= {hi}" if hi is not None else "finite")
        shown = repr(value) if len(repr(value)) <= 24 else f"{repr(value)[:12]}... ({len(repr(value))} digits)"
        raise ConfigError(path, f"must be {rule}{' ' + unit if unit else ''}, got {shown}", name)
    return value


def _unknown(path, table: dict, section: str, known) -> None:
    extra = sorted(set(table) - set(known))
    if extra:
        raise ConfigError(path, f"unknown key {extra[0]!r} (known: {', '.join(known)})", section)


def _design(path, spec) -> tuple[RobotDesign, GaitParameters]:
    from climbcap.design_io import load_design_and_gait
    from climbcap.errors import ClimbcapError
    from climbcap.gait import PAPER_GAIT
    from climbcap.presets import PRESETS, preset
    if spec is not None and not isinstance(spec, str):
        raise ConfigError(path, f"must be a preset name or a design file path, got {spec!r}", "robot.design")
    if spec is None or spec in PRESETS:
        return preset(spec or "paper"), PAPER_GAIT
    file = Path(spec)
    if not file.is_absolute() and path is not None:
        file = Path(path).parent / file
    try:
        return load_design_and_gait(file)
    except ClimbcapError as exc:
        raise ConfigError(path, f"{spec!r}: {exc} (presets: {', '.join(PRESETS)})", "robot.design") from None


def parse_config(data: dict[str, Any], path: str | Path | None = None) -> RobotConfig:
    """A :class:`RobotConfig` from the TOML tables (``path`` for messages and relative
    design paths)."""
    path = Path(path) if path is not None else "<config>"
    _unknown(path, data, "(top level)", ("robot", "bus", "board", "loop", "joints"))
    robot = _section(path, data, "robot")
    _unknown(path, robot, "robot", ("design",))
    design, gait = _design(path if isinstance(path, Path) else None, robot.get("design"))
    layout = JointLayout.from_design(design)

    b = _section(path, data, "bus")
    _unknown(path, b, "bus", ("baudrate", "latency_timer_ms", "return_delay_us", "bus_watchdog_ms", "fast_sync_read"))
    baud = _number(path, b, "bus", "baudrate", 1_000_000, integer=True, lo=9600)
    if baud not in _SDK_BAUDS:
        raise ConfigError(path, f"must be a rate dynamixel-sdk can open ({', '.join(map(str, _SDK_BAUDS))}), "
                          f"got {baud}", "bus.baudrate")
    fast = b.get("fast_sync_read", True)
    if not isinstance(fast, bool):
        raise ConfigError(path, f"must be true or false, got {fast!r}", "bus.fast_sync_read")
    watchdog = int(_number(path, b, "bus", "bus_watchdog_ms", 80, lo=0, hi=2540, integer=True, unit="ms"))
    if watchdog % 20:
        raise ConfigError(path, f"must be a multiple of 20 ms (the register's unit; 0 = off), got {watchdog}",
                          "bus.bus_watchdog_ms")
    bus = BusSettings(baud, float(_number(path, b, "bus", "latency_timer_ms", 2.0, lo=0, hi=100)),
                      int(_number(path, b, "bus", "return_delay_us", 0, lo=0, hi=508, integer=True)),
                      watchdog, fast)

    bd = _section(path, data, "board")
    _unknown(path, bd, "board", ("baudrate", "electrodes"))
    electrodes = bd.get("electrodes", list(range(2 * design.n_segments)))
    if (not isinstance(electrodes, list) or len(electrodes) != 2 * design.n_segments
            or not all(isinstance(e, int) and not isinstance(e, bool) and 0 <= e < 48 for e in electrodes)):
        raise ConfigError(path, f"must list {2 * design.n_segments} electrode indices 0..47 (one per foot: "
                          f"foot_1_left, foot_1_right, ...), got {electrodes!r}", "board.electrodes")
    if len(set(electrodes)) != len(electrodes):
        raise ConfigError(path, f"names an electrode twice: {electrodes!r}", "board.electrodes")
    board = BoardSettings(int(_number(path, bd, "board", "baudrate", 115200, integer=True, lo=1200, hi=12_000_000,
                                      unit="baud")),
                          tuple(electrodes))

    lp = _section(path, data, "loop")
    known = ("rate_hz", "sensor_timeout_ms", "bus_timeout_ms", "hold_ms", "overload_percent", "overload_ms")
    _unknown(path, lp, "loop", known)
    defaults = LoopSettings()

    def loop_value(key):
        lo, hi, unit = (1, 1000, "Hz") if key == "rate_hz" else (0, None, "")
        return float(_number(path, lp, "loop", key, getattr(defaults, key), lo, hi, unit=unit))
    loop = LoopSettings(*(loop_value(k) for k in known))

    js = _section(path, data, "joints")
    missing = [n for n in layout.names if n not in js]
    if missing:
        raise ConfigError(path, f"has no servo for {len(missing)} joint(s) of design {design.name!r}: "
                          f"{', '.join(missing[:4])}{', ...' if len(missing) > 4 else ''}", "joints")
    extra = [n for n in js if n not in layout.names]
    if extra:
        raise ConfigError(path, f"{extra[0]!r} is not a joint of design {design.name!r} "
                          f"(joints: {layout.names[0]} .. {layout.names[-1]})", "joints")
    joints = []
    seen: dict[int, str] = {}
    for index, name in enumerate(layout.names):
        joints.append(_joint(path, name, index, js[name], layout, seen))
    return RobotConfig(path if isinstance(path, Path) else None, design, gait, layout, tuple(joints),
                       bus, board, loop)


def _joint(path, name: str, index: int, spec, layout: JointLayout, seen: dict) -> JointServo:
    sec = f"joints.{name}"
    if not isinstance(spec, dict):
        raise ConfigError(path, "must be a table like { id = 1, model = \"XL430-W250\" }", sec)
    _unknown(path, spec, sec, ("id", "model", "direction", "zero", "min_deg", "max_deg"))
    if "id" not in spec:
        raise ConfigError(path, "has no id (the servo's Dynamixel ID, 0..252)", sec)
    dxl_id = _number(path, spec, sec, "id", None, lo=0, hi=252, integer=True)
    if dxl_id in seen:
        raise ConfigError(path, f"ID {dxl_id} is also the servo of {seen[dxl_id]}; every joint needs its own ID",
                          f"{sec}.id")
    seen[dxl_id] = name
    model_name = spec.get("model", "XL430-W250")
    try:
        model = model_by_name(model_name)
    except KeyError:
        raise ConfigError(path, f"unknown servo model {model_name!r} (known: {', '.join(m.name for m in MODELS)})",
                          f"{sec}.model") from None
    direction = spec.get("direction", 1)
    if direction not in (1, -1) or isinstance(direction, bool):
        raise ConfigError(path, f"must be 1 or -1, got {direction!r}", f"{sec}.direction")
    zero = _number(path, spec, sec, "zero", 2048, lo=0, hi=TICKS_PER_TURN - 1, integer=True)
    lo_d, hi_d = math.degrees(layout.lower[index]), math.degrees(layout.upper[index])
    lo = _number(path, spec, sec, "min_deg", lo_d)
    hi = _number(path, spec, sec, "max_deg", hi_d)
    tol = 1e-6                      # deg: a limit printed with 6 digits reads back inside
    if lo < lo_d - tol:
        raise ConfigError(path, f"{lo} deg is below the design's limit {lo_d:.4g} deg", f"{sec}.min_deg")
    if hi > hi_d + tol:
        raise ConfigError(path, f"{hi} deg is above the design's limit {hi_d:.4g} deg", f"{sec}.max_deg")
    if not lo < hi:
        raise ConfigError(path, f"min_deg {lo} must be below max_deg {hi}", sec)
    j = JointServo(name, index, int(dxl_id), model, int(direction), int(zero),
                   max(math.radians(lo), float(layout.lower[index])), min(math.radians(hi), float(layout.upper[index])))
    if j.tick_min < 0 or j.tick_max > TICKS_PER_TURN - 1:
        raise ConfigError(path, f"limits {lo:g}..{hi:g} deg map to ticks {j.tick_min}..{j.tick_max}, outside "
                          f"0..4095 of position mode; move zero", sec)
    return j


# ---------------------------------------------------------------- example
def example_config_text(design_name: str = "paper", *, baudrate: int = 1_000_000) -> str:
    """The text of a configuration for a preset (IDs 1.. in joint order, 2XL430-W250 for
    body and legs, XL430-W250 for the antenna, zero at 2048, the design's limits)."""
    from climbcap.presets import preset
    design = preset(design_name)
    layout = JointLayout.from_design(design)
    lines = [
        f"# climbcap robot configuration: design {design_name!r}, {len(layout)} servos.",
        "# Format: docs/hardware.md. Angles in degrees; zero = ticks at angle 0.",
        "",
        "[robot]",
        f'design = "{design_name}"          # preset name or design TOML (relative to this file)',
        "",
        "[bus]",
        f"baudrate = {baudrate}",
        "latency_timer_ms = 2          # dynamixel-sdk LATENCY_TIMER (ms); set the USB adapter's latency timer to 1 ms",
        "return_delay_us = 0           # written to every servo (factory: 500 us)",
        "bus_watchdog_ms = 80          # servo-side stop when the host goes silent (0 = off; unit 20 ms)",
        "fast_sync_read = true",
        "",
        "[board]",
        "baudrate = 115200",
        f"electrodes = [{', '.join(str(i) for i in range(2 * design.n_segments))}]   "
        "# MPR121 electrode per foot: foot_1_left, foot_1_right, ...",
        "",
        "[loop]",
        "rate_hz = 100",
        "sensor_timeout_ms = 25        # no fresh board frame -> hold position",
        "bus_timeout_ms = 25           # no good servo reply -> hold position",
        "hold_ms = 35                  # still nothing -> torque off",
        "overload_percent = 100        # Present Load at or above this ...",
        "overload_ms = 1000            # ... for this long -> torque off (a servo's own overload shutdown arrives as a hardware error)",
        "",
        "[joints]",
    ]
    for i, name in enumerate(layout.names):
        model = "XL430-W250" if name == "antenna_pitch" else "2XL430-W250"
        lo, hi = math.degrees(layout.lower[i]), math.degrees(layout.upper[i])
        lines.append(f'{name} = {{ id = {i + 1}, model = "{model}", direction = 1, zero = 2048, '
                     f"min_deg = {lo:.6g}, max_deg = {hi:.6g} }}")
    return "\n".join(lines) + "\n"
