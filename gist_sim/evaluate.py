"""How well is the gist extracted? The GMRF extractor and baselines against the demonstrator's truth.

Metrics follow the action-segmentation literature (MS-TCN's evaluation, Farha & Gall 2019):
frame accuracy; the segmental edit score, 100 x (1 - Levenshtein distance between the segment
label sequences / the longer one's length); F1@k, where a predicted segment is a true
positive when its IoU with a not yet matched truth segment of the same label reaches k, with
true/false positives and misses summed over trials before F1 is formed; and boundary
precision/recall, a predicted label change counting when it lies within `BOUNDARY_MARGIN`
frames of a not yet matched true one. Idle (9) is a class like any other.

Gist fidelity (`Scores.summary`, `twist_fidelity`): the share of the truth's idle frames
(rests and pauses) labelled idle; on fingers the truth holds still through the twist (the
little finger when it does not drift, the variants' still fingers), the share of the twist
labelled idle, mean and worst finger-trial; the kinds of wrong frames (`ERROR_KINDS`);
segments per finger-trial against the truth's; the method's mean per-finger confidence; and
per group of trials with one demonstrated gist (`consensus_group`) each finger's consensus
twist motions against the demonstrated ones. `flicker_evaluation` re-senses the trials at
several rest-flicker rates (`demo.SensorModel.flicker_per_s`).

Methods, all on a finger's (N, 4) v1..v4 values through the default channel map:
the paper's GMRF extractor (`gist.extract_finger`) at sigma 5, 10, 20; the robust labeller
(`robust_method`: `gist.extract(preset='robust')` on the whole recording); the per-node sign
classification without smoothing; a moving average of the differences (2 x 5 + 1 frames,
the GMRF's sigma-5 scale) before the same classification; and change-point segmentation
(ruptures PELT, l2 cost on the moving-averaged, standardised differences, BIC-style penalty
d log n) with each segment labelled idle when more than 90% of its nodes are still (the
paper's idle threshold) and otherwise by the majority of its nodes' kinetic labels.
"""

from __future__ import annotations

import json
import warnings
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy.ndimage import uniform_filter1d

from gist_sim import demo, gist, glove
from gist_sim.demo import FINGERS, IDLE, TWIST_GIST, Demonstration, SensorModel, kinetic_motions
from gist_sim.errors import GistSimError
from gist_sim.files import write_atomically, write_text
from gist_sim.glove import GloveRecording

BOUNDARY_MARGIN = 10
F1_OVERLAPS: tuple[float, ...] = (0.10, 0.25, 0.50)
SIGMAS: tuple[float, ...] = (5.0, 10.0, 20.0)

# ---------------------------------------------------------------------------------------------
# Metrics on label sequences


def segments(labels: np.ndarray) -> list[tuple[int, int, int]]:
    """Maximal runs (label, start, end)."""
    return demo.segments_of(labels)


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
        and per finger-trial; `rest_pause_idle`: % of the truth's idle frames labelled idle;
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
        out["rest_pause_idle"] = 100.0 * self.idle_correct / max(self.idle_frames, 1)
        still = np.array(self.still_idle)
        out["still_finger_idle"] = 100.0 * float(still.mean()) if still.size else float("nan")
        out["still_finger_idle_min"] = 100.0 * float(still.min()) if still.size else float("nan")
        out["still_finger_trials"] = float(still.size)
        out["confidence"] = float(np.mean(self.confidences)) if self.confidences else float("nan")
        for kind, n in self.errors.items():
            out[f"error_{kind}"] = 100.0 * n / max(self.frames, 1)
        return out


# ---------------------------------------------------------------------------------------------
# Methods


FingerLabeller = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Labelling:
    """A method's frame labels per finger and, if it has them, its per-finger confidences."""

    labels: dict[str, np.ndarray]
    confidence: dict[str, float] | None = None


RecordingLabeller = Callable[[GloveRecording], Labelling]


@dataclass(frozen=True)
class Method:
    """A way to label every frame of a recording: `label` one finger's (N, 4) v1..v4 values at a
    time (through the default channel map), or `recording` the whole recording at once."""

    name: str
    label: FingerLabeller | None
    description: str
    recording: RecordingLabeller | None = None

    def run(self, recording: GloveRecording) -> Labelling:
        if self.recording is not None:
            return self.recording(recording)
        if self.label is None:
            raise GistSimError(f"method {self.name!r} has no labeller")
        return Labelling({f: self.label(recording.finger_values(f, glove.CYBERGLOVE_MAP)) for f in FINGERS})


def _frames_from_nodes(nodes: np.ndarray) -> np.ndarray:
    """Node labels (N-1,) -> frame labels (N,): frame 0 takes node 1's label."""
    return np.concatenate([nodes[:1], nodes]).astype(np.int64)


def _signs_to_labels(diffs: np.ndarray) -> np.ndarray:
    """Per-node sign classification; nodes that move without opening/closing take the nearest label."""
    nodes = demo.classify_velocities(diffs)
    return _frames_from_nodes(gist.fill_from_nearest(nodes))


def per_frame_signs(values: np.ndarray) -> np.ndarray:
    """Baseline: every node labelled by the signs of its own differences, no smoothing."""
    return _signs_to_labels(np.diff(values, axis=0))


