"""Per-finger action gists from glove values (paper Sec. 3-4, Eq. 1-3, Fig. 3) and their consensus.

Conventions (issue 2, Sec. 3), for one finger with source values x (N frames, v1..v4):

* Node i is frame i for i >= 1 with v_i = x_i - x_{i-1}; frame 0 takes the label of frame 1.
* s = sign(v2), or sign(v1) where v2 == 0. s < 0 opens (motions 1-4), s > 0 closes (5-8),
  s == 0 is no kinetic motion. Quadrants have inclusive bounds, so a node on an axis counts
  for both neighbours: 1/5 v3 >= 0, v4 >= 0; 2/6 v3 <= 0, v4 >= 0; 3/7 v3 <= 0, v4 <= 0;
  4/8 v3 >= 0, v4 <= 0.
* Eq. 1: I_i^j = |v1| + |v2| + |v3| + |v4| + eps for every motion j whose condition holds.
* Eq. 2: P_i^j = sum_t I_t^j G(t, i, sigma) over all nodes (no wrap-around); the label is the
  smallest j with P_i^j >= (1 - 1e-6) max_j P_i^j (ties within relative 1e-6 go to smaller j).
  A finger with no kinetic node is idle throughout.
* Eq. 3: I_i^9 = 1 where all four |v| <= deadband. Node i is idle when the mean of I^9 over
  nodes [i - window//2, i - window//2 + window), clipped to the nodes 1..N-1, exceeds
  `threshold`; the mean divides by the number of nodes left after clipping (frame 0 is no
  node and never enters a window). Maximal idle runs shorter than sigma nodes are not idle.
  Idle overrides the kinetic label.

The production path (`extract_finger`) evaluates Eq. 2 with the Gaussian truncated at
`TRUNCATE_SIGMAS` sigma as banded block matrix products: O(N) per finger, and because every
term is non-negative its sums keep full relative precision, so it reproduces the direct
O(N^2) evaluation (`reference_finger`) on every node within 6 sigma of a kinetic node. Nodes
with no kinetic node within the truncation radius have no evidence (all P are 0); they take
the label of the nearest node that has evidence (the earlier one when both are equally far).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from itertools import pairwise
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from gist_sim import validate
from gist_sim.errors import GistSimError
from gist_sim.files import write_atomically
from gist_sim.glove import FINGERS, MAX_ABS_VALUE, MAX_FRAMES, RATE_RANGE_HZ, ChannelMap, GloveRecording
from gist_sim.validate import InputError

IDLE = 9
KINETIC_MOTIONS = 8
#: Likelihoods within this relative distance of the maximum are ties (the smaller motion wins).
TIE_RTOL = 1e-6
#: The fast path truncates the Gaussian here; the tails beyond are below float precision
#: relative to any node within 6 sigma of a kinetic node.
TRUNCATE_SIGMAS = 12.0
#: Smallest block of the banded evaluation (small blocks make slow matrix products).
BLOCK_MIN = 256
#: Widest Gaussian accepted (frames): the banded evaluation builds a (24 sigma)^2 float64 kernel
#: block, 46 MB here; the paper uses 5.
MAX_SIGMA = 100.0
#: Narrowest Gaussian: below it the kernel is a delta to float precision (a neighbour weighs
#: exp(-5e5) = 0), so nothing is lost, and its 1/sigma normalisation cannot overflow.
MIN_SIGMA = 1e-3
#: Largest eps: Eq. 1 adds it to sums of |v| <= 4 x 2 MAX_ABS_VALUE, and beyond this it swamps them.
MAX_EPS = 1e9
#: Version of the JSON schema written by `ActionGist.save`.
SCHEMA = "gist-sim/action-gist"
SCHEMA_VERSION = 1


class Segment(NamedTuple):
    """A maximal run of one motion over the half-open frame range [start, end)."""

    motion: int
    start: int
    end: int


class GistParams(NamedTuple):
    """The extraction parameters (paper defaults: sigma 5, eps 0.05, threshold 0.9, d_sw 20)."""

    sigma: float = 5.0
    eps: float = 0.05
    threshold: float = 0.9
    window: int = 20
    deadband: float = 0.0


# --------------------------------------------------------------------------------------------
# The math: small pure functions shared by the production path and the reference.


def node_differences(values: np.ndarray) -> np.ndarray:
    """(N, 4) source values -> (4, N-1) differences v1..v4; column k is node k+1.

    Channel-major, so that each of v1..v4 is a contiguous row.
    """
    values = np.asarray(values, dtype=np.float64)
    if values.ndim != 2 or values.shape[1] != 4 or values.shape[0] < 1:
        raise ValueError(f"values must have shape (N >= 1, 4), got {values.shape}")
    if not np.all(np.abs(values) <= MAX_ABS_VALUE):
        raise InputError(f"values contain NaN, inf or magnitudes above {MAX_ABS_VALUE:g}")
    return np.diff(values.T, axis=1)


def kinetic_intensities(diffs: np.ndarray, eps: float) -> np.ndarray:
    """Eq. 1 with the Fig. 3 conditions: (4, M) node differences -> (8, M) intensities I^1..I^8.

    Channel-major (row j-1 is motion j) so that each motion's row is contiguous.
    """
    v1, v2, v3, v4 = diffs
    s = np.where(v2 != 0, v2, v1)
    magnitude = np.abs(diffs).sum(axis=0) + eps
    v3_up, v3_down, v4_up, v4_down = v3 >= 0, v3 <= 0, v4 >= 0, v4 <= 0
    quadrants = (v3_up & v4_up, v3_down & v4_up, v3_down & v4_down, v3_up & v4_down)
    out = np.empty((KINETIC_MOTIONS, diffs.shape[1]))
    for row, direction in ((0, s < 0), (4, s > 0)):
        directed = magnitude * direction
        for offset, quadrant in enumerate(quadrants):
            np.multiply(directed, quadrant, out=out[row + offset])
    return out


def gaussian(distance: np.ndarray, sigma: float) -> np.ndarray:
    """G(t, i, sigma) of Eq. 2 as a function of t - i."""
    return np.exp(-0.5 * (distance / sigma) ** 2) / (sigma * np.sqrt(2.0 * np.pi))


def reference_likelihoods(intensities: np.ndarray, sigma: float) -> np.ndarray:
    """Eq. 2 evaluated directly, every node against every node: O(M^2) time, O(M) memory.

    (8, M) intensities -> (8, M) likelihoods P^1..P^8.
    """
    m = intensities.shape[1]
    nodes = np.arange(m, dtype=np.float64)
    out = np.empty_like(intensities)
    rows = max(1, 2**22 // max(m, 1))
    for start in range(0, m, rows):
        stop = min(m, start + rows)
        weights = gaussian(nodes[None, :] - nodes[start:stop, None], sigma)
        out[:, start:stop] = intensities @ weights.T
    return out


def banded_likelihoods(intensities: np.ndarray, sigma: float) -> np.ndarray:
    """Eq. 2 with the Gaussian truncated at TRUNCATE_SIGMAS sigma: O(M) time and memory.

    The nodes are cut into blocks of at least twice the kernel radius R, so an output block
    sees its own input block fully and only the last (first) R nodes of the block before
    (after) it; the three contributions are dense Toeplitz matrix products, which BLAS runs
    near peak speed. (8, M) intensities -> (8, M) likelihoods.
    """
    channels, m = intensities.shape
    radius = max(1, int(np.ceil(TRUNCATE_SIGMAS * sigma)))
    block = max(2 * radius, BLOCK_MIN)
    n_blocks = -(-m // block)
    padded = np.zeros((channels, (n_blocks + 2) * block))
    padded[:, block : block + m] = intensities
    blocks = padded.reshape(channels, n_blocks + 2, block)
    inner = np.arange(block)
    edge = np.arange(radius)
    # Toeplitz matrices indexed [source offset, target offset], value G(source - target).
    own = gaussian(inner[:, None] - inner[None, :], sigma)
    own[np.abs(inner[:, None] - inner[None, :]) > radius] = 0.0
    before = gaussian(edge[:, None] - edge[None, :] - radius, sigma) * (edge[:, None] >= edge)
    after = gaussian(edge[:, None] - edge[None, :] + radius, sigma) * (edge[:, None] <= edge)
    out = np.matmul(blocks[:, 1:-1], own)
    out[:, :, :radius] += blocks[:, :-2, block - radius :] @ before
    out[:, :, block - radius :] += blocks[:, 2:, :radius] @ after
    return out.reshape(channels, n_blocks * block)[:, :m]


def kinetic_labels(likelihoods: np.ndarray) -> np.ndarray:
    """argmax_j P^j with the tie rule (smaller j within relative TIE_RTOL); 0 where all P are 0.

    (8, M) likelihoods -> (M,) labels.
    """
    best = likelihoods.max(axis=0)
    floor = best * (1.0 - TIE_RTOL)
    labels = np.zeros(best.size, dtype=np.int64)
    for j in range(KINETIC_MOTIONS, 0, -1):
        labels[likelihoods[j - 1] >= floor] = j
    labels[best <= 0.0] = 0
    return labels


def fill_from_nearest(labels: np.ndarray) -> np.ndarray:
    """Replace 0 (no evidence) by the label of the nearest non-zero entry (the earlier on a tie)."""
    known = labels != 0
    if known.all() or not known.any():
        return labels
    index = np.arange(labels.size)
    previous = np.maximum.accumulate(np.where(known, index, -1))
    following = np.minimum.accumulate(np.where(known, index, labels.size)[::-1])[::-1]
    use_previous = (previous >= 0) & ((following >= labels.size) | (index - previous <= following - index))
    return labels[np.where(use_previous, previous, following)]


def idle_indicator(diffs: np.ndarray, deadband: float) -> np.ndarray:
    """I^9 of Eq. 3: True where all four |v| <= deadband; (4, M) differences -> (M,)."""
    v1, v2, v3, v4 = diffs
    return (
        (np.abs(v1) <= deadband)
        & (np.abs(v2) <= deadband)
        & ((np.abs(v3) <= deadband) & (np.abs(v4) <= deadband))
    )


def runs(labels: np.ndarray) -> list[Segment]:
    """Maximal runs of equal labels as half-open ranges."""
    if labels.size == 0:
        return []
    edges = np.flatnonzero(labels[1:] != labels[:-1]) + 1
    starts = np.concatenate(([0], edges))
    ends = np.concatenate((edges, [labels.size]))
    return [Segment(int(labels[s]), int(s), int(e)) for s, e in zip(starts, ends, strict=True)]


def idle_nodes(indicator: np.ndarray, threshold: float, window: int, min_run: float) -> np.ndarray:
    """Eq. 3 plus the minimum-length rule: which nodes are idle.

    The window of node k is [k - window//2, k - window//2 + window) clipped to the nodes;
    its mean divides by the clipped length. Idle runs shorter than `min_run` nodes are dropped.
    """
    m = indicator.size
    counts = np.concatenate(([0], np.cumsum(indicator, dtype=np.int64)))
    k = np.arange(m)
    lo = np.clip(k - window // 2, 0, m)
    hi = np.clip(k - window // 2 + window, 0, m)
    idle = (counts[hi] - counts[lo]) / (hi - lo) > threshold
    edges = np.flatnonzero(np.diff(idle.astype(np.int8), prepend=0, append=0))
    starts, ends = edges[0::2], edges[1::2]  # the idle runs [start, end)
    short = ends - starts < min_run
    toggles = np.zeros(m + 1, dtype=np.int8)  # runs are disjoint: +1 at start, -1 at end
    toggles[starts[short]] = 1
    toggles[ends[short]] = -1
    return idle & (np.cumsum(toggles[:m]) == 0)


def _finger_labels(
    values: np.ndarray,
    params: GistParams,
    likelihoods: Callable[[np.ndarray, float], np.ndarray],
) -> np.ndarray:
    """The whole per-finger pipeline with a pluggable Eq. 2 evaluator."""
    diffs = node_differences(values)
    n_nodes = diffs.shape[1]
    if not (diffs[0].any() or diffs[1].any()):
        return np.full(n_nodes + 1, IDLE, dtype=np.int64)
    intensities = kinetic_intensities(diffs, params.eps)
    nodes = fill_from_nearest(kinetic_labels(likelihoods(intensities, params.sigma)))
    idle = idle_nodes(idle_indicator(diffs, params.deadband), params.threshold, params.window, params.sigma)
    nodes = np.where(idle, IDLE, nodes).astype(np.int64)
    return np.concatenate((nodes[:1], nodes))


def _check_params(params: GistParams) -> GistParams:
    """The parameters as floats and an int window, or an InputError naming the bad one."""
    sigma = validate.number(params.sigma, "sigma", 0.0, MAX_SIGMA, lo_open=True)
    if sigma < MIN_SIGMA:
        raise InputError(f"sigma must be >= {MIN_SIGMA:g} frames, got {sigma!r}")
    return GistParams(
        sigma,
        validate.number(params.eps, "eps", 0.0, MAX_EPS, lo_open=True),
        validate.number(params.threshold, "threshold", 0.0, 1.0, lo_open=True),
        validate.whole(params.window, "window", 1, MAX_FRAMES),
        validate.number(params.deadband, "deadband", 0.0),
    )


def extract_finger(
    values: np.ndarray,
    sigma: float = 5.0,
    eps: float = 0.05,
    threshold: float = 0.9,
    window: int = 20,
    deadband: float = 0.0,
) -> np.ndarray:
    """Labels 1..9 for every frame of one finger's (N, 4) v1..v4 source values; O(N)."""
    params = _check_params(GistParams(sigma, eps, threshold, window, deadband))
    return _finger_labels(values, params, banded_likelihoods)


def reference_finger(
    values: np.ndarray,
    sigma: float = 5.0,
    eps: float = 0.05,
    threshold: float = 0.9,
    window: int = 20,
    deadband: float = 0.0,
) -> np.ndarray:
    """`extract_finger` with Eq. 2 evaluated directly in O(N^2): the reference for tests."""
    params = _check_params(GistParams(sigma, eps, threshold, window, deadband))
    return _finger_labels(values, params, reference_likelihoods)


# --------------------------------------------------------------------------------------------
# The gist types.


@dataclass(frozen=True, eq=False)
class FingerGist:
    """One finger's labels (N,) and their segments."""

    labels: np.ndarray

    @classmethod
    def from_segments(
        cls, segments: Sequence[Sequence[int]], n_frames: int | None = None, name: str = ""
    ) -> FingerGist:
        """Rebuild the labels from segments that tile [0, n_frames) in order (ValueError if not).

        `n_frames` defaults to the end of the last segment; `name` goes into the message.
        """
        where = f"finger {name!r}: " if name else ""
        segments = validate.sequence(segments, f"{where}segments", max_length=MAX_FRAMES)
        if n_frames is None:
            n_frames = validate.sequence(segments[-1], f"{where}last segment", 3)[2] if segments else 0
        n_frames = validate.whole(n_frames, f"{where}n_frames", 0, MAX_FRAMES)
        checked = _checked_segments(segments, n_frames, where)
        labels = np.empty(n_frames, dtype=np.int64)
        for motion, start, end in checked:
            labels[start:end] = motion
        return cls(labels)

    @cached_property
    def segments(self) -> tuple[Segment, ...]:
        return tuple(runs(self.labels))

    @property
    def motions(self) -> tuple[int, ...]:
        """The meta-motion sequence (one entry per segment)."""
        return tuple(s.motion for s in self.segments)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, FingerGist) and np.array_equal(self.labels, other.labels)

    __hash__ = None  # type: ignore[assignment]


