"""CasADi optimization of gait and design against the climbing bounds (exact derivatives).

* :func:`optimize_gait`: the gait that maximizes H_max while the robot stays statically
  stable and within its joints;
* :func:`optimize_design`: the design change that buys the most height within a mass
  budget (segment counts by enumeration);
* :func:`sensitivities`: dH_max/dp for every design and gait parameter;

results are :class:`OptimizeResult` and :class:`Sensitivities` objects. The bounds are one
CasADi function (:mod:`._exact`) equal to the Pinocchio numbers; names load on first use,
so the command line's parser does not import CasADi.
"""

from __future__ import annotations

from .._lazy import lazy_namespace

_EXPORTS = {
    "_api": ("optimize_gait", "optimize_design", "gait_bounds", "design_bounds",
             "DEFAULT_GAIT_VARY", "DEFAULT_DESIGN_VARY", "DEFAULT_MARGIN", "PAPER_VERTICAL_LIMIT"),
    "_result": ("OptimizeResult", "ActiveConstraint"),
    "_search": ("OptimizationError",),
    "_sensitivity": ("sensitivities", "Sensitivities", "QUANTITIES", "SensitivityError"),
}

__all__ = lazy_namespace(__name__, globals(), _EXPORTS)
