"""Laws of the signed support margin: agreement with an independent convex-hull reference,
invariances (permutation, rigid motion, masked-out points), scaling, monotonicity under
added contacts, vectorization, and a few exact examples."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull, QhullError

from climbcap.support import support_margin

coord = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)
far = st.floats(-2.0, 2.0, allow_nan=False, allow_infinity=False)


@st.composite
def point_sets(draw, min_n=3, max_n=12, min_contacts=3):
    """(n, 2) points in [-1, 1]^2, an (n,) mask with at least ``min_contacts`` True, a com."""
    n = draw(st.integers(min_n, max_n))
    pts = np.array(draw(st.lists(st.tuples(coord, coord), min_size=n, max_size=n)), float)
    k = draw(st.integers(min(min_contacts, n), n))
    order = np.array(draw(st.permutations(range(n))))
    mask = order < k
    com = np.array(draw(st.tuples(far, far)), float)
    return pts, mask, com


def margin1(pts, mask, com):
    """Margin of one sample."""
    return float(support_margin(pts[None], mask[None], com[None])[0])


def _segment_distance(p, a, b):
    ab = b - a
    denom = float(ab @ ab)
    t = 0.0 if denom == 0.0 else min(max(float((p - a) @ ab) / denom, 0.0), 1.0)
    return math.dist(p, a + t * ab)


def reference_margin(pts, mask, com):
    """Independent reference from scipy's ConvexHull: inside, the distance to the nearest
    facet line (from the unit-normal facet equations); outside, minus the distance to the
    nearest hull edge segment. ``None`` for degenerate (near-collinear) contact sets."""
    P = pts[mask]
    try:
        hull = ConvexHull(P)
    except QhullError:
        return None
    if hull.volume < 1e-3:          # area in 2-D
        return None
    signed = hull.equations[:, :2] @ com + hull.equations[:, 2]   # <= 0 inside
    worst = float(signed.max())
    if worst <= 0.0:
        return -worst
    return -min(_segment_distance(com, P[i], P[j]) for i, j in hull.simplices)


def assert_matches(got, ref, tol=1e-9):
    """``got`` equals the reference to ``tol``. support_margin decides hull edges and "inside"
    with an absolute tolerance of 1e-9 (contacts within it of a line count as on it, and a
    com within it inside the boundary is measured as outside, sign flipped), so within a
    few tolerances of the boundary both need only be that close to zero."""
    band = 3.0 * tol
    if abs(ref) <= band:
        assert abs(got) <= band, (got, ref)
    else:
        assert got == pytest.approx(ref, abs=tol)


def _rotation(theta):
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


# --------------------------------------------------------------------------- reference


@settings(max_examples=300)
@given(point_sets())
def test_matches_convex_hull_reference(case):
    pts, mask, com = case
    ref = reference_margin(pts, mask, com)
    assume(ref is not None)
    assert_matches(margin1(pts, mask, com), ref)


@settings(max_examples=100)
@given(point_sets(), st.floats(0.0, 1.0), st.floats(0.0, 1.0))
def test_reference_agrees_for_com_inside_the_hull(case, u, v):
    """The com drawn above mostly falls outside; draw it inside the hull too (a convex
    combination of three contacts), where the margin must be non-negative."""
    pts, mask, _ = case
    P = pts[mask]
    w = np.array([1.0 - math.sqrt(u), math.sqrt(u) * (1.0 - v), math.sqrt(u) * v])
    com = w @ P[:3]
    ref = reference_margin(pts, mask, com)
    assume(ref is not None)
    got = margin1(pts, mask, com)
    assert_matches(got, ref)
    assert got >= -1e-9


# --------------------------------------------------------------------------- invariances


@settings(max_examples=100)
@given(point_sets(min_n=1, min_contacts=0), st.data())
def test_invariant_to_permutation(case, data):
    pts, mask, com = case
    perm = np.array(data.draw(st.permutations(range(len(pts)))))
    # to the 1e-9 tolerance: contacts within it of each other (or of a hull line) may be
    # merged differently in another order
    np.testing.assert_allclose(margin1(pts[perm], mask[perm], com), margin1(pts, mask, com),
                               rtol=0, atol=2e-9)


@settings(max_examples=100)
@given(point_sets(min_n=1, min_contacts=0), st.floats(-math.pi, math.pi),
       st.tuples(st.floats(-10, 10), st.floats(-10, 10)))
def test_invariant_to_rigid_motion(case, theta, shift):
    pts, mask, com = case
    R, t = _rotation(theta), np.array(shift)
    moved = margin1(pts @ R.T + t, mask, R @ com + t)
    # to a few times the 1e-9 tolerance: rounding may move a contact, or a com within the
    # tolerance of the boundary (whose sign flips there), across it
    np.testing.assert_allclose(moved, margin1(pts, mask, com), rtol=0, atol=3e-9)


@settings(max_examples=100)
@given(point_sets(min_n=1, min_contacts=0), st.data())
def test_invariant_to_masked_out_points(case, data):
    pts, mask, com = case
    m = data.draw(st.integers(1, 6))
    extra = np.array(data.draw(st.lists(st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)),
                                        min_size=m, max_size=m)), float)
    where = np.array(data.draw(st.lists(st.integers(0, len(pts)), min_size=m, max_size=m)))
    new_pts = np.insert(pts, where, extra, axis=0)
    new_mask = np.insert(mask, where, False)
    np.testing.assert_allclose(margin1(new_pts, new_mask, com), margin1(pts, mask, com),
                               rtol=0, atol=1e-12)


@settings(max_examples=100)
@given(point_sets(min_n=1, min_contacts=0), st.floats(0.1, 10.0))
def test_scales_linearly(case, k):
    pts, mask, com = case
    base = margin1(pts, mask, com)
    scaled = margin1(k * pts, mask, k * com)
    # the tolerance is absolute (1e-9 m): within it of the boundary the sign may flip
    np.testing.assert_allclose(scaled, k * base, rtol=1e-9, atol=2e-9 * max(k, 1.0))


@settings(max_examples=150)
@given(point_sets(min_n=2, min_contacts=0), st.data())
def test_adding_a_contact_never_decreases_the_margin(case, data):
    pts, mask, com = case
    assume(not mask.all())
    off = np.flatnonzero(~mask)
    i = off[data.draw(st.integers(0, len(off) - 1))]
    grown = mask.copy()
    grown[i] = True
    assert margin1(pts, grown, com) >= margin1(pts, mask, com) - 1e-9


@settings(max_examples=100)
@given(point_sets(min_n=1, min_contacts=0), st.data())
def test_never_positive_with_collinear_contacts(case, data):
    """Contacts on one line (any number) span no interior: the margin is never positive,
    and equals minus the distance to the segment they span."""
    pts, mask, com = case
    a = np.array(data.draw(st.tuples(coord, coord)))
    d = np.array(data.draw(st.tuples(coord, coord)))
    ts = np.array(data.draw(st.lists(st.floats(-1, 1), min_size=len(pts), max_size=len(pts))))
    line = a + ts[:, None] * d
    got = margin1(line, mask, com)
    assert got <= 1e-12
    if mask.sum() >= 1:
        on = ts[mask]
        lo, hi = a + on.min() * d, a + on.max() * d
        assert got == pytest.approx(-_segment_distance(com, lo, hi), abs=1e-9)


# --------------------------------------------------------------------------- vectorization


@settings(max_examples=60)
@given(st.integers(1, 12), st.integers(1, 6), st.data())
def test_vectorized_equals_one_by_one(n, S, data):
    pts = np.array(data.draw(st.lists(st.lists(st.tuples(coord, coord), min_size=n, max_size=n),
                                      min_size=S, max_size=S)), float)
    mask = np.array(data.draw(st.lists(st.lists(st.booleans(), min_size=n, max_size=n),
                                       min_size=S, max_size=S)), bool)
    com = np.array(data.draw(st.lists(st.tuples(far, far), min_size=S, max_size=S)), float)
    batch = support_margin(pts, mask, com)
    assert batch.shape == (S,)
    single = np.array([margin1(pts[s], mask[s], com[s]) for s in range(S)])
    np.testing.assert_allclose(batch, single, rtol=0, atol=1e-12)


# --------------------------------------------------------------------------- exact examples

SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
ALL = np.ones(4, bool)


@pytest.mark.parametrize("com, expected", [
    ((0.5, 0.5), 0.5),
    ((0.2, 0.5), 0.2),
    ((0.5, 0.9), 0.1),
    ((1.0, 0.5), 0.0),              # on an edge
    ((1.0, 1.0), 0.0),              # on a corner
    ((1.5, 0.5), -0.5),
    ((0.5, -0.25), -0.25),
    ((2.0, 2.0), -math.sqrt(2.0)),  # corner region: distance to the vertex (1, 1)
    ((-3.0, -4.0), -5.0),
])
def test_unit_square(com, expected):
    assert margin1(SQUARE, ALL, np.array(com)) == pytest.approx(expected, abs=1e-12)


def test_unit_square_with_an_interior_contact_and_duplicates():
    pts = np.vstack([SQUARE, [[0.5, 0.5], [1.0, 1.0], [0.0, 0.5]]])
    mask = np.ones(len(pts), bool)
    assert margin1(pts, mask, np.array([0.2, 0.5])) == pytest.approx(0.2, abs=1e-12)
    assert margin1(pts, mask, np.array([2.0, 2.0])) == pytest.approx(-math.sqrt(2), abs=1e-12)


def test_triangle_without_one_square_corner():
    mask = np.array([True, True, True, False])
    # hypotenuse from (0, 0) to (1, 1): the centre lies on it
    assert margin1(SQUARE, mask, np.array([0.5, 0.5])) == pytest.approx(0.0, abs=1e-12)
    assert margin1(SQUARE, mask, np.array([0.0, 1.0])) == pytest.approx(-math.sqrt(0.5), abs=1e-12)


def test_collinear_contacts_are_never_positive():
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    mask = np.ones(4, bool)
    assert margin1(pts, mask, np.array([1.5, 0.0])) == pytest.approx(0.0, abs=1e-12)
    assert margin1(pts, mask, np.array([1.5, 0.5])) == pytest.approx(-0.5, abs=1e-12)
    assert margin1(pts, mask, np.array([4.0, 0.0])) == pytest.approx(-1.0, abs=1e-12)
    two = np.array([True, False, False, True])
    assert margin1(pts, two, np.array([1.5, 0.0])) == pytest.approx(0.0, abs=1e-12)
    assert margin1(pts, two, np.array([-3.0, 4.0])) == pytest.approx(-5.0, abs=1e-12)


def test_single_contact_is_minus_the_distance():
    mask = np.array([False, False, True, False])
    assert margin1(SQUARE, mask, np.array([1.0, 1.0])) == 0.0
    assert margin1(SQUARE, mask, np.array([4.0, 5.0])) == pytest.approx(-5.0, abs=1e-12)


def test_no_contact_is_minus_infinity():
    assert margin1(SQUARE, np.zeros(4, bool), np.array([0.5, 0.5])) == -np.inf
    out = support_margin(np.broadcast_to(SQUARE, (3, 4, 2)), np.zeros((3, 4), bool), np.zeros((3, 2)))
    assert out.shape == (3,) and np.all(out == -np.inf)


def test_no_points_at_all_is_minus_infinity():
    out = support_margin(np.zeros((3, 0, 2)), np.zeros((3, 0), bool), np.zeros((3, 2)))
    assert out.shape == (3,) and np.all(out == -np.inf)


def test_batch_mixing_contact_counts():
    pts = np.broadcast_to(SQUARE, (4, 4, 2)).copy()
    mask = np.array([[False] * 4, [True, False, False, False], [True, True, False, False], [True] * 4])
    com = np.full((4, 2), 0.5)
    got = support_margin(pts, mask, com)
    np.testing.assert_allclose(got, [-np.inf, -math.sqrt(0.5), -0.5, 0.5], atol=1e-12)


# --------------------------------------------------------------------------- regressions
# (coincident contacts used to give -inf, an empty point axis used to raise IndexError)


@pytest.mark.parametrize("contacts", [
    [[0.0, 0.0], [0.0, 0.0]],
    [[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]],
    [[0.0, 0.0], [1e-10, 0.0]],
])
def test_coincident_contacts_are_minus_the_distance(contacts):
    pts = np.array(contacts)
    got = margin1(pts, np.ones(len(pts), bool), np.array([1.0, 0.0]))
    assert got == pytest.approx(-1.0, abs=1e-9)


def test_adding_a_duplicate_contact_keeps_the_margin():
    pts = np.array([[0.0, 0.0], [0.0, 0.0]])
    com = np.array([0.0, 0.0])
    assert margin1(pts, np.array([True, True]), com) >= margin1(pts, np.array([True, False]), com)
