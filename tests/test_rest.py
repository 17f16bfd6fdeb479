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


def _rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rest1(pts, com, up):
    return rest_on_ground(pts[None], com[None], up[None])


def assert_static_equilibrium(pose, pts, com):
    """The laws of a resting pose, for every sample of ``pose``."""
    S = len(pose.heights)
    R = pose.rotation
    # a proper rigid motion
    np.testing.assert_allclose(np.einsum("sji,sjk->sik", R, R), np.broadcast_to(np.eye(3), (S, 3, 3)),
                               atol=1e-10)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-10)
    world = pose.transform(pts)
    # heights within the contact tolerance (1e-9 times the points' extent) are snapped to 0
    # as the walk goes, and later tips carry the snapped values along, so ``heights`` may
    # drift from the placement by a few tolerances
    np.testing.assert_allclose(world[..., 2], pose.heights, rtol=0, atol=1e-8)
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
    # each sample's contact tolerance is its own (test_batch_tolerance_does_not_depend_on_
    # other_samples), so a batch equals its samples one by one to rounding
    world = batch.transform(pts)
    for s in range(S):
        one = rest1(pts[s], com[s], up[s])
        np.testing.assert_allclose(batch.rotation[s], one.rotation[0], rtol=0, atol=1e-9)
        np.testing.assert_allclose(batch.translation[s], one.translation[0], rtol=0, atol=1e-9)
        np.testing.assert_allclose(world[s], one.transform(pts[s][None])[0], rtol=0, atol=1e-9)
        np.testing.assert_allclose(batch.heights[s], one.heights[0], rtol=0, atol=1e-9)
        np.testing.assert_allclose(batch.com[s], one.com[0], rtol=0, atol=1e-9)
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


@st.composite
def tilted_plates(draw, max_tilt_deg=60.0):
    """Points on a plane through (0.2, -0.1, 0.7) tilted by up to ``max_tilt_deg`` from level
    (the plane's frame rotated by a random Q), the CoM a positive-weighted average of them."""
    tilt = math.radians(draw(st.floats(0.0, max_tilt_deg)))
    Q = (_rot_z(draw(st.floats(-math.pi, math.pi))) @ _rot_x(tilt)
         @ _rot_z(draw(st.floats(-math.pi, math.pi))))
    normal = Q @ [0.0, 0.0, 1.0]
    n = draw(st.integers(4, 12))
    xy = st.floats(-1.0, 1.0)
    local = np.array(draw(st.lists(st.tuples(xy, xy), min_size=n, max_size=n)))
    try:
        area = ConvexHull(local).volume
    except QhullError:
        area = 0.0
    assume(area > 0.05)
    w = np.array(draw(st.lists(st.floats(0.1, 1.0), min_size=n, max_size=n)))
    centre = (w[:, None] * local).sum(0) / w.sum()
    origin = np.array([0.2, -0.1, 0.7])
    return Q, normal, local, centre, origin


@settings(max_examples=40)
@given(tilted_plates())
def test_tilted_plane_of_points_ends_level(plate):
    """A plane of points (CoM in the plane) starting up to 60 degrees from level ends with
    every point on the ground, the plane's normal vertical and the CoM on the ground."""
    Q, normal, local, centre, origin = plate
    pts = np.column_stack([local, np.zeros(len(local))]) @ Q.T + origin
    com = Q @ np.append(centre, 0.0) + origin
    pose = rest1(pts, com, np.array([0.0, 0.0, 1.0]))
    # level to the contact tolerance (1e-9 times the extent, snapped contacts carried along)
    np.testing.assert_allclose(pose.heights, 0.0, atol=1e-8)
    np.testing.assert_allclose(np.abs(pose.rotation[0] @ normal), [0.0, 0.0, 1.0], atol=1e-8)
    assert pose.com[0, 2] == pytest.approx(0.0, abs=1e-8)
    assert_static_equilibrium(pose, pts[None], com[None])


@settings(max_examples=40)
@given(tilted_plates(max_tilt_deg=30.0), st.floats(0.0, 0.2))
def test_tilted_plate_with_a_low_com_settles_face_down(plate, lift):
    """The CoM ``lift`` above the plane (on the side of its up normal), deep enough inside
    the footprint that it never tips over: the plate ends level, face down, CoM at ``lift``."""
    Q, normal, local, centre, origin = plate
    inner = support_margin(local[None], np.ones((1, len(local)), bool), centre[None])[0]
    assume(inner > 2.0 * lift * math.tan(math.radians(30.0)) + 0.02)
    pts = np.column_stack([local, np.zeros(len(local))]) @ Q.T + origin
    com = Q @ np.append(centre, lift) + origin
    pose = rest1(pts, com, np.array([0.0, 0.0, 1.0]))
    np.testing.assert_allclose(pose.heights, 0.0, atol=1e-8)
    np.testing.assert_allclose(pose.rotation[0] @ normal, [0.0, 0.0, 1.0], atol=1e-8)
    assert pose.com[0, 2] == pytest.approx(lift, abs=1e-8)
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


