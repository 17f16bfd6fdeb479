"""Cost of a full bounds + stability report vs the bare Pinocchio kinematics it needs.

Baseline, timed in the same process on the same configurations: for every configuration
the report evaluates (the 24 sampled gait phases and the nominal pose),
``pinocchio.centerOfMass`` (which runs the forward kinematics) and reading out the
placements of the joints whose points the report uses. Everything else the report does
(gait templates, resting pose, support polygons, margins, head-raise torques, the result
objects) is the overhead measured by the ratio. The pure FK calls without read-out are
timed too, for reference.

    python benchmarks/bench_bounds.py [--repeat 200] [--json out.json]

Targets (issue 2): report / baseline <= 5, and report <= 2 ms per design on one core.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import numpy as np
import pinocchio as pin

from climbcap import PAPER_GAIT, gait_pose, phase_grid
from climbcap.bounds import analyze, model_for
from climbcap.model import build_model
from climbcap.presets import preset


def _configurations(robot, samples: int = 24) -> np.ndarray:
    """The configurations a report needs: the sampled gait phases and the nominal pose
    (bounds L_c and L, and the head-raise analysis, which turns the front part
    analytically about the raised joint)."""
    pose = gait_pose(PAPER_GAIT, robot.n_segments, phase_grid(samples))
    return np.vstack([robot.configurations(pose), robot.neutral()[None]])


def _best(fn, repeat: int) -> float:
    """Median of ``repeat`` timings of ``fn`` after a warm-up, s."""
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=200)
    parser.add_argument("--json", help="write the figures to this file")
    args = parser.parse_args()
    design = preset("paper")
    robot = model_for(design)
    model, data = robot.model, robot.data
    qs = _configurations(robot)
    ids = robot.segment_joint.tolist() + robot.joint_lift.reshape(-1).tolist()

    def fk_and_readout():
        out = []
        for q in qs:
            pin.centerOfMass(model, data, q, False)
            out.append((data.com[0].copy(), [data.oMi[j].homogeneous for j in ids]))
        return out

    def fk_only():
        for q in qs:
            pin.centerOfMass(model, data, q, False)

    def report():
        return analyze(design)

    for _ in range(3):  # interleave to share machine noise
        t_base = _best(fk_and_readout, args.repeat)
        t_fk = _best(fk_only, args.repeat)
        t_report = _best(report, args.repeat)
    t_build = _best(lambda: build_model(design), max(10, args.repeat // 10))
    figures = {
        "configurations": len(qs),
        "report_ms": 1e3 * t_report,
        "baseline_fk_readout_ms": 1e3 * t_base,
        "fk_only_ms": 1e3 * t_fk,
        "ratio_report_to_baseline": t_report / t_base,
        "ratio_report_to_fk_only": t_report / t_fk,
        "model_build_ms": 1e3 * t_build,
        "report_plus_build_ms": 1e3 * (t_report + t_build),
        "cpu_count": os.cpu_count(),
    }
    for key, value in figures.items():
        print(f"{key:28s} {value:10.3f}" if isinstance(value, float) else f"{key:28s} {value:10d}")
    verdict = ("PASS" if figures["ratio_report_to_baseline"] <= 5 and figures["report_ms"] <= 2
               else "MISS")
    print(f"targets (ratio <= 5, report <= 2 ms): {verdict}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(figures, fh, indent=2)


if __name__ == "__main__":
    main()
