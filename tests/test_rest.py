"""Laws of the quasi-static resting pose: the result is a static equilibrium on the ground
(no support below it, a contact facet that holds the centre of mass), the placement is a
proper rigid motion, the pose does not depend on where the shape starts in space, and a
batch equals its samples one by one; plus a few exact examples."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull, QhullError

from climbcap.errors import RestPoseError
from climbcap.rest import rest_on_ground, rotation_between
from climbcap.support import support_margin

CONTACT = 1e-9


@st.composite
def bodies(draw, min_n=6, max_n=30, n=None):
    """A rigid point cloud (n, 3) with x, y in [-1, 1] and z in a small band, a centre of
    mass that is a positive-weighted average of the points (so inside their horizontal
    hull), and an initial ``up`` near +z."""
    if n is None:
        n = draw(st.integers(min_n, max_n))
    xy = st.floats(-1.0, 1.0)
    z = st.floats(-0.05, 0.05)
    pts = np.array(draw(st.lists(st.tuples(xy, xy, z), min_size=n, max_size=n)), float)
    w = np.array(draw(st.lists(st.floats(0.1, 1.0), min_size=n, max_size=n)))
    com = (w[:, None] * pts).sum(axis=0) / w.sum()
    tilt = st.floats(-0.3, 0.3)
    up = np.array([draw(tilt), draw(tilt), 1.0])
    try:
        area = ConvexHull(pts[:, :2]).volume
    except QhullError:
        area = 0.0
    assume(area > 0.05)              # skip (near-)collinear footprints
    return pts, com, up


@st.composite
def rotations(draw):
    """A rotation matrix from a random (non-degenerate) quaternion."""
    q = np.array([draw(st.floats(-1.0, 1.0)) for _ in range(4)])
    norm = np.linalg.norm(q)
    assume(norm > 0.2)
    w, x, y, z = q / norm
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def rest1(pts, com, up):
    return rest_on_ground(pts[None], com[None], up[None])


def assert_static_equilibrium(pose, pts, com):
    """The laws of a resting pose, for every sample of ``pose``."""
    S = len(pose.heights)
    R = pose.rotation
    # a proper rigid motion
    np.testing.assert_allclose(np.einsum("sji,sjk->sik", R, R), np.broadcast_to(np.eye(3), (S, 3, 3)),
                               atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    world = pose.transform(pts)
    np.testing.assert_allclose(world[..., 2], pose.heights, rtol=0, atol=1e-9)
    np.testing.assert_allclose(pose.transform(com), pose.com, rtol=0, atol=1e-9)
    # nothing below the ground
    assert pose.heights.min() >= -1e-9
    # the contacts hold the centre of mass
    contact = np.abs(pose.heights) <= CONTACT
    margin = support_margin(world[..., :2], contact, pose.com[:, :2])
    assert np.all(margin >= -1e-9), margin
    for s in range(S):
        # at least three contacts, or the CoM exactly above the one or two it rests on
        assert contact[s].sum() >= 3 or abs(margin[s]) <= 1e-9, (contact[s].sum(), margin[s])
        P = world[s, contact[s], :2]
        spread = 0.0
        if len(P) >= 3:
            try:
                spread = ConvexHull(P).volume
            except QhullError:
                spread = 0.0
        if spread <= 1e-12:
            # resting on one point or an edge: only with the CoM exactly above it
            assert abs(margin[s]) <= 1e-9, (contact[s].sum(), margin[s])


# --------------------------------------------------------------------------- equilibrium


@settings(max_examples=120)
@given(bodies())
def test_rests_in_static_equilibrium(body):
    pts, com, up = body
    pose = rest1(pts, com, up)
    assert pose.heights.shape == (1, len(pts))
    assert_static_equilibrium(pose, pts[None], com[None])


@settings(max_examples=80)
@given(bodies(), rotations(), st.tuples(*[st.floats(-5.0, 5.0)] * 3))
def test_pose_is_invariant_to_a_rigid_motion_of_the_start(body, Q, shift):
    pts, com, up = body
    # rest_on_ground refuses an ``up`` at (or, for precision, near) -z: see test at the bottom
    assume((Q @ up)[2] / np.linalg.norm(up) > -0.9)
    t = np.array(shift)
    base = rest1(pts, com, up)
    moved = rest1(pts @ Q.T + t, Q @ com + t, Q @ up)
    np.testing.assert_allclose(moved.heights, base.heights, rtol=0, atol=1e-9)
    np.testing.assert_allclose(moved.com[:, 2], base.com[:, 2], rtol=0, atol=1e-9)
    assert_static_equilibrium(moved, (pts @ Q.T + t)[None], (Q @ com + t)[None])


@settings(max_examples=60)
@given(bodies())
def test_resting_is_idempotent(body):
    """Settling the rested shape again, from its resting orientation, moves nothing."""
    pts, com, up = body
    pose = rest1(pts, com, up)
    world, wcom = pose.transform(pts[None])[0], pose.com[0]
    again = rest1(world, wcom, np.array([0.0, 0.0, 1.0]))
    np.testing.assert_allclose(again.heights, pose.heights, rtol=0, atol=1e-9)
    np.testing.assert_allclose(again.com[:, 2], pose.com[:, 2], rtol=0, atol=1e-9)


# --------------------------------------------------------------------------- vectorization


@settings(max_examples=40)
@given(st.integers(6, 20), st.integers(1, 5), st.data())
def test_vectorized_equals_one_by_one(n, S, data):
    samples = [data.draw(bodies(n=n)) for _ in range(S)]
    pts = np.stack([b[0] for b in samples])
    com = np.stack([b[1] for b in samples])
    up = np.stack([b[2] for b in samples])
    batch = rest_on_ground(pts, com, up)
    assert batch.rotation.shape == (S, 3, 3) and batch.translation.shape == (S, 3)
    assert batch.heights.shape == (S, n) and batch.com.shape == (S, 3)
    # The contact tolerance is 1e-9 times the extent of the whole batch, not of each sample
    # (see test_batch_tolerance_does_not_depend_on_other_samples), so a sample alone may snap
    # or tip by about that much less: compare placements to 1e-8 (bodies span <= 2 m here).
    world = batch.transform(pts)
    for s in range(S):
        one = rest1(pts[s], com[s], up[s])
        np.testing.assert_allclose(world[s], one.transform(pts[s][None])[0], rtol=0, atol=1e-8)
        np.testing.assert_allclose(batch.heights[s], one.heights[0], rtol=0, atol=1e-8)
        np.testing.assert_allclose(batch.com[s], one.com[0], rtol=0, atol=1e-8)
    assert_static_equilibrium(batch, pts, com)


# --------------------------------------------------------------------------- exact examples

SQUARE_FEET = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]])


@pytest.mark.parametrize("up", [(0.0, 0.0, 1.0), (0.1, 0.0, 1.0), (-0.2, 0.15, 1.0), (0.3, 0.3, 1.0)])
def test_flat_square_rests_on_all_four_feet(up):
    com = np.array([0.5, 0.5, 0.3])
    pose = rest1(SQUARE_FEET, com, np.array(up))
    np.testing.assert_allclose(pose.heights, 0.0, atol=1e-12)
    assert pose.com[0, 2] == pytest.approx(0.3, abs=1e-12)
    # the feet plane is level: body z maps to world z
    np.testing.assert_allclose(pose.rotation[0] @ [0.0, 0.0, 1.0], [0.0, 0.0, 1.0], atol=1e-12)
    assert_static_equilibrium(pose, SQUARE_FEET[None], com[None])


@settings(max_examples=40)
@given(rotations(), st.integers(4, 12), st.data())
def test_tilted_plane_of_points_ends_level(Q, n, data):
    """Points on a plane of any tilt (up to 60 degrees from the start) end all on the
    ground, with the plane's normal vertical and the CoM at its height above the plane."""
    normal = Q @ [0.0, 0.0, 1.0]
    assume(normal[2] > 0.5)
    xy = st.floats(-1.0, 1.0)
    local = np.array(data.draw(st.lists(st.tuples(xy, xy), min_size=n, max_size=n)))
    try:
        area = ConvexHull(local).volume
    except QhullError:
        area = 0.0
    assume(area > 0.05)
    w = np.array(data.draw(st.lists(st.floats(0.1, 1.0), min_size=n, max_size=n)))
    lift = data.draw(st.floats(0.0, 0.5))
    plane = np.column_stack([local, np.zeros(n)])
    com_local = np.append((w[:, None] * local).sum(0) / w.sum(), lift)
    pts, com = plane @ Q.T + [0.2, -0.1, 0.7], Q @ com_local + [0.2, -0.1, 0.7]
    pose = rest1(pts, com, np.array([0.0, 0.0, 1.0]))
    np.testing.assert_allclose(pose.heights, 0.0, atol=1e-9)
    np.testing.assert_allclose(pose.rotation[0] @ normal, [0.0, 0.0, 1.0], atol=1e-9)
    assert pose.com[0, 2] == pytest.approx(lift, abs=1e-9)
    assert_static_equilibrium(pose, pts[None], com[None])


