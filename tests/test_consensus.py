"""Consensus of several trials (paper Sec. 5): shared motion sequence, timing, disagreement."""

from __future__ import annotations

import pytest

from gist_sim.errors import GistSimError
from gist_sim.gist import (
    ActionGist,
    FingerGist,
    GistParams,
    RobustParams,
    Segment,
    consensus,
    edit_distance,
    lcs_pairs,
)
from gist_sim.glove import FINGERS


def trial(source: str, segments: list[tuple[int, int, int]], preset: str = "paper", **others) -> ActionGist:
    """A gist whose thumb has `segments`; other fingers as given, else idle throughout."""
    n = segments[-1][2]
    fingers = {f: FingerGist.from_segments(others.get(f, [(9, 0, n)])) for f in FINGERS}
    fingers["thumb"] = FingerGist.from_segments(segments)
    params = RobustParams() if preset == "robust" else GistParams()
    return ActionGist(fingers, params, 100.0, source, preset=preset)


def test_agreeing_trials_give_their_sequence_with_median_timing() -> None:
    trials = [
        trial("a", [(9, 0, 20), (7, 20, 60), (9, 60, 100)]),
        trial("b", [(9, 0, 30), (7, 30, 80), (9, 80, 100)]),
        trial("c", [(9, 0, 25), (7, 25, 70), (9, 70, 100)]),
    ]
    result = consensus(trials)
    thumb = result.fingers["thumb"]
    # Median relative start of 7 is 0.25 (idle ends at 0.25 too), median end 0.70.
    assert thumb.segments == (Segment(9, 0, 25), Segment(7, 25, 70), Segment(9, 70, 100))
    info = result.consensus.fingers["thumb"]
    assert info.agreement == 1.0 and info.disagreeing == () and info.distances == (0, 0, 0)
    assert info.support == (3, 3, 3)
    assert result.consensus.trials == ("a", "b", "c")
    assert result.fingers["ring"].motions == (9,)


def test_disagreeing_trial_is_outvoted_and_named() -> None:
    trials = [
        trial("a", [(9, 0, 20), (7, 20, 60), (9, 60, 100)]),
        trial("b", [(9, 0, 20), (5, 20, 60), (9, 60, 100)]),  # closes the other way
        trial("c", [(9, 0, 20), (7, 20, 60), (9, 60, 100)]),
    ]
    info = consensus(trials).consensus.fingers["thumb"]
    assert consensus(trials).fingers["thumb"].motions == (9, 7, 9)
    assert info.agreement == pytest.approx(2 / 3)
    assert info.disagreeing == ("b",)
    assert info.support == (3, 2, 3)
    assert info.distances == (0, 1, 0)


def test_a_motion_only_one_trial_has_is_dropped() -> None:
    trials = [
        trial("a", [(9, 0, 20), (7, 20, 50), (2, 50, 70), (9, 70, 100)]),
        trial("b", [(9, 0, 20), (7, 20, 60), (9, 60, 100)]),
        trial("c", [(9, 0, 20), (7, 20, 60), (9, 60, 100)]),
        trial("d", [(9, 0, 20), (7, 20, 60), (1, 60, 80), (9, 80, 100)]),
    ]
    result = consensus(trials)
    assert result.fingers["thumb"].motions == (9, 7, 9)
    assert result.consensus.fingers["thumb"].disagreeing == ("a", "d")


def test_short_blips_do_not_break_agreement() -> None:
    trials = [
        trial("a", [(9, 0, 20), (7, 20, 40), (6, 40, 41), (7, 41, 60), (9, 60, 100)]),
        trial("b", [(9, 0, 20), (7, 20, 60), (9, 60, 100)]),
    ]
    result = consensus(trials)  # the 1-frame 6 is under 2 % of the trial
    assert result.fingers["thumb"].motions == (9, 7, 9)
    assert result.consensus.fingers["thumb"].agreement == 1.0
    assert consensus(trials, min_fraction=0.005).consensus.fingers["thumb"].agreement == 0.5


def test_consensus_length_is_the_median_trial_length() -> None:
    trials = [
        trial("a", [(9, 0, 10), (5, 10, 100)]),
        trial("b", [(9, 0, 30), (5, 30, 300)]),
        trial("c", [(9, 0, 20), (5, 20, 200)]),
    ]
    result = consensus(trials)
    assert result.n_frames == 200
    assert result.fingers["thumb"].segments == (Segment(9, 0, 20), Segment(5, 20, 200))


