"""climbcap: vertical climbing capacity of elongate many-legged robots.

The package import stays light (numpy only): the design description and gait
templates load at once; the Pinocchio model and the bounds load on first use.
"""

from __future__ import annotations

from importlib import import_module

from .design import (AntennaGeometry, BodyGeometry, HeadGeometry, JointLimits, LegGeometry,
                     MassDistribution, RobotDesign)
from .errors import ClimbcapError, DesignError, DesignFileError, RestPoseError
from .gait import PAPER_GAIT, GaitParameters, GaitPose, gait_pose, phase_grid

__version__ = "0.1.0"

_LAZY = {
    "analyze": "bounds", "climbing_bounds": "bounds", "friction_bound": "bounds",
    "ClimbingBounds": "bounds", "ClimbingReport": "bounds", "GaitStability": "bounds",
    "HeadRaiseAnalysis": "bounds", "HeadRaiseCase": "bounds",
    "RobotModel": "model", "build_model": "model",
    "load_design": "design_io", "save_design": "design_io", "design_from_dict": "design_io",
    "design_to_dict": "design_io", "preset": "presets", "PRESETS": "presets",
    "export_urdf": "urdf",
}

__all__ = [
    "RobotDesign", "BodyGeometry", "HeadGeometry", "LegGeometry", "AntennaGeometry",
    "MassDistribution", "JointLimits", "GaitParameters", "GaitPose", "PAPER_GAIT",
    "gait_pose", "phase_grid", "ClimbcapError", "DesignError", "DesignFileError",
    "RestPoseError", "__version__", *_LAZY,
]


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'climbcap' has no attribute {name!r}")
