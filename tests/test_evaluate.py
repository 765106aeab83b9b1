"""Evaluation: the metrics on hand-made label sequences, the methods, and the shipped demos."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from gist_sim import cli, demo
from gist_sim import evaluate as ev

# --- metrics on label sequences with known scores ------------------------------------------


def test_levenshtein_and_edit_score():
    assert ev.levenshtein([1, 2, 3, 4, 5, 6], [9, 2, 3, 4, 6, 6, 7]) == 3
    truth = np.array([1, 1, 2, 2, 3])
    assert ev.edit_score(truth, truth) == 100.0
    # segments [1, 2] against [1, 2, 3]: one deletion over three segments
    assert ev.edit_score(np.array([1, 2, 2, 2, 2]), truth) == pytest.approx(100 * 2 / 3)
    # over-segmentation is punished even when most frames are right
    flicker = np.array([1, 2, 1, 2, 1, 2, 1, 2, 1, 2])
    assert ev.edit_score(flicker, np.ones(10, dtype=int)) == pytest.approx(10.0)


def test_f1_at_overlap_follows_ms_tcn():
    truth = np.array([1] * 10 + [2] * 10)
    predicted = np.array([1] * 5 + [2] * 15)  # IoUs 0.5 and 0.667
    assert ev.overlap_counts(predicted, truth, 0.5) == ev.Counts(2, 0, 0)
    at_60 = ev.overlap_counts(predicted, truth, 0.6)
    assert at_60 == ev.Counts(1, 1, 1) and at_60.f1 == pytest.approx(0.5)
    # a truth segment is matched once: the second fragment is a false positive
    split = ev.overlap_counts(np.array([1, 1, 2, 1, 1]), np.ones(5, dtype=int), 0.1)
    assert split == ev.Counts(1, 2, 0) and split.f1 == pytest.approx(0.5)
    # the wrong label never matches
    assert ev.overlap_counts(np.full(5, 3), np.ones(5, dtype=int), 0.1) == ev.Counts(0, 1, 1)


def test_boundary_precision_recall_within_margin():
    truth = np.array([1] * 10 + [2] * 10)
    predicted = np.array([1] * 5 + [2] * 10 + [3] * 5)  # boundaries 5 and 15, truth 10
    assert ev.boundary_counts(predicted, truth, margin=10) == ev.Counts(1, 1, 0)
    assert ev.boundary_counts(predicted, truth, margin=4) == ev.Counts(0, 2, 1)
    assert ev.boundary_counts(truth, truth) == ev.Counts(1, 0, 0)


def test_scores_summary_pools_frames_and_counts():
    scores = ev.Scores()
    scores.add(np.array([1, 1, 2, 2]), np.array([1, 1, 2, 2]))
    scores.add(np.array([1, 1, 1, 1]), np.array([1, 1, 2, 2]))
    summary = scores.summary()
    assert summary["accuracy"] == pytest.approx(75.0)
    assert summary["edit"] == pytest.approx((100.0 + 50.0) / 2)
    assert summary["segments_per_truth_segment"] == pytest.approx(3 / 4)


# --- the methods ----------------------------------------------------------------------------


def _finger(v2: list[int], v3: list[int]) -> np.ndarray:
    """(N, 4) values whose node differences are v1 = 0, v2, v3, v4 = 0."""
    x = np.zeros((len(v2) + 1, 4))
    x[1:, 1] = np.cumsum(v2)
    x[1:, 2] = np.cumsum(v3)
    return x


def test_per_frame_signs_labels_each_node():
    x = _finger([0, 4, 0, -4, 0], [0, 0, 0, -4, 0])
    assert ev.per_frame_signs(x).tolist() == [9, 9, 5, 9, 2, 9]


def test_moving_average_smooths_a_lone_opposite_step():
    v2 = [4] * 20 + [-4] + [4] * 20
    labels = ev.moving_average(_finger(v2, [0] * len(v2)))
    assert set(labels.tolist()) == {5}
    assert 1 in ev.per_frame_signs(_finger(v2, [0] * len(v2))).tolist()


def test_change_points_label_still_and_moving_parts():
    v2 = [0] * 40 + [4, 0] * 20 + [0] * 40
    labels = ev.change_points(_finger(v2, [0] * len(v2)))
    assert labels[10] == demo.IDLE and labels[-10] == demo.IDLE
    assert np.mean(labels[45:75] == 5) > 0.9


# --- the shipped demonstrations ---------------------------------------------------------------


@pytest.fixture(scope="module")
def result() -> ev.Evaluation:
    return ev.evaluate(demo.DEMOS_DIR)


def test_evaluation_covers_the_shipped_demos(result: ev.Evaluation):
    assert result.n_trials == 20
    names = list(result.methods)
    assert names[:3] == ["GMRF sigma=5", "GMRF sigma=10", "GMRF sigma=20"] and len(names) == 6
    table = result.markdown()
    assert "| GMRF sigma=5 |" in table and "PELT change points" in table
    summary = result.methods["GMRF sigma=5"].overall().summary()
    assert set(summary) >= {"accuracy", "edit", "f1@10", "f1@25", "f1@50", "boundary_recall"}


def test_what_holds_on_the_demos(result: ev.Evaluation):
    """The issue's targets are not all met (see README); this pins what does hold."""
    overall = {name: s.overall().summary() for name, s in result.methods.items()}
    gmrf5, signs, average = overall["GMRF sigma=5"], overall["per-frame signs"], overall["moving average"]
    # smoothing pays: GMRF beats the per-frame and moving-average baselines on every score
    for key in ("accuracy", "edit", "f1@25"):
        assert gmrf5[key] > average[key] > 0 and gmrf5[key] > signs[key]
    # concise: fewer than 2 segments per true segment, where per-frame signs make > 5
    assert gmrf5["segments_per_truth_segment"] < 2.0 < 5.0 < signs["segments_per_truth_segment"]
    # larger sigma merges: fewer segments, higher edit score
    assert overall["GMRF sigma=20"]["edit"] > overall["GMRF sigma=10"]["edit"] > gmrf5["edit"]
    # the measured state of the targets, so a change in either direction is noticed
    targets = result.targets()
    assert not targets["gmrf5_accuracy_ge_90"]["met"] and gmrf5["accuracy"] > 55.0


