"""The gist types and their JSON document: segments, per-finger gists, consensus info, `ActionGist`.

A gist records the preset that extracted it and every parameter. Robust gists also carry,
per segment, which of the axes v3 and v4 the motion determined and its evidence margin, and
per finger the confidence and the noise floors (see `gist_sim.gist.robust`); paper gists
leave those None. Loaded documents are checked field by field through `gist_sim.validate`.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from gist_sim import validate
from gist_sim.files import write_atomically
from gist_sim.gist.paper import IDLE
from gist_sim.gist.params import PRESETS, Params, check_preset
from gist_sim.gist.robust_segments import finger_confidence
from gist_sim.glove import FINGERS, MAX_FRAMES, RATE_RANGE_HZ
from gist_sim.validate import InputError

#: Version of the JSON schema written by `ActionGist.save` (1: no preset, always the paper's).
SCHEMA = "gist-sim/action-gist"
SCHEMA_VERSION = 2
#: The keys of a gist document and of each finger's object (`to_dict`); any other is refused.
DOCUMENT_KEYS = (
    "schema", "version", "preset", "source", "rate_hz", "n_frames", "params", "fingers", "consensus",
)  # fmt: skip
FINGER_KEYS = ("segments", "axes_determined", "margins", "confidence", "noise_floor")


class Segment(NamedTuple):
    """A maximal run of one motion over the half-open frame range [start, end)."""

    motion: int
    start: int
    end: int


def runs(labels: np.ndarray) -> list[Segment]:
    """Maximal runs of equal labels as half-open ranges."""
    if labels.size == 0:
        return []
    edges = np.flatnonzero(labels[1:] != labels[:-1]) + 1
    starts = np.concatenate(([0], edges))
    ends = np.concatenate((edges, [labels.size]))
    return [Segment(int(labels[s]), int(s), int(e)) for s, e in zip(starts, ends, strict=True)]


def kinetic_motions(sequence: Iterable[int]) -> list[int]:
    """A motion (or frame label) sequence without idle, equal neighbours merged."""
    out: list[int] = []
    for m in sequence:
        if m != IDLE and (not out or out[-1] != m):
            out.append(int(m))
    return out


def _check_labels(labels: np.ndarray) -> None:
    """Refuse labels that are not a sequence of meta motions 1-9 (the policy indexes its sign
    table with them: 0 ran as idle, -1 as motion 8, 10 or NaN failed on an index)."""
    if labels.ndim != 1 or labels.dtype.kind not in "iuf":
        raise InputError(f"a finger's labels must be one sequence of meta motions 1 to {IDLE}, "
                         f"got {labels.dtype} of shape {labels.shape}")  # fmt: skip
    if not labels.size:
        return
    whole = labels.dtype.kind != "f" or bool(np.all(labels == np.floor(labels)))
    if not (whole and labels.min() >= 1 and labels.max() <= IDLE):
        wrong = labels[~((labels >= 1) & (labels <= IDLE) & (labels == np.floor(labels)))]
        raise InputError(f"a finger's labels must be meta motions 1 to {IDLE}, got {wrong[0]:g}")


@dataclass(frozen=True, eq=False)
class FingerGist:
    """One finger's labels (N,) and their segments, with the robust preset's extras (else None).

    `axes_determined` ((v3, v4) per segment) and `margins` (per segment) follow `segments`;
    `confidence` is NaN for a finger that never moves; `noise_floor` holds v1..v4's floors.
    """

    labels: np.ndarray
    axes_determined: tuple[tuple[bool, bool], ...] | None = None
    margins: tuple[float, ...] | None = None
    confidence: float | None = None
    noise_floor: tuple[float, float, float, float] | None = None

    def __post_init__(self) -> None:
        _check_labels(np.asarray(self.labels))
        for name in ("axes_determined", "margins"):
            values = getattr(self, name)
            if values is not None and len(values) != len(self.segments):
                raise InputError(f"{name} has {len(values)} entries for {len(self.segments)} segments")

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

    def cut(self, start: int, end: int) -> FingerGist:
        """Frames [start, end); the segments it overlaps keep their extras (those of the whole
        segment), and a confidence becomes that of the kept part (`robust_segments.finger_confidence`
        over the kept segments' frames inside the window)."""
        keep = [k for k, s in enumerate(self.segments) if s.end > start and s.start < end]
        per_segment = {
            name: None if values is None else tuple(values[k] for k in keep)
            for name, values in (("axes_determined", self.axes_determined), ("margins", self.margins))
        }
        confidence = self.confidence
        if confidence is not None and self.margins is not None:
            kept = [self.segments[k] for k in keep]
            lengths = [min(s.end, end) - max(s.start, start) for s in kept]
            confidence = finger_confidence([s.motion for s in kept], lengths, per_segment["margins"])
        return dataclasses.replace(
            self, labels=self.labels[start:end].copy(), confidence=confidence, **per_segment
        )

    def to_dict(self) -> dict[str, Any]:
        """The finger's JSON object: segments, and the extras that are set (NaN confidence as null)."""
        doc: dict[str, Any] = {"segments": [list(s) for s in self.segments]}
        if self.axes_determined is not None:
            doc["axes_determined"] = [list(axes) for axes in self.axes_determined]
        if self.margins is not None:
            doc["margins"] = list(self.margins)
        if self.confidence is not None:
            doc["confidence"] = None if math.isnan(self.confidence) else self.confidence
        if self.noise_floor is not None:
            doc["noise_floor"] = list(self.noise_floor)
        return doc

    @classmethod
    def from_dict(cls, data: object, n_frames: int, name: str) -> FingerGist:
        """Inverse of `to_dict`; InputError names the finger and the bad field."""
        at = f"fingers.{name}"
        data = validate.mapping(data, at, ("segments",), only=FINGER_KEYS)
        finger = cls.from_segments(data["segments"], n_frames, name)
        extras: dict[str, Any] = {}
        if "axes_determined" in data:
            extras["axes_determined"] = validate.each(_axes, data["axes_determined"], f"{at}.axes_determined")
        if "margins" in data:
            extras["margins"] = validate.each(
                validate.number, data["margins"], f"{at}.margins", -math.inf, 1.0
            )
        if "confidence" in data:  # null is NaN: a finger that never moves
            value = data["confidence"]
            extras["confidence"] = (
                math.nan if value is None else validate.number(value, f"{at}.confidence", hi=1.0)
            )
        if "noise_floor" in data:
            floors = validate.sequence(data["noise_floor"], f"{at}.noise_floor", 4)
            extras["noise_floor"] = validate.each(validate.number, floors, f"{at}.noise_floor", 0.0)
        try:
            return dataclasses.replace(finger, **extras)
        except InputError as error:
            raise InputError(f"{at}: {error}") from None

    def __eq__(self, other: object) -> bool:
        """Same labels and extras (a NaN confidence equals a NaN confidence)."""
        return (
            isinstance(other, FingerGist)
            and np.array_equal(self.labels, other.labels)
            and (self.axes_determined, self.margins, self.noise_floor)
            == (other.axes_determined, other.margins, other.noise_floor)
            and _same(self.confidence, other.confidence)
        )

    __hash__ = None  # type: ignore[assignment]


def _axes(value: object, where: str) -> tuple[bool, bool]:
    """A segment's [v3, v4] determined flags."""
    v3, v4 = (validate.flag(x, where) for x in validate.sequence(value, where, 2))
    return v3, v4


def _same(a: float | None, b: float | None) -> bool:
    return a == b or (a is not None and b is not None and math.isnan(a) and math.isnan(b))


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
    """Per-finger meta-motion labels of one recording (or the consensus of several).

    `params` are the parameters of `preset` ("paper": `GistParams`, "robust": `RobustParams`).
    """

    fingers: dict[str, FingerGist]
    params: Params
    rate_hz: float
    source: str | None = None
    consensus: ConsensusInfo | None = field(default=None)
    preset: str = "paper"

    def __post_init__(self) -> None:
        validate.number(self.rate_hz, "rate_hz", *RATE_RANGE_HZ, unit="Hz")
        kind = PRESETS[check_preset(self.preset)][0]
        if type(self.params) is not kind:
            raise ValueError(
                f"preset {self.preset!r} takes {kind.__name__}, got {type(self.params).__name__}"
            )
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
        fingers = {name: f.cut(start, end) for name, f in self.fingers.items()}
        return dataclasses.replace(self, fingers=fingers)

    def to_dict(self) -> dict[str, Any]:
        """The JSON document (schema in docs/gist.md): labels stored as segments."""
        doc: dict[str, Any] = {
            "schema": SCHEMA,
            "version": SCHEMA_VERSION,
            "preset": self.preset,
            "source": self.source,
            "rate_hz": self.rate_hz,
            "n_frames": self.n_frames,
            "params": self.params._asdict(),
            "fingers": {name: f.to_dict() for name, f in self.fingers.items()},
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
        """Inverse of `to_dict`; InputError (a GistSimError) names the bad field (and file `where`).

        Version-1 documents (no preset) load as the paper preset.
        """
        try:
            return cls._from_checked_dict(doc)
        except InputError as error:
            raise InputError(f"{where + ': ' if where else ''}not a valid gist document: {error}") from None

    @classmethod
    def _from_checked_dict(cls, doc: object) -> ActionGist:
        doc = validate.mapping(doc, "the document")
        if "schema" not in doc:  # it said "'schema' is None"
            raise InputError(f"missing key 'schema' ({SCHEMA!r}): is it a gist that gist-sim extract wrote?")
        if doc["schema"] != SCHEMA:
            raise InputError(f"'schema' is {doc['schema']!r:.60}, expected {SCHEMA!r}")
        doc = validate.mapping(doc, "the document", ("version", "n_frames", "rate_hz", "params", "fingers"),
                               only=DOCUMENT_KEYS)  # fmt: skip
        version = validate.whole(doc["version"], "version", 1, SCHEMA_VERSION)
        preset = "paper"
        if version > 1:
            preset = check_preset(validate.mapping(doc, "the document", ("preset",))["preset"])
        n_frames = validate.whole(doc["n_frames"], "n_frames", 1, MAX_FRAMES)  # a gist of nothing is no gist
        rate_hz = validate.number(doc["rate_hz"], "rate_hz", *RATE_RANGE_HZ, unit="Hz")
        kind, check = PRESETS[preset]
        if version > 1:  # a version-2 document records every parameter: a missing one is not today's default
            validate.mapping(doc["params"], "params", kind._fields)
        params = validate.from_fields(kind, doc["params"], "params", check=check)
        named = validate.mapping(doc["fingers"], "fingers", FINGERS)
        unknown = sorted(set(named) - set(FINGERS))
        if unknown:
            raise InputError(f"fingers: unknown finger {unknown[0]!r:.40}; a gist has {', '.join(FINGERS)}")
        fingers = {name: FingerGist.from_dict(named[name], n_frames, name) for name in FINGERS}
        consensus = None if doc.get("consensus") is None else _consensus_info(doc["consensus"], "consensus")
        source = validate.text(doc.get("source"), "source", optional=True)
        return cls(fingers, params, rate_hz, source, consensus, preset)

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
