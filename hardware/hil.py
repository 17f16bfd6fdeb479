"""Hardware-in-the-loop: the emulator's servos and sensor board backed by the MuJoCo
simulation, so a whole climbing trial runs through the real driver code and the real
protocol bytes.

**Lock-step.** The simulation advances only when the host commands it: every SYNC_WRITE
of Goal Position that finds every servo's torque on sets the simulated position servos'
targets from the goal registers (ticks -> rad, the configuration's direction and zero)
and steps one control tick (``steps_per_tick`` MuJoCo steps, as :func:`sim.trial.run_trial`
does). After the step the Present Position / Velocity / Load registers are refreshed
from ``qpos``, ``qvel`` and the actuator forces, and the board publishes one frame per
bus read (the host reads the servos, then waits for that frame: :class:`HardwarePlant`
with ``lockstep=True``). Tick ``k`` of the host therefore sees exactly the state the
direct simulation's tick ``k`` sees, up to the servo resolution (4096 ticks per turn,
1.5 mrad) on angles in and out. The host loop runs its ticks back to back
(``LoopConfig(realtime=False)``): the simulation, not the wall clock, sets the pace, so
the outcome is the simulator's and independent of host timing.

The scene is built as :func:`sim.trial.run_trial` builds it (same design, obstacle,
start pose, seed, settling), so a HIL trial and ``run_trial`` of the same
:class:`sim.trial.TrialConfig` can be compared: outcome, time to success, head path.

This is the only module of :mod:`hardware` that uses the simulation; it builds and steps
it through :class:`sim.trial.TrialWorld`, the world :func:`sim.trial.run_trial` runs, and
never imports MuJoCo itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .config import TICKS_PER_RAD, RobotConfig

__all__ = ["SimPhysics", "HilResult", "run_hil_trial", "run_reference_trial", "sim_emulator", "lockstep_config"]

_TORQUE_GAIN = 1000.0
"""Present Load units per unit of (actuator force / stall torque): 0.1 % each."""


class SimPhysics:
    """The emulator physics of a simulated trial (see module docs)."""

    lockstep = True

    def __init__(self, robot: RobotConfig, trial):
        from sim.trial import TrialWorld

        design = trial.design
        if design.n_segments != robot.design.n_segments:
            raise ValueError(f"the robot configuration has {robot.design.n_segments} segments, "
                             f"the trial's design {design.n_segments}")
        self.robot = robot
        self.trial = trial
        self.world = world = TrialWorld(trial)   # the scene, plant and protocol of run_trial
        self.model, self.data, self.plant = world.model, world.data, world.plant
        self.ticks, self.far_x = world.ticks, world.far_x
        self.plant.sensors.read(self.data)  # compiles the sensor kernel now, not inside a bus reply
        self._qvel = np.array([self.model.jnt_dofadr[self.model.joint(n).id] for n in self.plant.layout.names],
                              dtype=np.intp)   # intp: no index conversion per read
        a = robot.arrays()
        self._dir, self._zero = a["direction"].astype(float), a["zero"].astype(float)
        self._ids = list(robot.ids)
        self._stall = np.array([j.model.stall_torque for j in robot.joints])
        self._electrodes = np.array(robot.board.electrodes)
        self._n_electrodes = robot.board.n_electrodes
        self.steps = 0
        self.servos = None

    @property
    def outcome(self) -> str | None:
        return self.world.outcome

    @property
    def time_to_success(self) -> float | None:
        return self.world.time_to_success

    # ------------------------------------------------------------ emulator hooks
    def attach(self, emulator) -> None:
        self.emulator = emulator
        self.servos = [emulator.bus.servos[i] for i in self._ids]
        self._publish_registers()

    def _publish_registers(self) -> None:
        d = self.data
        ticks = self.present_ticks()
        # Present Velocity unit: 0.229 rev/min
        vel = np.rint(self._dir * d.qvel[self._qvel] * 60.0 / (2 * math.pi) / 0.229).astype(np.int64)
        force = d.actuator_force[self.plant._ctrl]
        load = np.clip(np.rint(self._dir * force / self._stall * _TORQUE_GAIN), -1000, 1000).astype(np.int64)
        for s, t, v, l in zip(self.servos, ticks.tolist(), vel.tolist(), load.tolist()):
            s.set("present_position", t)
            s.set("present_velocity", v)
            s.set("present_load", l)

    def before_read(self, bus, group: bool = True) -> None:
        """One board frame per group read (once per control tick), of the current
        simulated state."""
        if not group:
            return
        fsr, cap = self.plant.sensors.read(self.data)
        electrodes = np.full(self._n_electrodes, 1023, np.int64)
        electrodes[self._electrodes] = cap
        self.emulator.publish_board(fsr, electrodes, int(round(self.data.time * 1e6)))

    def board_sample(self):
        fsr, cap = self.plant.sensors.read(self.data)
        electrodes = np.full(self._n_electrodes, 1023, np.int64)
        electrodes[self._electrodes] = cap
        return fsr, electrodes

    def on_goal_sync_write(self, bus):
        if self.outcome is not None or not all(s.torque for s in self.servos):
            return None
        self.step(np.array([s.get("goal_position") for s in self.servos], float))
        self._publish_registers()
        return None

    def step(self, goals: np.ndarray) -> None:
        """One control tick with the position servos' targets at ``goals`` (ticks)."""
        self.data.ctrl[self.plant._ctrl] = self._dir * (goals - self._zero) / TICKS_PER_RAD
        self.world.step()
        self.steps += 1

    def present_ticks(self) -> np.ndarray:
        """Present Position of every joint's servo, ticks (what the registers hold)."""
        q = self.data.qpos[self.plant._qpos]
        return np.rint(self._zero + self._dir * q * TICKS_PER_RAD).astype(np.int64)

    # ------------------------------------------------------------ results
    def done(self) -> str:
        """A message once the simulated trial has an outcome (success, diverged)."""
        w = self.world
        return f"simulation: {w.outcome} at t = {w.times[-1]:.2f} s" if w.outcome else ""

    def series(self) -> dict:
        s = self.world.series()
        return {"time": s.time, "head": s.head, "centre": s.centre}

    def ending(self) -> tuple[str, str]:
        """The outcome and its reason, with :func:`sim.trial.run_trial`'s rules."""
        return self.world.ending()


