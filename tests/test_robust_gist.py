"""The robust labelling (gist.robust, .tracking, .potts): flicker, drift, small motions, exact MAP, axes."""

from __future__ import annotations

import hashlib
import itertools
import warnings
from pathlib import Path

import numpy as np
import pytest

from gist_sim.demo import bundled_demo, load_demo
from gist_sim.gist import IDLE, evidence, extract, extract_finger, robust_segments
from gist_sim.gist import robust as rg
from gist_sim.gist.potts import potts_viterbi
from gist_sim.gist.tracking import play_operator
from gist_sim.glove import CYBERGLOVE_CHANNELS, CYBERGLOVE_MAP, FINGERS, GloveRecording, load

#: DB-KS glove frame rate and the highest per-channel change rate on its still stretches (1/s).
RATE_HZ = 62.5
FLICKER_PER_S = 2.6
CLOSING, OPENING = range(5, 9), range(1, 5)


def flickering_finger(n: int, per_s: float, rng: np.random.Generator, level: float = 100.0) -> np.ndarray:
    """(n, 4) raw counts of a still finger: each channel toggles between two adjacent counts,
    switching `per_s` times a second on average."""
    toggles = np.cumsum(rng.random((n, 4)) < per_s / RATE_HZ, axis=0) % 2
    return level + toggles.astype(np.float64)


def brute_force(costs: np.ndarray, penalty: float) -> np.ndarray:
    """The MAP of each sequence by enumerating every label sequence (the first on a tie)."""
    s, n, k = costs.shape
    sequences = np.array(list(itertools.product(range(k), repeat=n)))
    switches = penalty * np.count_nonzero(sequences[:, 1:] != sequences[:, :-1], axis=1)
    return np.stack([sequences[np.argmin(c[np.arange(n), sequences].sum(axis=1) + switches)] for c in costs])


def sequential_viterbi(costs: np.ndarray, penalty: float) -> np.ndarray:
    """The textbook O(K N) Potts Viterbi, one frame at a time (the reference for long sequences)."""
    out = []
    for c in costs:
        n, k = c.shape
        total, back = c[0].copy(), np.zeros((n, k), dtype=np.int64)
        for i in range(1, n):
            best = int(np.argmin(total))
            back[i] = np.where(total <= total[best] + penalty, np.arange(k), best)
            total = c[i] + np.minimum(total, total[best] + penalty)
        labels = np.empty(n, dtype=np.int64)
        labels[-1] = np.argmin(total)
        for i in range(n - 1, 0, -1):
            labels[i - 1] = back[i, labels[i]]
        out.append(labels)
    return np.stack(out)


@pytest.mark.parametrize("per_s", [FLICKER_PER_S, 10 * FLICKER_PER_S])
def test_flicker_at_rest_is_idle(per_s: float) -> None:
    values = flickering_finger(3000, per_s, np.random.default_rng(1))
    result = rg.robust_finger_labels(values)
    assert np.mean(result.labels == IDLE) >= 0.99
    assert np.mean(extract_finger(values) == IDLE) < 0.5  # the paper's test is defeated
    assert np.isnan(result.confidence)


def test_still_finger_stays_idle_under_slow_drift_below_the_floor() -> None:
    """A quantised reading whose duty cycle drifts: the true value wanders 0.25 count over 8 s."""
    rng = np.random.default_rng(2)
    t = np.arange(4000) / RATE_HZ
    true = 100.5 + 0.25 * np.sin(2 * np.pi * t / 8.0)[:, None] + rng.uniform(-0.3, 0.3, (t.size, 4))
    result = rg.robust_finger_labels(np.round(true))
    assert np.mean(result.labels == IDLE) >= 0.99


def test_continuous_drift_within_an_explicit_floor_is_idle() -> None:
    t = np.arange(3000) / 60.0
    wave = 40.0 + 0.3 * np.sin(2 * np.pi * t / 10.0) + 0.05 * np.sin(37.0 * t)
    values = np.repeat(wave[:, None], 4, axis=1)
    result = rg.robust_finger_labels(values, rg.RobustParams(noise_floor=0.5))
    assert np.all(result.labels == IDLE)


