"""Demonstration files: a cyberglove-csv recording (raw counts) with its `.truth.json` beside
it; writing them, reading them back and finding the shipped ones in `data/demos`."""

from __future__ import annotations

import json
import math
import re
import warnings
from collections.abc import Iterable
from pathlib import Path

from gist_sim import glove, validate
from gist_sim.demo.demonstration import CAP_DIAMETERS_MM, DEMO_SEED, Demonstration, demo_name, generate_trial
from gist_sim.demo.sensor import DEFAULT_SENSOR, SensorModel
from gist_sim.demo.truth import GroundTruth
from gist_sim.demo.variants import PAPER, check_variant
from gist_sim.errors import GistSimError
from gist_sim.files import write_text
from gist_sim.paths import DATA_DIR

DEMOS_DIR = DATA_DIR / "demos"


def truth_path(csv_path: Path) -> Path:
    """The `.truth.json` beside a demonstration's csv."""
    return csv_path.with_name(csv_path.name.removesuffix(".csv") + ".truth.json")


def save_demo(demo: Demonstration, csv_path: str | Path) -> tuple[Path, Path]:
    """Write the recording (cyberglove-csv, raw) and its `.truth.json` beside it."""
    csv_path = Path(csv_path)
    glove.save_csv(demo.recording, csv_path)
    truth_file = truth_path(csv_path)
    write_text(truth_file, _compact_json(demo.truth.to_json()))  # atomic; a link is replaced, not followed
    return csv_path, truth_file


def _compact_json(data: dict) -> str:
    """Indented JSON with every innermost list on one line (one segment or phase per line)."""
    text = json.dumps(data, indent=1)
    return re.sub(r"\[\s+([^\[\]{}]*?)\s+\]", lambda m: "[" + " ".join(m.group(1).split()) + "]", text) + "\n"


#: Trials per cap and variant that `write_demos` writes at most (about 40 kB each).
MAX_TRIALS = 200


def write_demos(
    out_dir: str | Path = DEMOS_DIR,
    caps: Iterable[int] = (1, 2, 3, 4),
    trials: int = 5,
    seed: int = DEMO_SEED,
    sensor: SensorModel = DEFAULT_SENSOR,
    variants: Iterable[str] = (PAPER,),
) -> list[Path]:
    """Generate and write `[variant_]capN_trialK.csv` + `.truth.json` for every variant, cap and trial
    (at most `MAX_TRIALS` per cap: a typo of 100000 wrote 300 MB before anyone noticed)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for variant, cap, trial in demo_keys(caps, trials, variants):
        demo = generate_trial(cap, trial, sensor=sensor, seed=seed, variant=variant)
        written += save_demo(demo, out_dir / f"{demo_name(cap, trial, variant)}.csv")
    return written


def demo_keys(caps: Iterable[int], trials: int, variants: Iterable[str]) -> list[tuple[str, int, int]]:
    """(variant, cap, trial) of every demonstration `write_demos` writes, in its order, each cap
    and variant once; an unknown one is refused before anything is written."""
    trials = validate.whole(trials, "trials", 1, MAX_TRIALS)
    caps, variants = tuple(dict.fromkeys(caps)), tuple(dict.fromkeys(variants))  # iterators: once
    for cap in caps:
        if cap not in CAP_DIAMETERS_MM:
            raise GistSimError(f"cap must be one of {sorted(CAP_DIAMETERS_MM)}, got {cap!r}")
    for variant in variants:
        check_variant(variant)
    return [(v, cap, trial) for v in variants for cap in caps for trial in range(1, trials + 1)]


def demo_files(caps: Iterable[int], trials: int, variants: Iterable[str]) -> list[str]:
    """The file names `write_demos` writes: each demonstration's csv and its truth file."""
    names = [f"{demo_name(cap, trial, v)}.csv" for v, cap, trial in demo_keys(caps, trials, variants)]
    return [n for name in names for n in (name, truth_path(Path(name)).name)]


#: The name of a demonstration file as `write_demos` writes it (`demo_name`, then .csv or .truth.json).
_DEMO_FILE = re.compile(r"(?:[a-z_]+_)?cap\d+_trial\d+(?:\.csv|\.truth\.json)")


def demo_files_in(folder: str | Path) -> list[str]:
    """The names of the demonstration files (as `write_demos` names them) in `folder`, sorted."""
    folder = Path(folder)
    names = (p.name for p in folder.iterdir() if p.is_file()) if folder.is_dir() else ()
    return sorted(name for name in names if _DEMO_FILE.fullmatch(name))


def load_demo(path: str | Path) -> Demonstration:
    """Read a demonstration: the `.csv` (or its `.truth.json`) and the truth beside it."""
    path = Path(path)
    csv_path = (
        path.with_name(path.name.removesuffix(".truth.json") + ".csv")
        if path.name.endswith(".truth.json")
        else path
    )
    truth_file = truth_path(csv_path)
    if not truth_file.is_file():
        raise GistSimError(f"{csv_path}: no ground truth beside it ({truth_file.name})")
    with warnings.catch_warnings():
        # Repeated frames are the over-polling the demonstrator models on purpose.
        warnings.simplefilter("ignore", glove.GloveDataWarning)
        recording = glove.load(csv_path, format="cyberglove-csv", units="raw")
    truth = GroundTruth.from_json(validate.read_json(truth_file, "demonstration truth file"), str(truth_file))
    if truth.n_frames != recording.n_frames:
        raise GistSimError(
            f"{truth_file}: {truth.n_frames} frames of truth for {recording.n_frames} recorded"
        )
    if not math.isclose(truth.rate_hz, recording.rate_hz, rel_tol=0.01):  # the scores' time base
        raise GistSimError(
            f"{truth_file}: rate_hz is {truth.rate_hz:g} Hz, the recording's timestamps give "
            f"{recording.rate_hz:.4g} Hz: fix rate_hz, or regenerate the pair with scripts/make_demos.py"
        )
    return Demonstration(recording, truth)


def bundled_demo(cap: int, trial: int = 1) -> Path:
    """Path of the shipped demonstration `data/demos/capN_trialK.csv`."""
    path = DEMOS_DIR / f"{demo_name(cap, trial)}.csv"
    if not path.is_file():
        raise GistSimError(
            f"no bundled demonstration {path.name} (caps 1-4, trials 1-5); "
            "run `python scripts/make_demos.py --update-committed` to write them"
        )
    return path


def bundled_demos(directory: str | Path = DEMOS_DIR) -> list[Path]:
    """Every demonstration csv in `directory` that has a truth file, sorted by name."""
    directory = Path(directory)
    return sorted(p for p in directory.glob("*.csv") if truth_path(p).is_file())
