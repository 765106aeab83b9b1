"""The ground truth of a trial: the meta motion (1-9) the *intended* motion has on every frame.

It is found with the extractor's own sign conventions (issue 2, Sec. 3) on the noise-free
channel values through the default `CYBERGLOVE_MAP`: it is what the gist should be, not what a
method finds. `GroundTruth` holds it with the phases and is the `.truth.json` document.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gist_sim import gist, glove, validate
from gist_sim.demo.plan import PHASES
from gist_sim.demo.sensor import SensorModel
from gist_sim.demo.variants import PAPER, VARIANTS
from gist_sim.errors import GistSimError
from gist_sim.gist import IDLE, Segment, kinetic_motions, runs
from gist_sim.glove import FINGERS

#: A node whose intended steps (counts per frame) are all below this holds rounding residue, not
#: motion: a few units in the last place of values up to 255 counts (2.8e-14 each).
STILL_COUNTS = 1e-13


def classify_velocities(v: np.ndarray) -> np.ndarray:
    """Meta motion 1-9 of every node from its (N, 4) v1..v4 differences, by signs alone.

    The extractor's own per-node conditions (`gist.kinetic_intensities`, Eq. 1 and Fig. 3:
    open/close from v2, or v1 where v2 = 0; the (v3, v4) quadrant with inclusive bounds, the
    smaller motion winning a tie) and its idle test (all four zero). A node that moves but
    neither opens nor closes has no kinetic label of its own: 0 is returned there.
    """
    diffs = np.asarray(v, dtype=np.float64).T
    labels = gist.kinetic_labels(gist.kinetic_intensities(diffs, gist.GistParams().eps))
    return np.where(gist.idle_indicator(diffs, 0.0), IDLE, labels).astype(np.int64)


def truth_labels(intended: np.ndarray) -> np.ndarray:
    """Per-frame ground truth of one finger from its intended (N, 4) v1..v4 values.

    Node i = frame i with v_i = x_i - x_{i-1}; frame 0 takes the label of frame 1. Frames
    that move without opening or closing take the label of the nearest frame of the same
    movement that does; a movement with none is idle.
    """
    steps = np.diff(intended, axis=0)
    # the last node of a primitive can hold 1e-6 of a frame of it: steps of 1e-17 counts, which
    # the subtraction leaves as 0 or +-1e-14 by rounding alone, and whose signs must not pick a
    # label. Such a node is still; one with a larger step keeps all four signs (a primitive's
    # first node moves a channel by as little as 4e-13 counts, with the primitive's signs).
    steps[np.abs(steps).max(axis=1) < STILL_COUNTS] = 0.0
    node = classify_velocities(steps)
    labels = np.concatenate([node[:1], node])
    moving = labels != IDLE
    starts = np.flatnonzero(np.diff(np.concatenate([[0], moving.astype(int)])) == 1)
    ends = np.flatnonzero(np.diff(np.concatenate([moving.astype(int), [0]])) == -1) + 1
    for a, b in zip(starts, ends, strict=True):
        run = labels[a:b]
        known = np.flatnonzero(run != 0)
        if len(known) == 0:
            run[:] = IDLE
            continue
        nearest = known[np.argmin(np.abs(np.arange(b - a)[:, None] - known[None, :]), axis=1)]
        run[:] = run[nearest]
    return labels


#: The keys of a `.truth.json` document (`GroundTruth.to_json`).
#: What a truth file's `format` and `version` say (both optional on reading; another value is refused).
TRUTH_FORMAT, TRUTH_VERSION = "gist-sim-demo-truth", 1
TRUTH_KEYS = ("format", "version", "cap", "trial", "cap_diameter_mm", "rate_hz", "seed", "n_frames",
              "n_strokes", "little_drifts", "variant", "sensor_model", "phases", "fingers")  # fmt: skip


def _phases(value: object, n: int, source: str) -> tuple[tuple[str, int, int], ...]:
    """The demonstrator's phases `PHASES` in order, each [name, start, end) starting where the one
    before ends, from frame 0 to `n`: what `phase_range` and `phase_of_frames` rely on."""
    items = validate.sequence(value, f"{source}: phases", len(PHASES))
    phases, frame = [], 0
    for k, (phase, name) in enumerate(zip(items, PHASES, strict=True)):
        at = f"{source}: phases[{k}]"
        found, start, end = validate.sequence(phase, at, 3)
        validate.choice(found, f"{at}[0]", (name,))
        start, end = validate.whole(start, f"{at}[1]", 0, n), validate.whole(end, f"{at}[2]", 0, n)
        if start != frame or end < start:
            raise validate.InputError(
                f"{at}: {name} is [{start}, {end}); it must start at frame {frame}, where the phase "
                "before ends, and end no earlier"
            )
        if name == "twist" and end == start:  # the replay, the refiner and the evaluation cut it out
            raise validate.InputError(f"{at}: twist is [{start}, {end}), empty; it must hold a frame")
        phases.append((name, start, end))
        frame = end
    if frame != n:
        raise validate.InputError(f"{source}: the phases end at frame {frame}, the recording at {n}")
    return tuple(phases)


@dataclass(frozen=True)
class GroundTruth:
    """What a trial should be labelled: per finger the intended meta motion of every frame, and
    the phases as (name, start, end) frame ranges covering the recording."""

    labels: dict[str, np.ndarray]
    phases: tuple[tuple[str, int, int], ...]
    rate_hz: float
    cap: int | None
    trial: int | None
    cap_diameter_mm: float
    seed: int | None
    n_strokes: int
    little_drifts: bool
    sensor_model: SensorModel = field(default_factory=SensorModel)
    variant: str = PAPER

    @property
    def n_frames(self) -> int:
        return int(len(next(iter(self.labels.values()))))

    def segments(self, finger: str) -> list[Segment]:
        """`finger`'s truth as maximal runs of one motion (motion, start, end), half-open."""
        return runs(self.labels[finger])

    def phase_range(self, name: str) -> tuple[int, int]:
        """The half-open frame range of phase `name` (e.g. "twist": what the transfer executes)."""
        for phase, start, end in self.phases:
            if phase == name:
                return start, end
        raise GistSimError(f"no phase {name!r}; the phases are {', '.join(PHASES)}")

    def phase_of_frames(self) -> np.ndarray:
        """The phase name of every frame."""
        names = np.empty(self.n_frames, dtype=object)
        for phase, start, end in self.phases:
            names[start:end] = phase
        return names

    def twist_motions(self, finger: str) -> list[int]:
        """The demonstrated twist of `finger`: its truth's kinetic motions in the twist phase
        (equal neighbours merged; empty for a finger held still)."""
        start, end = self.phase_range("twist")
        return kinetic_motions(self.labels[finger][start:end])

    def to_json(self) -> dict:
        """The `.truth.json` document; `variant` only for a twist other than the paper's."""
        variant = {} if self.variant == PAPER else {"variant": self.variant}
        return {
            "format": TRUTH_FORMAT,
            "version": TRUTH_VERSION,
            "cap": self.cap,
            "trial": self.trial,
            "cap_diameter_mm": self.cap_diameter_mm,
            "rate_hz": self.rate_hz,
            "seed": self.seed,
            "n_frames": self.n_frames,
            "n_strokes": self.n_strokes,
            "little_drifts": self.little_drifts,
            **variant,
            "sensor_model": self.sensor_model.to_json(),
            "phases": [list(p) for p in self.phases],
            "fingers": {f: [list(s) for s in self.segments(f)] for f in FINGERS},
        }

    @classmethod
    def from_json(cls, data: dict, source: str = "truth") -> GroundTruth:
        """Inverse of `to_json`; every field is checked and a bad one named (InputError)."""
        data = validate.mapping(data, source, ("n_frames", "fingers", "phases", "rate_hz", "cap_diameter_mm"),
                                only=TRUTH_KEYS)  # fmt: skip
        if data.get("format", TRUTH_FORMAT) != TRUTH_FORMAT:
            got = f"{data['format']!r:.60}"
            raise validate.InputError(f"{source}: format must be {TRUTH_FORMAT!r}, got {got}")
        validate.whole(data.get("version", TRUTH_VERSION), f"{source}: version", TRUTH_VERSION, TRUTH_VERSION)
        n = validate.whole(data["n_frames"], f"{source}: n_frames", 1, glove.MAX_FRAMES)
        fingers = validate.mapping(data["fingers"], f"{source}: fingers", FINGERS, only=FINGERS)
        try:
            labels = {f: gist.FingerGist.from_segments(fingers[f], n, f).labels for f in FINGERS}
        except validate.InputError as error:
            raise validate.InputError(f"{source}: {error}") from None
        phases = _phases(data["phases"], n, source)
        optional = {key: data.get(key) for key in ("cap", "trial", "seed")}
        for key, value in optional.items():
            if value is not None:
                validate.whole(value, f"{source}: {key}", 0, 2**63 - 1)
        rate_hz = validate.number(data["rate_hz"], f"{source}: rate_hz", *glove.RATE_RANGE_HZ, unit="Hz")
        sensor = validate.from_fields(SensorModel, data.get("sensor_model", {}), f"{source}: sensor_model")
        if "sensor_model" in data and sensor.rate_hz != rate_hz:  # one recording, one rate
            raise validate.InputError(
                f"{source}: sensor_model.rate_hz is {sensor.rate_hz:g} Hz but rate_hz {rate_hz:g} Hz; "
                "make them agree"
            )
        return cls(
            labels=labels,
            phases=tuple(phases),
            rate_hz=rate_hz,
            cap_diameter_mm=validate.number(
                data["cap_diameter_mm"], f"{source}: cap_diameter_mm", 1.0, 1000.0
            ),
            n_strokes=validate.whole(data.get("n_strokes", 1), f"{source}: n_strokes", 0, n),
            little_drifts=validate.flag(data.get("little_drifts", False), f"{source}: little_drifts"),
            sensor_model=sensor,
            variant=validate.choice(data.get("variant", PAPER), f"{source}: variant", tuple(VARIANTS)),
            **optional,
        )