def test_tripod_tips_onto_its_third_foot():
    """Three feet at different heights: the shape tips until all three touch."""
    pts = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.1], [0.0, 2.0, 0.2]])
    com = np.array([0.5, 0.5, 0.5])
    pose = rest1(pts, com, np.array([0.0, 0.0, 1.0]))
    np.testing.assert_allclose(pose.heights, 0.0, atol=1e-12)
    assert_static_equilibrium(pose, pts[None], com[None])


def test_body_with_high_points_rests_on_its_low_feet():
    feet = SQUARE_FEET
    top = SQUARE_FEET + [0.0, 0.0, 0.4]
    pts = np.vstack([feet, top, [[0.5, 0.5, 0.2]]])
    com = np.array([0.5, 0.5, 0.2])
    pose = rest1(pts, com, np.array([0.05, -0.05, 1.0]))
    np.testing.assert_allclose(pose.heights[0, :4], 0.0, atol=1e-12)
    np.testing.assert_allclose(pose.heights[0, 4:8], 0.4, atol=1e-12)
    assert pose.heights[0, 8] == pytest.approx(0.2, abs=1e-12)


@pytest.mark.parametrize("com", [(3.0, 0.5, 0.5), (-0.5, -0.5, 0.1), (0.5, 1.2, 0.3)])
def test_com_outside_the_supports_falls_over(com):
    with pytest.raises(RestPoseError):
        rest1(SQUARE_FEET, np.array(com), np.array([0.0, 0.0, 1.0]))