def test_upside_down_start_is_a_half_turn():
    """``up`` at -z (a body frame with z pointing down): a half turn, then it rests on the
    same feet with the CoM above them."""
    com = np.array([0.5, 0.5, -0.3])
    pose = rest1(SQUARE_FEET, com, np.array([0.0, 0.0, -1.0]))
    np.testing.assert_allclose(pose.rotation[0] @ [0.0, 0.0, -1.0], [0.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(pose.heights, 0.0, atol=1e-12)
    assert pose.com[0, 2] == pytest.approx(0.3, abs=1e-12)
    assert_static_equilibrium(pose, SQUARE_FEET[None], com[None])


def test_com_below_its_only_supports_cannot_rest():
    with pytest.raises(RestPoseError):
        rest1(SQUARE_FEET, np.array([0.5, 0.5, -0.3]), np.array([0.0, 0.0, 1.0]))


def test_non_finite_inputs_raise():
    up = np.array([0.0, 0.0, 1.0])
    with pytest.raises(RestPoseError):
        rest1(SQUARE_FEET, np.array([np.nan, 0.5, 0.3]), up)
    with pytest.raises(RestPoseError):
        rest1(np.where(SQUARE_FEET == 1.0, np.inf, SQUARE_FEET), np.array([0.5, 0.5, 0.3]), up)


@settings(max_examples=50)
@given(st.tuples(*[st.floats(-1.0, 1.0)] * 3), st.tuples(*[st.floats(-1.0, 1.0)] * 3))
def test_rotation_between_maps_a_onto_b(a, b):
    a, b = np.array(a), np.array(b)
    assume(np.linalg.norm(a) > 0.1 and np.linalg.norm(b) > 0.1)
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    R = rotation_between(a[None], b[None])[0]
    np.testing.assert_allclose(R @ a, b, atol=1e-12)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)


# --------------------------------------------------------------------------- regressions


def test_batch_tolerance_does_not_depend_on_other_samples():
    """Regression: the tolerance was 1e-9 * ptp of ALL samples' points (positions included)."""
    pts = np.vstack([SQUARE_FEET, [[0.5, 0.5, 1e-4]]])        # a belly point 0.1 mm up
    com, up = np.array([0.5, 0.5, 0.3]), np.array([0.0, 0.0, 1.0])
    alone = rest1(pts, com, up)
    assert alone.heights[0, 4] == pytest.approx(1e-4, abs=1e-12)
    shift = np.array([1e6, 0.0, 0.0])                           # the same shape elsewhere
    batch = rest_on_ground(np.stack([pts, pts + shift]), np.stack([com, com + shift]),
                           np.stack([up, up]))
    np.testing.assert_allclose(batch.heights, np.vstack([alone.heights, alone.heights]),
                               rtol=0, atol=1e-9)


def test_tipping_over_does_not_pass_the_com_through_the_ground():
    """Regression: a shape tipping over used to roll on through the ground and 'rest'
    upside down with the CoM below it."""
    pts = np.array([[0.0, 0.0, 0.0], [0.0, -0.5, 0.0], [0.5, 0.0, 0.0]])
    com = np.array([0.1, -0.1, 0.5])           # 0.5 above the triangle
    up = np.array([0.0, 0.8, 0.6])             # starts 53 degrees from level
    try:
        pose = rest1(pts, com, up)
    except RestPoseError:
        return                                 # falls over: fine
    assert pose.com[0, 2] >= 0.0, pose.com     # used to rest upside down with the CoM at -0.5


@pytest.mark.parametrize("angle", [1e-4, 6e-5, 4e-5, 1e-5, 1e-9, 0.0])
def test_rotation_between_near_antiparallel_axis_aligned(angle):
    """Regression: just off -z the old Rodrigues form divided by 1 + a.b (losing
    orthonormality) and the old half-turn branch mapped a to -a instead of b."""
    a = np.array([[math.sin(angle), 0.0, -math.cos(angle)]])   # ``angle`` away from -z
    b = np.array([[0.0, 0.0, 1.0]])
    R = rotation_between(a, b)[0]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(R @ a[0], b[0], atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)


def _near_antiparallel_pairs(angle, count=200, seed=0):
    rng = np.random.default_rng(seed)
    b = rng.normal(size=(count, 3))
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    p = rng.normal(size=(count, 3))
    p -= (p * b).sum(1, keepdims=True) * b
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    a = -math.cos(angle) * b + math.sin(angle) * p
    return a / np.linalg.norm(a, axis=1, keepdims=True), b


@pytest.mark.parametrize("angle", [1e-9, 1e-12, 1e-14])
def test_rotation_between_near_antiparallel_generic(angle):
    """Regression: the axis (a x b)/|a x b| missed b by ~1e-16/sin(angle) near antiparallel."""
    a, b = _near_antiparallel_pairs(angle)
    R = rotation_between(a, b)
    np.testing.assert_allclose(np.einsum("sij,sj->si", R, a), b, atol=1e-12)
    np.testing.assert_allclose(np.einsum("sji,sjk->sik", R, R), np.broadcast_to(np.eye(3), R.shape),
                               atol=1e-12)
