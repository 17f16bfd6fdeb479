"""Where the forces on a stalled robot go: the contact force balance of a trial window.

For each part of the robot (a segment's feet, legs or box, the antenna tip) and what it
touches (the ground or the obstacle), this averages over a time window of a trial, at
every physics step, the contact force on it along x (the robot's walking direction; +:
forward) and z (up), the share of the steps it is in contact (a pair of feet counts up
to 2), how much of its friction cone it uses (|F_t| / (mu F_n), averaged over its
contacts) and the share of those contacts that slip (the two surfaces at the contact
point moving apart along it faster than 1 cm/s). MuJoCo's friction is soft: a foot can
use most of its cone and still hold.

The averages are taken at every physics step, not at the control ticks: contact forces
alternate from one step to the next, and sampling every fourth step biases them (on
flat ground, cycles 3 to 5 of `feedback-sim`, the net x-force then reads -0.66 N
instead of 0, for a 14.8 N robot).

    python benchmarks/stall_forces.py [--scenario cylinders-25] [--controller feedback-sim]
        [--seed 0] [--window 12,28] [--mu MU] [--servo-no-load-speed RAD_S]
        [--out docs/figures/stall_forces_cylinders25.png]

The figure in docs/sim_model.md was drawn with ``--servo-no-load-speed inf``: the servos
without their back-EMF, the model the stall it shows was found in.

It prints the table for the window and, as a reference, for the same controller on flat
ground (cycles 3 to 5), and draws both as bars.
"""

from __future__ import annotations

import argparse
import dataclasses
import re
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from climbcap.gait import PAPER_GAIT
from climbcap.presets import preset
from sim.plots import save
from sim.mjcf import SimSettings
from sim.scenarios import scenario
from sim.trial import TrialConfig, TrialWorld, make_controller

SLIPPING = 0.01
"""Speed along the surface above which a contact counts as slipping, m/s."""


@dataclass(frozen=True)
class PartForces:
    """Mean contact force on one robot part from one surface over a window."""

    part: str
    """The robot part: ``foot_3`` (both feet of segment 3), ``leg_3``, ``segment_3_box``, ``antenna_tip``."""
    surface: str
    """``ground`` or ``obstacle``."""
    fx: float
    """Mean force along x, N (+: forward)."""
    fz: float
    """Mean force along z, N (+: up)."""
    contact: float
    """Mean number of its contacts per step (a pair of feet: up to 2)."""
    friction_use: float
    """Mean |F_t| / (mu F_n) over its contacts."""
    slipping: float
    """Share of its contacts whose point moves along the surface faster than :data:`SLIPPING`."""


@dataclass(frozen=True)
class ForceBalance:
    """The contact force balance of a trial window (see module docs)."""

    parts: list[PartForces]
    window: tuple[float, float]
    """s."""
    weight: float
    """The robot's weight, N."""

    @property
    def net(self) -> tuple[float, float]:
        """Summed mean force on the robot (x, z), N: about (0, weight) while it is not
        accelerating."""
        return (sum(p.fx for p in self.parts), sum(p.fz for p in self.parts))

    def table(self) -> str:
        lines = [f"{'part':>14s}  {'on':8s} {'fx N':>6s} {'fz N':>6s} {'contact':>7s} {'friction use':>12s} {'slipping':>8s}"]
        for p in self.parts:
            lines.append(f"{p.part:>14s}  {p.surface:8s} {p.fx:+6.2f} {p.fz:6.2f} {p.contact:7.2f} "
                         f"{p.friction_use:12.2f} {p.slipping:8.2f}")
        fx, fz = self.net
        lines.append(f"{'net':>14s}  {'':8s} {fx:+6.2f} {fz:6.2f}   (weight {self.weight:.2f} N)")
        return "\n".join(lines)


def _part_name(geom_name: str) -> str:
    return re.sub(r"_(left|right)$", "", geom_name)


