"""Consensus over trials (paper Sec. 5: "find the popular action gist"), for gists of either preset.

Named `combine`, not `consensus`, so that `gist_sim.gist.consensus` stays the function.
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import pairwise
from typing import NamedTuple

import numpy as np

from gist_sim.errors import GistSimError
from gist_sim.gist.paper import IDLE
from gist_sim.gist.schema import ActionGist, ConsensusInfo, FingerConsensus, FingerGist, Segment

#: `ConsensusInfo.method` of a consensus of robust gists, where idle abstains.
ABSTAINING_METHOD = "medoid-lcs-majority, idle abstains"


class _Span(NamedTuple):
    """A segment of a simplified trial, in relative time (fractions of the trial length)."""

    motion: int
    start: float
    end: float


def simplify(segments: Sequence[Segment], n_frames: int, min_fraction: float) -> list[_Span]:
    """Drop segments shorter than `min_fraction` of the trial, merge equal neighbours.

    If every segment is that short, the longest one is kept.
    """
    kept = [s for s in segments if s.end - s.start >= min_fraction * n_frames]
    if not kept:
        kept = [max(segments, key=lambda s: s.end - s.start)]
    spans: list[_Span] = []
    for s in kept:
        if spans and spans[-1].motion == s.motion:
            spans[-1] = spans[-1]._replace(end=s.end / n_frames)
        else:
            spans.append(_Span(s.motion, s.start / n_frames, s.end / n_frames))
    return spans


def edit_distance(a: Sequence[int], b: Sequence[int]) -> int:
    """Levenshtein distance between two motion sequences."""
    row = list(range(len(b) + 1))
    for i, x in enumerate(a, 1):
        previous, row[0] = row[0], i
        for j, y in enumerate(b, 1):
            previous, row[j] = row[j], min(row[j] + 1, row[j - 1] + 1, previous + (x != y))
    return row[-1]


def lcs_pairs(a: Sequence[int], b: Sequence[int]) -> list[tuple[int, int]]:
    """Index pairs (i, j) of one longest common subsequence of a and b (deterministic)."""
    table = [[0] * (len(b) + 1) for _ in range(len(a) + 1)]
    for i in range(len(a) - 1, -1, -1):
        for j in range(len(b) - 1, -1, -1):
            table[i][j] = table[i + 1][j + 1] + 1 if a[i] == b[j] else max(table[i + 1][j], table[i][j + 1])
    pairs, i, j = [], 0, 0
    while i < len(a) and j < len(b):
        if a[i] == b[j]:
            pairs.append((i, j))
            i, j = i + 1, j + 1
        elif table[i + 1][j] >= table[i][j + 1]:
            i += 1
        else:
            j += 1
    return pairs


def _trial_names(gists: Sequence[ActionGist]) -> tuple[str, ...]:
    """Each trial's source (or 'trial k'), made unique by a ' #k' suffix where repeated."""
    names = [g.source or f"trial {k + 1}" for k, g in enumerate(gists)]
    return tuple(f"{name} #{k + 1}" if names.count(name) > 1 else name for k, name in enumerate(names))


#: Consensus segments with their support (trials containing them).
_Supported = list[tuple[_Span, int]]


def _majority(trials: list[list[_Span]], fallback: bool) -> tuple[_Supported, set[tuple[int, int]]]:
    """The medoid-LCS-majority of simplified trials: the medoid's motions that a strict majority
    of trials contain (all of them when none does and `fallback`), as (median span, support) with
    equal neighbours merged, and the (trial, span) indices matched to a kept one."""
    sequences = [tuple(s.motion for s in spans) for spans in trials]
    n = len(trials)
    totals = [sum(edit_distance(a, b) for b in sequences) for a in sequences]
    medoid = totals.index(min(totals))
    matches: list[list[tuple[int, int]]] = [[] for _ in trials[medoid]]
    for k, sequence in enumerate(sequences):
        for i, j in lcs_pairs(sequences[medoid], sequence):
            matches[i].append((k, j))
    keep = [i for i, m in enumerate(matches) if 2 * len(m) > n]
    if not keep and fallback:
        keep = list(range(len(matches)))
    merged: _Supported = []
    for i in keep:
        spans = [trials[k][j] for k, j in matches[i]]
        span = _Span(
            trials[medoid][i].motion,
            float(np.median([s.start for s in spans])),
            float(np.median([s.end for s in spans])),
        )
        _append(merged, span, len(spans))
    return merged, {pair for i in keep for pair in matches[i]}


