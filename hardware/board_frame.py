"""The sensor board's frame format, version 1 (board to host).

Each frame on the wire is ``COBS(payload + CRC) 0x00``: the payload and its CRC are
COBS-encoded (:mod:`hardware.cobs`), so the only 0x00 byte is the delimiter that ends
the frame. Payload, all integers little-endian:

======  ====  ==============================================================
offset  size  field
======  ====  ==============================================================
0       1     format version, 1
1       2     sequence number (u16, +1 per frame, wraps 65535 -> 0)
3       4     board time, microseconds since the board started (u32, wraps)
7       2     FSR 0 raw ADC count, 0..1023 (antenna, first sensor)
9       2     FSR 1 raw ADC count, 0..1023
11      1     n, number of MPR121 electrodes that follow (0..48)
12      2n    electrode filtered data, 0..1023 each (MPR121 registers 0x04..)
12+2n   2     CRC-16/CCITT-FALSE of bytes 0..11+2n (poly 0x1021, init 0xFFFF,
              no reflection, no final XOR; Python ``binascii.crc_hqx(p, 0xFFFF)``),
              low byte first
======  ====  ==============================================================

A frame is 14 + 2n bytes before COBS, at most one more byte after it, plus the
delimiter: 40 bytes for 12 electrodes. Which electrode is which foot is the robot
configuration's business (``[board] electrodes``), not the board's.
"""

from __future__ import annotations

import binascii
import struct
from dataclasses import dataclass

from . import cobs

__all__ = ["VERSION", "MAX_ELECTRODES", "BoardFrame", "FrameError", "encode_frame", "decode_frame",
           "crc_ccitt"]

VERSION = 1
MAX_ELECTRODES = 48
_HEAD = struct.Struct("<BHIHHB")


class FrameError(ValueError):
    """A frame that fails COBS, CRC, version or length checks."""


def crc_ccitt(data: bytes) -> int:
    """CRC-16/CCITT-FALSE of ``data``."""
    return binascii.crc_hqx(data, 0xFFFF)


@dataclass(frozen=True)
class BoardFrame:
    """One decoded frame: ``seq``, ``board_time_us``, ``fsr`` (2 counts),
    ``electrodes`` (n counts)."""

    seq: int
    board_time_us: int
    fsr: tuple[int, int]
    electrodes: tuple[int, ...]


def encode_frame(frame: BoardFrame) -> bytes:
    """The bytes on the wire for ``frame``, delimiter included."""
    n = len(frame.electrodes)
    if n > MAX_ELECTRODES:
        raise ValueError(f"at most {MAX_ELECTRODES} electrodes, got {n}")
    payload = _HEAD.pack(VERSION, frame.seq & 0xFFFF, frame.board_time_us & 0xFFFFFFFF,
                         frame.fsr[0], frame.fsr[1], n) + struct.pack(f"<{n}H", *frame.electrodes)
    crc = crc_ccitt(payload)
    return cobs.encode(payload + bytes([crc & 0xFF, crc >> 8])) + b"\x00"


def decode_frame(block: bytes) -> BoardFrame:
    """Decode one COBS block (the bytes between two delimiters, without them)."""
    try:
        raw = cobs.decode(block)
    except cobs.CobsError as exc:
        raise FrameError(f"bad COBS: {exc}") from None
    if len(raw) < _HEAD.size + 2:
        raise FrameError(f"frame too short ({len(raw)} bytes)")
    payload, crc = raw[:-2], raw[-2] | (raw[-1] << 8)
    if crc_ccitt(payload) != crc:
        raise FrameError("CRC mismatch")
    version, seq, t, f0, f1, n = _HEAD.unpack_from(payload)
    if version != VERSION:
        raise FrameError(f"unsupported frame version {version} (this host reads {VERSION})")
    if n > MAX_ELECTRODES:
        raise FrameError(f"{n} electrodes, more than the format's {MAX_ELECTRODES}")
    if len(payload) != _HEAD.size + 2 * n:
        raise FrameError(f"length {len(payload)} does not match {n} electrodes")
    electrodes = struct.unpack_from(f"<{n}H", payload, _HEAD.size)
    return BoardFrame(seq, t, (f0, f1), tuple(electrodes))
