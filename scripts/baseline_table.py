#!/usr/bin/env python
"""Print the README's table: per cap, the gist policy's rotation beside the joint-replay baseline's.

python scripts/baseline_table.py [--trial K]
"""

from __future__ import annotations

import argparse

from gist_sim.cli import run_cli
from gist_sim.replay import baseline_table


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trial", type=int, default=1, help="bundled trial 1-5 of each cap (default 1)")
    args = parser.parse_args()

    def run() -> int:
        print(baseline_table(trial=args.trial))
        return 0

    return run_cli(run)


if __name__ == "__main__":
    raise SystemExit(main())