def moving_average(values: np.ndarray, width: int = 11) -> np.ndarray:
    """Baseline: the differences averaged over `width` nodes, then the per-node signs."""
    smoothed = uniform_filter1d(np.diff(values, axis=0), width, axis=0, mode="constant")
    smoothed[np.abs(smoothed) < 1e-12] = 0.0
    return _signs_to_labels(smoothed)


def change_points(values: np.ndarray, width: int = 11, threshold: float = 0.9) -> np.ndarray:
    """Baseline: PELT segments of the smoothed differences, each labelled by its nodes."""
    import ruptures

    diffs = np.diff(values, axis=0)
    if not np.any(diffs):
        return np.full(len(values), IDLE, dtype=np.int64)
    smoothed = uniform_filter1d(diffs, width, axis=0, mode="constant")
    scale = smoothed.std(axis=0)
    scale[scale == 0] = 1.0
    signal = smoothed / scale
    penalty = signal.shape[1] * np.log(len(signal))
    ends = ruptures.Pelt(model="l2", min_size=5, jump=2).fit(signal).predict(pen=penalty)
    node_labels = demo.classify_velocities(diffs)
    nodes = np.empty(len(diffs), dtype=np.int64)
    start = 0
    for end in ends:
        part = node_labels[start:end]
        kinetic = part[(part >= 1) & (part <= 8)]
        if np.mean(part == IDLE) > threshold or len(kinetic) == 0:
            nodes[start:end] = IDLE
        else:
            nodes[start:end] = int(np.argmax(np.bincount(kinetic, minlength=9)))
        start = end
    return _frames_from_nodes(nodes)


def gmrf(sigma: float) -> Method:
    return Method(
        f"GMRF sigma={sigma:g}",
        lambda values: gist.extract_finger(values, sigma=sigma),
        "the paper's extractor (Eq. 1-3), default eps, threshold, window, deadband",
    )


BASELINES: tuple[Method, ...] = (
    Method("per-frame signs", per_frame_signs, "node signs, no smoothing"),
    Method("moving average", moving_average, "differences averaged over 11 nodes, then signs"),
    Method("PELT change points", change_points, "ruptures PELT (l2, pen d log n), majority label"),
)


ROBUST = "robust"


def robust_method(**overrides: object) -> Method:
    """The robust preset on the whole recording (through its own channel map), with confidences."""

    def run(recording: GloveRecording) -> Labelling:
        result = gist.extract(recording, "robust", **overrides)
        confidence = {f: finger.confidence for f, finger in result.fingers.items()}
        return Labelling({f: finger.labels for f, finger in result.fingers.items()}, confidence)

    settings = ", ".join(f"{k}={v}" for k, v in overrides.items()) or "defaults"
    return Method(ROBUST, None, f"gist_sim.gist.extract(preset='robust'), {settings}", run)


def default_methods(sigmas: Iterable[float] = SIGMAS, preset: str | None = None) -> tuple[Method, ...]:
    """The paper preset (GMRF at each sigma), the robust preset, the baselines; `preset` keeps
    only that preset's rows (the baselines always stay)."""
    if preset not in (None, *gist.PRESETS):
        raise GistSimError(f"unknown preset {preset!r}; use one of {', '.join(gist.PRESETS)}")
    paper = tuple(gmrf(s) for s in sigmas) if preset in (None, "paper") else ()
    robust = (robust_method(),) if preset in (None, "robust") else ()
    return (*paper, *robust, *BASELINES)


# ---------------------------------------------------------------------------------------------
# Evaluating demonstrations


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


def label_demo(demonstration: Demonstration, method: Method) -> dict[str, np.ndarray]:
    return method.run(demonstration.recording).labels


def label_all(
    demonstrations: Sequence[Demonstration], methods: Sequence[Method]
) -> dict[str, list[Labelling]]:
    """Every method's labelling of every demonstration, in order."""
    return {m.name: [m.run(d.recording) for d in demonstrations] for m in methods}


def score_labellings(
    demonstrations: Sequence[Demonstration], labellings: dict[str, list[Labelling]]
) -> dict[str, MethodScores]:
    """Each method's labellings (`label_all`) against the truth."""
    out = {name: MethodScores() for name in labellings}
    for name, results in labellings.items():
        for d, result in zip(demonstrations, results, strict=True):
            twist = d.truth.phase_range("twist")
            for f in FINGERS:
                confidence = None if result.confidence is None else result.confidence[f]
                out[name].fingers[f].add(result.labels[f], d.truth.labels[f], twist, confidence)
    return out


def score_methods(
    demonstrations: Sequence[Demonstration], methods: Sequence[Method]
) -> dict[str, MethodScores]:
    """Every method on every demonstration against the truth."""
    return score_labellings(demonstrations, label_all(demonstrations, methods))


def load_demos(directory: str | Path) -> list[Demonstration]:
    """Every demonstration (csv + truth) in `directory`; an error says what is missing."""
    directory = Path(directory)
    if not directory.is_dir():
        raise GistSimError(f"{directory}: no such folder of demonstrations")
    paths = demo.bundled_demos(directory)
    if not paths:
        raise GistSimError(
            f"{directory}: no demonstrations (capN_trialK.csv with .truth.json); "
            "write them with `python scripts/make_demos.py --update-committed`"
        )
    return [demo.load_demo(p) for p in paths]


# ---------------------------------------------------------------------------------------------
# Consensus (Fig. 5)


