"""Evaluation: the metrics on hand-made label sequences, the methods, and the shipped demos."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from gist_sim import cli, demo
from gist_sim import evaluate as ev
from gist_sim.errors import GistSimError
from gist_sim.glove import CYBERGLOVE_CHANNELS, CYBERGLOVE_MAP, FINGERS, GloveRecording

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
    assert names[:4] == ["GMRF sigma=5", "GMRF sigma=10", "GMRF sigma=20", "robust"] and len(names) == 8
    assert names[-1] == ev.CEILING
    assert "| robust |" in result.markdown() and "still finger idle" in result.markdown()
    table = result.markdown()
    assert "| GMRF sigma=5 |" in table and "PELT change points" in table
    summary = result.methods["GMRF sigma=5"].overall().summary()
    assert set(summary) >= {"accuracy", "edit", "f1@10", "f1@25", "f1@50", "boundary_recall"}


def test_the_ceiling_is_the_truth_cut_to_the_frames_the_glove_changed_in() -> None:
    """A true closing over frames 10-40 whose glove changes at 15 and 30: labelled 15-30 only."""
    values = np.full((60, 22), 100.0)
    truth = np.full(60, 9)
    truth[10:40] = 5
    index = CYBERGLOVE_MAP["first"][1].index  # v2 of the first finger
    values[15:, index] += 4
    values[30:, index] += 4
    recording = GloveRecording(values, 62.5, CYBERGLOVE_CHANNELS, "raw", source="test")
    labels = {f: np.full(60, 9) for f in FINGERS}
    fake = SimpleNamespace(recording=recording, truth=SimpleNamespace(labels={**labels, "first": truth}))
    visible = ev.visible_truth(fake).labels
    assert np.flatnonzero(visible["first"] == 5).tolist() == list(range(15, 31))
    assert all(np.all(visible[f] == 9) for f in FINGERS if f != "first")


def test_what_holds_on_the_demos(result: ev.Evaluation):
    """The issue's targets are not all met (see docs/evaluation.md); this pins what does hold."""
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
    assert figures["accuracy"][0] == pytest.approx(shipped["accuracy"])
    assert figures["edit"][0] == pytest.approx(shipped["edit"])
    # 4 deg of tremor (pathological; measured: accuracy 24.16 %, edit score 19.47) breaks the
    # labelling down, as docs/evaluation.md says of tremor above 2 deg.
    assert figures["accuracy"][1] < figures["accuracy"][0] - 30
    assert figures["edit"][1] < figures["edit"][0] - 15


def test_real_data_phase_agreement(shared: Path):
    real = ev.real_data_agreement(shared)
    paper = {p["phase"]: p for p in real["paper"]["dbks_annotated"]["phases"]}
    assert all(v == 1.0 for v in paper["retract-opening"]["first/middle/ring"].values())
    manus = real["paper"]["manus_fist_opening"]["agreement"]
    for finger in ("first", "middle", "ring"):
        assert manus[finger]["close"] > 0.8 and manus[finger]["open"] > 0.8
    # The robust preset on the same files (measured): the final rest idle on every frame, the
    # Manus strokes as 20 / 18 / 16 open/close runs (the PIP crosses its mid-range 16 times),
    # the calibration session in 35-60 segments per finger (paper 110-135).
    robust = real["robust"]
    final_rest = [p for p in robust["dbks_annotated"]["phases"] if p["phase"] == ".rest"][-1]
    assert all(v == 1.0 for v in final_rest["first/middle/ring"].values())
    assert robust["manus_fist_opening"]["runs"] == {"first": 20, "middle": 18, "ring": 16}
    assert robust["manus_fist_opening"]["strokes_in_file"] == {"first": 16, "middle": 16, "ring": 16}
    segments = robust["dbks_annotated"]["calibration_segments"]
    assert all(35 <= segments[f] <= 60 for f in FINGERS)
    assert all(real["paper"]["dbks_annotated"]["calibration_segments"][f] >= 110 for f in FINGERS)
    targets = ev.Evaluation("x", 0, {}, {}, real_data=real).real_targets()
    assert targets["robust_real_dbks_final_rest_idle_ge_90"] == {"value": 100.0, "met": True}
    assert targets["robust_real_manus_runs_20pm2"]["value"] == 16
    assert not targets["robust_real_manus_runs_20pm2"]["met"]
    assert targets["robust_real_manus_runs_as_file_strokes_pm2"] == {  # the first finger: 4 runs too many
        "value": 4, "runs_minus_strokes": {"first": 4, "middle": 2, "ring": 0}, "met": False
    }  # fmt: skip


