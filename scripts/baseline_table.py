#!/usr/bin/env python
"""Print docs/transfer.md's table: per cap, the gist policy's rotation beside the joint-replay baseline's.

python scripts/baseline_table.py

Each cap runs the trial its committed refined record was refined on, both methods from the
same pre-grasp.
"""

from __future__ import annotations

from gist_sim.cli import ArgumentParser, run_cli
from gist_sim.replay import baseline_table


def main(argv: list[str] | None = None) -> int:
    ArgumentParser(description=__doc__.splitlines()[0]).parse_args(argv)
    return run_cli(lambda: print(baseline_table()) or 0)


if __name__ == "__main__":
    raise SystemExit(main())
