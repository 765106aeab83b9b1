"""Consensus over trials (paper Sec. 5: "find the popular action gist"), for gists of either preset.

Named `combine`, not `consensus`, so that `gist_sim.gist.consensus` stays the function.
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import pairwise
from typing import NamedTuple

import numpy as np

from gist_sim.errors import GistSimError
from gist_sim.gist.schema import ActionGist, ConsensusInfo, FingerConsensus, FingerGist, Segment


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


def _finger_consensus(
    trials: list[list[_Span]], names: tuple[str, ...], n_frames: int
) -> tuple[FingerGist, FingerConsensus]:
    """The medoid-LCS-majority consensus of one finger's simplified trials."""
    sequences = [tuple(s.motion for s in spans) for spans in trials]
    n = len(trials)
    totals = [sum(edit_distance(a, b) for b in sequences) for a in sequences]
    medoid = totals.index(min(totals))
    matches: list[list[_Span]] = [[] for _ in trials[medoid]]
    for spans, sequence in zip(trials, sequences, strict=True):
        for i, j in lcs_pairs(sequences[medoid], sequence):
            matches[i].append(spans[j])
    keep = [i for i, m in enumerate(matches) if 2 * len(m) > n] or list(range(len(matches)))
    merged: list[tuple[_Span, int]] = []  # (median span, support)
    for i in keep:
        span = _Span(
            trials[medoid][i].motion,
            float(np.median([s.start for s in matches[i]])),
            float(np.median([s.end for s in matches[i]])),
        )
        if merged and merged[-1][0].motion == span.motion:
            last, support = merged[-1]
            merged[-1] = (last._replace(end=span.end), min(support, len(matches[i])))
        else:
            merged.append((span, len(matches[i])))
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
        agreement=sum(agree) / n,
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
    # one length for every finger, long enough for a frame per consensus segment (very short trials)
    most = max(len(spans) for trials in simplified.values() for spans in trials)
    n_frames = max(int(np.round(np.median([g.n_frames for g in gists]))), most)
    fingers: dict[str, FingerGist] = {}
    infos: dict[str, FingerConsensus] = {}
    for finger, trials in simplified.items():
        fingers[finger], infos[finger] = _finger_consensus(trials, names, n_frames)
    info = ConsensusInfo(trials=names, fingers=infos, min_fraction=min_fraction)
    rate_hz = float(np.median([g.rate_hz for g in gists]))  # not the first's: the same for any order
    return ActionGist(fingers, first.params, rate_hz, None, info, first.preset)
