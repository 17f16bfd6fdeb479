"""An emulated Dynamixel bus: instruction packets in, status packets out, faults on demand.

:class:`VirtualBus` answers PING, READ, WRITE, SYNC_READ (one status packet per ID, in
the order asked), SYNC_WRITE (no reply), FAST_SYNC_READ (one packet from ID 0xFE holding
``ERR ID DATA CRC`` per servo; the emulator fills each non-final CRC with the CRC-16 of
the unstuffed bytes from INST to that servo's last data byte, which dynamixel-sdk does
not check) and REBOOT, with byte stuffing, CRC and the error byte as
:mod:`hardware.protocol` encodes them. A bad CRC in an instruction addressed to one
servo gets a status with the CRC error; other instructions get the instruction error.

It keeps no clock of its own: :meth:`handle` is called with each parsed packet and
returns the replies with the time they may be sent (return delay time, injected
delays, and, with ``baudrate``, the time the bytes take on the wire).
"""

from __future__ import annotations

import collections
import struct
import time
from dataclasses import dataclass, field

from ..control_table import ADDR
from ..protocol import (BROADCAST_ID, HEADER, ERR_CRC, ERR_DATA_LENGTH, ERR_INSTRUCTION, INST, STATUS, Packet,
                        ParseEvent, crc16, encode_packet, encode_status, stuff)
from .servo import VirtualServo

__all__ = ["BusFaults", "VirtualBus", "WireRecord"]


@dataclass
class BusFaults:
    """Faults the bus injects (change them at any time; the bus reads them per packet)."""

    corrupt_crc: bool = False
    """Every status packet goes out with its CRC bytes inverted."""
    drop_replies: int = 0
    """Drop the next N status packets; -1 drops every one."""
    reply_delay: float = 0.0
    """Extra seconds before every status packet (a slow bus, a stalled servo)."""
    silent_ids: set = field(default_factory=set)
    """IDs that never answer (a servo missing from the chain)."""
    next_reply_delay: float = 0.0
    """Extra seconds before the next status packet only (one reply that comes after the
    host gave up on it); the bus stays busy until it is sent."""
    stale_status: int = 0
    """For each of the next N instructions answered, the first servo to answer sends a
    status with no parameters first: the late reply to a WRITE that arrives while the
    host waits for the answer to its next instruction."""


@dataclass(frozen=True)
class WireRecord:
    """Bytes seen on the wire: ``direction`` "in" (host to servos) or "out"; ``time``
    monotonic s; ``packet`` parsed (None for a bad one)."""

    time: float
    direction: str
    data: bytes
    packet: Packet | None = None