def test_floor_of_a_quantised_channel_is_its_count_step_however_much_it_moves() -> None:
    """A 4-count channel stepping on 30% of its frames, in most windows: the floor stays 0.6 step."""
    rng = np.random.default_rng(6)
    steps = 4.0 * rng.choice([-1.0, 1.0], size=(2000, 4)) * (rng.random((2000, 4)) < 0.3)
    values = 100.0 + np.cumsum(steps, axis=0)
    assert np.allclose(rg.estimate_noise_floor(values), 0.6 * 4.0)
    everywhere = rg.RobustParams(continuous_share=0.0)  # the still band on every channel
    assert np.all(rg.estimate_noise_floor(values, everywhere) > 0.6 * 4.0)


def test_floor_of_a_continuous_channel_is_its_still_band() -> None:
    """Gaussian jitter of sd 0.1, at rest 70% of the time: the floor follows the band, not the step."""
    rng = np.random.default_rng(7)
    moving = np.repeat(rng.random(100) < 0.3, 40)[:, None]
    values = np.cumsum(rng.normal(0.0, 1.0, (4000, 4)) * moving, axis=0) + rng.normal(0.0, 0.1, (4000, 4))
    floor = rg.estimate_noise_floor(values)
    assert np.all((floor > 0.6 * 0.3) & (floor < 0.6 * 0.8))  # a 32-frame range of sd-0.1 noise: ~0.4-0.5


@pytest.mark.parametrize(("sign", "expected"), [(1.0, CLOSING), (-1.0, OPENING)])
def test_small_motion_is_found_with_its_sign(sign: float, expected: range) -> None:
    """Two 4-count steps of the proximal sensor (v2) on a flickering finger."""
    values = flickering_finger(300, FLICKER_PER_S, np.random.default_rng(3))
    values[150:, 1] += sign * 4
    values[160:, 1] += sign * 4
    result = rg.robust_finger_labels(values)
    kinetic = [s for s in result.segments if s.motion != IDLE]
    assert len(kinetic) == 1
    segment = kinetic[0]
    assert segment.motion in expected
    assert segment.start <= 150 and segment.end > 160
    assert segment.end - segment.start < 60
    assert 0 < result.confidence <= 1


def test_confidence_is_the_margin_over_idle_and_the_opposite_direction() -> None:
    """A closing stroke of eight 4-count steps on v2 while v3 toggles: a quadrant neighbour is
    no rival, so the finger is confident; a second, weaker stroke does not decide it."""
    values = flickering_finger(600, FLICKER_PER_S, np.random.default_rng(8))
    values[150:190, 1] += 4.0 * np.repeat(np.arange(1, 9), 5)[:40]
    values[190:, 1] += 32.0
    values[400:, 1] -= 4.0  # one more step and back would be jitter: two steps open
    values[405:, 1] -= 4.0
    result = rg.robust_finger_labels(values)
    longest = max((s for s in result.segments if s.motion != IDLE), key=lambda s: s.end - s.start)
    assert longest.motion in CLOSING and longest.start <= 150 and longest.end >= 185
    assert result.confidence == longest.margin and result.confidence > 0.5


def test_a_cut_gist_takes_the_confidence_of_its_window() -> None:
    """Cut to the opening only, a gist's confidence is the opening's margin, not the closing's."""
    values = flickering_finger(600, FLICKER_PER_S, np.random.default_rng(9))
    values[100:140, 1] += 4.0 * np.repeat(np.arange(1, 9), 5)[:40]
    values[140:, 1] += 32.0
    values[400:420, 1] -= 4.0 * np.repeat(np.arange(1, 5), 5)[:20]
    values[420:, 1] -= 16.0
    raw = np.full((600, 22), 100.0)
    for slot, channel in enumerate(CYBERGLOVE_MAP["first"]):
        raw[:, channel.index] = channel.sign * values[:, slot]
    recording = GloveRecording(raw, RATE_HZ, CYBERGLOVE_CHANNELS, "raw", source="test")
    finger = extract(recording, "robust").fingers["first"]
    opening = [s for s in finger.segments if s.motion in OPENING]
    margins = dict(zip(finger.segments, finger.margins, strict=True))
    assert len(opening) == 1 and finger.confidence != margins[opening[0]]
    window = finger.cut(opening[0].start - 10, opening[0].end + 10)
    assert window.confidence == margins[opening[0]]


