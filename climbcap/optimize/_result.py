"""The result of an optimization, in the manner of ``scipy.optimize.OptimizeResult``."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..bounds import ClimbingBounds
from ..design import RobotDesign
from ..gait import GaitParameters

__all__ = ["ActiveConstraint", "OptimizeResult"]


@dataclass(frozen=True)
class ActiveConstraint:
    """A constraint that holds with equality at the optimum.

    ``multiplier`` is the shadow price ``d objective / d bound`` (objective units per
    constraint unit, e.g. m of H_max per m of required margin: negative for a lower bound
    that binds, positive for an upper one), from IPOPT's multipliers.
    """

    name: str
    detail: str
    value: float
    bound: float
    multiplier: float
    unit: str

    def as_dict(self) -> dict:
        return dict(vars(self))


@dataclass
class OptimizeResult:
    """Optimum and everything about how it was found.

    ``x``: the varied parameters at the optimum (SI units); ``design``/``gait``: the
    optimized robot; ``bounds``: every term of the bounds there, recomputed by
    :func:`climbcap.bounds.climbing_bounds` (Pinocchio), which is the figure reported;
    ``objective``: the optimizer's own value (H_max, or H_max per kg), equal to the
    Pinocchio figure to rounding; ``start``: the varied parameters before, with
    ``H_max_start``; ``active``: binding constraints with their multipliers;
    ``status``: ``"optimal"``, ``"infeasible"`` or ``"failed"``, and ``message`` says why.
    """

    kind: str
    success: bool
    status: str
    message: str
    x: dict
    design: RobotDesign
    gait: GaitParameters
    bounds: ClimbingBounds | None
    objective: float
    objective_name: str
    min_margin: float
    required_margin: float
    start: dict
    H_max_start: float
    active: list = field(default_factory=list)
    iterations: int = 0
    solves: int = 0
    time: float = 0.0
    versions: dict = field(default_factory=dict)

    @property
    def H_max(self) -> float:
        return float("nan") if self.bounds is None else self.bounds.H_max

    @property
    def binding(self) -> list[str]:
        """Names of the binding constraints (``b1``/``b2`` say which bound sets H_max)."""
        return [c.name for c in self.active]

    def as_dict(self) -> dict:
        from ..design_io import design_to_dict
        return {"kind": self.kind, "success": self.success, "status": self.status,
                "message": self.message, "x": self.x, "H_max": self.H_max,
                "objective": self.objective, "objective_name": self.objective_name,
                "bounds": None if self.bounds is None else self.bounds.as_dict(),
                "min_margin": self.min_margin, "required_margin": self.required_margin,
                "start": self.start, "H_max_start": self.H_max_start,
                "active": [c.as_dict() for c in self.active], "iterations": self.iterations,
                "solves": self.solves, "time": self.time,
                "design": design_to_dict(self.design), "gait": dict(vars(self.gait)),
                "versions": self.versions}

    def __repr__(self) -> str:
        x = ", ".join(f"{k}={v:.6g}" for k, v in self.x.items())
        return (f"OptimizeResult({self.kind}: {self.status}, H_max={self.H_max:.6g} m, {x}, "
                f"binding={self.binding}, iterations={self.iterations}, solves={self.solves}, "
                f"time={self.time:.3f} s)")