class FingerConsensus(NamedTuple):
    """How the trials agree on one finger of a consensus gist.

    `agreement` is the fraction of trials whose (simplified) motion sequence equals the
    consensus sequence; `disagreeing` names the others; `support[k]` counts the trials that
    contain consensus segment k; `distances` is each trial's edit distance to the consensus.
    """

    agreement: float
    disagreeing: tuple[str, ...]
    support: tuple[int, ...]
    distances: tuple[int, ...]


@dataclass(frozen=True)
class ConsensusInfo:
    """Where a consensus gist came from: the trials, the method and per-finger agreement."""

    trials: tuple[str, ...]
    fingers: dict[str, FingerConsensus]
    min_fraction: float
    method: str = "medoid-lcs-majority"


@dataclass(frozen=True)
class ActionGist:
    """Per-finger meta-motion labels of one recording (or the consensus of several)."""

    fingers: dict[str, FingerGist]
    params: GistParams
    rate_hz: float
    source: str | None = None
    consensus: ConsensusInfo | None = field(default=None)

    def __post_init__(self) -> None:
        validate.number(self.rate_hz, "rate_hz", *RATE_RANGE_HZ, unit="Hz")
        lengths = {f.labels.size for f in self.fingers.values()}
        if len(lengths) > 1:
            raise ValueError(f"fingers have different lengths: {sorted(lengths)}")

    @property
    def n_frames(self) -> int:
        return next(iter(self.fingers.values())).labels.size if self.fingers else 0

    def slice(self, start: int, end: int) -> ActionGist:
        """The gist of frames [start, end) (e.g. only the twist phase of a demonstration)."""
        if not 0 <= start < end <= self.n_frames:
            raise ValueError(f"need 0 <= start < end <= {self.n_frames}, got [{start}, {end})")
        fingers = {name: FingerGist(f.labels[start:end].copy()) for name, f in self.fingers.items()}
        return ActionGist(fingers, self.params, self.rate_hz, self.source, self.consensus)

    def to_dict(self) -> dict[str, Any]:
        """The JSON document (schema in the README): labels stored as segments."""
        doc: dict[str, Any] = {
            "schema": SCHEMA,
            "version": SCHEMA_VERSION,
            "source": self.source,
            "rate_hz": self.rate_hz,
            "n_frames": self.n_frames,
            "params": self.params._asdict(),
            "fingers": {
                name: {"segments": [list(s) for s in f.segments]} for name, f in self.fingers.items()
            },
            "consensus": None,
        }
        if self.consensus is not None:
            c = self.consensus
            doc["consensus"] = {
                "method": c.method,
                "min_fraction": c.min_fraction,
                "trials": list(c.trials),
                "fingers": {
                    name: {
                        "agreement": fc.agreement,
                        "disagreeing": list(fc.disagreeing),
                        "support": list(fc.support),
                        "distances": list(fc.distances),
                    }
                    for name, fc in c.fingers.items()
                },
            }
        return doc

    @classmethod
    def from_dict(cls, doc: dict[str, Any], where: str | None = None) -> ActionGist:
        """Inverse of `to_dict`; InputError (a GistSimError) names the bad field (and file `where`)."""
        try:
            return cls._from_checked_dict(doc)
        except InputError as error:
            raise InputError(f"{where + ': ' if where else ''}not a valid gist document: {error}") from None

    @classmethod
    def _from_checked_dict(cls, doc: object) -> ActionGist:
        doc = validate.mapping(doc, "the document")
        if doc.get("schema") != SCHEMA:
            raise InputError(f"'schema' is {doc.get('schema')!r:.60}, expected {SCHEMA!r}")
        doc = validate.mapping(doc, "the document", ("version", "n_frames", "rate_hz", "params", "fingers"))
        validate.whole(doc["version"], "version", SCHEMA_VERSION, SCHEMA_VERSION)
        n_frames = validate.whole(doc["n_frames"], "n_frames", 0, MAX_FRAMES)
        rate_hz = validate.number(doc["rate_hz"], "rate_hz", *RATE_RANGE_HZ, unit="Hz")
        params = validate.from_fields(GistParams, doc["params"], "params", check=_check_params)
        fingers = {}
        for name, finger in validate.mapping(doc["fingers"], "fingers").items():
            finger = validate.mapping(finger, f"fingers.{name}", ("segments",))
            fingers[name] = FingerGist.from_segments(finger["segments"], n_frames, name)
        consensus = None if doc.get("consensus") is None else _consensus_info(doc["consensus"], "consensus")
        source = validate.text(doc.get("source"), "source", optional=True)
        return cls(fingers, params, rate_hz, source, consensus)

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the JSON document atomically (no partial file on failure)."""
        write_atomically(Path(path), lambda p: p.write_text(json.dumps(self.to_dict()) + "\n"))

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> ActionGist:
        """Read a gist JSON file; InputError (a GistSimError) names the file and the problem."""
        return cls.from_dict(validate.read_json(path, "gist file"), str(path))


def _consensus_info(data: object, where: str) -> ConsensusInfo:
    """The `consensus` object of a gist document, every field checked."""
    data = validate.mapping(data, where, ("trials", "fingers", "min_fraction", "method"))
    trials = validate.each(validate.text, data["trials"], f"{where}.trials")
    fingers = {}
    for name, info in validate.mapping(data["fingers"], f"{where}.fingers").items():
        at = f"{where}.fingers.{name}"
        info = validate.mapping(info, at, ("agreement", "disagreeing", "support", "distances"))
        fingers[name] = FingerConsensus(
            validate.number(info["agreement"], f"{at}.agreement", 0.0, 1.0),
            validate.each(validate.text, info["disagreeing"], f"{at}.disagreeing"),
            validate.each(validate.whole, info["support"], f"{at}.support", 0, len(trials)),
            validate.each(validate.whole, info["distances"], f"{at}.distances", 0, MAX_FRAMES),
        )
    return ConsensusInfo(
        trials=trials,
        fingers=fingers,
        min_fraction=validate.number(data["min_fraction"], f"{where}.min_fraction", 0.0, 1.0, lo_open=True),
        method=validate.text(data["method"], f"{where}.method"),
    )


def _checked_segments(segments: Sequence[Any], n_frames: int, where: str) -> list[Segment]:
    """Segments must be [motion 1..9, start, end] of whole numbers tiling [0, n_frames) in order."""
    checked = []
    for k, segment in enumerate(segments):
        at = f"{where}segment {k}"
        checked.append(
            Segment(*(validate.whole(x, at, 0, MAX_FRAMES) for x in validate.sequence(segment, at, 3)))
        )
    position = 0
    for s in checked:
        if not 1 <= s.motion <= IDLE or s.start != position or s.end <= s.start:
            raise InputError(f"{where}bad segment {list(s)} at frame {position}")
        position = s.end
    if position != n_frames:
        raise InputError(f"{where}segments end at frame {position}, n_frames is {n_frames}")
    return checked


def extract(
    recording: GloveRecording,
    channel_map: ChannelMap | None = None,
    sigma: float = 5.0,
    eps: float = 0.05,
    threshold: float = 0.9,
    window: int = 20,
    deadband: float = 0.0,
) -> ActionGist:
    """The action gist of a recording: `extract_finger` for each of the five fingers."""
    params = _check_params(GistParams(sigma, eps, threshold, window, deadband))
    channel_map = channel_map or recording.channel_map
    fingers = {
        name: FingerGist(extract_finger(recording.finger_values(name, channel_map), *params))
        for name in FINGERS
    }
    source = None if recording.source is None else str(recording.source)
    return ActionGist(fingers, params, float(recording.rate_hz), source)


# --------------------------------------------------------------------------------------------
# Consensus over trials (paper Sec. 5: "find the popular action gist").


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
    n_frames = max(n_frames, len(merged))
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
    """
    if not gists:
        raise GistSimError("consensus needs at least one gist")
    if not 0 < min_fraction < 1:
        raise GistSimError(f"min_fraction must lie in (0, 1), got {min_fraction}")
    names = _trial_names(gists)
    first = gists[0]
    for name, g in zip(names, gists, strict=True):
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
    n_frames = int(np.round(np.median([g.n_frames for g in gists])))
    fingers: dict[str, FingerGist] = {}
    infos: dict[str, FingerConsensus] = {}
    for finger in first.fingers:
        trials = [simplify(g.fingers[finger].segments, g.n_frames, min_fraction) for g in gists]
        fingers[finger], infos[finger] = _finger_consensus(trials, names, n_frames)
    info = ConsensusInfo(trials=names, fingers=infos, min_fraction=min_fraction)
    return ActionGist(fingers, first.params, first.rate_hz, None, info)
