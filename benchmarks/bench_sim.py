"""Cost of a closed-loop trial vs bare ``mj_step`` of the same model (same run).

Runs a 42 s (14-cycle) feedback-controller trial of the paper robot on flat ground, the
way :func:`sim.trial.run_trial` runs it: the controller reads the plant, writes the
targets, and :meth:`sim.trial.TrialWorld.step` steps MuJoCo and does the trial's
bookkeeping (the logged series, the success and divergence checks). The trial is cut
into chunks of ``--chunk`` control ticks; after each chunk a second ``MjData``, copied
from the trial's state at the chunk's start, steps the same model through the same chunk
with the recorded controls and nothing else. The two therefore do the same physics
(checked: the replay ends in the trial's state), and, being timed a fraction of a second
apart, on the same machine state: a VM whose speed drifts over seconds no longer skews
the ratio. The controller's own share (sensor synthesis + update) is timed inside the
trial; the rest of the difference is the trial's bookkeeping.

    python benchmarks/bench_sim.py [--cycles 14] [--repeat 5] [--chunk 50]

Targets (issue 4): trial <= 1.3 x bare mj_step; >= 20 x real time on one core.
"""

from __future__ import annotations

import argparse
import statistics
import time

import mujoco
import numpy as np

from climbcap.presets import preset
from sim.mjcf import SimSettings
from sim.trial import TrialConfig, TrialWorld, control_ticks, make_controller


def _paired_run(config, chunk):
    """One trial with chunk-paired bare replays: (trial s, bare s, controller s, max |dq|)."""
    world = TrialWorld(config)
    model, data, plant = world.model, world.data, world.plant
    bare = mujoco.MjData(model)
    controller = make_controller("feedback", config.design)
    plant.read()                        # compile the sensor kernels outside the timing
    controls = np.zeros((chunk, model.nu))
    t_trial = t_bare = t_ctrl = 0.0
    mismatch = 0.0
    clock = time.perf_counter
    ticks, per_tick = world.ticks, world.steps_per_tick
    for first in range(0, ticks, chunk):
        n = min(chunk, ticks - first)
        mujoco.mj_copyData(bare, model, data)
        t0 = clock()
        for k in range(n):
            c0 = clock()
            plant.write(controller.update(plant.read()))
            t_ctrl += clock() - c0
            controls[k] = data.ctrl
            if world.step():
                raise RuntimeError(f"the flat-ground trial ended early: {world.outcome} {world.reason}")
        t1 = clock()
        for k in range(n):
            bare.ctrl[:] = controls[k]
            mujoco.mj_step(model, bare, nstep=per_tick)
        t2 = clock()
        t_trial += t1 - t0
        t_bare += t2 - t1
        mismatch = max(mismatch, float(np.max(np.abs(bare.qpos - data.qpos))))
    return t_trial, t_bare, t_ctrl, mismatch


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cycles", type=float, default=14.0)
    parser.add_argument("--repeat", type=int, default=5, help="runs; medians are reported")
    parser.add_argument("--chunk", type=int, default=50,
                        help="control ticks per paired chunk (trial, then bare replay of the same chunk)")
    parser.add_argument("--rigid-legs", action="store_true",
                        help="without the directionally compliant legs (SimSettings.leg_yield_stiffness = 0)")
    args = parser.parse_args()
    design = preset("paper")
    settings = SimSettings(leg_yield_stiffness=0.0) if args.rigid_legs else SimSettings()
    config = TrialConfig(design, None, controller="feedback", cycles=args.cycles, settings=settings)
    timestep = TrialWorld(config).model.opt.timestep
    per_tick, ticks = control_ticks(config, timestep)
    steps = ticks * per_tick
    trials, bares, ctrls, mismatches = [], [], [], []
    for _ in range(args.repeat):
        t_trial, t_bare, t_ctrl, mismatch = _paired_run(config, args.chunk)
        trials.append(t_trial)
        bares.append(t_bare)
        ctrls.append(t_ctrl)
        mismatches.append(mismatch)
    ratios = [t / b for t, b in zip(trials, bares)]
    t_trial, t_bare = statistics.median(trials), statistics.median(bares)
    sim_time = steps * timestep
    print(f"simulated          {sim_time:8.1f} s ({steps} steps, control every {per_tick} steps), "
          f"medians of {args.repeat} runs, paired in chunks of {args.chunk} ticks")
    print(f"trial wall         {t_trial:8.3f} s   {steps / t_trial:9.0f} steps/s   {sim_time / t_trial:6.1f} x real time")
    print(f"bare mj_step wall  {t_bare:8.3f} s   {steps / t_bare:9.0f} steps/s  (same states and controls "
          f"replayed; largest |qpos| difference at a chunk's end {max(mismatches):.1e})")
    print(f"ratio trial/bare   {statistics.median(ratios):8.3f}  (runs: {', '.join(f'{r:.2f}' for r in ratios)})")
    ctrl = statistics.median(ctrls)
    print(f"controller share   {100 * ctrl / t_trial:8.1f} %  (sensors + update)")
    print(f"bookkeeping share  {100 * (t_trial - t_bare - ctrl) / t_trial:8.1f} %  (TrialWorld.step beyond mj_step)")


if __name__ == "__main__":
    main()
