"""Open-loop and feedback climbing controllers (paper, section IV).

:class:`OpenLoopController` drives every joint with the wave templates (eqs. 1-3),
with or without the vertical wave, and probes with the antenna.

:class:`FeedbackController` does the same for every joint except two: the head joint
(body_pitch_1), set by the head controller from the antenna's Z_max / Z_min, and the
vertical joint ahead of the floating segment nearest the edge, set by the pitch-down
controller (which wins when both claim the head joint). As in the paper, the two
decisions (head angle; which joint pitches down) are taken every quarter gait cycle
(``decision_interval`` = pi/2 rad of phase) and held in between; the pitch-down
oscillation itself is evaluated at every update. Decisions start after one antenna
window (a quarter cycle) has been seen; until then the head joint holds 0 (level).

Frames must arrive in time order: a frame whose time is not later than the previous
one, or whose phase is earlier, is not used; the previous targets are repeated
(``held=True``) and the log row is flagged "out-of-order". (A later frame at the same
phase is used: the gait may pause.) Malformed frames are rejected when they are built
(:meth:`controller.plant.SensorFrame.checked`). Every command is finite and clamped to
the joint limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from climbcap.design import RobotDesign
from climbcap.gait import PAPER_GAIT, GaitParameters, GaitTemplate

from .estimator import ANTENNA_AMPLITUDE, ANTENNA_FREQUENCY, AntennaEstimator
from .laws import HeadController, PitchDownController
from .log import DecisionLog
from .plant import JointLayout, JointTargets, SensorFrame
from .sensing import DutyFactorTracker, SensingConfig, antenna_hit

__all__ = ["OpenLoopController", "FeedbackController", "FeedbackConfig", "CONTROLLER_NAMES",
           "CONTROLLER_REVISION", "SIM_RAISE_GAIN", "make_controller", "sim_feedback_config", "walked_gait"]

_NAN = float("nan")


def _without_waves(gait: GaitParameters, *, vertical: bool = True, body_wave: bool = True) -> GaitParameters:
    """``gait`` with its vertical wave (A_v) and/or its horizontal body wave (Theta_body)
    set to 0 where ``vertical`` / ``body_wave`` is False."""
    if not vertical:
        gait = gait.replace(vertical_amplitude=0.0)
    if not body_wave:
        gait = gait.replace(body_amplitude=0.0)
    return gait


class _TemplateController:
    def __init__(self, design: RobotDesign, gait: GaitParameters):
        self.design = design
        self.gait = gait
        self.layout = JointLayout.from_design(design)
        self.template = GaitTemplate(gait, design.n_segments)
        self.log = DecisionLog()
        self._lower = self.layout.lower
        self._upper = self.layout.upper
        self._last: JointTargets | None = None
        self._last_time = -math.inf
        self._last_phase = -math.inf

    def _in_order(self, frame: SensorFrame) -> bool:
        return frame.time > self._last_time and frame.phase >= self._last_phase

    def _finish(self, frame: SensorFrame, positions: np.ndarray) -> JointTargets:
        np.maximum(positions, self._lower, out=positions)   # np.clip, without its per-call
        np.minimum(positions, self._upper, out=positions)   # overhead (every control tick)
        targets = JointTargets(frame.time, positions)
        self._last, self._last_time, self._last_phase = targets, frame.time, frame.phase
        return targets

    def _held(self, frame: SensorFrame) -> JointTargets:
        if self._last is None:
            raise ValueError("the first frame cannot be out of order")
        return JointTargets(frame.time, self._last.positions.copy(), held=True)


class OpenLoopController(_TemplateController):
    """The wave templates for every joint; ``vertical=False`` drops the vertical wave."""

    def __init__(self, design: RobotDesign, gait: GaitParameters = PAPER_GAIT, *, vertical: bool = True,
                 antenna_amplitude: float = ANTENNA_AMPLITUDE, antenna_frequency: float = ANTENNA_FREQUENCY):
        super().__init__(design, _without_waves(gait, vertical=vertical))
        self.antenna_amplitude = antenna_amplitude
        self.antenna_frequency = antenna_frequency

    def reset(self) -> None:
        self.__init__(self.design, self.gait, antenna_amplitude=self.antenna_amplitude,
                      antenna_frequency=self.antenna_frequency)

    def update(self, frame: SensorFrame) -> JointTargets:
        if not self._in_order(frame):
            self._log(frame, self._last, "out-of-order")
            return self._held(frame)
        q = self.template.vector(frame.phase)
        q[self.layout.antenna] = self.antenna_amplitude * math.sin(self.antenna_frequency * frame.phase)
        targets = self._finish(frame, q)
        self._log(frame, targets, "")
        return targets

    def _log(self, frame, targets, flag):
        head = targets.positions[self.layout.pitch_index(1)] if targets is not None else _NAN
        self.log.append(time=frame.time, phase=frame.phase, decision=False, branch="open-loop",
                        z_max=_NAN, z_min=_NAN, hits=0, samples=0,
                        duty=np.full(self.layout.n_segments, _NAN), floating=0, pitch_joint=0,
                        head_angle=head, pitch_angle=_NAN, flag=flag)


@dataclass(frozen=True)
class FeedbackConfig:
    """Parameters of the feedback controller; defaults are the paper's (section IV-C)."""

    head: HeadController | None = None
    """None: the paper's gains with the design's a and joint range."""
    pitch_down: PitchDownController | None = None
    sensing: SensingConfig = field(default_factory=SensingConfig)
    decision_interval: float = math.pi / 2
    """Gait phase between decisions, rad (a quarter cycle)."""
    antenna_window: float = math.pi / 2
    """Antenna history window T, rad of gait phase (one probing oscillation)."""
    antenna_amplitude: float = ANTENNA_AMPLITUDE
    antenna_frequency: float = ANTENNA_FREQUENCY
    raise_priority: bool = False
    """True: while the head law raises the head (its "raise" branch) the pitch-down
    controller does not take the head joint. False (the paper): the pitch-down controller
    has priority on the head joint always."""
    pitch_after_raise: bool = False
    """True: the pitch-down controller waits for the head law's first raise (the paper's
    drag phase follows the raise-up), so segments that read as floating before the robot
    has met an obstacle (on the lip and curved floor of a pipe) are not served. False
    (the paper's equations): it acts from the first decision."""
    body_wave: bool = True
    """False: the body's horizontal wave is off (Theta_body = 0); the legs' and the
    vertical waves stay as the gait gives them. True (the paper): the gait's Theta_body."""


