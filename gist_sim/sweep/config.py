"""A sweep declared in TOML: the axes, what each cell runs, and the grid of cells they span.

One cell is one replay (the size law's travels at the cell's diameter, `gist_sim.replay`) or one
refinement (`mode = "refine"`, starting from the law). The axes: demonstrations (files, glob
patterns, or demonstrator seeds with a twist variant: `gist_sim.demo.generate_trial`), cap
diameters, hands, perturbation seeds (-1 is the nominal scene). Cells are ordered by demo,
diameter, hand, seed; each has a stable `cell_id` (a hash of its parameters), which is what a
resumed sweep and the regression gate match rows by.
"""

from __future__ import annotations

import functools
import glob
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gist_sim import validate
from gist_sim.demo import VARIANTS, truth_path
from gist_sim.errors import GistSimError
from gist_sim.gist import PRESETS
from gist_sim.paths import HAND_XML, REPO_ROOT, repo_relative, shared_dir
from gist_sim.refine import law_files
from gist_sim.scene import DIAMETER_RANGE_MM
from gist_sim.sweep.extra import require

MODES = ("replay", "refine")
#: Extras a cell may record beyond its rotation: the ablation (5 rollouts more per replay cell)
#: gives a replay cell its `certified` verdict (None or False: a replay runs no controls).
RECORDS = ("ablation",)
MAX_CONFIG_BYTES = 1 << 20
#: The most cells one config may span (a typo in a seed range must not queue a sweep of years).
MAX_CELLS = 100_000
NOMINAL = -1  # the perturbation seed of the unperturbed scene
PROJECT_HAND, MENAGERIE_HAND = "project", "menagerie"
#: Where the hand "menagerie" lies in the shared folder.
MENAGERIE_XML = Path("menagerie_shadow_hand") / "right_hand.xml"
DEMONSTRATOR = "demonstrator"
_TOP_KEYS = ("mode", "preset", "record", "axes", "refine", "compare")
_AXES = ("demos", "demonstrator", "cap_diameters_mm", "hands", "perturbation_seeds")


