"""Gist extraction (paper Eq. 1-3, issue 2 Sec. 3): conventions, fast path vs reference, JSON."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from gist_reference import TIE_RTOL as REFERENCE_TIE_RTOL
from gist_reference import reference_gist, truncation_radius
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from gist_sim.errors import GistSimError
from gist_sim.gist import (
    TIE_RTOL,
    ActionGist,
    FingerGist,
    GistParams,
    Segment,
    extract,
    extract_finger,
    idle_nodes,
    kinetic_intensities,
    kinetic_labels,
    node_differences,
)
from gist_sim.glove import CYBERGLOVE_CHANNELS, CYBERGLOVE_MAP, FINGERS, GloveRecording, SignedChannel


def values_from_steps(*pieces: tuple[int, tuple[float, float, float, float]]) -> np.ndarray:
    """(count, step) pieces -> source values starting at 0: node i has difference `step`."""
    steps = np.concatenate([np.tile(np.asarray(step, float), (n, 1)) for n, step in pieces])
    return np.vstack([np.zeros(4), np.cumsum(steps, axis=0)])


HOLD = (0.0, 0.0, 0.0, 0.0)
#: One clean step per kinetic motion: (v1, v2, v3, v4) strictly inside its quadrant.
MOTION_STEPS = {
    1: (-1, -1, 1, 1), 2: (-1, -1, -1, 1), 3: (-1, -1, -1, -1), 4: (-1, -1, 1, -1),
    5: (1, 1, 1, 1), 6: (1, 1, -1, 1), 7: (1, 1, -1, -1), 8: (1, 1, 1, -1),
}  # fmt: skip


@pytest.mark.parametrize("motion", sorted(MOTION_STEPS))
def test_each_kinetic_motion_is_recognised(motion: int) -> None:
    labels = extract_finger(values_from_steps((40, MOTION_STEPS[motion])))
    assert labels.shape == (41,)
    assert set(labels.tolist()) == {motion}


def test_v1_decides_open_or_close_where_v2_is_zero() -> None:
    assert set(extract_finger(values_from_steps((30, (-2, 0, 1, 1)))).tolist()) == {1}
    assert set(extract_finger(values_from_steps((30, (2, 0, -1, -1)))).tolist()) == {7}
    # v2 wins over a contrary v1 (finger tips pressing against the object).
    assert set(extract_finger(values_from_steps((30, (3, -1, 1, 1)))).tolist()) == {1}


def test_idle_motion_9_for_a_still_finger() -> None:
    assert set(extract_finger(values_from_steps((50, HOLD))).tolist()) == {9}


def test_finger_without_kinetic_node_is_idle_throughout() -> None:
    # Only abduction moves: never idle by Eq. 3, but no kinetic evidence either.
    values = values_from_steps((50, (0, 0, 1, -1)))
    assert set(extract_finger(values).tolist()) == {9}
    assert extract_finger(np.zeros((1, 4))).tolist() == [9]


def test_move_hold_move_segments_follow_the_window_convention() -> None:
    # Nodes 1-30 close (5), nodes 31-70 still, nodes 71-100 open (3). Node k's window is
    # nodes [k-10, k+10); it is idle when more than 18 of its 20 nodes are still, i.e. for
    # k = 40..62. Frames 31-39 lie nearer the closing nodes, frames 63-70 nearer the opening.
    values = values_from_steps((30, MOTION_STEPS[5]), (40, HOLD), (30, MOTION_STEPS[3]))
    gist = FingerGist(extract_finger(values))
    assert gist.segments == (Segment(5, 0, 40), Segment(9, 40, 63), Segment(3, 63, 101))
    assert gist.motions == (5, 9, 3)


@pytest.mark.parametrize(
    ("step", "motion"),
    [
        ((1, 1, 0, 0), 5),  # on both axes: 5, 6, 7, 8 tie -> 5
        ((1, 1, 0, 1), 5),  # v3 = 0, v4 > 0: 5 and 6 tie -> 5
        ((1, 1, -1, 0), 6),  # v4 = 0, v3 < 0: 6 and 7 tie -> 6
        ((1, 1, 0, -1), 7),  # v3 = 0, v4 < 0: 7 and 8 tie -> 7
        ((-1, -1, 0, -1), 3),  # 3 and 4 tie -> 3
        ((-1, -1, 1, 0), 1),  # 1 and 4 tie -> 1
    ],
)
def test_axis_nodes_count_for_both_quadrants_and_ties_go_to_the_smaller_motion(
    step: tuple[int, ...], motion: int
) -> None:
    assert set(extract_finger(values_from_steps((30, step))).tolist()) == {motion}


def test_axis_node_intensity_lands_in_every_matching_quadrant() -> None:
    diffs = node_differences(values_from_steps((1, (1, 2, 0, 0))))
    assert kinetic_intensities(diffs, 0.05)[:, 0].tolist() == [0, 0, 0, 0, 3.05, 3.05, 3.05, 3.05]
    diffs = node_differences(values_from_steps((1, (0, -1, 0, 3))))
    assert kinetic_intensities(diffs, 0.05)[:, 0].tolist() == [4.05, 4.05, 0, 0, 0, 0, 0, 0]


def test_tie_rule_uses_relative_tolerance() -> None:
    p = np.zeros((8, 4))
    p[0] = [1.0, 1.0, 1.0, 0.0]
    p[1] = [1.0 + 0.5 * TIE_RTOL, 1.0 + 5 * TIE_RTOL, 0.5, 0.0]
    p[7, 2] = 1.0 - 0.5 * TIE_RTOL  # within the tolerance, but 1 is smaller
    assert kinetic_labels(p).tolist() == [1, 2, 1, 0]  # 0: no evidence at all


def test_idle_runs_shorter_than_sigma_are_not_idle() -> None:
    # A still stretch of Z nodes inside motion gives Z - 17 idle nodes (window 20, 0.9).
    for still, sigma, idle_frames in ((21, 5.0, 0), (22, 5.0, 5), (21, 4.0, 4)):
        values = values_from_steps((40, MOTION_STEPS[6]), (still, HOLD), (40, MOTION_STEPS[6]))
        labels = extract_finger(values, sigma=sigma)
        assert int(np.sum(labels == 9)) == idle_frames, (still, sigma)


def test_idle_nodes_min_run_directly() -> None:
    indicator = np.array([1, 1, 1, 1, 0, 1, 1, 1, 1, 1, 0], bool)
    idle = idle_nodes(indicator, threshold=0.9, window=1, min_run=5)
    assert idle.tolist() == [False] * 5 + [True] * 5 + [False]


def test_window_mean_divides_by_the_clipped_length_at_the_edges() -> None:
    # Nodes 1-12 still, then motion: node 4's window is nodes [1, 14) (13 nodes, 12 still,
    # 0.92 > 0.9) so nodes 1-4 are idle; node 5 has 12 of 14 (0.86). Frame 0 copies frame 1.
    values = values_from_steps((12, HOLD), (40, MOTION_STEPS[2]))
    labels = extract_finger(values, sigma=3.0)
    assert labels[:6].tolist() == [9, 9, 9, 9, 9, 2]
    assert set(labels[5:].tolist()) == {2}
    # The same 4 idle nodes are shorter than sigma = 5 nodes: not idle.
    assert 9 not in extract_finger(values, sigma=5.0)


def test_deadband_lets_float_noise_count_as_still() -> None:
    rng = np.random.default_rng(3)
    values = values_from_steps((40, MOTION_STEPS[5]), (60, HOLD), (40, MOTION_STEPS[7]))
    values[41:101] += rng.uniform(-4e-4, 4e-4, size=(60, 4))  # sensor noise while holding
    assert 9 not in extract_finger(values)  # exact zero never happens in float data
    labels = extract_finger(values, deadband=1e-3)
    assert FingerGist(labels).motions == (5, 9, 7)


def test_far_from_evidence_takes_the_nearest_evidence() -> None:
    # Closing, then 400 nodes where only abduction moves (not kinetic, not idle), then
    # opening: at sigma 2 the middle is far beyond the 12-sigma kernel of the fast path.
    values = values_from_steps((20, MOTION_STEPS[5]), (400, (0, 0, 1, 0)), (20, MOTION_STEPS[3]))
    labels = extract_finger(values, sigma=2.0)
    assert FingerGist(labels).segments == (Segment(5, 0, 221), Segment(3, 221, 441))


def test_bad_input_is_rejected() -> None:
    with pytest.raises(ValueError, match="shape"):
        extract_finger(np.zeros((10, 3)))
    with pytest.raises(ValueError, match="NaN"):
        extract_finger(np.full((10, 4), np.nan))
    with pytest.raises(ValueError, match="sigma"):
        extract_finger(np.zeros((10, 4)), sigma=0)


# --------------------------------------------------------------------------------------------
# The O(N) production path against the direct evaluation of Eq. 1-3 in tests/gist_reference.py.


def test_kernel_on_a_hand_computed_case() -> None:
    """Two kinetic nodes, a strong close (5) at node 1 and a weak one (7) at node 9, with only
    abduction moving in between (neither kinetic nor idle); eps = 1, sigma = 2.

    Eq. 1: I_1^5 = 0 + 5 + 5 + 5 + 1 = 16, I_9^7 = 0 + 0.5 + 0.25 + 0.25 + 1 = 2, all else 0.
    Eq. 2 with G(d) = exp(-d^2 / 8) / (2 sqrt(2 pi)) = 0.199471 exp(-d^2 / 8):
      node 6: P^5 = 16 G(5) = 16 * 0.199471 * exp(-25/8) = 16 * 0.199471 * 0.0439369 = 0.140226
              P^7 =  2 G(3) =  2 * 0.199471 * exp(-9/8)  =  2 * 0.199471 * 0.324652  = 0.129518
      node 7: P^5 = 16 G(6) = 16 * 0.199471 * 0.0111090 = 0.035455
              P^7 =  2 G(2) =  2 * 0.199471 * 0.606531  = 0.241971
    so the label turns from 5 to 7 between nodes 6 and 7. In general 16 G(i - 1) = 2 G(i - 9)
    at i = 5 + sigma^2 ln(8) / 8: 6.04 for sigma 2, but 9.16 for sigma 4 (a kernel twice as
    wide lets the strong node win up to node 9).
    """
    abduct = (0, 0, 1, 0)
    values = values_from_steps((1, (0, 5, 5, 5)), (7, abduct), (1, (0, 0.5, -0.25, -0.25)), (3, abduct))
    p = reference_gist(values, sigma=2.0, eps=1.0).likelihoods
    np.testing.assert_allclose(p[5, [4, 6]], [0.140226, 0.129518], rtol=1e-5)  # node 6: P^5, P^7
    np.testing.assert_allclose(p[6, [4, 6]], [0.035455, 0.241971], rtol=1e-5)  # node 7
    assert not np.delete(p, [4, 6], axis=1).any()
    assert extract_finger(values, sigma=2.0, eps=1.0).tolist() == [5] * 7 + [7] * 6
    assert extract_finger(values, sigma=4.0, eps=1.0).tolist() == [5] * 10 + [7] * 3


def test_reference_follows_the_documented_conventions() -> None:
    """The reference itself on cases the module docstring spells out."""
    assert reference_gist(values_from_steps((30, (1, 1, 0, -1)))).labels.tolist() == [7] * 31  # tie 7/8
    assert reference_gist(values_from_steps((30, (3, -1, 1, 1)))).labels.tolist() == [1] * 31  # v2 wins
    assert reference_gist(values_from_steps((30, (0, 0, 1, -1)))).labels.tolist() == [9] * 31  # no kinetic
    gap = values_from_steps((20, MOTION_STEPS[5]), (400, (0, 0, 1, 0)), (20, MOTION_STEPS[3]))
    truncated = reference_gist(gap, sigma=2.0, radius=truncation_radius(2.0))
    assert FingerGist(truncated.labels).segments == (Segment(5, 0, 221), Segment(3, 221, 441))
    assert truncated.decided_by[100] == 20 + truncation_radius(2.0)  # filled from the last node with evidence
    moves = values_from_steps((30, MOTION_STEPS[5]), (40, HOLD), (30, MOTION_STEPS[3]))
    assert FingerGist(reference_gist(moves).labels).motions == (5, 9, 3)


def assert_matches_reference(values: np.ndarray, **params: float) -> None:
    """The fast path against the reference with the same 12-sigma truncation on every frame,
    and against the paper's full sum on every frame within 6 sigma of a kinetic node.

    Allowed exception: a frame whose deciding node has both labels within 1e-9 of the tie
    boundary in the reference's own likelihoods (float rounding differs between the two).
    """
    fast = extract_finger(values, **params)
    sigma = params.get("sigma", 5.0)
    kinetic = np.flatnonzero(np.any(np.diff(values[:, :2], axis=0) != 0, axis=1)) + 1
    frames = np.arange(values.shape[0])
    near = np.zeros(frames.size, bool)
    if kinetic.size:
        near = np.min(np.abs(frames[:, None] - kinetic[None, :]), axis=1) <= 6 * sigma
    assert set(np.unique(fast)) <= set(range(1, 10))
    for reference, compared in (
        (reference_gist(values, radius=truncation_radius(sigma), **params), np.ones(frames.size, bool)),
        (reference_gist(values, **params), near),
    ):
        for frame in np.flatnonzero(compared & (fast != reference.labels)):
            node = reference.decided_by[frame]
            assert node > 0 and fast[frame] != 9, f"frame {frame}: fast {fast[frame]}, reference idle"
            column = reference.likelihoods[node - 1]
            floor = column.max() * (1 - REFERENCE_TIE_RTOL - 1e-9)
            assert column[fast[frame] - 1] >= floor and column[reference.labels[frame] - 1] >= floor, (
                f"frame {frame}: fast {fast[frame]}, reference {reference.labels[frame]}, P {column}"
            )


quantised_signal = hnp.arrays(
    np.int64,
    st.tuples(st.integers(2, 250), st.just(4)),
    elements=st.sampled_from([0, 0, 0, 0, 1, -1, 2, -2, 7, -30]),
)
float_signal = hnp.arrays(
    np.float64,
    st.tuples(st.integers(2, 250), st.just(4)),
    elements=st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False),
)


@settings(max_examples=150, deadline=None)
@given(steps=quantised_signal, sigma=st.floats(0.3, 30.0))
def test_fast_path_matches_reference_on_quantised_signals(steps: np.ndarray, sigma: float) -> None:
    """Integer steps with many zeros, like raw glove counts (ties, axis nodes, idle runs)."""
    assert_matches_reference(np.cumsum(steps, axis=0).astype(float), sigma=sigma)


@settings(max_examples=100, deadline=None)
@given(values=float_signal, sigma=st.floats(0.3, 30.0), deadband=st.sampled_from([0.0, 5.0]))
def test_fast_path_matches_reference_on_float_signals(
    values: np.ndarray, sigma: float, deadband: float
) -> None:
    assert_matches_reference(values, sigma=sigma, deadband=deadband)


def test_fast_path_matches_reference_on_a_long_sparse_signal() -> None:
    rng = np.random.default_rng(7)
    steps = rng.integers(-2, 3, size=(3000, 4)) * (rng.random((3000, 4)) < 0.05)
    steps[1000:1800] = 0  # a long rest between two movements
    assert_matches_reference(np.cumsum(steps, axis=0).astype(float), sigma=20.0)


# --------------------------------------------------------------------------------------------
# Whole recordings and the ActionGist type.


def random_recording(n_frames: int = 600, seed: int = 0) -> GloveRecording:
    rng = np.random.default_rng(seed)
    steps = rng.integers(-2, 3, size=(n_frames, 22)) * (rng.random((n_frames, 22)) < 0.3)
    steps[200:320] = 0
    values = 100.0 + np.cumsum(steps, axis=0)
    return GloveRecording(values, 150.0, CYBERGLOVE_CHANNELS, "raw", source="rec.csv")


def test_extract_runs_every_finger_with_the_recordings_map() -> None:
    """The recording's own map, not CYBERGLOVE_MAP: here each finger reads four channels of its own
    choosing, one of them negated, and the expected labels take those columns by hand."""
    own = {f: (SignedChannel(4 * k + 1), SignedChannel(4 * k, -1.0), SignedChannel(21 - k),
               SignedChannel(2 + k)) for k, f in enumerate(FINGERS)}  # fmt: skip
    recording = dataclasses.replace(random_recording(), channel_map=own)
    gist = extract(recording, sigma=10.0)
    assert list(gist.fingers) == list(FINGERS)
    assert gist.n_frames == 600 and gist.rate_hz == 150.0 and gist.source == "rec.csv"
    assert gist.params == GistParams(sigma=10.0)
    for k, finger in enumerate(FINGERS):
        columns = recording.values[:, [4 * k + 1, 4 * k, 21 - k, 2 + k]] * [1.0, -1.0, 1.0, 1.0]
        np.testing.assert_array_equal(gist.fingers[finger].labels, extract_finger(columns, sigma=10.0))
        assert 9 in gist.fingers[finger].motions  # frames 200-320 are a rest


def test_extract_takes_an_explicit_channel_map() -> None:
    recording = random_recording()
    swapped = dict(CYBERGLOVE_MAP, thumb=CYBERGLOVE_MAP["little"])
    gist = extract(recording, channel_map=swapped)
    assert gist.fingers["thumb"] == extract(recording).fingers["little"]


def test_json_round_trip_is_lossless(tmp_path) -> None:
    gist = extract(random_recording(), sigma=7.5, deadband=0.5)
    path = tmp_path / "gist.json"
    gist.save(path)
    loaded = ActionGist.load(path)
    assert loaded == gist
    assert loaded.params == gist.params and loaded.rate_hz == gist.rate_hz
    doc = json.loads(path.read_text())
    assert set(doc) == {"schema", "version", "preset", "source", "rate_hz", "n_frames", "params", "fingers",
                        "consensus"}  # fmt: skip
    assert doc["fingers"]["thumb"]["segments"][0][1] == 0
    assert [tuple(s) for s in doc["fingers"]["ring"]["segments"]] == list(gist.fingers["ring"].segments)


def test_invalid_gist_files_name_the_file_and_problem(tmp_path) -> None:
    doc = extract(random_recording()).to_dict()
    doc["fingers"]["middle"]["segments"][1][1] += 1  # a gap between two segments
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(GistSimError, match=r"bad\.json.*'middle': bad segment"):
        ActionGist.load(path)
    path.write_text("{not json")
    with pytest.raises(GistSimError, match="not a JSON gist file"):
        ActionGist.load(path)
    with pytest.raises(GistSimError, match=r"missing\.json: no such gist file; check the path"):
        ActionGist.load(tmp_path / "missing.json")
    doc = extract(random_recording()).to_dict()
    del doc["params"]
    with pytest.raises(GistSimError, match="missing key 'params'"):
        ActionGist.from_dict(doc)


def test_save_to_a_missing_folder_writes_nothing(tmp_path) -> None:
    with pytest.raises(GistSimError, match="cannot write"):
        extract(random_recording()).save(tmp_path / "no" / "gist.json")
    assert not (tmp_path / "no").exists()


def test_slice_keeps_a_frame_range() -> None:
    gist = extract(random_recording())
    part = gist.slice(150, 400)
    assert part.n_frames == 250 and part.params == gist.params and part.source == gist.source
    for finger in FINGERS:
        np.testing.assert_array_equal(part.fingers[finger].labels, gist.fingers[finger].labels[150:400])
        assert part.fingers[finger].segments[0].start == 0
    with pytest.raises(ValueError, match="start < end"):
        gist.slice(400, 150)


def test_from_segments_rejects_gaps_and_bad_motions() -> None:
    assert FingerGist.from_segments([(9, 0, 2), (5, 2, 4)]).labels.tolist() == [9, 9, 5, 5]
    with pytest.raises(ValueError, match=r"bad segment \[5, 3, 4\] at frame 2"):
        FingerGist.from_segments([(9, 0, 2), (5, 3, 4)])
    with pytest.raises(ValueError, match="bad segment"):
        FingerGist.from_segments([(10, 0, 2)])
    with pytest.raises(ValueError, match="n_frames is 5"):
        FingerGist.from_segments([(9, 0, 2)], n_frames=5)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda fingers: fingers.pop("ring"), r"fingers: missing key 'ring'"),
        (lambda fingers: fingers.update(sixth=fingers["ring"]), r"fingers: unknown finger 'sixth'"),
    ],
)
def test_a_gist_file_has_exactly_the_five_fingers(tmp_path, change, message) -> None:
    doc = extract(random_recording()).to_dict()
    change(doc["fingers"])
    path = tmp_path / "g.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(GistSimError, match=message):
        ActionGist.load(path)


@pytest.mark.parametrize(
    ("labels", "message"),
    [
        ([5, 0, 9], "got 0"),  # ran as idle
        ([-1, 5], "got -1"),  # ran with motion 8's signs
        ([10], "got 10"),  # an IndexError in the policy
        ([5.0, float("nan")], "got nan"),
        ([5.5], "got 5.5"),
        ([[1, 2]], "one sequence of meta motions"),
    ],
)
def test_a_finger_gist_takes_only_meta_motions_1_to_9(labels: list, message: str) -> None:
    with pytest.raises(GistSimError, match=message):
        FingerGist(np.asarray(labels))
    assert FingerGist(np.array([5, 9, 1])).segments[0].motion == 5  # whole numbers 1-9 stand
