"""Parameter values that are constants or distributions resolved with an rng.

In the manner of dm_control's ``composer.variation``: an obstacle (or any other
randomisable object) stores either a number or a :class:`Distribution` in each numeric
field, and :func:`resolve` turns it into a float with a random generator. Exact geometry
tests (constants) and randomised sweeps (distributions) thus share one code path.

``rng`` is everywhere an int seed, a :class:`numpy.random.Generator` (used as is, so a
sequence of draws continues on it), a :class:`numpy.random.SeedSequence`, or ``None``
(fresh OS entropy: not reproducible). See :func:`as_generator`.

Text form (used by obstacle spec strings, :func:`parse_value` / :func:`format_value`)::

    0.15                      constant
    uniform(0.05,0.15)        Uniform(low, high)          also U(...)
    normal(0.15,0.01)         Normal(mean, std)           also N(...)
    normal(0.15,0.01,0.1,0.2) Normal(mean, std, low, high), clipped to [low, high]
    choice(0.1,0.15,0.2)      Choice(values)              also C(...)
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Union

import numpy as np

__all__ = [
    "Distribution", "Uniform", "Normal", "Choice", "Value",
    "as_generator", "resolve", "is_distribution", "support", "parse_value", "format_value",
]


def _finite(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return value


def _num(x: float) -> str:
    """Shortest text that parses back to exactly ``x``."""
    return repr(float(x))


class Distribution:
    """Base class: a random scalar. Subclasses are frozen dataclasses (hashable, compare
    by value) with :meth:`sample`, :meth:`support` and :meth:`to_spec`."""

    def sample(self, rng: np.random.Generator) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    def support(self) -> tuple[float, float]:  # pragma: no cover - abstract
        """Smallest interval ``(lo, hi)`` holding every draw (may be infinite)."""
        raise NotImplementedError

    def to_spec(self) -> str:  # pragma: no cover - abstract
        raise NotImplementedError

    def __str__(self) -> str:
        return self.to_spec()


@dataclass(frozen=True)
class Uniform(Distribution):
    """Uniform on ``[low, high)``; requires ``low < high``."""

    low: float
    high: float

    def __post_init__(self):
        object.__setattr__(self, "low", _finite("Uniform.low", self.low))
        object.__setattr__(self, "high", _finite("Uniform.high", self.high))
        if not self.low < self.high:
            raise ValueError(f"Uniform.low must be < Uniform.high, got low={self.low!r}, "
                             f"high={self.high!r}")

    def sample(self, rng: np.random.Generator) -> float:
        return float(rng.uniform(self.low, self.high))

    def support(self) -> tuple[float, float]:
        return (self.low, self.high)

    def to_spec(self) -> str:
        return f"uniform({_num(self.low)},{_num(self.high)})"


@dataclass(frozen=True)
class Normal(Distribution):
    """Normal(mean, std), draws clipped to ``[low, high]`` where given (``None``: unbounded).

    Clipping (not truncation): a draw beyond a bound is the bound itself.
    """

    mean: float
    std: float
    low: float | None = None
    high: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "mean", _finite("Normal.mean", self.mean))
        object.__setattr__(self, "std", _finite("Normal.std", self.std))
        if self.std < 0:
            raise ValueError(f"Normal.std must be >= 0, got {self.std!r}")
        for name in ("low", "high"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, _finite(f"Normal.{name}", v))
        if self.low is not None and self.high is not None and not self.low < self.high:
            raise ValueError(f"Normal.low must be < Normal.high, got low={self.low!r}, "
                             f"high={self.high!r}")

    def sample(self, rng: np.random.Generator) -> float:
        x = float(rng.normal(self.mean, self.std))
        if self.low is not None:
            x = max(x, self.low)
        if self.high is not None:
            x = min(x, self.high)
        return x

    def support(self) -> tuple[float, float]:
        lo = -math.inf if self.low is None else self.low
        hi = math.inf if self.high is None else self.high
        if self.std == 0:  # a point mass (clipped)
            m = min(max(self.mean, lo), hi)
            return (m, m)
        return (lo, hi)

    def to_spec(self) -> str:
        args = [_num(self.mean), _num(self.std)]
        if self.low is not None or self.high is not None:
            args += ["none" if self.low is None else _num(self.low),
                     "none" if self.high is None else _num(self.high)]
        return f"normal({','.join(args)})"


@dataclass(frozen=True)
class Choice(Distribution):
    """One of ``values``, each equally likely."""

    values: tuple[float, ...]

    def __post_init__(self):
        vals = self.values
        if isinstance(vals, (str, bytes)) or not hasattr(vals, "__iter__"):
            raise ValueError(f"Choice.values must be a sequence of numbers, got {vals!r}")
        vals = tuple(_finite(f"Choice.values[{i}]", v) for i, v in enumerate(vals))
        if not vals:
            raise ValueError("Choice.values must not be empty")
        object.__setattr__(self, "values", vals)

    def sample(self, rng: np.random.Generator) -> float:
        return self.values[int(rng.integers(len(self.values)))]

    def support(self) -> tuple[float, float]:
        return (min(self.values), max(self.values))

    def to_spec(self) -> str:
        return f"choice({','.join(_num(v) for v in self.values)})"


Value = Union[float, int, Distribution]
"""A parameter value: a constant or a :class:`Distribution`."""


def as_generator(rng=None) -> np.random.Generator:
    """A :class:`numpy.random.Generator` from ``rng``.

    int (>= 0) or SeedSequence: a new generator seeded with it; Generator: returned as is;
    None: a generator from fresh OS entropy (not reproducible).
    """
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None or isinstance(rng, np.random.SeedSequence):
        return np.random.default_rng(rng)
    if isinstance(rng, bool) or not isinstance(rng, (int, np.integer)):
        raise ValueError(f"rng must be an int seed, a numpy Generator, a SeedSequence or None, "
                         f"got {rng!r}")
    if rng < 0:
        raise ValueError(f"rng seed must be >= 0, got {rng!r}")
    return np.random.default_rng(int(rng))


def is_distribution(value) -> bool:
    return isinstance(value, Distribution)


def support(value: Value) -> tuple[float, float]:
    """``(lo, hi)`` of every value ``value`` can resolve to (a constant: ``(v, v)``)."""
    if isinstance(value, Distribution):
        return value.support()
    v = _finite("value", value)
    return (v, v)


def resolve(value: Value, rng=None) -> float:
    """``value`` as a float: a constant as is, a distribution drawn once with ``rng``.

    For several draws from one stream pass a Generator (an int seed restarts the stream
    on every call).
    """
    if isinstance(value, Distribution):
        return float(value.sample(as_generator(rng)))
    return _finite("value", value)


# --------------------------------------------------------------------------- text form

_CALL = re.compile(r"^\s*([A-Za-z]+)\s*\((.*)\)\s*$", re.S)
_NAMES = {"uniform": "uniform", "u": "uniform", "normal": "normal", "n": "normal",
          "choice": "choice", "c": "choice"}


def _parse_number(text: str, what: str) -> float:
    t = text.strip()
    try:
        x = float(t)
    except ValueError:
        raise ValueError(f"{what}: cannot read {t!r} as a number") from None
    if not math.isfinite(x):
        raise ValueError(f"{what} must be finite, got {t!r}")
    return x


def parse_value(text: str) -> float | Distribution:
    """A constant or a distribution from its text form (see the module docstring)."""
    if not isinstance(text, str):
        raise ValueError(f"expected a string, got {text!r}")
    m = _CALL.match(text)
    if m is None:
        return _parse_number(text, "value")
    fname = m.group(1).lower()
    if fname not in _NAMES:
        raise ValueError(f"unknown distribution {m.group(1)!r}; known: uniform(low,high), "
                         f"normal(mean,std[,low,high]), choice(v1,v2,...)")
    kind = _NAMES[fname]
    args = [a.strip() for a in m.group(2).split(",")]
    if args == [""]:
        args = []
    if kind == "uniform":
        if len(args) != 2:
            raise ValueError(f"uniform takes 2 arguments (low,high), got {len(args)} in {text!r}")
        return Uniform(_parse_number(args[0], "uniform low"), _parse_number(args[1], "uniform high"))
    if kind == "normal":
        if len(args) not in (2, 3, 4):
            raise ValueError(f"normal takes 2 to 4 arguments (mean,std[,low,high]), got "
                             f"{len(args)} in {text!r}")
        bounds = [None if a.lower() in ("none", "") else _parse_number(a, "normal bound")
                  for a in args[2:]]
        return Normal(_parse_number(args[0], "normal mean"), _parse_number(args[1], "normal std"),
                      *bounds)
    if not args:
        raise ValueError(f"choice needs at least one value, got {text!r}")
    return Choice(tuple(_parse_number(a, "choice value") for a in args))


def format_value(value: Value) -> str:
    """Text form of a constant or distribution; :func:`parse_value` reads it back exactly."""
    if isinstance(value, Distribution):
        return value.to_spec()
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return str(int(value))
    return _num(value)
