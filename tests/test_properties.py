"""Laws of the climbing bounds over the valid design space (Hypothesis)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from climbcap import PAPER_GAIT
from climbcap.bounds import analyze, climbing_bounds, friction_bound

from strategies import designs

LENGTH_TERMS = ("h0", "L_c", "L_h", "L", "H_prime", "b1", "b2", "H_max")


@settings(max_examples=300)
@given(designs())
def test_every_bound_is_finite_positive_and_hmax_is_the_smaller(design):
    report = analyze(design)
    b = report.bounds
    for name in LENGTH_TERMS:
        value = getattr(b, name)
        assert math.isfinite(value) and value > 0, (name, value)
    assert b.H_max <= b.b1 and b.H_max <= b.b2
    assert b.H_max == (b.b1 if b.binding == "b1" else b.b2)
    assert b.h0 >= design.head_joint_height - 1e-12 or b.h0 > 0
    assert np.all(np.isfinite(report.stability.margin))


@settings(max_examples=200)
@given(st.floats(0.01, 5.0), st.floats(0.01, 5.0), st.floats(0.1, 3.0))
def test_friction_bound_strictly_increases_in_mu_and_L(mu1, mu2, length):
    lo, hi = sorted((mu1, mu2))
    if hi > lo * (1 + 1e-9):                       # beyond rounding
        assert friction_bound(lo, length) < friction_bound(hi, length)
    assert friction_bound(mu1, length) < friction_bound(mu1, length * 1.01)


@settings(max_examples=60)
@given(designs(), st.floats(1.01, 1.5))
def test_H_prime_increases_with_the_body_length_of_a_design(design, stretch):
    longer = dataclasses.replace(design, body=dataclasses.replace(
        design.body, segment_pitch=design.body.segment_pitch * stretch))
    a, b = climbing_bounds(design), climbing_bounds(longer)
    assert b.L > a.L and b.H_prime > a.H_prime


@settings(max_examples=80)
@given(designs(), st.floats(0.3, 3.0))
def test_scaling_every_length_scales_every_length_bound(design, s):
    a, b = climbing_bounds(design), climbing_bounds(design.scaled(length=s))
    for name in LENGTH_TERMS:
        assert getattr(b, name) == pytest.approx(s * getattr(a, name), rel=1e-9), name
    assert a.binding == b.binding


@settings(max_examples=80)
@given(designs(), st.floats(0.2, 5.0))
def test_scaling_every_mass_leaves_every_length_bound(design, k):
    a, b = analyze(design), analyze(design.scaled(mass=k))
    for name in LENGTH_TERMS:
        assert getattr(b.bounds, name) == pytest.approx(getattr(a.bounds, name), rel=1e-9), name
    for ca, cb in zip(a.head_raise.cases, b.head_raise.cases):
        assert cb.torque_ratio == pytest.approx(ca.torque_ratio, rel=1e-9)   # stall scales too


@settings(max_examples=80)
@given(designs())
def test_mirroring_left_right_changes_nothing(design):
    a, b = analyze(design, PAPER_GAIT), analyze(design, PAPER_GAIT.mirrored())
    for name in LENGTH_TERMS:
        assert getattr(b.bounds, name) == pytest.approx(getattr(a.bounds, name), rel=1e-9, abs=1e-12), name
    assert np.allclose(b.stability.margin, a.stability.margin, rtol=1e-9, atol=1e-12)