def test_viterbi_equals_brute_force_map() -> None:
    rng = np.random.default_rng(4)
    for n in range(1, 6):
        for _ in range(4):
            costs, penalty = rng.random((3, n, 9)), 2 * rng.random()
            assert np.array_equal(potts_viterbi(costs, penalty), brute_force(costs, penalty))
    costs = rng.random((2, 6, 4))
    assert np.array_equal(potts_viterbi(costs, 0.7), brute_force(costs, 0.7))


@pytest.mark.parametrize("penalty", [0.5, 3.0, 30.0])
def test_blocked_viterbi_equals_sequential_on_long_sequences(penalty: float) -> None:
    """Long enough for many blocks, with persistent ties (labels 0 and 1 always cost the same)."""
    rng = np.random.default_rng(5)
    costs = rng.random((2, 4000, 9)) ** 3
    costs[:, :, 1] = costs[:, :, 0]
    assert np.array_equal(potts_viterbi(costs, penalty), sequential_viterbi(costs, penalty))


def test_viterbi_with_more_labels_than_a_word_of_stay_bits() -> None:
    rng = np.random.default_rng(10)
    costs = rng.random((2, 700, 70)) ** 4
    assert np.array_equal(potts_viterbi(costs, 0.4), sequential_viterbi(costs, 0.4))


def test_play_operator_equals_its_definition() -> None:
    rng = np.random.default_rng(6)
    x = np.cumsum(rng.normal(size=(3000, 3)), axis=0)
    floor = np.array([0.0, 1.0, 5.0])
    expected = np.empty_like(x)
    y = x[0].copy()
    for i, row in enumerate(x):
        y = np.clip(y, row - floor, row + floor)
        expected[i] = y
    assert np.array_equal(play_operator(x, floor), expected)


def test_deterministic_and_independent_of_batching() -> None:
    recording = load_demo(bundled_demo(2, 3)).recording
    first, again = rg.robust_extract(recording), rg.robust_extract(recording)
    for finger in FINGERS:
        alone = rg.robust_finger_labels(recording.finger_values(finger))
        for other in (again[finger], alone):
            assert np.array_equal(first[finger].labels, other.labels)
            assert first[finger].segments == other.segments


def test_pure_flexion_stroke_leaves_the_quadrant_undetermined() -> None:
    """Distal and proximal sensors close by 30 counts; abduction (v3) and MCP (v4) stay still."""
    values = flickering_finger(400, FLICKER_PER_S, np.random.default_rng(7))
    ramp = np.clip((np.arange(400) - 150) / 60.0, 0.0, 1.0)
    values[:, :2] += np.round(30 * ramp)[:, None]
    result = rg.robust_finger_labels(values)
    (stroke,) = [s for s in result.segments if s.motion != IDLE]
    assert stroke.axes_determined == (False, False)
    assert stroke.motion == 5  # the smallest closing motion, the paper's tie rule
    values[:, 3] += np.round(-20 * ramp)  # the MCP (v4) opens: v4 determined, negative
    (stroke,) = [s for s in rg.robust_finger_labels(values).segments if s.motion != IDLE]
    assert stroke.axes_determined == (False, True)
    assert stroke.motion == 7  # closing with v4 <= 0: 7 and 8 tie on v3, the smaller wins


def test_quadrant_follows_the_net_displacement_of_a_staggered_axis() -> None:
    """v3 (abduction) steps down on frames where v2 holds: no node has both, so Eq. 1 alone ties
    the quadrant; the segment's net displacement determines v3 <= 0 (v4 stays undetermined)."""
    values = flickering_finger(400, FLICKER_PER_S, np.random.default_rng(8))
    values[:, 1] += np.round(30 * np.clip((np.arange(400) - 150) / 60.0, 0.0, 1.0))
    holds = [i for i in range(155, 205) if values[i, 1] == values[i - 1, 1]][::8][:3]
    assert len(holds) == 3
    for frame in holds:
        values[frame:, 2] -= 4
    (stroke,) = [s for s in rg.robust_finger_labels(values).segments if s.motion != IDLE]
    assert stroke.axes_determined == (True, False)
    assert stroke.motion == 6  # closing with v3 <= 0; 6 and 7 tie on v4, the smaller wins


