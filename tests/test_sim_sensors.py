"""Sensor synthesis (sim.sensors): laws of the count curves and MuJoCo contact-force extraction."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from controller.sensing import antenna_hit, foot_contact
from sim.sensors import (CapacitanceModel, FsrModel, SensorSynthesizer, geom_normal_forces,
                         resolve_rng)

forces = st.floats(min_value=0.0, allow_nan=False, allow_infinity=False)
FSR, CAP = FsrModel(), CapacitanceModel()
G = 9.81


# ---------------------------------------------------------------------------- FSR curve

@given(forces, forces)
def test_fsr_monotone_non_decreasing(f1, f2):
    lo, hi = sorted((f1, f2))
    assert FSR.counts(lo) <= FSR.counts(hi)


@given(st.lists(forces, min_size=1, max_size=20))
def test_fsr_counts_are_integers_in_range(fs):
    c = FSR.counts(fs)
    assert c.dtype.kind == "i" and c.shape == (len(fs),)
    assert np.all((0 <= c) & (c <= 1023))
    assert [int(FSR.counts(f)) for f in fs] == c.tolist()      # scalar path == vector path


def test_fsr_anchor_points():
    assert int(FSR.counts(0.0)) == 0
    assert int(FSR.counts(1.0)) == 300
    assert FSR.counts(10.0) > 950
    assert int(FSR.counts(10.0)) == 1023
    assert FSR.counts(0.999) <= 300 < FSR.counts(1.01)
    # the controller's hit threshold (> 300) sits just above 1 N
    assert not antenna_hit(FSR.counts([1.0, 1.0])) and antenna_hit(FSR.counts([1.01, 0.0]))


@given(st.floats(0.05, 5.0), st.integers(1, 1000), st.floats(1.5, 50.0))
def test_fsr_anchor_points_any_constants(hit_force, hit_count, ratio):
    m = FsrModel(hit_force=hit_force, hit_count=min(hit_count, 1022), saturation_force=ratio * hit_force)
    assert int(m.counts(hit_force)) == m.hit_count
    assert int(m.counts(0.0)) == 0
    assert int(m.counts(m.saturation_force)) == 1023


def test_fsr_noise_reproducible_and_bounded():
    noisy = FsrModel(noise_std=20.0)
    f = np.linspace(0.0, 12.0, 200)
    a, b = noisy.counts(f, rng=7), noisy.counts(f, rng=7)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, noisy.counts(f, rng=8))
    assert not np.array_equal(a, FSR.counts(f))
    assert np.all((0 <= a) & (a <= 1023)) and a.dtype.kind == "i"
    g1, g2 = np.random.default_rng(3), np.random.default_rng(3)
    assert np.array_equal(noisy.counts(f, rng=g1), noisy.counts(f, rng=g2))
    assert np.array_equal(FSR.counts(f, rng=1), FSR.counts(f, rng=2))   # noiseless ignores rng


# ---------------------------------------------------------------------------- capacitance curve

@given(forces, forces)
def test_capacitance_monotone_non_increasing(f1, f2):
    lo, hi = sorted((f1, f2))
    assert CAP.counts(lo) >= CAP.counts(hi)


@given(st.lists(forces, min_size=1, max_size=20))
def test_capacitance_counts_are_integers_in_range(fs):
    c = CAP.counts(fs)
    assert c.dtype.kind == "i" and c.shape == (len(fs),)
    assert np.all((0 <= c) & (c <= 1023))


def test_capacitance_suspended_and_grounded():
    assert int(CAP.counts(0.0)) == 230 > 200
    assert CAP.counts(1.0) < 5
    assert foot_contact(CAP.counts(np.array([1.0, 0.0]))).tolist() == [True, False]


def test_capacitance_noise_reproducible():
    noisy = CapacitanceModel(noise_std=3.0)
    f = np.linspace(0.0, 0.3, 100)
    assert np.array_equal(noisy.counts(f, rng=11), noisy.counts(f, rng=11))
    assert not np.array_equal(noisy.counts(f, rng=11), CAP.counts(f))


@pytest.mark.parametrize("model", [FSR, CAP], ids=["fsr", "capacitance"])
@pytest.mark.parametrize("bad", [-1.0, -1e-12, math.nan, math.inf, [0.5, math.nan], [1.0, -0.1], "x"])
def test_bad_force_raises(model, bad):
    with pytest.raises(ValueError):
        model.counts(bad)


@pytest.mark.parametrize("kwargs", [dict(hit_force=0.0), dict(hit_count=0), dict(hit_count=1023),
                                    dict(saturation_force=0.5), dict(noise_std=-1.0),
                                    dict(max_count=2000), dict(hit_force=math.nan)])
def test_fsr_bad_constants(kwargs):
    with pytest.raises(ValueError):
        FsrModel(**kwargs)


@pytest.mark.parametrize("kwargs", [dict(width=0.0), dict(grounded=300), dict(suspended=2000),
                                    dict(contact_force=-0.1), dict(noise_std=math.inf)])
def test_capacitance_bad_constants(kwargs):
    with pytest.raises(ValueError):
        CapacitanceModel(**kwargs)


def test_resolve_rng_records_a_replayable_seed():
    g, seed = resolve_rng(42)
    assert seed == 42
    g, seed = resolve_rng(np.random.default_rng(5))
    assert np.array_equal(g.normal(size=4), np.random.default_rng(seed).normal(size=4))
    g, seed = resolve_rng(None)
    assert np.array_equal(g.normal(size=4), np.random.default_rng(seed).normal(size=4))
    with pytest.raises(TypeError):
        resolve_rng(1.5)


# ---------------------------------------------------------------------------- MuJoCo

MASS, R = 0.2, 0.05


def _scene(balls, *, cone=mujoco.mjtCone.mjCONE_PYRAMIDAL, gravity=-G, ceiling=None):
    """Plane at z = 0 plus free spheres ``{name: z}`` of mass 0.2 kg, radius 5 cm."""
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.option.cone = cone
    spec.option.gravity = [0.0, 0.0, gravity]
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2, 2, 0.1])
    if ceiling is not None:       # a plane facing down
        spec.worldbody.add_geom(name="ceiling", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2, 2, 0.1],
                                pos=[0, 0, ceiling], quat=[0, 1, 0, 0])
    for i, (name, z) in enumerate(balls.items()):
        body = spec.worldbody.add_body(name=name, pos=[0.3 * i, 0, z])
        body.add_freejoint()
        body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[R, 0, 0], mass=MASS)
    model = spec.compile()
    return model, mujoco.MjData(model)


def _settle(model, data, seconds=1.0):
    mujoco.mj_step(model, data, nstep=int(round(seconds / model.opt.timestep)))


def _reference(model, data, ids):
    """Per-geom normal force through mj_contactForce, one contact at a time."""
    out, f6 = np.zeros(len(ids)), np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        if c.efc_address < 0 or c.exclude != 0:
            continue
        mujoco.mj_contactForce(model, data, i, f6)
        for k, g in enumerate(ids):
            if g in (c.geom1, c.geom2):
                out[k] += f6[0]
    return out


@pytest.mark.parametrize("cone", [mujoco.mjtCone.mjCONE_PYRAMIDAL, mujoco.mjtCone.mjCONE_ELLIPTIC],
                         ids=["pyramidal", "elliptic"])
def test_resting_sphere_carries_its_weight(cone):
    model, data = _scene({"ball": R}, cone=cone)
    _settle(model, data)
    ball = model.geom("ball").id
    (f,) = geom_normal_forces(model, data, [ball])
    assert f == pytest.approx(MASS * G, rel=0.02)
    assert geom_normal_forces(model, data, ["floor"])[0] == pytest.approx(f)    # names, geom1 side
    assert geom_normal_forces(model, data, [ball, ball]).tolist() == [f, f]


def test_sphere_in_the_air_has_no_force():
    model, data = _scene({"ball": 0.5})
    _settle(model, data, 0.1)
    assert data.ncon == 0
    assert geom_normal_forces(model, data, ["ball", "floor"]).tolist() == [0.0, 0.0]


def test_contacts_without_constraint_rows_carry_no_force():
    # MuJoCo marks a detected contact that makes no constraint (excluded, in the margin gap)
    # with efc_address -1; such contacts are hard to stage, so mark a resting one by hand
    model, data = _scene({"ball": R})
    _settle(model, data, 0.2)
    assert geom_normal_forces(model, data, ["ball"])[0] > 1.0
    data.contact.efc_address[:data.ncon] = -1
    assert geom_normal_forces(model, data, ["ball"]).tolist() == [0.0]
    assert _reference(model, data, [model.geom("ball").id]).tolist() == [0.0]


@pytest.mark.parametrize("cone", [mujoco.mjtCone.mjCONE_PYRAMIDAL, mujoco.mjtCone.mjCONE_ELLIPTIC],
                         ids=["pyramidal", "elliptic"])
def test_vectorized_forces_match_mj_contact_force(cone):
    """A pile of boxes, capsules and spheres of every condim, compared contact by contact."""
    rng = np.random.default_rng(0)
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.option.cone = cone
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2, 2, 0.1],
                            condim=1)        # a pair's condim is the larger of the two
    types = [mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_SPHERE]
    for i in range(12):
        body = spec.worldbody.add_body(pos=[*rng.uniform(-0.08, 0.08, 2), 0.06 + 0.07 * i],
                                       quat=rng.normal(size=4))
        body.add_freejoint()
        body.add_geom(type=types[i % 3], size=[0.03, 0.02, 0.025], mass=0.1,
                      condim=[1, 3, 4, 6][i % 4])
    model = spec.compile()
    data = mujoco.MjData(model)
    ids = list(range(model.ngeom))
    checked, dims = 0, set()
    for _ in range(30):
        mujoco.mj_step(model, data, nstep=25)
        np.testing.assert_allclose(geom_normal_forces(model, data, ids), _reference(model, data, ids),
                                   rtol=1e-12, atol=1e-12)
        checked += data.ncon
        dims |= {int(d) for d in data.contact.dim[:data.ncon]}
    assert checked > 100
    assert dims == {1, 3, 4, 6}


def test_bad_geoms_raise():
    model, data = _scene({"ball": R})
    with pytest.raises(ValueError):
        geom_normal_forces(model, data, ["nope"])
    with pytest.raises(ValueError):
        geom_normal_forces(model, data, [model.ngeom])
    with pytest.raises(ValueError):
        SensorSynthesizer(model, [], ["ball"])
    with pytest.raises(ValueError):
        SensorSynthesizer(model, ["ball"], ["ball"], fsr_split="left")


def test_synthesizer_foot_grounded_antenna_in_the_air():
    model, data = _scene({"foot": R, "antenna": 0.5})
    synth = SensorSynthesizer(model, ["antenna"], [model.geom("foot").id], rng=3)
    _settle(model, data, 0.05)   # the antenna ball is still falling, far above the floor
    fsr, cap = synth.read(data)
    assert fsr.shape == (2,) and cap.shape == (1,) and fsr.dtype.kind == cap.dtype.kind == "i"
    assert fsr.tolist() == [0, 0]
    assert cap[0] < 5 and foot_contact(cap).tolist() == [True]
    assert not antenna_hit(fsr)
    assert synth.seed == 3 and synth.n_feet == 1


def test_synthesizer_antenna_hit_and_suspended_foot():
    model, data = _scene({"antenna": R, "foot": 0.5})
    synth = SensorSynthesizer(model, ["antenna"], ["foot"])
    _settle(model, data, 0.05)
    ff, _ = synth.forces(data)
    assert ff[0] == ff[1] == pytest.approx(MASS * G, rel=0.05)
    fsr, cap = synth.read(data)
    assert antenna_hit(fsr) and fsr[0] == fsr[1] == FSR.counts(ff[0])
    assert int(cap[0]) == 230 and not foot_contact(cap)[0]
    assert isinstance(synth.seed, int)


def test_updown_split_follows_the_push():
    # resting on the floor: pushed up -> FSR 0
    model, data = _scene({"antenna": R})
    _settle(model, data, 0.5)
    fsr, _ = SensorSynthesizer(model, ["antenna"], [], fsr_split="updown").read(data)
    assert fsr[0] > 300 and fsr[1] == 0
    # gravity reversed, pressed against a ceiling: pushed down -> FSR 1
    model, data = _scene({"antenna": 0.3}, gravity=G, ceiling=0.3 + R)
    _settle(model, data, 0.5)
    fsr, _ = SensorSynthesizer(model, ["antenna"], [], fsr_split="updown").read(data)
    assert fsr[0] == 0 and fsr[1] > 300


def test_synthesizer_noise_replays_from_seed():
    noisy = dict(fsr=FsrModel(noise_std=10.0), capacitance=CapacitanceModel(noise_std=2.0))
    model, data = _scene({"foot": R, "antenna": R})
    _settle(model, data, 0.2)
    a = SensorSynthesizer(model, ["antenna"], ["foot"], rng=np.random.default_rng(9), **noisy)
    b = SensorSynthesizer(model, ["antenna"], ["foot"], rng=a.seed, **noisy)
    for _ in range(5):
        ra, rb = a.read(data), b.read(data)
        assert all(np.array_equal(x, y) for x, y in zip(ra, rb))


def test_compiled_contact_loads_equal_the_numpy_path(paper):
    """The compiled read gives the numpy path's forces and counts, on a walking robot."""
    from sim.mjcf import compile_model, scene_spec
    from sim.obstacles import Box
    from sim.plant import SimPlant
    from controller import make_controller
    spec, _ = scene_spec(paper, obstacle=Box(height=0.1), obstacle_x=0.25)
    model = compile_model(spec)
    data = mujoco.MjData(model)
    plant = SimPlant(model, data, paper, 3.0)
    controller = make_controller("feedback", paper)
    synth = plant.sensors
    assert synth._compiled
    checked = 0
    for tick in range(400):
        plant.write(controller.update(plant.read()))
        mujoco.mj_step(model, data, nstep=5)
        if tick % 20 == 0:
            fast, fast_counts = synth.forces(data), synth.read(data)
            synth._compiled = False
            slow, slow_counts = synth.forces(data), synth.read(data)
            synth._compiled = True
            assert all(a.tolist() == b.tolist() for a, b in zip(fast_counts, slow_counts))
            assert np.allclose(fast[0], slow[0], rtol=1e-12, atol=1e-12)
            assert np.allclose(fast[1], slow[1], rtol=1e-12, atol=1e-12)
            checked += bool(data.ncon)
    assert checked >= 15