def consensus_group(d: Demonstration) -> str:
    """The trials that share one demonstrated gist: the cap ("3"), prefixed by a twist variant
    other than the paper's ("tighten cap 3")."""
    cap = str(int(d.truth.cap or 0))
    return cap if d.truth.variant == demo.PAPER else f"{d.truth.variant} cap {cap}"


def _twist_consensus_of(
    demonstrations: Sequence[Demonstration], labels: Sequence[dict[str, np.ndarray]]
) -> dict[str, dict[str, list[int]]]:
    """Per consensus group, each finger's consensus motion sequence over the trials' twist phases."""
    groups: dict[str, list[gist.ActionGist]] = {}
    for d, fingers in zip(demonstrations, labels, strict=True):
        start, end = d.truth.phase_range("twist")
        g = gist.ActionGist(
            {f: gist.FingerGist(np.asarray(fingers[f])) for f in FINGERS}, gist.GistParams(), d.truth.rate_hz
        )
        groups.setdefault(consensus_group(d), []).append(g.slice(start, end))
    return {
        group: {f: list(c.fingers[f].motions) for f in FINGERS}
        for group, gists in sorted(groups.items())
        for c in [gist.consensus(gists)]
    }


def twist_consensus(demonstrations: Sequence[Demonstration], sigma: float) -> dict[str, dict[str, list[int]]]:
    """Per consensus group (`consensus_group`), the GMRF consensus motion sequence of each finger
    over its trials' twist phases."""
    extracted = []
    for d in demonstrations:
        g = gist.extract(d.recording, channel_map=glove.CYBERGLOVE_MAP, sigma=sigma)
        extracted.append({f: finger.labels for f, finger in g.fingers.items()})
    return _twist_consensus_of(demonstrations, extracted)


def twist_fidelity(
    demonstrations: Sequence[Demonstration], labellings: dict[str, list[Labelling]]
) -> dict[str, dict]:
    """Per method and consensus group: each finger's consensus twist motions (idle dropped)
    against the demonstrated ones, the commonest `GroundTruth.twist_motions` of the group's
    trials (empty for a still finger). The truth is not put through `gist.consensus`: trials
    whose twist is [2, idle] and [idle, 2] align on idle there and can lose the 2."""
    demonstrated: dict[str, dict[str, list[int]]] = {}
    for group in {consensus_group(d) for d in demonstrations}:
        truths = [d.truth for d in demonstrations if consensus_group(d) == group]
        demonstrated[group] = {
            f: list(Counter(tuple(t.twist_motions(f)) for t in truths).most_common(1)[0][0]) for f in FINGERS
        }
    out: dict[str, dict] = {}
    for name, results in labellings.items():
        found = _twist_consensus_of(demonstrations, [r.labels for r in results])
        groups = {}
        for group, truth in sorted(demonstrated.items()):
            fingers = {
                f: {"demonstrated": truth[f], "found": kinetic_motions(found[group][f])} for f in FINGERS
            }
            for row in fingers.values():
                row["right"] = row["demonstrated"] == row["found"]
            groups[group] = fingers
        right = [row["right"] for fingers in groups.values() for row in fingers.values()]
        out[name] = {"groups": groups, "right": int(sum(right)), "of": len(right)}
    return out


def consensus_summary(demonstrations: Sequence[Demonstration], sigmas: Iterable[float] = SIGMAS) -> dict:
    """Does the consensus of each cap's trials recover the paper's twist gist, for every sigma?"""
    per_sigma = {}
    for sigma in sigmas:
        caps = twist_consensus(demonstrations, sigma)
        recovered = {
            cap: all(kinetic_motions(seq[f]) == [m] for f, m in TWIST_GIST.items())
            for cap, seq in caps.items()
        }
        common = {f: sorted({tuple(kinetic_motions(seq[f])) for seq in caps.values()}) for f in TWIST_GIST}
        per_sigma[f"{sigma:g}"] = {
            "caps": {str(c): seq for c, seq in caps.items()},
            "recovers_paper_gist": recovered,
            "same_across_caps": all(len(v) == 1 for v in common.values()),
        }
    kinetic = [
        {c: {f: kinetic_motions(s[f]) for f in TWIST_GIST} for c, s in v["caps"].items()}
        for v in per_sigma.values()
    ]
    return {
        "expected": TWIST_GIST,
        "sigmas": per_sigma,
        "same_across_sigmas": all(k == kinetic[0] for k in kinetic),
    }


# ---------------------------------------------------------------------------------------------
# Sweeps of the sensor model and of sigma


def resense(demonstrations: Sequence[Demonstration], sensor: SensorModel) -> list[Demonstration]:
    """The same trials (same intended motion and seeds) through another sensor model."""
    return [
        demo.generate_trial(
            int(d.truth.cap),
            int(d.truth.trial),
            sensor=sensor,
            seed=int(d.truth.seed),
            variant=d.truth.variant,
        )
        for d in demonstrations
    ]


#: Rest-flicker rates (changes/s of a still channel) of `flicker_evaluation`: the DB-KS
#: calibration session's quiet 0.2, half and all of the calibrated `demo.FLICKER_PER_S` (2.6,
#: the annotated final rest), then 2x and 10x beyond anything measured.
FLICKER_LEVELS: tuple[float, ...] = (0.0, 0.2, 1.3, 2.6, 5.2, 26.0)


