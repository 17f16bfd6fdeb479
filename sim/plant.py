"""The simulated robot as a :class:`controller.plant.Plant`: raw counts out, joint targets in."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from climbcap.design import RobotDesign
from controller.plant import JointLayout, JointTargets, SensorFrame

from .sensors import SensorSynthesizer

__all__ = ["SimPlant"]


class SimPlant:
    """MuJoCo model + data behind the controller's plant interface.

    ``read()`` gives a :class:`SensorFrame` with the simulated time, the gait phase
    ``2 pi t / period``, the joint angles from ``qpos`` and raw FSR / capacitance counts
    synthesized from contact forces; ``write()`` sets the position servos' targets.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, design: RobotDesign, period: float,
                 rng=None):
        self.model, self.data = model, data
        self.layout = JointLayout.from_design(design)
        self.period = period
        names = self.layout.names
        # intp indices: numpy indexes with int32 ones (MuJoCo's) only after converting them,
        # 3 us of every read
        self._qpos = np.array([model.jnt_qposadr[model.joint(n).id] for n in names], dtype=np.intp)
        self._ctrl = np.array([model.actuator(n).id for n in names], dtype=np.intp)
        feet = [model.geom(f"foot_{k}_{s}").id for k in range(1, design.n_segments + 1)
                for s in ("left", "right")]
        antenna_body = model.body("antenna").id
        antenna = [g for g in range(model.ngeom) if model.geom_bodyid[g] == antenna_body]
        self.sensors = SensorSynthesizer(model, antenna, feet, rng=rng)

    def read(self) -> SensorFrame:
        """The current sensor frame. It is built without :meth:`SensorFrame.checked`: the
        counts are integers clipped to 0..1023 by construction and the trial stops at the
        first non-finite state (see :mod:`sim.trial`), so the checks could not fail."""
        d = self.data
        fsr, cap = self.sensors.read(d)
        return SensorFrame(float(d.time), 2.0 * math.pi * d.time / self.period, d.qpos[self._qpos], fsr, cap)

    def write(self, targets: JointTargets) -> None:
        self.data.ctrl[self._ctrl] = targets.positions
