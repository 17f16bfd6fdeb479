"""The paper's Fig. 8 story drives the feedback controller through raise-up, drag and descent."""

from __future__ import annotations

import numpy as np

from controller import FeedbackController, OpenLoopController

from story import frames


def _collapse(values):
    out = []
    for v in values:
        if not out or out[-1] != v:
            out.append(v)
    return out


def test_fig8_story_phase_sequence_and_joints(paper):
    ctrl = FeedbackController(paper)
    stages = [stage for _, stage in frames(paper, ctrl)]
    log = ctrl.log.decisions()
    branches = _collapse(log["branch"].tolist())
    # approach on the ground, raise up the face, pitch down once clear, follow the top, descend
    assert branches == ["follow", "raise", "no-hit", "follow", "no-hit"]
    joints = [j for j in _collapse(log["pitch_joint"].tolist()) if j]
    assert joints == [1, 2, 3, 4]                       # floating segments 2..5 in turn
    segments = [s for s in _collapse(log["floating"].tolist()) if s]
    assert segments == [2, 3, 4, 5]
    head = ctrl.log.arrays()["head_angle"]
    stage = np.array(stages)
    assert head[stage == "face"].max() > np.radians(15)     # the head rises up the face
    assert head[stage == "descent"][-1] < -np.radians(30)   # and pitches down over the far side


def test_pitch_down_wins_the_head_joint_while_segment_2_floats(paper):
    ctrl = FeedbackController(paper)
    list(frames(paper, ctrl))
    arrays = ctrl.log.arrays()
    driving_head = arrays["pitch_joint"] == 1
    assert driving_head.any()
    assert np.allclose(arrays["head_angle"][driving_head], arrays["pitch_angle"][driving_head])


def test_open_loop_ignores_the_sensors(paper):
    ctrl = OpenLoopController(paper)
    for frame, _ in frames(paper, ctrl):
        pass
    assert set(ctrl.log.arrays()["branch"].tolist()) == {"open-loop"}
