"""The sensor board, host side: COBS frames (:mod:`hardware.board_frame`) over pyserial.

:class:`SensorBoard` reads whatever bytes are waiting without blocking (:meth:`poll`),
splits them at the 0x00 delimiters, decodes and checks each frame, and keeps the latest
good one with the host time it arrived. Bad frames (COBS, CRC, version, length) are
counted, never raised: one bad frame on a noisy USB link must not stop a trial; a
*silent* board is the safety layer's business (:mod:`hardware.safety`). Sequence gaps
(lost frames) are counted too.
"""

from __future__ import annotations

import os
import select
import time
from dataclasses import dataclass

from .board_frame import BoardFrame, FrameError, decode_frame
from .errors import BoardError, PortError

__all__ = ["SensorBoard", "BoardStats"]

_MAX_BLOCK = 256


@dataclass
class BoardStats:
    """Counts since the port opened: ``frames`` good, ``bad`` (failed checks),
    ``lost`` (sequence numbers skipped), ``bytes``."""

    frames: int = 0
    bad: int = 0
    lost: int = 0
    bytes: int = 0
    last_error: str = ""


class SensorBoard:
    """The board on serial ``port`` at ``baudrate`` (see module docs)."""

    def __init__(self, port: str, baudrate: int = 115200):
        self.port_name = port
        self.baudrate = baudrate
        self.ser = None
        self._buf = bytearray()
        self.latest: BoardFrame | None = None
        self.latest_time: float | None = None
        """``time.monotonic()`` when :attr:`latest` arrived."""
        self.stats = BoardStats()
        self._count = 0
        self._board_times: list[int] | None = None     # board clock of each frame, while measuring

    def open(self) -> "SensorBoard":
        import serial
        if not os.path.exists(self.port_name):
            raise PortError(self.port_name, "no such serial port for the sensor board; is it plugged in? "
                            "(ls /dev/ttyACM* /dev/ttyUSB*; or run without --board to use no board)")
        try:
            self.ser = serial.Serial(self.port_name, self.baudrate, timeout=0)
            self.ser.reset_input_buffer()
        except (serial.SerialException, OSError, ValueError) as exc:
            raise PortError(self.port_name, f"cannot open the sensor board: {exc}") from None
        return self

    def close(self) -> None:
        if self.ser is not None:
            try:
                self.ser.close()
            except Exception:   # noqa: BLE001
                pass

    def __enter__(self):
        return self.open()

    def __exit__(self, *exc):
        self.close()

    # ------------------------------------------------------------ reading
    def poll(self) -> int:
        """Read what is waiting, decode complete frames; the number of good frames."""
        try:
            data = self.ser.read(self.ser.in_waiting or 1)
        except Exception as exc:   # noqa: BLE001 - SerialException, OSError (EIO when unplugged)
            raise BoardError(f"{self.port_name}: sensor board port failed ({exc}); unplugged?") from None
        if not data:
            return 0
        self.stats.bytes += len(data)
        self._buf += data
        good = 0
        now = time.monotonic()
        while True:
            end = self._buf.find(0)
            if end < 0:
                if len(self._buf) > 4 * _MAX_BLOCK:       # garbage with no delimiter
                    self.stats.bad += 1
                    self._buf.clear()
                break
            block = bytes(self._buf[:end])
            del self._buf[:end + 1]
            if not block:
                continue
            try:
                frame = decode_frame(block)
            except FrameError as exc:
                self.stats.bad += 1
                self.stats.last_error = str(exc)
                continue
            if self.latest is not None:
                gap = (frame.seq - self.latest.seq - 1) & 0xFFFF
                if gap < 0x8000:
                    self.stats.lost += gap
            self.latest, self.latest_time = frame, now
            if self._board_times is not None:
                self._board_times.append(frame.board_time_us)
            self.stats.frames += 1
            self._count += 1
            good += 1
        return good

    def wait_new(self, timeout: float) -> bool:
        """Poll until a frame newer than the current one arrives or ``timeout`` s pass."""
        start = self._count
        deadline = time.monotonic() + timeout
        while True:
            self.poll()
            if self._count != start:
                return True
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            select.select([self.ser.fd], [], [], min(left, 0.002))

    def age(self, now: float | None = None) -> float:
        """Seconds since the latest good frame (inf before the first)."""
        if self.latest_time is None:
            return float("inf")
        return (time.monotonic() if now is None else now) - self.latest_time

    def drain(self, quiet: float = 0.002, limit: float = 1.0) -> int:
        """Read and decode what waited in the port; the good frames. A port may hand a
        backlog over in pieces (a pseudo-terminal refills 4 KB at a time), so this reads
        until, ``quiet`` s after a read, no more than the stream's own trickle (one
        :data:`_MAX_BLOCK`) waits, or ``limit`` s have passed."""
        good = self.poll()
        deadline = time.monotonic() + limit
        while time.monotonic() < deadline:
            time.sleep(quiet)
            if self.ser.in_waiting <= _MAX_BLOCK:
                break
            good += self.poll()
        return good + self.poll()

    def measure_rate(self, seconds: float = 1.0) -> float:
        """Good frames per second over ``seconds`` (for ``climbcap hw check``), with
        :attr:`stats` counting that window only.

        What waited in the port first (a backlog, and frames the port's buffer dropped
        while nobody read it) is drained and not counted. Some of a backlog can still
        arrive in the window, in a burst, so the rate is the lower of two: the frames
        that arrived per second of host time, and per second of the board's own clock
        (``board_time_us``) over the same frames. A burst of old frames inflates the
        first, and a board that stopped after the backlog leaves the first low."""
        self.drain()
        self.stats = BoardStats()
        self._board_times = []
        t0 = time.monotonic()
        try:
            while time.monotonic() - t0 < seconds:
                self.wait_new(0.05)
            host = self.stats.frames / (time.monotonic() - t0)
            times = self._board_times
        finally:
            self._board_times = None
        if len(times) < 2:
            return host
        span_us = sum((b - a) & 0xFFFFFFFF for a, b in zip(times, times[1:]))   # the 32-bit clock wraps
        return min(host, (len(times) - 1) / (span_us * 1e-6)) if span_us > 0 else host
