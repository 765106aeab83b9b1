"""Cross-size transfer: the gist of cap k executed on cap m, with both caps' refined magnitudes
and with the size law of that gist (`law_for`; else the first law given) at cap m's diameter."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from gist_sim.policy import scene_controls
from gist_sim.refine.record import REFINED_DIR, load_cap_record, recorded_trial
from gist_sim.refine.size_law import SizeLaw, law_for
from gist_sim.scene import load as load_scene
from gist_sim.signature import GistName
from gist_sim.sim import Simulator


@dataclass(frozen=True)
class TransferCell:
    """Cap k's gist on cap m's scene, with the magnitudes refined on k, those refined on m and the law's."""

    gist_cap: int
    scene_cap: int
    rotation_own_deg: float  # magnitudes refined on the gist's cap k
    rotation_scene_deg: float  # magnitudes refined on the scene's cap m
    rotation_law_deg: float | None = None  # the size law at cap m's diameter (None: no law given)
    law: str | None = None  # the file name of that law


def transfer_table(
    caps: Sequence[int] = (1, 2, 3, 4),
    refined_dir: str | Path = REFINED_DIR,
    laws: Sequence[tuple[Path, SizeLaw]] = (),
) -> list[TransferCell]:
    """Every (gist cap, scene cap) pair, each scene on the pre-grasp refined for it (2 rollouts per
    pair, 3 with laws: the law of the gist's name, else the first, on its own pre-grasp)."""
    refined = {}
    for cap in caps:
        path = Path(refined_dir) / f"cap{cap}.json"
        refined[cap] = load_cap_record(path, cap)
    gists = {cap: recorded_trial(r.record, str(Path(refined_dir) / f"cap{cap}.json")).executed
             for cap, r in refined.items()}  # fmt: skip
    chosen = {k: law_for(GistName.of(gists[k]), laws) or laws[0] for k in caps} if laws else {}
    law_of = {k: law for k, (_, law) in chosen.items()}
    cells = []
    for m in caps:
        scene = load_scene(m, grasp_params=refined[m].grasp)
        with Simulator(scene) as simulator:
            # each record's travels with the timing they were refined with: cap k's own, then cap m's
            jobs = [(k, refined[c].magnitudes, refined[c].timing) for k in caps for c in (k, m)]
            controls = [scene_controls(scene, gists[k], mags, timing) for k, mags, timing in jobs]
            rotations = [r.rotation_deg for r in simulator.run(controls)]
            by_grasp = {refined[m].grasp: scene}  # each law's pre-grasp built once per scene cap
            for law in law_of.values():
                if law.grasp not in by_grasp:
                    by_grasp[law.grasp] = load_scene(m, grasp_params=law.grasp)
            on_law = {k: by_grasp[law.grasp] for k, law in law_of.items()}
            by_law: dict[int, float] = {}
            if law_of:
                controls = [scene_controls(on_law[k], gists[k], law.magnitudes(on_law[k].cap.diameter_mm),
                                           law.timing) for k, law in law_of.items()]  # fmt: skip
                results = simulator.run(controls, list(on_law.values()))
                by_law = {k: r.rotation_deg for k, r in zip(law_of, results, strict=True)}
        for i, k in enumerate(caps):
            law = (by_law[k], chosen[k][0].name) if k in by_law else ()
            cells.append(TransferCell(k, m, rotations[2 * i], rotations[2 * i + 1], *law))
    return cells


def off_diagonal_within(cells: Sequence[TransferCell], window_deg: float, target_deg: float = 90.0) -> dict:
    """How many off-diagonal cells end within target +- window, per set of magnitudes."""
    off = [c for c in cells if c.gist_cap != c.scene_cap]
    counts = {
        "own": sum(abs(c.rotation_own_deg - target_deg) <= window_deg for c in off),
        "scene": sum(abs(c.rotation_scene_deg - target_deg) <= window_deg for c in off),
    }
    if all(c.rotation_law_deg is not None for c in off):
        counts["law"] = sum(abs(c.rotation_law_deg - target_deg) <= window_deg for c in off)  # type: ignore[operator]
    return counts | {"cells": len(off)}


def transfer_markdown(cells: Sequence[TransferCell], diameters: dict[int, float] | None = None) -> str:
    """A Markdown table: rows the gist's cap, columns the scene's cap, "own / scene's [/ law]" magnitudes."""
    caps = sorted({c.scene_cap for c in cells})
    size = {cap: f" ({diameters[cap]:g} mm)" if diameters else "" for cap in caps}
    lookup = {(c.gist_cap, c.scene_cap): c for c in cells}

    def cell(c: TransferCell) -> str:
        law = "" if c.rotation_law_deg is None else f" / {c.rotation_law_deg:.1f}"
        return f"{c.rotation_own_deg:.1f} / {c.rotation_scene_deg:.1f}{law}"

    lines = [
        "| gist of \\ executed on | " + " | ".join(f"cap {m}{size[m]}" for m in caps) + " |",
        "|---" * (len(caps) + 1) + "|",
    ]
    for k in sorted({c.gist_cap for c in cells}):
        lines.append(f"| cap {k}{size.get(k, '')} | " + " | ".join(cell(lookup[k, m]) for m in caps) + " |")
    return "\n".join(lines)
