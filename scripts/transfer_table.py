#!/usr/bin/env python
"""Cross-size transfer: the gist of cap k's demonstration executed on cap m (a 4 x 4 table).

    python scripts/transfer_table.py
    python scripts/transfer_table.py --refined-dir data/refined --json out/transfer.json

Each cell is the final cap rotation in degrees as "A / B / C": A with the step magnitudes refined
on cap k (the gist's own cap), B with those refined on cap m (the cap it runs on), C with the
size law of cap k's gist (data/refined/size_law.json for the paper's common twist,
size_law_capN.json for another cap's gist; or the --law files) at cap m's diameter. Each scene
uses the pre-grasp stored in its data/refined/capM.json; the gist is the twist phase of the
bundled trial that capK.json was refined on. The diagonal is the refined result itself.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from gist_sim.cli import ArgumentParser, run_cli
from gist_sim.demo import DEMOS_DIR
from gist_sim.errors import GistSimError
from gist_sim.files import check_outputs, folder_files, write_json
from gist_sim.refine import (
    check_refined_dir,
    law_files,
    load_law,
    off_diagonal_within,
    transfer_markdown,
    transfer_table,
)
from gist_sim.replay import REFINED_DIR
from gist_sim.scene import CAPS

#: The cross-size target's window: an off-diagonal cell counts within 90 +- 10.
WINDOW_DEG = 10.0


def parse(argv: list[str] | None = None) -> argparse.Namespace:
    p = ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__.split("\n\n", 2)[2],
                       formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    p.add_argument("--refined-dir", type=Path, default=REFINED_DIR,
                   help="where capN.json live (default: data/refined)")  # fmt: skip
    p.add_argument("--law", type=Path, action="append", metavar="PATH",
                   help="a size law (repeat for several: each gist takes the law of its name, else "
                        "the first; default: the committed laws)")  # fmt: skip
    p.add_argument("--json", metavar="OUT.json", help="also write the cells as JSON")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)

    def run() -> int:
        check_refined_dir(args.refined_dir)
        law_paths = args.law or law_files()
        if not law_paths:
            raise GistSimError(
                f"no size law in {REFINED_DIR}: run scripts/refine_gist.py --law --update-committed"
            )
        read = [*(args.refined_dir / f"cap{cap}.json" for cap in CAPS), *folder_files(DEMOS_DIR), *law_paths]
        check_outputs({"--json": (args.json, ".json")}, read)
        cells = transfer_table(refined_dir=args.refined_dir, laws=[(p, load_law(p)) for p in law_paths])
        print("laws: " + ", ".join(f"cap {c.gist_cap}'s gist {c.law}" for c in cells if c.scene_cap == 1))
        print(transfer_markdown(cells, {cap: spec.diameter_mm for cap, spec in CAPS.items()}))
        counts = off_diagonal_within(cells, WINDOW_DEG)
        print(
            f"off-diagonal cells within 90 +- {WINDOW_DEG:g}: own {counts['own']}, "
            f"scene's {counts['scene']}, law {counts['law']} of {counts['cells']}"
        )
        if args.json is not None:
            write_json(args.json, [dataclasses.asdict(c) for c in cells])
            print(f"wrote {args.json}")
        return 0

    return run_cli(run)


if __name__ == "__main__":
    sys.exit(main())