def test_with_no_majority_the_medoid_is_kept() -> None:
    trials = [
        trial("a", [(1, 0, 50), (2, 50, 100)]),
        trial("b", [(3, 0, 50), (4, 50, 100)]),
        trial("c", [(5, 0, 50), (6, 50, 100)]),
    ]
    result = consensus(trials)
    assert result.fingers["thumb"].motions == (1, 2)  # all equally far: the first trial
    assert result.consensus.fingers["thumb"].disagreeing == ("b", "c")


def test_consensus_round_trips_through_json(tmp_path) -> None:
    trials = [
        trial("a", [(9, 0, 20), (7, 20, 60), (9, 60, 100)]),
        trial("a", [(9, 0, 20), (5, 20, 60), (9, 60, 100)]),
        trial("c", [(9, 0, 20), (7, 20, 60), (9, 60, 100)]),
    ]
    result = consensus(trials)
    assert result.consensus.trials == ("a #1", "a #2", "c")  # repeated sources made unique
    path = tmp_path / "consensus.json"
    result.save(path)
    assert ActionGist.load(path) == result


def test_mismatched_or_missing_trials_are_errors() -> None:
    good = trial("a", [(9, 0, 100)])
    other = ActionGist(good.fingers, GistParams(sigma=20.0), 100.0, "b")
    with pytest.raises(GistSimError, match="same parameters"):
        consensus([good, other])
    with pytest.raises(GistSimError, match="frame rate"):
        consensus([good, ActionGist(good.fingers, good.params, 50.0, "b")])
    with pytest.raises(GistSimError, match="at least one"):
        consensus([])


def test_sequence_alignment_helpers() -> None:
    assert edit_distance((9, 7, 9), (9, 5, 9)) == 1
    assert edit_distance((), (1, 2)) == 2
    assert edit_distance((1, 2, 3), (2, 3, 4)) == 2
    assert lcs_pairs((9, 7, 2, 9), (9, 7, 9)) == [(0, 0), (1, 1), (3, 2)]


def test_trials_shorter_than_their_consensus_give_every_finger_one_length() -> None:
    """The thumb's consensus of 2- and 3-frame trials needs 3 frames, the other fingers kept the
    median 2: 'ValueError: fingers have different lengths', a bug message at the command line."""
    result = consensus([trial("a", [(1, 0, 1), (5, 1, 2)]), trial("b", [(5, 0, 1), (9, 1, 2)]),
                        trial("c", [(1, 0, 1), (5, 1, 2), (9, 2, 3)])])  # fmt: skip
    assert result.n_frames == 3
    assert [s.motion for s in result.fingers["thumb"].segments] == [1, 5, 9]
    assert all(result.fingers[f].segments[-1].end == 3 for f in FINGERS)


def test_the_consensus_is_the_same_in_any_order_of_its_trials() -> None:
    """Rates estimated from timestamps differ in the last bits; the first trial's used to be taken,
    so the consensus of the same files came out 99.99999999999999 or 99.99999999999991 Hz."""
    import dataclasses
    import itertools

    rates = (99.99999999999999, 99.99999999999991, 100.00000000000102)
    trials = [
        dataclasses.replace(trial(name, [(9, 0, 20 + 5 * k), (7, 20 + 5 * k, 70), (9, 70, 100)]),
                            rate_hz=rate)  # fmt: skip
        for k, (name, rate) in enumerate(zip("abc", rates, strict=True))
    ]
    results = [consensus(list(order)) for order in itertools.permutations(trials)]
    assert {r.rate_hz for r in results} == {99.99999999999999}  # the median
    assert {r.fingers["thumb"].segments for r in results} == {results[0].fingers["thumb"].segments}


STROKE = [(9, 0, 30), (5, 30, 60), (9, 60, 100)]
STILL = [(9, 0, 100)]
OTHER = [(9, 0, 30), (7, 30, 60), (9, 60, 100)]


