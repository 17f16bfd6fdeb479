"""An emulated sensor board: frames in the :mod:`hardware.board_frame` format.

The values come from the emulator's physics (``sample()``); faults: ``silent`` (no
frames: a board that hung or lost power), ``corrupt_crc`` (every frame's CRC broken).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from ..board_frame import BoardFrame, crc_ccitt, encode_frame
from .. import cobs

__all__ = ["BoardFaults", "VirtualBoard"]


@dataclass
class BoardFaults:
    silent: bool = False
    corrupt_crc: bool = False


class VirtualBoard:
    """Sequence numbers and board time (µs since :meth:`__init__`), ``n_electrodes``."""

    def __init__(self, n_electrodes: int = 12, rate: float = 200.0):
        self.n_electrodes = n_electrodes
        self.rate = rate
        """Frames per second when free-running (ignored in lock-step HIL)."""
        self.faults = BoardFaults()
        self.seq = 0
        self.sent = 0
        self._t0 = time.monotonic()

    def frame_bytes(self, fsr, electrodes, board_time_us: int | None = None) -> bytes | None:
        """The next frame's bytes, or None while silent."""
        if self.faults.silent:
            return None
        if board_time_us is None:
            board_time_us = int((time.monotonic() - self._t0) * 1e6)
        frame = BoardFrame(self.seq, board_time_us, (int(fsr[0]), int(fsr[1])), tuple(int(e) for e in electrodes))
        self.seq = (self.seq + 1) & 0xFFFF
        self.sent += 1
        data = encode_frame(frame)
        if self.faults.corrupt_crc:
            raw = cobs.decode(data[:-1])
            crc = crc_ccitt(raw[:-2]) ^ 0xFFFF
            data = cobs.encode(raw[:-2] + bytes([crc & 0xFF, crc >> 8])) + b"\x00"
        return data
