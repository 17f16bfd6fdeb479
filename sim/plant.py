"""The simulated robot as a :class:`controller.plant.Plant`: raw counts out, joint targets in."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from climbcap.design import RobotDesign
from controller.plant import JointLayout, JointTargets, SensorFrame

from .mjcf import TOUCH_PREFIX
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
        self._qpos_view, self._ctrl_view = data.qpos, data.ctrl   # MuJoCo keeps both in place
        feet = [model.geom(f"foot_{k}_{s}").id for k in range(1, design.n_segments + 1)
                for s in ("left", "right")]
        antenna_body = model.body("antenna").id
        antenna = [g for g in range(model.ngeom) if model.geom_bodyid[g] == antenna_body]
        self.sensors = SensorSynthesizer(model, antenna, feet, rng=rng, touch_adr=_touch_adr(model, design))

    def read(self) -> SensorFrame:
        """The current sensor frame. It is built without :meth:`SensorFrame.checked`: the
        counts are integers clipped to 0..1023 by construction and the trial stops at the
        first non-finite state (see :mod:`sim.trial`), so the checks could not fail."""
        d = self.data
        fsr, cap = self.sensors.read(d)
        t = float(d.time)
        return SensorFrame(t, 2.0 * math.pi * t / self.period, self._qpos_view[self._qpos], fsr, cap)

    def write(self, targets: JointTargets) -> None:
        self._ctrl_view[self._ctrl] = targets.positions


def _touch_adr(model: mujoco.MjModel, design: RobotDesign) -> int | None:
    """Address of the robot's touch sensors in ``sensordata`` (antenna, then the feet in
    order, consecutive: see :data:`sim.mjcf.TOUCH_PREFIX`), or None where the model lacks them."""
    names = [TOUCH_PREFIX + "antenna"] + [f"{TOUCH_PREFIX}foot_{k}_{s}" for k in range(1, design.n_segments + 1)
                                          for s in ("left", "right")]
    try:
        adr = [int(model.sensor_adr[model.sensor(n).id]) for n in names]
    except KeyError:
        return None
    return adr[0] if adr == list(range(adr[0], adr[0] + len(adr))) else None
