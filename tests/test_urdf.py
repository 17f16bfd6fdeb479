"""The exported URDF loads into a Pinocchio model equivalent to ``build_model(design)``."""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from climbcap.model import build_model
from climbcap.presets import preset
from climbcap.urdf import export_urdf, model_to_urdf

DESIGNS = {
    "paper": preset("paper"),
    "four_segments": dataclasses.replace(preset("paper"), n_segments=4),
    "scaled_head_electronics": dataclasses.replace(
        preset("paper").scaled(length=1.3, mass=0.7), n_segments=3,
        masses=dataclasses.replace(preset("paper").masses.scaled(0.7), electronics_segment=1)),
}


@dataclasses.dataclass
class Pair:
    ref: pin.Model
    urdf: pin.Model
    q_map: np.ndarray
    """q_urdf = q_ref[q_map]"""
    v_map: np.ndarray
    """v_urdf = v_ref[v_map]"""


def _pair(design, path) -> Pair:
    ref = build_model(design).model
    export_urdf(design, path)
    urdf = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer(), "root")
    q_map = np.zeros(urdf.nq, int)
    v_map = np.zeros(urdf.nv, int)
    for j in range(1, urdf.njoints):
        jr = ref.getJointId(urdf.names[j])
        assert jr < ref.njoints, urdf.names[j]
        a, b = urdf.joints[j], ref.joints[jr]
        assert (a.nq, a.nv) == (b.nq, b.nv)
        q_map[a.idx_q:a.idx_q + a.nq] = np.arange(b.idx_q, b.idx_q + b.nq)
        v_map[a.idx_v:a.idx_v + a.nv] = np.arange(b.idx_v, b.idx_v + b.nv)
    return Pair(ref, urdf, q_map, v_map)


@pytest.fixture(scope="module", params=sorted(DESIGNS))
def pair(request, tmp_path_factory) -> Pair:
    path = tmp_path_factory.mktemp("urdf") / f"{request.param}.urdf"
    return _pair(DESIGNS[request.param], path)


def _op_frames(model: pin.Model) -> list[str]:
    return [f.name for f in model.frames if f.type == pin.FrameType.OP_FRAME]


# ---------------------------------------------------------------- structure
def test_dimensions_and_joint_names(pair):
    ref, urdf = pair.ref, pair.urdf
    assert (urdf.nq, urdf.nv, urdf.njoints) == (ref.nq, ref.nv, ref.njoints)
    assert sorted(urdf.names) == sorted(ref.names)
    assert urdf.names[1] == ref.names[1] == "root"
    assert sorted(pair.q_map) == list(range(ref.nq))
    assert sorted(pair.v_map) == list(range(ref.nv))


def test_masses_inertias_and_limits(pair):
    ref, urdf = pair.ref, pair.urdf
    assert sum(i.mass for i in urdf.inertias) == pytest.approx(sum(i.mass for i in ref.inertias),
                                                               abs=1e-12)
    for j in range(1, urdf.njoints):
        jr = ref.getJointId(urdf.names[j])
        a, b = urdf.inertias[j], ref.inertias[jr]
        assert a.mass == pytest.approx(b.mass, abs=1e-12)
        np.testing.assert_allclose(a.lever, b.lever, atol=1e-12)
        np.testing.assert_allclose(a.inertia, b.inertia, atol=1e-12)
        assert urdf.parents[j] == urdf.getJointId(ref.names[ref.parents[jr]])
    q_ref_lo, q_ref_hi = ref.lowerPositionLimit, ref.upperPositionLimit
    rev = pair.q_map[7:]
    np.testing.assert_array_equal(urdf.lowerPositionLimit[7:], q_ref_lo[rev])
    np.testing.assert_array_equal(urdf.upperPositionLimit[7:], q_ref_hi[rev])


def test_every_frame_name_survives(pair):
    ref_names = {f.name for f in pair.ref.frames}
    urdf_names = {f.name for f in pair.urdf.frames}
    assert ref_names <= urdf_names
    ops = set(_op_frames(pair.ref))
    assert {"head_joint", "antenna_tip", "foot_1_left", "hook_1_right", "belly_2_rear_left"} <= ops


