"""One climbing trial with the paper's protocol (section IV).

The robot starts with its antenna tip 5 cm before the obstacle's near face (the obstacle
at x = 0, the robot walking toward +x), optionally shifted and turned by small random
amounts, and runs a controller for ``cycles`` gait cycles (3 s each). Success: the head
fully passes the far side, i.e. the head joint (the rear end of the head segment) is
beyond the obstacle's far edge, over the obstacle (within its ``half_width`` of the
centre line). Outcomes:

* ``"success"``, with the time it happened;
* ``"detour"``: the head passed the far edge beside the obstacle without ever having
  been over its top: the robot turned and walked around it (the trial ends there; a
  failure to climb, with the reason saying where the head passed);
* ``"side-exit"``: the head passed the far edge beside the obstacle after it had been
  over its top (:meth:`sim.obstacles.ObstacleInfo.over_top`; for two boxes, the
  second's; on a loose heap, its summit): the robot climbed on, turned, and left the top
  by a side (a failure too: the head did not pass the far side; the trial ends there);
* ``"stuck"``: no success, and the robot's centre advanced less than
  :data:`~sim.outcomes.STUCK_ADVANCE` per gait cycle over the last
  :data:`~sim.outcomes.STUCK_CYCLES` cycles (:func:`sim.outcomes.net_advance`: cycle
  means, so that the body's sway in place does not count as progress), the reason saying
  how far and where the head is;
* ``"timeout"``: no success but still advancing at the end (the reason says how far from
  the far edge);
* ``"diverged"``: the simulation broke down (a NaN, a MuJoCo warning, or runaway motion:
  the robot's own root, not an obstacle piece, faster than 5 m/s or spinning faster than
  60 rad/s), kept apart from real failures;
* ``"walked"``: no obstacle (flat ground).

A heap of loose pieces (the pile) also has a summit (:class:`sim.summit.Summit`, found
once the heap has settled): the result records when the head joint first went over it
(``summit_time``), so that "reached the peak and exited" can be told from an exit around
the top.

The controller runs at ``control_rate`` Hz; between its updates MuJoCo steps at its own
timestep. A scene with free obstacle pieces (a pile) first settles for
:data:`SETTLE_TIME` with the robot standing, and the clock restarts at 0. Every control
tick logs the head joint and the centre of the robot (the mean
of its segment origins) and the controller's decision log rides along.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from climbcap.design import RobotDesign
from climbcap.gait import PAPER_GAIT, GaitParameters, check_gait_fits
from controller import CONTROLLER_NAMES as CONTROLLERS
from controller import CONTROLLER_REVISION, make_controller

from .mjcf import ROBOT_ROOT, SimModelError, SimSettings, compile_model, scene_spec
from .obstacles import settle
from .plant import SimPlant
from ._kernels import record_tick
from .outcomes import OUTCOME_RULES, STUCK_ADVANCE, net_advance
from .summit import Summit

__all__ = ["TrialConfig", "TrialResult", "TimeSeries", "TrialWorld", "run_trial", "control_ticks", "make_controller",
           "CONTROLLERS", "OUTCOME_RULES", "versions"]

START_GAP = 0.05
"""Antenna tip to obstacle at the start, m (the paper: 5 cm)."""
SETTLE_TIME = 1.0
"""Simulated time free obstacle pieces (a pile, loose rocks) get to come to rest before
the trial starts, s; the robot stands meanwhile, and the clock restarts at 0."""
_RUNAWAY_SPEED = 5.0
_RUNAWAY_SPIN = 60.0
START_OVERLAP = 0.002
"""Deepest a robot geom may start inside an obstacle geom, m (more: :class:`SimModelError`)."""


MAX_TICKS = 1_000_000
"""Most control ticks a trial runs (10^4 s at 100 Hz, 67 times the paper's longest
trial): its series take 56 bytes a tick and its decision log more, and it runs for
hours; the arrays are allocated when the trial starts."""


@dataclass(frozen=True)
class TrialConfig:
    """Everything that defines a trial (and, with the versions, its result)."""

    design: RobotDesign
    obstacle: object | None = None
    """A :mod:`sim.obstacles` object (constants or distributions), or None for flat ground."""
    controller: str = "feedback"
    gait: GaitParameters = PAPER_GAIT
    cycles: float = 14.0
    seed: int = 0
    start_offset: float = 0.0
    """Extra distance to the obstacle (+) or overlap (-), m; added to the 5 cm gap."""
    yaw: float = 0.0
    """Initial heading, rad."""
    control_rate: float = 100.0
    settings: SimSettings = field(default_factory=SimSettings)

    def __post_init__(self):
        if self.controller not in CONTROLLERS:
            raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}, got {self.controller!r}")
        for name in ("cycles", "control_rate"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be > 0, got {value}")
        seconds = self.cycles * self.gait.period
        if seconds * self.control_rate > MAX_TICKS:
            raise ValueError(f"cycles: {self.cycles:g} cycles of {self.gait.period:g} s at {self.control_rate:g} Hz "
                             f"are {seconds * self.control_rate:.3g} control ticks, more than a trial logs "
                             f"({MAX_TICKS:.0e}; the paper's longest trial is 150 s, 15000 ticks)")
        check_gait_fits(self.gait, self.design.limits)


@dataclass(frozen=True)
class TimeSeries:
    """Logged at every control tick (SI units)."""

    time: np.ndarray
    head: np.ndarray      # (T, 3) head joint position
    centre: np.ndarray    # (T, 3) mean of the segment origins

    def forward_displacement(self) -> np.ndarray:
        """Centre's x travel from the start, m."""
        return self.centre[:, 0] - self.centre[0, 0]

    def vertical_displacement(self) -> np.ndarray:
        return self.centre[:, 2] - self.centre[0, 2]


