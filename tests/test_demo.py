"""The virtual CyberGlove demonstrator: reproducibility, shipped files, sensor model, truth."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from test_cli_safety import script

from gist_sim import demo, validate
from gist_sim.errors import GistSimError
from gist_sim.glove import CYBERGLOVE_CHANNELS, FINGERS

CH = {name: k for k, name in enumerate(CYBERGLOVE_CHANNELS)}


def test_same_seed_same_bits_other_seed_other_trial():
    a = demo.generate_trial(2, 3)
    b = demo.generate_trial(2, 3)
    c = demo.generate_trial(2, 3, seed=7)
    assert np.array_equal(a.recording.values, b.recording.values)
    assert all(np.array_equal(a.truth.labels[f], b.truth.labels[f]) for f in FINGERS)
    assert a.recording.values.shape != c.recording.values.shape or not np.array_equal(
        a.recording.values, c.recording.values
    )


@pytest.mark.parametrize(("name", "n_files"), [("demos", 40), ("demos_flicker", 40), ("demos_variants", 24)])
def test_committed_demo_sets_regenerate_byte_for_byte(tmp_path: Path, name: str, n_files: int):
    """4 caps x 5 trials x (csv, truth); the variants: 3 variants x 4 trials of cap 3."""
    folder = demo.DEMO_SETS[name].folder
    shipped = sorted(p.name for p in folder.iterdir())
    assert len(shipped) == n_files
    demo.DEMO_SETS[name].write(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == shipped
    for file in shipped:
        assert (tmp_path / file).read_bytes() == (folder / file).read_bytes(), file


def test_shipped_truth_files_carry_no_flicker_fields():
    text = (demo.DEMOS_DIR / "cap1_trial1.truth.json").read_text()
    assert "flicker" not in text and "variant" not in text
    assert demo.load_demo(demo.bundled_demo(1, 1)).truth.sensor_model == demo.DEFAULT_SENSOR


def _still_hand(flicker_per_s: float, seconds: float = 100.0) -> np.ndarray:
    """Raw frames of a hand that never moves, every other nuisance off: only flicker changes them."""
    plan = demo.plan_trial(55.0, np.random.default_rng(0))
    plan = replace(plan, primitives=(), duration_s=seconds)
    quiet = demo.SensorModel(
        noise_counts=0.0, wander_counts=0.0, tremor_deg=0.0, spike_deg=0.0, unnecessary_deg=0.0,
        flicker_per_s=flicker_per_s,
    )  # fmt: skip
    return demo.sense(plan, quiet, np.random.default_rng(1))


@pytest.mark.parametrize("rate", [0.2, demo.FLICKER_PER_S, 10.0])
def test_flicker_rate_and_amplitude_on_a_still_hand(rate: float):
    raw = _still_hand(rate)
    steps = np.diff(raw, axis=0)
    changes = np.count_nonzero(steps, axis=0)
    seconds = (len(raw) - 1) / 100.0
    # 22 channels x 100 s: the measured rate within 4 Poisson standard deviations
    expected = rate * seconds * raw.shape[1]
    assert abs(changes.sum() - expected) < 4 * np.sqrt(expected)
    # every change is one toggle of exactly flicker_counts between two levels per channel
    assert set(np.abs(steps[steps != 0]).tolist()) == {4.0}
    assert all(len(np.unique(column)) <= 2 for column in raw.T)
    signs = [np.sign(column[column != 0]) for column in steps.T]
    assert all(np.all(s[1:] != s[:-1]) for s in signs)  # up, down, up...


def test_flicker_off_leaves_the_stream_and_only_still_channels_flicker():
    assert np.count_nonzero(np.diff(_still_hand(0.0), axis=0)) == 0
    shipped = demo.load_demo(demo.bundled_demo(3, 2))
    flickery = demo.load_demo(demo.DEMO_SETS["demos_flicker"].folder / "cap3_trial2.csv")
    assert all(np.array_equal(shipped.truth.labels[f], flickery.truth.labels[f]) for f in FINGERS)
    offset = flickery.recording.values - shipped.recording.values
    assert set(np.unique(np.abs(offset)).tolist()) <= {0.0, 4.0} and np.any(offset)


def test_flicker_brings_frame_differences_into_the_dbks_range():
    """DB-KS grasp trials: 5.1-9.9% non-zero frame differences (62.5 Hz); the demonstrator
    without flicker 4.9-6.6%, with FLICKER_PER_S 6.8-8.8% (all 20 trials, measured)."""
    fractions = {}
    for rate in (0.0, demo.FLICKER_PER_S):
        model = demo.SensorModel(rate_hz=62.5, flicker_per_s=rate)
        trials = [demo.generate_trial(cap, 1, sensor=model).recording.values for cap in (1, 4)]
        fractions[rate] = np.mean([demo.sensor_statistics(v, 1.0).nonzero_fraction for v in trials])
    assert fractions[demo.FLICKER_PER_S] - fractions[0.0] > 0.01
    assert 0.051 <= fractions[demo.FLICKER_PER_S] <= 0.099


def test_variant_truth_still_fingers_idle_and_tightening_mirrored():
    folder = demo.DEMO_SETS["demos_variants"].folder
    #: a mirrored motion closes where the original opens, on the opposite (v3, v4) quadrant
    mirror = {7: 1, 5: 3, 2: 8, 1: 7}
    for trial in range(1, 5):
        held = demo.load_demo(folder / f"still_middle_ring_cap3_trial{trial}.csv").truth
        start, end = held.phase_range("twist")
        for finger in ("middle", "ring", "little"):
            assert np.all(held.labels[finger][start:end] == demo.IDLE), (trial, finger)
        assert held.twist_motions("thumb") == [7] and held.twist_motions("first") == [5]
        lone = demo.load_demo(folder / f"still_first_cap3_trial{trial}.csv").truth
        assert lone.twist_motions("first") == [] and lone.twist_motions("ring") == [1]
        tight = demo.load_demo(folder / f"tighten_cap3_trial{trial}.csv").truth
        assert tight.variant == "tighten"
        for finger, motion in demo.TWIST_GIST.items():
            assert tight.twist_motions(finger) == [mirror[motion]], (trial, finger)


def test_unknown_variant_is_refused():
    with pytest.raises(GistSimError, match="unknown twist variant"):
        demo.generate_trial(3, 1, variant="wiggle")
    with pytest.raises(validate.InputError, match="flicker_per_s"):
        demo.SensorModel(flicker_per_s=100.0)


def test_recording_is_raw_8bit_cyberglove_stream():
    d = demo.load_demo(demo.bundled_demo(3, 1))
    values = d.recording.values
    assert d.recording.units == "raw" and d.recording.channels == CYBERGLOVE_CHANNELS
    assert values.shape[1] == 22 and np.all(values == np.round(values))
    assert values.min() >= 0 and values.max() <= 255
    assert d.truth.n_frames == d.recording.n_frames
    duration = d.recording.n_frames / d.truth.rate_hz
    assert 4.0 < duration < 12.0


def test_truth_round_trips_through_json():
    d = demo.generate_trial(4, 2)
    back = demo.GroundTruth.from_json(json.loads(json.dumps(d.truth.to_json())))
    assert back.phases == d.truth.phases and back.sensor_model == d.truth.sensor_model
    assert all(np.array_equal(back.labels[f], d.truth.labels[f]) for f in FINGERS)


def test_phases_cover_the_recording_in_order():
    for cap in (1, 4):
        truth = demo.generate_trial(cap, 5).truth
        assert [p[0] for p in truth.phases] == list(demo.PHASES)
        assert truth.phases[0][1] == 0 and truth.phases[-1][2] == truth.n_frames
        for (_, _, end), (_, start, _) in zip(truth.phases, truth.phases[1:], strict=False):
            assert end == start
        assert all(end > start for _, start, end in truth.phases)
        assert set(truth.phase_of_frames()) == set(demo.PHASES)


def test_twist_truth_is_the_papers_gist_with_idle_between():
    for cap in (1, 2, 3, 4):
        for trial in range(1, 6):
            truth = demo.load_demo(demo.bundled_demo(cap, trial)).truth
            start, end = truth.phase_range("twist")
            for finger, motion in demo.TWIST_GIST.items():
                labels = set(truth.labels[finger][start:end].tolist())
                assert labels <= {motion, demo.IDLE} and motion in labels, (cap, trial, finger)
            little = set(truth.labels["little"][start:end].tolist())
            assert little == ({1, demo.IDLE} if truth.little_drifts else {demo.IDLE})


def test_twist_moves_the_channels_the_way_the_gist_says():
    """Thumb MCP up, rotation and abduction down; index PIP up; middle/ring PIP down; the
    ring-middle spread widens (its sensor falls)."""
    d = demo.generate_trial(3, 1)
    start, end = d.truth.phase_range("twist")
    v = d.recording.values
    change = v[end + 5] - v[start - 5]
    assert change[CH["thumb_mcp"]] > 0 and change[CH["thumb_abduction"]] < 0
    assert change[CH["thumb_rotation"]] < 0
    assert change[CH["index_pip"]] > 0 and change[CH["index_mcp"]] > 0
    assert change[CH["middle_pip"]] < 0 and change[CH["ring_middle_abduction"]] < 0
    assert change[CH["ring_pip"]] < 0


def test_larger_caps_open_the_hand_wider():
    small, large = demo.preshape_posture(0.0), demo.preshape_posture(1.0)
    aperture = demo.JOINT_INDEX["thumb_abduction"]
    assert large[aperture] > small[aperture]
    for joint in ("index_mcp", "index_pip", "middle_pip"):
        assert large[demo.JOINT_INDEX[joint]] < small[demo.JOINT_INDEX[joint]]


def test_abduction_sensors_measure_the_angle_between_neighbours():
    q = np.zeros((2, len(demo.JOINTS)))
    q[1, demo.JOINT_INDEX["ring_abduction"]] = 10.0
    moved = np.flatnonzero(np.abs(np.diff(demo.counts_of_joints(q), axis=0)[0]) > 1e-9)
    assert set(moved) == {CH["ring_middle_abduction"], CH["little_ring_abduction"]}


def test_classify_velocities_follows_the_extractor_conventions():
    v = np.array(
        [
            [0, -1, 1, 1],  # open, quadrant 1
            [0, -1, -1, 1],  # 2
            [0, -1, -1, -1],  # 3
            [0, -1, 1, -1],  # 4
            [0, 1, 1, 1],  # close: 5
            [0, 1, -1, 1],  # 6
            [0, 1, -1, -1],  # 7
            [0, 1, 1, -1],  # 8
            [0, 0, 0, 0],  # idle
            [1, 0, -1, -1],  # v2 = 0: sign of v1 -> close, 7
            [5, -1, 0, 0],  # v2 decides over v1; on both axes the smallest motion wins: 1
            [0, 1, -2, 0],  # on the v4 axis: 6 and 7 tie -> 6
            [0, 0, 3, 0],  # moves, neither opens nor closes
        ],
        dtype=float,
    )
    assert demo.classify_velocities(v).tolist() == [1, 2, 3, 4, 5, 6, 7, 8, 9, 7, 1, 6, 0]


def test_truth_labels_fill_unsigned_frames_from_their_movement():
    x = np.zeros((8, 4))
    x[2:, 2] = [1, 2, 3, 3, 3, 3]  # v3 alone moves on nodes 2-4 ...
    x[3:, 1] = [-1, -2, -2, -2, -2]  # ... and v2 opens on nodes 3-4
    assert demo.truth_labels(x).tolist() == [9, 9, 1, 1, 1, 9, 9, 9]


@pytest.mark.parametrize(("update_hz", "updates_at_60_hz"), [(60.0, True), (30.0, False), (100.0, False)])
def test_over_polling_repeats_frames(update_hz: float, updates_at_60_hz: bool):
    """Without noise and hysteresis, a 60 Hz glove polled at 100 Hz repeats at least 40% of frames,
    and its fresh values come 1 or 2 frames apart: read from the recording itself (a 30 Hz glove,
    70% repeats, passed an earlier version that checked the test's own arithmetic)."""
    plan = demo.plan_trial(55.0, np.random.default_rng(0))
    ideal = demo.SensorModel(hysteresis_counts=1, noise_counts=0.0, wander_counts=0.0, update_hz=update_hz)
    raw = demo.sense(plan, ideal, np.random.default_rng(1))
    changed = np.flatnonzero(np.any(np.diff(raw, axis=0) != 0, axis=1))
    at_most_60_hz = changed.size / (len(raw) - 1) <= 0.6  # 100 Hz polls of a 60 Hz glove: 60% fresh
    above_50_hz = np.min(np.diff(changed)) == 1  # fresh on consecutive polls: faster than every 2nd
    assert (at_most_60_hz and above_50_hz) == updates_at_60_hz


def test_hysteresis_steps_are_at_least_the_threshold():
    d = demo.generate_trial(1, 4)
    steps = np.abs(np.diff(d.recording.values, axis=0))
    nonzero = steps[steps > 0]
    assert nonzero.min() >= d.truth.sensor_model.hysteresis_counts


def test_synthetic_sensor_statistics_match_the_real_range():
    """At the DB-KS rate (62.5 Hz) the synthetic over-polling lies in the measured range:
    4-12% non-zero differences, steps of 4 counts the mode with 60-80% of the steps."""
    model = demo.SensorModel(rate_hz=62.5)
    for cap in (1, 3):
        stats = demo.sensor_statistics(demo.generate_trial(cap, 1, sensor=model).recording.values, 1.0)
        assert 0.04 <= stats.nonzero_fraction <= 0.12
        assert stats.modal_step == 4 and 0.6 <= stats.step_fractions[3] <= 0.8
        assert stats.step_fractions[4] > stats.step_fractions[5]


def test_sensor_statistics_on_the_real_dbks_glove(shared: Path):
    folder = shared / "glove-real" / "dbks_hbrs_grasp2014"
    trial = np.loadtxt(folder / "r_01_11_ex03-rad-004-grasp-su04.txt")[:, 7:]
    stats = demo.sensor_statistics(trial)
    assert stats.n_channels >= 10
    assert 0.04 <= stats.nonzero_fraction <= 0.12
    assert stats.modal_step == 4 and stats.step_fractions[3] > 0.6


def test_channel_quantum_finds_the_lattice():
    column = np.cumsum(np.array([0, 4, 5, 0, 0, -4, 6, 0, 4]) * 0.0158) + 0.3
    assert demo.channel_quantum(column) == pytest.approx(0.0158, rel=1e-6)
    assert demo.channel_quantum(np.full(10, 0.2)) is None


def test_disturbances_stay_out_of_the_truth():
    quiet = demo.SensorModel(tremor_deg=0.0, spike_deg=0.0, unnecessary_deg=0.0)
    a, b = demo.generate_trial(2, 2), demo.generate_trial(2, 2, sensor=quiet)
    assert all(np.array_equal(a.truth.labels[f], b.truth.labels[f]) for f in FINGERS)
    assert not np.array_equal(a.recording.values, b.recording.values)


def test_missing_files_give_one_line_errors(tmp_path: Path):
    with pytest.raises(GistSimError, match="make_demos"):
        demo.bundled_demo(9, 1)
    lonely = tmp_path / "x.csv"
    lonely.write_text("time_s\n")
    with pytest.raises(GistSimError, match="no ground truth"):
        demo.load_demo(lonely)
    with pytest.raises(GistSimError, match="no phase"):
        demo.generate_trial(1, 1).truth.phase_range("wiggle")


def test_rest_flicker_calibration_on_the_real_dbks_glove(shared: Path):
    """The module docstring's figures: on the annotated trial's final rest (frames 233-282) a
    mapped channel changes at most 2.6 times/s (`FLICKER_PER_S`), each change one reported
    step of 4-5 lattice steps."""
    folder = shared / "glove-real" / "dbks_hbrs_grasp2014"
    angles = np.loadtxt(folder / "r_01_11_ex03-rad-004-grasp-su04.txt")[:, 7:]
    rest = angles[233:282]
    seconds = (len(rest) - 1) / 62.5
    rates, steps = [], []
    for column, whole in zip(rest.T, angles.T, strict=True):
        q = demo.channel_quantum(whole)
        d = np.diff(column)
        if q is None or q < 0.01:  # estimated DIP slots and the finer derived abductions
            continue
        rates.append(np.count_nonzero(d) / seconds)
        steps += np.round(np.abs(d[d != 0]) / q).tolist()
    assert max(rates) == pytest.approx(demo.FLICKER_PER_S, abs=0.05)
    assert set(steps) <= {4.0, 5.0} and len(steps) >= 5


def test_make_demos_writes_a_named_set_or_overrides_its_flicker(tmp_path: Path):
    """`--set demos_flicker` and `--set demos --flicker 2.6` write the committed flickery trial."""
    make_demos = script("make_demos")
    folder = demo.DEMO_SETS["demos_flicker"].folder
    for k, options in enumerate((["--set", "demos_flicker"], ["--set", "demos", "--flicker", "2.6"])):
        out = tmp_path / str(k)
        out.mkdir()
        assert make_demos.main([*options, "--caps", "2", "--trials", "1", "--out", str(out)]) == 0
        for name in ("cap2_trial1.csv", "cap2_trial1.truth.json"):
            assert (out / name).read_bytes() == (folder / name).read_bytes()


def test_make_demos_replaces_no_file_of_a_folder_it_was_given(tmp_path: Path, capsys):
    """A folder of the user's recordings may use the names the demonstrator writes: they were
    replaced without a word. The run now stops before writing anything."""
    make_demos = script("make_demos")
    (tmp_path / "cap1_trial2.truth.json").write_text('{"mine": 1}\n')
    assert make_demos.main(["--caps", "1", "--trials", "2", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "already holds cap1_trial2.truth.json that this run would replace" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cap1_trial2.truth.json"]
    assert (tmp_path / "cap1_trial2.truth.json").read_text() == '{"mine": 1}\n'
    assert demo.demo_files((1,), 2, ("paper",)) == [
        "cap1_trial1.csv", "cap1_trial1.truth.json", "cap1_trial2.csv", "cap1_trial2.truth.json"
    ]  # fmt: skip


@pytest.mark.parametrize("option", [["--caps", "2"], ["--trials", "1"], ["--seed", "3"], ["--flicker", "5"]])
def test_make_demos_writes_a_committed_set_only_as_the_set_is(option: list[str], capsys) -> None:
    """`--update-committed --caps 2 --trials 1 --seed 7 --flicker 5` rewrote cap2_trial1 with seed 7
    beside 19 trials of seed 2024, and the set no longer regenerated byte for byte."""
    with pytest.raises(SystemExit) as stopped:
        script("make_demos").main(["--update-committed", *option])
    assert stopped.value.code == 2
    refusal = f"--update-committed rewrites the committed files: leave out {option[0]}"
    assert refusal in capsys.readouterr().err


def test_make_demos_does_not_mix_runs_in_its_default_folder(tmp_path: Path, monkeypatch, capsys) -> None:
    """out/data/<set> kept an earlier run's other trials: 12 files of two seeds after a run that wrote 2."""
    make_demos = script("make_demos")
    monkeypatch.setattr(make_demos, "regenerated_path", lambda folder, update: tmp_path)
    assert make_demos.main(["--caps", "1", "--trials", "2"]) == 0
    assert make_demos.main(["--caps", "1", "--trials", "2", "--seed", "5"]) == 0  # the same files again
    assert make_demos.main(["--caps", "1", "--trials", "1"]) == 2
    assert "holds cap1_trial2.csv and 1 more file(s) from an earlier run that this run does not write" in (
        capsys.readouterr().err
    )
    assert json.loads((tmp_path / "cap1_trial1.truth.json").read_text())["seed"] == 5


def test_write_demos_checks_every_cap_and_variant_before_writing(tmp_path: Path) -> None:
    """A bad cap or variant failed after 10 or 40 files; an iterator of caps served only the first variant."""
    for caps, variants in (((1, 5), ("paper",)), ((1,), ("paper", "tighen"))):
        with pytest.raises(GistSimError, match="cap must be one of|unknown twist variant 'tighen'"):
            demo.write_demos(tmp_path, caps=caps, trials=1, variants=variants)
        assert list(tmp_path.iterdir()) == []
    keys = demo.files.demo_keys(iter([1, 2]), 1, ("paper", "tighten"))
    assert [(v, c) for v, c, _ in keys] == [("paper", 1), ("paper", 2), ("tighten", 1), ("tighten", 2)]
    assert demo.demo_files((1, 1), 1, ("paper",)) == ["cap1_trial1.csv", "cap1_trial1.truth.json"]


def test_a_saved_truth_replaces_a_link_and_leaves_its_target(tmp_path: Path) -> None:
    """The truth was written through a symlink (overwriting its target) and into hard links."""
    precious = tmp_path / "precious.json"
    precious.write_text("mine\n")
    (tmp_path / "cap1_trial1.truth.json").symlink_to(precious)
    demo.save_demo(demo.generate_trial(1, 1), tmp_path / "cap1_trial1.csv")
    assert precious.read_text() == "mine\n"
    assert demo.load_demo(tmp_path / "cap1_trial1.csv").truth.trial == 1


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ({"cap_diameter_mm": 0.0}, "cap_diameter_mm must be >= 1 mm"),  # an OverflowError
        ({"cap_diameter_mm": -5.0}, "cap_diameter_mm must be >= 1 mm"),  # a tightening 'paper' twist
        ({"cap_diameter_mm": float("nan")}, "cap_diameter_mm must be a finite number"),
        ({"seed": -1}, "seed must be"),
        ({"trial": -1}, "trial must be"),
    ],
)
def test_generate_trial_checks_its_arguments(arguments: dict, message: str) -> None:
    with pytest.raises(GistSimError, match=message):
        demo.generate_trial(1, **arguments)


def test_rounding_residue_at_a_primitives_end_picks_no_truth_label() -> None:
    """A node holding 1e-6 of a frame of a primitive moved by +-1e-14 counts of rounding, whose
    signs made cap 1 seed 3's middle twist [2, 1] and cap 4 seed 63's thumb [7, 5]."""
    assert demo.generate_trial(1, 1, seed=3).truth.twist_motions("middle") == [2]
    assert demo.generate_trial(4, 1, seed=63).truth.twist_motions("thumb") == [7]
    residue = np.array([[0.0, 0.0, 0.0, 0.0], [-1.8e-14, -2.8e-14, 0.0, 0.0], [0.0] * 4])
    assert demo.truth_labels(np.cumsum(residue, axis=0) + 128.0).tolist() == [9, 9, 9]
    start = np.array([[0.0] * 4, [-9e-13, -1.6e-12, -8e-13, 4e-13], [-6e-5, -1.1e-4, -5.5e-5, 2.7e-5]])
    assert demo.truth_labels(np.cumsum(start, axis=0) + 128.0).tolist() == [2, 2, 2]  # the primitive's start


def test_whole_sensor_counts_are_kept_as_whole_numbers() -> None:
    """A truth file's hysteresis of 4.0 was kept as a float and written back as 4.0."""
    model = demo.SensorModel(hysteresis_counts=4.0, flicker_counts=1.0, flicker_per_s=2.6)
    assert type(model.hysteresis_counts) is int and type(model.flicker_counts) is int
    assert json.dumps(model.to_json()).count('"hysteresis_counts": 4,') == 1


def test_a_sensor_too_slow_for_two_frames_is_refused() -> None:
    """At 0.1 Hz a trial was 1 frame with 0 frames of truth, and its saved pair could not be read back."""
    with pytest.raises(GistSimError, match="at 0.1 Hz the trial has 1 frame; a recording needs at least 2"):
        demo.generate_trial(3, 1, sensor=demo.SensorModel(rate_hz=0.1, update_hz=0.1))
