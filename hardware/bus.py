"""The servo bus driver, on dynamixel-sdk (Protocol 2.0): start-up, one SYNC_WRITE of goal
positions and one FAST_SYNC_READ (or SYNC_READ) of present load/current, velocity and
position per control tick, torque off.

dynamixel-sdk is used as it is (``PortHandler``, ``Protocol2PacketHandler``,
``GroupSyncWrite``, ``GroupSyncRead``), with these fixes for its known pitfalls, each
applied here and nowhere else:

* **busy polling**: the SDK reads the port in a loop with ``timeout=0``, spinning a core
  while it waits for a reply; :class:`QuietPortHandler` (a ``PortHandler`` subclass)
  waits in ``select`` for at most :data:`POLL_S` when no byte is there;
* **timeouts**: the SDK's module global ``port_handler.LATENCY_TIMER`` (16 ms) sets every
  reply timeout (``2 x LATENCY_TIMER + 2 ms`` + wire time); it is set from
  ``[bus] latency_timer_ms`` when the port opens;
* **port left busy**: an exception between the SDK's send and receive leaves
  ``port.is_using`` set and every later call fails with COMM_PORT_BUSY; every call here
  clears it afterwards;
* **errors dropped by group reads**: ``GroupSyncRead.rxPacket`` discards each servo's
  error byte, so a hardware-error alert would go unseen; the group packet is sent by
  the SDK and the replies are received with the SDK's ``readRx`` / ``rxPacket``
  here, keeping the error bytes;
* **FAST_SYNC_READ and stuffing**: the SDK does not remove byte stuffing from a fast
  sync read reply (``rxPacket(port, True)`` skips ``removeStuffing``), so data holding
  ``FF FF FD`` (e.g. load -1 then velocity -3) shifts every later servo; the reply is
  unstuffed here with the SDK's own ``removeStuffing`` before it is split;
* **instruction stuffing lost**: ``Protocol2PacketHandler.addStuffing`` builds the
  stuffed packet in a new list when stuffing is needed, but ``txPacket`` ignores its
  return value, so an instruction whose parameters hold ``FF FF FD`` goes out unstuffed
  (its length and CRC computed without the stuffing byte); :func:`packet_handler`
  returns a subclass whose ``addStuffing`` works in place;
* **late replies taken for answers**: the SDK matches a status packet to its instruction
  by ID alone, so a reply that comes after the host gave up on it answers the next
  instruction to that servo: a WRITE's status read as a 1-byte value (its CRC), a
  failure inside the SDK for a longer one, and, once a retry has taken the late reply,
  every later answer one behind. Single-servo transactions here check the reply's
  length against the instruction (a wrong one is retried like a corrupt one), and a
  transaction that needed a retry waits out its other try's reply before returning;
* **unsigned values**: the SDK returns registers unsigned; signed ones are converted.

All bus I/O happens on the calling thread (the real-time loop's); the class is not
thread-safe. Positions are raw ticks here; :mod:`hardware.plant` converts to radians.
"""

from __future__ import annotations

import select
import struct
import termios
import time
from dataclasses import dataclass, field

import numpy as np

from .config import RobotConfig
from .control_table import (ADDR, OPERATING_MODE_POSITION, describe_hardware_error, model_by_number, signed)
from .errors import BusError, ModelMismatchError, PortError, ServoError
from .protocol import INST

__all__ = ["ServoBus", "BusState", "PingResult", "StartupReport", "QuietPortHandler", "packet_handler", "POLL_S",
           "READ_ADDRESS", "READ_LENGTH", "TRANSACTION_SLACK_S", "WATCHDOG_CHECK_FRACTION", "wire_time"]

