"""The Dynamixel X-series control table (Protocol 2.0) and the servo models climbcap knows.

Addresses and sizes as in the ROBOTIS e-manual for the XL430-W250 / 2XL430-W250 (the
servo assumed for the paper's robot, see DESIGN.md section 4), which the other X-series
models listed in :data:`MODELS` share for every register used here. Address 126 is
Present Load (0.1 % of stall torque) on the 430 series without current sensing and
Present Current (mA, model-dependent unit) on the others: :class:`ServoModel` says which.

Every multi-byte register is little-endian; signed registers are two's complement
(dynamixel-sdk returns them unsigned: :func:`signed` converts).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Register", "REGISTERS", "ADDR", "ServoModel", "MODELS", "model_by_name", "model_by_number",
           "TICKS_PER_TURN", "OPERATING_MODE_POSITION", "HW_ERROR_BITS", "describe_hardware_error",
           "signed", "BAUD_RATES", "TABLE_SIZE"]

TICKS_PER_TURN = 4096
OPERATING_MODE_POSITION = 3
"""Operating Mode (11) value for position control (0..4095, the limits apply)."""


@dataclass(frozen=True)
class Register:
    """One control-table entry: ``address``, ``size`` bytes, ``writable``, ``eeprom``
    (writable only with torque off), ``signed``, factory ``default``."""

    name: str
    address: int
    size: int
    writable: bool = False
    eeprom: bool = False
    signed: bool = False
    default: int = 0


REGISTERS: tuple[Register, ...] = (
    Register("model_number", 0, 2, eeprom=True),
    Register("model_information", 2, 4, eeprom=True),
    Register("firmware_version", 6, 1, eeprom=True, default=46),
    Register("id", 7, 1, True, True, default=1),
    Register("baud_rate", 8, 1, True, True, default=1),
    Register("return_delay_time", 9, 1, True, True, default=250),
    Register("drive_mode", 10, 1, True, True),
    Register("operating_mode", 11, 1, True, True, default=3),
    Register("secondary_id", 12, 1, True, True, default=255),
    Register("protocol_type", 13, 1, True, True, default=2),
    Register("homing_offset", 20, 4, True, True, True),
    Register("moving_threshold", 24, 4, True, True, default=10),
    Register("temperature_limit", 31, 1, True, True, default=72),
    Register("max_voltage_limit", 32, 2, True, True, default=140),
    Register("min_voltage_limit", 34, 2, True, True, default=60),
    Register("pwm_limit", 36, 2, True, True, default=885),
    Register("velocity_limit", 44, 4, True, True, default=265),
    Register("max_position_limit", 48, 4, True, True, default=4095),
    Register("min_position_limit", 52, 4, True, True, default=0),
    Register("shutdown", 63, 1, True, True, default=0b110100),
    Register("torque_enable", 64, 1, True),
    Register("led", 65, 1, True),
    Register("status_return_level", 68, 1, True, default=2),
    Register("registered_instruction", 69, 1),
    Register("hardware_error_status", 70, 1),
    Register("velocity_i_gain", 76, 2, True, default=1000),
    Register("velocity_p_gain", 78, 2, True, default=100),
    Register("position_d_gain", 80, 2, True, default=4000),
    Register("position_i_gain", 82, 2, True),
    Register("position_p_gain", 84, 2, True, default=640),
    Register("bus_watchdog", 98, 1, True, signed=True),
    Register("goal_pwm", 100, 2, True, signed=True, default=885),
    Register("goal_velocity", 104, 4, True, signed=True),
    Register("profile_acceleration", 108, 4, True),
    Register("profile_velocity", 112, 4, True),
    Register("goal_position", 116, 4, True, signed=True),
    Register("realtime_tick", 120, 2),
    Register("moving", 122, 1),
    Register("moving_status", 123, 1),
    Register("present_pwm", 124, 2, signed=True),
    Register("present_load", 126, 2, signed=True),
    Register("present_velocity", 128, 4, signed=True),
    Register("present_position", 132, 4, signed=True),
    Register("velocity_trajectory", 136, 4, signed=True),
    Register("position_trajectory", 140, 4, signed=True),
    Register("present_input_voltage", 144, 2, default=111),
    Register("present_temperature", 146, 1, default=30),
)
ADDR = {r.name: r.address for r in REGISTERS}
"""Register name -> address."""
TABLE_SIZE = 147
"""Bytes of the control table a read may cover (0..146)."""

BAUD_RATES = {0: 9600, 1: 57600, 2: 115200, 3: 1_000_000, 4: 2_000_000, 5: 3_000_000,
              6: 4_000_000, 7: 4_500_000}
"""Baud Rate (8) register value -> bits per second."""

HW_ERROR_BITS = {0: "input voltage", 2: "overheating", 3: "motor encoder", 4: "electrical shock",
                 5: "overload"}
"""Hardware Error Status (70) bit -> meaning."""


def describe_hardware_error(status: int) -> str:
    """``"overload, overheating"`` for the set bits of a Hardware Error Status value."""
    names = [name for bit, name in HW_ERROR_BITS.items() if status & (1 << bit)]
    return ", ".join(names) if names else f"unknown (0x{status:02X})"


def signed(value: int, size: int) -> int:
    """Two's complement of an unsigned ``size``-byte value (the SDK returns unsigned)."""
    bits = 8 * size
    value &= (1 << bits) - 1
    return value - (1 << bits) if value >> (bits - 1) else value


@dataclass(frozen=True)
class ServoModel:
    """A Dynamixel model: its name, model number (register 0), whether address 126 is
    Present Load (``"load"``, 0.1 % of stall) or Present Current (``"current"``)."""

    name: str
    number: int
    effort: str = "load"
    stall_torque: float = 1.4
    """N m at the nominal voltage (for the emulator's load model)."""


MODELS: tuple[ServoModel, ...] = (
    ServoModel("XL430-W250", 1060, "load", 1.4),
    ServoModel("2XL430-W250", 1090, "load", 1.4),
    ServoModel("XM430-W350", 1020, "current", 4.1),
    ServoModel("XL330-M288", 1200, "current", 0.52),
    ServoModel("XC330-T288", 1220, "current", 0.92),
)


def model_by_name(name: str) -> ServoModel:
    for m in MODELS:
        if m.name.lower() == str(name).lower():
            return m
    raise KeyError(name)


def model_by_number(number: int) -> ServoModel | None:
    return next((m for m in MODELS if m.number == number), None)