@dataclass
class SetResult:
    """Every method's scores and twist fidelity (`twist_fidelity`) on one set of demonstrations."""

    n_trials: int
    methods: dict[str, MethodScores]
    twist: dict[str, dict]

    def to_json(self) -> dict:
        return {
            "n_trials": self.n_trials,
            "methods": {name: s.to_json() for name, s in self.methods.items()},
            "twist_consensus": self.twist,
        }


#: The row of `visible_truth`: not a method, the truth cut to what the glove shows.
CEILING = "ceiling: truth where the glove changed"


def visible_truth(d: Demonstration) -> Labelling:
    """The truth cut to what the glove shows, as an upper bound for labellers that need a change
    to see motion: each true kinetic segment keeps its label from the first to the last frame in
    it at which one of the finger's mapped channels changes, and is idle elsewhere (a segment
    without a change is idle throughout).

    The truth labels the whole intended minimum-jerk primitive, whose slow start and end move a
    4-count-step glove by less than a step; no labeller that reads the recording can see those
    frames. On the shipped demonstrations this ceiling is 83.4% frame accuracy.
    """
    labels = {}
    for f in FINGERS:
        truth = np.asarray(d.truth.labels[f])
        changed = (
            np.flatnonzero(
                np.any(np.diff(d.recording.finger_values(f, glove.CYBERGLOVE_MAP), axis=0), axis=1)
            )
            + 1
        )
        visible = np.full_like(truth, IDLE)
        for label, start, end in segments(truth):
            inside = changed[(changed >= start) & (changed < end)]
            if label != IDLE and inside.size:
                visible[inside[0] : inside[-1] + 1] = label
        labels[f] = visible
    return Labelling(labels)


def evaluate_set(demonstrations: Sequence[Demonstration], methods: Sequence[Method]) -> SetResult:
    """Label once, then score and check the twist consensus; the `visible_truth` ceiling is
    scored beside the methods."""
    labellings = label_all(demonstrations, methods)
    labellings[CEILING] = [visible_truth(d) for d in demonstrations]
    return SetResult(
        len(demonstrations),
        score_labellings(demonstrations, labellings),
        twist_fidelity(demonstrations, labellings),
    )


def flicker_evaluation(
    demonstrations: Sequence[Demonstration], levels: Sequence[float], methods: Sequence[Method]
) -> dict[str, SetResult]:
    """The same trials re-sensed at each rest-flicker rate (other sensor settings kept)."""
    base = demonstrations[0].truth.sensor_model
    return {
        f"{level:g}": evaluate_set(resense(demonstrations, replace(base, flicker_per_s=level)), methods)
        for level in levels
    }


def sensor_sweep(
    demonstrations: Sequence[Demonstration],
    parameter: str,
    values: Sequence[float],
    methods: Sequence[Method],
    progress: bool = False,
) -> dict:
    """Accuracy and edit score of every method as one `SensorModel` parameter varies."""
    from tqdm import tqdm

    base = demonstrations[0].truth.sensor_model
    out: dict = {"parameter": parameter, "values": list(values), "default": getattr(base, parameter)}
    rows = {m.name: {"accuracy": [], "edit": []} for m in methods}
    for value in tqdm(values, desc=f"sweep {parameter}", disable=not progress):
        scores = score_methods(resense(demonstrations, replace(base, **{parameter: value})), methods)
        for name, s in scores.items():
            summary = s.overall().summary()
            rows[name]["accuracy"].append(summary["accuracy"])
            rows[name]["edit"].append(summary["edit"])
    out["methods"] = rows
    return out


def sigma_sweep(demonstrations: Sequence[Demonstration], sigmas: Sequence[float]) -> dict:
    """GMRF accuracy, edit score and conciseness against sigma on the given demonstrations."""
    rows: dict[str, list[float]] = {"accuracy": [], "edit": [], "segments_per_truth_segment": []}
    for sigma in sigmas:
        summary = score_methods(demonstrations, [gmrf(sigma)])[gmrf(sigma).name].overall().summary()
        for key in rows:
            rows[key].append(summary[key])
    return {"sigmas": list(sigmas), **rows}


def disturbance_ablation(demonstrations: Sequence[Demonstration], methods: Sequence[Method]) -> dict:
    """Edit score and accuracy with each nuisance of the paper switched off, one at a time."""
    base = demonstrations[0].truth.sensor_model
    variants = {
        "default": base,
        "no tremor": replace(base, tremor_deg=0.0),
        "no contact spikes": replace(base, spike_deg=0.0),
        "no short movements": replace(base, unnecessary_deg=0.0),
        "no noise or wander": replace(base, noise_counts=0.0, wander_counts=0.0),
        "no nuisance at all": replace(
            base, tremor_deg=0.0, spike_deg=0.0, unnecessary_deg=0.0, noise_counts=0.0, wander_counts=0.0
        ),
    }
    out = {}
    for name, sensor in variants.items():
        trials = demonstrations if name == "default" else resense(demonstrations, sensor)
        scores = score_methods(trials, methods)
        out[name] = {
            m: {k: s.overall().summary()[k] for k in ("accuracy", "edit")} for m, s in scores.items()
        }
    return out


# ---------------------------------------------------------------------------------------------
# Real recordings (optional: ../shared)