POLL_S = 0.0005
"""Longest wait in ``select`` per SDK read poll, s."""
READ_ADDRESS = ADDR["present_load"]
"""Start of the per-tick read: Present Load/Current (2 B), Velocity (4 B), Position (4 B)."""
READ_LENGTH = 10
WATCHDOG_CHECK_FRACTION = 0.5
"""A gap between the host's packets of at least this fraction of the armed Bus Watchdog
makes the next per-tick read also read every servo's Bus Watchdog register (a tripped
one reads -1). The registers decide, not the host's clock, whose pace may differ from
the servos'; a healthy loop has no such gap and never pays for the read."""
_RX_TIMEOUT, _RX_CORRUPT = -3001, -3002        # dynamixel_sdk.COMM_RX_TIMEOUT / COMM_RX_CORRUPT
_RX_MISFIT = -3901
"""A status packet with the wrong number of parameters for the instruction (this module's
result code, not the SDK's)."""
_RETRIED = (_RX_TIMEOUT, _RX_CORRUPT, _RX_MISFIT)
_PING, _READ, _WRITE, _REBOOT = (INST[name] for name in ("PING", "READ", "WRITE", "REBOOT"))


TRANSACTION_SLACK_S = 0.020
"""s: how much longer than the SDK's reply timeout (``2 x LATENCY_TIMER + 2 ms`` + wire
time) a single-servo transaction (start-up, check, torque-off confirmation) waits. Those
are not on the control loop's clock; a host busy for a moment (start-up on a loaded
machine) should not fail start-up. The per-tick group read keeps the SDK's timeout."""

_DRAIN_S = 0.005
"""s: waited before a retried single-servo transaction, beyond twice the latency timer,
for a late reply to the failed try to arrive and be dropped."""


def wire_time(nbytes: int, baudrate: int) -> float:
    """Seconds ``nbytes`` take on a UART at ``baudrate`` (8N1: 10 bits per byte)."""
    return nbytes * 10.0 / baudrate


def _sdk():
    import dynamixel_sdk
    return dynamixel_sdk


def _port_handler_class():
    sdk = _sdk()

    class QuietPortHandler(sdk.PortHandler):
        """``PortHandler`` that sleeps in ``select`` instead of spinning while it waits for
        bytes, and counts the bytes it sends and receives (``tx_bytes``, ``rx_bytes``)."""

        tx_bytes = 0
        rx_bytes = 0
        slack_ms = 0.0
        """Added to every reply timeout while set (single-servo transactions)."""

        def setPacketTimeout(self, packet_length):
            super().setPacketTimeout(packet_length)
            self.packet_timeout += self.slack_ms

        def readPort(self, length):
            data = self.ser.read(length)
            if not data:
                select.select([self.ser.fd], [], [], POLL_S)
                data = self.ser.read(length)
            self.rx_bytes += len(data)
            return data

        def writePort(self, packet):
            n = self.ser.write(bytes(packet))
            self.tx_bytes += n or 0
            return n

    return QuietPortHandler


def packet_handler():
    """A Protocol 2.0 packet handler (dynamixel-sdk's, with ``addStuffing`` in place)."""
    sdk = _sdk()

    class PacketHandler2(sdk.Protocol2PacketHandler):
        def addStuffing(self, packet):
            stuffed = super().addStuffing(list(packet))
            packet[:] = stuffed        # txPacket ignores the return value
            return packet

    return PacketHandler2()


def QuietPortHandler(port: str):
    """A :class:`dynamixel_sdk.PortHandler` subclass instance (see module docs)."""
    return _port_handler_class()(port)


@dataclass(frozen=True)
class PingResult:
    joint: str
    dxl_id: int
    ok: bool
    model_number: int = 0
    firmware: int = 0
    message: str = ""


@dataclass
class StartupReport:
    """What :meth:`ServoBus.startup` found and set: ``pings``, ``voltages`` (V by ID),
    ``changed`` (EEPROM registers written, ``(id, name, old, new)``), ``positions`` (ticks)."""

    pings: list[PingResult] = field(default_factory=list)
    voltages: dict[int, float] = field(default_factory=dict)
    changed: list[tuple[int, str, int, int]] = field(default_factory=list)
    positions: dict[int, int] = field(default_factory=dict)
    seconds: float = 0.0


@dataclass(frozen=True)
class BusState:
    """One per-tick read, in joint order: ``ok`` (every servo answered), ``position``,
    ``velocity``, ``effort`` (raw signed, int64 arrays; stale where a read failed),
    ``alerts`` (IDs whose status had the hardware-error bit), ``result`` (the SDK's
    communication result text when not ok), ``seconds`` spent on the bus; after a long
    gap in the host's packets, ``tripped`` (IDs whose Bus Watchdog reads -1: stopped,
    refusing goals) and ``silence`` (that gap, s; 0 when the watchdog was not read)."""

    ok: bool
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    alerts: tuple[int, ...] = ()
    result: str = ""
    seconds: float = 0.0
    tripped: tuple[int, ...] = ()
    silence: float = 0.0