def test_bad_parameters_are_refused() -> None:
    values = np.zeros((10, 4))
    for bad in ({"noise_floor": "loud"}, {"noise_floor": -1.0}, {"sigma": 0.0}, {"switch_penalty": -1}):
        with pytest.raises(ValueError):
            rg.robust_finger_labels(values, rg.RobustParams()._replace(**bad))
    assert rg.robust_finger_labels(np.zeros((1, 4))).labels.tolist() == [IDLE]


def test_what_would_make_the_costs_nan_is_refused_and_a_nan_cost_never_hangs_the_map() -> None:
    """idle_weight 1e39 overflowed the float32 evidence to inf, the costs became NaN, and the
    Viterbi's repair loop (NaN != NaN) never returned; so did potts_viterbi on one NaN."""
    walk = np.cumsum(np.random.default_rng(0).integers(-1, 2, (2000, 4)), axis=0).astype(float)
    with pytest.raises(ValueError, match="idle_weight must be <= 1e"):
        rg.robust_finger_labels(walk, rg.RobustParams(idle_weight=1e39))
    with pytest.raises(ValueError, match="magnitudes above 1e"):
        rg.robust_finger_labels(walk * 1e300, rg.RobustParams())  # their differences overflow
    costs = np.random.default_rng(1).random((1, 50, 9))
    costs[0, 10, 3] = np.nan
    with pytest.raises(ValueError, match="the MAP costs hold NaN"):
        potts_viterbi(costs, 2.0)


def test_dbks_final_rest_is_idle(shared: Path) -> None:
    path = shared / "glove-real" / "dbks_hbrs_grasp2014" / "r_01_11_ex03-rad-004-grasp-su04.txt"
    if not path.is_file():
        pytest.skip(f"{path} is absent")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = rg.robust_extract(load(path))
    for finger in ("first", "middle", "ring"):
        assert np.mean(result[finger].labels[233:282] == IDLE) >= 0.9