def calibration_comparison(shared: Path | None, demonstrations: Sequence[Demonstration]) -> dict:
    """Zero-difference fraction and step histogram: the real DB-KS/CyberGlove III files vs synthetic."""

    def row(stats: demo.SensorStatistics) -> dict:
        return {
            "nonzero_fraction": stats.nonzero_fraction,
            "step_fractions_1_to_9plus": list(stats.step_fractions),
            "channels": stats.n_channels,
        }

    out: dict = {}
    out["synthetic_100hz"] = row(_pooled_statistics([d.recording.values for d in demonstrations]))
    slow = resense(demonstrations, replace(demonstrations[0].truth.sensor_model, rate_hz=62.5))
    out["synthetic_62.5hz"] = row(_pooled_statistics([d.recording.values for d in slow]))
    if shared is None:
        out["real"] = None
        return out
    real = {}
    folder = shared / "glove-real" / "dbks_hbrs_grasp2014"
    for path in sorted(folder.glob("*-su0*.txt")):
        if "annot" in path.name:
            continue
        real[path.name] = row(demo.sensor_statistics(np.loadtxt(path)[:, 7:]))
    cg3 = shared / "glove-real" / "cyberglove3_yifeidu" / "Joint_Angle_Data_radian.csv"
    if cg3.is_file():
        table = np.loadtxt(cg3, delimiter=",")
        values, t = table[:15, 1:].T, table[15, 1:] * 86400.0
        frames = np.searchsorted(t, np.arange(t[0], t[-1], 0.01), side="right") - 1
        real["cyberglove3 (~700 Hz polls resampled to 100 Hz)"] = row(demo.sensor_statistics(values[frames]))
    out["real"] = real
    return out


def _pooled_statistics(recordings: Sequence[np.ndarray]) -> demo.SensorStatistics:
    """Statistics over several raw recordings: mean non-zero fraction, pooled step histogram."""
    stats = [demo.sensor_statistics(v, quantum=1.0) for v in recordings]
    hist = np.sum([np.array(s.step_fractions) * s.n_steps for s in stats], axis=0)
    return demo.SensorStatistics(
        nonzero_fraction=float(np.mean([s.nonzero_fraction for s in stats])),
        step_fractions=tuple(float(x) for x in hist / hist.sum()),
        n_channels=int(np.mean([s.n_channels for s in stats])),
        n_steps=int(hist.sum()),
    )


def _phase_agreement(labels: np.ndarray, expected: str) -> float:
    ok = {
        "idle": labels == IDLE,
        "open": (labels >= 1) & (labels <= 4),
        "close": (labels >= 5) & (labels <= 8),
    }
    return float(np.mean(ok[expected])) if len(labels) else float("nan")


def _label_fractions(labels: np.ndarray) -> dict[str, float]:
    return {k: _phase_agreement(labels, k) for k in ("idle", "open", "close")}


def real_data_agreement(shared: Path | None, sigma: float = 5.0) -> dict | None:
    """Phase-level agreement on the annotated DB-KS trial and the Manus fist-opening recording.

    DB-KS: the annotation's rest and grasp-hold sections should be idle, retract-opening
    should open (1-4); reach-overopen-closing opens and then closes, so only its fractions are
    reported. Manus (60 Hz, float degrees, so a 0.5 degree deadband): phases come from the
    recording itself, the mean finger flexion smoothed over 0.25 s rising (closing, > 20 deg/s),
    falling (opening) or still (< 5 deg/s); fingers first..little.
    """
    if shared is None:
        return None
    out: dict = {}
    folder = shared / "glove-real" / "dbks_hbrs_grasp2014"
    trial = folder / "r_01_11_ex03-rad-004-grasp-su04.txt"
    annotation = folder / "01_11_ex03-rad-004-grasp-su04_annot-.txt"
    if trial.is_file() and annotation.is_file():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", glove.GloveDataWarning)
            recording = glove.load(trial)
        g = gist.extract(recording, sigma=sigma)
        expected_of = {".rest": "idle", ".grasp": "idle", "retract-opening": "open"}
        phases = []
        for line in annotation.read_text().splitlines():
            if line.startswith("#") or not line.strip():
                continue
            first, last, name = line.split()[:3]
            start, end = int(first) - 1, int(last)
            expected = expected_of.get(name)
            fingers = {}
            for f in ("first", "middle", "ring"):
                labels = g.fingers[f].labels[start:end]
                fingers[f] = _phase_agreement(labels, expected) if expected else _label_fractions(labels)
            phases.append(
                {"phase": name, "frames": [start, end], "expected": expected, "first/middle/ring": fingers}
            )
        out["dbks_annotated"] = {"file": trial.name, "sigma": sigma, "phases": phases}
    manus = (
        shared
        / "glove-real"
        / "manus_metaglove_ciirc"
        / "angles_only"
        / "fist_opening_10times_CIIRC_L_angles.csv"
    )
    if manus.is_file():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", glove.GloveDataWarning)
            recording = glove.load(manus)
        g = gist.extract(recording, sigma=sigma, deadband=0.5)
        flexion = np.mean(
            [
                recording.finger_values(f)[:, [1, 3]].sum(axis=1)
                for f in ("first", "middle", "ring", "little")
            ],
            axis=0,
        )
        width = max(1, int(round(0.25 * recording.rate_hz)))
        speed = np.gradient(uniform_filter1d(flexion, width, mode="nearest")) * recording.rate_hz
        reference = np.where(speed > 20.0, "close", np.where(speed < -20.0, "open", ""))
        reference = np.where(np.abs(speed) < 5.0, "idle", reference)
        fingers = {}
        for f in ("first", "middle", "ring", "little"):
            labels = g.fingers[f].labels
            fingers[f] = {
                kind: _phase_agreement(labels[reference == kind], kind)
                for kind in ("close", "open", "idle")
                if np.any(reference == kind)
            }
        counts = {kind: int(np.sum(reference == kind)) for kind in ("close", "open", "idle")}
        out["manus_fist_opening"] = {
            "file": manus.name,
            "sigma": sigma,
            "deadband": 0.5,
            "frames": counts,
            "agreement": fingers,
        }
    return out


