#!/usr/bin/env python
"""Certify the table caps' own gists and generated gists that are not the paper's twist.

    python scripts/certify_table.py
    python scripts/certify_table.py --caps 3 --variants tighten --json out/certify.json

For each cap (default 1-4) the bundled trial the replay executes, and for each twist variant
(default: still_middle_ring, still_first, tighten, thumb_only) trial 1 generated on that cap
with the demonstrator seed --seed (default: not the committed sets' seed), is refined (robust
preset unless --preset; the robust objective's budget unless --objective nominal) and certified
(gist_sim.certify: the mirrored gist refined with the same budget, the idle gist, the ablation).
Prints a Markdown table: cap, demo, converged, rotation, the mirrored and idle gists' best
rotations, the margin, the digits and the undetermined axes that carry the rotation, the weak
digits, certified, and whether the target is met (each cap certified; each variant not,
except still_middle_ring, whose first finger still twists: n/a).
Exit status 1 when a target is missed. Writes nothing unless given --json (the
generated demonstrations live in a temporary folder). About 5 s per demonstration on 2 cores
with --objective nominal, minutes with the robust objective.
"""

from __future__ import annotations

import argparse
import sys

from gist_sim.certify_table import OTHER_VARIANTS, TABLE_SEED, certify_table, table_markdown
from gist_sim.cli import ArgumentParser, random_seed, run_cli
from gist_sim.errors import GistSimError
from gist_sim.files import check_outputs, write_json
from gist_sim.gist import PRESETS
from gist_sim.refine import OBJECTIVES, ROBUST_REFINEMENT, RefineSettings


def parse(argv: list[str] | None = None) -> argparse.Namespace:
    p = ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__.split("\n\n", 2)[2],
                       formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    p.add_argument("--caps", type=int, nargs="+", choices=(1, 2, 3, 4), default=[1, 2, 3, 4],
                   metavar="N", help="table caps 1-4 (default: all four)")  # fmt: skip
    p.add_argument("--variants", nargs="*", choices=OTHER_VARIANTS, default=list(OTHER_VARIANTS),
                   metavar="NAME", help=f"twist variants, none or of {', '.join(OTHER_VARIANTS)} "
                                        "(default: all)")  # fmt: skip
    p.add_argument("--seed", type=random_seed,
                   help=f"demonstrator seed of the variants (default {TABLE_SEED})")  # fmt: skip
    p.add_argument(
        "--preset", choices=tuple(PRESETS), default="robust", help="gist extractor (default: robust)"
    )
    p.add_argument("--objective", choices=OBJECTIVES, default="robust",
                   help="the refiner's objective, as scripts/refine_gist.py's (default robust)")  # fmt: skip
    p.add_argument("--json", metavar="OUT.json", help="also write the rows (with the reasons) as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)

    def run() -> int:
        if args.seed is not None and not args.variants:
            raise GistSimError("--seed generates the variants' trials: with no --variants it does nothing")
        check_outputs({"--json": (args.json, ".json")})
        settings = ROBUST_REFINEMENT if args.objective == "robust" else RefineSettings()
        caps, variants = list(dict.fromkeys(args.caps)), list(dict.fromkeys(args.variants))  # each once
        seed = TABLE_SEED if args.seed is None else args.seed
        rows = certify_table(caps, variants, seed, settings=settings, preset=args.preset,
                             progress=not args.quiet)  # fmt: skip
        print(table_markdown(rows))
        targeted = [r for r in rows if r.expected is not None]
        met = sum(r.meets_target for r in targeted)
        print(
            f"targets met: {met} of {len(targeted)} (each cap certified; each variant not, but "
            "still_middle_ring, whose first finger twists, either way)"
        )
        if args.json is not None:
            write_json(args.json, [r.to_json() for r in rows])
            print(f"wrote {args.json}")
        return 0 if met == len(targeted) else 1

    return run_cli(run)


if __name__ == "__main__":
    sys.exit(main())
