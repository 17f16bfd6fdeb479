"""Dynamixel Protocol 2.0 packets: an implementation independent of dynamixel-sdk.

The emulator (:mod:`hardware.emulator`) and the wire-byte tests use this module; the
driver (:mod:`hardware.bus`) uses dynamixel-sdk. Because the two are written separately
(own CRC table, built here from the polynomial; own stuffing; own parser), a test that
has the driver talk to the emulator checks the SDK against the protocol, not against
itself.

Packet layout (ROBOTIS e-manual, "Protocol 2.0")::

    FF FF FD 00 | ID | LEN_L LEN_H | INST | PARAMS ... | CRC_L CRC_H

* ``LEN`` counts INST, the (stuffed) parameters and the two CRC bytes;
* a status packet has INST = 0x55 and its first parameter is the ERROR byte;
* byte stuffing: wherever ``FF FF FD`` occurs in INST + PARAMS, an extra ``FD`` follows
  it (``FF FF FD FD``), so the header never appears inside a packet;
* CRC-16, polynomial 0x8005 (x^16 + x^15 + x^2 + 1), initial value 0, no reflection, no
  final XOR, over every byte from the first header byte to the last parameter, *after*
  stuffing; sent low byte first.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = [
    "HEADER", "BROADCAST_ID", "MAX_ID", "INST", "INSTRUCTION_NAMES", "STATUS",
    "ERR_RESULT_FAIL", "ERR_INSTRUCTION", "ERR_CRC", "ERR_DATA_RANGE", "ERR_DATA_LENGTH",
    "ERR_DATA_LIMIT", "ERR_ACCESS", "ERR_ALERT",
    "crc16", "stuff", "unstuff", "encode_packet", "encode_instruction", "encode_status",
    "Packet", "PacketParser", "ParseEvent",
]

HEADER = b"\xff\xff\xfd\x00"
BROADCAST_ID = 0xFE
MAX_ID = 0xFC
STATUS = 0x55
"""Instruction byte of a status (reply) packet."""

INST = {
    "PING": 0x01, "READ": 0x02, "WRITE": 0x03, "REG_WRITE": 0x04, "ACTION": 0x05,
    "FACTORY_RESET": 0x06, "REBOOT": 0x08, "CLEAR": 0x10,
    "SYNC_READ": 0x82, "SYNC_WRITE": 0x83, "FAST_SYNC_READ": 0x8A,
    "BULK_READ": 0x92, "BULK_WRITE": 0x93, "FAST_BULK_READ": 0x9A,
}
INSTRUCTION_NAMES = {v: k for k, v in INST.items()} | {STATUS: "STATUS"}

# error byte of a status packet: bits 0-6 an error number, bit 7 the alert flag
ERR_RESULT_FAIL = 0x01
ERR_INSTRUCTION = 0x02
ERR_CRC = 0x03
ERR_DATA_RANGE = 0x04
ERR_DATA_LENGTH = 0x05
ERR_DATA_LIMIT = 0x06
ERR_ACCESS = 0x07
ERR_ALERT = 0x80
"""Set in every status packet while the servo's Hardware Error Status is non-zero."""

_POLY = 0x8005


def _crc_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        c = byte << 8
        for _ in range(8):
            c = ((c << 1) ^ _POLY) if c & 0x8000 else (c << 1)
        table.append(c & 0xFFFF)
    return tuple(table)


_TABLE = _crc_table()


def crc16(data: bytes | bytearray | memoryview, crc: int = 0) -> int:
    """CRC-16/0x8005 (init 0, MSB first, no reflection) of ``data``, continuing ``crc``."""
    t = _TABLE
    for b in data:
        crc = ((crc << 8) & 0xFFFF) ^ t[((crc >> 8) ^ b) & 0xFF]
    return crc


def stuff(body: bytes) -> bytes:
    """``body`` (INST + PARAMS) with an ``FD`` inserted after every ``FF FF FD``."""
    out = bytearray()
    run = 0                      # consecutive FF bytes just written
    for b in body:
        out.append(b)
        if b == 0xFD and run >= 2:
            out.append(0xFD)
            run = 0
        elif b == 0xFF:
            run += 1
        else:
            run = 0
    return bytes(out)