# ---------------------------------------------------------------------------------------------
# The whole evaluation


@dataclass
class Evaluation:
    """Everything `gist-sim evaluate` reports; `to_json()` is what `--json` writes."""

    directory: str
    n_trials: int
    methods: dict[str, MethodScores]
    consensus: dict
    calibration: dict | None = None
    real_data: dict | None = None
    sweeps: dict = field(default_factory=dict)
    ablation: dict | None = None
    twist: dict = field(default_factory=dict)
    flicker: dict[str, SetResult] = field(default_factory=dict)

    def targets(self) -> dict:
        """The issue's targets at the default sensor model, each with the measured value (the
        paper preset's only when its GMRF sigma-5 row was scored)."""
        if gmrf(5.0).name not in self.methods:
            return self.robust_targets()
        main = self.methods[gmrf(5.0).name].overall().summary()
        baselines = {
            name: s.overall().summary()["edit"]
            for name, s in self.methods.items()
            if name in {b.name for b in BASELINES}
        }
        return {
            "gmrf5_accuracy_ge_90": {"value": main["accuracy"], "met": main["accuracy"] >= 90.0},
            "gmrf5_edit_ge_85": {"value": main["edit"], "met": main["edit"] >= 85.0},
            "gmrf5_beats_every_baseline_on_edit": {
                "value": main["edit"],
                "baselines": baselines,
                "met": all(main["edit"] > v for v in baselines.values()),
            },
            "same_consensus_for_sigma_5_10_20": {"met": bool(self.consensus["same_across_sigmas"])},
            "consensus_recovers_paper_gist_every_cap": {
                "met": all(all(v["recovers_paper_gist"].values()) for v in self.consensus["sigmas"].values())
            },
            **self.robust_targets(),
        }

    def robust_targets(self) -> dict:
        """The gist-fidelity targets of the robust labeller on the trials re-sensed with the
        calibrated flicker (`demo.FLICKER_PER_S`), each with the `visible_truth` ceiling's value
        where it has one; none unless that level was evaluated."""
        flickery = self.flicker.get(f"{demo.FLICKER_PER_S:g}")
        if flickery is None or ROBUST not in flickery.methods:
            return {}
        ceiling = flickery.methods[CEILING].overall().summary() if CEILING in flickery.methods else {}
        r = flickery.methods[ROBUST].overall().summary()
        twist = flickery.twist[ROBUST]
        rows = {  # name: (summary key or None, value, met)
            "accuracy_ge_90": ("accuracy", r["accuracy"], r["accuracy"] >= 90.0),
            "edit_ge_85": ("edit", r["edit"], r["edit"] >= 85.0),
            "f1@25_ge_90": ("f1@25", r["f1@25"], r["f1@25"] >= 90.0),
            "rest_pause_idle_ge_95": ("rest_pause_idle", r["rest_pause_idle"], r["rest_pause_idle"] >= 95.0),
            "still_finger_idle_ge_99_every_trial": (
                "still_finger_idle_min",
                r["still_finger_idle_min"],
                r["still_finger_idle_min"] >= 99.0,
            ),
            "twist_consensus_right_pct": (
                None,
                100.0 * twist["right"] / twist["of"],
                twist["right"] == twist["of"],
            ),
            "segments_le_1.5x_truth": (
                "segments_per_truth_segment",
                r["segments_per_truth_segment"],
                r["segments_per_truth_segment"] <= 1.5,
            ),
        }
        out = {}
        for name, (key, value, met) in rows.items():
            out[f"robust_flicker_{name}"] = {"value": value, "met": bool(met)}
            if key in ceiling:
                out[f"robust_flicker_{name}"]["ceiling"] = ceiling[key]
        return out

    def to_json(self) -> dict:
        return {
            "directory": self.directory,
            "n_trials": self.n_trials,
            "boundary_margin_frames": BOUNDARY_MARGIN,
            "methods": {name: s.to_json() for name, s in self.methods.items()},
            "targets": self.targets(),
            "consensus": self.consensus,
            "calibration": self.calibration,
            "real_data": self.real_data,
            "sweeps": self.sweeps,
            "ablation": self.ablation,
            "twist_consensus": self.twist,
            "flicker": {level: r.to_json() for level, r in self.flicker.items()},
        }

    def markdown(self) -> str:
        """The results table (overall, then per finger for GMRF sigma 5, or the robust preset
        when the paper's was not scored) and the targets."""
        keys = ["accuracy", "edit", "f1@10", "f1@25", "f1@50", "boundary_precision", "boundary_recall"]
        head = "| method | acc % | edit | F1@10 | F1@25 | F1@50 | bnd P | bnd R | segs/true |"
        lines = [head, "|" + "---|" * 9]
        for name, s in self.methods.items():
            summary = s.overall().summary()
            cells = " | ".join(f"{summary[k]:.1f}" for k in keys)
            lines.append(f"| {name} | {cells} | {summary['segments_per_truth_segment']:.2f} |")
        main = gmrf(5.0).name if gmrf(5.0).name in self.methods else ROBUST
        lines += [
            "",
            f"| finger ({main}) | acc % | edit | F1@10 | F1@25 | F1@50 | bnd P | bnd R | segs/true |",
        ]
        lines.append("|" + "---|" * 9)
        for f, s in self.methods[main].fingers.items():
            summary = s.summary()
            cells = " | ".join(f"{summary[k]:.1f}" for k in keys)
            lines.append(f"| {f} | {cells} | {summary['segments_per_truth_segment']:.2f} |")
        lines += ["", *fidelity_table(self.methods, self.twist)]
        for level, r in self.flicker.items():
            lines += ["", f"Re-sensed with rest flicker {level}/s ({r.n_trials} trials):", ""]
            lines += fidelity_table(r.methods, r.twist)
        lines += ["", f"| target | measured | {CEILING} | met |", "|---|---|---|---|"]
        for name, t in self.targets().items():
            value = f"{t['value']:.1f}" if "value" in t else ""
            ceiling = f"{t['ceiling']:.1f}" if "ceiling" in t else ""
            lines.append(f"| {name} | {value} | {ceiling} | {'yes' if t['met'] else 'NO'} |")
        lines += ["", "| twist consensus (kinetic motions) | " + " | ".join(TWIST_GIST) + " |"]
        lines.append("|" + "---|" * (len(TWIST_GIST) + 1))
        lines.append("| paper | " + " | ".join(str(m) for m in TWIST_GIST.values()) + " |")
        for sigma, entry in self.consensus["sigmas"].items():
            for cap, sequences in entry["caps"].items():
                cells = [" ".join(map(str, kinetic_motions(sequences[f]))) or "idle" for f in TWIST_GIST]
                group = f"cap {cap}" if cap.isdigit() else cap
                lines.append(f"| sigma={sigma} {group} | " + " | ".join(cells) + " |")
        if self.calibration is not None:
            lines += ["", "| sensor statistics | non-zero differences | steps 1-3 | 4 | 5 | >= 6 |"]
            lines.append("|---|---|---|---|---|---|")
            rows = dict(self.calibration.get("real") or {})
            rows.update({k: v for k, v in self.calibration.items() if k.startswith("synthetic")})
            for name, row in rows.items():
                f = row["step_fractions_1_to_9plus"]
                cells = [sum(f[:3]), f[3], f[4], sum(f[5:])]
                lines.append(
                    f"| {name} | {100 * row['nonzero_fraction']:.1f}% | "
                    + " | ".join(f"{100 * c:.0f}%" for c in cells)
                    + " |"
                )
        if self.real_data:
            lines += [
                "",
                "| real recording, phase (expected) | agreement first / middle / ring |",
                "|---|---|",
            ]
            for phase in self.real_data.get("dbks_annotated", {}).get("phases", []):
                if phase["expected"] is None:
                    continue
                values = " / ".join(f"{100 * v:.0f}%" for v in phase["first/middle/ring"].values())
                lines.append(f"| DB-KS {phase['phase']} {phase['frames']} ({phase['expected']}) | {values} |")
            manus = self.real_data.get("manus_fist_opening")
            if manus:
                for kind in ("close", "open", "idle"):
                    values = " / ".join(
                        f"{100 * manus['agreement'][f][kind]:.0f}%" for f in ("first", "middle", "ring")
                    )
                    lines.append(
                        f"| Manus fist opening, {kind} ({manus['frames'][kind]} frames) | {values} |"
                    )
        return "\n".join(lines) + "\n"