@pytest.mark.parametrize("obstacle, antenna_contact", [("box:0.15", "tip"), ("box:0.15", "shaft"),
                                                      ("cylinders:0.2", "tip")])
def test_touch_sensors_read_the_contact_list_sums(paper, obstacle, antenna_contact):
    """The MuJoCo touch sensors the plant reads (sim.mjcf.TOUCH_PREFIX) sum exactly the
    normal forces the contact list gives per foot and over the antenna, bit for bit, on a
    robot walking into an obstacle; with no contact at all both read 0 N."""
    from controller import make_controller
    from sim._kernels import elliptic_contact_loads
    from sim.mjcf import SimSettings, compile_model, scene_spec
    from sim.obstacles import parse_obstacle
    from sim.plant import SimPlant
    settings = SimSettings(antenna_contact=antenna_contact)
    spec, _ = scene_spec(paper, settings, obstacle=parse_obstacle(obstacle), obstacle_x=0.3)
    model = compile_model(spec)
    data = mujoco.MjData(model)
    plant = SimPlant(model, data, paper, 3.0)
    synth = plant.sensors
    assert synth.touch_adr is not None and synth._fused is not None
    n = synth.n_feet
    controller = make_controller("feedback", paper)
    loaded = antenna_loaded = 0
    for _ in range(900):                           # 9 s: the head reaches the obstacle
        plant.write(controller.update(plant.read()))
        mujoco.mj_step(model, data, nstep=4)
        con = data.contact
        antenna, feet = elliptic_contact_loads(con.efc_address, con.exclude, con.geom, data.efc_force,
                                               synth._foot_slot, synth._is_antenna, n)
        touch = data.sensordata[synth.touch_adr:synth.touch_adr + 1 + n]
        assert touch[0] == max(antenna, 0.0) and touch[1:].tolist() == np.maximum(feet, 0.0).tolist()
        loaded += int(np.count_nonzero(feet > 0))
        antenna_loaded += antenna > 0
    assert loaded > 1000 and antenna_loaded > 20
    data.qpos[2] += 0.5                            # lifted clear of everything
    mujoco.mj_forward(model, data)
    assert data.ncon == 0 and not data.sensordata[synth.touch_adr:synth.touch_adr + 1 + n].any()
    touch_counts = synth.read(data)
    synth.touch_adr = None
    assert [c.tolist() for c in touch_counts] == [c.tolist() for c in synth.read(data)]


