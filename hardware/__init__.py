"""hardware: drive the real robot with the controllers of :mod:`controller`.

Dynamixel servo bus (:mod:`hardware.bus`, on dynamixel-sdk), sensor board
(:mod:`hardware.board`), the robot configuration file (:mod:`hardware.config`), the
plant (:mod:`hardware.plant`), the fixed-rate loop with its safety layer
(:mod:`hardware.loop`, :mod:`hardware.safety`), trial logs in the simulator's formats
(:mod:`hardware.trial_log`), a protocol-level emulator (:mod:`hardware.emulator`) and the
hardware-in-the-loop mode that backs it with the MuJoCo simulation (:mod:`hardware.hil`).

Never imports pinocchio, casadi or mujoco; :mod:`hardware.hil` runs the simulation through :mod:`sim`. The names
below load on first use, so ``import hardware.cli`` stays light.
"""

from __future__ import annotations

from climbcap._lazy import lazy_namespace

_EXPORTS = {
    "errors": ("HardwareError", "ConfigError", "PortError", "BusError", "ServoError", "ModelMismatchError",
               "BoardError", "SafetyStop"),
    "config": ("RobotConfig", "load_config", "parse_config", "example_config_text"),
    "bus": ("ServoBus", "BusState"),
    "board": ("SensorBoard",),
    "plant": ("HardwarePlant",),
    "loop": ("LoopConfig", "LoopResult", "run_loop"),
    "trial_log": ("write_trial_log", "store_trial"),
}
__all__ = lazy_namespace(__name__, globals(), _EXPORTS)