class ServoBus:
    """The servos of ``config`` on serial ``port`` (see module docs)."""

    def __init__(self, config: RobotConfig, port: str):
        self.config = config
        self.port_name = port
        self.ids = list(config.ids)
        self._names = {j.id: j.name for j in config.joints}
        self.port = None
        self.ph = None
        self._writer = None
        self._reader = None
        self._goal_bytes = [b""] * len(self.ids)
        n = len(self.ids)
        self._position = np.zeros(n, np.int64)
        self._velocity = np.zeros(n, np.int64)
        self._effort = np.zeros(n, np.int64)
        self._order = None
        arrays = config.arrays()
        self._tick_min, self._tick_max = arrays["tick_min"], arrays["tick_max"]
        self.torque_enabled = False
        self.attempts = 3
        """Tries of a single-servo transaction (start-up, check) on a timeout or corrupt reply;
        the per-tick group read is never retried (the safety layer handles its failures)."""
        self.reads = 0
        self.failed_reads = 0
        self._watchdog_s = 0.0                  # the armed Bus Watchdog, s (0: off)
        self._last_sent: float | None = None    # time.monotonic() of the last group packet
        self._silence = 0.0                     # longest gap between them since the watchdog was read
        self.watchdog_reads = 0
        """Bus Watchdog checks made after a long gap (see :data:`WATCHDOG_CHECK_FRACTION`)."""

    # ------------------------------------------------------------ port
    def open(self) -> "ServoBus":
        import os

        sdk = _sdk()
        import dynamixel_sdk.port_handler as ph_module
        ph_module.LATENCY_TIMER = self.config.bus.latency_timer_ms
        if not os.path.exists(self.port_name):
            raise PortError(self.port_name, "no such serial port; is the USB adapter plugged in? "
                            "(list ports with: ls /dev/ttyUSB* /dev/ttyACM* /dev/serial/by-id/)")
        self.port = QuietPortHandler(self.port_name)
        self.port.baudrate = self.config.bus.baudrate
        try:
            ok = self.port.openPort()
        except Exception as exc:   # noqa: BLE001 - pyserial raises SerialException/OSError/ValueError
            raise PortError(self.port_name, f"cannot open the servo bus: {exc}; check the path and "
                            f"permissions (sudo usermod -aG dialout $USER)") from None
        if not ok:
            raise PortError(self.port_name, f"cannot set {self.config.bus.baudrate} baud")
        self.ph = packet_handler()
        self._writer = sdk.GroupSyncWrite(self.port, self.ph, ADDR["goal_position"], 4)
        self._reader = sdk.GroupSyncRead(self.port, self.ph, READ_ADDRESS, READ_LENGTH)
        self._watchdog_reader = sdk.GroupSyncRead(self.port, self.ph, ADDR["bus_watchdog"], 1)
        for i in self.ids:
            self._writer.addParam(i, [0, 0, 0, 0])
            self._reader.addParam(i)
            self._watchdog_reader.addParam(i)
        return self

    def close(self) -> None:
        if self.port is not None and self.port.is_open:
            try:
                self.port.closePort()
            except Exception:   # noqa: BLE001 - closing a dead port
                pass

    def __enter__(self):
        return self.open()

    def __exit__(self, *exc):
        self.close()

    def _call(self, fn, *args):
        """An SDK call with the port-busy flag cleared afterwards and pyserial's
        exceptions (unplugged adapter) as :class:`PortError`."""
        try:
            return fn(*args)
        except (OSError, ValueError, TypeError, termios.error) as exc:   # SerialException is an OSError
            raise PortError(self.port_name, f"servo bus port failed ({exc}); adapter unplugged?") from None
        finally:
            self.port.is_using = False

    def _result(self, result: int) -> str:
        if result == _RX_MISFIT:
            return "status packet of the wrong length for the instruction (a late reply to an earlier one?)"
        return self.ph.getTxRxResult(result).replace("[TxRxResult] ", "")

    def joint(self, dxl_id: int) -> str:
        return self._names.get(dxl_id, "?")

    # ------------------------------------------------------------ single-servo access
    def _transaction(self, dxl_id: int, instruction: int, params: bytes, reply_params: int):
        """One instruction to one servo and its status packet, through the SDK's
        ``txRxPacket``: ``(reply parameters, result, error byte)``, the result
        :data:`_RX_MISFIT` when the status does not hold ``reply_params`` bytes."""
        n = len(params)
        tx = [0] * (10 + n)             # header (4), ID, LENGTH (2), INST, params, CRC (2)
        tx[4], tx[5], tx[6], tx[7] = dxl_id, (n + 3) & 0xFF, (n + 3) >> 8, instruction
        tx[8:8 + n] = params
        self.port.slack_ms = 1000.0 * TRANSACTION_SLACK_S
        try:
            rx, result, error = self._call(self.ph.txRxPacket, self.port, tx)
        finally:
            self.port.slack_ms = 0.0
        if result != 0:
            return b"", result, error
        if rx[5] | (rx[6] << 8) != reply_params + 4:    # LENGTH: INST, ERR, params, CRC (2)
            return b"", _RX_MISFIT, error
        return bytes(rx[9:9 + reply_params]), result, error

    def _retry(self, instruction: int, dxl_id: int, params: bytes = b"", reply_params: int = 0):
        """:meth:`_transaction`, tried up to :attr:`attempts` times while the reply times
        out, is corrupt or has the wrong length (a noisy cable, a busy host, a late reply);
        other results return at once. After a retry the other tries' replies are waited
        out: the one taken may have been an earlier try's."""
        for attempt in range(self.attempts):
            if attempt:
                self.drain()
            out = self._transaction(dxl_id, instruction, params, reply_params)
            if out[1] not in _RETRIED:
                if attempt:
                    self.drain()
                return out
        return out

    def drain(self) -> None:
        """Wait out a late reply to a failed transaction, then drop what came in. The SDK
        clears the input before it sends, but a reply that lands after that would answer
        the next transaction: a write's status read as a READ's data (same ID, the SDK
        checks no length), or the last tick's positions as this tick's."""
        time.sleep(_DRAIN_S + 2e-3 * self.config.bus.latency_timer_ms)
        self._call(self.port.clearPort)

    def ping(self, dxl_id: int) -> PingResult:
        data, result, error = self._retry(_PING, dxl_id, reply_params=3)
        if result != 0:
            return PingResult(self.joint(dxl_id), dxl_id, False, message=self._result(result))
        return PingResult(self.joint(dxl_id), dxl_id, True, data[0] | (data[1] << 8), data[2])

    def read(self, dxl_id: int, name: str, size: int) -> int:
        """One register by name (signed where it is), raising :class:`ServoError`."""
        data, result, error = self._retry(_READ, dxl_id, struct.pack("<HH", ADDR[name], size), size)
        if result != 0:
            raise ServoError(self.joint(dxl_id), dxl_id, f"reading {name} failed: {self._result(result)}")
        from .control_table import REGISTERS
        reg = next(r for r in REGISTERS if r.name == name)
        value = int.from_bytes(data, "little")
        return signed(value, size) if reg.signed else value

    def _write_register(self, dxl_id: int, name: str, size: int, value: int):
        """WRITE ``value`` (``size`` bytes, two's complement) to ``name``: ``(result, error)``."""
        raw = (int(value) & ((1 << (8 * size)) - 1)).to_bytes(size, "little")
        _, result, error = self._retry(_WRITE, dxl_id, struct.pack("<H", ADDR[name]) + raw)
        return result, error

    def write(self, dxl_id: int, name: str, size: int, value: int, *, check: bool = True) -> int:
        """Write one register and wait for the status; returns its error byte."""
        result, error = self._write_register(dxl_id, name, size, value)
        if check and result != 0:
            raise ServoError(self.joint(dxl_id), dxl_id, f"writing {name} = {value} failed: {self._result(result)}")
        if check and error & 0x7F:
            raise ServoError(self.joint(dxl_id), dxl_id, f"writing {name} = {value} refused: "
                             f"{self.ph.getRxPacketError(error & 0x7F).replace('[RxPacketError] ', '')}")
        return error

    def reboot(self, dxl_id: int) -> None:
        _, result, error = self._transaction(dxl_id, _REBOOT, b"", 0)       # never retried
        if result != 0:
            raise ServoError(self.joint(dxl_id), dxl_id, f"REBOOT failed: {self._result(result)}")

    def hardware_error(self, dxl_id: int) -> int:
        return self.read(dxl_id, "hardware_error_status", 1)

    # ------------------------------------------------------------ start-up
    def check(self) -> StartupReport:
        """Ping every configured ID and compare model numbers; read input voltages.
        Raises :class:`ServoError` / :class:`ModelMismatchError` on the first problem."""
        report = StartupReport()
        t0 = time.perf_counter()
        for j in self.config.joints:
            report.pings.append(self.ping(j.id))
        answered = sum(p.ok for p in report.pings)
        of = f"{answered} of {len(report.pings)} configured IDs answered"
        for j, p in zip(self.config.joints, report.pings):
            if not p.ok:
                raise ServoError(j.name, j.id, f"no reply to PING ({p.message}); {of}; check this ID in the "
                                 f"configuration, the wiring and the baud rate ({self.config.bus.baudrate})")
            if p.model_number != j.model.number:
                found = model_by_number(p.model_number)
                raise ModelMismatchError(j.name, j.id, f"is model {p.model_number}"
                                         f"{f' ({found.name})' if found else ''}, the configuration says "
                                         f"{j.model.name} ({j.model.number}); fix joints.{j.name}.model or the ID")
        for j in self.config.joints:
            report.voltages[j.id] = 0.1 * self.read(j.id, "present_input_voltage", 2)
        report.seconds = time.perf_counter() - t0
        return report

    def startup(self) -> StartupReport:
        """The start-up sequence (docs/hardware.md): ping and check every model; torque
        off; refuse a servo with a hardware error; set Return Delay Time, Operating Mode
        (position) and the position limits where they differ (EEPROM writes only when
        needed); goal := present position; torque on. The Bus Watchdog is armed by
        :meth:`arm_watchdog` when the loop starts."""
        t0 = time.perf_counter()
        report = self.check()
        b = self.config.bus
        self._watchdog_s = 0.0
        for j in self.config.joints:
            self.write(j.id, "torque_enable", 1, 0)
            self.write(j.id, "bus_watchdog", 1, 0)          # clears a tripped watchdog (-1)
            err = self.hardware_error(j.id)
            if err:
                raise ServoError(j.name, j.id, f"reports a hardware error ({describe_hardware_error(err)}); "
                                 f"remove the cause, then reboot it (power-cycle or `climbcap hw check --reboot`)")
            wanted = (("return_delay_time", 1, b.return_delay_us // 2),
                      ("operating_mode", 1, OPERATING_MODE_POSITION),
                      ("max_position_limit", 4, j.tick_max),
                      ("min_position_limit", 4, j.tick_min))
            for name, size, value in wanted:
                old = self.read(j.id, name, size)
                if old != value:
                    self.write(j.id, name, size, value)
                    report.changed.append((j.id, name, old, value))
        state = self.read_state()
        if not state.ok:
            raise BusError(f"start-up read of present positions failed: {state.result}")
        for k, j in enumerate(self.config.joints):
            pos = int(state.position[k])
            report.positions[j.id] = pos
            if not j.tick_min <= pos <= j.tick_max:
                raise ServoError(j.name, j.id, f"is at {pos} ticks, outside its limits {j.tick_min}..{j.tick_max}; "
                                 f"move it inside by hand with the torque off, or check its zero")
        self.write_goals(state.position)
        for j in self.config.joints:
            self.write(j.id, "torque_enable", 1, 1)
        self.torque_enabled = True
        report.seconds = time.perf_counter() - t0
        return report

    def arm_watchdog(self) -> None:
        """Switch every servo's Bus Watchdog on (``[bus] bus_watchdog_ms``; 0 leaves it
        off): one SYNC_WRITE, so that every servo's watchdog starts at once, confirmed by
        one SYNC_READ. The loop calls this just before its first tick: from then on a
        silence of that long stops the servos where they are, and the next read after a
        gap of :data:`WATCHDOG_CHECK_FRACTION` of it reads the register to find out.
        Raises :class:`BusError` / :class:`ServoError` when it cannot be confirmed."""
        ms = self.config.bus.bus_watchdog_ms
        if not ms:
            return
        value = max(1, round(ms / 20))
        for attempt in range(self.attempts):
            if attempt:
                self.drain()
            if self._sync_write_byte("bus_watchdog", value) != 0:
                continue
            found = self._watchdog_values()
            if found is not None:
                break
        else:
            raise BusError(f"arming the Bus Watchdog ({ms} ms) failed: no complete SYNC_READ reply in "
                           f"{self.attempts} tries")
        wrong = [i for i in self.ids if found[i] != value]
        if wrong:
            raise ServoError(self.joint(wrong[0]), wrong[0], f"Bus Watchdog reads {found[wrong[0]]} after "
                             f"arming it to {value} (x 20 ms)")
        self._watchdog_s, self._silence = 0.020 * value, 0.0

    def _sync_write_byte(self, name: str, value: int) -> int:
        """One SYNC_WRITE of the 1-byte register ``name`` := ``value`` on every servo (no
        reply); the SDK's result."""
        w = _sdk().GroupSyncWrite(self.port, self.ph, ADDR[name], 1)
        for i in self.ids:
            w.addParam(i, [value])
        self._sending()
        return self._call(w.txPacket)

    def _sending(self) -> None:
        """A packet to every servo goes out now: the gap since the last one is noted."""
        now = time.monotonic()
        if self._last_sent is not None and now - self._last_sent > self._silence:
            self._silence = now - self._last_sent
        self._last_sent = now

    def _watchdog_values(self) -> dict[int, int] | None:
        """Every servo's Bus Watchdog register (one SYNC_READ of address 98; -1: tripped);
        None when the read failed."""
        g = self._watchdog_reader
        self._sending()
        if self._call(g.txRxPacket) != 0:
            return None
        address = ADDR["bus_watchdog"]
        return {i: signed(g.getData(i, address, 1), 1) for i in self.ids}

    def tripped_watchdogs(self) -> tuple[int, ...] | None:
        """IDs whose Bus Watchdog reads -1; None when the read failed."""
        self.watchdog_reads += 1
        found = self._watchdog_values()
        return None if found is None else tuple(i for i in self.ids if found[i] == -1)

    # ------------------------------------------------------------ per tick
    def write_goals(self, ticks: np.ndarray) -> None:
        """One SYNC_WRITE of Goal Position (ticks, joint order), clamped to every joint's
        tick limits here, at the last step before the wire."""
        w = self._writer
        ticks = np.clip(np.asarray(ticks, np.int64), self._tick_min, self._tick_max)
        for dxl_id, t in zip(self.ids, ticks.tolist()):
            v = int(t) & 0xFFFFFFFF
            w.changeParam(dxl_id, [v & 0xFF, (v >> 8) & 0xFF, (v >> 16) & 0xFF, v >> 24])
        self._sending()
        result = self._call(w.txPacket)
        if result != 0:
            raise BusError(f"SYNC_WRITE of goal positions failed: {self._result(result)}")

    def read_state(self) -> BusState:
        """One FAST_SYNC_READ (or SYNC_READ) of load/current, velocity, position; after a
        gap in the host's packets long enough to have tripped the Bus Watchdog, also the
        watchdog registers (``tripped``, ``silence``)."""
        t0 = time.perf_counter()
        self.reads += 1
        self._sending()
        if self.config.bus.fast_sync_read:
            ok, result, alerts = self._fast_sync_read()
        else:
            ok, result, alerts = self._sync_read()
        tripped, silence = (), 0.0
        if not ok:
            self.failed_reads += 1
        elif self._watchdog_s and self._silence >= WATCHDOG_CHECK_FRACTION * self._watchdog_s:
            found = self.tripped_watchdogs()
            if found is not None:        # else the next read tries again
                tripped, silence, self._silence = found, self._silence, 0.0
        return BusState(ok, self._position.copy(), self._velocity.copy(), self._effort.copy(),
                        tuple(alerts), result, time.perf_counter() - t0, tripped, silence)

    def _store(self, rows: np.ndarray) -> None:
        # rows: (n, 10) uint8 in joint order: load (2), velocity (4), position (4)
        self._effort[:] = rows[:, 0:2].copy().view("<i2")[:, 0]
        self._velocity[:] = rows[:, 2:6].copy().view("<i4")[:, 0]
        self._position[:] = rows[:, 6:10].copy().view("<i4")[:, 0]

    def _fast_sync_read(self):
        sdk = _sdk()
        g, n = self._reader, len(self.ids)
        result = self._call(g.fastSyncReadTxPacket)
        if result != 0:
            return False, f"FAST_SYNC_READ send failed: {self._result(result)}", []
        rx, result = self._call(self.ph.rxPacket, self.port, True)
        if result != 0:
            return False, f"FAST_SYNC_READ: {self._result(result)}", []
        if rx[4] != sdk.BROADCAST_ID:
            return False, "FAST_SYNC_READ: reply not from the broadcast ID", []
        rx = self.ph.removeStuffing(rx)       # the SDK skips this for fast sync read
        stride = READ_LENGTH + 4
        body = bytes(rx[8:8 + stride * n])
        if len(body) != stride * n:
            return False, "FAST_SYNC_READ: reply too short", []
        arr = np.frombuffer(body, np.uint8).reshape(n, stride)
        if self._order is None:
            self._order = np.array(self.ids, np.uint8)
        if not np.array_equal(arr[:, 1], self._order):
            return False, "FAST_SYNC_READ: servo IDs out of order in the reply", []
        self._store(arr[:, 2:2 + READ_LENGTH])
        alerts = [int(i) for i, e in zip(arr[:, 1], arr[:, 0]) if e & 0x80]
        return True, "", alerts

    def _sync_read(self):
        g = self._reader
        result = self._call(g.txPacket)
        if result != 0:
            return False, f"SYNC_READ send failed: {self._result(result)}", []
        rows = np.zeros((len(self.ids), READ_LENGTH), np.uint8)
        alerts = []
        for k, dxl_id in enumerate(self.ids):
            data, result, error = self._call(self.ph.readRx, self.port, dxl_id, READ_LENGTH)
            if result != 0:
                return False, f"SYNC_READ: ID {dxl_id} ({self.joint(dxl_id)}): {self._result(result)}", []
            if len(data) != READ_LENGTH:
                return False, f"SYNC_READ: ID {dxl_id} ({self.joint(dxl_id)}): {self._result(_RX_MISFIT)}", []
            rows[k] = data
            if error & 0x80:
                alerts.append(dxl_id)
        self._store(rows)
        return True, "", alerts

    # ------------------------------------------------------------ safety
    def torque_off_all(self) -> tuple[bool, str]:
        """Torque off every servo: one SYNC_WRITE (needs no reply, so it works while
        replies are lost or corrupt), then a WRITE per servo to confirm, tried up to
        :attr:`attempts` times (a reply lost to a busy host or a noisy cable is not a
        servo left on). Returns (confirmed for every servo, message). Never raises."""
        if self.port is None:
            return False, "port not open"
        sent = False
        try:
            sent = self._sync_write_byte("torque_enable", 0) == 0
        except Exception:   # noqa: BLE001 - a dead port: nothing more can be sent
            sent = False
        if not sent:
            return False, "could not send torque off (port failed)"
        self.torque_enabled = False
        self._watchdog_s = 0.0            # a servo without torque does not trip it
        unconfirmed = []
        for i in self.ids:
            try:
                result, error = self._write_register(i, "torque_enable", 1, 0)
            except Exception:   # noqa: BLE001
                result = -1
            if result != 0:
                unconfirmed.append(i)
        if unconfirmed:
            return False, (f"torque off sent to all {len(self.ids)} servos; {len(unconfirmed)} did not confirm "
                           f"(IDs {', '.join(map(str, unconfirmed[:8]))}{', ...' if len(unconfirmed) > 8 else ''})")
        return True, f"torque off on all {len(self.ids)} servos (confirmed)"

    def hold(self) -> None:
        """Goal := last present position (one SYNC_WRITE)."""
        self.write_goals(self._position)

    @property
    def last_position(self) -> np.ndarray:
        return self._position.copy()