def test_read_follows_a_sensor_model_swapped_after_construction(paper):
    """The one-call compiled read keeps the models it was built for; a model set later is
    used (through the general path), not the stale constants."""
    from sim.mjcf import SimSettings, compile_model, scene_spec
    from sim.plant import SimPlant
    from sim.sensors import _to_counts
    spec, _ = scene_spec(paper, SimSettings())
    model = compile_model(spec)
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=50)          # standing: the feet carry the weight
    synth = SimPlant(model, data, paper, 3.0).sensors
    assert data.ncon and synth._fused is not None
    before = synth.read(data)[1]
    synth.capacitance = CapacitanceModel(contact_force=50.0)     # needs 50 N to read contact
    after = synth.read(data)[1]
    assert after.tolist() == _to_counts(synth.capacitance._curve(synth.forces(data)[1]), 0.0, None).tolist()
    assert after.tolist() != before.tolist()


@settings(max_examples=200, deadline=None)
@given(st.floats(0, 50), st.lists(st.floats(0, 50), min_size=1, max_size=16))
def test_compiled_counts_equal_the_curves(antenna, feet):
    from sim._kernels import noiseless_counts
    from sim.sensors import _FORCE_CAP, _to_counts
    fsr, cap = FsrModel(), CapacitanceModel()
    feet = np.array(feet)
    fsr_c, cap_c, ok = noiseless_counts(antenna, feet, float(fsr.max_count), fsr._a, fsr._p, fsr.hit_force,
                                        float(cap.grounded), float(cap.suspended), cap._s0,
                                        cap.contact_force, cap.width, _FORCE_CAP)
    assert ok
    assert fsr_c.tolist() == _to_counts(fsr._curve(np.array([antenna, antenna])), 0.0, None).tolist()
    assert cap_c.tolist() == _to_counts(cap._curve(feet), 0.0, None).tolist()
