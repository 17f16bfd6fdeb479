"""Trial keys: a SHA-256 of the canonical JSON of a trial's full configuration and the
versions that ran it.

The configuration (see :mod:`sim.sweep.spec`) holds the design as a dict
(``dataclasses.asdict``), the gait, the obstacle spec string (None: flat ground), the
controller, seed, cycles, start offsets, control rate and the MuJoCo settings
(``dataclasses.asdict(SimSettings)``). The versions are climbcap's ``__version__``,
``mujoco.__version__``, the trial's outcome rules (:data:`sim.outcomes.OUTCOME_RULES`)
and the named controllers' revision (:data:`controller.CONTROLLER_REVISION`): simulation
is bit-reproducible only within one MuJoCo version, a result is judged by the rules of
its day, and a controller name means what it did then, so a new version, rule or
controller revision is a new trial.

Canonical JSON: keys sorted, no whitespace, ASCII, tuples as lists, floats written by
``repr`` (exact round trip), ``-0.0`` as ``0.0``; NaN and infinities are refused.
"""

from __future__ import annotations

import hashlib
import json
import math

__all__ = ["canonical_json", "normalized", "trial_key", "current_versions"]


def normalized(obj):
    """``obj`` with tuples as lists, numpy scalars as Python numbers and -0.0 as 0.0
    (what its canonical JSON reads back to)."""
    if isinstance(obj, dict):
        return {str(k): normalized(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [normalized(v) for v in obj]
    if hasattr(obj, "item") and not isinstance(obj, (str, bytes)):   # numpy scalar
        obj = obj.item()
    if isinstance(obj, float):
        if not math.isfinite(obj):
            raise ValueError(f"a trial configuration must hold finite numbers, got {obj!r}")
        return obj + 0.0          # -0.0 -> 0.0
    return obj


def canonical_json(obj) -> str:
    """The canonical JSON text of ``obj`` (see module docs)."""
    return json.dumps(normalized(obj), sort_keys=True, separators=(",", ":"), ensure_ascii=True,
                      allow_nan=False)


def trial_key(config: dict, versions: dict) -> str:
    """Hex SHA-256 of the canonical JSON of ``{"config": config, "versions": versions}``."""
    text = canonical_json({"config": config, "versions": versions})
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def current_versions() -> dict:
    """``{"climbcap": ..., "mujoco": ..., "trial_rules": ...}`` of this process
    (:func:`sim.trial.versions`; imports MuJoCo)."""
    from sim.trial import versions
    return versions()