def test_one_falling_sample_fails_the_batch():
    pts = np.stack([SQUARE_FEET, SQUARE_FEET])
    com = np.array([[0.5, 0.5, 0.3], [3.0, 0.5, 0.3]])
    with pytest.raises(RestPoseError, match=r"\[1\]"):
        rest_on_ground(pts, com, np.tile([0.0, 0.0, 1.0], (2, 1)))


def test_upside_down_and_non_finite_inputs_raise():
    com = np.array([0.5, 0.5, 0.3])
    with pytest.raises(RestPoseError):
        rest1(SQUARE_FEET, com, np.array([0.0, 0.0, -1.0]))
    with pytest.raises(RestPoseError):
        rest1(SQUARE_FEET, np.array([np.nan, 0.5, 0.3]), np.array([0.0, 0.0, 1.0]))


@settings(max_examples=50)
@given(st.tuples(*[st.floats(-1.0, 1.0)] * 3), st.tuples(*[st.floats(-1.0, 1.0)] * 3))
def test_rotation_between_maps_a_onto_b(a, b):
    a, b = np.array(a), np.array(b)
    assume(np.linalg.norm(a) > 0.1 and np.linalg.norm(b) > 0.1)
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    assume(a @ b > -0.99)
    R = rotation_between(a[None], b[None])[0]
    np.testing.assert_allclose(R @ a, b, atol=1e-9)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-9)


# --------------------------------------------------------------------------- known bugs


@pytest.mark.xfail(strict=True, reason="BUG: the contact tolerance is 1e-9 * ptp of ALL samples' "
                                        "points (absolute positions included), so another sample "
                                        "far away snaps a point 0.1 mm above ground to height 0")
def test_batch_tolerance_does_not_depend_on_other_samples():
    pts = np.vstack([SQUARE_FEET, [[0.5, 0.5, 1e-4]]])        # a belly point 0.1 mm up
    com, up = np.array([0.5, 0.5, 0.3]), np.array([0.0, 0.0, 1.0])
    alone = rest1(pts, com, up)
    assert alone.heights[0, 4] == pytest.approx(1e-4, abs=1e-12)
    shift = np.array([1e6, 0.0, 0.0])                           # the same shape elsewhere
    batch = rest_on_ground(np.stack([pts, pts + shift]), np.stack([com, com + shift]),
                           np.stack([up, up]))
    np.testing.assert_allclose(batch.heights, np.vstack([alone.heights, alone.heights]),
                               rtol=0, atol=1e-9)
