"""Obstacle library (sim.obstacles) and parameter distributions (sim.distributions).

Fast sim tests: every obstacle builds into a bare scene, compiles, steps 1 s without a
MuJoCo warning or NaN; geometry laws (box top at its height, bundle layers and top, pile
footprint and height after settling, pipe wall and rocks); rng determinism; spec strings.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from sim.distributions import (Choice, Normal, Uniform, as_generator, format_value,
                               parse_value, resolve, support)
from sim.obstacles import (OBSTACLES, Box, BundledCylinders, CylinderPile, ObstacleError,
                           ObstacleInfo, PipeWithRocks, TwoBoxes, obstacle_bounds,
                           parse_obstacle, settle)
from sim.summit import Summit

X0 = 0.3
SQRT3_2 = math.sqrt(3.0) / 2.0


def scene(obstacle, rng=0, x0=X0, **kw):
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5, 5, 0.1])
    info = obstacle.resolve(rng).add_to(spec, x0, **kw)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return spec, model, data, info


def gid(model, name):
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
    assert i >= 0, name
    return i


def geometry(model):
    """Everything that defines the obstacle geometry of a compiled model."""
    return (model.geom_type.copy(), model.geom_size.copy(), model.geom_pos.copy(),
            model.geom_quat.copy(), model.body_pos.copy(), model.body_quat.copy(),
            model.body_mass.copy())


# ------------------------------------------------------------------ every obstacle

ALL = ["box:0.15", "box:0.2", "cylinders:0.15", "cylinders:0.25", "cylinders:0.15,layers=nearest",
       "two-boxes", "two-boxes:beams=false", "pile", "pipe", "pipe:full=false,free_rocks=true",
       "pipe:rock_shape=box,free_rocks=true"]


@pytest.mark.parametrize("text", ALL)
def test_builds_compiles_and_steps_cleanly(text):
    _, model, data, info = scene(parse_obstacle(text), rng=1)
    assert isinstance(info, ObstacleInfo)
    assert info.near_x == X0 and info.far_x > info.near_x and info.top_height > 0
    assert info.geoms and all(n.startswith(f"obstacle/{info.kind}/") for n in info.names)
    for n in info.geoms:
        g = gid(model, n)
        assert model.geom_contype[g] == 1 and model.geom_conaffinity[g] == 1
        assert model.geom_friction[g, 0] > 0
    for n in info.bodies:
        b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n)
        assert b >= 0 and model.body_jntnum[b] == 1
        assert model.jnt_type[model.body_jntadr[b]] == mujoco.mjtJoint.mjJNT_FREE
    assert len(info.joints) == len(info.bodies)
    settle(model, data, 1.0)
    assert all(data.warning[i].number == 0 for i in range(len(data.warning))), \
        [(mujoco.mjtWarning(i).name, data.warning[i].number) for i in range(len(data.warning))
         if data.warning[i].number]
    assert np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()
    lo, hi = obstacle_bounds(model, data, info)
    assert lo[0] >= X0 - 1e-6 and hi[0] <= info.far_x + 1e-6
    assert lo[2] >= -2e-3


def test_registry_names_match_kinds():
    assert OBSTACLES == {"box": Box, "cylinders": BundledCylinders, "two-boxes": TwoBoxes,
                         "pile": CylinderPile, "pipe": PipeWithRocks}
    for name, cls in OBSTACLES.items():
        assert cls.kind == name


# ------------------------------------------------------------------ box

@pytest.mark.parametrize("h", [0.05, 0.15, 0.2, 0.333])
def test_box_top_at_height_and_faces(h):
    _, model, data, info = scene(Box(h))
    g = gid(model, "obstacle/box/block")
    pos, size = data.geom_xpos[g], model.geom_size[g]
    assert pos[2] + size[2] == pytest.approx(h, abs=1e-12)
    assert pos[2] - size[2] == pytest.approx(0.0, abs=1e-12)
    assert pos[0] - size[0] == pytest.approx(X0, abs=1e-12)
    assert pos[0] + size[0] == pytest.approx(info.far_x, abs=1e-12)
    assert 2 * size[1] == pytest.approx(1.2) and pos[1] == 0
    assert info.far_x == pytest.approx(X0 + 0.45) and info.top_height == h
    lo, hi = obstacle_bounds(model, data, info)
    np.testing.assert_allclose(lo, [X0, -0.6, 0.0], atol=1e-12)
    np.testing.assert_allclose(hi, [X0 + 0.45, 0.6, h], atol=1e-12)


def test_box_friction_and_names():
    spec, model, _, info = scene(Box(0.1, friction=0.8))
    assert model.geom_friction[gid(model, "obstacle/box/block"), 0] == pytest.approx(0.8)
    info2 = Box(0.2).add_to(spec, 2.0, name="second")
    assert info2.geoms == ["obstacle/second/block"]
    model2 = spec.compile()
    assert model2.ngeom == model.ngeom + 1
    with pytest.raises(ObstacleError, match="already in the spec"):
        Box(0.2).add_to(spec, 3.0)


# ------------------------------------------------------------------ bundled cylinders

@pytest.mark.parametrize("h", [0.09, 0.12, 0.15, 0.168, 0.2, 0.25, 0.3, 0.33])
def test_cylinder_layers_fit_below_height(h):
    obs = BundledCylinders(h)
    _, model, data, info = scene(obs)
    n = len(info.details["layers"])
    assert info.details["layers"] == [4 - k for k in range(n)]
    assert info.top_height <= h + 1e-9
    assert BundledCylinders.stack_top(n + 1, 0.09) > h  # one more layer would not fit
    tops = [data.geom_xpos[gid(model, g)][2] + model.geom_size[gid(model, g)][0]
            for g in info.geoms]
    assert max(tops) == pytest.approx(info.top_height, abs=1e-9)
    assert info.top_height == pytest.approx(0.09 * (1 + (n - 1) * SQRT3_2), abs=1e-12)
    # layer k: base_tubes - k tubes, centred, d*sqrt(3)/2 above the one below
    by_layer: dict[int, list[float]] = {}
    for g in info.geoms:
        p = data.geom_xpos[gid(model, g)]
        k = round((p[2] - 0.045) / (0.09 * SQRT3_2))
        assert p[2] == pytest.approx(0.045 + k * 0.09 * SQRT3_2, abs=1e-12)
        by_layer.setdefault(k, []).append(p[0])
    assert [len(by_layer[k]) for k in sorted(by_layer)] == info.details["layers"]
    for k in by_layer:
        assert np.mean(by_layer[k]) == pytest.approx(X0 + 0.18, abs=1e-12)


def test_cylinder_geometry_paper_values():
    info25 = scene(BundledCylinders(0.25))[3]
    assert info25.details["layers"] == [4, 3, 2]
    assert info25.top_height == pytest.approx(0.2459, abs=1e-4)
    assert info25.far_x == pytest.approx(X0 + 0.36)
    _, model, data, info = scene(BundledCylinders(0.15, layers="nearest"))
    assert info.details["layers"] == [4, 3] and info.top_height == pytest.approx(0.1679, abs=1e-4)
    assert scene(BundledCylinders(0.15))[3].details["layers"] == [4]
    # tubes lie along y, 70 cm long, 9 cm across; flank line through outer tubes at 60 deg
    g0, g1 = gid(model, "obstacle/cylinders/tube_0_0"), gid(model, "obstacle/cylinders/tube_1_0")
    axis = data.geom_xmat[g0].reshape(3, 3)[:, 2]
    np.testing.assert_allclose(np.abs(axis), [0, 1, 0], atol=1e-12)
    assert model.geom_size[g0][:2] == pytest.approx([0.045, 0.35])
    d = data.geom_xpos[g1] - data.geom_xpos[g0]
    assert math.degrees(math.atan2(d[2], d[0])) == pytest.approx(60.0)
    assert info.details["flank_deg"] == 60.0


def test_cylinder_height_limits():
    with pytest.raises(ObstacleError, match=r"cylinders.height=0.45 m needs 5 layers .* base_tubes=4"):
        BundledCylinders(0.45)
    BundledCylinders(0.4)  # 4 layers (top 0.324) fit, a 5th (top 0.402) would not
    BundledCylinders(0.45, base_tubes=5)
    with pytest.raises(ObstacleError, match="cylinders.height must be >= tube_diameter"):
        BundledCylinders(0.05)
    with pytest.raises(ObstacleError, match="cylinders.base_tubes must be >= 1, got 0"):
        BundledCylinders(0.1, base_tubes=0)
    with pytest.raises(ObstacleError, match="cylinders.layers must be one of fit, nearest"):
        BundledCylinders(0.1, layers="most")


# ------------------------------------------------------------------ two boxes

def test_two_boxes_geometry():
    obs = TwoBoxes()
    _, model, data, info = scene(obs)
    b1, b2 = info.details["boxes"]
    assert b1["near_x"] == X0 and b1["far_x"] == pytest.approx(X0 + 0.45)
    assert b2["near_x"] - b1["far_x"] == pytest.approx(0.5)
    assert info.far_x == pytest.approx(b2["far_x"]) and b2["far_x"] - b2["near_x"] == pytest.approx(0.45)
    assert info.top_height == pytest.approx(0.15)
    for label, box, h in (("first", b1, 0.15), ("second", b2, 0.13)):
        names = [n for n in info.geoms if n.startswith(f"obstacle/two-boxes/{label}")]
        beams = [n for n in names if "/beam_" in n]
        assert len(beams) >= 5
        tops = [data.geom_xpos[gid(model, n)][2] + model.geom_size[gid(model, n)][2] for n in names]
        assert max(tops) == pytest.approx(h, abs=1e-12)
        xs = sorted(data.geom_xpos[gid(model, n)][0] for n in beams)
        half = model.geom_size[gid(model, beams[0])][0]
        assert xs[0] - half == pytest.approx(box["near_x"]) and xs[-1] + half == pytest.approx(box["far_x"])
        for n in beams:
            g = gid(model, n)
            assert model.geom_friction[g, 0] == pytest.approx(0.3) and model.geom_priority[g] == 2
    nobeams = scene(TwoBoxes(beams=False, gap=0.0))[3]
    assert nobeams.details["boxes"][1]["near_x"] == pytest.approx(X0 + 0.45) and len(nobeams.geoms) == 2


def test_two_boxes_validation():
    with pytest.raises(ObstacleError, match="two-boxes.gap must be >= 0 m, got -0.1"):
        TwoBoxes(gap=-0.1)
    with pytest.raises(ObstacleError, match="two-boxes.second must be > beam_thickness"):
        TwoBoxes(second=0.01)
    TwoBoxes(second=0.01, beams=False)
    with pytest.raises(ObstacleError, match="two-boxes.beam_pitch must be >= beam_width"):
        TwoBoxes(beam_pitch=0.01)


# ------------------------------------------------------------------ pile

@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pile_settles_within_footprint_and_height(seed):
    obs = CylinderPile()
    _, model, data, info = scene(obs, rng=seed)
    assert info.far_x == pytest.approx(X0 + 0.6) and info.top_height <= 0.2
    per_layer = info.details["pieces_per_layer"]
    assert per_layer[0] >= 10 and per_layer[1] >= 1
    masses = [model.body_mass[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, b)]
              for b in info.bodies]
    assert all(0.04 <= m <= 0.2 for m in masses)
    np.testing.assert_allclose(masses, info.details["masses"], rtol=1e-9)
    lo0, hi0 = obstacle_bounds(model, data, info)
    assert hi0[2] <= info.top_height + 0.003
    settle(model, data, 1.0)
    lo, hi = obstacle_bounds(model, data, info)
    tol = 0.01
    assert lo[0] >= X0 - tol and hi[0] <= X0 + 0.6 + tol
    assert lo[1] >= -0.3 - tol and hi[1] <= 0.3 + tol
    assert hi[2] <= 0.2 + 0.005 and hi[2] >= 0.15  # still a heap, not spread flat
    assert lo[2] >= -2e-3
    assert np.abs(data.qvel).max() < 0.1  # at rest


def test_pile_count_and_validation():
    full = CylinderPile().resolve(0)
    few = CylinderPile(count=5).resolve(0)
    assert len(few.layout) == 5 and all(p.layer == 0 for p in few.layout)
    assert CylinderPile(count=len(full.layout)).resolve(0).layout == full.layout
    with pytest.raises(ObstacleError, match=r"pile.count=1000 exceeds the \d+ pieces"):
        CylinderPile(count=1000).resolve(0)
    with pytest.raises(ObstacleError, match="pile.count must be >= 1, got 0"):
        CylinderPile(count=0)
    with pytest.raises(ObstacleError, match="pile.max_height must be >= diameter"):
        CylinderPile(max_height=0.05)
    with pytest.raises(ObstacleError, match="pile.piece_length must be bounded"):
        CylinderPile(piece_length=Normal(0.1, 0.02))
    with pytest.raises(ObstacleError, match="pile.piece_length must be > 0 m"):
        CylinderPile(piece_length=Uniform(-0.05, 0.1))
    single = CylinderPile(max_height=0.12).resolve(0)
    assert {p.layer for p in single.layout} == {0}
    with pytest.raises(ObstacleError, match="call .resolve"):
        CylinderPile().add_to(mujoco.MjSpec(), 0.0)


# ------------------------------------------------------------------ the pile's summit

def _tops(model, data, names):
    return np.array([obstacle_bounds(model, data, ObstacleInfo("p", "pile", 0, 0, 0, 0, geoms=[n]))[1][2]
                     for n in names])


@pytest.mark.parametrize("seed", [0, 1])
def test_the_pile_summit_is_its_settled_top_layer(seed):
    _, model, data, info = scene(CylinderPile(), rng=seed)
    assert info.heap == info.geoms and len(info.heap) == len(info.bodies)
    settle(model, data, 1.0)
    summit = Summit.of_cylinders(model, data, info.heap)
    tops = _tops(model, data, info.heap)
    assert summit.height == pytest.approx(tops.max(), abs=1e-9)
    names = {model.geom(int(g)).name for g in summit.geoms}
    r = CylinderPile().diameter / 2
    for name, top in zip(info.heap, tops):
        assert (name in names) == (top >= summit.height - r)
    layers = {f"{info.name}/piece_{i}": p.layer for i, p in enumerate(CylinderPile().resolve(seed).layout)}
    assert {layers[n] for n in names} == {1}            # the bridges, none of the bottom layer
    for box in ("box:0.15", "pipe"):
        assert scene(parse_obstacle(box))[3].heap == []  # fixed tops: no heap


def test_a_point_is_over_a_summit_piece_only_within_its_length_and_radius_and_above_it():
    _, model, data, info = scene(CylinderPile(), rng=0)
    settle(model, data, 1.0)
    summit = Summit.of_cylinders(model, data, info.heap)
    g = int(summit.geoms[0])
    c, u = data.geom_xpos[g].copy(), data.geom_xmat[g].reshape(3, 3)[:, 2].copy()
    r, half = summit.radius[0], summit.half_length[0]
    side = np.cross([0.0, 0.0, 1.0], u)
    side /= np.linalg.norm(side)
    up = np.array([0.0, 0.0, 1.0])
    assert summit.under(data, c + (r + 0.06) * up) == 0
    assert summit.under(data, c + 0.99 * half * u + 0.01 * up) == 0
    assert summit.under(data, c + 0.99 * r * side + 0.01 * up) == 0
    assert summit.under(data, c + 1.01 * half * u + 0.01 * up) is None
    assert summit.under(data, c + 1.01 * r * side + 0.01 * up) is None
    assert summit.under(data, c - 0.01 * up) is None


def test_a_summit_piece_knocked_off_the_heap_no_longer_counts():
    _, model, data, info = scene(CylinderPile(), rng=0)
    settle(model, data, 1.0)
    summit = Summit.of_cylinders(model, data, info.heap)
    first, second = (int(g) for g in summit.geoms[:2])
    assert summit.under(data, data.geom_xpos[first] + [0.0, 0.0, 0.06]) == 0
    qpos = model.jnt_qposadr[model.body_jntadr[model.geom_bodyid[first]]]
    data.qpos[qpos:qpos + 3] = [X0 + 1.0, 0.0, summit.radius[0]]     # on the ground, past the heap
    mujoco.mj_forward(model, data)
    assert summit.under(data, data.geom_xpos[first] + [0.0, 0.0, 0.06]) is None
    assert summit.under(data, data.geom_xpos[second] + [0.0, 0.0, 0.06]) == 1


def test_a_summit_piece_tipped_up_steeply_no_longer_counts():
    """A bridge tilted 45 deg, its top still at the summit's height, is no longer a lying
    piece of the top layer; at 20 deg it still is."""
    _, model, data, info = scene(CylinderPile(), rng=0)
    settle(model, data, 1.0)
    summit = Summit.of_cylinders(model, data, info.heap)
    g = int(summit.geoms[0])
    r, half = summit.radius[0], summit.half_length[0]
    qpos = model.jnt_qposadr[model.body_jntadr[model.geom_bodyid[g]]]
    centre = data.geom_xpos[g].copy()
    for tilt, counts in ((20.0, True), (45.0, False)):
        a = math.radians(tilt)
        axis = np.array([math.cos(a), 0.0, math.sin(a)])           # an x-axis bridge, nose up
        quat = np.zeros(4)
        mujoco.mju_quatZ2Vec(quat, axis)
        data.qpos[qpos + 3:qpos + 7] = quat
        data.qpos[qpos + 2] = summit.height - r * math.cos(a) - half * math.sin(a)   # top at the summit
        mujoco.mj_forward(model, data)
        c = data.geom_xpos[g]
        assert c[:2] == pytest.approx(centre[:2], abs=1e-9)
        assert (summit.under(data, c + [0.0, 0.0, 0.06]) == 0) is counts


def test_a_summit_needs_cylinder_pieces():
    _, model, data, info = scene(parse_obstacle("box:0.15"))
    with pytest.raises(ValueError, match="is not a cylinder geom"):
        Summit.of_cylinders(model, data, info.geoms)
    with pytest.raises(ValueError, match="at least one piece"):
        Summit.of_cylinders(model, data, [])


# ------------------------------------------------------------------ pipe

def test_pipe_wall_and_rocks():
    obs = PipeWithRocks()
    _, model, data, info = scene(obs, rng=3)
    R, t = 0.2, 0.01
    zc = info.details["axis_z"]
    assert zc == pytest.approx(R + t) and info.details["floor_z"] == pytest.approx(t)
    assert info.far_x == pytest.approx(X0 + 3.0)
    staves = [n for n in info.geoms if "/stave_" in n]
    assert len(staves) == 24 == info.details["staves"]
    for n in staves:  # inner face tangent to the circle of radius R, 3 m long
        g = gid(model, n)
        p, rot, s = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3), model.geom_size[g]
        normal = rot[:, 2]
        radial = np.array([0.0, p[1], p[2] - zc])
        assert abs(normal[0]) < 1e-12
        assert np.linalg.norm(radial) - s[2] == pytest.approx(R, abs=1e-9)
        np.testing.assert_allclose(np.abs(normal @ radial), np.linalg.norm(radial), atol=1e-9)
        assert 2 * s[0] == pytest.approx(3.0) and p[0] == pytest.approx(X0 + 1.5)
    rocks = [n for n in info.geoms if "/rock_" in n]
    assert len(rocks) == 6 and not info.bodies
    tops = []
    for r in info.details["rocks"]:
        assert X0 < r.x < X0 + 3.0
        assert abs(r.y) + max(r.size_x, r.size_y) / 2 < R
        assert all(0.05 <= s <= 0.12 for s in (r.size_x, r.size_y, r.size_z))
        assert r.z - r.size_z / 2 >= 0.0  # sunk into the wall, never below the ground
        tops.append(r.top)
    assert info.top_height == pytest.approx(max(tops))
    half = scene(PipeWithRocks(full=False, rocks=0), rng=3)[3]
    assert half.details["staves"] == 13 and half.details["ceiling_z"] is None
    assert half.top_height == pytest.approx(t)


def test_pipe_rocks_rest_on_their_flattest_side():
    """The default stands each rock on its smallest extent; ``rock_rest="drawn"`` keeps the
    drawn order. Both draw the same extents from the same seed."""
    flat, drawn = (PipeWithRocks(rock_rest=rest).resolve(7).layout for rest in ("flattest", "drawn"))
    assert any(r.size_z > min(r.size_x, r.size_y) for r in drawn)      # some stand on end
    for f, d in zip(flat, drawn):
        assert f.size_z == min(d.size_x, d.size_y, d.size_z) <= min(f.size_x, f.size_y)
        assert sorted((f.size_x, f.size_y, f.size_z)) == sorted((d.size_x, d.size_y, d.size_z))
        assert (f.x, f.y, f.yaw) == (d.x, d.y, d.yaw)
    assert parse_obstacle("pipe:rock_rest=drawn") == PipeWithRocks(rock_rest="drawn")
    with pytest.raises(ObstacleError, match="rock_rest"):
        parse_obstacle("pipe:rock_rest=upright")


def test_pipe_free_rocks_stay_inside():
    _, model, data, info = scene(PipeWithRocks(free_rocks=True, rocks=4), rng=5)
    assert len(info.bodies) == 4
    settle(model, data, 1.0)
    zc = info.details["axis_z"]
    for b in info.bodies:
        p = data.xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, b)]
        assert X0 < p[0] < X0 + 3.0
        assert math.hypot(p[1], p[2] - zc) < 0.2
    with pytest.raises(ObstacleError, match="pipe.rock_size must be < radius"):
        PipeWithRocks(rock_size=Uniform(0.1, 0.3))
    with pytest.raises(ObstacleError, match="pipe.radius must be > 0 m, got 0 m"):
        PipeWithRocks(radius=0)
    with pytest.raises(ObstacleError, match="pipe.staves must be >= 8"):
        PipeWithRocks(staves=4)


# ------------------------------------------------------------------ rng

@pytest.mark.parametrize("obs", [
    Box(Uniform(0.1, 0.2), length=Normal(0.45, 0.05, 0.3, 0.6)),
    BundledCylinders(Choice((0.15, 0.25, 0.3))),
    TwoBoxes(first=Uniform(0.12, 0.18), gap=Uniform(0.3, 0.6)),
    CylinderPile(),
    PipeWithRocks(),
], ids=lambda o: o.kind)
def test_same_seed_same_geometry_other_seed_other(obs):
    a = geometry(scene(obs, rng=11)[1])
    b = geometry(scene(obs, rng=11)[1])
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    assert obs.resolve(11) == obs.resolve(np.random.default_rng(11))
    others = [geometry(scene(obs, rng=s)[1]) for s in (12, 13, 14)]
    assert any(any(x.shape != y.shape or not np.array_equal(x, y) for x, y in zip(a, o))
               for o in others)


def test_resolve_draws_and_is_idempotent():
    obs = Box(Uniform(0.1, 0.2))
    assert not obs.is_resolved
    r = obs.resolve(0)
    assert r.is_resolved and isinstance(r.height, float) and 0.1 <= r.height < 0.2
    assert r.resolve(99) is r
    heights = {Box(Uniform(0.1, 0.2)).resolve(s).height for s in range(20)}
    assert len(heights) == 20
    with pytest.raises(ObstacleError, match=r"box.height must be > 0 m, got -.* \(drawn from normal"):
        Box(Normal(-1.0, 0.01)).resolve(0)
    with pytest.raises(ObstacleError, match="call .resolve"):
        Box(Uniform(0.1, 0.2)).add_to(mujoco.MjSpec(), 0.0)
    ints = {PipeWithRocks(rocks=Choice((2, 3))).resolve(s).rocks for s in range(20)}
    assert ints == {2, 3}


# ------------------------------------------------------------------ validation

@pytest.mark.parametrize("make, message", [
    (lambda: Box(-0.1), "box.height must be > 0 m, got -0.1"),
    (lambda: Box(0.0), "box.height must be > 0 m, got 0"),
    (lambda: Box(float("nan")), "box.height must be finite, got nan"),
    (lambda: Box(0.1, length=float("inf")), "box.length must be finite"),
    (lambda: Box(0.1, width=-1), "box.width must be > 0 m, got -1"),
    (lambda: Box("tall"), "box.height must be a number or a distribution"),
    (lambda: Box(Uniform(-0.1, 0.2)), "box.height must be > 0 m, got uniform"),
    (lambda: Box(0.1, friction=0), "box.friction must be > 0, got 0"),
    (lambda: TwoBoxes(beams="yes"), "two-boxes.beams must be true or false"),
    (lambda: CylinderPile(count=2.5), "pile.count must be an integer"),
    (lambda: BundledCylinders(0.2, tube_diameter=-0.09), "cylinders.tube_diameter must be > 0 m"),
])
def test_impossible_parameters(make, message):
    with pytest.raises(ObstacleError) as e:
        make()
    assert message in str(e.value)
    assert isinstance(e.value, ValueError) and e.value.field.split(".")[0] in OBSTACLES


def test_add_to_checks_arguments():
    with pytest.raises(ObstacleError, match="box.x0 must be a finite number"):
        Box(0.1).add_to(mujoco.MjSpec(), float("nan"))
    with pytest.raises(ObstacleError, match="needs a mujoco.MjSpec"):
        Box(0.1).add_to("scene.xml", 0.0)


# ------------------------------------------------------------------ spec strings

@pytest.mark.parametrize("text, expected", [
    ("box:0.15", Box(0.15)),
    ("BOX: 0.15 ", Box(0.15)),
    ("box:height=0.2,length=0.45", Box(0.2)),
    ("box:0.2,width=2", Box(0.2, width=2.0)),
    ("cylinders:0.25", BundledCylinders(0.25)),
    ("cylinders:0.15,layers=nearest,base_tubes=5", BundledCylinders(0.15, base_tubes=5, layers="nearest")),
    ("two-boxes", TwoBoxes()),
    ("two-boxes:0.15,0.13,beams=false", TwoBoxes(beams=False)),
    ("pile", CylinderPile()),
    ("pile:piece_length=uniform(0.05,0.15),count=10", CylinderPile(count=10)),
    ("pipe:rocks=choice(4,6),rock_size=U(0.05,0.1)",
     PipeWithRocks(rocks=Choice((4, 6)), rock_size=Uniform(0.05, 0.1))),
    ("box:height=normal(0.15,0.01,0.1,none)", Box(Normal(0.15, 0.01, 0.1, None))),
])
def test_parse_obstacle(text, expected):
    assert parse_obstacle(text) == expected


@pytest.mark.parametrize("obs", [
    Box(0.15), Box(0.2, length=0.5, width=1.0, friction=0.7), BundledCylinders(0.25),
    BundledCylinders(0.15, layers="nearest"), TwoBoxes(), TwoBoxes(0.2, 0.1, gap=0.0, beams=False),
    CylinderPile(), CylinderPile(count=7, piece_length=Choice((0.05, 0.1)), rolling_friction=0.0),
    PipeWithRocks(), PipeWithRocks(full=False, free_rocks=True, rock_shape="box", rocks=0),
    Box(Normal(0.15, 0.01)), Box(1 / 3), TwoBoxes(first=Uniform(0.1, 1 / 7)),
], ids=lambda o: o.to_spec())
def test_spec_round_trip(obs):
    text = obs.to_spec()
    assert text.startswith(obs.kind)
    assert parse_obstacle(text) == obs


@pytest.mark.parametrize("text, message", [
    ("", "spec is empty"),
    ("wall:0.1", "'wall' is not a known obstacle; known: box, cylinders, two-boxes, pile, pipe"),
    ("box", "box needs height"),
    ("box:", "has nothing after ':'"),
    ("box:0.1,,", "empty parameter"),
    ("box:foo=1", "box has no parameter 'foo'; parameters: height, length, width, friction"),
    ("box:height=", "box.height has no value"),
    ("box:height=abc", "box.height cannot be read from 'abc'"),
    ("box:height=uniform(0.1)", "uniform takes 2 arguments"),
    ("box:height=gamma(1,2)", "unknown distribution 'gamma'"),
    ("box:height=uniform(0.1,0.2", "unclosed '('"),
    ("box:0.1)", "unmatched ')'"),
    ("box:0.1,height=0.2", "box.height is given twice"),
    ("box:height=0.2,0.45", "positional value '0.45' after key=value"),
    ("box:1,2,3,4,5", "too many positional values"),
    ("box:-0.1", "box.height must be > 0 m, got -0.1"),
    ("two-boxes:beams=maybe", "two-boxes.beams must be true or false"),
    ("cylinders:0.2,base_tubes=3.5", "cylinders.base_tubes must be an integer"),
    ("cylinders:0.5", "needs 6 layers"),
    (None, "spec must be a string"),
])
def test_parse_obstacle_errors(text, message):
    with pytest.raises(ObstacleError) as e:
        parse_obstacle(text)
    assert message in str(e.value)


# ------------------------------------------------------------------ distributions

def test_distribution_draws():
    g = as_generator(0)
    u = [resolve(Uniform(1.0, 2.0), g) for _ in range(200)]
    assert all(1.0 <= x < 2.0 for x in u) and len(set(u)) == 200
    n = [resolve(Normal(0.0, 1.0, -0.5, 0.5), g) for _ in range(200)]
    assert min(n) == -0.5 and max(n) == 0.5  # clipped, not truncated
    assert {resolve(Choice((1, 2, 3)), g) for _ in range(100)} == {1.0, 2.0, 3.0}
    assert resolve(Normal(0.3, 0.0), 5) == 0.3
    assert resolve(0.25, None) == 0.25 and isinstance(resolve(3, 0), float)
    assert resolve(Uniform(0, 1), 7) == resolve(Uniform(0, 1), 7)
    assert as_generator(g) is g
    assert support(Normal(0, 1)) == (-math.inf, math.inf) and support(Choice((2, 1))) == (1.0, 2.0)
    assert support(Normal(0.3, 0.0, 0.4, 1.0)) == (0.4, 0.4)


@pytest.mark.parametrize("make, message", [
    (lambda: Uniform(0.2, 0.1), "Uniform.low must be < Uniform.high"),
    (lambda: Uniform(0.1, 0.1), "Uniform.low must be < Uniform.high"),
    (lambda: Uniform(float("nan"), 1), "Uniform.low must be finite"),
    (lambda: Normal(0, -1), "Normal.std must be >= 0, got -1"),
    (lambda: Normal(float("inf"), 1), "Normal.mean must be finite"),
    (lambda: Normal(0, 1, 1, 0), "Normal.low must be < Normal.high"),
    (lambda: Choice(()), "Choice.values must not be empty"),
    (lambda: Choice((1, float("nan"))), "Choice.values[1] must be finite"),
    (lambda: Choice(0.5), "Choice.values must be a sequence"),
    (lambda: resolve(float("nan")), "value must be finite"),
    (lambda: resolve(True), "value must be a number"),
    (lambda: as_generator(-1), "rng seed must be >= 0"),
    (lambda: as_generator("seed"), "rng must be an int seed"),
])
def test_distribution_validation(make, message):
    with pytest.raises(ValueError) as e:
        make()
    assert message in str(e.value)


@pytest.mark.parametrize("value", [0.15, 1 / 3, 4, Uniform(0.05, 0.15), Normal(0.1, 0.02),
                                   Normal(0.1, 0.02, None, 0.2), Normal(0.1, 0.02, 0.0, 0.2),
                                   Choice((0.1, 1 / 7))])
def test_value_text_round_trip(value):
    assert parse_value(format_value(value)) == value