def fidelity_table(methods: dict[str, MethodScores], twist: dict[str, dict]) -> list[str]:
    """Markdown rows: the scores the gist-fidelity targets name, per method."""
    lines = [
        "| method | acc % | edit | F1@25 | rest/pause idle % | still finger idle % (min) | "
        "twist consensus right | segs per finger-trial (truth) | confidence |",
        "|" + "---|" * 9,
    ]
    for name, scores in methods.items():
        m = scores.overall().summary()
        still = (
            "n/a"
            if m["still_finger_trials"] == 0
            else f"{m['still_finger_idle']:.1f} ({m['still_finger_idle_min']:.1f})"
        )
        right = f"{twist[name]['right']}/{twist[name]['of']}" if name in twist else ""
        confidence = "" if np.isnan(m["confidence"]) else f"{m['confidence']:.2f}"
        scores = " | ".join(f"{m[k]:.1f}" for k in ("accuracy", "edit", "f1@25", "rest_pause_idle"))
        segments = f"{m['segments_per_finger_trial']:.1f} ({m['true_segments_per_finger_trial']:.1f})"
        lines.append(f"| {name} | {scores} | {still} | {right} | {segments} | {confidence} |")
    return lines


def evaluate(
    directory: str | Path,
    sigmas: Sequence[float] = SIGMAS,
    shared: Path | None = None,
    sweeps: bool = False,
    progress: bool = False,
    *,
    preset: str | None = None,
    methods: Sequence[Method] | None = None,
    flicker_levels: Sequence[float] = (),
) -> Evaluation:
    """Score the methods on the demonstrations in `directory`; optionally sweep the sensor model.

    `shared` (the ../shared folder, or None) adds the calibration comparison and the real data;
    `methods` defaults to `default_methods(sigmas, preset)` (GMRF for the paper preset, the robust
    preset, the baselines; `preset` keeps one of the two); each of `flicker_levels` re-senses the
    trials with that rest flicker (`flicker_evaluation`).
    """
    demonstrations = load_demos(directory)
    methods = default_methods(sigmas, preset) if methods is None else tuple(methods)
    own = evaluate_set(demonstrations, methods)
    result = Evaluation(
        directory=str(directory),
        n_trials=len(demonstrations),
        methods=own.methods,
        consensus=consensus_summary(demonstrations, sigmas),
        calibration=calibration_comparison(shared, demonstrations),
        real_data=real_data_agreement(shared),
        twist=own.twist,
        flicker=flicker_evaluation(demonstrations, flicker_levels, methods) if flicker_levels else {},
    )
    if sweeps:
        result.sweeps = {
            "noise_counts": sensor_sweep(demonstrations, "noise_counts", NOISE_LEVELS, methods, progress),
            "tremor_deg": sensor_sweep(demonstrations, "tremor_deg", TREMOR_LEVELS, methods, progress),
            "wander_counts": sensor_sweep(demonstrations, "wander_counts", WANDER_LEVELS, methods, progress),
            "sigma": sigma_sweep(demonstrations, SIGMA_SWEEP),
        }
        result.ablation = disturbance_ablation(demonstrations, methods)
    return result


