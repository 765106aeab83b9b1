#!/usr/bin/env python
"""How robust are the refined policies? Each cap's refined gist on perturbed physics.

    python scripts/robustness.py --cap all
    python scripts/robustness.py --cap 3 --samples 64 --json out/robustness.json
    python scripts/robustness.py --cap all --seed 0 5 11 23 37 41 53 61 67

For every cap, the committed data/refined/capN.json (or --refined-dir) runs on --samples
seeded perturbations of its scene (contact friction +-25%, thread friction +-50%, actuator
kp +-20%, wrist mount +-2 mm per axis); prints the fraction of runs within 90 +- 10 deg.
With several --seed values each seed draws its own scenes, and a table per cap and seed ends
the run, with how many seeds reach --target (a rate that must hold at any seed is met only
where it holds at each).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from gist_sim import validate
from gist_sim.cli import ArgumentParser, cap_selection, random_seed, run_cli, scene_count
from gist_sim.demo import DEMOS_DIR
from gist_sim.files import check_outputs, folder_files, write_json
from gist_sim.refine import RobustnessReport, check_refined_dir, load_cap_record, recorded_trial, robustness
from gist_sim.replay import REFINED_DIR


def parse(argv: list[str] | None = None) -> argparse.Namespace:
    p = ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__.split("\n\n", 2)[2],
                       formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    p.add_argument(
        "--cap", type=cap_selection, default=[1, 2, 3, 4], metavar="N|all", help="caps (default all)"
    )
    p.add_argument("--samples", type=scene_count, default=32, help="perturbed scenes per cap (default 32)")
    p.add_argument("--seed", type=random_seed, nargs="+", default=[0], metavar="SEED",
                   help="seed(s) of the perturbations, each its own --samples scenes (default 0)")
    p.add_argument("--target", type=float, default=90.0, metavar="PCT",
                   help="with several seeds, count the seeds whose rate is at least this (default 90)")
    p.add_argument(
        "--window", type=float, default=10.0, help="counted within 90 +- this many deg (default 10)"
    )
    p.add_argument("--refined-dir", type=Path, default=REFINED_DIR,
                   help="where capN.json live (default: data/refined)")  # fmt: skip
    p.add_argument("--json", metavar="OUT.json", help="also write every run as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p.parse_args(argv)


def miss_line(report: RobustnessReport) -> str:
    """What the runs outside the window have in common: each perturbation's mean there and within
    ("none within" where every run is outside)."""
    profile = report.miss_profile()
    scales = (("friction_scale", "contact friction"), ("thread_friction_scale", "thread friction"),
              ("kp_scale", "kp"))  # fmt: skip

    def within(value: float, text: str) -> str:
        return "none within" if np.isnan(value) else text

    parts = [f"{label} x{profile[name][0]:.2f} ({within(profile[name][1], f'x{profile[name][1]:.2f}')})"
             for name, label in scales]  # fmt: skip
    outside, inside = profile["mount_offset_mm"]
    return ", ".join([*parts, f"mount offset {outside:.1f} mm ({within(inside, f'{inside:.1f}')})"])


def _deg(value: float | None) -> str:
    """A statistic of the rotations, or "-" where every run went unstable."""
    return "-" if value is None else f"{value:.1f}"


def seed_table(within: dict[tuple[int, int], int], caps: list[int], seeds: list[int], samples: int,
               target_pct: float) -> str:
    """A Markdown table, a row per seed and a column per cap, of the runs within the window; then
    per cap the total and how many seeds reach `target_pct` (the worst seeds named, in the order given)."""
    lines = ["| seed | " + " | ".join(f"cap {c}" for c in caps) + " |", "|---|" + "---|" * len(caps)]
    lines += [f"| {s} | " + " | ".join(f"{within[c, s]}/{samples}" for c in caps) + " |" for s in seeds]
    lines.append("")
    for c in caps:
        counts = [within[c, s] for s in seeds]
        total, runs = sum(counts), samples * len(seeds)
        worst = [str(s) for s, k in zip(seeds, counts, strict=True) if k == min(counts)]
        reached = sum(100.0 * k / samples >= target_pct for k in counts)
        lines.append(
            f"cap {c}: {total}/{runs} ({100 * total / runs:.1f}%); {reached} of {len(seeds)} seeds at "
            f">= {target_pct:g}% (worst: seed{'s' * (len(worst) > 1)} {', '.join(worst)}, "
            f"{min(counts)}/{samples})"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)

    def run() -> int:
        validate.number(args.window, "--window", 0.0, 180.0, lo_open=True, unit="deg")  # beyond: every run
        validate.number(args.target, "--target", 0.0, 100.0, unit="%")
        check_refined_dir(args.refined_dir)
        paths = {cap: args.refined_dir / f"cap{cap}.json" for cap in args.cap}
        check_outputs({"--json": (args.json, ".json")}, [*paths.values(), *folder_files(DEMOS_DIR)])
        seeds = list(dict.fromkeys(args.seed))  # a repeated seed draws the same scenes
        policies = {cap: load_cap_record(path, cap) for cap, path in paths.items()}  # all before the work
        reports, within = [], {}
        for cap, path in paths.items():
            refined = policies[cap]
            executed = recorded_trial(refined.record, str(path)).executed
            for seed in seeds:
                report = robustness(cap, refined, executed, samples=args.samples, seed=seed,
                                    window_deg=args.window, progress=not args.quiet)  # fmt: skip
                summary = {"seed": seed, **report.to_json()}
                reports.append(summary)
                within[cap, seed] = summary["within"]
                label = f"cap {cap}" if len(seeds) == 1 else f"cap {cap}, seed {seed}"
                print(
                    f"{label}: {summary['within']}/{summary['samples']} within 90 +- {args.window:g} deg "
                    f"({100 * report.rate:.0f}%), mean {_deg(summary['mean_deg'])}, "
                    f"sd {_deg(summary['sd_deg'])}, min {_deg(summary['min_deg'])} deg "
                    f"({report.wall_time_s:.1f} s)"
                )
                if not all(report.within):
                    outside = len(report.within) - sum(report.within)
                    print(f"  the {outside} outside, mean (within): {miss_line(report)}")
        if len(seeds) > 1:
            print(seed_table(within, list(paths), seeds, args.samples, args.target))
        if args.json is not None:
            write_json(args.json, {"seeds": seeds, "caps": reports})
            print(f"wrote {args.json}")
        return 0

    return run_cli(run)


if __name__ == "__main__":
    sys.exit(main())
