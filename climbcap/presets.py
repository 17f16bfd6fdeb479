"""Built-in designs. ``paper``: the robot of He et al. (RSS 2025), see docs/paper_preset.md.

The paper publishes only some of its robot's dimensions (belly clearance 5 cm, head joint
6 cm above ground, 95 cm between the head and tail legs, a 10 cm antenna, mu about 0.5,
45 % of the mass in the first two segments and the antenna). Everything else below is an
assumption, chosen so that the *model* reproduces the paper's h0, L_c, L_h and L; the
table in docs/paper_preset.md gives each value and its reason, and
``benchmarks/calibrate_paper_preset.py`` shows the search that chose them.
"""

from __future__ import annotations

from .design import (AntennaGeometry, BodyGeometry, HeadGeometry, LegGeometry, MassDistribution,
                     RobotDesign)
from .errors import DesignError

__all__ = ["PRESETS", "preset"]

_PAPER = RobotDesign(
    name="paper",
    n_segments=5,
    body=BodyGeometry(segment_pitch=0.74 / 3, length=0.15, width=0.08, height=0.035, joint_height=0.01),
    head=HeadGeometry(length=0.21, box_length=0.12),
    legs=LegGeometry(setback=0.09, attach_height=0.015, length=0.08, foot_radius=0.008),
    antenna=AntennaGeometry(length=0.10),
    masses=MassDistribution(head=0.25, segment=0.12, leg=0.06, antenna=0.03, electronics=0.15,
                            electronics_segment=3),
    stall_torque=1.4,
    mu=0.5,
    belly_clearance=0.05,
)

PRESETS: dict[str, RobotDesign] = {"paper": _PAPER}


def preset(name: str = "paper") -> RobotDesign:
    """A built-in design by name."""
    if not isinstance(name, str) or name not in PRESETS:
        raise DesignError("preset", f"must be one of {sorted(PRESETS)}, got {name!r}", name)
    return PRESETS[name]