def _append(supported: _Supported, span: _Span, support: int) -> None:
    """Append a segment, joining an equal neighbour (the joined support is the smaller)."""
    if supported and supported[-1][0].motion == span.motion:
        last, before = supported[-1]
        supported[-1] = (last._replace(end=span.end), min(before, support))
    else:
        supported.append((span, support))


def _abstaining(trials: list[list[_Span]], merged: _Supported, used: set[tuple[int, int]]) -> _Supported:
    """Idle as abstention: inside each consensus idle span, the motions that the trials moving
    there agree on (a strict majority of them, and at least `abstaining_support` trials), from
    the trials' kinetic segments that the consensus did not already match."""
    need = abstaining_support(len(trials))
    out: _Supported = []
    for span, support in merged:
        found: _Supported = []
        if span.motion == IDLE:
            voters = []
            for k, spans in enumerate(trials):
                inside = [s for j, s in enumerate(spans) if s.motion != IDLE and (k, j) not in used
                          and span.start <= (s.start + s.end) / 2 < span.end]  # fmt: skip
                if inside:
                    voters.append(inside)
            if len(voters) >= need:
                found = [(s, n) for s, n in _majority(voters, fallback=False)[0] if n >= need]
        if not found:
            _append(out, span, support)  # it may follow an equal motion found in the idle before it
            continue
        pieces = [(_Span(IDLE, span.start, found[0][0].start), support), *found,
                  (_Span(IDLE, found[-1][0].end, span.end), support)]  # fmt: skip
        for piece, n in pieces:
            if piece.motion != IDLE or piece.end > piece.start:
                _append(out, piece, n)
    return out