class FeedbackController(_TemplateController):
    """The paper's tactile feedback controller (see module docs)."""

    def __init__(self, design: RobotDesign, gait: GaitParameters = PAPER_GAIT,
                 config: FeedbackConfig = FeedbackConfig()):
        super().__init__(design, _without_waves(gait, body_wave=config.body_wave))
        self.config = config
        self.head = config.head or HeadController.for_design(design)
        self.pitch_down = config.pitch_down or PitchDownController.for_design(design)
        self.estimator = AntennaEstimator(design.head.length, design.antenna.length, config.antenna_window)
        self.duty = DutyFactorTracker(design.n_segments, config.sensing)
        self._head_index = self.layout.pitch_index(1)
        self._antenna_index = self.layout.antenna
        from ._kernels import template_targets            # numba loads with the controller
        self._targets = template_targets
        # the per-tick overrides of the templates, rows (joint index, angle) in the order
        # they win: the antenna's probing, the head law, the pitch-down joint (index -1: none)
        self._overrides = np.array([[self._antenna_index, 0.0], [self._head_index, 0.0], [-1.0, 0.0]])
        self._override_angles = self._overrides[:, 1]          # a view: one 1-D store per angle
        self._start: float | None = None
        self._next_decision = math.inf
        self._head_angle = 0.0
        self._raised = False                       # has the head law raised the head yet
        self._branch = "warm-up"
        self._floating = 0
        self._pitch_joint = 0
        self._pitch_angle = _NAN
        self._estimate_row = (_NAN, _NAN, 0, 0)    # the last estimate's log columns z_max, z_min, hits, samples

    def reset(self) -> None:
        self.__init__(self.design, self.gait, self.config)

    def update(self, frame: SensorFrame) -> JointTargets:
        if not self._in_order(frame):
            self._log(frame, False, self._pitch_angle, "out-of-order")
            return self._held(frame)
        phase = frame.phase
        cfg = self.config
        hit = antenna_hit(frame.fsr, cfg.sensing)
        self.duty.add_counts(phase, frame.capacitance)          # foot_contact, compiled in
        self.estimator.add(phase, hit, frame.joints[self._head_index], frame.joints[self._antenna_index])
        if self._start is None:
            self._start = phase
            self._next_decision = phase + cfg.antenna_window
        decision = phase >= self._next_decision
        if decision:
            self._decide()
            steps = math.floor((phase - self._next_decision) / cfg.decision_interval) + 1
            self._next_decision += steps * cfg.decision_interval
        angles = self._override_angles
        angles[0] = cfg.antenna_amplitude * math.sin(cfg.antenna_frequency * phase)
        angles[1] = self._head_angle
        pitch_angle = _NAN
        if self._pitch_joint:
            pitch_angle = self.pitch_down.angle(phase)
            angles[2] = pitch_angle                              # wins over the head law
        # the templates, the overrides and the joint limits in one compiled call
        q = self._targets(phase, *self.template.kernel_args, self._overrides, self._lower, self._upper)
        targets = JointTargets(frame.time, q)
        self._last, self._last_time, self._last_phase = targets, frame.time, phase
        self._pitch_angle = pitch_angle
        self._log(frame, decision, pitch_angle, "")
        return targets

    def _decide(self) -> None:
        est = self.estimator.estimate()
        self._estimate_row = (_NAN if est.z_max is None else est.z_max, _NAN if est.z_min is None else est.z_min,
                              est.hits, est.samples)
        command = self.head.command(est.z_max, est.z_min)
        self._head_angle, self._branch = command.angle, command.branch
        self._raised = self._raised or command.branch == "raise"
        segment, joint = self.pitch_down.select(self.duty.floating())
        if joint == 1 and command.branch == "raise" and self.config.raise_priority:
            segment = joint = None                              # the raise keeps the head joint
        if self.config.pitch_after_raise and not self._raised:
            segment = joint = None                              # no drag phase before a raise
        self._floating, self._pitch_joint = segment or 0, joint or 0
        self._overrides[2, 0] = self.layout.pitch_index(joint) if joint else -1

    def _log(self, frame, decision, pitch_angle, flag) -> None:
        z_max, z_min, hits, samples = self._estimate_row
        self.log.append_row(     # in log.COLUMNS order
            frame.time, frame.phase, decision, self._branch, z_max, z_min, hits, samples,
            self.duty.latest, self._floating, self._pitch_joint,
            self._last.positions[self._head_index] if self._last is not None else _NAN,
            pitch_angle, flag)


