"""The methods that label frames: the paper's GMRF extractor, the robust preset and the baselines."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import uniform_filter1d

from gist_sim import demo, gist, glove
from gist_sim.demo import FINGERS, IDLE
from gist_sim.errors import GistSimError
from gist_sim.glove import GloveRecording

SIGMAS: tuple[float, ...] = (5.0, 10.0, 20.0)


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
