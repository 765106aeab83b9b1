"""The hold study (gist_sim.hold): the replay's cap angle, then the same policy's targets held longer."""

from __future__ import annotations

import dataclasses
import functools
import json
import subprocess
import sys

import numpy as np
import pytest
from test_cli_safety import call, script

from gist_sim.env import GistAgent, cap_environment
from gist_sim.hold import hold_study
from gist_sim.paths import REPO_ROOT
from gist_sim.policy import DEFAULT_TIMING, scene_controls
from gist_sim.refine import recorded_trial, refined_policy
from gist_sim.replay import replay
from gist_sim.scene import load as load_scene
from gist_sim.sim import rollout


def test_the_first_mark_is_the_replays_own_angle() -> None:
    """At 0 s after the end the study (through the environment) gives the replay's angle (mujoco.rollout)."""
    report = hold_study(3, marks_s=[0.0])
    replayed = replay(cap=3, progress=False, notify=lambda message: None, controls=False)
    assert [p.after_s for p in report.points] == [0.0]
    assert report.points[0].rotation_deg == pytest.approx(replayed.rotation_deg, abs=1e-9)
    assert report.replay_s == pytest.approx(replayed.rotation.sim_time_s, abs=1e-9)
    assert report.drift_deg == 0.0


def test_a_later_mark_is_the_rollout_with_the_last_targets_held() -> None:
    """0.3 s later: the replay's controls with their last row repeated for 15 more ticks, rolled out."""
    replayed = replay(cap=3, progress=False, notify=lambda message: None, controls=False)
    scene = replayed.scene
    controls = scene_controls(scene, replayed.trial.executed, replayed.magnitudes.magnitudes, replayed.timing)
    held = np.vstack([controls.ctrl, np.repeat(controls.ctrl[-1:], 15 * controls.steps_per_tick, axis=0)])
    longer = rollout(scene, dataclasses.replace(controls, ctrl=held))
    report = hold_study(3, marks_s=[0.3, 0.0])
    assert [p.after_s for p in report.points] == [0.0, 0.3]  # sorted
    assert report.points[1].rotation_deg == pytest.approx(longer.rotation_deg, abs=1e-9)
    assert report.outcome == "time limit"
    assert report.to_json()["drift_deg"] == pytest.approx(
        longer.rotation_deg - replayed.rotation_deg, abs=1e-9
    )


def test_a_mark_is_reported_at_the_tick_it_was_rounded_to() -> None:
    """At 0.02 s ticks 0.01 s rounds to the replay's end and 0.05 to 0.04 s: one point each tick,
    at its simulated time (0.01 was reported as 0.01 s after, in place of the 0 mark)."""
    report = hold_study(4, marks_s=[0.0, 0.01, 0.05])
    assert GistAgent.for_cap(4).timing.tick_s == 0.02  # the committed record's ticks
    assert [p.after_s for p in report.points] == [0.0, 0.04]


def test_the_drift_starts_at_the_replays_end_whatever_the_marks() -> None:
    """--marks 0.3 alone: the replay's end is reported too (drift_deg was 0, from 0.3 s to 0.3 s)."""
    with_end, alone = hold_study(4, marks_s=[0.0, 0.3]), hold_study(4, marks_s=[0.3])
    assert alone.points == with_end.points and alone.drift_deg == with_end.drift_deg != 0.0


def test_an_episode_that_ends_before_the_replays_end_has_no_points(monkeypatch) -> None:
    """All five digits required, a grasp lost in one tick: no mark is reached (drift_deg was an
    IndexError, 'unexpected error' in the script)."""
    strict = functools.partial(cap_environment, min_digits=5, lost_grasp_s=0.02)
    monkeypatch.setattr("gist_sim.hold.cap_environment", strict)
    report = hold_study(4, marks_s=[0.0, 0.3])
    assert report.outcome == "lost grasp" and report.points == ()
    assert report.drift_deg is None and report.to_json()["drift_deg"] is None


def test_the_script_writes_its_json_and_refuses_a_negative_mark(tmp_path) -> None:
    script = [sys.executable, str(REPO_ROOT / "scripts" / "hold_study.py"), "--cap", "4"]
    out = tmp_path / "hold.json"
    done = subprocess.run(
        [*script, "--marks", "0", "0.1", "--json", str(out)], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    points = json.loads(out.read_text())["caps"][0]["points"]
    assert [p["after_s"] for p in points] == [0.0, 0.1]
    bad = subprocess.run([*script, "--marks", "-1"], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr == "error: a hold mark must be >= 0 s, got -1.0\n"


def test_refine_gist_judges_the_angle_at_the_end_of_its_hold(tmp_path) -> None:
    """--hold 0.5: the record holds 0.5 s (not the default 1.2) and its rotation is the rollout's
    after that hold."""
    argv = ["--cap", "4", "--objective", "nominal", "--budget", "6", "--robust", "0", "--no-controls",
            "--quiet", "--hold", "0.5", "--out-dir", tmp_path]  # fmt: skip
    assert call(script("refine_gist").main, argv, "refine_gist.py") in (0, 1)  # 1: not converged in 6
    record = json.loads((tmp_path / "cap4.json").read_text())
    assert record["timing"]["hold_s"] == 0.5
    policy, trial = refined_policy(record), recorded_trial(record)
    scene = load_scene(4, grasp_params=policy.grasp)
    held = rollout(scene, scene_controls(scene, trial.executed, policy.magnitudes, policy.timing))
    by_default = rollout(scene, scene_controls(scene, trial.executed, policy.magnitudes, DEFAULT_TIMING))
    assert record["rotation_deg"] == pytest.approx(held.rotation_deg, abs=1e-9)
    assert held.sim_time_s == pytest.approx(by_default.sim_time_s + 0.5 - DEFAULT_TIMING.hold_s, abs=1e-9)
