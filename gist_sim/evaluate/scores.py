"""The scores of one method: `Scores` accumulates finger-trials, `MethodScores` keeps them per finger."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gist_sim.demo import FINGERS, IDLE
from gist_sim.evaluate.metrics import (
    ERROR_KINDS,
    F1_OVERLAPS,
    Counts,
    boundary_counts,
    edit_score,
    error_counts,
    overlap_counts,
    segments,
)


@dataclass
class Scores:
    """Accumulated scores of one method on one finger (or all fingers)."""

    correct: int = 0
    frames: int = 0
    edits: list[float] = field(default_factory=list)
    overlaps: dict[float, Counts] = field(default_factory=lambda: {k: Counts() for k in F1_OVERLAPS})
    boundary: Counts = field(default_factory=Counts)
    n_segments: int = 0
    n_true_segments: int = 0
    idle_correct: int = 0
    idle_frames: int = 0
    still_idle: list[float] = field(default_factory=list)
    confidences: list[float] = field(default_factory=list)
    errors: dict[str, int] = field(default_factory=lambda: dict.fromkeys(ERROR_KINDS, 0))

    def add(
        self,
        predicted: np.ndarray,
        truth: np.ndarray,
        twist: tuple[int, int] | None = None,
        confidence: float | None = None,
    ) -> None:
        """Score one finger-trial; `twist` (its twist frames) scores a finger the truth holds
        still through the twist, `confidence` is the method's own (NaN: never moves)."""
        resting = truth == IDLE
        self.idle_correct += int(np.sum(predicted[resting] == IDLE))
        self.idle_frames += int(np.sum(resting))
        if twist is not None and np.all(resting[twist[0] : twist[1]]):
            self.still_idle.append(float(np.mean(predicted[twist[0] : twist[1]] == IDLE)))
        if confidence is not None and np.isfinite(confidence):
            self.confidences.append(float(confidence))
        for kind, n in error_counts(predicted, truth).items():
            self.errors[kind] += n
        self.correct += int(np.sum(predicted == truth))
        self.frames += len(truth)
        self.edits.append(edit_score(predicted, truth))
        for k in F1_OVERLAPS:
            self.overlaps[k] = self.overlaps[k] + overlap_counts(predicted, truth, k)
        self.boundary = self.boundary + boundary_counts(predicted, truth)
        self.n_segments += len(segments(predicted))
        self.n_true_segments += len(segments(truth))

    def merge(self, other: Scores) -> None:
        self.correct += other.correct
        self.frames += other.frames
        self.edits += other.edits
        for k in F1_OVERLAPS:
            self.overlaps[k] = self.overlaps[k] + other.overlaps[k]
        self.boundary = self.boundary + other.boundary
        self.n_segments += other.n_segments
        self.n_true_segments += other.n_true_segments
        self.idle_correct += other.idle_correct
        self.idle_frames += other.idle_frames
        self.still_idle += other.still_idle
        self.confidences += other.confidences
        for kind, n in other.errors.items():
            self.errors[kind] += n

    def summary(self) -> dict[str, float]:
        """Accuracy and scores in percent; segments per truth segment (1 = as concise as the truth)
        and per finger-trial; `rest_pause_idle`: % of the truth's idle frames labelled idle (NaN
        without any);
        `still_finger_idle` (mean) and `_min` (worst finger-trial): % of the twist labelled idle
        on fingers the truth holds still through it (NaN without any); `confidence`: the mean
        of the method's per-finger confidences (NaN if it reports none)."""
        out = {
            "accuracy": 100.0 * self.correct / max(self.frames, 1),
            "edit": float(np.mean(self.edits)) if self.edits else 0.0,
        }
        for k in F1_OVERLAPS:
            out[f"f1@{int(round(k * 100))}"] = 100.0 * self.overlaps[k].f1
        out["boundary_precision"] = 100.0 * self.boundary.precision
        out["boundary_recall"] = 100.0 * self.boundary.recall
        out["segments_per_truth_segment"] = self.n_segments / max(self.n_true_segments, 1)
        trials = max(len(self.edits), 1)
        out["segments_per_finger_trial"] = self.n_segments / trials
        out["true_segments_per_finger_trial"] = self.n_true_segments / trials
        idle = self.idle_frames
        out["rest_pause_idle"] = 100.0 * self.idle_correct / idle if idle else float("nan")
        still = np.array(self.still_idle)
        out["still_finger_idle"] = 100.0 * float(still.mean()) if still.size else float("nan")
        out["still_finger_idle_min"] = 100.0 * float(still.min()) if still.size else float("nan")
        out["still_finger_trials"] = float(still.size)
        out["confidence"] = float(np.mean(self.confidences)) if self.confidences else float("nan")
        for kind, n in self.errors.items():
            out[f"error_{kind}"] = 100.0 * n / max(self.frames, 1)
        return out


@dataclass
class MethodScores:
    """One method's scores per finger and over all fingers."""

    fingers: dict[str, Scores] = field(default_factory=lambda: {f: Scores() for f in FINGERS})

    def overall(self) -> Scores:
        total = Scores()
        for s in self.fingers.values():
            total.merge(s)
        return total

    def to_json(self) -> dict:
        return {
            "overall": self.overall().summary(),
            "fingers": {f: s.summary() for f, s in self.fingers.items()},
        }
