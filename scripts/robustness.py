#!/usr/bin/env python
"""How robust are the refined policies? Each cap's refined gist on perturbed physics.

    python scripts/robustness.py --cap all
    python scripts/robustness.py --cap 3 --samples 64 --json robustness.json

For every cap, the committed data/refined/capN.json (or --refined-dir) runs on --samples
seeded perturbations of its scene (contact friction +-25%, thread friction +-50%, actuator
kp +-20%, wrist mount +-2 mm per axis); prints the fraction of runs within 90 +- 10 deg.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from gist_sim import validate
from gist_sim.cli import ArgumentParser, cap_selection, random_seed, run_cli
from gist_sim.demo import DEMOS_DIR
from gist_sim.errors import GistSimError
from gist_sim.files import check_outputs, folder_files, write_json
from gist_sim.refine import RobustnessReport, load_cap_record, recorded_trial, robustness
from gist_sim.replay import REFINED_DIR


def parse(argv: list[str] | None = None) -> argparse.Namespace:
    p = ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__.split("\n\n", 2)[2],
                       formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    p.add_argument(
        "--cap", type=cap_selection, default=[1, 2, 3, 4], metavar="N|all", help="caps (default all)"
    )
    p.add_argument("--samples", type=int, default=32, help="perturbed scenes per cap (default 32)")
    p.add_argument("--seed", type=random_seed, default=0, help="seed of the perturbations (default 0)")
    p.add_argument(
        "--window", type=float, default=10.0, help="counted within 90 +- this many deg (default 10)"
    )
    p.add_argument("--refined-dir", type=Path, default=REFINED_DIR, help="where capN.json live")
    p.add_argument("--json", metavar="OUT.json", help="also write every run as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p.parse_args(argv)


def miss_line(report: RobustnessReport) -> str:
    """What the runs outside the window have in common: each perturbation's mean there and within."""
    profile = report.miss_profile()
    scales = (("friction_scale", "contact friction"), ("thread_friction_scale", "thread friction"),
              ("kp_scale", "kp"))  # fmt: skip
    parts = [f"{label} x{profile[name][0]:.2f} (x{profile[name][1]:.2f})" for name, label in scales]
    outside, within = profile["mount_offset_mm"]
    return ", ".join([*parts, f"mount offset {outside:.1f} mm ({within:.1f})"])


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)

    def run() -> int:
        if args.samples < 1:
            raise GistSimError(f"--samples must be at least 1, got {args.samples}")
        validate.number(args.window, "--window", 0.0, 180.0, lo_open=True, unit="deg")  # beyond: every run
        if not args.refined_dir.is_dir():
            raise GistSimError(
                f"--refined-dir {args.refined_dir} is not a folder: give the folder of capN.json"
            )
        paths = {cap: args.refined_dir / f"cap{cap}.json" for cap in args.cap}
        check_outputs({"--json": (args.json, ".json")}, [*paths.values(), *folder_files(DEMOS_DIR)])
        reports = []
        for cap, path in paths.items():
            refined = load_cap_record(path, cap)
            executed = recorded_trial(refined.record, str(path)).executed
            report = robustness(cap, refined, executed, samples=args.samples, seed=args.seed,
                                window_deg=args.window, progress=not args.quiet)  # fmt: skip
            summary = report.to_json()
            reports.append(summary)
            print(
                f"cap {cap}: {summary['within']}/{summary['samples']} within 90 +- {args.window:g} deg "
                f"({100 * report.rate:.0f}%), mean {summary['mean_deg']:.1f}, sd {summary['sd_deg']:.1f}, "
                f"min {summary['min_deg']:.1f} deg ({report.wall_time_s:.1f} s)"
            )
            if not all(report.within):
                outside = len(report.within) - sum(report.within)
                print(f"  the {outside} outside, mean (within): {miss_line(report)}")
        if args.json is not None:
            write_json(args.json, {"caps": reports})
            print(f"wrote {args.json}")
        return 0

    return run_cli(run)


if __name__ == "__main__":
    sys.exit(main())
