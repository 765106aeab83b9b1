#!/usr/bin/env python
"""Gist-policy targets on held-out data: new demonstrations, untabled diameters, the cross-size table.

    python scripts/bench_law.py [--seeds 1 2 ...] [--diameters 26 33 ...] [--refine-law]

1. The committed data/refined/capN.json on new demonstrations of the same gist (the
   demonstrator's seeds --seeds, written to a temporary folder; the committed demos use seed
   2024): per cap, of the demonstrations whose gist (gist_sim.signature) matches the record's,
   how many end within 90 +- 10 with no refinement. Target: >= 80% on each cap.
2. Each committed size law at --diameters (none a table cap or a size the law was refined on):
   within 90 +- 10 with no refinement (target >= 80%), and the refiner warm-started from the law
   (replay --refine): rollouts until 90 +- 5 (target <= 20), counting the searches whose turn
   undetermined axes carried (gist_sim.refine.carrying) before the one that hit.
3. The cross-size table with the laws (each gist the law of its name, else size_law.json):
   off-diagonal cells within 90 +- 10 (target >= 10 of 12).
4. With --refine-law, the joint refinement itself: wall time (target <= 60 s on 2 cores) and rollouts.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from gist_sim.cli import ArgumentParser, random_seed, run_cli
from gist_sim.demo import write_demos
from gist_sim.errors import GistSimError
from gist_sim.policy import scene_controls
from gist_sim.refine import (
    LAW_PATH,
    TRAINING_MM,
    WARM_SWEEP_GAINS,
    RefineSettings,
    first_reached_rollout,
    law_files,
    load_law,
    load_refined,
    off_diagonal_within,
    recorded_trial,
    refine,
    refine_law,
)
from gist_sim.refine.transfer import transfer_table
from gist_sim.replay import refined_path
from gist_sim.scene import CAPS, build, cap_spec
from gist_sim.signature import GistName
from gist_sim.sim import Simulator
from gist_sim.trial import load_trial

#: Untabled sizes (mm): none is a table cap or one of the law's `TRAINING_MM`.
HELD_OUT_MM = (26.0, 33.0, 38.0, 44.0, 51.0, 58.0, 66.0, 73.0, 79.0)
WINDOW_DEG = 10.0
WARM_BUDGET = 20


def verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def within(rotation: float, window: float = WINDOW_DEG) -> bool:
    return abs(rotation - 90.0) <= window


def new_demonstrations(seeds: list[int], folder: Path) -> None:
    """1. Each cap's committed record on the held-out demonstrations of its gist."""
    print(f"1. committed capN.json on new demonstrations of the same gist (seeds {seeds}), within 90 +- 10")
    for seed in seeds:
        write_demos(folder / str(seed), seed=seed)
    for cap in CAPS:
        policy = load_refined(refined_path(cap))
        own = recorded_trial(policy.record)
        name = GistName.of(own.executed)
        preset = own.gist.preset
        matching, trials = [], 0
        for seed in seeds:
            for demo in sorted((folder / str(seed)).glob(f"cap{cap}_trial*.csv")):
                trials += 1
                gist = load_trial(cap, demo, preset=preset).executed
                if name.matches(GistName.of(gist)):
                    matching.append(gist)
        scene = build(cap_spec(cap), grasp_params=policy.grasp)
        with Simulator(scene) as simulator:
            runs = simulator.run(
                [scene_controls(scene, g, policy.magnitudes, policy.timing) for g in matching]
            )
        rotations = [r.rotation_deg for r in runs]
        hits = sum(map(within, rotations))
        rate = hits / len(rotations) if rotations else float("nan")
        spread = f"{min(rotations):+.1f} to {max(rotations):+.1f} deg" if rotations else "none to run"
        print(
            f"   cap {cap} ({name}): {len(rotations)} of {trials} trials have the gist, {hits} of them "
            f"within ({spread}) {verdict(bool(rotations) and rate >= 0.8)}"
        )


