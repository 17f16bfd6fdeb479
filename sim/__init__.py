"""sim: MuJoCo simulation of climbcap robot designs.

The robot is built from the same design (and Pinocchio model) as the bounds
(:mod:`sim.mjcf`); contact forces become raw sensor counts (:mod:`sim.sensors`), so
the controllers of :mod:`controller` run unchanged through :class:`sim.plant.SimPlant`;
obstacles of the paper's experiments are in :mod:`sim.obstacles`; a trial with the
paper's protocol is :func:`sim.trial.run_trial`.
"""

from .mjcf import ROBOT_ROOT, SimModelError, SimSettings, compile_model, robot_spec, scene_spec
from .obstacles import (OBSTACLES, Box, BundledCylinders, CylinderPile, ObstacleError, ObstacleInfo,
                        PipeWithRocks, TwoBoxes, parse_obstacle)
from .plant import SimPlant
from .sensors import CapacitanceModel, FsrModel, SensorSynthesizer, geom_normal_forces
from .trial import CONTROLLERS, TimeSeries, TrialConfig, TrialResult, make_controller, run_trial

__all__ = [
    "ROBOT_ROOT", "SimModelError", "SimSettings", "compile_model", "robot_spec", "scene_spec",
    "OBSTACLES", "Box", "BundledCylinders", "CylinderPile", "ObstacleError", "ObstacleInfo",
    "PipeWithRocks", "TwoBoxes", "parse_obstacle", "SimPlant",
    "CapacitanceModel", "FsrModel", "SensorSynthesizer", "geom_normal_forces",
    "CONTROLLERS", "TimeSeries", "TrialConfig", "TrialResult", "make_controller", "run_trial",
]
