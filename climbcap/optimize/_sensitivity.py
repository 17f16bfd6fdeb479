"""dH_max/dp for every design and gait parameter, by automatic differentiation."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from ..design import RobotDesign
from ..errors import ClimbcapError
from ..gait import PAPER_GAIT, GaitParameters
from ..symbolic import DESIGN_PARAMETERS, GAIT_PARAMETERS, PARAMETERS, parameter_values
from ._exact import WALK_STEPS, bounds_function

__all__ = ["Sensitivities", "sensitivities", "QUANTITIES", "SensitivityError"]


class SensitivityError(ClimbcapError, ValueError):
    """The bounds cannot be differentiated at this design and gait."""

QUANTITIES = ("H_max", "b1", "H_prime", "h0", "L_c", "L_h", "L")
"""The bounds whose derivatives :func:`sensitivities` returns (all m)."""

_UNITS = {"masses": "kg", "mu": "", "stall_torque": "N m", "wave_number": "",
          "duty_factor": ""}


def unit_of(name: str) -> str:
    """SI unit of a parameter (m, kg, rad, N m or dimensionless '')."""
    if name in GAIT_PARAMETERS:
        return _UNITS.get(name, "rad")
    return _UNITS.get(name.split(".")[0], "m")


@dataclass(frozen=True)
class Sensitivities:
    """Derivatives of the bounds with respect to every parameter at one design and gait.

    ``gradient[q][p]``: d q / d p for q in :data:`QUANTITIES` (m per unit of p, units in
    ``units``); ``values``: the bounds there (m); ``parameters``: each parameter's value.
    The bounds are piecewise smooth (maxima over the cycle, the rest's contacts), so these
    are the derivatives of the piece the design stands on.
    """

    parameters: dict
    units: dict
    values: dict
    gradient: dict

    def of(self, quantity: str = "H_max") -> dict:
        return self.gradient[quantity]

    def ranked(self, quantity: str = "H_max", relative: float = 0.1) -> list[tuple[str, float, float]]:
        """(name, derivative, change of ``quantity`` for a ``relative`` change of the
        parameter, m), largest effect first; parameters at 0 are moved by ``relative`` of
        their unit instead (0.1 rad, 0.1 kg, ...)."""
        rows = []
        for name, dq in self.gradient[quantity].items():
            step = relative * (abs(self.parameters[name]) or 1.0)
            rows.append((name, dq, dq * step))
        return sorted(rows, key=lambda r: -abs(r[2]))

    def as_dict(self) -> dict:
        return {"parameters": self.parameters, "units": self.units, "values": self.values,
                "gradient": self.gradient}


@lru_cache(maxsize=16)
def _jacobian_function(N: int, electronics_segment: int, mirror: bool, samples: int,
                       top_angle: float) -> ca.Function:
    d = ca.MX.sym("design", len(DESIGN_PARAMETERS))
    g = ca.MX.sym("gait", len(GAIT_PARAMETERS))
    F = bounds_function(N, electronics_segment, mirror, samples, top_angle)
    out = dict(zip(F.name_out(), F(d, g)))
    q = ca.vertcat(*[out[k] for k in QUANTITIES])
    return ca.Function("bounds_jacobian", [d, g], [q, ca.jacobian(q, ca.vertcat(d, g)), out["settled"]])


def sensitivities(design: RobotDesign, gait: GaitParameters = PAPER_GAIT, *,
                  samples: int = 24) -> Sensitivities:
    """d(H_max, b1, H', h0, L_c, L_h, L)/dp for every continuous design and gait
    parameter (:data:`climbcap.symbolic.PARAMETERS`), exact on the current piece: the
    supports, the phase of each maximum and the binding bound of the point given. Where
    pieces meet (a foot exactly at lift-off, as with xi = 1 and D = 0.5, ties with the
    stance feet as a support) the slope is that tie's, which may hold on neither side."""
    top = min(math.pi / 2, design.limits.body_pitch[1])
    J = _jacobian_function(design.n_segments, design.masses.electronics_segment, gait.mirror,
                           samples, top)
    values, jac, settled = J(parameter_values(design, gait, DESIGN_PARAMETERS),
                             parameter_values(design, gait, GAIT_PARAMETERS))
    if float(settled) < 0.5:
        raise SensitivityError(f"the bounds cannot be differentiated at this design and gait: at some "
                               f"phase the rigid rest takes more than {WALK_STEPS} tips about its support "
                               f"edges to settle, more than the differentiable bounds replay, so their "
                               f"pose (and H_max {100 * float(values[0]):.2f} cm) is not the model's")
    values, jac = np.asarray(values).ravel(), np.asarray(jac)
    params = dict(zip(PARAMETERS, map(float, parameter_values(design, gait))))
    return Sensitivities(
        parameters=params, units={n: unit_of(n) for n in PARAMETERS},
        values=dict(zip(QUANTITIES, map(float, values))),
        gradient={q: dict(zip(PARAMETERS, map(float, jac[i]))) for i, q in enumerate(QUANTITIES)})
