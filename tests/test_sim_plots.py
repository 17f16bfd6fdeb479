"""Fig. 5 and Fig. 8 style plots render from trial results and decision logs."""

from __future__ import annotations

import numpy as np

from controller import FeedbackController
from sim.plots import plot_decisions, plot_displacement, save
from sim.trial import TrialConfig, run_trial
from story import frames


def test_fig8_from_the_story_log(tmp_path, paper):
    ctrl = FeedbackController(paper)
    list(frames(paper, ctrl))
    fig = plot_decisions(ctrl.log)
    assert len(fig.axes) == 3
    heat = fig.axes[2].images[0].get_array()
    assert heat.shape[0] == paper.n_segments and np.any(heat == 1)      # floating cells shown
    path = save(fig, tmp_path / "fig8.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_fig5_and_fig8_from_trials(tmp_path, paper):
    results = [run_trial(TrialConfig(paper, None, controller=c, cycles=0.5)) for c in ("open-loop", "feedback")]
    fig = plot_displacement(results, labels=["open loop", "feedback"])
    assert [len(ax.lines) for ax in fig.axes] == [2, 2]
    assert save(fig, tmp_path / "fig5.png").stat().st_size > 1000
    assert len(plot_decisions(results[1].log, results[1].series).axes) == 4
