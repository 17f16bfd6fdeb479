"""Benchmark: the 100 Hz loop over the paper robot's 29 servos on the emulator.

The emulator runs in its own process (``climbcap hw emulate``, as the servos are their
own hardware), by default pacing every reply by the time its bytes take on the wire at
the configured baud rate (``--pace``), so the bus time the host measures cannot beat
the wire. The host runs the real stack (dynamixel-sdk driver, sensor board, feedback
controller, safety) at 100 Hz for ``--seconds`` (default 60) and reports:

* period error (|start-to-start - 10 ms|): median, p99, max; ticks started late; missed ticks;
* bus time per tick (FAST_SYNC_READ + SYNC_WRITE, host side) beside the wire-time limit
  ``bytes x 10 bits / baud`` of the bytes actually sent and received per tick;
* controller time per tick.

    python benchmarks/bench_hardware.py                  # 60 s at 3 Mbaud, paced
    python benchmarks/bench_hardware.py --seconds 10 --baud 1000000
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--baud", type=int, default=3_000_000)
    ap.add_argument("--no-pace", action="store_true", help="emulator answers at once (no wire time)")
    ap.add_argument("--controller", default="feedback")
    ap.add_argument("--priority", type=int, default=50, help="SCHED_FIFO priority of the loop (0: normal scheduler)")
    ap.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
    args = ap.parse_args(argv)

    from controller import make_controller
    from hardware.board import SensorBoard
    from hardware.bus import ServoBus, wire_time
    from hardware.loop import LoopConfig, run_loop
    from hardware.plant import HardwarePlant
    from hardware.testing import EXAMPLE_CONFIG

    text = EXAMPLE_CONFIG.read_text().replace("baudrate = 1000000", f"baudrate = {args.baud}", 1)
    tmp = Path(tempfile.mkdtemp()) / "robot.toml"
    tmp.write_text(text)
    from hardware.config import load_config
    config = load_config(tmp)
    cmd = [str(Path(sys.executable).with_name("climbcap")), "hw", "emulate", "--config", str(tmp)]
    if not args.no_pace:
        cmd.append("--pace")
    emu = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        bus_path = emu.stdout.readline().split()[1]
        board_path = emu.stdout.readline().split()[1]
        board = SensorBoard(board_path, config.board.baudrate).open()
        bus = ServoBus(config, bus_path).open()
        bus.startup()
        plant = HardwarePlant(config, bus, board)
        controller = make_controller(args.controller, config.design, config.gait)
        ticks = int(round(args.seconds * config.loop.rate_hz))
        tx0, rx0 = bus.port.tx_bytes, bus.port.rx_bytes
        t0 = time.perf_counter()
        result = run_loop(plant, controller, LoopConfig(rate_hz=config.loop.rate_hz, ticks=ticks,
                                                        priority=args.priority or None))
        wall = time.perf_counter() - t0
        tx, rx = bus.port.tx_bytes - tx0, bus.port.rx_bytes - rx0
        bus.close()
        board.close()
    finally:
        emu.terminate()
        emu.wait(10)
    t = result.timing.as_dict()
    n_io = max(1, result.ticks + 1)           # + the warm-up read
    per_tick = (tx + rx) / n_io
    limit = wire_time(per_tick, args.baud)
    lat = result.timing.lateness
    figures = {
        "servos": len(config.joints), "baud": args.baud, "paced": not args.no_pace, "seconds": wall,
        "end": result.end, "message": result.message, "torque": result.torque_message,
        **t, "late_ticks_over_1ms": int((lat > 1e-3).sum()),
        "bytes_per_tick": per_tick, "wire_time_limit_ms": limit * 1e3,
        "cpu_count": os.cpu_count(), "priority": result.priority,
    }
    print(f"{figures['servos']} servos, {args.baud} baud, {'paced' if figures['paced'] else 'unpaced'} emulator, "
          f"{wall:.1f} s, {t['ticks']} ticks at {config.loop.rate_hz:g} Hz ({result.end}; loop {result.priority})")
    print(f"  period error   median {t['period_error_median_ms']:.3f} ms, p99 {t['period_error_p99_ms']:.3f} ms, "
          f"max {t['period_error_max_ms']:.3f} ms")
    print(f"  missed ticks   {t['missed_ticks']}; started > 1 ms late: {figures['late_ticks_over_1ms']}")
    print(f"  bus per tick   median {t['bus_median_ms']:.3f} ms, p99 {t['bus_p99_ms']:.3f} ms, max {t['bus_max_ms']:.3f} ms"
          f"   (wire-time limit {limit * 1e3:.3f} ms = {per_tick:.0f} B x 10 bit / {args.baud} baud)")
    print(f"  controller     median {t['compute_median_ms']:.3f} ms, max {t['compute_max_ms']:.3f} ms")
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2))
    return 0 if result.ok else 1


if __name__ == "__main__":
    sys.exit(main())
