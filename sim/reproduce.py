"""``climbcap reproduce``: the paper's experiments (:mod:`sim.scenarios`) over many seeds,
as sweeps (:mod:`sim.sweep`) into one durable store, and a paper-vs-simulation table.

Each scenario becomes a sweep over ``trials`` seeds with the reproduction's randomization
drawn per trial: start offset uniform in +-2 cm, heading in +-3 deg, friction in +-10 %
of the design's mu. The sweeps run as one batch (:func:`sim.sweep.run_sweeps`), the
longest trials first, so both workers stay busy to the end. Every finished trial is
committed to ``OUT/reproduce.db`` at once, so an interrupted reproduction resumes where
it stopped. The table (``OUT/reproduce.md``, ``OUT/reproduce.json``) gives per scenario
the paper's result, the simulated successes with a Wilson 95 % interval, the mean time
to cross, and the failure modes (outcome counts). Where the paper's success asks for the
peak of a heap (the pile), a trial succeeds only if its head also went over the settled
summit (:mod:`sim.summit`); an exit that never did counts as ``exit, not over the
summit`` (``exit, summit not recorded`` for a row from before the store kept it).
Plots: ``OUT/fig9_displacement.png`` (forward displacement vs time of every box and
bundled-cylinder trial, feedback and open loop, as the paper's Fig. 9B) and
``OUT/fig8_box15.png`` (the decision log of one 15 cm box trial, as Fig. 8, run through
its 14 cycles so that the segments behind the head are seen climbing; the head's pass of
the far edge, the trial's success, is marked).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from climbcap.gait import PAPER_GAIT

__all__ = ["DEFAULT_SCENARIOS", "FEEDBACK_CONTROLLERS", "ScenarioResult", "ReproductionResult", "reproduce",
           "format_outcomes", "paper_outcome", "reproduction_configs", "reproduction_specs", "scenario_spec"]

DEFAULT_SCENARIOS = ("box-15", "box-20", "cylinders-15", "cylinders-25", "two-obstacles", "pile", "pipe",
                     "open-loop-box-15-14", "open-loop-box-20-14")
"""The paper's feedback experiments (section IV-C) and the open-loop runs on the same boxes."""

_YAW = math.radians(3.0)


FEEDBACK_CONTROLLERS = ("feedback", "feedback-sim")
"""Controllers a reproduction can run its feedback scenarios with: the paper's, or the one
with the simulator's choices (:func:`controller.sim_feedback_config`)."""


def scenario_spec(scenario, design: str = "paper", trials: int = 10, mu: float = 0.5,
                  feedback: str = "feedback", gait=PAPER_GAIT) -> dict:
    """The sweep spec (a dict for :func:`sim.sweep.spec_from_dict`) of ``trials``
    randomized runs of ``scenario`` (a :class:`sim.scenarios.Scenario`) by ``design``
    walking ``gait`` (its period turns a budget in seconds into cycles); a feedback
    scenario runs controller ``feedback`` (:data:`FEEDBACK_CONTROLLERS`)."""
    if feedback not in FEEDBACK_CONTROLLERS:
        raise ValueError(f"feedback must be one of {', '.join(FEEDBACK_CONTROLLERS)}, got {feedback!r}")
    controller = feedback if scenario.controller == "feedback" else scenario.controller
    axes = {"controller": [controller], "seed": f"range({trials})", "cycles": float(scenario.budget_cycles(gait)),
            "start_offset": "uniform(-0.02,0.02)", "yaw": f"uniform({-_YAW!r},{_YAW!r})",
            "mu": f"uniform({0.9 * mu!r},{1.1 * mu!r})"}
    if scenario.vertical_amplitude is not None:
        axes["vertical_amplitude"] = float(scenario.vertical_amplitude)
    return {"name": f"reproduce {scenario.name}", "design": design, "scenario": scenario.obstacle,
            "rng": 2025, "axes": axes}


def format_outcomes(counts) -> str:
    """Outcome counts (outcome -> trials, a dict or ``Counter``) as the reproduction's table
    writes them: ``"success 7, side-exit 1, detour 1"``, most frequent first."""
    return ", ".join(f"{k} {v}" for k, v in sorted(counts.items(), key=lambda kv: -kv[1]))


def reproduction_specs(scenarios, design: str = "paper", trials: int = 10, feedback: str = "feedback") -> list:
    """The checked sweep specs (:class:`sim.sweep.SweepSpec`) of a reproduction: one per
    scenario (:class:`sim.scenarios.Scenario`), with the friction drawn within +-10 % of
    ``design``'s own mu (a preset name or a design file)."""
    from sim.sweep import spec_from_dict
    from sim.sweep.spec import load_base_design
    base, gait, _ = load_base_design(design)
    return [spec_from_dict(scenario_spec(s, design, trials, mu=base.mu, feedback=feedback, gait=gait))
            for s in scenarios]