class VirtualBus:
    """Servos by ID (see module docs). ``on_goal_sync_write(bus)`` is called after every
    SYNC_WRITE that includes Goal Position (the HIL mode steps the simulation there);
    ``before_read(bus, group)`` before every read is answered (to refresh present
    values), ``group`` True for SYNC_READ / FAST_SYNC_READ (once per control tick)."""

    def __init__(self, servos: list[VirtualServo], *, baudrate: int | None = None, wire_log: int = 4096):
        self.servos: dict[int, VirtualServo] = {s.dxl_id: s for s in servos}
        self.faults = BusFaults()
        self.baudrate = baudrate
        self.wire: collections.deque[WireRecord] = collections.deque(maxlen=wire_log)
        self.counts: collections.Counter = collections.Counter()
        self.on_goal_sync_write = None
        self.before_read = None
        self._wire_free = 0.0

    # ------------------------------------------------------------ helpers
    def _wire_time(self, nbytes: int) -> float:
        return nbytes * 10.0 / self.baudrate if self.baudrate else 0.0

    def _delay(self, ids) -> float:
        return sum(2e-6 * self.servos[i].table[ADDR["return_delay_time"]] for i in ids if i in self.servos)

    def _status(self, servo: VirtualServo, error: int, params: bytes = b"") -> bytes:
        return encode_status(servo.dxl_id, error | servo.error_byte, params)

    def _faulted(self, pkt: bytes) -> bytes | None:
        f = self.faults
        if f.drop_replies:
            if f.drop_replies > 0:
                f.drop_replies -= 1
            self.counts["dropped"] += 1
            return None
        if f.corrupt_crc:
            self.counts["corrupted"] += 1
            return pkt[:-2] + bytes([pkt[-2] ^ 0xFF, pkt[-1] ^ 0xFF])
        return pkt

    def tick_watchdogs(self, now: float | None = None) -> list[int]:
        """Trip expired bus watchdogs; the IDs that tripped."""
        now = time.monotonic() if now is None else now
        return [i for i, s in self.servos.items() if s.check_watchdog(now)]

    # ------------------------------------------------------------ packets
    def handle_event(self, event: ParseEvent, now: float | None = None) -> list[tuple[float, bytes]]:
        """Replies ``(send_at, bytes)`` to one parsed event (a packet or a bad packet)."""
        now = time.monotonic() if now is None else now
        if event.packet is None:
            self.wire.append(WireRecord(now, "in", event.bad, None))
            self.counts["bad_in"] += 1
            s = self.servos.get(event.dxl_id)
            if event.reason == "crc" and s is not None and event.dxl_id not in self.faults.silent_ids:
                return self._schedule(now, len(event.bad), [self._status(s, ERR_CRC)], [s.dxl_id])
            return []
        pkt = event.packet
        self.wire.append(WireRecord(now, "in", pkt.raw, pkt))
        self.counts[pkt.name] += 1
        targets = self.servos.values() if pkt.dxl_id == BROADCAST_ID else \
            [self.servos[pkt.dxl_id]] if pkt.dxl_id in self.servos else []
        for s in targets:
            s.touch(now)
        replies, ids = self._answer(pkt)
        if self.faults.stale_status and ids:
            self.faults.stale_status -= 1
            self.counts["stale"] += 1
            replies, ids = [self._status(self.servos[ids[0]], 0)] + replies, ids + ids
        return self._schedule(now, len(pkt.raw), replies, ids)

    def _schedule(self, now, in_len, replies, ids) -> list[tuple[float, bytes]]:
        """Send times: after the instruction's wire time, each reply after its servo's
        Return Delay Time (one packet for several servos waits for all their delays),
        the injected delay, and its own wire time; the bus is then busy until the last."""
        start = max(now, self._wire_free) + self._wire_time(in_len)
        out = []
        at = start + self.faults.reply_delay
        if replies and self.faults.next_reply_delay:
            at += self.faults.next_reply_delay
            self.faults.next_reply_delay = 0.0
        if len(replies) == 1 and len(ids) > 1:
            delays = [self._delay(ids)]
        else:
            delays = [self._delay([i]) for i in ids] + [0.0] * (len(replies) - len(ids))
        for r, delay in zip(replies, delays):
            at += delay
            r = self._faulted(r)
            if r is None:
                continue
            at += self._wire_time(len(r))
            out.append((at, r))
        self._wire_free = max(start, at)
        return out

    def record_out(self, data: bytes, when: float | None = None) -> None:
        self.wire.append(WireRecord(time.monotonic() if when is None else when, "out", data, None))

    def _answer(self, pkt: Packet) -> tuple[list[bytes], list[int]]:
        inst, p = pkt.inst, pkt.params
        silent = self.faults.silent_ids
        one = self.servos.get(pkt.dxl_id) if pkt.dxl_id not in silent else None
        if inst == INST["PING"]:
            if pkt.dxl_id == BROADCAST_ID:
                ids = [i for i in sorted(self.servos) if i not in silent]
            else:
                ids = [pkt.dxl_id] if one is not None else []
            out = []
            for i in ids:
                s = self.servos[i]
                out.append(self._status(s, 0, struct.pack("<HB", s.get("model_number"), s.get("firmware_version"))))
            return out, ids
        if inst == INST["READ"]:
            if one is None:
                return [], []
            if len(p) != 4:
                return [self._status(one, ERR_DATA_LENGTH)], [one.dxl_id]
            address, length = struct.unpack("<HH", p)
            if self.before_read is not None:
                self.before_read(self, False)
            err, data = one.read(address, length)
            return [self._status(one, err, data)], [one.dxl_id]
        if inst == INST["WRITE"]:
            if pkt.dxl_id == BROADCAST_ID:
                if len(p) > 2:
                    for s in self.servos.values():
                        s.write(p[0] | (p[1] << 8), p[2:])
                return [], []
            if one is None:
                return [], []
            if len(p) < 3:
                return [self._status(one, ERR_DATA_LENGTH)], [one.dxl_id]
            err = one.write(p[0] | (p[1] << 8), p[2:])
            return [self._status(one, err)], [one.dxl_id]
        if inst == INST["SYNC_WRITE"]:
            if len(p) < 4:
                return [], []
            address, length = struct.unpack("<HH", p[:4])
            chunk = 1 + length
            body = p[4:]
            goal = False
            for k in range(0, len(body) - chunk + 1, chunk):
                s = self.servos.get(body[k])
                if s is not None:
                    err = s.write(address, body[k + 1:k + chunk])
                    goal = goal or (address <= ADDR["goal_position"] < address + length and err == 0)
            if goal and self.on_goal_sync_write is not None:
                self.on_goal_sync_write(self)
            return [], []
        if inst in (INST["SYNC_READ"], INST["FAST_SYNC_READ"]):
            if len(p) < 5 or pkt.dxl_id != BROADCAST_ID:
                return [], []
            address, length = struct.unpack("<HH", p[:4])
            ids = list(p[4:])
            if self.before_read is not None:
                self.before_read(self, True)
            present = [i for i in ids if i in self.servos and i not in silent]
            if inst == INST["SYNC_READ"]:
                out = []
                for i in present:
                    err, data = self.servos[i].read(address, length)
                    out.append(self._status(self.servos[i], err, data))
                return out, present
            if not present:
                return [], []
            body = bytearray([STATUS])
            for n, i in enumerate(present):
                s = self.servos[i]
                err, data = s.read(address, length)
                if err:
                    data = bytes(length)
                body += bytes([(err | s.error_byte) & 0xFF, i]) + data
                if n < len(present) - 1:
                    c = crc16(bytes(body))
                    body += bytes([c & 0xFF, c >> 8])
            if len(present) != len(ids):
                # a servo missing from the chain: the first servo announced the full length,
                # the ones after the hole never get their turn, so the packet stays short
                full = 1 + len(ids) * (length + 4)
                head = HEADER + bytes([BROADCAST_ID, full & 0xFF, full >> 8])
                return [head + stuff(bytes(body))], present
            return [encode_packet(BROADCAST_ID, body[0], bytes(body[1:]))], present
        if inst == INST["REBOOT"]:
            if one is None:
                return [], []
            reply = self._status(one, 0)
            one.reboot()
            return [reply], [one.dxl_id]
        if one is None:
            return [], []
        return [self._status(one, ERR_INSTRUCTION)], [one.dxl_id]

