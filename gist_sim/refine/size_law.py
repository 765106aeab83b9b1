"""The size law: each group's travel as a power of the cap diameter, and its record.

A fingertip on the rim must travel about r * theta to turn the cap by theta, and a joint moves
the tip by its travel times a lever of fixed length, so a group's travel grows about in
proportion to the diameter. The law is travel_fg(D) = k_fg (D / 55 mm)^p_f: per digit and group
the travel at 55 mm, and per digit an exponent, which starts at p = 1 (r * theta) and is refined
with the k's (`refine_law`). The pre-grasp is the scene's for every size: its tip
targets sit on the rim and the finger spacing is an arc length, so it already follows the
diameter. Its declared tunables are not functions of D: the search kept them at their
defaults on every table cap, the polish chose a 1 mm lighter squeeze for caps 2 and 3 only, and
a squeeze that varies with D wins no untabled size (docs/transfer.md, the size law).

A record names the gist the law was refined for (`gist_sim.signature.GistName`) and the
extractor preset: `data/refined/size_law.json` for the paper's common twist (cap 3's gist), and
`size_law_capN.json` for another table cap's gist (`law_path`; `law_files` lists them, `law_for`
picks a gist's). The replay uses a gist's law for `--cap-diameter`, and `--refine` starts from it.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gist_sim import validate
from gist_sim.errors import GistSimError
from gist_sim.gist import PRESETS
from gist_sim.glove import FINGERS
from gist_sim.grasp import GraspParams
from gist_sim.policy import DEFAULT_TIMING, PolicyTiming, StepMagnitudes
from gist_sim.refine.record import REFINED_DIR, read_gist_source
from gist_sim.scene import DIAMETER_RANGE_MM
from gist_sim.signature import GistName, name_of

#: The diameter the law's travels are given at (cap 3, where the default travel was set).
REFERENCE_MM = 55.0
#: Exponents the law accepts: 1 is r * theta; at 4 a travel at 25 mm is a twentieth of the one at
#: 55 mm (the refined thumb barely moves on small caps), at 80 mm 4.5 times it.
EXPONENT_RANGE: tuple[float, float] = (0.0, 4.0)
LAW_FORMAT = "gist-sim-size-law"
LAW_VERSION = 1
#: The committed law of the paper's common twist (the gist of cap 3's trial), the default law.
LAW_PATH = REFINED_DIR / "size_law.json"


@dataclass(frozen=True)
class SizeLaw:
    """travel_fg(D) = `travel` (at `REFERENCE_MM`) x (D / REFERENCE_MM) ** `exponents[f]`, for the
    gist `gist` (extracted with `preset`)."""

    travel: StepMagnitudes
    exponents: tuple[float, ...]  # per digit, in `FINGERS` order
    gist: GistName
    preset: str
    timing: PolicyTiming = DEFAULT_TIMING
    grasp: GraspParams = GraspParams()
    demo: Path | None = None  # the demonstration whose gist it was refined on (replayed by default)

    def __post_init__(self) -> None:
        if len(self.exponents) != len(FINGERS):
            raise GistSimError(f"a size law needs {len(FINGERS)} exponents, got {len(self.exponents)}")
        for finger, exponent in zip(FINGERS, self.exponents, strict=True):
            validate.number(exponent, f"exponent of {finger}", *EXPONENT_RANGE, error=GistSimError)

    def magnitudes(self, diameter_mm: float) -> StepMagnitudes:
        """The travels at `diameter_mm` (25-80 mm), on the lattice."""
        lo, hi = DIAMETER_RANGE_MM
        validate.number(diameter_mm, "the cap diameter", unit="mm", error=GistSimError)  # NaN: not a size
        if not lo <= diameter_mm <= hi:
            raise GistSimError(f"the size law covers {lo:g}-{hi:g} mm, not {diameter_mm:g} mm")
        scale = (diameter_mm / REFERENCE_MM) ** np.asarray(self.exponents)
        return StepMagnitudes.from_degrees(self.travel.degrees * scale[:, None], self.travel.quantum_deg)

    def to_dict(self) -> dict:
        return {
            "format": LAW_FORMAT,
            "version": LAW_VERSION,
            "gist": self.gist.to_dict(),
            "preset": self.preset,
            "reference_mm": REFERENCE_MM,
            "travel_at_reference": self.travel.to_dict(),
            "exponents": dict(zip(FINGERS, self.exponents, strict=True)),
            "timing": dataclasses.asdict(self.timing),
            "grasp": dataclasses.asdict(self.grasp),
        }

    @classmethod
    def from_dict(cls, record: object, where: str = "size law") -> SizeLaw:
        """Inverse of `to_dict` (a record may carry more keys: how it was refined)."""
        if not isinstance(record, dict) or record.get("format") != LAW_FORMAT:
            found = record.get("format") if isinstance(record, dict) else type(record).__name__
            raise GistSimError(
                f"{where} is not a size law (format {found!r:.60}): give a size_law*.json file"
            )
        record = validate.mapping(
            record, where, ("format", "travel_at_reference", "exponents", "reference_mm")
        )
        version = record.get("version", LAW_VERSION)
        validate.whole(version, f"{where}: version", 1, LAW_VERSION, error=GistSimError)
        if record["reference_mm"] != REFERENCE_MM:
            raise GistSimError(
                f"{where}: reference_mm must be {REFERENCE_MM:g}, got {record['reference_mm']!r:.30}"
            )
        travel = StepMagnitudes.from_dict(record["travel_at_reference"], f"{where}: travel_at_reference")
        table = validate.mapping(record["exponents"], f"{where}: exponents", FINGERS, only=FINGERS)
        exponents = tuple(
            validate.number(table[f], f"{where}: exponents.{f}", *EXPONENT_RANGE) for f in FINGERS
        )
        preset = record.get("preset", "paper")
        validate.choice(preset, f"{where}: preset", tuple(PRESETS))
        timing = validate.from_fields(PolicyTiming, record.get("timing", {}), f"{where}: timing")
        grasp = validate.from_fields(
            GraspParams, record.get("grasp", {}), f"{where}: grasp", ignore_unknown=True
        )
        demo = read_gist_source(record, where).demo
        return cls(travel, exponents, name_of(record, where), preset, timing, grasp, demo)


def load_law(path: str | Path = LAW_PATH) -> SizeLaw:
    """Read a size law record (default the committed `data/refined/size_law.json`); a file read
    before and unchanged since (same size and modification time) is not parsed again."""
    path = Path(path)
    if not path.is_file():
        what = "a folder, not a size-law file" if path.is_dir() else "no such size-law file; check the path"
        committed = path.resolve() == LAW_PATH.resolve()
        hint = ": run scripts/refine_gist.py --law --update-committed" if committed else ""
        raise GistSimError(f"{path}: {what}{hint}")
    stat = path.stat()
    return _parsed_law(str(path.resolve()), stat.st_mtime_ns, stat.st_size, str(path))


@functools.lru_cache(maxsize=32)
def _parsed_law(resolved: str, mtime_ns: int, size: int, shown: str) -> SizeLaw:
    """The law in `resolved` (a frozen `SizeLaw`, safe to share); the stat fields key the cache."""
    return SizeLaw.from_dict(validate.read_json(Path(resolved), "size law"), shown)


def law_path(cap: int, folder: str | Path = REFINED_DIR) -> Path:
    """Where the size law of table cap `cap`'s gist lives in `folder`: cap 3's (the paper's common
    twist) is `size_law.json`, another cap's `size_law_capN.json`."""
    return Path(folder) / (LAW_PATH.name if cap == 3 else f"size_law_cap{cap}.json")


def law_files(folder: str | Path = REFINED_DIR) -> list[Path]:
    """The size laws in `folder`: `size_law.json` first, then every `size_law_capN.json`."""
    folder = Path(folder)
    common = [folder / LAW_PATH.name] if (folder / LAW_PATH.name).is_file() else []
    return common + sorted(folder.glob("size_law_cap*.json"))


def law_for(gist: GistName, laws: Sequence[tuple[Path, SizeLaw]]) -> tuple[Path, SizeLaw] | None:
    """The first of `laws` refined for a gist of the name `gist` (None: no law of that gist)."""
    return next(((path, law) for path, law in laws if law.gist.matches(gist)), None)
