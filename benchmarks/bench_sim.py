"""Cost of a closed-loop trial vs bare ``mj_step`` of the same model (same run).

Runs a 42 s (14-cycle) feedback-controller trial of the paper robot on flat ground, then
steps the same compiled model the same number of times with the recorded controls and
no sensing or controller (so both runs do the same physics), and times the controller's
own share (sensor synthesis + update) inside the trial.

    python benchmarks/bench_sim.py [--cycles 14]

Targets (issue 4): trial <= 1.3 x bare mj_step; >= 20 x real time on one core.
"""

from __future__ import annotations

import argparse
import math
import time

import mujoco

from climbcap.presets import preset
from sim.mjcf import scene_spec
from sim.plant import SimPlant
from sim.trial import TrialConfig, make_controller


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cycles", type=float, default=14.0)
    args = parser.parse_args()
    design = preset("paper")
    config = TrialConfig(design, None, controller="feedback", cycles=args.cycles)
    spec, _ = scene_spec(design, config.settings)
    model = spec.compile()
    data = mujoco.MjData(model)
    plant = SimPlant(model, data, design, config.gait.period, rng=0)
    controller = make_controller("feedback", design)
    per_tick = int(round(1.0 / (config.control_rate * model.opt.timestep)))
    ticks = int(math.ceil(args.cycles * config.gait.period / (per_tick * model.opt.timestep)))
    steps = ticks * per_tick
    t_ctrl = 0.0
    controls = []
    t0 = time.perf_counter()
    for _ in range(ticks):
        c0 = time.perf_counter()
        plant.write(controller.update(plant.read()))
        t_ctrl += time.perf_counter() - c0
        controls.append(data.ctrl.copy())
        mujoco.mj_step(model, data, nstep=per_tick)
    t_trial = time.perf_counter() - t0
    # baseline: the same model stepped with the same controls, no sensing or controller
    bare = mujoco.MjData(model)
    t0 = time.perf_counter()
    for ctrl in controls:
        bare.ctrl[:] = ctrl
        mujoco.mj_step(model, bare, nstep=per_tick)
    t_bare = time.perf_counter() - t0
    sim_time = steps * model.opt.timestep
    print(f"simulated          {sim_time:8.1f} s ({steps} steps, control every {per_tick} steps)")
    print(f"trial wall         {t_trial:8.3f} s   {steps / t_trial:9.0f} steps/s   {sim_time / t_trial:6.1f} x real time")
    print(f"bare mj_step wall  {t_bare:8.3f} s   {steps / t_bare:9.0f} steps/s  (same controls replayed)")
    print(f"ratio trial/bare   {t_trial / t_bare:8.3f}")
    print(f"controller share   {100 * t_ctrl / t_trial:8.1f} %  (sensors + update)")


if __name__ == "__main__":
    main()
