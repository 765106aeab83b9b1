"""Metrics on label sequences: frame accuracy, the segmental edit score, F1@k and boundary
precision/recall (MS-TCN's conventions; see the package docstring), and the kinds of wrong frames."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gist_sim.demo import IDLE
from gist_sim.gist import Segment, runs

BOUNDARY_MARGIN = 10
F1_OVERLAPS: tuple[float, ...] = (0.10, 0.25, 0.50)


def segments(labels: np.ndarray) -> list[Segment]:
    """Maximal runs (label, start, end)."""
    return runs(np.asarray(labels))


def frame_accuracy(predicted: np.ndarray, truth: np.ndarray) -> float:
    """Fraction of frames whose label is right."""
    return float(np.mean(np.asarray(predicted) == np.asarray(truth)))


def levenshtein(a: Sequence[int], b: Sequence[int]) -> int:
    """Edit distance between two label sequences (insert, delete, substitute: cost 1)."""
    previous = list(range(len(b) + 1))
    for i, x in enumerate(a, 1):
        current = [i]
        for j, y in enumerate(b, 1):
            current.append(min(previous[j] + 1, current[j - 1] + 1, previous[j - 1] + (x != y)))
        previous = current
    return previous[-1]


def edit_score(predicted: np.ndarray, truth: np.ndarray) -> float:
    """MS-TCN's segmental edit score in 0..100: 100 x (1 - edit distance / longer length)."""
    p = [s[0] for s in segments(predicted)]
    t = [s[0] for s in segments(truth)]
    longest = max(len(p), len(t))
    return 100.0 if longest == 0 else 100.0 * (1.0 - levenshtein(p, t) / longest)


@dataclass(frozen=True)
class Counts:
    """True positives, false positives and misses, to be summed over trials."""

    tp: int = 0
    fp: int = 0
    fn: int = 0

    def __add__(self, other: Counts) -> Counts:
        return Counts(self.tp + other.tp, self.fp + other.fp, self.fn + other.fn)

    @property
    def precision(self) -> float:
        return self.tp / (self.tp + self.fp) if self.tp + self.fp else 0.0

    @property
    def recall(self) -> float:
        return self.tp / (self.tp + self.fn) if self.tp + self.fn else 0.0

    @property
    def f1(self) -> float:
        p, r = self.precision, self.recall
        return 2 * p * r / (p + r) if p + r else 0.0


def overlap_counts(predicted: np.ndarray, truth: np.ndarray, overlap: float) -> Counts:
    """MS-TCN's F1@k counting: each predicted segment takes the truth segment of the same label
    with the highest IoU; a hit when IoU >= `overlap` and that truth segment is still free."""
    pred, true = segments(predicted), segments(truth)
    used = [False] * len(true)
    tp = fp = 0
    for label, start, end in pred:
        best, best_iou = -1, 0.0
        for k, (t_label, t_start, t_end) in enumerate(true):
            if t_label != label:
                continue
            inter = min(end, t_end) - max(start, t_start)
            if inter <= 0:
                continue
            iou = inter / (max(end, t_end) - min(start, t_start))
            if iou > best_iou:
                best, best_iou = k, iou
        if best >= 0 and best_iou >= overlap and not used[best]:
            used[best] = True
            tp += 1
        else:
            fp += 1
    return Counts(tp, fp, len(true) - sum(used))


def boundaries(labels: np.ndarray) -> np.ndarray:
    """Frames where the label changes (the first frame of every segment but the first)."""
    return np.flatnonzero(np.diff(np.asarray(labels))) + 1


def boundary_counts(predicted: np.ndarray, truth: np.ndarray, margin: int = BOUNDARY_MARGIN) -> Counts:
    """Predicted boundaries within `margin` frames of a still unmatched true one (closest first)."""
    pred, true = boundaries(predicted), boundaries(truth)
    used = np.zeros(len(true), dtype=bool)
    tp = 0
    for b in pred:
        if len(true) == 0:
            break
        distance = np.where(used, np.iinfo(np.int64).max, np.abs(true - b))
        k = int(np.argmin(distance))
        if not used[k] and distance[k] <= margin:
            used[k] = True
            tp += 1
    return Counts(tp, len(pred) - tp, len(true) - tp)


#: Kinds of wrong frames: motion where the truth is idle, idle where it moves, the wrong
#: open/close direction, the right direction in the wrong (v3, v4) quadrant.
ERROR_KINDS: tuple[str, ...] = ("false_motion", "missed_motion", "wrong_direction", "wrong_quadrant")


def error_counts(predicted: np.ndarray, truth: np.ndarray) -> dict[str, int]:
    """How many frames are wrong in each of the `ERROR_KINDS` (they partition the wrong frames)."""
    predicted, truth = np.asarray(predicted), np.asarray(truth)
    wrong = predicted != truth
    moving, still = truth != IDLE, predicted == IDLE
    same_direction = (predicted - 1) // 4 == (truth - 1) // 4
    kinds = (
        wrong & ~moving,
        wrong & moving & still,
        wrong & moving & ~still & ~same_direction,
        wrong & moving & ~still & same_direction,
    )
    return {kind: int(np.sum(mask)) for kind, mask in zip(ERROR_KINDS, kinds, strict=True)}
