"""Segments of the robust labelling: quadrants on determined axes, evidence margins, confidence.

Items 5 and 6 of the design in `gist_sim.gist.robust`: `finger_result` turns a finger's MAP node
labels into frame labels and `RobustSegment`s, each kinetic segment's quadrant following the
net tracked displacement of v3 and v4 (an axis that moved by less than its floor is
undetermined, and the label takes the tie rule on it), each segment's margin over the best
label that differs in idle or direction, and the finger's confidence (`finger_confidence`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from gist_sim.gist.evidence import N_LABELS
from gist_sim.gist.paper import IDLE

#: Quadrant signs (v3, v4) of the kinetic motions 1-4 (5-8 repeat them): +1 means >= 0, -1 <= 0.
QUADRANT_SIGNS: tuple[tuple[int, int], ...] = ((1, 1), (-1, 1), (-1, -1), (1, -1))


class RobustSegment(NamedTuple):
    """A maximal run of one motion over frames [start, end), with what it determines.

    `axes_determined` is (v3, v4): whether the tracked value of that axis moved net by at
    least one floor in the segment (always (False, False) for idle); `margin` is the
    segment's evidence margin over the runner-up (see the module docstring).
    """

    motion: int
    start: int
    end: int
    axes_determined: tuple[bool, bool]
    margin: float


class RobustFingerResult(NamedTuple):
    """One finger's robust labels (N,) in 1..9, its segments, confidence and noise floors (4,)."""

    labels: np.ndarray
    segments: tuple[RobustSegment, ...]
    confidence: float
    noise_floor: np.ndarray


def _canonical(motion: int, determined: tuple[bool, bool], signs: tuple[int, int] | None = None) -> int:
    """The smallest kinetic motion of `motion`'s direction whose quadrant has, on each determined
    axis, the given sign (default: the sign of `motion`'s own quadrant)."""
    base = (motion - 1) // 4 * 4
    wanted = QUADRANT_SIGNS[(motion - 1) % 4] if signs is None else signs
    for q, candidate in enumerate(QUADRANT_SIGNS):
        if all(not d or c == w for d, c, w in zip(determined, candidate, wanted, strict=True)):
            return base + q + 1
    return motion


def _rivals(motion: int) -> np.ndarray:
    """Mask (9,) of the labels that differ from `motion` in idle or direction (open / close)."""
    if motion == IDLE:
        return np.arange(N_LABELS) != IDLE - 1
    closing = motion > 4
    return np.array([j == IDLE or (4 < j < IDLE) != closing for j in range(1, N_LABELS + 1)])


def finger_confidence(motions: Sequence[int], lengths: Sequence[int], margins: Sequence[float]) -> float:
    """The margin of the longest kinetic segment (the first of equals), NaN if every one is idle."""
    kinetic_lengths = np.where(np.asarray(motions) != IDLE, np.asarray(lengths), -1)
    if kinetic_lengths.size == 0 or kinetic_lengths.max() < 0:
        return float("nan")
    return float(np.asarray(margins)[np.argmax(kinetic_lengths)])


_FLAGS = ((False, False), (False, True), (True, False), (True, True))  # index 2 * v3 + v4
_SIGNS = ((-1, -1), (-1, 1), (1, -1), (1, 1))  # index 2 * (v3 net >= 0) + (v4 net >= 0)
#: [motion, flags, signs] -> the segment's motion: its direction, the net signs on determined
#: axes, the tie rule on the others (row 0 unused).
_SEGMENT_MOTION = np.array(
    [[[0] * 4] * 4]
    + [[[_canonical(m, f, g) if m != IDLE else IDLE for g in _SIGNS] for f in _FLAGS] for m in range(1, 10)]
)
#: [motion] -> the mask of its rivals (row 0 unused).
_RIVALS = np.array([[False] * N_LABELS] + [_rivals(m) for m in range(1, 10)])
#: [motion] -> the mask of the labels of its direction: itself when idle, else the four quadrants
#: of its open / close (row 0 unused); the margin's own evidence is the best of them.
_DIRECTION = ~_RIVALS
_DIRECTION[0] = False


def _node_segments(labels: np.ndarray, axes: np.ndarray, floor: np.ndarray) -> tuple[np.ndarray, ...]:
    """Runs of node labels (1-based): motions, starts, ends, the index 2 * v3 + v4 of the
    determined flags and the index 2 * (v3 >= 0) + (v4 >= 0) of the net displacement signs,
    from the (2, M) tracked differences of v3 and v4."""
    starts = np.flatnonzero(np.concatenate(([True], labels[1:] != labels[:-1])))
    ends = np.append(starts[1:], labels.size)
    motions = labels[starts]
    net = np.add.reduceat(axes, starts, axis=1)
    determined = (net != 0) & (np.abs(net) >= floor[2:, None]) & (motions != IDLE)
    positive = net >= 0
    return motions, starts, ends, 2 * determined[0] + determined[1], 2 * positive[0] + positive[1]


def finger_result(
    node_labels: np.ndarray, diffs: np.ndarray, evidence: np.ndarray, floor: np.ndarray
) -> RobustFingerResult:
    """Frame labels, segments, axes and margins of one finger from its MAP node labels (M,) in 1..9.

    `diffs` (4, M) are the tracked differences, `evidence` (9, M) the spread evidence. Each
    kinetic segment's quadrant follows its net displacement (module docstring, item 5).
    """
    if node_labels.size == 0:
        only = RobustSegment(IDLE, 0, 1, (False, False), 1.0)
        return RobustFingerResult(np.array([IDLE]), (only,), float("nan"), floor)
    nodes = node_labels
    axes = np.ascontiguousarray(diffs[2:])  # contiguous rows sum faster, in the same order
    while True:  # merging equal neighbours can determine an axis: relabel until stable
        motions, starts, ends, flags, signs = _node_segments(nodes, axes, floor)
        relabelled = _SEGMENT_MOTION[motions, flags, signs]
        if np.array_equal(relabelled, motions):
            break
        nodes = np.repeat(relabelled, ends - starts)
    totals = np.empty((N_LABELS, starts.size))
    for row, total in zip(evidence, totals, strict=True):  # row by row: faster, the same sums
        np.add.reduceat(row, starts, dtype=np.float64, out=total)
    # the quadrant is no part of the margin (its doubt is axes_determined's): the segment's own
    # evidence is its direction's best quadrant, not the one the net displacement chose after
    own = np.where(_DIRECTION[motions].T, totals, -np.inf).max(axis=0)
    rival = np.where(_RIVALS[motions].T, totals, -np.inf).max(axis=0)
    margins = np.where(own > 0, (own - rival) / np.where(own > 0, own, 1.0), 0.0)
    first_frames = np.where(starts == 0, 0, starts + 1)
    confidence = finger_confidence(motions, ends + 1 - first_frames, margins)
    frame_starts, frame_ends = first_frames.tolist(), (ends + 1).tolist()
    determined = map(_FLAGS.__getitem__, flags.tolist())
    rows = zip(motions.tolist(), frame_starts, frame_ends, determined, margins.tolist(), strict=True)
    segments = tuple(map(RobustSegment._make, rows))
    labels = np.concatenate((nodes[:1], nodes)).astype(np.int64, copy=False)
    return RobustFingerResult(labels, segments, confidence, floor)
