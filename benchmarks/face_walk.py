"""Why `feedback-sim` beats b1 at mu = 0.7: the robot walks its second segment up the face.

b1 = h0 + max(L_c, L_h) takes the head joint near its walking height h0 while the head
swings up onto the box, and b1 has no mu in it. In the limit check
(docs/limit_check_feedback_sim_report.md) the preset at mu = 0.7 climbs boxes above b1
(H50 27.5 cm against 23.9). This runs one such trial, a 27.5 cm box with `feedback-sim`,
at mu = 0.5 and 0.7 (the same seed of the scenario's randomized draw, so the start and
heading are the same and the friction is drawn within +-10 % of each), and plots the head
joint's height against h0 and the box, segment 2's pitch, and the head joint's distance
to the face. h0 and b1 are those of the gait `feedback-sim` walks (without the horizontal
body wave: `controller.walked_gait`).

docs/figures/face_walk.png is seed 0 on the model of 2026-12-22 (the 1.5 cm tip, K_p1 =
2.5, the back-EMF, no body wave). Until then it showed seed 7 on a 30 cm box, drawn on
2026-12-19 with the 6 mm tip and K_p1 = 3; on the later model that draw walks segment 2
up the face but times out.

    python benchmarks/face_walk.py [--height 0.275] [--seed 0] [--out docs/figures/face_walk.png]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

import numpy as np

from climbcap.bounds import analyze
from climbcap.gait import PAPER_GAIT
from climbcap.presets import preset
from controller import walked_gait
from sim.obstacles import Box
from sim.plots import save
from sim.scenarios import scenario
from sim.trial import run_trial

FRICTIONS = (0.5, 0.7)
HEAD_JOINT_BODY = "segment_2"
"""The body whose origin is the head joint (body_pitch_1)."""


class SegmentTwoRecorder:
    """Per control tick: time, s; the head joint's x and z, m; segment 2's pitch, deg (+: nose up)."""

    def __init__(self):
        self.rows = []
        self._body = None

    def __call__(self, model, data):
        if self._body is None:
            self._body = model.body(HEAD_JOINT_BODY).id
        x, _, z = data.xpos[self._body]
        rot = data.xmat[self._body].reshape(3, 3)
        self.rows.append((data.time, x, z, math.degrees(math.atan2(rot[2, 0], rot[0, 0]))))

    def arrays(self) -> dict[str, np.ndarray]:
        time, x, z, pitch = np.array(self.rows).T
        return {"time": time, "x": x, "z": z, "pitch": pitch}


def run(mu: float, height: float, seed: int):
    design = dataclasses.replace(preset("paper"), mu=mu)
    config = scenario("box-20").trial(design, PAPER_GAIT, seed=seed, randomize=True)
    config = dataclasses.replace(config, obstacle=Box(height=height), controller="feedback-sim")
    recorder = SegmentTwoRecorder()
    result = run_trial(config, observer=recorder)
    return recorder.arrays(), result


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--height", type=float, default=0.275, help="box height, m (default 0.275)")
    parser.add_argument("--seed", type=int, default=0, help="the scenario's randomized draw (default 0)")
    parser.add_argument("--out", type=Path, default=Path("docs/figures/face_walk.png"))
    args = parser.parse_args(argv)
    bounds = analyze(preset("paper"), walked_gait("feedback-sim", PAPER_GAIT)).bounds
    h0, b1 = bounds.h0, bounds.b1

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 7.5), sharex=True)
    for mu, colour in zip(FRICTIONS, ("tab:blue", "tab:red")):
        rows, result = run(mu, args.height, args.seed)
        crossed = ("crossed at %.1f s" % result.time_to_success) if result.outcome == "success" else result.outcome
        label = f"mu {result.config.design.mu:.2f}: {crossed}"
        top = rows["z"].max()
        print(f"mu {result.config.design.mu:.3f}: {result.outcome}; head joint highest {100 * top:.1f} cm, "
              f"segment 2 up to {rows['pitch'].max():.0f} deg nose-up")
        axes[0].plot(rows["time"], 100 * rows["z"], color=colour, lw=1.0, label=label)
        axes[1].plot(rows["time"], rows["pitch"], color=colour, lw=1.0)
        axes[2].plot(rows["time"], 100 * rows["x"], color=colour, lw=1.0)
    axes[0].axhline(100 * h0, color="0.4", ls=":", lw=1.0)
    axes[0].annotate(f"h0 = {100 * h0:.1f} cm (b1 assumes the head joint near it)", (0.5, 100 * h0),
                     xytext=(0, 3), textcoords="offset points", fontsize=8, color="0.3")
    axes[0].axhline(100 * args.height, color="tab:brown", ls="--", lw=1.0)
    axes[0].annotate(f"box {100 * args.height:.1f} cm (b1 = {100 * b1:.1f} cm)", (0.5, 100 * args.height),
                     xytext=(0, 3), textcoords="offset points", fontsize=8, color="tab:brown")
    axes[0].set_ylabel("head joint height (cm)")
    axes[0].legend(fontsize=8, loc="upper left")
    axes[1].set_ylabel("segment 2 pitch (deg, + nose up)")
    axes[2].axhline(0.0, color="tab:brown", ls="--", lw=1.0)
    axes[2].set_ylabel("head joint x (cm; face at 0)")
    axes[2].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(f"feedback-sim on a {100 * args.height:g} cm box, seed {args.seed}", fontsize=10)
    fig.tight_layout()
    print("figure:", save(fig, args.out))


if __name__ == "__main__":
    main()
