"""Why the simulated robot climbs 15 cm but not 20 cm: the head law's ceiling, as a plot.

The paper's head law raises the head by theta = K_p1 (Z_max + a) (2 deg per cm). With a
true estimate of the top edge, Z_max = H - a, that is theta = K_p1 H whatever a is. The
head box's leading corner (its front-bottom corner once the head is pitched up) then
stands at ``a + corner(theta)`` above the ground when segment 2 is level and the head
joint at a. Left: that height against the obstacle height H, for the paper's gain and
a steeper one, beside the line "leading corner = H": where the curve lies below the
line the law does not lift the nose over the edge. Right: the same corner in two
simulated trials (seed 0 of ``climbcap reproduce``, 15 and 20 cm boxes), with the head
joint's measured angle.

    python benchmarks/head_ceiling.py [--out docs/figures/head_ceiling.png]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from climbcap.gait import PAPER_GAIT
from climbcap.presets import preset
from controller.laws import CM_PER_DEG, HeadController
from sim.mjcf import ROBOT_ROOT, SimSettings
from sim.plots import save
from sim.scenarios import scenario
from sim.trial import run_trial

# The figures in docs/ of this script, box20_first_raise.py and friction_first_raise.py
# were traced with the swing lift of pi/4, toes of 2000 N/m, servos without a top speed
# and the antenna's 6 mm tip, the defaults until 2026-12-18, 2026-12-19 and 2026-12-21
# (docs/sim_model.md, "The swing lift", "The toe stiffness", "The servos' speed" and "The
# antenna's tip"); keep them so that a rerun redraws those figures.
FIGURE_GAIT = PAPER_GAIT.replace(lift_amplitude=math.pi / 4)
FIGURE_SETTINGS = SimSettings(toe_stiffness=2000.0, servo_no_load_speed=math.inf, antenna_tip_radius=0.006)

HEAD_GEOM = "segment_1_box"
HEAD_JOINT = "body_pitch_1"


_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)


def _corner_offsets(model) -> np.ndarray:
    """(8, 3) corners of the head's collision box relative to the box centre, in its frame, m."""
    return _SIGNS * model.geom_size[model.geom(HEAD_GEOM).id]


def leading_corner_height(model, theta, joint_height: float) -> float:
    """Height above ground of the head box's forward-most corner, m, with the head pitched
    up by ``theta`` rad about a level segment 2 whose head joint is at ``joint_height``."""
    corners = model.geom_pos[model.geom(HEAD_GEOM).id] + _corner_offsets(model)   # head frame
    c, s = math.cos(theta), math.sin(theta)
    x = corners[:, 0] * c - corners[:, 2] * s
    z = corners[:, 0] * s + corners[:, 2] * c
    return joint_height + float(z[np.argmax(x)])


def law_ceiling(model, design, gain: float, heights) -> np.ndarray:
    """Leading-corner height for each obstacle height under theta = gain * H, m."""
    head = HeadController.for_design(design, k_raise=gain)
    return np.array([leading_corner_height(model, min(gain * CM_PER_DEG * h, head.upper), design.head_joint_height)
                     for h in heights])


class CornerRecorder:
    """Observer for :func:`sim.trial.run_trial`: at every tick the time (s), the head box's
    leading corner (x, z, m), the head joint's angle (deg) and the head joint's position
    (x, z, m) in ``rows``."""

    def __init__(self):
        self.rows = []
        self._ids = None

    def __call__(self, model, data):
        if self._ids is None:      # looked up once, on the first call
            self._ids = (model.geom(HEAD_GEOM).id, _corner_offsets(model),
                         model.jnt_qposadr[model.joint(HEAD_JOINT).id], model.body(ROBOT_ROOT).id)
        geom, offsets, qadr, head = self._ids
        corners = data.geom_xpos[geom] + offsets @ data.geom_xmat[geom].reshape(3, 3).T
        lead = corners[np.argmax(corners[:, 0])]
        joint = data.xpos[head]
        self.rows.append((data.time, lead[0], lead[2], math.degrees(data.qpos[qadr]), joint[0], joint[2]))

    def arrays(self) -> dict[str, np.ndarray]:
        names = ("time", "lead_x", "lead_z", "head_angle", "joint_x", "joint_z")
        return dict(zip(names, map(np.array, zip(*self.rows))))


def trace(name: str, seed: int = 0):
    """(times s, leading-corner heights m, head angles deg, result) of one scenario trial."""
    recorder = CornerRecorder()
    config = scenario(name).trial(preset("paper"), FIGURE_GAIT, seed, randomize=True,
                                  settings=FIGURE_SETTINGS)
    result = run_trial(config, observer=recorder)
    rows = recorder.arrays()
    return rows["time"], rows["lead_z"], rows["head_angle"], result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("docs/figures/head_ceiling.png"))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from sim.mjcf import compile_model, scene_spec

    design = preset("paper")
    spec, _ = scene_spec(design, SimSettings())
    model = compile_model(spec)
    heights = np.linspace(0.05, 0.30, 101)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.3), gridspec_kw={"width_ratios": [1, 1.3, 1.3]})
    ax = axes[0]
    ax.plot(100 * heights, 100 * heights, color="0.5", lw=1, label="leading corner = H")
    for gain, style in ((2.0, "-"), (3.0, "--")):
        lead = law_ceiling(model, design, gain, heights)
        above = lead >= heights
        top = 100 * heights[above].max() if above.any() else float("nan")
        ax.plot(100 * heights, 100 * lead, style, color="C0",
                label=f"K_p1 = {gain:g} deg/cm: clears up to {top:.1f} cm")
        print(f"K_p1 = {gain:g}: the leading corner clears the edge up to H = {top:.1f} cm "
              f"(segment 2 level, head joint at a = {100 * design.head_joint_height:.0f} cm)")
    ax.set_xlabel("obstacle height H (cm)")
    ax.set_ylabel("head's leading corner (cm)")
    ax.set_title("head law theta = K_p1 (Z_max + a), Z_max = H - a")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    for ax, name in zip(axes[1:], ("box-15", "box-20")):
        t, z, a, result = trace(name, args.seed)
        top = result.top_height
        ax.plot(t, 100 * z, color="C0", label="leading corner")
        ax.axhline(100 * top, color="k", lw=1, ls=":", label=f"top edge {100 * top:.0f} cm")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("height (cm)")
        ax.set_ylim(0, 35)
        twin = ax.twinx()
        twin.plot(t, a, color="C3", lw=0.8, alpha=0.7, label="head joint angle")
        twin.set_ylabel("head joint angle (deg)", color="C3")
        twin.set_ylim(-90, 90)
        outcome = result.outcome if result.time_to_success is None else f"success at {result.time_to_success:.1f} s"
        ax.set_title(f"{name}, seed {args.seed}: {outcome}")
        lines = ax.get_legend_handles_labels()[0] + twin.get_legend_handles_labels()[0]
        ax.legend(lines, [line.get_label() for line in lines], fontsize=8, loc="upper left")
        print(f"{name}: {outcome}; leading corner at most {100 * z.max():.1f} cm "
              f"(top {100 * top:.0f} cm); last 10 s: {100 * np.median(z[t > t[-1] - 10]):.1f} cm median")
    fig.tight_layout()
    print(f"wrote {save(fig, args.out, dpi=110)}")


if __name__ == "__main__":
    main()
