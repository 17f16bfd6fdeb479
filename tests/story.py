"""A scripted sensor sequence telling the paper's Fig. 8 story (shared by tests and benchmarks).

The robot walks up to a box, the antenna finds the ground (low hits), then the box face
(hits above the head joint), then nothing as the head clears the top; on top it finds
the surface again while segments 2, 3, 4 and 5 float in turn over the edge; finally the
antenna finds nothing as the head goes over the far side. Joint angles are measured as
the previous targets (perfect servos); FSR and capacitance counts are synthesized from
the scripted world.
"""

from __future__ import annotations

import math

import numpy as np

from climbcap import PAPER_GAIT
from climbcap.gait import GaitTemplate
from controller import JointLayout, SensorFrame, tip_height

RATE = 100.0          # Hz
PERIOD = PAPER_GAIT.period
#            stage       start (s)
STAGES = (("ground", 0.0), ("face", 4.5), ("clear", 9.0), ("top", 12.0),
          ("float 2", 13.5), ("float 3", 18.0), ("float 4", 22.5), ("float 5", 27.0),
          ("top", 31.5), ("descent", 33.0), ("end", 37.5))
FACE_TOP = 0.10       # m above the head joint: the box top as the head meets the face


def stage_at(t: float) -> str:
    name = STAGES[0][0]
    for stage, start in STAGES:
        if t >= start:
            name = stage
    return name


def frames(design, controller):
    """Yield (frame, stage) while feeding the controller's targets back as measurements."""
    layout = JointLayout.from_design(design)
    template = GaitTemplate(PAPER_GAIT, design.n_segments)
    a = design.head_joint_height
    q = np.zeros(len(layout))
    t, end = 0.0, STAGES[-1][1]
    head = layout.pitch_index(1)
    while t < end:
        phase = 2.0 * math.pi * t / PERIOD
        stage = stage_at(t)
        z = float(tip_height(q[head], q[layout.antenna], design.head.length, design.antenna.length))
        surface = stage in ("ground", "face", "top") or stage.startswith("float")
        if surface and z < -a:
            # the ground (or the box top) stops the antenna a below the head joint: the
            # measured antenna angle is where the tip touches it
            reach = (-a - design.head.length * math.sin(q[head])) / design.antenna.length
            q[layout.antenna] = math.asin(max(-1.0, min(1.0, reach))) - q[head]
            z = -a
        if stage in ("ground", "top") or stage.startswith("float"):
            hit = z <= -a                   # a surface a below the head joint
        elif stage == "face":
            hit = z < FACE_TOP              # the box face, from the ground up to its top
        else:
            hit = False                     # clear of the top, or over the far side
        stance = template.pose(phase).stance[0].reshape(-1)
        cap = np.where(stance, 3, 250)
        if stage.startswith("float"):
            k = int(stage.split()[1])
            cap[2 * (k - 1):2 * k] = 250    # that segment's feet hang over the edge
        frame = SensorFrame.checked(layout, t, phase, q, [700 if hit else 20, 15], cap)
        yield frame, stage
        q = controller.update(frame).positions.copy()
        t += 1.0 / RATE
