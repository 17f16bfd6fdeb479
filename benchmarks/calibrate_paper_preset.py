"""The search that chose the paper preset's free assumptions (docs/paper_preset.md).

Holds what the paper gives (belly 5 cm, a = 6 cm, L = 95 cm, 5 segments, antenna 10 cm)
and scans head length L_1, leg setback and leg length, with the body pitch set so that
L = L_1 + 3 p = 95 cm, for designs whose *model* gives h0, L_c and L_h near the paper's
7, 15 and 17 cm. Prints the candidates, best first.

    python benchmarks/calibrate_paper_preset.py
"""

from __future__ import annotations

import dataclasses
import itertools

from climbcap.bounds import climbing_bounds
from climbcap.presets import preset

TARGET = {"h0": 0.07, "L_c": 0.15, "L_h": 0.17}


def main() -> None:
    base = preset("paper")
    rows = []
    for head, setback, leg in itertools.product((0.17, 0.19, 0.21, 0.23), (0.06, 0.07, 0.08, 0.09),
                                                (0.07, 0.08, 0.09)):
        pitch = (0.95 - head) / (base.n_segments - 2)
        try:
            design = dataclasses.replace(
                base, body=dataclasses.replace(base.body, segment_pitch=pitch, length=min(0.15, pitch)),
                head=dataclasses.replace(base.head, length=head),
                legs=dataclasses.replace(base.legs, setback=setback, length=leg))
            b = climbing_bounds(design)
        except Exception as exc:  # invalid corner of the grid
            print(f"skip L_1={head} setback={setback} leg={leg}: {exc}")
            continue
        err = sum(((getattr(b, k) - v) / 0.005) ** 2 for k, v in TARGET.items())
        rows.append((err, head, setback, leg, b))
    rows.sort(key=lambda r: r[0])
    print("score   L_1   setback  leg    h0      L_c     L_h     H_max  (cm)")
    for err, head, setback, leg, b in rows[:10]:
        print(f"{err:6.2f}  {100 * head:4.0f}  {100 * setback:5.0f}  {100 * leg:5.0f}  "
              f"{100 * b.h0:6.2f}  {100 * b.L_c:6.2f}  {100 * b.L_h:6.2f}  {100 * b.H_max:6.2f}")


if __name__ == "__main__":
    main()
