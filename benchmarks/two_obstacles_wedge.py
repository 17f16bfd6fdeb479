"""The two obstacles, seen from the side: the wedge of a failure and the dip of a success.

Renders the reproduction's two-obstacle draws (``climbcap reproduce --scenarios
two-obstacles --feedback feedback-sim``; draw N is its seed N) from the robot's right, at
the time each draw's head joint has been in the gap for ``--after`` seconds (past
x = 0.70 m, 25 cm before the second box's face), and prints, for that moment, the head
joint's height, segment 2's pitch, the head's pitch and joint 2's torque. Needs OpenGL
(EGL or OSMesa headless, as ``climbcap sim --video``).

    python benchmarks/two_obstacles_wedge.py [--draws 2,0] [--after 3] [--out docs/figures/two_obstacles_wedge.png]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from sim.reproduce import reproduction_configs
from sim.trial import run_trial
from sim.video import VideoError, make_renderer

IN_GAP_X = 0.70
"""Head-joint x, m, past which the front is over the gap's second half."""
WIDTH, HEIGHT = 800, 240


def _pitch_deg(data, body: str) -> float:
    """Nose-up pitch of a segment's x axis, deg."""
    return math.degrees(math.asin(float(np.clip(data.body(body).xmat[6], -1.0, 1.0))))


def snapshot(config, after: float) -> dict:
    """Run one draw's trial ``config``; return its outcome, the picture and the front's
    posture at the moment."""
    import mujoco
    state: dict = {}

    def observe(model, data):
        if "renderer" not in state:
            model.vis.global_.fovy = 5.0
            model.vis.global_.offwidth = max(model.vis.global_.offwidth, WIDTH)
            state["renderer"] = make_renderer(model, WIDTH, HEIGHT)
        head = data.site("head_joint").xpos
        if "entered" not in state and head[0] > IN_GAP_X:
            state["entered"] = data.time
        if "image" in state or "entered" not in state or data.time < state["entered"] + after:
            return
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        camera.lookat[:] = [0.5, 0.0, 0.13]
        camera.azimuth, camera.elevation, camera.distance = 90.0, -6.0, 5.5
        state["renderer"].update_scene(data, camera)
        state["image"] = state["renderer"].render().copy()
        state.update(time=data.time, head_z=float(head[2]), pitch_2=_pitch_deg(data, "segment_2"),
                     pitch_1=_pitch_deg(data, "segment_1"),
                     torque_2=float(data.actuator("body_pitch_2").force[0]))

    try:
        result = run_trial(config, observe)
    finally:
        if "renderer" in state:
            state["renderer"].close()
    if "image" not in state:
        raise SystemExit(f"draw {config.seed}: the head joint never spent {after:g} s past x = {IN_GAP_X} m "
                         f"({result.outcome})")
    state["outcome"] = result.outcome
    return state


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--draws", default="2,0", help="reproduction draws to show, comma-separated")
    parser.add_argument("--after", type=float, default=3.0,
                        help=f"seconds after the head joint passes x = {IN_GAP_X} m (default 3)")
    parser.add_argument("--trials", type=int, default=240, help="the reproduction's --trials (default 240)")
    parser.add_argument("--out", type=Path, default=Path("two_obstacles_wedge.png"))
    args = parser.parse_args(argv)
    try:
        draws = [int(d) for d in args.draws.split(",")]
    except ValueError:
        parser.error(f"--draws must be comma-separated integers, got {args.draws!r}")
    if bad := [d for d in draws if not 0 <= d < args.trials]:
        parser.error(f"--draws {bad} out of range: the reproduction's draws are 0 to {args.trials - 1} (--trials)")

    from sim.plots import save              # first: it sets the Agg backend
    import matplotlib.pyplot as plt
    configs = reproduction_configs("two-obstacles", trials=args.trials, feedback="feedback-sim")
    try:
        shots = [snapshot(configs[d], args.after) for d in draws]
    except VideoError as exc:
        raise SystemExit(f"two_obstacles_wedge: {exc}") from None
    print("| draw | outcome | time | head joint up | segment 2 pitch | head pitch | joint 2 torque |")
    print("|---|---|---|---|---|---|---|")
    for d, s in zip(draws, shots):
        print(f"| {d} | {s['outcome']} | {s['time']:.2f} s | {100 * s['head_z']:.1f} cm | {s['pitch_2']:+.0f} deg "
              f"| {s['pitch_1']:+.0f} deg | {s['torque_2']:+.2f} N m |")
    fig, axes = plt.subplots(len(shots), 1, figsize=(8.0, 2.7 * len(shots)), squeeze=False)
    for ax, d, s in zip(axes[:, 0], draws, shots):
        ax.imshow(s["image"])
        ax.set_axis_off()
        ax.set_title(f"draw {d} ({s['outcome']}), {s['time']:.1f} s: head joint {100 * s['head_z']:.0f} cm up, "
                     f"segment 2 at {s['pitch_2']:+.0f} deg, head at {s['pitch_1']:+.0f} deg", fontsize=9)
    fig.tight_layout()
    print(f"wrote {save(fig, args.out, dpi=100)}")


if __name__ == "__main__":
    main()