# --- gist fidelity: flicker, still fingers, variants ------------------------------------------


def test_error_kinds_partition_the_wrong_frames():
    truth = np.array([9, 9, 5, 5, 5, 1, 1])
    predicted = np.array([9, 5, 9, 1, 6, 1, 9])
    counts = ev.error_counts(predicted, truth)
    assert counts == {"false_motion": 1, "missed_motion": 2, "wrong_direction": 1, "wrong_quadrant": 1}
    assert sum(counts.values()) == np.sum(predicted != truth)


def test_still_finger_and_rest_idle_scores():
    scores = ev.Scores()
    truth = np.array([9] * 10 + [5] * 10)
    predicted = np.array([9] * 8 + [5] * 12)
    scores.add(predicted, truth, twist=(0, 10), confidence=0.5)  # still through frames 0-10
    scores.add(truth, truth, twist=(10, 20), confidence=float("nan"))  # moves: not a still finger
    summary = scores.summary()
    assert summary["rest_pause_idle"] == pytest.approx(90.0)
    assert summary["still_finger_idle"] == summary["still_finger_idle_min"] == pytest.approx(80.0)
    assert summary["still_finger_trials"] == 1 and summary["confidence"] == pytest.approx(0.5)
    assert summary["segments_per_finger_trial"] == pytest.approx(2.0)
    moving = ev.Scores()
    moving.add(np.array([1, 1, 2]), np.array([1, 1, 2]))  # no idle truth: nothing to score, not 0%
    assert np.isnan(moving.summary()["rest_pause_idle"]) and np.isnan(moving.summary()["still_finger_idle"])


@pytest.fixture(scope="module")
def flickery() -> dict[str, ev.SetResult]:
    methods = [ev.gmrf(5.0), ev.robust_method()]
    return {name: ev.evaluate_set(ev.load_demos(demo.DEMO_SETS[name].folder), methods)
            for name in ("demos_flicker", "demos_variants")}  # fmt: skip


def test_flicker_breaks_the_papers_idle_and_not_the_robust_ones(flickery: dict[str, ev.SetResult]):
    """Measured (20 flickery trials / 12 variants): paper sigma 5 rest/pause idle 24 / 21 %, still
    fingers 33 / 22 % (worst 0); robust 96 / 96 % and 100 % on every still finger-trial."""
    for result in flickery.values():
        paper = result.methods["GMRF sigma=5"].overall().summary()
        robust = result.methods["robust"].overall().summary()
        assert paper["rest_pause_idle"] < 35.0 and paper["still_finger_idle"] < 45.0
        assert robust["rest_pause_idle"] > 93.0 and robust["still_finger_idle_min"] >= 99.0
        assert robust["still_finger_trials"] >= 10 and 0.0 < robust["confidence"] < 1.0
        assert np.isnan(paper["confidence"])
        # the robust labeller's errors are missed motion, not motion on rest or the wrong direction
        assert robust["error_missed_motion"] > 5 * robust["error_false_motion"]
        assert robust["error_wrong_direction"] < 0.5