def force_balance(config: TrialConfig, window: tuple[float, float], *, min_share: float = 0.01) -> ForceBalance:
    """Run ``config`` up to the end of ``window`` (s) and average its contact forces over
    the window (see module docs); parts in contact less than ``min_share`` of the steps
    are left out."""
    t0, t1 = window
    if not 0.0 <= t0 < t1:
        raise ValueError(f"window must be 0 <= start < end, got {window}")
    world = TrialWorld(config)
    model, data = world.model, world.data
    robot_root = model.body_rootid[model.body("segment_1").id]
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom {g}" for g in range(model.ngeom)]
    on_robot = model.body_rootid[model.geom_bodyid] == robot_root
    sums = defaultdict(lambda: np.zeros(5))         # fx, fz, contacts, friction use, slipping
    force, velocity = np.zeros(6), np.zeros(6)

    def point_velocity(geom, point):
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_GEOM, geom, velocity, 0)
        return velocity[3:] + np.cross(velocity[:3], point - data.geom_xpos[geom])

    steps = 0
    brain = make_controller(config.controller, config.design, config.gait)
    while data.time < t1:
        world.plant.write(brain.update(world.plant.read()))
        for _ in range(world.steps_per_tick):
            mujoco.mj_step(model, data)
            if data.time < t0:
                continue
            steps += 1
            for i in range(data.ncon):
                c = data.contact[i]
                robot1, robot2 = on_robot[c.geom1], on_robot[c.geom2]
                if robot1 == robot2:
                    continue
                mujoco.mj_contactForce(model, data, i, force)
                world_force = c.frame.reshape(3, 3).T @ force[:3]   # on geom2
                part, other = (c.geom2, c.geom1) if robot2 else (c.geom1, c.geom2)
                if not robot2:
                    world_force = -world_force
                normal = force[0]
                use = float(np.hypot(force[1], force[2]) / (c.friction[0] * normal)) if normal > 1e-9 else 0.0
                relative = point_velocity(part, c.pos) - point_velocity(other, c.pos)
                n = c.frame[:3]
                slip = float(np.linalg.norm(relative - (relative @ n) * n))
                key = (_part_name(names[part]), "ground" if names[other] == "ground" else "obstacle")
                sums[key] += (world_force[0], world_force[2], 1.0, use, slip > SLIPPING)
    if steps == 0:
        raise ValueError(f"the trial never reached the window {window}")
    parts = [PartForces(part, surface, s[0] / steps, s[1] / steps, s[2] / steps, s[3] / s[2], s[4] / s[2])
             for (part, surface), s in sorted(sums.items()) if s[2] / steps >= min_share]
    weight = float(sum(model.body_mass) * -model.opt.gravity[2])
    return ForceBalance(parts, (t0, t1), weight)


def _plot(balances: dict[str, ForceBalance], out: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(balances), figsize=(6.0 * len(balances), 4.8), sharex=True)
    for ax, (title, balance) in zip(np.atleast_1d(axes), balances.items()):
        parts = [p for p in balance.parts if abs(p.fx) >= 0.05 or p.fz >= 0.5]
        y = np.arange(len(parts))
        colours = ["tab:green" if p.surface == "ground" else "tab:brown" for p in parts]
        ax.barh(y, [p.fx for p in parts], color=colours)
        ax.set_yticks(y, [f"{p.part} on the {p.surface}\nload {p.fz:.1f} N, friction use {p.friction_use:.2f}, "
                          f"slipping {p.slipping:.2f}" for p in parts], fontsize=7)
        ax.axvline(0.0, color="0.3", lw=0.8)
        ax.invert_yaxis()
        ax.set_xlabel("mean contact force along x, N (+: forward)")
        fx, _ = balance.net
        ax.set_title(f"{title}\n{balance.window[0]:g}-{balance.window[1]:g} s, net {fx:+.2f} N", fontsize=9)
    fig.tight_layout()
    return save(fig, out)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="cylinders-25", help="a `climbcap sim --scenario` preset")
    parser.add_argument("--controller", default="feedback-sim")
    parser.add_argument("--seed", type=int, default=0, help="the scenario's randomized draw")
    parser.add_argument("--window", default="12,28", help="start,end in s (default 12,28)")
    parser.add_argument("--mu", type=float, default=None, help="the preset's friction (default 0.5)")
    parser.add_argument("--servo-no-load-speed", type=float, default=SimSettings().servo_no_load_speed,
                        help="the servos' no-load speed, rad/s (inf: no back-EMF; default %(default)s)")
    parser.add_argument("--out", type=Path, default=Path("docs/figures/stall_forces_cylinders25.png"))
    args = parser.parse_args(argv)
    window = tuple(float(t) for t in args.window.split(","))
    design = preset("paper") if args.mu is None else dataclasses.replace(preset("paper"), mu=args.mu)
    settings = SimSettings(servo_no_load_speed=args.servo_no_load_speed)
    trial = dataclasses.replace(scenario(args.scenario).trial(design, PAPER_GAIT, seed=args.seed, randomize=True,
                                                              settings=settings), controller=args.controller)
    flat = TrialConfig(design, None, controller=args.controller, gait=PAPER_GAIT, cycles=6.0, seed=args.seed,
                       settings=settings)
    balances = {f"{args.scenario}, {args.controller}, seed {args.seed}, mu {trial.design.mu:.3f}":
                force_balance(trial, window),
                f"flat ground, {args.controller}, mu {design.mu:.3f}":
                force_balance(flat, (2 * PAPER_GAIT.period, 5 * PAPER_GAIT.period))}
    for title, balance in balances.items():
        print(f"{title}, {balance.window[0]:g} to {balance.window[1]:g} s\n{balance.table()}\n")
    print("figure:", _plot(balances, args.out))


if __name__ == "__main__":
    main()