def pinned_recording(n: int, seed: int, continuous: bool) -> GloveRecording:
    """A seeded whole-glove stream: integer random walks with holds (the bench's), or scaled to
    radians with Gaussian jitter (a continuous glove)."""
    rng = np.random.default_rng(seed)
    channels = len(CYBERGLOVE_CHANNELS)
    moving = rng.random((n, channels)) < 0.35
    holding = np.repeat(rng.random(n // 150 + 1) < 0.3, 150)[:n, None]
    steps = rng.integers(-3, 4, size=(n, channels)) * (moving & ~holding)
    values = 128.0 + np.cumsum(steps, axis=0)
    if continuous:
        values = 0.01 * values + rng.normal(0.0, 0.002, values.shape)
    return GloveRecording(values, 150.0, CYBERGLOVE_CHANNELS, "raw", source="synthetic")


#: Outputs of the implementation before the speed work (commit 5042a7b) on 20,000 frames:
#: sha256 of labels and segments (motion, start, end, axes), the fingers' confidences, the sum
#: of the segments' margins >= -1 with the count of those below (a margin over a near-zero
#: evidence is ill-conditioned), and each finger's mean noise floor. The parameters are that
#: commit's defaults (the still band on every channel, 16-frame windows, quantile 0.25). The
#: confidences and margins were re-pinned when the margin's rivals became idle and the opposite
#: direction only and the confidence that of the longest kinetic segment, and again (2026-12-17)
#: when the margin's own evidence became its direction's best quadrant instead of the quadrant
#: chosen afterwards (21 / 46 / 14 margins had been below -1; none since), labels unchanged; and
#: again (2026-12-17) when the spreading's Gaussian was cut at `truncate` sigma at every node (it
#: had reached up to 31 nodes further at the edges of its 32-node blocks): 81 / 1 / 308 of the
#: 100,000 labels changed.
PINNED_FLOOR = {"floor_window": 16, "band_quantile": 0.25, "continuous_share": 0.0}
PINNED = {
    "counts": (
        False,
        rg.RobustParams(**PINNED_FLOOR),
        "8e00190ebcb93673be604564bf40f4dd7a563f20b7eee47bf2bc4480fa8035f5",
        [0.538483, 0.511395, 0.550827, 0.639564, 0.589686],
        (1612.323435, 0),
        [0.6] * 5,
    ),
    "continuous": (
        True,
        rg.RobustParams(**PINNED_FLOOR),
        "25c0738c1aab4f3fe81d944115e697744459de9623663671d503f2a06634d822",
        [0.585167, 0.608187, 0.616089, 0.333891, 0.634162],
        (1764.225159, 0),
        [0.005152043, 0.005136558, 0.005132582, 0.005201937, 0.005180662],
    ),
    "explicit-floor": (
        False,
        rg.RobustParams(noise_floor=1.0, sigma=3.0, **PINNED_FLOOR),
        "79e744b1fefea343f627c3b8e138c570cc995fd333356595f08302aabc770289",
        [0.532619, 0.88908, 0.62873, 0.715955, 0.598888],
        (2519.488703, 0),
        [1.0] * 5,
    ),
}


@pytest.mark.parametrize("case", PINNED)
def test_outputs_are_pinned(case: str) -> None:
    continuous, params, digest, confidences, (margin_sum, ill_conditioned), floors = PINNED[case]
    result = rg.robust_extract(pinned_recording(20_000, 11, continuous), params)
    sha = hashlib.sha256()
    for finger in FINGERS:
        sha.update(result[finger].labels.astype(np.int64).tobytes())
        spans = [(s.motion, s.start, s.end, s.axes_determined) for s in result[finger].segments]
        sha.update(repr(spans).encode())
    assert sha.hexdigest() == digest
    assert np.allclose([result[f].confidence for f in FINGERS], confidences, rtol=0, atol=2e-6)
    margins = np.array([s.margin for f in FINGERS for s in result[f].segments])
    assert np.sum(margins >= -1) == margins.size - ill_conditioned
    assert np.sum(margins[margins >= -1]) == pytest.approx(margin_sum, rel=1e-6)
    assert np.allclose([np.mean(result[f].noise_floor) for f in FINGERS], floors, rtol=1e-8)


def test_public_stages_compose_to_the_pipeline() -> None:
    """The stage functions, one finger at a time, give what the fused whole-glove pipeline gives."""
    values = pinned_recording(3000, 12, True).values[:, :8].reshape(-1, 2, 4).transpose(1, 0, 2)
    params = rg.DEFAULT_PARAMS
    expected = rg.robust_labels(values, params)
    for finger, result in zip(values, expected, strict=True):
        floor = rg.estimate_noise_floor(finger, params)
        head = finger[: params.floor_window]
        diffs = np.diff(play_operator(finger, floor, (head.min(axis=0) + head.max(axis=0)) / 2), axis=0).T
        scale = evidence.motion_scale(diffs, floor / params.floor_scale)
        intensities = evidence.finger_evidence(diffs, scale, params.eps, params.idle_weight)
        spread = evidence.spread(intensities, params.sigma, params.truncate)
        nodes = potts_viterbi(evidence.unary_costs(spread)[None], params.switch_penalty)[0] + 1
        staged = robust_segments.finger_result(nodes, diffs, spread, floor)
        assert np.array_equal(staged.labels, result.labels)
        assert staged.segments == result.segments


@pytest.mark.parametrize(
    ("m", "sigma", "truncate"), [(100, 5.0, 4.0), (257, 2.5, 1.0), (31, 5.0, 1.5), (1000, 8.0, 2.0)]
)
def test_spread_is_the_gaussian_cut_at_truncate_sigma(m: int, sigma: float, truncate: float) -> None:
    """Eq. 2 spreading equals a direct convolution with the Gaussian cut at ceil(truncate sigma)
    nodes, at every node of the blocked product (it once reached 31 nodes further at a block's edges)."""
    intensities = np.random.default_rng(m).random((3, m)).astype(np.float32)
    radius = int(np.ceil(truncate * sigma))
    offsets = np.arange(-radius, radius + 1)
    kernel = np.exp(-0.5 * (offsets / sigma) ** 2) / (sigma * np.sqrt(2 * np.pi))
    expected = np.stack([np.convolve(row.astype(np.float64), kernel, mode="same") for row in intensities])
    assert np.allclose(evidence.spread(intensities, sigma, truncate), expected, rtol=1e-5, atol=1e-7)
