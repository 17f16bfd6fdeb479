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
import statistics
import time

import mujoco

from climbcap.presets import preset
from sim.mjcf import SimSettings, scene_spec
from sim.plant import SimPlant
from sim.trial import TrialConfig, make_controller


def _trial(design, config, model, ticks, per_tick):
    """One closed-loop run; (wall s, controller s, controls per tick)."""
    data = mujoco.MjData(model)
    plant = SimPlant(model, data, design, config.gait.period, rng=0)
    controller = make_controller("feedback", design)
    t_ctrl, controls = 0.0, []
    t0 = time.perf_counter()
    for _ in range(ticks):
        c0 = time.perf_counter()
        plant.write(controller.update(plant.read()))
        t_ctrl += time.perf_counter() - c0
        controls.append(data.ctrl.copy())
        mujoco.mj_step(model, data, nstep=per_tick)
    return time.perf_counter() - t0, t_ctrl, controls


def _bare(model, controls, per_tick):
    """The same model stepped with the same controls, no sensing or controller; wall s."""
    data = mujoco.MjData(model)
    t0 = time.perf_counter()
    for ctrl in controls:
        data.ctrl[:] = ctrl
        mujoco.mj_step(model, data, nstep=per_tick)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cycles", type=float, default=14.0)
    parser.add_argument("--repeat", type=int, default=5, help="interleaved runs; medians are reported")
    parser.add_argument("--rigid-legs", action="store_true",
                        help="without the directionally compliant legs (SimSettings.leg_yield_stiffness = 0)")
    args = parser.parse_args()
    design = preset("paper")
    settings = SimSettings(leg_yield_stiffness=0.0) if args.rigid_legs else SimSettings()
    config = TrialConfig(design, None, controller="feedback", cycles=args.cycles, settings=settings)
    spec, _ = scene_spec(design, config.settings)
    model = spec.compile()
    per_tick = int(round(1.0 / (config.control_rate * model.opt.timestep)))
    ticks = int(math.ceil(args.cycles * config.gait.period / (per_tick * model.opt.timestep)))
    steps = ticks * per_tick
    trials, bares, ctrls = [], [], []
    for _ in range(args.repeat):
        t_trial, t_ctrl, controls = _trial(design, config, model, ticks, per_tick)
        trials.append(t_trial)
        ctrls.append(t_ctrl)
        bares.append(_bare(model, controls, per_tick))
    ratios = [t / b for t, b in zip(trials, bares)]
    t_trial, t_bare = statistics.median(trials), statistics.median(bares)
    sim_time = steps * model.opt.timestep
    print(f"simulated          {sim_time:8.1f} s ({steps} steps, control every {per_tick} steps), "
          f"medians of {args.repeat} interleaved runs")
    print(f"trial wall         {t_trial:8.3f} s   {steps / t_trial:9.0f} steps/s   {sim_time / t_trial:6.1f} x real time")
    print(f"bare mj_step wall  {t_bare:8.3f} s   {steps / t_bare:9.0f} steps/s  (same controls replayed)")
    print(f"ratio trial/bare   {statistics.median(ratios):8.3f}  (runs: {', '.join(f'{r:.2f}' for r in ratios)})")
    print(f"controller share   {100 * statistics.median(ctrls) / t_trial:8.1f} %  (sensors + update)")


if __name__ == "__main__":
    main()