@dataclass(frozen=True)
class TrialResult:
    config: TrialConfig
    outcome: str
    time_to_success: float | None
    series: TimeSeries
    log: object
    """The controller's :class:`controller.log.DecisionLog`."""
    far_x: float | None
    top_height: float | None
    reason: str = ""
    versions: dict = field(default_factory=dict)
    half_width: float | None = None
    """The obstacle's extent to either side of the centre line, m (None: flat ground)."""
    summit_height: float | None = None
    """The settled heap's highest point above the ground, m (None: no loose heap)."""
    summit_time: float | None = None
    """When the head joint first went over the heap's summit, s (None: never, or no heap)."""
    top_time: float | None = None
    """When the head joint first went over the obstacle's top (for two boxes, the second's;
    :meth:`sim.obstacles.ObstacleInfo.over_top`; on a loose heap, its summit: ``summit_time``),
    s (None: never, or flat ground)."""
    exit_top: float | None = None
    """Height of that top, m (:attr:`sim.obstacles.ObstacleInfo.exit_top`; on a loose heap,
    ``summit_height``; None: flat ground)."""

    @property
    def success(self) -> bool:
        return self.outcome == "success"

    @property
    def head_past_far_edge(self) -> bool:
        """True if the head joint got beyond the far edge over the obstacle (a head that
        passed beside it, a ``"detour"``, does not count)."""
        if self.far_x is None:
            return False
        head = self.series.head
        return bool(np.any((head[:, 0] > self.far_x) & _within_width(head[:, 1], self.half_width)))

    @property
    def reached_summit(self) -> bool:
        """True if the head joint went over the summit of a loose heap (see module docs)."""
        return self.summit_time is not None

    def max_head_height(self) -> float:
        return float(self.series.head[:, 2].max())

    def speed(self) -> float:
        """Mean forward speed of the centre, m per gait cycle."""
        duration = self.series.time[-1] - self.series.time[0]
        return float(self.series.forward_displacement()[-1] / duration * self.config.gait.period)

    def body_lengths_per_cycle(self) -> float:
        d = self.config.design
        length = d.head.length + (d.n_segments - 1) * d.body.segment_pitch
        return self.speed() / length


