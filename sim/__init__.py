"""sim: MuJoCo simulation of climbcap robot designs.

The robot is built from the same design (and Pinocchio model) as the bounds
(:mod:`sim.mjcf`); contact forces become raw sensor counts (:mod:`sim.sensors`), so
the controllers of :mod:`controller` run unchanged through :class:`sim.plant.SimPlant`;
obstacles of the paper's experiments are in :mod:`sim.obstacles`; a trial with the
paper's protocol is :func:`sim.trial.run_trial`; :func:`sim.video.record_video` renders
one to mp4 and :mod:`sim.cli` is ``climbcap sim``.

The names below load on first use (``from sim import run_trial`` imports
:mod:`sim.trial` then), so ``import sim.cli`` (the ``climbcap`` command line) does not
pay for MuJoCo, Pinocchio and SciPy until a simulation runs.
"""

from __future__ import annotations

from climbcap._lazy import lazy_namespace

_EXPORTS = {
    "mjcf": ("ROBOT_ROOT", "SimModelError", "SimSettings", "compile_model", "robot_spec", "scene_spec"),
    "obstacles": ("OBSTACLES", "Box", "BundledCylinders", "CylinderPile", "ObstacleError", "ObstacleInfo",
                  "PipeWithRocks", "TwoBoxes", "parse_obstacle"),
    "plant": ("SimPlant",),
    "sensors": ("CapacitanceModel", "FsrModel", "SensorSynthesizer", "geom_normal_forces"),
    "trial": ("CONTROLLERS", "TimeSeries", "TrialConfig", "TrialResult", "make_controller", "run_trial"),
    "video": ("VideoError", "record_video"),
    "scenarios": ("Scenario", "SCENARIOS", "ScenarioError", "scenario"),
    "reproduce": ("reproduce",),
}
__all__ = lazy_namespace(__name__, globals(), _EXPORTS)
