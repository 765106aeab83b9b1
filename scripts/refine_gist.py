#!/usr/bin/env python
"""Refine the step magnitudes that make a cap's action gist turn its cap by 90 degrees.

    python scripts/refine_gist.py --cap 3
    python scripts/refine_gist.py --cap all --json out/refined.json
    python scripts/refine_gist.py --cap 2 --budget 120 --tune-grasp --robust 2 --plot out/refine.png
    python scripts/refine_gist.py --cap 3 --hand-xml ../shared/menagerie_shadow_hand/right_hand.xml
    python scripts/refine_gist.py --law

Runs gist_sim.refine on the gist (robust preset, or --preset paper) of cap N's bundled
demonstration (the twist phase the replay executes), starting from the default magnitudes,
searching again with their travel held where undetermined axes (directions the gist did not
give) carry the turn, then certifies it (gist_sim.certify: the mirrored gist refined with the
same budget, the idle gist, the ablation; --no-controls skips the controls and leaves certified
null), and writes out/data/refined/capN.json (magnitudes, the pre-grasp used, rotation,
converged, specificity, ablation, certified, rollouts of every search, held_axes, axis_passes,
history, seed, versions), or into --out-dir, each cap's as soon as it is done (interrupted,
--cap all keeps the caps already finished). Only
--update-committed rewrites the committed data/refined/capN.json that the replay reads. Other
hands (--hand-xml) and sizes (--cap-diameter) get their own file names.
--law refines the size law of each --cap's gist instead (gist_sim.refine.refine_law: the gist
of that cap's bundled trial on every size of TRAINING_MM at once) and writes size_law.json
there for cap 3's gist (the paper's common twist), size_law_capN.json for another cap's; a cap
whose gist has the name of one refined before it (cap 4's is cap 3's) gets no second law.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path

from gist_sim import validate
from gist_sim.certify import certify_cap, report_lines
from gist_sim.cli import ArgumentParser, cap_selection, random_seed, rollout_budget, run_cli
from gist_sim.demo import bundled_demo, truth_path
from gist_sim.errors import GistSimError
from gist_sim.files import check_outputs, regenerated_path, write_json
from gist_sim.gist import PRESETS
from gist_sim.paths import REPO_ROOT
from gist_sim.policy import DEFAULT_TIMING, MAX_HOLD_S
from gist_sim.refine import (
    DEFAULT_ROBUST_COPIES,
    LAW_BUDGET,
    OBJECTIVES,
    POLISH_GAINS,
    ROBUST_OBJECTIVE_COPIES,
    ROBUST_REFINEMENT,
    RefineSettings,
    axis_pass_note,
    law_path,
    plot_history,
    refine_cap,
    refine_law,
    refined_name,
    save_refined,
)
from gist_sim.replay import REFINED_DIR, demo_path
from gist_sim.signature import GistName
from gist_sim.trial import load_trial

#: Options of a cap's refinement that `--law` does not take.
NOT_WITH_LAW = (
    "hand_xml", "cap_diameter", "tune_grasp", "objective", "robust", "polish", "hold", "json", "plot",
    "no_controls",
)




def parse(argv: list[str] | None = None) -> argparse.Namespace:
    p = ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__.split("\n\n", 2)[2],
                       formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    p.add_argument(
        "--cap", type=cap_selection, default=[3], metavar="N|all", help="table cap 1-4 or all (default 3)"
    )
    p.add_argument("--law", action="store_true",
                   help="refine the size law of each --cap's gist over all cap sizes jointly")  # fmt: skip
    p.add_argument("--every-size", action="store_true",
                   help="--law: run every candidate on every size, not the check sizes only for laws "
                        "that meet the table caps (2.25x the rollouts a candidate; for a gist whose "
                        "search does not meet the table)")  # fmt: skip
    p.add_argument("--objective", choices=OBJECTIVES,
                   help="score every candidate on the perturbed copies (robust, default) or on the "
                        "nominal scene, the copies verifying its hits (nominal; --law: always)")  # fmt: skip
    p.add_argument("--budget", type=rollout_budget,
                   help=f"rollouts per search, every scene copy counted; a search again without undetermined "
                        "axes that carried the turn gets it again and the polish adds its own "
                        f"(default {ROBUST_REFINEMENT.budget}; "
                        f"nominal: {RefineSettings.budget}; --law: {LAW_BUDGET} in all)")  # fmt: skip
    p.add_argument("--seed", type=random_seed, default=0, help="seed of the search (default 0)")
    p.add_argument("--trial", type=int, choices=range(1, 6), metavar="K",
                   help="bundled trial 1-5 whose gist to refine (default: the replay's, "
                        "gist_sim.trial.DEFAULT_TRIALS)")  # fmt: skip
    p.add_argument("--hand-xml", metavar="PATH", help="another Shadow hand MJCF (e.g. the Menagerie hand)")
    p.add_argument(
        "--cap-diameter", type=float, metavar="MM", help="any cap size, 25-80 mm (the gist stays cap N's)"
    )
    p.add_argument(
        "--tune-grasp",
        action="store_true",
        help="let the declared pre-grasp options compete (placement, squeeze)",
    )
    accepted = math.ceil(ROBUST_REFINEMENT.robust_share * ROBUST_OBJECTIVE_COPIES - 1e-9)
    p.add_argument("--hold", type=float, metavar="S",
                   help="seconds the last targets are held after the stroke before the cap angle "
                        f"is judged (default {DEFAULT_TIMING.hold_s:g}; see docs/transfer.md, "
                        "'Does the cap stay turned?')")  # fmt: skip
    p.add_argument("--robust", type=int, metavar="K",
                   help=f"perturbed scenes per candidate (K+1 rollouts each; default "
                        f"{ROBUST_OBJECTIVE_COPIES}, of which {accepted} must end "
                        f"within 90 +- 10, the same share of any K; cap 1's record: 32, with "
                        f"--budget 7920); nominal: per hit, all within 90 +- 10 (default "
                        f"{DEFAULT_ROBUST_COPIES}, 0: none)")  # fmt: skip
    lighter = " and ".join(format(-o, "g") for o in ROBUST_REFINEMENT.polish_squeeze_offsets_mm)
    p.add_argument("--polish", type=int, metavar="K",
                   help=f"after an accepted hit, its travels at common gains "
                        f"{', '.join(map(str, POLISH_GAINS))} (robust objective: at its pre-grasp "
                        f"squeeze and {lighter} mm lighter) on K further perturbed scenes (a "
                        f"Sobol design, a power of two), keeping the pair with most within 90 +- 10 "
                        f"(default {ROBUST_REFINEMENT.polish_copies}; nominal objective: none)")  # fmt: skip
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--out-dir",
        type=Path,
        metavar="DIR",
        help="an existing folder for the refined files (default: out/data/refined)",
    )
    where.add_argument("--update-committed", action="store_true",
                       help="rewrite the committed data/refined/ (the replay reads it)")  # fmt: skip
    p.add_argument(
        "--json", metavar="OUT.json", help="also write the per-cap results (replay keys + history)"
    )
    p.add_argument("--plot", metavar="OUT.png", help="draw every candidate's rotation against the rollouts")
    p.add_argument(
        "--preset", choices=tuple(PRESETS), default="robust", help="gist extractor (default: robust)"
    )
    p.add_argument(
        "--no-controls",
        action="store_true",
        help="skip the controls (the mirrored gist's refinement, half the time): certified null",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)

    def run() -> int:
        if args.every_size and not args.law:
            raise GistSimError("--every-size belongs to --law: add --law, or leave --every-size out")
        values = {f"--{n.replace('_', '-')}": getattr(args, n) for n in NOT_WITH_LAW}
        given = [option for option, v in values.items() if v is not None and v is not False]  # 0 is given
        if args.law and given:
            raise GistSimError(
                f"--law refines the project hand's size law on every training size and writes only the law "
                f"files: leave out {', '.join(given)}"
            )
        out_dir = args.out_dir or regenerated_path(REFINED_DIR, args.update_committed)
        if args.law:
            return refine_size_law(args, out_dir)
        args.objective = args.objective or "robust"
        for option, copies in (("--robust", args.robust), ("--polish", args.polish)):
            if copies is not None:
                validate.whole(copies, option, 0, validate.MAX_SCENES)
        if args.robust == 0 and args.objective == "robust":
            raise GistSimError("--robust 0 leaves the robust objective no perturbed copies to score on: "
                               "give --robust 1 or more, or --objective nominal")  # fmt: skip
        if args.polish and not validate.is_power_of_two(args.polish):
            raise GistSimError(f"--polish must be 0 or a power of two (a Sobol design), got {args.polish}")
        demos = {cap: None if args.trial is None else bundled_demo(cap, args.trial) for cap in args.cap}
        played = [demo_path(cap, demo) for cap, demo in demos.items()]
        records = {c: out_dir / refined_name(c, args.hand_xml, args.cap_diameter) for c in args.cap}
        record_outputs = {f"the cap {cap} record": (path, ".json") for cap, path in records.items()}
        check_outputs(
            {"--out-dir": (out_dir, "/"), "--json": (args.json, ".json"), "--plot": (args.plot, ".png")}
            | record_outputs,
            [args.hand_xml, *played, *map(truth_path, played)],
            committed=["--out-dir", *record_outputs] if args.update_committed else (),
        )
        base = ROBUST_REFINEMENT if args.objective == "robust" else RefineSettings()
        settings = dataclasses.replace(
            base, budget=base.budget if args.budget is None else args.budget, seed=args.seed,
            polish_copies=base.polish_copies if args.polish is None else args.polish,
        )
        timing = DEFAULT_TIMING
        if args.hold is not None:  # checked here to name the option ('hold_s must be ...' did not)
            hold = validate.number(args.hold, "--hold", 0.0, MAX_HOLD_S, unit="s")
            timing = dataclasses.replace(DEFAULT_TIMING, hold_s=hold)
        results, searches = [], {}
        for cap, demo in demos.items():
            refined = refine_cap(cap, args.hand_xml, args.cap_diameter, demo, settings=settings,
                                 tune_grasp=args.tune_grasp, robust_copies=args.robust, timing=timing,
                                 progress=not args.quiet, preset=args.preset)  # fmt: skip
            refined = certify_cap(refined, controls=not args.no_controls)
            results.append(refined.replay_json())
            searches[f"cap {cap} ({refined.scene.cap.diameter_mm:g} mm)"] = refined.result
            r, replayed = refined.result, refined.replay
            agreed = {True: " (robust)", False: " (not robust)", None: ""}[r.robust]
            if r.robust is None and r.converged and refined.robust_copies:
                agreed = " (not run on its perturbed copies: the budget ran out first)"
            print(
                f"cap {cap} ({refined.scene.cap.diameter_mm:g} mm): "
                f"rotation {replayed.rotation_deg:+.1f} deg, "
                f"{'converged' if r.converged else 'NOT converged'} in {r.rollouts} rollouts"
                f"{agreed}, "
                f"held by {', '.join(replayed.holding) or 'no fingertip'}, {refined.wall_time_s:.1f} s wall, "
                f"{args.preset} gist"
            )
            notes = [axis_pass_note(p) for p in r.axis_passes] + report_lines(refined.certification)
            print("\n".join("  " + line for line in notes))
            # at once: a later cap's failure must not lose this one's minutes of work
            print(f"wrote {save_refined(refined.record(), records[cap])}")
        if args.json is not None:
            write_json(args.json, {"caps": results})
            print(f"wrote {args.json}")
        if args.plot is not None:
            print(f"wrote {plot_history(searches, args.plot)}")
        return 0 if all(r["converged"] for r in results) else 1

    return run_cli(run)


def refine_size_law(args: argparse.Namespace, out_dir: Path) -> int:
    """`--law`: refine the size law of each `--cap`'s bundled trial and write its law file."""
    demos = {cap: None if args.trial is None else bundled_demo(cap, args.trial) for cap in args.cap}
    played = {cap: demo_path(cap, demo) for cap, demo in demos.items()}
    paths = {cap: law_path(cap, out_dir) for cap in args.cap}
    outputs = {"--out-dir": (out_dir, "/")} | {f"cap {c}'s size law": (p, ".json") for c, p in paths.items()}
    check_outputs(
        outputs,
        [f for path in played.values() for f in (path, truth_path(path))],
        committed=list(outputs) if args.update_committed else (),
    )
    settings = RefineSettings(budget=LAW_BUDGET if args.budget is None else args.budget, seed=args.seed)
    converged, refined_for = True, {}  # cap whose law was refined here -> its gist's name
    for cap, demo in demos.items():
        trial = load_trial(cap, demo, preset=args.preset)
        name = GistName.of(trial.executed)
        same = next((c for c, n in refined_for.items() if n.matches(name)), None)
        if same is not None:  # caps 3 and 4 share the common twist: one law serves both
            print(f"cap {cap}'s gist is cap {same}'s ({name}): {paths[same].name} serves both")
            continue
        refined_for[cap] = name
        refined = refine_law(trial.executed, args.preset, settings=settings, screen=not args.every_size,
                             progress=not args.quiet)  # fmt: skip
        refined.gist_source = {"demo": str(played[cap].relative_to(REPO_ROOT)), "frames": list(trial.frames)}
        law = refined.best.law
        print(
            f"size law of cap {cap}'s gist ({args.preset}: {law.gist}): "
            f"{'converged' if refined.converged else 'NOT converged'} in {refined.rollouts} rollouts, "
            f"{refined.wall_time_s:.1f} s wall"
        )
        print("  " + ", ".join(f"{d:g} mm {o.rotation_deg:+.1f}" for d, o in refined.best.outcomes.items()))
        print(f"wrote {save_refined(refined.record(), paths[cap])}")
        converged &= refined.converged
    return 0 if converged else 1


if __name__ == "__main__":
    sys.exit(main())