def untabled_sizes(diameters: list[float]) -> None:
    """2. Each committed law at untabled diameters, without and with a warm-started refinement."""
    for path in law_files():
        law = load_law(path)
        trial = load_trial(3, law.demo, preset=law.preset)
        print(f"2. the size law {path.name} at untabled diameters ({law.preset} gist of {trial.path.name})")
        without, rollouts = [], []
        for d in diameters:
            scene = build(cap_spec(3, d), grasp_params=law.grasp)
            with Simulator(scene) as simulator:
                controls = scene_controls(scene, trial.executed, law.magnitudes(d), law.timing)
                rotation = simulator.run([controls])[0].rotation_deg
            without.append(rotation)
            settings = RefineSettings(budget=WARM_BUDGET, sweep_gains=WARM_SWEEP_GAINS)
            warm = refine(scene, trial.executed, initial=law.magnitudes(d), timing=law.timing,
                          settings=settings, robust_copies=0)  # fmt: skip
            first = first_reached_rollout(warm.to_json())  # earlier searches' rollouts included
            rollouts.append(first)
            searches = f" ({len(warm.axis_passes) + 1} searches: {', '.join(warm.held_axes)} held)"
            print(
                f"   {d:g} mm: law {rotation:+6.1f} deg ({'within' if within(rotation) else 'outside'} "
                "90 +- 10); warm-started: "
                + (
                    f"90 +- 5 after {first} rollouts"
                    if first
                    else f"not within 90 +- 5 in {warm.rollouts} rollouts"
                )
                + (searches if warm.axis_passes else "")
            )
        hits = sum(map(within, without))
        refined = sum(r is not None and r <= WARM_BUDGET for r in rollouts)
        print(
            f"   {path.name} without refinement: {hits}/{len(diameters)} within 90 +- 10 "
            f"{verdict(hits >= 0.8 * len(diameters))}; warm-started within 90 +- 5 in <= {WARM_BUDGET} "
            f"rollouts: {refined}/{len(diameters)} {verdict(refined == len(diameters))}"
        )


def cross_size() -> None:
    """3. The cross-size table's off-diagonal cells with the law."""
    counts = off_diagonal_within(transfer_table(laws=[(p, load_law(p)) for p in law_files()]), WINDOW_DEG)
    print(
        f"3. cross-size table, off-diagonal cells within 90 +- 10: own {counts['own']}, scene's "
        f"{counts['scene']}, law {counts['law']} of {counts['cells']} {verdict(counts['law'] >= 10)}"
    )


def joint_refinement() -> None:
    """4. The joint refinement of the law, timed."""
    law = load_law()
    trial = load_trial(3, law.demo, preset=law.preset)
    refined = refine_law(trial.executed, law.preset)
    rotations = ", ".join(f"{d:g} {o.rotation_deg:+.1f}" for d, o in refined.best.outcomes.items())
    print(
        f"4. joint refinement on {len(TRAINING_MM)} sizes: "
        f"{'converged' if refined.converged else 'NOT converged'} in {refined.rollouts} rollouts, "
        f"{refined.wall_time_s:.1f} s wall {verdict(refined.wall_time_s <= 60.0)}"
        f" ({rotations}); same as the committed law: "
        f"{np.array_equal(refined.best.law.travel.quanta, law.travel.quanta)}"
    )


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--seeds",
        type=random_seed,
        nargs="+",
        default=list(range(1, 13)),
        help="demonstrator seeds (default 1-12)",
    )
    held_out = " ".join(f"{d:g}" for d in HELD_OUT_MM)
    parser.add_argument(
        "--diameters", type=float, nargs="+", default=list(HELD_OUT_MM),
        help=f"untabled sizes, mm (default: {held_out})",
    )  # fmt: skip
    parser.add_argument("--refine-law", action="store_true", help="also time the joint refinement of the law")
    args = parser.parse_args(argv)
    if not LAW_PATH.is_file():
        raise GistSimError(f"no size law at {LAW_PATH}: run scripts/refine_gist.py --law --update-committed")
    for diameter in args.diameters:  # before the minutes of stage 1
        cap_spec(3, diameter)
    with tempfile.TemporaryDirectory() as folder:
        new_demonstrations(args.seeds, Path(folder))
    untabled_sizes(args.diameters)
    cross_size()
    if args.refine_law:
        joint_refinement()
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
