"""Exceptions raised by climbcap. Every message names the field or the cause."""

from __future__ import annotations

__all__ = ["ClimbcapError", "DesignError", "DesignFileError", "RestPoseError"]


class ClimbcapError(Exception):
    """Base class of every error climbcap raises on purpose."""


class DesignError(ClimbcapError, ValueError):
    """A robot design or gait violates a rule.

    ``field`` is the dotted name of the offending field (``"legs.length"``),
    ``value`` the value given; the message states the rule.
    """

    def __init__(self, field: str, message: str, value: object = None):
        self.field = field
        self.value = value
        super().__init__(f"{field} {message}")


class DesignFileError(ClimbcapError, ValueError):
    """A design file is missing, unreadable or malformed (syntax, type, unknown key)."""

    def __init__(self, path: object, message: str):
        self.path = path
        super().__init__(f"{path}: {message}")


class RestPoseError(ClimbcapError, RuntimeError):
    """The robot cannot rest on flat ground in the requested configuration."""
