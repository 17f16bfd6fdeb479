"""Shared fixtures for climbcap tests; Hypothesis strategies live in strategies.py."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, settings

from climbcap import RobotDesign
from climbcap.presets import preset

settings.register_profile("default", deadline=None,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
settings.load_profile("default")


@pytest.fixture(scope="session")
def paper() -> RobotDesign:
    return preset("paper")