def test_variant_consensus_keeps_still_fingers_idle_and_mirrors_the_tightening(
    flickery: dict[str, ev.SetResult],
):
    groups = flickery["demos_variants"].twist["robust"]["groups"]
    assert set(groups) == {"still_first cap 3", "still_middle_ring cap 3", "tighten cap 3"}
    held = groups["still_middle_ring cap 3"]
    assert all(row["right"] for row in held.values())
    assert held["middle"]["found"] == held["ring"]["found"] == []
    assert groups["still_first cap 3"]["first"] == {"demonstrated": [], "found": [], "right": True}
    tight = groups["tighten cap 3"]
    assert tight["thumb"]["found"] == [1] and tight["first"]["found"] == [3]
    # the paper's extractor, on the same trials, finds motion in still fingers
    paper = flickery["demos_variants"].twist["GMRF sigma=5"]
    assert paper["right"] < flickery["demos_variants"].twist["robust"]["right"]


def test_flicker_levels_resense_the_committed_set():
    trials = [demo.load_demo(demo.DEMO_SETS["demos"].folder / "cap3_trial1.csv")]
    levels = ev.flicker_evaluation(trials, [demo.FLICKER_PER_S], [ev.robust_method()])
    again = ev.evaluate_set([demo.load_demo(demo.DEMO_SETS["demos_flicker"].folder / "cap3_trial1.csv")],
                            [ev.robust_method()])  # fmt: skip
    ours = levels[f"{demo.FLICKER_PER_S:g}"].methods["robust"].overall().summary()
    assert ours == again.methods["robust"].overall().summary()


def test_a_target_with_nothing_to_measure_is_not_applicable(tmp_path: Path):
    """Cap 1's first trial holds no finger still through its twist (its little finger drifts):
    the still-finger target read 'nan | NO', a failure of something never measured."""
    flicker = demo.DEMO_SETS["demos_flicker"].folder
    for suffix in (".csv", ".truth.json"):
        (tmp_path / f"cap1_trial1{suffix}").write_bytes((flicker / f"cap1_trial1{suffix}").read_bytes())
    result = ev.evaluate(tmp_path, methods=[ev.robust_method()])
    still = result.targets()["robust_flicker_still_finger_idle_ge_99_every_trial"]
    assert np.isnan(still["value"]) and still["met"] is None
    assert "| robust_flicker_still_finger_idle_ge_99_every_trial | - | - | n/a |" in result.markdown()
    assert result.targets()["robust_flicker_rest_pause_idle_ge_95"]["met"] is not None  # measured


def test_evaluate_options_add_flicker_levels_and_the_robust_targets(tmp_path: Path):
    folder = tmp_path / "demos"
    folder.mkdir()
    for suffix in (".csv", ".truth.json"):
        name = f"cap3_trial1{suffix}"  # the little finger is held still through its twist
        (folder / name).write_bytes((demo.DEMOS_DIR / name).read_bytes())
    result = ev.evaluate(
        folder, methods=[ev.gmrf(5.0), ev.robust_method()], flicker_levels=[demo.FLICKER_PER_S]
    )
    assert list(result.methods) == ["GMRF sigma=5", "robust", ev.CEILING] and list(result.flicker) == ["2.6"]
    targets = result.targets()
    assert targets["robust_flicker_still_finger_idle_ge_99_every_trial"]["met"]
    assert targets["robust_flicker_rest_pause_idle_ge_95"]["value"] > 90.0
    assert "Re-sensed with rest flicker 2.6/s (1 trials)" in result.markdown()
    assert json.loads(json.dumps(result.to_json()))["flicker"]["2.6"]["n_trials"] == 1


