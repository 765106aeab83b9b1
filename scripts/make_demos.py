"""Write the shipped demonstrations: data/demos/capN_trialK.csv + .truth.json (4 caps x 5 trials).

The files are seeded and reproducible bit for bit; tests/test_demo.py regenerates and compares.
"""

from __future__ import annotations

from gist_sim.cli import ArgumentParser, add_update_committed, run_cli
from gist_sim.demo import DEMO_SEED, DEMOS_DIR, write_demos
from gist_sim.files import check_outputs
from gist_sim.paths import regenerated_path


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__)
    parser.add_argument("--out", help="an existing output folder (default: out/data/demos)")
    parser.add_argument("--caps", type=int, nargs="+", default=[1, 2, 3, 4], help="caps 1-4")
    parser.add_argument("--trials", type=int, default=5, help="trials per cap (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=DEMO_SEED, help="seed (default: %(default)s)")
    add_update_committed(parser, "data/demos/")
    args = parser.parse_args(argv)

    def run() -> int:
        args.out = args.out or str(regenerated_path(DEMOS_DIR, args.update_committed))
        check_outputs({"--out": (args.out, "/")})
        written = write_demos(args.out, caps=args.caps, trials=args.trials, seed=args.seed)
        print(f"wrote {len(written)} files to {args.out}")
        return 0

    return run_cli(run)


if __name__ == "__main__":
    raise SystemExit(main())