def versions() -> dict:
    """What a trial's result depends on besides its configuration: climbcap's and MuJoCo's
    versions, the outcome rules' revision (:data:`OUTCOME_RULES`) and the named controllers'
    (:data:`controller.CONTROLLER_REVISION`)."""
    from climbcap import __version__
    return {"climbcap": __version__, "mujoco": mujoco.__version__, "trial_rules": OUTCOME_RULES,
            "controllers": CONTROLLER_REVISION}


def control_ticks(config: TrialConfig, timestep: float) -> tuple[int, int]:
    """(MuJoCo steps per control tick, control ticks in the trial) for a ``timestep`` s
    model. The tick count is rounded before the ceiling, so 0.1 cycles of 3 s at 100 Hz
    is 30 ticks, not 31."""
    steps = max(1, int(round(1.0 / (config.control_rate * timestep))))
    return steps, int(math.ceil(round(config.cycles * config.gait.period / (steps * timestep), 9)))


def _within_width(y, half_width):
    """Whether lateral position(s) ``y`` (m) lie over the obstacle, not beside it: the one
    rule behind success, detour and :attr:`TrialResult.head_past_far_edge`."""
    return np.abs(y) <= half_width


def _divergence_reason(code: int, warnings: np.ndarray) -> str:
    """Why the simulation broke down, from :func:`sim._kernels.state_health`'s ``code``
    (0: it did not): a NaN or infinity in the state, a MuJoCo warning (MuJoCo resets a
    state it cannot integrate and warns), or the robot's root (its free joint) moving
    faster than 5 m/s or spinning faster than 60 rad/s."""
    if code == 0:
        return ""
    if code == 1:
        return "NaN in the state"
    if code == 2:
        return f"MuJoCo warning {mujoco.mjtWarning(int(np.flatnonzero(warnings)[0])).name}"
    return "runaway motion"


def _check_clear_start(model: mujoco.MjModel, data: mujoco.MjData, info, config: TrialConfig) -> None:
    """:class:`SimModelError` if the robot starts more than :data:`START_OVERLAP` inside
    the obstacle (a heading or start offset that puts it there), naming the parts."""
    mujoco.mj_forward(model, data)
    n = data.ncon
    if not n:
        return
    obstacle = np.array([model.geom(name).id for name in info.geoms], dtype=np.intp)
    robot = model.body_rootid[model.geom_bodyid] == model.body(ROBOT_ROOT).id
    geoms, dist = data.contact.geom[:n], data.contact.dist[:n]
    crossed = (robot[geoms[:, 0]] & np.isin(geoms[:, 1], obstacle)) | (robot[geoms[:, 1]] & np.isin(geoms[:, 0], obstacle))
    deep = np.flatnonzero(crossed & (dist < -START_OVERLAP))
    if deep.size:
        k = int(deep[np.argmin(dist[deep])])
        a, b = (int(g) for g in geoms[k])
        part, piece = (a, b) if robot[a] else (b, a)
        body = model.body(int(model.geom_bodyid[part])).name
        raise SimModelError(
            f"the robot starts inside the obstacle: {body} is {-dist[k] * 100:.1f} cm into "
            f"{model.geom(piece).name or info.kind} (yaw {config.yaw:+.3g} rad, start offset "
            f"{config.start_offset:+.3g} m); turn it toward the obstacle (|yaw| well below pi/2) "
            f"or start it further back")


