#!/usr/bin/env python
"""Refiner targets: refine all four caps from the default magnitudes, then test robustness.

    python scripts/bench_transfer.py [--samples 32] [--seed 0]

1. Refine caps 1-4 from `StepMagnitudes.default()` exactly as scripts/refine_gist.py does
   (budget 60 rollouts, its default robust copies), into a temporary folder. Targets: all
   four converged, <= 60 rollouts per cap, <= 60 s wall for the four together (2 cores).
2. Each freshly refined policy on --samples seeded perturbations (contact friction +-25%,
   thread friction +-50%, kp +-20%, mount +-2 mm). Target: >= 80% within 90 +- 10 deg.
3. Whether the fresh magnitudes equal the committed data/refined/capN.json.

Rollout cost against raw mj_step and the thread scaling are in scripts/bench_rollout.py.
"""

from __future__ import annotations

import time

import numpy as np

from gist_sim.cli import ArgumentParser, positive_int, random_seed, run_cli
from gist_sim.refine import DEFAULT_ROBUST_COPIES, RefineSettings, load_refined, refine_cap, robustness
from gist_sim.replay import refined_path

CAPS = (1, 2, 3, 4)


def verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--samples", type=positive_int, default=32, help="perturbed scenes per cap (default 32)"
    )
    parser.add_argument("--seed", type=random_seed, default=0, help="seed of the perturbations (default 0)")
    args = parser.parse_args(argv)

    settings = RefineSettings()
    copies = DEFAULT_ROBUST_COPIES
    print(f"1. refine from the default magnitudes (budget {settings.budget}, robust copies {copies})")
    clock = time.perf_counter()
    refined = {cap: refine_cap(cap, settings=settings, robust_copies=DEFAULT_ROBUST_COPIES) for cap in CAPS}
    total = time.perf_counter() - clock
    for cap, r in refined.items():
        state = "converged" if r.result.converged else "NOT converged"
        agreed = {True: "copies agreed", False: "copies disagreed", None: "no copies"}[r.result.robust]
        print(
            f"   cap {cap}: rotation {r.replay.rotation_deg:+6.1f} deg, {state} in {r.result.rollouts:2d} "
            f"rollouts ({agreed}), {r.wall_time_s:4.1f} s, held by {', '.join(r.replay.holding)}"
        )
    converged = all(r.result.converged for r in refined.values())
    most = max(r.result.rollouts for r in refined.values())
    print(
        f"   all converged: {verdict(converged)}; most rollouts {most} <= {settings.budget}: "
        f"{verdict(most <= settings.budget)}; wall {total:.1f} s <= 60 s: {verdict(total <= 60.0)}"
    )

    print(f"2. robustness: {args.samples} perturbed scenes per cap, within 90 +- 10 deg")
    rates = []
    for cap, r in refined.items():
        report = robustness(cap, r.policy(), r.trial.executed, samples=args.samples, seed=args.seed)
        rotations = np.asarray(report.rotations_deg)
        rates.append(report.rate)
        print(
            f"   cap {cap}: {sum(report.within):2d}/{args.samples} = {100 * report.rate:3.0f}% "
            f"(mean {np.nanmean(rotations):.1f}, sd {np.nanstd(rotations):.1f} deg; "
            f"{report.wall_time_s:.1f} s)"
            f" {verdict(report.rate >= 0.8)}"
        )

    print("3. fresh refinement = committed data/refined/capN.json")
    for cap, r in refined.items():
        path = refined_path(cap)
        same = path.is_file() and np.array_equal(
            load_refined(path).magnitudes.quanta, r.result.magnitudes.quanta
        )
        state = "same magnitudes" if same else "DIFFERENT (or missing): re-run scripts/refine_gist.py"
        print(f"   cap {cap}: {state}")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
