"""controller: the paper's tactile climbing controllers, for simulation and the real robot.

Needs only numpy and the design description (``climbcap.design``, ``climbcap.gait``):
it never imports mujoco, pinocchio or casadi, so it runs on a robot's onboard computer.
"""

from .controllers import (CONTROLLER_NAMES, CONTROLLER_REVISION, SIM_FEEDBACK_CHOICES, SIM_RAISE_GAIN, FeedbackConfig,
                          FeedbackController, OpenLoopController, make_controller, sim_feedback_config, walked_gait)
from .estimator import (ANTENNA_AMPLITUDE, ANTENNA_FREQUENCY, AntennaEstimate, AntennaEstimator,
                        extreme_means, probe_angle, tip_height)
from .laws import (CM_PER_DEG, PITCH_SELECTIONS, HeadCommand, HeadController, PitchDownCommand,
                   PitchDownController)
from .log import DecisionLog
from .plant import (CAPACITANCE_MAX, FSR_MAX, Controller, JointLayout, JointTargets, Plant,
                    SensorError, SensorFrame)
from .recording import Recording, RecordingError, read_frames, write_frames
from .replay import ReplayResult, replay
from .sensing import DutyFactorTracker, SensingConfig, antenna_hit, foot_contact

__all__ = [
    "CONTROLLER_NAMES", "CONTROLLER_REVISION", "SIM_FEEDBACK_CHOICES", "SIM_RAISE_GAIN", "FeedbackConfig",
    "FeedbackController", "OpenLoopController", "make_controller", "sim_feedback_config", "walked_gait",
    "ANTENNA_AMPLITUDE", "ANTENNA_FREQUENCY", "AntennaEstimate", "AntennaEstimator",
    "extreme_means", "probe_angle", "tip_height",
    "CM_PER_DEG", "PITCH_SELECTIONS", "HeadCommand", "HeadController", "PitchDownCommand", "PitchDownController",
    "DecisionLog", "CAPACITANCE_MAX", "FSR_MAX", "Controller", "JointLayout", "JointTargets",
    "Plant", "SensorError", "SensorFrame", "DutyFactorTracker", "SensingConfig",
    "antenna_hit", "foot_contact", "Recording", "RecordingError", "read_frames", "write_frames",
    "ReplayResult", "replay",
]