# ---------------------------------------------------------------- kinematics and dynamics
@st.composite
def configurations(draw, nq: int):
    """(fractions in [0, 1] for the revolute joints, free-flyer pose (xyz, quaternion))."""
    unit = st.floats(0.0, 1.0, allow_nan=False)
    fractions = np.array(draw(st.lists(unit, min_size=nq - 7, max_size=nq - 7)))
    xyz = np.array(draw(st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3)))
    quat = np.array(draw(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4)))
    if np.linalg.norm(quat) < 1e-3:
        quat = np.array([0.0, 0.0, 0.0, 1.0])
    return fractions, xyz, quat / np.linalg.norm(quat)


MAX_NQ = max(build_model(d).model.nq for d in DESIGNS.values())


@settings(max_examples=60, deadline=None)
@given(sample=configurations(MAX_NQ))
def test_random_configurations_match(pair, sample):
    ref, urdf = pair.ref, pair.urdf
    fractions, xyz, quat = sample
    lo, hi = ref.lowerPositionLimit[7:], ref.upperPositionLimit[7:]
    q_ref = np.concatenate([xyz, quat, lo + fractions[:ref.nq - 7] * (hi - lo)])
    q_urdf = q_ref[pair.q_map]

    ref_data, urdf_data = ref.createData(), urdf.createData()
    np.testing.assert_allclose(pin.centerOfMass(urdf, urdf_data, q_urdf),
                               pin.centerOfMass(ref, ref_data, q_ref), atol=1e-9, rtol=0)

    pin.framesForwardKinematics(ref, ref_data, q_ref)
    pin.framesForwardKinematics(urdf, urdf_data, q_urdf)
    for f in ref.frames:
        a = urdf_data.oMf[urdf.getFrameId(f.name)]
        b = ref_data.oMf[ref.getFrameId(f.name)]
        np.testing.assert_allclose(a.translation, b.translation, atol=1e-9, rtol=0, err_msg=f.name)
        np.testing.assert_allclose(a.rotation, b.rotation, atol=1e-9, rtol=0, err_msg=f.name)

    g_ref = pin.computeGeneralizedGravity(ref, ref_data, q_ref)
    g_urdf = pin.computeGeneralizedGravity(urdf, urdf_data, q_urdf)
    np.testing.assert_allclose(g_urdf, g_ref[pair.v_map], atol=1e-9, rtol=0)


def test_nominal_op_frames_match(pair):
    """Spelled out for the named operational frames at the neutral configuration."""
    ref, urdf = pair.ref, pair.urdf
    q_ref = pin.neutral(ref)
    ref_data, urdf_data = ref.createData(), urdf.createData()
    pin.framesForwardKinematics(ref, ref_data, q_ref)
    pin.framesForwardKinematics(urdf, urdf_data, q_ref[pair.q_map])
    for name in _op_frames(ref):
        assert urdf.existFrame(name)
        np.testing.assert_allclose(urdf_data.oMf[urdf.getFrameId(name)].homogeneous,
                                   ref_data.oMf[ref.getFrameId(name)].homogeneous, atol=1e-9)


# ---------------------------------------------------------------- file output
def test_export_writes_file(tmp_path):
    design = preset("paper")
    path = tmp_path / "paper.urdf"
    text = export_urdf(design, path)
    written = path.read_text(encoding="utf-8")
    assert written == text
    assert written.startswith("<?xml")
    assert '<robot name="paper"' in written
    root = ET.fromstring(written)
    assert root.tag == "robot"
    n_revolute = sum(1 for j in root.iter("joint") if j.get("type") == "revolute")
    assert n_revolute == build_model(design).model.nv - 6


def test_export_without_path_and_determinism():
    design = preset("paper")
    assert export_urdf(design) == model_to_urdf(build_model(design))
    assert export_urdf(design) == export_urdf(design)
