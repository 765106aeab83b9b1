"""Cross-size transfer: the gist of cap k executed on cap m, with both caps' refined magnitudes."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from gist_sim.errors import GistSimError
from gist_sim.policy import PolicyTiming, scene_controls
from gist_sim.refine.record import REFINED_DIR, load_refined, recorded_trial
from gist_sim.scene import load as load_scene
from gist_sim.sim import Simulator


@dataclass(frozen=True)
class TransferCell:
    """Cap k's gist on cap m's scene, with the magnitudes refined on k and those refined on m."""

    gist_cap: int
    scene_cap: int
    rotation_own_deg: float  # magnitudes refined on the gist's cap k
    rotation_scene_deg: float  # magnitudes refined on the scene's cap m


def transfer_table(
    caps: Sequence[int] = (1, 2, 3, 4), refined_dir: str | Path = REFINED_DIR
) -> list[TransferCell]:
    """Every (gist cap, scene cap) pair, each scene on the pre-grasp refined for it (2 rollouts per pair)."""
    refined = {}
    for cap in caps:
        path = Path(refined_dir) / f"cap{cap}.json"
        if not path.is_file():
            raise GistSimError(
                f"{path} is missing: run scripts/refine_gist.py --cap {cap} --update-committed first"
            )
        refined[cap] = load_refined(path)
    gists = {cap: recorded_trial(r.record).executed for cap, r in refined.items()}
    cells = []
    for m in caps:
        scene = load_scene(m, grasp_params=refined[m].grasp)
        timing = PolicyTiming(**refined[m].record.get("timing", {}))
        with Simulator(scene) as simulator:
            jobs = [(k, mags) for k in caps for mags in (refined[k].magnitudes, refined[m].magnitudes)]
            controls = [scene_controls(scene, gists[k], mags, timing) for k, mags in jobs]
            rotations = [r.rotation_deg for r in simulator.run(controls)]
        cells += [TransferCell(k, m, rotations[2 * i], rotations[2 * i + 1]) for i, k in enumerate(caps)]
    return cells


def transfer_markdown(cells: Sequence[TransferCell], diameters: dict[int, float] | None = None) -> str:
    """A Markdown table: rows the gist's cap, columns the scene's cap, "own / scene's" magnitudes."""
    caps = sorted({c.scene_cap for c in cells})
    size = {cap: f" ({diameters[cap]:g} mm)" if diameters else "" for cap in caps}
    lookup = {(c.gist_cap, c.scene_cap): c for c in cells}
    lines = [
        "| gist of \\ executed on | " + " | ".join(f"cap {m}{size[m]}" for m in caps) + " |",
        "|---" * (len(caps) + 1) + "|",
    ]
    for k in sorted({c.gist_cap for c in cells}):
        row = [f"{lookup[k, m].rotation_own_deg:.1f} / {lookup[k, m].rotation_scene_deg:.1f}" for m in caps]
        lines.append(f"| cap {k}{size.get(k, '')} | " + " | ".join(row) + " |")
    return "\n".join(lines)
