"""Write a committed demonstration set (`--set`, default data/demos: 4 caps x 5 trials, csv + .truth.json).

The sets (`gist_sim.demo.DEMO_SETS`): `demos`, the shipped paper twists; `demos_flicker`, the
same trials with the calibrated rest flicker; `demos_variants`, twists whose gist is not the
paper's (still fingers, tightening), with flicker. The files are seeded and reproducible bit
for bit; tests/test_demo.py regenerates and compares.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from gist_sim import validate
from gist_sim.cli import (
    ArgumentParser,
    add_update_committed,
    positive_int,
    random_seed,
    refuse_outputs_with_update_committed,
    run_cli,
)
from gist_sim.demo import DEMO_SEED, DEMO_SETS, MAX_TRIALS, demo_files_in
from gist_sim.errors import GistSimError
from gist_sim.files import check_outputs, regenerated_path


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__)
    parser.add_argument("--set", choices=sorted(DEMO_SETS), default="demos", help="default: %(default)s")
    parser.add_argument("--out", help="an existing output folder (default: out/data/<set>)")
    parser.add_argument("--caps", type=int, nargs="+", choices=(1, 2, 3, 4), help="default: the set's")
    parser.add_argument("--trials", type=positive_int, help="trials per cap (default: the set's)")
    parser.add_argument("--seed", type=random_seed, help=f"seed (default: {DEMO_SEED})")
    parser.add_argument(
        "--flicker",
        type=float,
        metavar="PER_S",
        help="rest flicker, changes/s of a still channel (default: the set's)",
    )
    add_update_committed(parser, "data/<set>/")
    args = parser.parse_args(argv)
    # a committed set is written as DEMO_SETS describes it, or tests/test_demo.py fails on it
    refuse_outputs_with_update_committed(parser, args, "--out", "--caps", "--trials", "--seed", "--flicker")

    def run() -> int:
        chosen = DEMO_SETS[args.set]
        if args.caps is not None:
            chosen = replace(chosen, caps=tuple(args.caps))
        if args.trials is not None:
            chosen = replace(chosen, trials=validate.whole(args.trials, "--trials", 1, MAX_TRIALS))
        if args.flicker is not None:
            flicker = validate.number(args.flicker, "--flicker", 0.0, chosen.sensor.update_hz, unit="1/s")
            chosen = replace(chosen, sensor=replace(chosen.sensor, flicker_per_s=flicker))
        if args.update_committed:
            chosen.folder.mkdir(exist_ok=True)
        given = args.out is not None
        args.out = args.out or str(regenerated_path(chosen.folder, args.update_committed))
        check_outputs({"--out": (args.out, "/")}, committed=("--out",) if args.update_committed else ())
        names = chosen.files()
        if given:  # a folder of the user's: its recordings may carry these names
            taken = [name for name in names if (Path(args.out) / name).exists()]
            what = "that this run would replace"
        else:  # ours (out/): earlier runs' other trials would be mixed with this run's
            taken = sorted(set(demo_files_in(args.out)) - set(names))
            what = "from an earlier run that this run does not write"
        if taken:
            more = f" and {len(taken) - 1} more file(s)" if len(taken) > 1 else ""
            raise GistSimError(f"{args.out} already holds {taken[0]}{more} {what}: give an empty "
                               "--out folder or remove them first")  # fmt: skip
        written = chosen.write(args.out, seed=DEMO_SEED if args.seed is None else args.seed)
        print(f"wrote {len(written)} files to {args.out}")
        return 0

    return run_cli(run)


if __name__ == "__main__":
    raise SystemExit(main())
