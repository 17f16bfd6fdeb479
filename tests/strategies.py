"""Hypothesis strategies for climbcap designs."""

from __future__ import annotations

from hypothesis import strategies as st

from climbcap import (AntennaGeometry, BodyGeometry, HeadGeometry, LegGeometry, MassDistribution,
                      RobotDesign)
from climbcap.presets import preset


def _scale(x):
    return st.floats(1.0 - x, 1.0 + x, allow_nan=False)


@st.composite
def designs(draw) -> RobotDesign:
    """Valid designs around the paper's robot: 3-8 segments, every dimension and mass
    perturbed independently (lengths by up to +/-30 %, masses by up to a factor 2)."""
    p = preset("paper")
    n = draw(st.integers(3, 8))
    pitch = p.body.segment_pitch * draw(_scale(0.3))
    body = BodyGeometry(segment_pitch=pitch, length=pitch * draw(st.floats(0.5, 0.95)),
                        width=p.body.width * draw(_scale(0.3)),
                        height=p.body.height * draw(_scale(0.2)),
                        joint_height=p.body.joint_height * draw(_scale(0.3)))
    head_len = p.head.length * draw(_scale(0.3))
    head = HeadGeometry(length=head_len, box_length=head_len * draw(st.floats(0.3, 0.9)))
    belly = p.belly_clearance * draw(_scale(0.2))
    attach = p.legs.attach_height * draw(_scale(0.3))
    radius = p.legs.foot_radius * draw(_scale(0.3))
    drop = belly + attach - radius
    legs = LegGeometry(setback=min(pitch, head_len) * draw(st.floats(0.1, 0.6)), attach_height=attach,
                       length=drop * draw(st.floats(1.1, 2.0)), foot_radius=radius)
    reach = (belly + body.joint_height) / 0.766
    antenna = AntennaGeometry(length=reach * draw(st.floats(1.05, 1.6)))
    m = p.masses
    f = st.floats(0.5, 2.0)
    masses = MassDistribution(head=m.head * draw(f), segment=m.segment * draw(f), leg=m.leg * draw(f),
                              antenna=m.antenna * draw(f), electronics=m.electronics * draw(f),
                              electronics_segment=draw(st.integers(1, n)))
    return RobotDesign(name="drawn", n_segments=n, body=body, head=head, legs=legs, antenna=antenna,
                       masses=masses, stall_torque=p.stall_torque, mu=draw(st.floats(0.2, 1.2)),
                       belly_clearance=belly)
