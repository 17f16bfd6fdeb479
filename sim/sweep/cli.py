"""``climbcap sweep``, ``climbcap results export`` and ``climbcap report``.

Registered by :func:`climbcap.cli.build_parser` through :func:`add_sweep_parsers`. This
module imports only the standard library at load time: MuJoCo, Pinocchio, Dask and pandas
load when a command runs. Every bad input (spec, database, option) is a
:class:`climbcap.errors.ClimbcapError`: exit status 2 and one line on stderr, found before
any trial starts.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["add_sweep_parsers"]

_SWEEP_DESCRIPTION = """\
Run every trial of a sweep spec (TOML: a base design, a scenario, and axes such as obstacle
height, controller, seed, friction, gait and design fields; see docs/sweep_example.toml)
and commit each finished trial to a SQLite database, keyed by a hash of its full
configuration and the climbcap and MuJoCo versions. Running the same command again
resumes: trials already in the database are skipped, so a killed sweep loses and repeats
nothing."""

_SWEEP_EPILOG = """\
engines:
  --workers N        a process pool of N workers (-1: every core, the default; 1: serial,
                     in this process)
  --dask-local N     a Dask LocalCluster of N single-thread worker processes
  --scheduler ADDR   a running Dask scheduler, e.g. tcp://10.0.0.5:8786

