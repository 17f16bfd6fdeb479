"""A protocol-level emulator of the robot's electronics: a Dynamixel Protocol 2.0 bus
(:mod:`.bus`, :mod:`.servo`) and the sensor board (:mod:`.board`) on pseudo-terminals
(:mod:`.server`), with fault injection. :mod:`hardware.hil` backs it with MuJoCo."""

from .board import BoardFaults, VirtualBoard
from .bus import BusFaults, VirtualBus, WireRecord
from .physics import KinematicPhysics
from .server import Emulator
from .servo import VirtualServo

__all__ = ["Emulator", "VirtualBus", "VirtualServo", "VirtualBoard", "BusFaults", "BoardFaults", "WireRecord",
           "KinematicPhysics"]