def test_consensus_recovers_thumb_first_ring_on_most_caps(result: ev.Evaluation):
    caps = result.consensus["sigmas"]["5"]["caps"]
    assert len(caps) == 4
    for seq in caps.values():
        assert ev.kinetic_motions(seq["first"]) == [5]
        assert ev.kinetic_motions(seq["ring"]) == [1]
    assert sum(ev.kinetic_motions(seq["thumb"])[:1] == [7] for seq in caps.values()) >= 3


def test_json_and_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    out = tmp_path / "eval.json"
    folder = tmp_path / "demos"
    folder.mkdir()
    for name in ("cap2_trial1", "cap3_trial2"):
        for suffix in (".csv", ".truth.json"):
            (folder / f"{name}{suffix}").write_bytes((demo.DEMOS_DIR / f"{name}{suffix}").read_bytes())
    assert cli.main(["evaluate", str(folder), "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "| GMRF sigma=5 |" in printed and f"wrote {out}" in printed
    data = json.loads(out.read_text())
    assert data["n_trials"] == 2 and "targets" in data and "consensus" in data
    assert data["methods"]["GMRF sigma=5"]["fingers"]["thumb"]["accuracy"] > 0


def test_cli_errors_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    assert cli.main(["evaluate", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and "make_demos" in err and err.count("\n") == 1
    assert cli.main(["evaluate", str(demo.DEMOS_DIR), "--json", str(tmp_path / "x.txt")]) == 2


def test_sensor_sweep_reuses_the_same_motion():
    trials = [demo.load_demo(demo.bundled_demo(3, 1))]
    clean = ev.resense(trials, demo.SensorModel())
    assert np.array_equal(clean[0].recording.values, trials[0].recording.values)
    default = trials[0].truth.sensor_model.tremor_deg
    sweep = ev.sensor_sweep(trials, "tremor_deg", [default, 4.0], [ev.gmrf(5.0)])
    assert sweep["values"] == [default, 4.0] and sweep["default"] == default == 0.3
    figures = sweep["methods"]["GMRF sigma=5"]
    # At the trial's own tremor the sweep scores the shipped recording itself.
    shipped = ev.score_methods(trials, [ev.gmrf(5.0)])["GMRF sigma=5"].overall().summary()
    assert figures["accuracy"][0] == pytest.approx(shipped["accuracy"]) == pytest.approx(68.32, abs=0.01)
    assert figures["edit"][0] == pytest.approx(shipped["edit"]) == pytest.approx(42.61, abs=0.01)
    # 4 deg of tremor (measured): accuracy 24.16 %, edit score 19.47.
    assert figures["accuracy"][1] == pytest.approx(24.16, abs=0.01)
    assert figures["edit"][1] == pytest.approx(19.47, abs=0.01)


def test_real_data_phase_agreement(shared: Path):
    real = ev.real_data_agreement(shared)
    phases = {p["phase"]: p for p in real["dbks_annotated"]["phases"]}
    assert all(v == 1.0 for v in phases["retract-opening"]["first/middle/ring"].values())
    manus = real["manus_fist_opening"]["agreement"]
    for finger in ("first", "middle", "ring"):
        assert manus[finger]["close"] > 0.8 and manus[finger]["open"] > 0.8
