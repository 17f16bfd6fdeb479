"""One emulated X-series servo: its control table and the firmware rules the driver meets.

Rules modelled (ROBOTIS e-manual, X-series):

* EEPROM registers (address < 64) are writable only with Torque Enable = 0, else the
  write fails with an access error; read-only registers refuse writes the same way;
* Goal Position outside Min/Max Position Limit (48/52) is refused (data limit error)
  and counted in :attr:`VirtualServo.limit_violations`;
* a non-zero Hardware Error Status (70) sets the alert bit (0x80) of every status
  packet; a bit that is also set in Shutdown (63) switches the torque off, and torque
  cannot be enabled again until a REBOOT;
* Bus Watchdog (98, unit 20 ms): with torque on and a non-zero value, no instruction for
  that long makes the servo stop where it is (Goal Position := Present Position) and
  the register reads -1; goal writes then fail (access error) until 0 is written;
* REBOOT restores the RAM area (address >= 64) to its defaults (torque off, errors cleared).

Every change of Torque Enable is time-stamped in :attr:`VirtualServo.torque_log`
(``time.monotonic()``, value), so a test can tell when a servo went limp.
"""

from __future__ import annotations

import time

from ..control_table import ADDR, REGISTERS, TABLE_SIZE, ServoModel
from ..protocol import ERR_ACCESS, ERR_ALERT, ERR_DATA_LENGTH, ERR_DATA_LIMIT, ERR_DATA_RANGE

__all__ = ["VirtualServo"]

_EEPROM_END = 64
_WRITABLE = bytearray(TABLE_SIZE)
_SIGNED: dict[int, int] = {}
for _r in REGISTERS:
    if _r.writable:
        _WRITABLE[_r.address:_r.address + _r.size] = b"\x01" * _r.size
    if _r.signed:
        _SIGNED[_r.address] = _r.size

_GOAL = ADDR["goal_position"]
_TORQUE = ADDR["torque_enable"]
_WATCHDOG = ADDR["bus_watchdog"]


class VirtualServo:
    """A servo with ID ``dxl_id`` of ``model``; registers as a ``bytearray`` (``table``)."""

    def __init__(self, dxl_id: int, model: ServoModel, *, position: int = 2048):
        self.model = model
        self.table = bytearray(TABLE_SIZE)
        self._defaults()
        self.set("id", dxl_id)
        self.set("model_number", model.number)
        self.set("present_position", position)
        self.set("goal_position", position)
        self.torque_log: list[tuple[float, int]] = []
        self.limit_violations = 0
        self.goals_received = 0
        self.last_instruction = time.monotonic()
        self.reboots = 0
        self.latched = False     # a shutdown error keeps the torque off until a reboot

    def _defaults(self, ram_only: bool = False) -> None:
        for r in REGISTERS:
            if ram_only and r.address < _EEPROM_END:
                continue
            if r.name in ("model_number", "id"):
                continue
            self.table[r.address:r.address + r.size] = (r.default & ((1 << (8 * r.size)) - 1)).to_bytes(r.size, "little")

    # ------------------------------------------------------------ register access
    @property
    def dxl_id(self) -> int:
        return self.table[ADDR["id"]]

    def get(self, name: str) -> int:
        """A register's value (signed where the register is)."""
        r = next(r for r in REGISTERS if r.name == name)
        raw = int.from_bytes(self.table[r.address:r.address + r.size], "little")
        if r.signed and raw >> (8 * r.size - 1):
            raw -= 1 << (8 * r.size)
        return raw

    def set(self, name: str, value: int) -> None:
        """Set a register directly (the emulator's physics, fault injection); no rules."""
        r = next(r for r in REGISTERS if r.name == name)
        self.table[r.address:r.address + r.size] = (int(value) & ((1 << (8 * r.size)) - 1)).to_bytes(r.size, "little")
        if name == "torque_enable":
            self.torque_log.append((time.monotonic(), int(value)))

    @property
    def torque(self) -> bool:
        return bool(self.table[_TORQUE])

    @property
    def error_byte(self) -> int:
        """The alert bit for status packets (0x80 while Hardware Error Status != 0)."""
        return ERR_ALERT if self.table[ADDR["hardware_error_status"]] else 0

    def read(self, address: int, length: int) -> tuple[int, bytes]:
        """(error, data) of a READ."""
        if length == 0 or address + length > TABLE_SIZE:
            return ERR_DATA_RANGE, b""
        return 0, bytes(self.table[address:address + length])

    def write(self, address: int, data: bytes) -> int:
        """Apply a WRITE (or one servo's share of a SYNC_WRITE); the error number."""
        n = len(data)
        if n == 0:
            return ERR_DATA_LENGTH
        if address + n > TABLE_SIZE:
            return ERR_DATA_RANGE
        if not all(_WRITABLE[address:address + n]):
            return ERR_ACCESS
        if address < _EEPROM_END and self.torque:
            return ERR_ACCESS
        goal = address <= _GOAL < address + n
        if goal:
            if self.get("bus_watchdog") == -1:
                return ERR_ACCESS
            if _GOAL + 4 > address + n:
                return ERR_DATA_LENGTH
            off = _GOAL - address
            value = int.from_bytes(data[off:off + 4], "little", signed=True)
            if not self.get("min_position_limit") <= value <= self.get("max_position_limit"):
                self.limit_violations += 1
                return ERR_DATA_LIMIT
            self.goals_received += 1
        if address <= _TORQUE < address + n:
            value = data[_TORQUE - address]
            if value not in (0, 1):
                return ERR_DATA_RANGE
            if value and self.latched:
                return ERR_ACCESS
            if value != self.table[_TORQUE]:
                self.torque_log.append((time.monotonic(), value))
        if address <= _WATCHDOG < address + n and data[_WATCHDOG - address] not in range(0, 128):
            return ERR_DATA_RANGE
        self.table[address:address + n] = data
        return 0

    # ------------------------------------------------------------ firmware behaviour
    def touch(self, now: float) -> None:
        """An instruction reached this servo at ``now`` (monotonic s)."""
        self.last_instruction = now

    def check_watchdog(self, now: float) -> bool:
        """Trip the bus watchdog if it has expired; True when it tripped now."""
        wd = self.get("bus_watchdog")
        if wd > 0 and self.torque and now - self.last_instruction > 0.020 * wd:
            self.set("goal_position", self.get("present_position"))
            self.set("bus_watchdog", -1)
            return True
        return False

    def raise_hardware_error(self, bits: int) -> None:
        """Set Hardware Error Status bits; torque off if Shutdown has one of them."""
        status = self.table[ADDR["hardware_error_status"]] | bits
        self.set("hardware_error_status", status)
        if status & self.table[ADDR["shutdown"]]:
            self.latched = True
            if self.torque:
                self.set("torque_enable", 0)

    def reboot(self) -> None:
        self.reboots += 1
        position = self.get("present_position")
        was = self.torque
        self._defaults(ram_only=True)
        self.set("present_position", position)
        self.set("goal_position", position)
        self.latched = False
        if was:
            self.torque_log.append((time.monotonic(), 0))

    def torque_off_time(self) -> float | None:
        """When the torque last went from on to off (monotonic s), None if it is on."""
        if self.torque:
            return None
        for t, v in reversed(self.torque_log):
            if v == 0:
                return t
        return None
