"""Sweeps: many simulated trials over a grid of obstacle heights, controllers, seeds,
friction and design parameters, stored durably and reported against the predicted bound.

* :mod:`~sim.sweep.spec`: the spec (TOML) and the plan of trials it expands to;
* :mod:`~sim.sweep.keys`: a trial's key, the hash of its full configuration;
* :mod:`~sim.sweep.worker`: one trial from its configuration (in any process);
* :mod:`~sim.sweep.engines`: serial, process pool and Dask execution;
* :mod:`~sim.sweep.store`: the SQLite store (one row per finished trial) and series;
* :mod:`~sim.sweep.runner`: :func:`run_sweep` (plan, skip what is done, run, commit) and
  :func:`run_sweeps` (several sweeps as one batch on one engine, the longest trials first);
* :mod:`~sim.sweep.stats`: Wilson intervals and the logistic fit;
* :mod:`~sim.sweep.probabilistic`: the Monte Carlo bound P(climb h) = P(H_max >= h);
* :mod:`~sim.sweep.report`: markdown, JSON and PNG reports;
* :mod:`~sim.sweep.export`: CSV and Parquet export (pandas);
* :mod:`~sim.sweep.cli`: ``climbcap sweep``, ``climbcap results export``, ``climbcap report``.

Names load on first use, so ``import sim.sweep`` (and the command line's parser)
does not import MuJoCo, Pinocchio, Dask or pandas.
"""

from __future__ import annotations

from climbcap._lazy import lazy_namespace

_EXPORTS = {
    "spec": ("SweepSpecError", "SweepSpec", "Axis", "BoundSpec", "Plan", "PlannedTrial",
             "load_spec", "spec_from_dict"),
    "keys": ("canonical_json", "trial_key", "current_versions"),
    "worker": ("run_one", "build_trial_config"),
    "engines": ("Task", "SerialEngine", "ProcessEngine", "DaskEngine", "EngineError", "make_engine"),
    "store": ("ResultStore", "SweepStoreError"),
    "runner": ("SweepRun", "run_sweep", "run_sweeps"),
    "stats": ("wilson_interval", "fit_logistic", "LogisticFit", "simulated_limit"),
    "probabilistic": ("BoundDistribution", "bound_distribution", "p_climb"),
    "report": ("SweepReport", "build_report"),
    "export": ("results_frame", "export_results"),
}
__all__ = lazy_namespace(__name__, globals(), _EXPORTS)