@dataclass(frozen=True)
class Cell:
    """One replay or refinement: every parameter of a row."""

    demo: str  # a path (relative to the repository when inside it) or "demonstrator seed=S cap=C ..."
    cap_diameter_mm: float
    hand: str  # "project", "menagerie" or a hand MJCF path
    perturbation_seed: int  # NOMINAL or a seed of `PERTURBATIONS.sample(1, seed)`
    preset: str
    mode: str

    @property
    def cell_id(self) -> str:
        """A stable 16-hex-digit id of the parameters (the same cell in any sweep has the same id)."""
        text = json.dumps([self.demo, float(self.cap_diameter_mm), self.hand, self.perturbation_seed,
                           self.preset, self.mode])  # fmt: skip
        return hashlib.sha1(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class SweepConfig:
    """A parsed sweep file."""

    cells: tuple[Cell, ...]
    record: tuple[str, ...]
    refine_budget: int
    refine_controls: bool
    refine_seed: int
    tolerance_deg: float  # the regression gate's rotation tolerance
    source: str  # the file it came from

    @functools.cached_property
    def fingerprint(self) -> str:
        """What a results file must have been written by: the cells, everything they run with and
        the contents of the files they name (a demonstration edited since would resume on stale
        rows)."""
        doc = [[c.cell_id for c in self.cells], self.record, self.refine_budget, self.refine_controls,
               self.refine_seed, input_digest(self.cells)]  # fmt: skip
        return hashlib.sha1(json.dumps(doc).encode()).hexdigest()[:16]


#: MJCF elements whose `file` is read when the model compiles, by the <compiler> folder they
#: resolve in (`assetdir` stands in for either folder where that one is not set).
_ASSET_DIRS = {"mesh": "meshdir", "skin": "meshdir", "hfield": "meshdir", "texture": "texturedir"}


def model_files(xml: Path) -> list[Path]:
    """An MJCF and every file its model reads: the files it <include>s (recursively, relative
    to its folder) and the meshes, skins, textures and height fields, in the folders its
    <compiler> names (one compiler for the whole model; an unreadable file is left to the model's
    own load, which says what is wrong)."""
    import xml.etree.ElementTree as ElementTree

    files, trees, todo = [], [], [xml]
    while todo:
        path = todo.pop(0)
        if path in files:  # an include cycle, or a file included twice
            continue
        files.append(path)
        try:
            trees.append(ElementTree.parse(path))
        except (OSError, ElementTree.ParseError):
            continue
        for name in (e.get("file") for e in trees[-1].iter("include") if e.get("file")):
            # MuJoCo resolves an include against the main file's folder, then the including file's
            beside_main, beside_parent = xml.parent / name, path.parent / name
            found_parent = beside_parent.is_file() and not beside_main.is_file()
            todo.append(beside_parent if found_parent else beside_main)
    compiler = {k: v for tree in trees for e in tree.iter("compiler") for k, v in e.attrib.items()}
    assets = []
    for tag, key in _ASSET_DIRS.items():
        folder = xml.parent / (compiler.get(key) or compiler.get("assetdir", ""))
        assets += [folder / e.get("file") for tree in trees for e in tree.iter(tag) if e.get("file")]
    return files + assets


def input_files(cell: Cell) -> dict[str, Path]:
    """The files a cell reads besides the code, by the name the fingerprint gives them: its
    recording and truth, the hand's MJCF and every file that pulls in (the Menagerie's in the
    shared folder), and the committed size laws its travels come from."""
    demo = Path(cell.demo)
    paths = [] if parse_demonstrator(cell.demo) is not None else [demo, truth_path(demo)]
    shared = shared_dir()
    if cell.hand == MENAGERIE_HAND:
        hand = MENAGERIE_XML if shared is None else shared / MENAGERIE_XML
    else:
        hand = HAND_XML if cell.hand == PROJECT_HAND else Path(cell.hand)
    paths += [*model_files(REPO_ROOT / hand), *law_files()]
    return {_input_name(REPO_ROOT / path, shared): REPO_ROOT / path for path in paths}


def _input_name(path: Path, shared: Path | None) -> str:
    """`path` relative to the checkout, or as `shared/...` inside the shared folder (wherever
    that lies on this machine, so that a sweep resumes on another one), else absolute."""
    resolved = path.resolve()
    if shared is not None and resolved.is_relative_to(shared.resolve()):
        return str(Path("shared") / resolved.relative_to(shared.resolve()))
    return repo_relative(resolved)


def input_digest(cells: tuple[Cell, ...]) -> str:
    """A digest of the contents of every file the cells read, by name (a missing file counts as
    missing, and the run then says so)."""
    # The files depend on a cell's demonstration and hand only: each pair is read once (the hand's
    # MJCF was parsed again for every cell, 1.25 s for 1,680 cells).
    distinct = {(cell.demo, cell.hand): cell for cell in cells}.values()
    files = {name: path for cell in distinct for name, path in input_files(cell).items()}
    digest = hashlib.sha1()
    for name in sorted(files):
        path = files[name]
        digest.update(name.encode() + b"\0" + (path.read_bytes() if path.is_file() else b"missing") + b"\0")
    return digest.hexdigest()


def load_config(path: str | Path) -> SweepConfig:
    """Read and check a sweep TOML file; every problem is one `GistSimError` line naming the key."""
    path = Path(path)
    try:  # Python 3.11's parser; on 3.10 the [sweep] extra installs tomli, the same one
        import tomllib
    except ModuleNotFoundError:
        tomllib = require("tomli")
    try:
        doc = tomllib.loads(validate.read_text(path, "sweep config", MAX_CONFIG_BYTES))
    except tomllib.TOMLDecodeError as error:
        raise GistSimError(f"{path}: not valid TOML ({error})") from None
    return parse_config(doc, str(path), path.resolve().parent)


def parse_config(doc: dict, where: str, folder: Path = REPO_ROOT) -> SweepConfig:
    """A sweep from a parsed TOML document; relative paths are tried against `folder`, then the repo."""
    if not doc:  # every key has a default, but an empty file is a wrong file far more often than a wish
        raise GistSimError(
            f"{where}: declares nothing (an empty or comments-only file); "
            "`python scripts/sweep.py --example` prints one to start from"
        )
    unknown = sorted(set(doc) - set(_TOP_KEYS))
    if unknown:
        raise GistSimError(f"{where}: unknown key {unknown[0]!r}: use {', '.join(_TOP_KEYS)}")
    mode = validate.choice(doc.get("mode", "replay"), f"{where}: mode", MODES)
    preset = validate.choice(doc.get("preset", "robust"), f"{where}: preset", tuple(PRESETS))
    record = tuple(validate.each(validate.choice, doc.get("record", []), f"{where}: record", RECORDS))
    if len(set(record)) < len(record):  # kept, the repeat changed the fingerprint of the same sweep
        twice = next(r for r in record if record.count(r) > 1)
        raise GistSimError(f"{where}: record names {twice!r} twice")
    axes = _table(doc.get("axes", {}), f"{where}: axes", _AXES)
    demos = _demos(axes, where, folder)
    diameters = _diameters(axes.get("cap_diameters_mm", [55.0]), f"{where}: axes.cap_diameters_mm")
    hands = [_hand(h, f"{where}: axes.hands", folder) for h in _list(axes.get("hands", [PROJECT_HAND]),
                                                                      f"{where}: axes.hands")]  # fmt: skip
    seeds = [
        validate.whole(s, f"{where}: axes.perturbation_seeds", NOMINAL, validate.MAX_SEED)
        for s in _list(axes.get("perturbation_seeds", [NOMINAL]), f"{where}: axes.perturbation_seeds")
    ]
    refine = _table(doc.get("refine", {}), f"{where}: refine", ("budget", "controls", "seed"))
    compare = _table(doc.get("compare", {}), f"{where}: compare", ("tolerance_deg",))
    count = len(demos) * len(diameters) * len(hands) * len(seeds)
    if count > MAX_CELLS:
        raise GistSimError(
            f"{where}: the axes span {count:,} cells, more than {MAX_CELLS:,}: "
            "split the sweep into several configs"
        )
    cells = tuple(
        Cell(d, dia, h, s, preset, mode) for d in demos for dia in diameters for h in hands for s in seeds
    )
    if len({c.cell_id for c in cells}) != len(cells):
        raise GistSimError(f"{where}: an axis lists a value twice (every cell must be different)")
    return SweepConfig(
        cells=cells,
        record=record,
        refine_budget=validate.whole(
            refine.get("budget", 60), f"{where}: refine.budget", 1, validate.MAX_BUDGET
        ),
        refine_controls=validate.flag(refine.get("controls", True), f"{where}: refine.controls"),
        refine_seed=validate.whole(refine.get("seed", 0), f"{where}: refine.seed", 0, validate.MAX_SEED),
        tolerance_deg=validate.number(
            compare.get("tolerance_deg", 1.0), f"{where}: compare.tolerance_deg", 0.0, 360.0
        ),  # fmt: skip
        source=where,
    )


def _table(value: object, where: str, keys: tuple[str, ...]) -> dict:
    if not isinstance(value, dict):
        raise GistSimError(f"{where} must be a table")
    unknown = sorted(set(value) - set(keys))
    if unknown:
        raise GistSimError(f"{where}: unknown key {unknown[0]!r}: use {', '.join(keys)}")
    return value


def _list(value: object, where: str) -> list:
    if not isinstance(value, list) or not value:
        raise GistSimError(f"{where} must be a non-empty list")
    return value


def _demos(axes: dict, where: str, folder: Path) -> list[str]:
    """The demonstration axis: files and glob patterns, then generated demonstrator trials."""
    demos: list[str] = []
    for pattern in _list(axes["demos"], f"{where}: axes.demos") if "demos" in axes else []:
        pattern = validate.text(pattern, f"{where}: axes.demos")
        base = next((b for b in (folder, REPO_ROOT) if glob.glob(str(b / pattern))), None)
        if base is None:
            tried = " or ".join(dict.fromkeys(str(b) for b in (folder, REPO_ROOT)))
            raise GistSimError(f"{where}: axes.demos: no file matches {pattern!r} (relative to {tried})")
        for path in map(Path, sorted(glob.glob(str(base / pattern)))):
            if path.is_dir():
                raise GistSimError(f"{where}: axes.demos: {path} is a folder: give a pattern of its "
                                   f"recordings, e.g. {pattern.rstrip('/')}/*.csv")  # fmt: skip
            if not truth_path(path).is_file():  # else the cell fails mid-sweep, suggesting --frames
                raise GistSimError(
                    f"{where}: axes.demos: {path} has no {truth_path(path).name} beside it; a cell "
                    "replays the annotated twist of a demonstration with its truth"
                )
            demos.append(repo_relative(path))
    if "demonstrator" in axes:
        demos += _demonstrator(axes["demonstrator"], f"{where}: axes.demonstrator")
    if not demos:  # the demonstration the size law was refined on
        demos = ["data/demos/cap3_trial1.csv"]
    return list(dict.fromkeys(demos))


def _demonstrator(value: object, where: str) -> list[str]:
    """`{seeds = [a, b, ...] | {start, stop}, cap = 3, trial = 1, variant = "paper"}` -> demo names."""
    table = _table(value, where, ("seeds", "cap", "trial", "variant"))
    seeds = table.get("seeds", [0])
    if isinstance(seeds, dict):
        span = _table(seeds, f"{where}.seeds", ("start", "stop"))
        start = validate.whole(span.get("start", 0), f"{where}.seeds.start", 0, validate.MAX_SEED)
        most = min(validate.MAX_SEED + 1, start + MAX_CELLS)
        stop = validate.whole(span.get("stop"), f"{where}.seeds.stop", start + 1, most)
        seeds = list(range(start, stop))
    listed = _list(seeds, f"{where}.seeds")
    seeds = [validate.whole(s, f"{where}.seeds", 0, validate.MAX_SEED) for s in listed]
    cap = validate.whole(table.get("cap", 3), f"{where}.cap", 1, 4)
    trial = validate.whole(table.get("trial", 1), f"{where}.trial", 1, 1000)
    variant = validate.choice(table.get("variant", "paper"), f"{where}.variant", tuple(VARIANTS))
    return [f"{DEMONSTRATOR} seed={s} cap={cap} trial={trial} variant={variant}" for s in seeds]


def parse_demonstrator(demo: str) -> dict[str, int | str] | None:
    """The generator arguments of a demonstrator cell's demo name; None for a file."""
    if not demo.startswith(DEMONSTRATOR + " "):
        return None
    fields = dict(part.split("=", 1) for part in demo.split()[1:])
    return {"seed": int(fields["seed"]), "cap": int(fields["cap"]), "trial": int(fields["trial"]),
            "variant": fields["variant"]}  # fmt: skip


def _diameters(value: object, where: str) -> list[float]:
    """A list of diameters (mm) or `{start, stop, count}` (evenly spaced, both ends included)."""
    lo, hi = DIAMETER_RANGE_MM
    if isinstance(value, dict):
        span = _table(value, where, ("start", "stop", "count"))
        count = validate.whole(span.get("count"), f"{where}.count", 1, MAX_CELLS)
        start = validate.number(span.get("start"), f"{where}.start", lo, hi)
        stop = validate.number(span.get("stop"), f"{where}.stop", lo, hi)
        if count == 1 and start != stop:  # linspace would keep start and drop stop
            raise GistSimError(f"{where}: count 1 spans one diameter: give start = stop, or count >= 2")
        value = [round(float(d), 6) for d in np.linspace(start, stop, count)]
    return [float(validate.number(d, where, lo, hi)) for d in _list(value, where)]


def _hand(value: object, where: str, folder: Path) -> str:
    hand = validate.text(value, where)
    if hand in (PROJECT_HAND, MENAGERIE_HAND):
        return hand
    path = next((b / hand for b in (folder, REPO_ROOT) if (b / hand).is_file()), None)
    if path is None:
        raise GistSimError(f"{where}: {hand!r} is not 'project', 'menagerie' or an existing hand MJCF file")
    return repo_relative(path)


EXAMPLE = """\
# A gist-sim sweep (scripts/sweep.py CONFIG --out RESULTS.parquet). About 10 s on 2 cores.
# Each cell replays a demonstration's twist with the size law's travels at the cell's diameter
# (its gist's data/refined/size_law_capN.json, else size_law.json) and records the rotation, the
# digits on the cap and, with
# "ablation", the rotation with each digit held and the certified verdict (None or False for
# a replay: the controls run only in mode = "refine").
mode = "replay"              # "replay" or "refine" (each cell refines from the law: minutes)
preset = "robust"            # the gist extractor: "robust" or "paper"
record = ["ablation"]        # extras: "ablation" (5 rollouts more per replay cell)

[axes]
demos = ["data/demos/cap3_trial1.csv", "data/demos/cap4_trial1.csv"]   # files or glob patterns
demonstrator = { seeds = { start = 0, stop = 2 }, cap = 3, trial = 1, variant = "paper" }
cap_diameters_mm = { start = 30, stop = 75, count = 4 }                # or a list: [30, 55, 70]
hands = ["project"]          # "project", "menagerie" (../shared/menagerie_shadow_hand) or a path
perturbation_seeds = [-1, 0, 1]   # -1: the nominal scene; s >= 0: one seeded perturbed copy

[refine]                     # mode = "refine" only
budget = 60                  # rollouts per refinement
controls = true              # run the mirrored/idle controls: certified and the specificity margin
seed = 0

[compare]
tolerance_deg = 1.0          # --compare: a rotation that moved more than this is a regression
"""
