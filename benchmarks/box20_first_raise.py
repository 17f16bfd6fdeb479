"""Why the 20 cm box is not climbed: its first raise, traced and seen from the side.

On the 20 cm box (seed 0 of ``climbcap reproduce``) the whole trial turns on the first
raise. The head law lifts the head's nose 2 to 4 cm above the top edge while the nose is
still 1 to 3 cm before the face; the robot does not close that gap with the nose still
high (the vertical wave tilts segment 2 nose-down as the nose reaches the face), the
antenna then points over the top and finds nothing, and the no-hit pitch-down of
theta_0 pivots the head about its nose on the edge: the head joint is thrown up and the
nose slides down the face. From then on the head lies against the face, segment 2 reads
as floating, and the pitch-down controller, which has priority over the head law,
holds the head joint for the rest of the trial (docs/sim_model.md).

Top: side views at four moments (rendered offscreen; skipped with a note where no
OpenGL backend works). Bottom left: the path of the head box's leading corner and of
the head joint in the x-z plane, the box's face and top edge drawn. Bottom right: the
leading corner's height and distance to the face, and the head joint angle, against
time, with the controller's decisions shaded.

    python benchmarks/box20_first_raise.py [--seed 0] [--out docs/figures/box20_first_raise.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from climbcap.presets import preset
from head_ceiling import FIGURE_GAIT, FIGURE_SETTINGS, CornerRecorder
from sim.mjcf import ROBOT_ROOT
from sim.scenarios import scenario
from sim.trial import run_trial

SCENARIO = "box-20"
FRAME_SIZE = (640, 400)
_BRANCH_COLOURS = {"raise": "tab:green", "no-hit": "tab:orange", "follow": "tab:blue"}


class _SideCamera:
    """Renders the scene from the robot's left at the requested times (an observer)."""

    def __init__(self, times, focus_x: float = -0.08, focus_z: float = 0.14):
        self.times = sorted(times)
        self.focus = (focus_x, focus_z)
        self.frames: list[tuple[float, np.ndarray]] = []
        self.renderer = None
        self.error: str | None = None

    def __call__(self, model, data):
        if self.error is not None or not self.times or data.time < self.times[0] - 1e-9:
            return
        self.times.pop(0)
        import mujoco
        if self.renderer is None:
            from sim.video import VideoError, make_renderer
            model.vis.global_.offwidth = max(model.vis.global_.offwidth, FRAME_SIZE[0])
            model.vis.global_.offheight = max(model.vis.global_.offheight, FRAME_SIZE[1])
            model.vis.global_.fovy = 14.0          # a long lens: nearly a side elevation
            try:
                self.renderer = make_renderer(model, *FRAME_SIZE)
            except VideoError as exc:
                self.error = str(exc)
                return
            self.camera = mujoco.MjvCamera()
            self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
            self.camera.azimuth, self.camera.elevation, self.camera.distance = 90.0, -3.0, 1.7
        head = data.xpos[model.body(ROBOT_ROOT).id]
        self.camera.lookat[:] = (self.focus[0], head[1], self.focus[1])
        self.renderer.update_scene(data, self.camera)
        self.frames.append((data.time, self.renderer.render().copy()))

    def close(self):
        if self.renderer is not None:
            self.renderer.close()