NOISE_LEVELS: tuple[float, ...] = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0)
TREMOR_LEVELS: tuple[float, ...] = (0.0, 0.3, 1.0, 2.0, 3.0, 5.0)
WANDER_LEVELS: tuple[float, ...] = (0.0, 0.85, 1.7, 2.5, 3.4)
SIGMA_SWEEP: tuple[float, ...] = (1.0, 2.0, 3.0, 5.0, 7.0, 10.0, 15.0, 20.0, 30.0)


def save_json(evaluation: Evaluation, path: str | Path) -> Path:
    """Write the evaluation JSON atomically."""
    return write_text(path, json.dumps(evaluation.to_json(), indent=1, default=_json_default) + "\n")


def _json_default(value: object) -> object:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


# ---------------------------------------------------------------------------------------------
# Figures


def plot_sweeps(evaluation: Evaluation, out_dir: str | Path) -> list[Path]:
    """PNGs of accuracy and edit score against each swept parameter (`eval_<parameter>.png`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    labels = {
        "noise_counts": "read noise std (counts)",
        "tremor_deg": "tremor amplitude (deg)",
        "wander_counts": "slow wander std (counts)",
    }
    for parameter, sweep in evaluation.sweeps.items():
        fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
        if parameter == "sigma":
            for ax, key in zip(axes, ("accuracy", "edit"), strict=True):
                ax.plot(sweep["sigmas"], sweep[key], "o-", color="C0", label="GMRF")
                ax.set_xscale("log")
                ax.set_xticks(sweep["sigmas"], [f"{s:g}" for s in sweep["sigmas"]])
                ax.set_xlabel("sigma (frames)")
            twin = axes[1].twinx()
            twin.plot(sweep["sigmas"], sweep["segments_per_truth_segment"], "s--", color="C3")
            twin.set_ylabel("segments per true segment", color="C3")
            fig.suptitle("GMRF extractor against sigma (shipped demos, default sensor model)")
        else:
            for name, rows in sweep["methods"].items():
                style = "o-" if name.startswith("GMRF") else "s--"
                for ax, key in zip(axes, ("accuracy", "edit"), strict=True):
                    ax.plot(sweep["values"], rows[key], style, label=name)
            for ax in axes:
                ax.axvline(sweep["default"], color="grey", lw=0.8, ls=":")
                ax.set_xlabel(labels.get(parameter, parameter))
            axes[1].legend(fontsize=8, loc="best")
            fig.suptitle(f"Sweep of the sensor model: {labels.get(parameter, parameter)} (dotted: default)")
        axes[0].set_ylabel("frame accuracy (%)")
        axes[1].set_ylabel("segmental edit score")
        for ax in axes:
            ax.grid(alpha=0.3)
        path = out_dir / f"eval_{parameter.removesuffix('_counts').removesuffix('_deg')}.png"
        write_atomically(path, lambda temporary, fig=fig: fig.savefig(temporary, dpi=110, format="png"))
        plt.close(fig)
        written.append(path)
    return written


def plot_fig5(demonstrations: Sequence[Demonstration], path: str | Path, sigma: float = 5.0) -> Path:
    """Fig. 5 reproduction: per cap the twist phase of trial 1 and the cap's consensus, stacked."""
    from gist_sim import plot

    by_cap: dict[int, list[tuple[Demonstration, gist.ActionGist]]] = {}
    for d in demonstrations:
        start, end = d.truth.phase_range("twist")
        g = gist.extract(d.recording, channel_map=glove.CYBERGLOVE_MAP, sigma=sigma).slice(start, end)
        by_cap.setdefault(int(d.truth.cap or 0), []).append((d, g))
    gists, titles = [], []
    for cap, items in sorted(by_cap.items()):
        first_trial, first_gist = items[0]
        gists += [first_gist, gist.consensus([g for _, g in items])]
        diameter = first_trial.truth.cap_diameter_mm
        titles += [
            f"cap {cap} ({diameter:g} mm), trial {first_trial.truth.trial}: twist phase",
            f"cap {cap}: consensus of {len(items)} trials",
        ]
    path = Path(path)
    plot.plot_gists(gists, path, titles=titles)
    return path
