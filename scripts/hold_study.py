#!/usr/bin/env python
"""Does the cap stay where the replay leaves it? Each cap's replay, its last targets held longer.

    python scripts/hold_study.py --cap all
    python scripts/hold_study.py --cap 3 --marks 0 0.5 1 2 5 --json out/hold.json

Per cap, the policy `replay_gist.py --cap N` executes (the committed record, or the size law at
--cap-diameter), run through the cap environment, then its last targets held: the cap angle, its
speed and the digits on the cap at the replay's end (the angle every report gives) and at each
of --marks seconds after it. See docs/transfer.md#does-the-cap-stay-turned.
"""

from __future__ import annotations

import argparse
import sys

from gist_sim.cli import ArgumentParser, cap_selection, run_cli
from gist_sim.files import check_outputs, write_json
from gist_sim.hold import HOLD_MARKS_S, checked_marks, hold_study
from gist_sim.scene import cap_spec


def parse(argv: list[str] | None = None) -> argparse.Namespace:
    p = ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__.split("\n\n", 2)[2],
                       formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    p.add_argument(
        "--cap", type=cap_selection, default=[1, 2, 3, 4], metavar="N|all", help="caps (default all)"
    )
    p.add_argument("--cap-diameter", type=float, metavar="MM", help="a cap of this diameter (25-80 mm)")
    p.add_argument(
        "--marks", type=float, nargs="+", metavar="S", default=list(HOLD_MARKS_S),
        help="seconds after the replay's end to report, 0 (its end) always "
             f"(default {' '.join(f'{m:g}' for m in HOLD_MARKS_S)})",
    )  # fmt: skip
    p.add_argument("--json", metavar="OUT.json", help="also write every figure as JSON")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)

    def run() -> int:
        check_outputs({"--json": (args.json, ".json")})
        marks = checked_marks(args.marks)
        if args.cap_diameter is not None:
            cap_spec(3, args.cap_diameter)  # a size out of range is the only line, not after the header
        reports = []
        print(f"{'cap':>4} {'mm':>5} {'after s':>8} {'cap deg':>8} {'deg/s':>7}  digits on the cap")
        for cap in args.cap:
            report = hold_study(cap, args.cap_diameter, marks)
            for point in report.points:
                print(
                    f"{cap:>4} {report.cap_diameter_mm:>5g} {point.after_s:>8g} {point.rotation_deg:>+8.1f}"
                    f" {point.speed_deg_s:>+7.1f}  {', '.join(point.digits) or '-'}"
                )
            ended = (
                "" if report.outcome == "time limit" else f"; ended early: {report.outcome}, {report.message}"
            )
            drift = "no mark reached" if report.drift_deg is None else f"{report.drift_deg:+.1f} deg"
            print(f"     drift over the hold {drift}{ended}")
            reports.append(report.to_json())
        if args.json is not None:
            write_json(args.json, {"caps": reports})
            print(f"wrote {args.json}")
        return 0

    return run_cli(run)


if __name__ == "__main__":
    sys.exit(main())
