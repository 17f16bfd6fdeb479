"""The emulator on pseudo-terminals: a servo bus and a sensor board a host opens like USB
serial adapters.

:class:`Emulator` opens two pseudo-terminals (``os.openpty``), puts them in raw mode and
serves them from one background thread: bytes from the host are parsed
(:class:`hardware.protocol.PacketParser`), answered by :class:`VirtualBus` at the time it
schedules, and the board sends frames either at its rate (free-running) or, in lock-step
HIL mode, once after every simulated control tick. :meth:`Emulator.unplug` closes the bus
pty's master side, which a host sees exactly like a USB adapter pulled out (reads and
writes fail with EIO).

Use it as a context manager::

    with Emulator.for_config(config) as emu:
        bus = ServoBus(config, emu.bus_path) ...
"""

from __future__ import annotations

import heapq
import os
import select
import threading
import time
import tty

from ..protocol import PacketParser
from .board import VirtualBoard
from .bus import VirtualBus
from .physics import KinematicPhysics
from .servo import VirtualServo

__all__ = ["Emulator"]


def _pty() -> tuple[int, int, str]:
    master, slave = os.openpty()
    tty.setraw(slave)
    os.set_blocking(master, False)
    return master, slave, os.ttyname(slave)


class Emulator:
    """Servos and a board behind two ptys (see module docs). ``bus_path`` and
    ``board_path`` are the device paths a host opens."""

    def __init__(self, servos: list[VirtualServo], *, board: VirtualBoard | None = None, physics=None,
                 baudrate: int | None = None):
        self.bus = VirtualBus(servos, baudrate=baudrate)
        self.board = board if board is not None else VirtualBoard()
        self.physics = physics if physics is not None else KinematicPhysics()
        self.bus.before_read = self.physics.before_read
        self.bus.on_goal_sync_write = self._goal_written
        self.physics.attach(self)
        self._bus_m, self._bus_s, self.bus_path = _pty()
        self._board_m, self._board_s, self.board_path = _pty()
        self._parser = PacketParser()
        self._pending: list[tuple[float, int, bytes]] = []
        self._n = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.RLock()
        self.unplugged = False
        self.board_unplugged = False
        self.error: BaseException | None = None
        self._next_board = time.monotonic()
        self._board_queue: list[bytes] = []
        self._board_out = bytearray()
        self._bus_out = bytearray()
        self.board_dropped = 0

    @classmethod
    def for_config(cls, config, **kwargs) -> "Emulator":
        """Servos with the IDs and models of a :class:`hardware.config.RobotConfig`, each at
        its joint's zero (or mid-range when zero is outside the limits), factory settings."""
        servos = []
        for j in config.joints:
            lo, hi = sorted((j.tick_min, j.tick_max))
            pos = min(max(j.zero, lo), hi)
            servos.append(VirtualServo(j.id, j.model, position=pos))
        board = kwargs.pop("board", None) or VirtualBoard(config.board.n_electrodes)
        return cls(servos, board=board, **kwargs)

    # ------------------------------------------------------------ life cycle
    def start(self) -> "Emulator":
        self._thread = threading.Thread(target=self._run, name="dynamixel-emulator", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
        for fd in (self._bus_m, self._bus_s, self._board_m, self._board_s):
            if fd is not None:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self._bus_m = self._bus_s = self._board_m = self._board_s = None

    def __enter__(self) -> "Emulator":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def unplug(self) -> None:
        """Pull the servo bus adapter out: close both sides of its pty."""
        with self._lock:
            self.unplugged = True
            self._close("_bus_m", "_bus_s")

    def unplug_board(self) -> None:
        """Pull the sensor board out: close both sides of its pty."""
        with self._lock:
            self.board_unplugged = True
            self._close("_board_m", "_board_s")

    def _close(self, *names: str) -> None:
        for name in names:
            fd = getattr(self, name)
            if fd is not None:
                os.close(fd)
                setattr(self, name, None)

    # ------------------------------------------------------------ queries
    @property
    def servos(self) -> dict[int, VirtualServo]:
        return self.bus.servos

    @property
    def faults(self):
        return self.bus.faults

    def torque(self) -> dict[int, bool]:
        """Torque Enable of every servo, by ID (read from the registers)."""
        return {i: s.torque for i, s in self.bus.servos.items()}

    def all_torque_off(self) -> bool:
        return not any(self.torque().values())

    def torque_off_time(self) -> float | None:
        """When the last servo's torque went off (monotonic s), None while any is on."""
        times = [s.torque_off_time() for s in self.bus.servos.values()]
        return None if any(t is None for t in times) else max(times)

    # ------------------------------------------------------------ board output
    def publish_board(self, fsr, electrodes, board_time_us: int | None = None) -> None:
        """Queue one board frame (any thread); the emulator thread sends it."""
        data = self.board.frame_bytes(fsr, electrodes, board_time_us)
        if data is not None:
            with self._lock:
                self._board_queue.append(data)

    def _goal_written(self, bus) -> None:
        out = self.physics.on_goal_sync_write(bus)
        if out is not None:
            self.publish_board(*out)

    # ------------------------------------------------------------ the thread
    def _run(self) -> None:
        try:
            self._loop()
        except BaseException as exc:   # noqa: BLE001 - kept for the tests to see
            self.error = exc

    def _send_board(self, data: bytes) -> None:
        """Queue whole frames; a frame that does not fit while nobody reads is dropped
        whole (a real board's UART drops too), never cut."""
        if self._board_m is None:
            return
        if len(self._board_out) + len(data) > 4096:
            self.board_dropped += 1
        else:
            self._board_out += data
        self._flush()

    def _flush(self) -> None:
        for name, buf in (("_board_m", self._board_out), ("_bus_m", self._bus_out)):
            fd = getattr(self, name)
            if buf and fd is not None:
                try:
                    n = os.write(fd, buf)
                    del buf[:n]
                except BlockingIOError:
                    pass
                except OSError:
                    buf.clear()

    def _loop(self) -> None:
        while not self._stop.is_set():
            now = time.monotonic()
            timeout = 0.005
            if self._pending:
                timeout = min(timeout, max(0.0, self._pending[0][0] - now))
            if not self.physics.lockstep:
                timeout = min(timeout, max(0.0, self._next_board - now))
            fds = [fd for fd in (self._bus_m,) if fd is not None]
            try:
                ready, _, _ = select.select(fds, [], [], timeout) if fds else ([], [], time.sleep(timeout))
            except (OSError, ValueError):
                ready = []
            now = time.monotonic()
            with self._lock:
                if self._bus_m is not None and self._bus_m in ready:
                    try:
                        data = os.read(self._bus_m, 4096)
                    except (BlockingIOError, InterruptedError):
                        data = b""
                    except OSError:          # EIO: no process has the slave open right now
                        data = b""
                    if data:
                        for event in self._parser.feed(data):
                            for at, reply in self.bus.handle_event(event, now):
                                self._n += 1
                                heapq.heappush(self._pending, (at, self._n, reply))
                while self._pending and self._pending[0][0] <= time.monotonic():
                    _, _, reply = heapq.heappop(self._pending)
                    if self._bus_m is not None:
                        self._bus_out += reply
                        self.bus.record_out(reply)
                self._flush()
                self.bus.tick_watchdogs(now)
                queue, self._board_queue = self._board_queue, []
            for data in queue:
                self._send_board(data)
            self._flush()
            if not self.physics.lockstep and now >= self._next_board:
                self._next_board = max(self._next_board + 1.0 / self.board.rate, now)
                fsr, electrodes = self.physics.board_sample()
                data = self.board.frame_bytes(fsr, electrodes)
                if data is not None:
                    self._send_board(data)