def reproduction_configs(name: str, trials: int = 10, feedback: str = "feedback", design: str = "paper") -> list:
    """The trial configurations (:class:`sim.trial.TrialConfig`, by seed) that ``climbcap
    reproduce --trials TRIALS --feedback FEEDBACK`` runs for the scenario ``name``: the
    same start offsets, headings, frictions and obstacle layouts, for checks that run
    them with something changed."""
    from .scenarios import scenario
    from .sweep.worker import build_trial_config
    (spec,) = reproduction_specs([scenario(name)], design, trials, feedback)
    return [build_trial_config(t.config) for t in sorted(spec.plan(), key=lambda t: t.config["seed"])]


@dataclass
class ScenarioResult:
    name: str
    description: str
    paper: str
    paper_successes: tuple[int, int] | None
    trials: int
    successes: int
    interval: tuple[float, float]
    """Wilson 95 % interval of the success rate."""
    mean_time_to_cross: float | None
    """s, over the successful trials."""
    outcomes: dict[str, int]
    keys: list[str] = field(default_factory=list)
    failed_heads: tuple[float, float] | None = None
    """Lowest and highest head joint x where the failed trials ended, m (None: no failure)."""
    far_x: float | None = None
    """The obstacle's far edge, m (the head must pass it)."""
    not_results: int = 0
    """``error`` and ``diverged`` trials: in ``outcomes``, not in ``trials`` or the rate."""

    def failures_ended(self) -> str:
        """Where the failed trials' heads ended, against the far edge (markdown cell)."""
        if self.failed_heads is None:
            return "n/a"
        lo, hi = self.failed_heads
        span = f"{lo:.2f} m" if hi - lo < 0.005 else f"{lo:.2f} to {hi:.2f} m"
        return span + ("" if self.far_x is None else f" (far edge {self.far_x:.2f} m)")

    def as_dict(self) -> dict:
        return {"name": self.name, "description": self.description, "paper": self.paper,
                "paper_successes": list(self.paper_successes) if self.paper_successes else None,
                "trials": self.trials, "successes": self.successes, "wilson_95": list(self.interval),
                "mean_time_to_cross_s": self.mean_time_to_cross, "outcomes": self.outcomes,
                "not_results": self.not_results,
                "failed_heads_x_m": list(self.failed_heads) if self.failed_heads else None, "far_x_m": self.far_x}


@dataclass
class ReproductionResult:
    scenarios: list[ScenarioResult]
    out: Path
    wall_time: float
    ran: int
    skipped: int
    files: dict[str, Path] = field(default_factory=dict)
    feedback: str = "feedback"
    """The controller the feedback scenarios ran with."""

    def markdown(self) -> str:
        lines = ["| scenario | paper | simulation | Wilson 95 % | mean time to cross | outcomes | failures: head ended at |",
                 "|---|---|---|---|---|---|---|"]
        for r in self.scenarios:
            lo, hi = r.interval
            t = "n/a" if r.mean_time_to_cross is None else f"{r.mean_time_to_cross:.1f} s"
            apart = f" (+{r.not_results} not results)" if r.not_results else ""
            lines.append(f"| {r.name} ({r.description}) | {r.paper} | {r.successes} / {r.trials}{apart} | "
                         f"{100 * lo:.0f}-{100 * hi:.0f} % | {t} | {format_outcomes(r.outcomes)} | {r.failures_ended()} |")
        return "\n".join(lines)

    def as_dict(self) -> dict:
        return {"scenarios": [r.as_dict() for r in self.scenarios], "feedback_controller": self.feedback,
                "wall_time_s": self.wall_time,
                "ran": self.ran, "skipped": self.skipped, "db": str(self.out / "reproduce.db")}


