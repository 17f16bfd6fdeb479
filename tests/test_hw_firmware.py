"""The reference sensor-board firmware (hardware/firmware/sensor_board/sensor_board.ino)
builds frames byte-identical to the host's format: its CRC, COBS and packing functions are
compiled with the host's C compiler and fed random frames (skipped without one)."""

from __future__ import annotations

import random
import shutil
import subprocess
from pathlib import Path

import pytest

from hardware.board_frame import BoardFrame, encode_frame

SKETCH = Path(__file__).resolve().parents[1] / "hardware" / "firmware" / "sensor_board" / "sensor_board.ino"

_MAIN = r"""
#include <stdio.h>
int main(void) {
  uint8_t frame[12 + 2 * 48 + 2];
  unsigned seq, t, f0, f1; int n;
  while (scanf("%u %u %u %u %d", &seq, &t, &f0, &f1, &n) == 5) {
    frame[0] = 1; put16(frame + 1, seq); put32(frame + 3, t); put16(frame + 7, f0); put16(frame + 9, f1);
    frame[11] = n;
    for (int i = 0; i < n; i++) { unsigned e; if (scanf("%u", &e) != 1) return 1; put16(frame + 12 + 2 * i, e); }
    size_t len = 12 + 2 * n; uint16_t crc = crc_ccitt(frame, len); put16(frame + len, crc); len += 2;
    uint8_t wire[sizeof(frame) + 4]; size_t m = cobs_encode(frame, len, wire); wire[m++] = 0;
    for (size_t i = 0; i < m; i++) printf("%02x", wire[i]);
    printf("\n");
  }
  return 0;
}
"""


@pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler")
def test_firmware_frames_match_the_host_format(tmp_path):
    src = SKETCH.read_text()
    funcs = src[src.index("static uint16_t crc_ccitt"):src.index("void setup()")]
    c = tmp_path / "fw.c"
    c.write_text("#include <stdint.h>\n#include <stddef.h>\n" + funcs + _MAIN)
    exe = tmp_path / "fw"
    subprocess.run([shutil.which("cc") or shutil.which("gcc"), "-O1", "-o", str(exe), str(c)], check=True)
    rng = random.Random(8)
    frames = [BoardFrame(rng.randint(0, 0xFFFF), rng.randint(0, 2**32 - 1),
                         (rng.choice([0, 1023, rng.randint(0, 1023)]), rng.randint(0, 1023)),
                         tuple(rng.choice([0, 1023, rng.randint(0, 1023)]) for _ in range(rng.randint(0, 48))))
              for _ in range(200)]
    text = "\n".join(f"{f.seq} {f.board_time_us} {f.fsr[0]} {f.fsr[1]} {len(f.electrodes)} "
                     + " ".join(map(str, f.electrodes)) for f in frames)
    out = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True).stdout.split()
    assert [bytes.fromhex(o) for o in out] == [encode_frame(f) for f in frames]
