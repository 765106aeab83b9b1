"""Which step magnitudes a replay executes (`MagnitudeChoice`), and what they bring with them.

`choose_magnitudes`: a given JSON file (a refined record or plain magnitudes); for
another size a committed size law (the demonstration's gist's, `gist_sim.refine.law_for`, or the
table cap's gist's; the common twist's `size_law.json` when there is none of its own); else the
committed `data/refined/capN.json`;
else the documented defaults, with a notice. A refined record brings the pre-grasp, the timing,
the demonstration window and the controls (`gist_sim.certify.Specificity`) it was refined with.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from gist_sim import refine as refiner
from gist_sim import validate
from gist_sim.certify import Certification, Specificity
from gist_sim.errors import GistSimError
from gist_sim.grasp import GraspParams
from gist_sim.paths import DATA_DIR
from gist_sim.policy import PolicyTiming, StepMagnitudes
from gist_sim.refine import LAW_PATH, REFINED_DIR, REFINED_FORMAT, law_files, law_for, law_path, load_law
from gist_sim.refine.size_law import LAW_FORMAT
from gist_sim.signature import GistName, name_of


def refined_path(cap: int) -> Path:
    """Where the committed refined magnitudes of table cap `cap` live."""
    return REFINED_DIR / f"cap{cap}.json"


@dataclass(frozen=True)
class MagnitudeChoice:
    """The step magnitudes of a replay, where they came from, and what they were refined with."""

    magnitudes: StepMagnitudes
    source: str  # a file path, "given", "refined now" or "defaults"
    notice: str | None = None  # said to the user when the defaults stand in for a missing file
    grasp: GraspParams | None = None  # the pre-grasp a refined record was refined with
    timing: PolicyTiming | None = None  # and its timing
    demo: Path | None = None  # and the demonstration whose gist it executes
    frames: tuple[int, int] | None = None  # its window, when not the annotated twist
    preset: str | None = None  # and the extractor preset of that gist
    gist: GistName | None = None  # the gist the magnitudes were refined for
    specificity: Specificity | None = None  # the controls of the refinement (None: not run)
    #: A refined record's scene, (cap, diameter mm, hand as the record names it): its controls
    #: were run there and stand for no other.
    refined_on: tuple[object, object, object] | None = None
    #: A refinement run just now on the replay's own scene: its verdict (ablations included)
    #: stands for the replay's, which executes the same controls.
    certification: Certification | None = None

    @property
    def named_by(self) -> str | None:
        """Where `demo` and `frames` come from, for `load_trial`'s messages (None: nowhere)."""
        return None if self.demo is None and self.frames is None else f"{self.source}: gist_source"


def read_magnitudes(path: str | Path, source: str | None = None) -> MagnitudeChoice:
    """Magnitudes from a JSON file: a refined record (with its pre-grasp and timing) or plain."""
    path = Path(path)
    record = validate.read_json(path, "step magnitudes file")
    source = source or str(path)
    if isinstance(record, dict) and record.get("format") == LAW_FORMAT:  # it said: missing key 'magnitudes'
        raise GistSimError(
            f"{path} is a size law, not step magnitudes: give a refined record or a magnitudes file (the "
            "committed size laws are used with --cap-diameter)"
        )
    if not isinstance(record, dict) or ("grasp" not in record and record.get("format") != REFINED_FORMAT):
        return MagnitudeChoice(StepMagnitudes.from_document(record, str(path)), source)
    refined = refiner.refined_policy(record, str(path))
    trial = refined.gist_source
    controls = None
    if record.get("specificity") is not None:  # records from before certification have none
        own = validate.number(record.get("rotation_deg"), f"{path}: rotation_deg")
        controls = Specificity.from_json(record["specificity"], own, f"{path}: specificity")
    return MagnitudeChoice(
        refined.magnitudes, source, grasp=refined.grasp, timing=refined.timing,
        demo=trial.demo, frames=trial.frames, preset=trial.preset, gist=name_of(record, str(path)),
        specificity=controls,
        refined_on=(record.get("cap"), record.get("cap_diameter_mm"), record.get("hand")),
    )  # fmt: skip


def law_magnitudes(diameter_mm: float, path: str | Path = LAW_PATH) -> MagnitudeChoice:
    """The size law's travels and pre-grasp at `diameter_mm`, with the gist and preset it names."""
    law, where = load_law(path), Path(path).resolve()
    where = where.relative_to(DATA_DIR.parent) if where.is_relative_to(DATA_DIR.parent) else where
    return MagnitudeChoice(
        law.magnitudes(diameter_mm), f"{where} at {diameter_mm:g} mm", grasp=law.grasp,
        timing=law.timing, demo=law.demo, preset=law.preset, gist=law.gist,
    )  # fmt: skip


def choose_magnitudes(
    cap: int, path: str | Path | None = None, cap_diameter: float | None = None, gist: GistName | None = None
) -> MagnitudeChoice:
    """The magnitudes in `path`; for another size a committed size law: the law of `gist` where
    given, else the law of table cap `cap`'s gist (`size_law_capN.json`), else, and for a gist with
    no law of its own, the paper's common twist's (`size_law.json`); else the committed
    `data/refined/capN.json`, else the defaults."""
    if path is not None:
        return read_magnitudes(path)
    if cap_diameter is not None:
        if gist is not None:
            own = law_for(gist, [(p, load_law(p)) for p in law_files()])
            law = None if own is None else own[0]
        else:
            law = law_path(cap) if law_path(cap).is_file() else None
        law = law or (LAW_PATH if LAW_PATH.is_file() else None)
        if law is not None:
            return law_magnitudes(cap_diameter, law)
    committed = refined_path(cap)
    if committed.is_file():
        return read_magnitudes(committed, str(committed.relative_to(DATA_DIR.parent)))
    notice = (
        f"no refined magnitudes for cap {cap} ({committed.relative_to(DATA_DIR.parent)} is absent): "
        f"using the defaults, {StepMagnitudes.default().degrees[0, 0]:g} deg of travel for every group; "
        "run scripts/refine_gist.py --update-committed or pass --refine"
    )
    return MagnitudeChoice(StepMagnitudes.default(), "defaults", notice)