def test_a_set_sensed_with_the_flicker_scores_the_robust_targets_on_its_own_trials(tmp_path: Path):
    folder = tmp_path / "demos"
    folder.mkdir()
    for suffix in (".csv", ".truth.json"):
        name = f"cap3_trial1{suffix}"
        (folder / name).write_bytes((demo.DEMO_SETS["demos_flicker"].folder / name).read_bytes())
    result = ev.evaluate(folder, methods=[ev.robust_method()])
    assert result.flicker == {} and result.flicker_per_s == demo.FLICKER_PER_S
    own = result.methods["robust"].overall().summary()
    targets = result.targets()
    assert targets["robust_flicker_edit_ge_85"]["value"] == own["edit"]
    assert (
        targets["robust_flicker_edit_ge_85"]["ceiling"]
        == result.methods[ev.CEILING].overall().summary()["edit"]
    )
    assert "| robust_flicker_edit_ge_85 |" in result.markdown()
    shipped = tmp_path / "shipped"
    shipped.mkdir()
    for suffix in (".csv", ".truth.json"):  # the same trial without the flicker: no flicker targets
        (shipped / f"cap3_trial1{suffix}").write_bytes((demo.DEMOS_DIR / f"cap3_trial1{suffix}").read_bytes())
    plain = ev.evaluate(shipped, methods=[ev.robust_method()])
    assert plain.flicker_per_s == 0.0 and not any(k.startswith("robust_flicker") for k in plain.targets())


def test_a_truth_without_the_demonstrators_cap_is_scored_and_refused_only_to_re_sense(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A truth file need not name the demonstrator's cap, trial or seed: `gist-sim evaluate` ended
    in 'unexpected TypeError: int() argument ...' building the 62.5 Hz calibration row."""
    source = demo.bundled_demo(3)
    (tmp_path / source.name).write_bytes(source.read_bytes())
    truth = json.loads(demo.truth_path(source).read_text())
    del truth["cap"]
    demo.truth_path(tmp_path / source.name).write_text(json.dumps(truth))
    trials = ev.load_demos(tmp_path)
    assert trials[0].truth.cap is None
    calibration = ev.calibration_comparison(None, trials)
    assert "synthetic_100hz" in calibration and "synthetic_62.5hz" not in calibration
    with pytest.raises(GistSimError, match=r"cap3_trial1.csv: re-sensing needs the demonstrator's table cap"):
        ev.resense(trials, demo.SensorModel())
    assert ev.evaluate(tmp_path).methods["robust"].overall().summary()["accuracy"] > 50
    # `gist-sim evaluate --plots` re-senses: refused up front, in one line naming the option
    plots = tmp_path / "plots"
    plots.mkdir()
    assert cli.main(["evaluate", str(tmp_path), "--plots", str(plots), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--plots re-senses the demonstrations, and " in err
    assert "cap3_trial1.csv's truth names no demonstrator cap, trial and seed" in err
    assert err.endswith("leave out --plots\n")
    assert list(plots.iterdir()) == []


def test_a_trial_of_an_untabled_size_is_re_sensed_at_its_own_size():
    """resense generated the table cap's trial instead (62 mm came back as 55 mm, 673 frames)."""
    from gist_sim.evaluate.sweeps import resense

    sized = demo.generate_trial(3, 1, cap_diameter_mm=62.0)
    again = resense([sized], demo.DEFAULT_SENSOR)[0]
    assert again.truth.cap_diameter_mm == 62.0 and again.recording.n_frames == sized.recording.n_frames
    np.testing.assert_array_equal(again.recording.values, sized.recording.values)


def test_the_paper_gists_consensus_targets_take_only_its_own_trials() -> None:
    """On the twist variants the targets asked each variant's consensus for the paper's gist,
    which even their truth does not have (still_first cap 3: first finger idle): they are n/a
    there, and in a mixed set only the paper's trials enter them."""
    variants = ev.load_demos(demo.DEMO_SETS["demos_variants"].folder)
    summary = ev.consensus_summary(variants, sigmas=(5.0,))
    assert summary["trials"] == 0 and summary["sigmas"] == {} and summary["same_across_sigmas"] is None
    paper = ev.load_demos(demo.DEMOS_DIR)[:5]
    mixed = ev.consensus_summary([*paper, *variants[:3]], sigmas=(5.0,))
    assert mixed["trials"] == 5 and mixed == ev.consensus_summary(paper, sigmas=(5.0,))
    assert set(mixed["sigmas"]["5"]["caps"]) == {str(int(d.truth.cap)) for d in paper}