class TrialWorld:
    """The simulated world of one trial under the paper's protocol: the scene built from
    the design, obstacle, start pose and seed (free obstacle pieces settled), the plant,
    and per control tick the physics and the bookkeeping (series, success, divergence).
    :func:`run_trial` drives it with a controller; the hardware-in-the-loop emulator
    (:mod:`hardware.hil`) drives it with the servos' goal registers."""

    def __init__(self, config: TrialConfig):
        design = config.design
        self.config = config
        rng = np.random.default_rng(config.seed)
        reach = design.head.length + design.antenna.length
        start_x = -(START_GAP + config.start_offset + reach) if config.obstacle is not None else 0.0
        spec, info = scene_spec(design, config.settings, obstacle=config.obstacle, obstacle_x=0.0,
                                start=(start_x, 0.0, None), yaw=config.yaw, rng=rng)
        self.model = model = compile_model(spec)
        self.data = data = mujoco.MjData(model)
        if info is not None:
            _check_clear_start(model, data, info, config)
        self.plant = SimPlant(model, data, design, config.gait.period, rng=rng)
        self.steps_per_tick, self.ticks = control_ticks(config, model.opt.timestep)
        self.far_x = None if info is None else info.far_x
        self.top_height = None if info is None else info.top_height
        self.half_width = None if info is None else info.half_width
        self.info = info
        """The obstacle's :class:`sim.obstacles.ObstacleInfo` (None: flat ground)."""
        self._head_site = model.site("head_joint").id
        self._segments = np.array([model.body(f"segment_{k}").id for k in range(1, design.n_segments + 1)],
                                  dtype=np.intp)
        root_dof = int(model.jnt_dofadr[model.body(ROBOT_ROOT).jntadr[0]])   # a pile piece may come first
        self._warnings = data.warning.number
        # the series, filled by one compiled call per tick (sim._kernels.record_tick) from
        # views of data's arrays taken once (MuJoCo keeps them in place)
        self._n = 0
        self._times = np.empty(self.ticks + 1)
        self._heads = np.empty((self.ticks + 1, 3))
        self._centres = np.empty((self.ticks + 1, 3))
        self._record_args = (data.site_xpos[self._head_site], data.xpos, self._segments, data.qpos, data.qvel,
                             self._warnings, root_dof, _RUNAWAY_SPEED, _RUNAWAY_SPIN)
        self.outcome: str | None = None
        """``"success"``, ``"detour"``, ``"side-exit"`` or ``"diverged"`` once the trial has
        ended early, else None."""
        self.reason = ""
        self.time_to_success: float | None = None
        self.summit_time: float | None = None
        self.top_time: float | None = None
        if int(np.sum(model.jnt_type == mujoco.mjtJoint.mjJNT_FREE)) > 1:
            settle(model, data, SETTLE_TIME)     # free obstacle pieces come to rest first
            data.time = 0.0
        mujoco.mj_forward(model, data)
        self.summit = Summit.of_cylinders(model, data, info.heap) if info is not None and info.heap else None
        self.exit_top = None if info is None else info.exit_top if self.summit is None else self.summit.height
        """Height of the top a side exit needs the head to have been over, m (see
        :attr:`TrialResult.exit_top`; None: flat ground)."""
        # compile (or load) the per-tick kernel now, not inside the first tick (the HIL
        # emulator answers the bus from within it); row 0 is written again by the first tick
        record_tick(0, data.time, self._times, self._heads, self._centres, *self._record_args)

    def step(self) -> bool:
        """One control tick of physics with the actuators' current targets; logs the
        head and centre; True once the trial has ended (success, detour, side exit or
        divergence)."""
        model, data = self.model, self.data
        mujoco.mj_step(model, data, nstep=self.steps_per_tick)
        k = self._n
        if k == self._times.size:                 # stepped past the planned ticks (HIL)
            self._grow()
        health = record_tick(k, data.time, self._times, self._heads, self._centres, *self._record_args)
        self._n = k + 1
        head = self._heads[k]
        if self.summit is not None:               # a loose heap's top is its settled summit
            if self.summit_time is None and self.summit.under(data, head) is not None:
                self.summit_time = self.top_time = data.time
        elif self.top_time is None and self.info is not None and self.info.over_top(head):
            self.top_time = data.time
        if health:
            self.outcome, self.reason = "diverged", _divergence_reason(health, self._warnings)
        elif self.outcome is None and self.far_x is not None and head[0] > self.far_x:   # the first end counts
            y = float(head[1])
            if _within_width(y, self.half_width):
                self.outcome, self.time_to_success = "success", data.time
            else:
                beside = (f"the head passed the far edge at y = {y:+.2f} m, beside the obstacle, "
                          f"which spans y = +-{self.half_width:.2f} m")
                if self.top_time is None:
                    self.outcome, self.reason = "detour", beside
                else:
                    self.outcome = "side-exit"
                    self.reason = f"over the top from {self.top_time:.2f} s, then off by a side: {beside}"
        return self.outcome is not None

    def _grow(self) -> None:
        self._times = np.concatenate([self._times, np.empty_like(self._times)])
        self._heads = np.concatenate([self._heads, np.empty_like(self._heads)])
        self._centres = np.concatenate([self._centres, np.empty_like(self._centres)])

    @property
    def times(self) -> np.ndarray:
        """Simulated time after each tick so far, s (a view; :meth:`series` copies)."""
        return self._times[:self._n]

    @property
    def heads(self) -> np.ndarray:
        """Head joint position after each tick so far (ticks, 3), m (a view)."""
        return self._heads[:self._n]

    @property
    def centres(self) -> np.ndarray:
        """Mean segment position after each tick so far (ticks, 3), m (a view)."""
        return self._centres[:self._n]

    def series(self) -> TimeSeries:
        return TimeSeries(self.times.copy(), self.heads.copy(), self.centres.copy())

    def ending(self) -> tuple[str, str]:
        """The outcome and its reason: success, detour, side-exit or diverged if the trial
        ended early; else walked (flat ground), stuck (under :data:`STUCK_ADVANCE` per cycle over
        the last :data:`~sim.outcomes.STUCK_CYCLES` cycles, :func:`net_advance`) or timeout."""
        if self.outcome is not None:
            return self.outcome, self.reason
        if self.config.obstacle is None:
            return "walked", ""
        if self._n == 0:
            return "stuck", "the trial ran no control tick"
        advance, cycles = net_advance(self.times, self.centres[:, 0], self.config.gait.period)
        head_x = float(self.heads[-1, 0])
        where = f"the head at x = {head_x:.2f} m, {self.far_x - head_x:.2f} m short of the far edge"
        moved = f"the centre advanced {100 * advance:.1f} cm over the last {cycles:.3g} gait cycles"
        if advance < STUCK_ADVANCE * cycles:
            return "stuck", f"{moved}; {where}"
        return "timeout", f"still advancing: {moved}; {where}"

    def result(self, log) -> TrialResult:
        """The :class:`TrialResult`, with the controller's decision ``log``."""
        outcome, reason = self.ending()
        return TrialResult(config=self.config, outcome=outcome,
                           time_to_success=self.time_to_success, series=self.series(), log=log,
                           far_x=self.far_x, top_height=self.top_height, reason=reason,
                           versions=versions(),
                           half_width=self.half_width, summit_time=self.summit_time,
                           summit_height=None if self.summit is None else self.summit.height,
                           top_time=self.top_time,
                           exit_top=self.exit_top)


def run_trial(config: TrialConfig, observer=None, *, through: bool = False, controller=None) -> TrialResult:
    """Run one trial (see module docs).

    ``observer(model, data)``, if given, is called once before the first control tick and
    after every tick (e.g. to render video frames); it must not change ``data``.
    ``through=True`` runs all the cycles even after a success or detour (the outcome and
    its time stay those of the first end; a divergence still stops it): the rest of the
    robot's climb, for plots such as the paper's Fig. 8. ``controller``, if given, is the
    controller object to run (one :meth:`update` per tick, a ``log``) instead of the one
    ``config.controller`` names: a check that changes one of its settings. The result's
    config still names ``config.controller``.
    """
    world = TrialWorld(config)
    plant = world.plant
    if controller is None:
        controller = make_controller(config.controller, config.design, config.gait)
    if observer is not None:
        observer(world.model, world.data)
    for _ in range(world.ticks):
        plant.write(controller.update(plant.read()))
        ended = world.step()
        if observer is not None:
            observer(world.model, world.data)
        if ended and (not through or world.outcome == "diverged"):
            break
    return world.result(controller.log)