def sim_emulator(robot: RobotConfig, trial, **kwargs):
    """An :class:`hardware.emulator.Emulator` for ``robot`` whose physics is the
    simulated ``trial`` (a :class:`sim.trial.TrialConfig`); the physics is
    ``emulator.physics``."""
    from .emulator import Emulator
    physics = SimPhysics(robot, trial)
    return Emulator.for_config(robot, physics=physics, **kwargs)


@dataclass
class HilResult:
    """A HIL trial: the host's :class:`hardware.loop.LoopResult` (``loop``), the
    simulation's ``outcome``, ``time_to_success``, ``series`` (time, head, centre) and
    ``far_x``; ``steps`` control ticks simulated."""

    loop: object
    outcome: str
    time_to_success: float | None
    series: dict
    far_x: float | None
    reason: str = ""
    steps: int = 0
    emulator: object = None

    @property
    def success(self) -> bool:
        return self.outcome == "success"


def run_hil_trial(robot: RobotConfig, trial, *, log_dir=None, realtime: bool = False,
                  obstacle_spec: str | None = None, overload_check: bool = False) -> HilResult:
    """Run ``trial`` (a :class:`sim.trial.TrialConfig`) through the driver stack: an
    emulator backed by the simulation on two ptys, :class:`ServoBus` start-up,
    :class:`SensorBoard`, :class:`HardwarePlant` (lock-step) and :func:`run_loop` with the
    trial's controller; optionally writes the trial log (source "hil").

    The host's overload check is off unless ``overload_check``: the simulated position
    servos saturate at the design's stall torque (Present Load 100 %) during a climb, and
    the direct simulation, which the HIL trial is compared with, has no such check. The
    other checks run with widened timeouts (:func:`lockstep_config`): in lock-step a hold
    would step the simulation with held goals, so host load must never cause one."""
    from controller import make_controller

    from .board import SensorBoard
    from .bus import ServoBus
    from .loop import LoopConfig, run_loop
    from .plant import HardwarePlant

    rate = trial.control_rate
    robot = lockstep_config(robot, rate, overload_check)
    emu = sim_emulator(robot, trial)
    physics = emu.physics
    with emu:
        board = SensorBoard(emu.board_path, robot.board.baudrate).open()
        bus = ServoBus(robot, emu.bus_path).open()
        try:
            bus.startup()
            plant = HardwarePlant(robot, bus, board, lockstep=True)
            controller = make_controller(trial.controller, trial.design, trial.gait)
            loop = run_loop(plant, controller, LoopConfig(rate_hz=rate, ticks=physics.ticks, realtime=realtime),
                            stop=physics.done)
        finally:
            bus.close()
            board.close()
    outcome, reason = physics.ending()
    result = HilResult(loop, outcome, physics.time_to_success, physics.series(), physics.far_x, reason,
                       physics.steps, emu)
    if log_dir is not None:
        from .trial_log import write_trial_log
        write_trial_log(log_dir, loop, robot, source="hil", controller=trial.controller, cycles=trial.cycles,
                        obstacle=obstacle_spec, outcome=result.outcome, series=result.series,
                        extra={"time_to_success": result.time_to_success, "far_x": result.far_x})
    return result