@pytest.mark.parametrize(
    ("thumbs", "paper", "robust"),
    [
        ([STROKE, STROKE, STILL, STILL, STILL], (9,), (9, 5, 9)),  # two of five moved, the same way
        ([STROKE, STILL, STILL, STILL, STILL], (9,), (9,)),  # one odd trial: a still finger stays idle
        ([STROKE, OTHER, STILL, STILL, STILL], (9,), (9,)),  # disagree
        ([STROKE, STROKE, *[STILL] * 8], (9,), (9,)),  # two of ten: under a third
        ([STROKE] * 3 + [STILL] * 7, (9,), (9,)),  # three of ten: under a third still
        ([STROKE] * 3 + [STILL] * 6, (9,), (9, 5, 9)),  # three of nine
        ([STROKE, STROKE, OTHER, OTHER, STILL, STILL], (9,), (9,)),  # the movers split: no majority of them
    ],
)
def test_robust_idle_abstains_where_enough_trials_agree_on_a_motion(thumbs, paper, robust) -> None:
    """A robust gist's idle says only that nothing moved above the noise floor, which a slow stroke
    on a coarse glove gives too: its trials that read idle abstain. The paper's consensus is a
    majority of all trials."""
    assert consensus([trial(f"t{k}", t) for k, t in enumerate(thumbs)]).fingers["thumb"].motions == paper
    result = consensus([trial(f"t{k}", t, "robust") for k, t in enumerate(thumbs)])
    assert result.fingers["thumb"].motions == robust
    assert result.consensus.method == "medoid-lcs-majority, idle abstains"
    if robust != (9,):
        assert result.fingers["thumb"].segments[1] == Segment(5, 30, 60)  # the median timing of its trials
        strokes = sum(t is STROKE for t in thumbs)  # the idle pieces keep the support of the idle span
        assert result.consensus.fingers["thumb"].support == (len(thumbs), strokes, len(thumbs))


def test_abstaining_motions_sit_inside_the_consensus_idle_and_skip_matched_segments() -> None:
    """A trial whose kept stroke runs late is matched to the consensus stroke and does not vote
    again inside the idle after it; two trials agreeing on a later motion add it after the stroke."""
    late = [(9, 0, 50), (5, 50, 90), (9, 90, 100)]  # its midpoint in the consensus idle after 5
    second = [(9, 0, 30), (5, 30, 60), (9, 60, 70), (1, 70, 85), (9, 85, 100)]
    robust = [trial("a", STROKE, "robust"), trial("b", late, "robust"), trial("c", late, "robust"),
              trial("d", second, "robust"), trial("e", second, "robust")]  # fmt: skip
    assert consensus(robust).fingers["thumb"].motions == (9, 5, 9, 1, 9)
    paper = [trial(g.source or "", list(g.fingers["thumb"].segments)) for g in robust]
    assert consensus(paper).fingers["thumb"].motions == (9, 5, 9)


def test_a_motion_found_in_an_idle_span_joins_an_equal_neighbour() -> None:
    """A motion found across a whole idle span met the equal motion after it: the consensus kept
    two 2s side by side, and its support listed one segment more than the gist had (a fuzz case)."""
    thumbs = [
        [(2, 0, 1000)],
        [(2, 0, 30), (9, 30, 152), (5, 152, 212), (9, 212, 879), (2, 879, 1000)],
        [(9, 0, 149), (3, 149, 248), (7, 248, 302), (3, 302, 505), (9, 505, 1000)],
        [(6, 0, 56), (5, 56, 167), (9, 167, 278), (2, 278, 556), (9, 556, 722), (2, 722, 889),
         (1, 889, 1000)],
        [(3, 0, 443), (5, 443, 614), (2, 614, 644), (9, 644, 689), (1, 689, 909), (2, 909, 1000)],
    ]  # fmt: skip
    result = consensus([trial(f"t{k}", t, "robust") for k, t in enumerate(thumbs)])
    thumb, info = result.fingers["thumb"], result.consensus.fingers["thumb"]
    assert thumb.motions == (5, 2)
    assert len(info.support) == len(thumb.segments)


def test_motions_found_in_very_short_trials_still_get_a_frame_each() -> None:
    """Idle abstaining found 9 5 9 in trials of one and two frames, more segments than any trial
    has, and the consensus failed on 'bad segment [9, 0, 0]' (a review's fuzz case)."""
    thumbs = [[(9, 0, 1)], [(5, 0, 1), (9, 1, 2)], [(9, 0, 1), (5, 1, 2)]]
    assert consensus([trial(f"t{k}", t) for k, t in enumerate(thumbs)]).fingers["thumb"].motions == (9,)
    result = consensus([trial(f"t{k}", t, "robust") for k, t in enumerate(thumbs)])
    assert result.fingers["thumb"].segments == (Segment(9, 0, 1), Segment(5, 1, 2), Segment(9, 2, 3))
    assert all(finger.segments[-1].end == 3 for finger in result.fingers.values())