SIM_RAISE_GAIN = 2.5
"""K_p1 of ``feedback-sim``, deg per cm (the paper's is 2). With the antenna's 1.5 cm tip,
which reads an edge it rests on 1.5 cm high, its head-law ceiling (docs/figures/head_ceiling.png)
is 24.6 cm, within 0.2 cm of the preset's H_max, and it climbs the 24.6 cm bundled cylinders
in 100 of 160 draws where 3 climbs 63. It was 3 until the tip grew from 6 mm, and 4 until
the gait's swing lift became pi/3 (docs/sim_model.md, "The antenna's tip")."""


SIM_FEEDBACK_CHOICES = (f"K_p1 = {SIM_RAISE_GAIN:g} deg/cm (the paper: 2), the pitch-down serving the "
                        "rearmost floating segment that hangs from a standing one, the head law keeping "
                        "the head joint while it raises the head, the pitch-down waiting for the "
                        "head law's first raise, and no horizontal body wave (Theta_body = 0; the paper: "
                        "pi/18)")
"""``feedback-sim``'s five choices in words (:func:`sim_feedback_config`), for the CLIs' help
and the reproduction's report."""


def sim_feedback_config(design: RobotDesign) -> FeedbackConfig:
    """The ``feedback-sim`` controller's configuration: the paper's controller with the five
    choices the simulated robot needs (docs/sim_model.md): on the 17.5 and 20 cm boxes, the
    raise gain K_p1 = :data:`SIM_RAISE_GAIN` instead of 2, the pitch-down's
    ``"rearmost-supported"`` selection instead of the smallest floating index, and the head
    law keeping the head joint while it raises the head (``raise_priority``); in the pipe,
    the pitch-down waiting for the first raise (``pitch_after_raise``); on the two
    obstacles and in the pipe, no horizontal body wave (``body_wave``: the wave turns a
    robot that stands on a few segments, and under the vertical wave it buys no speed).
    Every other value is the paper's."""
    return FeedbackConfig(head=HeadController.for_design(design, k_raise=SIM_RAISE_GAIN),
                          pitch_down=PitchDownController.for_design(design, selection="rearmost-supported"),
                          raise_priority=True, pitch_after_raise=True, body_wave=False)


CONTROLLER_NAMES = ("feedback", "open-loop", "open-loop-flat", "feedback-sim")
"""Names accepted by :func:`make_controller` (and the CLI's ``--controller``)."""

CONTROLLER_REVISION = 2
"""Revision of what the named controllers do (part of every trial's versions, so of every
sweep key: a stored result is never reused after a named controller changed). 1: until
2026-12-22; 2: ``feedback-sim`` walks without the horizontal body wave."""


def walked_gait(name: str, gait: GaitParameters = PAPER_GAIT) -> GaitParameters:
    """The gait the controller ``name`` walks when given ``gait`` (its templates'; the bounds
    of its trials are this gait's): ``open-loop-flat`` without the vertical wave,
    ``feedback-sim`` without the horizontal body wave, the others ``gait`` itself."""
    if name not in CONTROLLER_NAMES:
        raise ValueError(f"controller must be one of {', '.join(CONTROLLER_NAMES)}, got {name!r}")
    return _without_waves(gait, vertical=name != "open-loop-flat", body_wave=name != "feedback-sim")


def make_controller(name: str, design: RobotDesign, gait: GaitParameters = PAPER_GAIT):
    """``feedback`` (the paper's), ``feedback-sim`` (:func:`sim_feedback_config`),
    ``open-loop`` (with the vertical wave) or ``open-loop-flat`` (without)."""
    if name == "feedback":
        return FeedbackController(design, gait)
    if name == "feedback-sim":
        return FeedbackController(design, gait, sim_feedback_config(design))
    if name in ("open-loop", "open-loop-flat"):
        return OpenLoopController(design, gait, vertical=(name == "open-loop"))
    raise ValueError(f"controller must be one of {', '.join(CONTROLLER_NAMES)}, got {name!r}")