def reproduce(out, *, trials: int = 10, workers: int = 1, scenarios=DEFAULT_SCENARIOS, design: str = "paper",
              plots: bool = True, progress: bool | None = None, feedback: str = "feedback") -> ReproductionResult:
    """Run (or resume) the reproduction into folder ``out``; see the module docs. ``feedback``
    is the controller of the feedback scenarios (:data:`FEEDBACK_CONTROLLERS`)."""
    from sim.sweep import make_engine, run_sweeps, wilson_interval
    from sim.sweep.report import NOT_RESULTS
    from sim.sweep.store import ResultStore

    from .scenarios import scenario
    chosen = [scenario(name) for name in scenarios]
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    db = out / "reproduce.db"
    specs = reproduction_specs(chosen, design, trials, feedback)      # all checked first
    plans = [spec.plan() for spec in specs]
    start = time.perf_counter()
    ran = skipped = 0
    engine = make_engine(workers)
    try:
        for run in run_sweeps(specs, db, engine=engine, progress=progress, plans=plans):
            ran += run.ran
            skipped += run.skipped
    finally:
        engine.close()
    results = []
    with ResultStore(db, create=False) as store:
        for s, plan in zip(chosen, plans):
            stored = [r for r in (store.row(k) for k in plan.keys) if r is not None]
            modes = [paper_outcome(s, r) for r in stored]
            outcomes = dict(Counter(modes))
            counted = [(r, mode) for r, mode in zip(stored, modes) if r["outcome"] not in NOT_RESULTS]
            rows = [r for r, _ in counted]                                     # error, diverged: apart
            wins = [r for r, mode in counted if mode == "success"]
            times = [r["time_to_success"] for r in wins if r["time_to_success"] is not None]
            heads = [r["final_head_x"] for r, mode in counted
                     if mode != "success" and r.get("final_head_x") is not None]
            far = next((r["far_x"] for r in rows if r.get("far_x") is not None), None)
            results.append(ScenarioResult(
                s.name, s.description, s.paper, s.paper_successes, len(rows), len(wins),
                tuple(wilson_interval(len(wins), len(rows))), sum(times) / len(times) if times else None,
                outcomes, [r["key"] for r in stored], (min(heads), max(heads)) if heads else None, far,
                len(stored) - len(rows)))
        result = ReproductionResult(results, out, time.perf_counter() - start, ran, skipped, feedback=feedback)
        if plots:
            result.files.update(_plots(store, results, out, specs[0].design, specs[0].gait, feedback))
    result.files["markdown"] = out / "reproduce.md"
    result.files["json"] = out / "reproduce.json"
    from controller import SIM_FEEDBACK_CHOICES
    note = "" if feedback == "feedback" else (
        f"The feedback scenarios ran with controller `{feedback}`: the paper's controller with the "
        f"simulator's choices: {SIM_FEEDBACK_CHOICES} (docs/sim_model.md).\n\n")
    result.files["markdown"].write_text("# Reproduction: paper vs simulation\n\n" + note + result.markdown() + "\n")
    result.files["json"].write_text(json.dumps(result.as_dict(), indent=2) + "\n")
    return result


def paper_outcome(scenario, row: dict) -> str:
    """A trial's outcome as the scenario's paper result reads it: ``row``'s ``outcome``,
    except that on a heap (``scenario.needs_summit``) an exit whose head never went over
    the summit (``summit_time`` None) is ``"exit, not over the summit"``."""
    if row["outcome"] == "success" and scenario.needs_summit:
        if row.get("summit_height") is None:      # recorded before the summit was
            return "exit, summit not recorded"
        if row.get("summit_time") is None:
            return "exit, not over the summit"
    return row["outcome"]


def _plots(store, results, out: Path, design, gait, feedback: str = "feedback") -> dict[str, Path]:
    import matplotlib.pyplot as plt

    from .plots import plot_decisions, save           # the Agg backend: no screen needed
    files = {}
    climbing = [r for r in results if r.name.startswith(("box-", "cylinders-", "open-loop-box-"))]
    if climbing:
        fig, axes = plt.subplots(1, len(climbing), figsize=(3.2 * len(climbing), 3.2), sharey=True, squeeze=False)
        for ax, r in zip(axes[0], climbing):
            for key in r.keys:
                series = store.series(key)
                row = store.row(key)
                if series is None:
                    continue
                x = series["centre"][:, 0] - series["centre"][0, 0]
                ax.plot(series["time"], x, color="tab:green" if row["success"] else "tab:red", lw=0.8)
            ax.set_title(f"{r.name}\n{r.successes}/{r.trials} (paper: {r.paper})", fontsize=8)
            ax.set_xlabel("time (s)")
        axes[0][0].set_ylabel("forward displacement (m)")
        fig.suptitle("Fig. 9B style: green = success, red = failure", fontsize=9)
        fig.tight_layout()
        files["fig9"] = save(fig, out / "fig9_displacement.png", dpi=110)
    if any(r.name == "box-15" for r in results):
        from .scenarios import scenario
        from .trial import run_trial
        # the reproduced design, through all 14 cycles: the segments behind the head climb
        # after it passes the far edge, and Fig. 8 shows the floating index walk to the tail
        config = dataclasses.replace(scenario("box-15").trial(design, gait, seed=0), controller=feedback)
        trial = run_trial(config, through=True)
        events = [] if trial.time_to_success is None else [("head past the far edge", trial.time_to_success)]
        files["fig8"] = save(plot_decisions(trial.log, trial.series, events=events), out / "fig8_box15.png")
    return files
