"""CasADi optimization of gait and design against the climbing bounds (exact derivatives).

``optimize_gait`` finds the gait that maximizes H_max while the robot stays statically
stable and within its joints; ``optimize_design`` the design change that buys the most
height within a mass budget; ``sensitivities`` gives dH_max/dp for every design and gait
parameter. Results are :class:`OptimizeResult` objects.
"""

from ._api import (DEFAULT_DESIGN_VARY, DEFAULT_GAIT_VARY, DEFAULT_MARGIN, PAPER_VERTICAL_LIMIT,
                   design_bounds, gait_bounds, optimize_design, optimize_gait)
from ._result import ActiveConstraint, OptimizeResult
from ._search import OptimizationError
from ._sensitivity import QUANTITIES, Sensitivities, sensitivities

__all__ = ["optimize_gait", "optimize_design", "OptimizeResult", "ActiveConstraint",
           "OptimizationError", "gait_bounds", "design_bounds", "DEFAULT_GAIT_VARY",
           "DEFAULT_DESIGN_VARY", "DEFAULT_MARGIN", "PAPER_VERTICAL_LIMIT", "sensitivities",
           "Sensitivities", "QUANTITIES"]
