"""Each group's joint travel over the executed gist, on a quantised lattice, and its JSON form."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gist_sim import validate
from gist_sim.errors import GistSimError
from gist_sim.glove import FINGERS
from gist_sim.policy.motions import GROUPS

DEFAULT_QUANTUM_DEG = 0.5
#: The default travel of every group over the executed gist: 40 quanta = 20 deg (the 0.5 deg per
#: 20 ms tick of the per-tick policy over a typical 40 kinetic ticks).
DEFAULT_TRAVEL_QUANTA = 40

#: Lattice quanta accepted (deg): 1e-4 deg is far below any joint's resolution, 10 deg a coarse step.
QUANTUM_RANGE_DEG: tuple[float, float] = (1e-4, 10.0)
#: Largest travel per group over a gist (deg): a joint range is at most ~180 deg, a gist may open
#: and close a digit several times, and the refiner's lattice tops out at 200 deg; the bound keeps
#: quanta counts far inside int64.
MAX_TRAVEL_DEG = 1000.0


@dataclass(frozen=True)
class StepMagnitudes:
    """Per digit and group, the joint travel over the executed gist, on a quantised lattice.

    `quanta[f, g]` is a non-negative integer count of `quantum_deg`; zero switches a group off.
    Rows follow `FINGERS`, columns `GROUPS`. The travel is the path the group's target moves
    while its digit executes kinetic motions (each tick by travel / the digit's kinetic ticks,
    with that tick's motion's sign), not a per-tick step: it does not depend on the timing.
    """

    quanta: np.ndarray
    quantum_deg: float = DEFAULT_QUANTUM_DEG

    def __post_init__(self) -> None:
        quanta = np.asarray(self.quanta)
        if quanta.shape != (len(FINGERS), len(GROUPS)) or quanta.dtype.kind not in "biuf":
            raise GistSimError(
                f"step magnitudes need shape (5, 3) of numbers, got {quanta.shape} {quanta.dtype}"
            )
        if not np.all(np.isfinite(quanta)) or np.any(quanta < 0) or np.any(quanta != np.round(quanta)):
            raise GistSimError("step magnitudes must be non-negative whole numbers of quanta")
        quantum = validate.number(self.quantum_deg, "quantum_deg", *QUANTUM_RANGE_DEG, unit="deg")
        largest = float(quanta.max()) * quantum
        if largest > MAX_TRAVEL_DEG:
            raise GistSimError(
                f"a travel of {largest:g} deg; a group may travel at most {MAX_TRAVEL_DEG:g} deg over a gist"
            )
        object.__setattr__(self, "quanta", quanta.astype(np.int64))
        object.__setattr__(self, "quantum_deg", quantum)

    def __eq__(self, other: object) -> bool:
        """Equal travels on an equal lattice (the generated `==` compared arrays and raised)."""
        if not isinstance(other, StepMagnitudes):
            return NotImplemented
        return self.quantum_deg == other.quantum_deg and np.array_equal(self.quanta, other.quanta)

    def __hash__(self) -> int:
        return hash((self.quantum_deg, self.quanta.tobytes()))

    @classmethod
    def uniform(cls, quanta: int, quantum_deg: float = DEFAULT_QUANTUM_DEG) -> StepMagnitudes:
        return cls(np.full((len(FINGERS), len(GROUPS)), quanta), quantum_deg)

    @classmethod
    def default(cls) -> StepMagnitudes:
        """Every group at `DEFAULT_TRAVEL_QUANTA`: where refinement starts, and the fallback."""
        return cls.uniform(DEFAULT_TRAVEL_QUANTA)

    @classmethod
    def from_degrees(cls, degrees: np.ndarray, quantum_deg: float = DEFAULT_QUANTUM_DEG):
        """The nearest lattice point to travels given in degrees (negatives clip to 0)."""
        quanta = np.round(np.clip(np.asarray(degrees, float), 0.0, None) / quantum_deg)
        return cls(quanta, quantum_deg)

    def without(self, groups: Iterable[tuple[str, str]]) -> StepMagnitudes:
        """These magnitudes with no travel on `groups`, (digit, group) pairs such as ("ring", "v3")."""
        quanta = self.quanta.copy()
        for digit, group in groups:
            quanta[FINGERS.index(digit), GROUPS.index(group)] = 0
        return StepMagnitudes(quanta, self.quantum_deg)

    def scaled(self, digits: Iterable[str], gain: float) -> StepMagnitudes:
        """These magnitudes with every travel of `digits` times `gain`, on the nearest lattice point."""
        degrees = self.degrees.astype(float)
        rows = [FINGERS.index(digit) for digit in digits]
        degrees[rows] *= validate.number(gain, "gain", 0.0)
        return StepMagnitudes.from_degrees(degrees, self.quantum_deg)

    @property
    def degrees(self) -> np.ndarray:
        """(5, 3) travel over the executed gist in degrees."""
        return self.quanta * self.quantum_deg

    def to_dict(self) -> dict:
        """`{"quantum_deg": q, "travel_deg": {finger: {group: deg}}}` (JSON-ready)."""
        per_finger = {
            f: {g: float(self.degrees[i, j]) for j, g in enumerate(GROUPS)} for i, f in enumerate(FINGERS)
        }
        return {"quantum_deg": self.quantum_deg, "travel_deg": per_finger}

    @classmethod
    def from_dict(cls, data: Mapping, where: str = "step magnitudes") -> StepMagnitudes:
        """Inverse of `to_dict`; every travel must be a finite number in [0, MAX_TRAVEL_DEG] deg and
        a whole number of quanta.

        Files of the per-tick policy (`degrees_per_tick`) are refused: a step per tick has no
        travel until a gist's timing is fixed, which is what the travel removes.
        """
        if isinstance(data, Mapping) and "degrees_per_tick" in data and "travel_deg" not in data:
            raise GistSimError(
                f"{where} holds degrees per tick, the unit before travel per gist: "
                "refine again (scripts/refine_gist.py) or give travel_deg"
            )
        data = validate.mapping(data, where, ("travel_deg",), only=("quantum_deg", "travel_deg"))
        quantum = validate.number(
            data.get("quantum_deg", DEFAULT_QUANTUM_DEG),
            f"{where}: quantum_deg",
            *QUANTUM_RANGE_DEG,
            unit="deg",
        )
        table = validate.mapping(data["travel_deg"], f"{where}: travel_deg", FINGERS, only=FINGERS)
        degrees = np.empty((len(FINGERS), len(GROUPS)))
        for i, finger in enumerate(FINGERS):
            at = f"{where}: travel_deg.{finger}"
            travels = validate.mapping(table[finger], at, GROUPS, only=GROUPS)
            for j, group in enumerate(GROUPS):
                degrees[i, j] = validate.number(
                    travels[group], f"{at}.{group}", 0.0, MAX_TRAVEL_DEG, unit="deg"
                )
                steps = degrees[i, j] / quantum  # 0.2 deg at 0.5 was rounded to 0: the group switched off
                if abs(steps - round(steps)) > 1e-6 * max(1.0, steps):
                    raise validate.InputError(
                        f"{at}.{group} is {degrees[i, j]:g} deg, not a whole number of quantum_deg "
                        f"{quantum:g} deg: give a multiple of it"
                    )
        return cls.from_degrees(degrees, quantum)

    @classmethod
    def load(cls, path: str | Path) -> StepMagnitudes:
        """Read magnitudes from a JSON file: either their own dict or a refiner output holding them."""
        return cls.from_document(validate.read_json(path, "step magnitudes file"), str(path))

    @classmethod
    def from_document(cls, data: object, where: str) -> StepMagnitudes:
        """Magnitudes from a parsed JSON document: their own dict or a record holding them."""
        if isinstance(data, dict) and "magnitudes" in data:
            return cls.from_dict(data["magnitudes"], f"{where}: magnitudes")
        return cls.from_dict(data, where)
