#!/usr/bin/env python
"""Why the thumb leaves the cap: its contact over the committed twist, where its gist moves its
tip, and whether holding, reversing, squeezing or moving it keeps it on.

    python scripts/thumb_study.py --cap all
    python scripts/thumb_study.py --cap 3 --json out/thumb.json
    python scripts/thumb_study.py --cap all --plot out/thumb.png

Per cap, with the committed refined policy (exactly what `replay_gist.py --cap N` executes):
when the thumb's distal link leaves the cap for good and the cap angle then; where the thumb's
executed targets would carry its tip with no cap in the way (mm: radial + = away from the cap
axis, tangential + = the unscrewing direction, axial + = up); and the twist with each thumb
group held or reversed, the whole thumb held (its ablation), the thumb's targets 3-12 mm deeper
into the cap, or the thumb placed 15 deg either way along the rim. See docs/transfer.md#the-thumb.
"""

from __future__ import annotations

import argparse
import sys

from gist_sim.cli import ArgumentParser, cap_selection, run_cli
from gist_sim.demo import truth_path
from gist_sim.env import GistAgent, cap_environment
from gist_sim.files import check_outputs, write_json
from gist_sim.replay import REFINED_DIR, choose_magnitudes, demo_path
from gist_sim.thumb import (
    ContactCourse,
    commanded_travel,
    contact_course,
    interventions,
    plot_contact_courses,
)


def parse(argv: list[str] | None = None) -> argparse.Namespace:
    p = ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__.split("\n\n", 2)[2],
                       formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    p.add_argument(
        "--cap", type=cap_selection, default=[1, 2, 3, 4], metavar="N|all", help="caps (default all)"
    )
    p.add_argument("--json", metavar="OUT.json", help="also write every figure as JSON")
    p.add_argument("--plot", metavar="OUT.png", help="also draw each cap's thumb gap and cap angle over time")
    return p.parse_args(argv)


def study(cap: int) -> tuple[dict[str, object], ContactCourse]:
    """The three measurements of `gist_sim.thumb` on table cap `cap`, printed as they come, and
    the thumb's contact course."""
    agent = GistAgent.for_cap(cap)
    env = cap_environment(cap, end_at_target=False, time_limit_s=agent.duration_s)
    contact = contact_course(env, agent)
    course = contact.summary()
    travel = commanded_travel(env.scene, agent)
    rows = interventions(cap)
    leaves = course["leaves_at_tick"]
    print(
        f"cap {cap}: the thumb is on the cap {course['ticks_on_cap']} of {course['ticks']} ticks; "
        + (
            "it stays on"
            if leaves is None
            else f"it leaves at tick {leaves} ({course['leaves_at_s']} s) with the cap at "
            f"{course['cap_deg_when_it_leaves']} deg"
        )  # fmt: skip
        + f"; final cap {course['final_cap_deg']} deg"
    )
    print(f"  {'travel':<12} {'target deg':>10} {'radial mm':>10} {'tangential mm':>14} {'axial mm':>9}")
    for name, move in travel.items():
        change = move.get("target_change_deg")
        print(
            f"  {name:<12} {'' if change is None else f'{change:+.1f}':>10} {move['radial_mm']:>+10.1f}"
            f" {move['tangential_mm']:>+14.1f} {move['axial_mm']:>+9.1f}"
        )
    print(f"  {'variant':<38} {'cap deg':>8} {'thumb ticks on':>15} {'leaves at':>10}  holding at the end")
    for row in rows:
        leaves_at = "-" if row["thumb_leaves_at_tick"] is None else str(row["thumb_leaves_at_tick"])
        print(
            f"  {row['variant']:<38} {row['final_cap_deg']:>+8.1f} {row['thumb_ticks_on_cap']:>15}"
            f" {leaves_at:>10}  {', '.join(row['holding_at_end']) or '-'}"
        )
    executed, held = rows[0]["final_cap_deg"], rows[1]["final_cap_deg"]
    print(f"  thumb ablation: {held - executed:+.1f} deg")
    report = {"cap": cap, "contact": course, "commanded_travel": travel, "interventions": rows,
              "thumb_ablation_deg": round(held - executed, 2)}  # fmt: skip
    return report, contact


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)

    def run() -> int:
        played = [demo_path(cap, choose_magnitudes(cap).demo) for cap in args.cap]
        read = [*(REFINED_DIR / f"cap{cap}.json" for cap in args.cap), *played, *map(truth_path, played)]
        check_outputs({"--json": (args.json, ".json"), "--plot": (args.plot, ".png")}, read)
        studies = {cap: study(cap) for cap in args.cap}
        reports = [report for report, _ in studies.values()]
        if args.plot is not None:
            print(
                f"wrote {plot_contact_courses({c: course for c, (_, course) in studies.items()}, args.plot)}"
            )
        if args.json is not None:
            write_json(args.json, {"caps": reports})
            print(f"wrote {args.json}")
        return 0

    return run_cli(run)


if __name__ == "__main__":
    sys.exit(main())