def unstuff(body: bytes) -> bytes:
    """Inverse of :func:`stuff`: the ``FD`` after every ``FF FF FD`` is dropped."""
    out = bytearray()
    run = 0
    i, n = 0, len(body)
    while i < n:
        b = body[i]
        out.append(b)
        if b == 0xFD and run >= 2:
            if i + 1 < n and body[i + 1] == 0xFD:
                i += 1           # the stuffed byte
            run = 0
        elif b == 0xFF:
            run += 1
        else:
            run = 0
        i += 1
    return bytes(out)


def encode_packet(dxl_id: int, inst: int, params: bytes = b"") -> bytes:
    """A complete packet: header, ID, length, stuffed INST + PARAMS, CRC."""
    if not 0 <= dxl_id <= 0xFE:
        raise ValueError(f"ID must be 0..254, got {dxl_id}")
    body = stuff(bytes([inst]) + bytes(params))
    length = len(body) + 2
    if length > 0xFFFF:
        raise ValueError("packet too long")
    head = HEADER + bytes([dxl_id, length & 0xFF, length >> 8])
    crc = crc16(head + body)
    return head + body + bytes([crc & 0xFF, crc >> 8])


def encode_instruction(dxl_id: int, name: str, params: bytes = b"") -> bytes:
    """An instruction packet by instruction name (``"PING"``, ``"SYNC_WRITE"``, ...)."""
    return encode_packet(dxl_id, INST[name], params)


def encode_status(dxl_id: int, error: int, params: bytes = b"") -> bytes:
    """A status packet: INST 0x55, then ERROR, then ``params``."""
    return encode_packet(dxl_id, STATUS, bytes([error & 0xFF]) + bytes(params))


@dataclass(frozen=True)
class Packet:
    """A parsed packet: ``inst`` the instruction (0x55 for status), ``params`` unstuffed
    (for a status packet the first byte is ERROR), ``raw`` the bytes as on the wire."""

    dxl_id: int
    inst: int
    params: bytes
    raw: bytes

    @property
    def name(self) -> str:
        return INSTRUCTION_NAMES.get(self.inst, f"0x{self.inst:02X}")

    @property
    def error(self) -> int:
        """ERROR byte of a status packet."""
        return self.params[0] if self.inst == STATUS and self.params else 0


@dataclass(frozen=True)
class ParseEvent:
    """What :meth:`PacketParser.feed` found: a good ``packet``, or a ``bad`` packet
    (``reason`` "crc" with the ``dxl_id`` the header named, or "length")."""

    packet: Packet | None = None
    bad: bytes = b""
    reason: str = ""
    dxl_id: int | None = None


@dataclass
class PacketParser:
    """Incremental parser: bytes in (any chunking), packets out.

    Bytes before a header are skipped (``skipped`` counts them); a packet whose CRC does
    not match is reported (``ParseEvent.reason == "crc"``) and skipped past its header.
    """

    max_length: int = 1024
    _buf: bytearray = field(default_factory=bytearray)
    skipped: int = 0

    def feed(self, data: bytes) -> list[ParseEvent]:
        buf = self._buf
        buf.extend(data)
        events: list[ParseEvent] = []
        while True:
            start = buf.find(HEADER)
            if start < 0:
                keep = 3 if len(buf) >= 3 else len(buf)     # a header may straddle chunks
                self.skipped += len(buf) - keep
                del buf[:len(buf) - keep]
                return events
            if start:
                self.skipped += start
                del buf[:start]
            if len(buf) < 7:
                return events
            length = buf[5] | (buf[6] << 8)
            if length < 3 or length > self.max_length:
                events.append(ParseEvent(bad=bytes(buf[:7]), reason="length", dxl_id=buf[4]))
                del buf[:4]
                continue
            total = 7 + length
            if len(buf) < total:
                return events
            raw = bytes(buf[:total])
            if crc16(raw[:-2]) != (raw[-2] | (raw[-1] << 8)):
                events.append(ParseEvent(bad=raw, reason="crc", dxl_id=raw[4]))
                del buf[:4]
                continue
            del buf[:total]
            body = unstuff(raw[7:-2])
            events.append(ParseEvent(packet=Packet(raw[4], body[0], body[1:], raw)))

    def clear(self) -> None:
        self._buf.clear()