def abstaining_support(n_trials: int) -> int:
    """Trials that must show a motion where the consensus is idle (robust gists): two, and a
    third of the trials."""
    return max(2, -(-n_trials // 3))


def _consensus_segments(trials: list[list[_Span]], idle_abstains: bool) -> _Supported:
    """The medoid-LCS-majority consensus of one finger's simplified trials (`idle_abstains`:
    then with `_abstaining`), in relative time."""
    merged, used = _majority(trials, fallback=True)
    return _abstaining(trials, merged, used) if idle_abstains else merged


def _finger_consensus(
    trials: list[list[_Span]], merged: _Supported, names: tuple[str, ...], n_frames: int
) -> tuple[FingerGist, FingerConsensus]:
    """One finger's consensus segments in frames (at least one each) and how its trials agree."""
    sequences = [tuple(s.motion for s in spans) for spans in trials]
    motions = tuple(span.motion for span, _ in merged)
    cuts = [0.0] + [(a.end + b.start) / 2 for (a, _), (b, _) in pairwise(merged)] + [1.0]
    frames = np.round(np.maximum.accumulate(cuts) * n_frames).astype(int)
    for k in range(1, len(frames) - 1):  # every segment keeps at least one frame
        frames[k] = min(max(frames[k], frames[k - 1] + 1), n_frames - (len(frames) - 1 - k))
    frames[-1] = n_frames
    finger = FingerGist.from_segments(
        [(m, int(a), int(b)) for m, a, b in zip(motions, frames[:-1], frames[1:], strict=True)]
    )
    agree = [sequence == motions for sequence in sequences]
    info = FingerConsensus(
        agreement=sum(agree) / len(trials),
        disagreeing=tuple(name for name, ok in zip(names, agree, strict=True) if not ok),
        support=tuple(support for _, support in merged),
        distances=tuple(edit_distance(sequence, motions) for sequence in sequences),
    )
    return finger, info


def consensus(gists: Sequence[ActionGist], min_fraction: float = 0.02) -> ActionGist:
    """The "popular" gist of several trials of one task (paper Sec. 5), per finger:

    1. simplify each trial: drop segments shorter than `min_fraction` of its length, merge
       equal neighbours, express times as fractions of the trial;
    2. take the medoid trial (least total edit distance between motion sequences, the
       earliest on a tie) and align every trial to it by a longest common subsequence;
    3. keep the medoid's motions that a strict majority of trials contain (all of the
       medoid's if none reaches a majority), merging equal neighbours;
    4. timing: the median relative start and end of the matched segments; boundaries halfway
       between neighbours, scaled to the median trial length.

    Robust gists (a departure from the paper): their idle says only that no channel moved above
    the noise floor, which a slow stroke on a coarse glove also gives. So idle abstains: inside
    each consensus idle span, the motions on which the trials that moved there agree by a strict
    majority are kept when at least `abstaining_support` trials (two, and a third of them) show
    them (`_abstaining`). A still finger, idle in all but an odd trial, stays idle.

    The result records per finger the agreement (trials whose simplified sequence equals the
    consensus), the disagreeing trials, each segment's support and each trial's edit distance.
    It keeps the trials' preset and parameters; its segments are new, so it has no robust extras.
    """
    if not gists:
        raise GistSimError("consensus needs at least one gist")
    if not 0 < min_fraction < 1:
        raise GistSimError(f"min_fraction must lie in (0, 1), got {min_fraction}")
    names = _trial_names(gists)
    first = gists[0]
    for name, g in zip(names, gists, strict=True):
        if g.preset != first.preset:
            raise GistSimError(
                f"{name} was extracted with preset {g.preset!r}, {names[0]} with {first.preset!r}: "
                "extract all trials with the same preset"
            )
        if g.params != first.params:
            raise GistSimError(
                f"{name} was extracted with {g.params}, {names[0]} with {first.params}: "
                "extract all trials with the same parameters"
            )
        if not np.isclose(g.rate_hz, first.rate_hz, rtol=1e-9):
            raise GistSimError(
                f"{name} is at {g.rate_hz} Hz, {names[0]} at {first.rate_hz} Hz: "
                "the trials must share one frame rate"
            )
        if set(g.fingers) != set(first.fingers):
            raise GistSimError(f"{name} and {names[0]} have different fingers")
        if g.n_frames == 0:
            raise GistSimError(f"{name} has no frames")
    simplified = {
        f: [simplify(g.fingers[f].segments, g.n_frames, min_fraction) for g in gists] for f in first.fingers
    }
    idle_abstains = first.preset == "robust"
    merged = {f: _consensus_segments(trials, idle_abstains) for f, trials in simplified.items()}
    # one length for every finger, long enough for a frame per consensus segment (very short trials;
    # idle abstaining can find more segments than any trial has)
    most = max(len(spans) for spans in [*merged.values(), *(s for t in simplified.values() for s in t)])
    n_frames = max(int(np.round(np.median([g.n_frames for g in gists]))), most)
    fingers: dict[str, FingerGist] = {}
    infos: dict[str, FingerConsensus] = {}
    for finger, trials in simplified.items():
        fingers[finger], infos[finger] = _finger_consensus(trials, merged[finger], names, n_frames)
    method = ABSTAINING_METHOD if idle_abstains else ConsensusInfo.method
    info = ConsensusInfo(trials=names, fingers=infos, min_fraction=min_fraction, method=method)
    rate_hz = float(np.median([g.rate_hz for g in gists]))  # not the first's: the same for any order
    return ActionGist(fingers, first.params, rate_hz, None, info, first.preset)