outputs: the database (default: SPEC_NAME.db in the current folder) and the trials' time
series beside it in DB.series/ (one compressed .npz per trial). A trial that raises (an
invalid design value, an obstacle that does not build) is recorded as outcome "error"
with the message and the sweep goes on; "diverged" trials are kept apart too.
Then: climbcap report DB, climbcap results export DB --csv out.csv."""

_REPORT_DESCRIPTION = """\
Success rate vs obstacle height per controller (and per every other grid axis) with
Wilson 95 % intervals, the simulated limit (highest height with >= 50 % success), a
logistic fit's H50 (or why it is degenerate), and the predicted H_max of
climbcap.bounds.analyze beside them; with distributions for design fields (--mu,
--tolerance, the spec's [bound] table, or the sweep's own drawn design axes) the
probabilistic bound P(climb h) = P(H_max >= h) too. Writes PREFIX.md, PREFIX.json and
PREFIX.png and prints the markdown."""


def add_sweep_parsers(subparsers) -> None:
    """Add ``sweep``, ``results`` (``export``) and ``report`` to ``subparsers``."""
    p = subparsers.add_parser("sweep", help="run a sweep of simulated trials into a results database",
                              description=_SWEEP_DESCRIPTION, epilog=_SWEEP_EPILOG,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("spec", help="sweep spec (TOML)")
    p.add_argument("--out", "--db", dest="db", metavar="PATH",
                   help="results database (default: SPEC_NAME.db here); --db is the same")
    p.add_argument("--workers", metavar="N", help="process-pool workers; -1 every core (default), 1 serial")
    p.add_argument("--dask-local", metavar="N", help="run on a new Dask LocalCluster of N workers")
    p.add_argument("--scheduler", metavar="ADDR", help="run on the Dask scheduler at ADDR (tcp://host:port)")
    p.add_argument("--retry-errors", action="store_true",
                   help="run again the trials recorded as errors (their rows are replaced)")
    p.add_argument("--dry-run", action="store_true", help="print the plan and what is already done; run nothing")
    bar = p.add_mutually_exclusive_group()
    bar.add_argument("--progress", dest="progress", action="store_true", default=None,
                     help="show the progress bar (default: when stderr is a terminal)")
    bar.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=_cmd_sweep)

    r = subparsers.add_parser("results", help="results databases: export",
                              description="Work with a sweep's results database.")
    rsub = r.add_subparsers(dest="results_command", metavar="ACTION", required=True)
    e = rsub.add_parser("export", help="export the trials to CSV or Parquet",
                        description="One row per trial: its axis values, outcome, reason, metrics, "
                                    "bookkeeping and configuration (JSON) (pandas; pyarrow for Parquet).")
    e.add_argument("db", help="results database")
    e.add_argument("--csv", metavar="FILE", help="write CSV (give this or --parquet)")
    e.add_argument("--parquet", metavar="FILE", help="write Parquet (give this or --csv)")
    e.set_defaults(func=_cmd_export)

    q = subparsers.add_parser("report", help="success rate vs height beside the predicted bound",
                              description=_REPORT_DESCRIPTION,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    q.add_argument("db", help="results database")
    q.add_argument("-o", "--output", metavar="PREFIX",
                   help="write PREFIX.md, PREFIX.json, PREFIX.png (default: DB_NAME_report beside DB)")
    q.add_argument("--by", metavar="AXES",
                   help="comma-separated grid axes to group by (default: every grid axis with several "
                        "values but height and seed); trials are pooled over the others")
    q.add_argument("--mu", metavar="DIST", help="friction distribution for the probabilistic bound, "
                                                "e.g. 'uniform(0.45,0.55)'")
    q.add_argument("--tolerance", metavar="PATH=DIST", action="append", default=[],
                   help="a design field's distribution for the bound, e.g. 'legs.length=normal(0.08,0.001)' "
                        "(repeatable)")
    q.add_argument("--samples", metavar="N", help="Monte Carlo draws of the bound (default 200)")
    q.add_argument("--rng", metavar="SEED", help="seed of the bound's draws (default 0)")
    q.add_argument("--json", action="store_true", help="print the JSON instead of the markdown")
    q.add_argument("--no-plot", action="store_true", help="skip the PNG")
    q.set_defaults(func=_cmd_report)


# ------------------------------------------------------------------ input checks
def _error(message: str):
    from climbcap.errors import ClimbcapError
    return ClimbcapError(message)


def _int(flag: str, text, *, low: int, allow_minus_one: bool = False) -> int:
    try:
        value = int(text)
    except (TypeError, ValueError):
        value = None
    if value is None or not (value >= low or (allow_minus_one and value == -1)):
        extra = ", or -1 for every core" if allow_minus_one else ""
        raise _error(f"{flag} must be an integer >= {low}{extra}, got {text!r}")
    return value


def _engine(args):
    from .engines import make_engine
    given = [f for f, v in (("--workers", args.workers), ("--dask-local", args.dask_local),
                            ("--scheduler", args.scheduler)) if v is not None]
    if len(given) > 1:
        raise _error(f"{' and '.join(given)}: give one engine")
    if args.scheduler is not None:
        if not args.scheduler.strip():
            raise _error("--scheduler needs an address, e.g. tcp://host:8786")
        return lambda: make_engine(scheduler=args.scheduler.strip())
    if args.dask_local is not None:
        n = _int("--dask-local", args.dask_local, low=1, allow_minus_one=True)
        return lambda: make_engine(dask_local=n)
    n = _int("--workers", args.workers if args.workers is not None else "-1", low=1, allow_minus_one=True)
    return lambda: make_engine(n)


def _cm(x) -> str:
    return "n/a" if x is None else f"{100 * x:.1f} cm"


# ------------------------------------------------------------------ commands
def _cmd_sweep(args) -> int:
    import json

    from .spec import load_spec
    from .store import ResultStore, SweepStoreError
    engine_factory = _engine(args)
    spec = load_spec(args.spec)
    plan = spec.plan()
    db = Path(args.db) if args.db is not None else Path(f"{Path(args.spec).stem}.db")
    if db.is_dir():
        raise SweepStoreError(db, "is a directory; give a database file name, e.g. --db results.db")
    if not db.parent.is_dir():
        raise SweepStoreError(db, f"directory {db.parent} does not exist")
    if plan.problems:
        first = plan.problems[0].problem[1]
        print(f"climbcap: warning: {len(plan.problems)} of {len(plan)} planned trials have invalid "
              f"parameters and will be recorded as errors (first: {first})", file=sys.stderr)
    if args.dry_run:
        done = set()
        if db.exists():
            with ResultStore(db, create=False) as store:
                done = store.keys() - (store.error_keys() if args.retry_errors else set())
        have = sum(1 for t in plan if t.key in done)
        print(f'sweep "{spec.name}": {plan.describe()}; {have} already in {db}, {len(plan) - have} to run')
        return 0
    from .runner import run_sweep
    engine = engine_factory()
    try:
        try:
            summary = run_sweep(spec, db, engine=engine, progress=args.progress,
                                retry_errors=args.retry_errors, plan=plan)
        except KeyboardInterrupt:
            with ResultStore(db, create=False) as store:
                n = sum(1 for k in store.keys() if k in set(plan.keys))
            print(f"interrupted: {n} of {len(plan)} trials are in {db}; run the same command again "
                  f"to resume", file=sys.stderr)
            return 130
    finally:
        engine.close()
    if args.json:
        print(json.dumps(summary.as_dict(), indent=2))
        return 0
    counts = ", ".join(f"{k} {v}" for k, v in sorted(summary.outcomes.items())) or "nothing to run"
    print(f'sweep "{spec.name}": {plan.describe()}')
    print(f"  {summary.skipped} already in {db}, {summary.ran} ran in {summary.wall_time:.1f} s on "
          f"{summary.engine}: {counts}")
    if summary.errors:
        print(f"  {len(summary.errors)} error{'s' if len(summary.errors) != 1 else ''} "
              f"(first: {summary.errors[0][1]})")
    print(f"  results: {db} (series in {db.name}.series/); next: climbcap report {db}")
    return 0


def _cmd_export(args) -> int:
    from .export import export_results
    out = export_results(args.db, csv=args.csv, parquet=args.parquet)
    print(f"wrote {out}", file=sys.stderr)
    return 0


def _dist(flag: str, text: str):
    from sim.distributions import parse_value
    try:
        return parse_value(text)
    except ValueError as exc:
        raise _error(f"{flag}: cannot read {text!r}: {exc}") from None


def _cmd_report(args) -> int:
    import json

    from .report import build_report
    bound = {}
    if args.mu is not None:
        bound["mu"] = _dist("--mu", args.mu)
    for item in args.tolerance:
        path, sep, text = item.partition("=")
        path = path.strip()
        if not sep or not path:
            raise _error(f"--tolerance must be PATH=DIST, e.g. legs.length=normal(0.08,0.001), got {item!r}")
        from .spec import _design_fields
        fields = _design_fields()
        if fields.get(path) != "float":
            raise _error(f"--tolerance {path}: not a real-valued design field (e.g. mu, legs.length, "
                         f"body.segment_pitch)")
        if path in bound:
            raise _error(f"--tolerance {path}: given twice")
        bound[path] = _dist(f"--tolerance {path}", text.strip())
    samples = _int("--samples", args.samples, low=1) if args.samples is not None else None
    rng = _int("--rng", args.rng, low=0) if args.rng is not None else None
    by = None
    if args.by is not None:
        by = [a.strip() for a in args.by.split(",") if a.strip()]
    db = Path(args.db)
    report = build_report(db, by=by, bound=bound or None, samples=samples, rng=rng)
    prefix = Path(args.output) if args.output else db.with_name(f"{db.stem}_report")
    if not prefix.parent.is_dir():
        raise _error(f"{prefix}: directory {prefix.parent} does not exist")
    paths = report.write(prefix, plot=not args.no_plot)
    if args.json:
        print(json.dumps(report.as_dict(), indent=2, allow_nan=False))
    else:
        print(report.markdown(), end="")
    print(f"wrote {', '.join(str(p) for p in paths)}", file=sys.stderr)
    return 0
