"""MuJoCo constraint solvers on one scenario: wall time per simulated second, PGS vs
Newton, same trial, same process.

Runs the first ``--cycles`` gait cycles of a :mod:`sim.scenarios` preset (randomized
as in ``climbcap reproduce``, seed 0) once per solver and prints the real-time factor,
the mean solver iterations per step and the constraint count. ``SimSettings(solver=
"auto")`` takes Newton for scenes with free obstacle pieces because of what this shows
on the pile: PGS works at its iteration cap there, Newton converges in a few iterations.
The two runs part ways once the robot touches the pieces (``head x``), as any two
solvers of a contact-rich scene do.

    python benchmarks/bench_solver.py [--scenario pile] [--cycles 5] [--solvers PGS Newton]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import mujoco
import numpy as np

from climbcap.presets import preset
from sim.mjcf import SimSettings
from sim.scenarios import SCENARIOS, scenario
from sim.trial import PAPER_GAIT, TrialWorld, make_controller


def timed_run(name: str, solver: str, cycles: float, seed: int) -> dict:
    """Wall time and solver statistics of the first ``cycles`` of scenario ``name``."""
    config = scenario(name).trial(preset("paper"), PAPER_GAIT, seed=seed, randomize=True,
                                  settings=SimSettings(solver=solver))
    config = dataclasses.replace(config, cycles=cycles)
    world = TrialWorld(config)
    controller = make_controller(config.controller, config.design, config.gait)
    world.plant.read()                     # compile the sensor kernels outside the timing
    iterations, constraints = [], []
    start_time = world.data.time
    t0 = time.perf_counter()
    for _ in range(world.ticks):
        world.plant.write(controller.update(world.plant.read()))
        ended = world.step()
        iterations.append(int(world.data.solver_niter[0]))
        constraints.append(world.data.nefc)
        if ended:
            break
    wall = time.perf_counter() - t0
    sim = world.data.time - start_time
    return {"solver": solver, "sim_s": sim, "wall_s": wall, "real_time": sim / wall,
            "iterations": float(np.mean(iterations)), "constraints": float(np.mean(constraints)),
            "head_x": float(world.heads[-1][0])}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default="pile", help="a climbcap sim --scenario name")
    parser.add_argument("--cycles", type=float, default=5.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--solvers", nargs="+", default=["PGS", "Newton"], choices=["PGS", "CG", "Newton"])
    args = parser.parse_args(argv)
    if args.scenario not in SCENARIOS:
        parser.error(f"unknown scenario {args.scenario!r}; known: {', '.join(SCENARIOS)}")
    if not args.cycles > 0:
        parser.error(f"--cycles must be > 0, got {args.cycles:g}")
    print(f"scenario {args.scenario}, {args.cycles:g} cycles, seed {args.seed}, MuJoCo {mujoco.__version__}")
    rows = [timed_run(args.scenario, s, args.cycles, args.seed) for s in args.solvers]
    base = rows[0]["wall_s"]
    print(f"{'solver':8s} {'x real time':>11s} {'wall s':>8s} {'vs ' + rows[0]['solver']:>8s} "
          f"{'iter/step':>9s} {'nefc':>6s} {'head x m':>9s}")
    for r in rows:
        print(f"{r['solver']:8s} {r['real_time']:11.2f} {r['wall_s']:8.2f} {base / r['wall_s']:7.2f}x "
              f"{r['iterations']:9.1f} {r['constraints']:6.0f} {r['head_x']:9.3f}")


if __name__ == "__main__":
    main()
