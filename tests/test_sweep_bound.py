"""Laws of the probabilistic bound P(climb h) = P(H_max >= h) (Hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from climbcap.bounds import analyze
from sim.sweep.probabilistic import bound_distribution, p_climb, predicted_bound, step
from sim.distributions import Normal, Uniform

HEIGHTS = np.linspace(0.0, 0.4, 81)


@given(st.lists(st.floats(0.0, 0.5), min_size=1, max_size=60), st.lists(st.floats(-0.1, 0.6), max_size=30))
def test_p_climb_is_a_survival_function(samples, hs):
    hs = np.sort(np.array(hs + [min(samples), max(samples)]))
    p = p_climb(samples, hs)
    assert np.all((0 <= p) & (p <= 1)) and np.all(np.diff(p) <= 0)
    assert p_climb(samples, min(samples)) == 1.0 and p_climb(samples, max(samples) + 1e-9) == 0.0


@settings(max_examples=12)
@given(st.floats(0.05, 0.6), st.floats(0.01, 0.4), st.integers(0, 2**32 - 1))
def test_p_climb_of_uncertain_friction_is_non_increasing_in_h_and_in_unit_interval(paper, lo, width, seed):
    b = bound_distribution(paper, distributions={"mu": Uniform(lo, lo + width)}, samples=8, rng=seed)
    p = b.p_climb(HEIGHTS)
    assert np.all((0 <= p) & (p <= 1)) and np.all(np.diff(p) <= 0)
    # H_max grows with mu: every draw lies between the bounds at the ends of the support
    lo_h, hi_h = (analyze(paper, mu=m).bounds.H_max for m in (lo, lo + width))
    assert np.all(b.samples >= lo_h - 1e-12) and np.all(b.samples <= hi_h + 1e-12)


@settings(max_examples=10)
@given(st.floats(0.05, 1.0), st.booleans())
def test_a_point_mass_gives_the_step_at_the_deterministic_bound(paper, mu, as_normal):
    h_max = analyze(paper.replace(mu=mu)).bounds.H_max
    dist = Normal(mu, 0.0) if as_normal else mu
    b = bound_distribution(paper, distributions={"mu": dist}, samples=5, rng=0)
    hs = np.sort(np.concatenate([HEIGHTS, [h_max, h_max - 1e-9, h_max + 1e-9]]))
    assert np.array_equal(b.p_climb(hs), step(h_max, hs))
    assert np.all(b.samples == h_max) and (as_normal or b.nominal == h_max)


def test_predicted_bound_equals_analyze(paper):
    for mu in (0.1, 0.3, 0.5, 0.9):
        d = paper.replace(mu=mu)
        assert predicted_bound(d, analyze(d).gait).bounds.H_max == analyze(d).bounds.H_max


def test_invalid_tolerance_draws_are_left_out_and_counted(paper):
    b = bound_distribution(paper, distributions={"legs.length": Normal(0.08, 0.04), "mu": 0.3}, samples=30, rng=3)
    assert b.invalid > 0 and b.samples.size == 30 - b.invalid
    assert "legs.length" in b.invalid_example and "left out as invalid" in b.describe()
    assert b.nominal == analyze(paper.replace(mu=0.3)).bounds.H_max
    assert set(b.binding) <= {"b1", "b2"} and sum(b.binding.values()) == b.samples.size
    with pytest.raises(ValueError, match="every one of the 3 draws"):
        bound_distribution(paper, distributions={"legs.length": Uniform(-2.0, -1.0)}, samples=3)
    from climbcap.errors import DesignError
    with pytest.raises(DesignError, match="legs.length must be > 0"):      # an invalid constant
        bound_distribution(paper, distributions={"legs.length": -1.0}, samples=3)
