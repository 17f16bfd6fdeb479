"""Hardware in the loop: a climbing trial through the real driver, the real protocol
bytes and the emulator backed by the MuJoCo simulation (hardware.hil), against the same
trial run directly in the simulator.

Lock-step makes the comparison exact where it can be: the HIL trial must equal, frame
for frame, the protocol-free reference at servo resolution (run_reference_trial); the
direct simulation (sim.trial.run_trial) sees unquantized angles, so it is compared by
outcome and by closeness over a short run.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from climbcap.presets import preset
from hardware.hil import run_hil_trial, run_reference_trial
from hardware.testing import example_config
from sim.obstacles import parse_obstacle
from sim.trial import TrialConfig, run_trial

from cli_run import run


@pytest.fixture(scope="module")
def config():
    return example_config()


@pytest.fixture(scope="module")
def short(config, tmp_path_factory):
    # 2 cm farther than the protocol's start: from there the antenna's first touch of the
    # face does not fall on a decision; from the default start (with 1500 N/m toes) it
    # does, and the 1.5 mrad servo resolution flips that decision (raise or follow)
    trial = TrialConfig(preset("paper"), parse_obstacle("box:0.15"), cycles=1.0, start_offset=0.02)
    log = tmp_path_factory.mktemp("hil") / "log"
    return trial, run_hil_trial(config, trial, log_dir=log, obstacle_spec="box:0.15"), log


def _same_run(a, b):
    """Two LoopResults with the same frames, commands and decision log."""
    assert len(a.frames) == len(b.frames)
    for fa, fb in zip(a.frames, b.frames):
        assert fa.time == fb.time
        assert np.array_equal(fa.joints, fb.joints)
        assert np.array_equal(fa.fsr, fb.fsr) and np.array_equal(fa.capacitance, fb.capacitance)
    assert np.array_equal(np.array(a.goal_ticks), np.array(b.goal_ticks))
    la, lb = a.log.arrays(), b.log.arrays()
    for k in ("decision", "branch", "floating", "pitch_joint", "hits", "samples"):
        assert np.array_equal(la[k], lb[k]), k


def test_short_hil_trial_equals_the_protocol_free_reference(config, short):
    trial, hil, _ = short
    ref = run_reference_trial(config, trial)
    assert hil.loop.end == "completed" and hil.loop.torque_off is True
    assert hil.steps == ref.steps == 300
    _same_run(hil.loop, ref.loop)
    assert np.array_equal(hil.series["head"], ref.series["head"])
    assert hil.outcome == ref.outcome


def test_a_stalling_emulator_does_not_change_the_hil_trial(config, monkeypatch):
    # The emulator stops for 0.3 s after every 100th step: longer than the SDK's reply
    # timeout (0.2 s in lock-step) and the servos' 80 ms Bus Watchdog. The host reads
    # again, waits for the frame of the new state, and the trial is the reference's.
    import time

    from hardware import hil
    step = hil.SimPhysics.step

    def stalling(self, goals):
        step(self, goals)
        if self.steps % 100 == 0:
            time.sleep(0.3)

    monkeypatch.setattr(hil.SimPhysics, "step", stalling)
    trial = TrialConfig(preset("paper"), parse_obstacle("box:0.15"), cycles=1.0, start_offset=0.02)
    stalled = run_hil_trial(config, trial)
    monkeypatch.undo()
    # unstalled, the host reads ticks + 2 times (start-up, warm-up); the stalls after steps
    # 100 and 200 each add a re-read (after step 300, the last, nothing is read)
    reads = stalled.emulator.bus.counts["FAST_SYNC_READ"]
    assert reads >= stalled.loop.ticks + 2 + 2, "a stall made no read time out: the test shows nothing"
    assert stalled.loop.end == "completed" and not stalled.loop.events
    ref = run_reference_trial(config, trial)
    assert stalled.steps == ref.steps == 300
    _same_run(stalled.loop, ref.loop)


def test_short_hil_trial_tracks_the_direct_simulation(short):
    trial, hil, _ = short
    direct = run_trial(trial)
    assert hil.outcome == direct.outcome
    assert len(direct.series.time) == hil.steps
    assert np.array_equal(direct.series.time, hil.series["time"])
    # the servo resolution (1.5 mrad) is the only difference: over one cycle the head path
    # stays within 1.5 cm (1.11 cm with the 2.5 ms step and 1500 N/m toes) and every
    # decision is the same (later, the climb's sensitivity lets a decision differ and the
    # paths part: docs/hardware.md, "HIL")
    assert np.abs(direct.series.head - hil.series["head"]).max() < 0.015
    d, h = direct.log.decisions(), hil.loop.log.decisions()
    # the direct run's frame time is MuJoCo's summed timestep, the host's the schedule
    # (tick / rate): a decision may fall one tick apart
    assert np.allclose(d["time"], h["time"], atol=0.0101)
    assert list(d["branch"]) == list(h["branch"])


def test_hil_log_replays_and_stores(short, tmp_path, capsys):
    trial, hil, log = short
    code, out, err = run(capsys, "replay", str(log / "frames.jsonl"), "--json")
    assert code == 0, err
    summary = json.loads(out)
    assert summary["source"] == "hil" and summary["frames"] == len(hil.loop.frames)
    assert summary["decisions"] == int(hil.loop.log.arrays()["decision"].sum())
    record = json.loads((log / "trial.json").read_text())
    assert record["outcome"] == hil.outcome and record["config"]["obstacle"] == "box:0.15"
    timing = json.loads((log / "timing.json").read_text())
    assert timing["ticks"] == hil.loop.ticks and timing["torque_off"] is True
    from hardware.trial_log import store_trial
    from sim.sweep.store import ResultStore
    db = tmp_path / "results.db"
    key = store_trial(log, db)
    assert store_trial(log, db) == key                    # the same log is one trial
    with ResultStore(db, create=False) as store:
        rows = store.rows()
        assert len(rows) == 1 and rows[0]["attempt"] == 2
        assert rows[0]["grid"] == {"controller": "feedback", "source": "hil", "height": 0.15}
        assert store.series(key)["head"].shape == (hil.steps, 3)
    code, out, err = run(capsys, "report", str(db))
    assert code == 0, err


FULL = TrialConfig(preset("paper"), parse_obstacle("box:0.15"), cycles=14)
"""The 15 cm box, 14 cycles, the paper's protocol (antenna tip 5 cm before the face)."""


def test_full_hil_climb_of_a_15_cm_box(config):
    direct = run_trial(FULL)
    hil = run_hil_trial(config, FULL)
    assert direct.outcome == "success"
    assert hil.loop.end == "stopped", (hil.loop.message, hil.loop.events)
    assert hil.outcome == direct.outcome, (hil.reason, hil.steps, hil.loop.ticks)
    assert hil.loop.torque_off is True
    assert hil.far_x == direct.far_x and hil.series["head"][-1, 0] > hil.far_x
    ref = run_reference_trial(config, FULL)
    _same_run(hil.loop, ref.loop)
    assert hil.time_to_success == ref.time_to_success
    assert not any(s.limit_violations for s in hil.emulator.servos.values())