def run_reference_trial(robot: RobotConfig, trial) -> HilResult:
    """The HIL trial without the protocol: the same simulation, controller and servo
    resolution (angles in and goals out through the configuration's ticks, frame time
    = tick / rate), in a plain loop. A HIL trial should equal it frame for frame: any
    difference is the driver's or the emulator's."""
    from controller import make_controller
    from controller.plant import SensorFrame

    from .loop import LoopResult
    from .plant import HardwarePlant

    physics = SimPhysics(robot, trial)
    conv = HardwarePlant(robot, None)
    controller = make_controller(trial.controller, trial.design, trial.gait)
    result = LoopResult(robot.layout, controller=type(controller).__name__)
    dt = 1.0 / trial.control_rate
    electrodes = np.array(robot.board.electrodes)
    for k in range(physics.ticks):
        fsr, el = physics.board_sample()
        t = k * dt
        frame = SensorFrame(t, 2.0 * math.pi * t / trial.gait.period, conv.angles(physics.present_ticks()),
                            np.asarray(fsr, np.int64), np.asarray(el, np.int64)[electrodes])
        targets = controller.update(frame)
        ticks = conv.ticks(targets.positions)
        conv.last_ticks = ticks
        result.frames.append(frame)
        result.targets.append(np.array(targets.positions, float))
        result.held.append(bool(targets.held))
        result.goal_ticks.append(ticks)
        result.ticks += 1
        physics.step(ticks.astype(float))
        if physics.outcome is not None:
            break
    result.end, result.log = "completed", controller.log
    outcome, reason = physics.ending()
    return HilResult(result, outcome, physics.time_to_success, physics.series(), physics.far_x, reason,
                     physics.steps)


LOCKSTEP_TIMEOUT_MS = 5000.0
"""Safety timeouts in lock-step HIL, ms: the wall clock does not move the simulation, so
a host or emulator slowed by other load must not hold (and so change) the trial; a
stopped emulator still ends it within seconds."""
LOCKSTEP_LATENCY_TIMER_MS = 100.0
"""SDK latency timer in lock-step HIL, ms: a reply timeout of about 0.2 s. A reply later
than that (an emulator stalled by other load) is read again (:class:`HardwarePlant`)."""


def lockstep_config(robot: RobotConfig, rate: float, overload_check: bool = False) -> RobotConfig:
    """``robot`` for a lock-step HIL run: control rate ``rate``, the timeouts widened
    (:data:`LOCKSTEP_TIMEOUT_MS`, SDK latency timer :data:`LOCKSTEP_LATENCY_TIMER_MS`),
    the servos' Bus Watchdog off, the overload check off unless ``overload_check``.

    The watchdog is a wall-clock stop: a host paused for longer than ``bus_watchdog_ms``
    (80 ms in the example; a loaded machine, a re-read) would have every servo refuse its
    goals from then on, and the simulation, which steps on accepted goals, would stand
    still while the host ticks on. In lock-step a silent host stops the simulation
    anyway."""
    import dataclasses
    loop = dataclasses.replace(robot.loop, rate_hz=float(rate), sensor_timeout_ms=LOCKSTEP_TIMEOUT_MS,
                               bus_timeout_ms=LOCKSTEP_TIMEOUT_MS, hold_ms=LOCKSTEP_TIMEOUT_MS)
    if not overload_check:
        loop = dataclasses.replace(loop, overload_percent=math.inf)
    bus = dataclasses.replace(robot.bus, latency_timer_ms=LOCKSTEP_LATENCY_TIMER_MS, bus_watchdog_ms=0)
    return robot.replace(loop=loop, bus=bus)