def _moments(rows: dict, decisions: dict) -> dict[str, float]:
    """The four times the frames show, from a first run's trace and decision log arrays, s."""
    t = rows["time"]
    d_time, branch = decisions["time"][decisions["decision"]], decisions["branch"][decisions["decision"]]
    no_hit = d_time[branch == "no-hit"]
    t_no_hit = float(no_hit[0]) if len(no_hit) else float(t[len(t) // 4])
    before = t < t_no_hit
    t_peak = float(t[before][np.argmax(rows["lead_z"][before])])
    pitch = decisions["time"][decisions["pitch_joint"] == 1]
    t_lock = float(pitch[0]) + 3.0 if len(pitch) else t_no_hit + 5.0
    return {"highest nose": t_peak, "no-hit decision": t_no_hit, "nose slides down": t_no_hit + 0.4,
            "pitch-down holds joint 1": t_lock}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("docs/figures/box20_first_raise.png"))
    args = parser.parse_args()
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from sim.plots import save

    config = scenario(SCENARIO).trial(preset("paper"), FIGURE_GAIT, args.seed, randomize=True,
                                      settings=FIGURE_SETTINGS)
    recorder = CornerRecorder()
    first = run_trial(config, observer=recorder)             # finds the moments to show
    rows = recorder.arrays()
    decisions = first.log.arrays()
    moments = _moments(rows, decisions)
    camera = _SideCamera(moments.values())
    second = run_trial(config, observer=camera)             # the same trial (deterministic)
    camera.close()
    if second.outcome != first.outcome or len(second.series.time) != len(first.series.time):
        raise SystemExit("the second run differs from the first: the trial is not deterministic")

    top, t = first.top_height, rows["time"]
    fig = plt.figure(figsize=(14, 7.6))
    grid = fig.add_gridspec(2, 4, height_ratios=[1, 1.5])
    for k, (label, when) in enumerate(moments.items()):
        ax = fig.add_subplot(grid[0, k])
        ax.set_axis_off()
        match = [image for time, image in camera.frames if abs(time - when) < 0.02]
        if match:
            ax.imshow(match[0][30:-40])
        else:
            ax.text(0.5, 0.5, "no frame:\n" + (camera.error or "not rendered")[:80], ha="center",
                    va="center", fontsize=7, wrap=True, transform=ax.transAxes)
        ax.set_title(f"{when:.1f} s: {label}", fontsize=9)

    window = (t > moments["highest nose"] - 1.5) & (t < moments["pitch-down holds joint 1"] + 1.0)
    ax = fig.add_subplot(grid[1, :2])
    ax.fill([0, 0, 30, 30], [0, 100 * top, 100 * top, 0], color="burlywood", alpha=0.6, lw=0, label="box")
    path = ax.scatter(100 * rows["lead_x"][window], 100 * rows["lead_z"][window], c=t[window], s=4,
                      cmap="viridis", label="head's leading corner")
    ax.scatter(100 * rows["joint_x"][window], 100 * rows["joint_z"][window], c=t[window], s=12, marker="x", lw=0.6,
               cmap="viridis", label="head joint")
    fig.colorbar(path, ax=ax, label="time (s)")
    ax.set_xlim(-30, 10)
    ax.set_ylim(0, 30)
    ax.set_aspect("equal")
    ax.set_xlabel("x, from the box's face (cm)")
    ax.set_ylabel("height (cm)")
    ax.set_title(f"{SCENARIO}, seed {args.seed}: the head's path ({first.outcome})", fontsize=10)
    ax.legend(fontsize=8, loc="upper left")

    ax = fig.add_subplot(grid[1, 2:])
    ax.plot(t[window], 100 * rows["lead_z"][window], color="C0", label="leading corner height")
    ax.plot(t[window], 100 * rows["lead_x"][window], color="C1", label="leading corner x (face at 0)")
    ax.axhline(100 * top, color="k", ls=":", lw=1, label=f"top edge {100 * top:.0f} cm")
    ax.axhline(0, color="0.5", lw=0.8)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("cm")
    times = decisions["time"]
    colours = ["tab:red" if pitch else _BRANCH_COLOURS.get(str(branch))
               for branch, pitch in zip(decisions["branch"], decisions["pitch_joint"] == 1)]
    shown = np.flatnonzero((times >= t[window][0]) & (times <= t[window][-1]))
    start = shown[0]
    for i in shown[1:]:                       # one span per run of ticks of one colour
        if colours[i] != colours[start] or i == shown[-1]:
            if colours[start]:
                ax.axvspan(times[start], times[i], color=colours[start], alpha=0.12, lw=0)
            start = i
    twin = ax.twinx()
    twin.plot(t[window], rows["head_angle"][window], color="C3", lw=0.8, label="head joint angle")
    twin.set_ylabel("head joint angle (deg)", color="C3")
    twin.set_ylim(-90, 90)
    handles = ax.get_legend_handles_labels()[0] + twin.get_legend_handles_labels()[0]
    ax.legend(handles, [h.get_label() for h in handles], fontsize=7, loc="lower left")
    ax.set_title("shaded: head law raise (green), no-hit (orange), follow (blue); "
                 "pitch-down on joint 1 (red)", fontsize=8)
    fig.tight_layout()
    nose = rows["lead_z"][t < moments["no-hit decision"]]
    print(f"{SCENARIO} seed {args.seed}: {first.outcome}; before the no-hit decision at "
          f"{moments['no-hit decision']:.2f} s the leading corner rose to {100 * nose.max():.1f} cm "
          f"(top {100 * top:.0f} cm) and got to {100 * rows['lead_x'][t < moments['no-hit decision']].max():+.1f} cm "
          f"past the face; the head joint got within {-100 * rows['joint_x'].max():.1f} cm of it")
    print(f"wrote {save(fig, args.out, dpi=100)}")


if __name__ == "__main__":
    main()
