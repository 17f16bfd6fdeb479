"""Errors of the hardware layer. Each is a :class:`climbcap.errors.ClimbcapError`, so the
``climbcap`` command prints it as one line (``climbcap: error: ...``) and exits 2; every
message says what to do about it."""

from __future__ import annotations

from climbcap.errors import ClimbcapError

__all__ = ["HardwareError", "ConfigError", "PortError", "BusError", "ServoError", "ModelMismatchError",
           "BoardError", "SafetyStop"]


class HardwareError(ClimbcapError, RuntimeError):
    """Base class of the hardware layer's errors."""


class ConfigError(HardwareError, ValueError):
    """A robot configuration file is missing or malformed; ``path`` and ``field`` say where."""

    def __init__(self, path: object, message: str, field: str | None = None):
        self.path = path
        self.field = field
        where = f"{path}: {field}" if field else f"{path}:"
        super().__init__(f"{where} {message}" if field else f"{where} {message}")


class PortError(HardwareError):
    """A serial port cannot be opened or stopped working (unplugged adapter)."""

    def __init__(self, port: str, message: str):
        self.port = port
        super().__init__(f"{port}: {message}")


class BusError(HardwareError):
    """The servo bus did not answer as expected (timeouts, corrupt packets)."""


class ServoError(BusError):
    """One servo misbehaves: no reply, a hardware error, an overload. ``joint`` and
    ``dxl_id`` name it."""

    def __init__(self, joint: str, dxl_id: int, message: str):
        self.joint = joint
        self.dxl_id = dxl_id
        super().__init__(f"servo ID {dxl_id} ({joint}): {message}")


class ModelMismatchError(ServoError):
    """A servo's model number is not the one the configuration names."""


class BoardError(HardwareError):
    """The sensor board stream is missing or unusable."""


class SafetyStop(HardwareError):
    """A trial ended in a safe state (watchdog, servo error, signal, exception); the
    message says why and what state the servos were left in."""

    def __init__(self, message: str, *, reason: str, torque_off: bool | None, result=None):
        self.reason = reason
        self.torque_off = torque_off
        self.result = result
        super().__init__(message)
