#!/usr/bin/env python
"""What is the gist worth? The gist refiner beside CMA-ES and PPO without the gist, per cap.

    python scripts/baseline_rl.py --cap 3 --methods gist,cma
    python scripts/baseline_rl.py --cap all --ppo-steps 20000 --update-committed

Per cap: rollouts (CMA-ES, the refiner) or environment steps (PPO) until the first rollout
ends within 90 +- 5 deg held by two digits, the rotation of the answer, and how many of the
robustness study's 32 perturbed scenes it turns within 90 +- 10 deg (gist_sim.env.baselines).
PPO needs the [rl] extra (pip install -e '.[rl]'). Writes a Markdown table (default
out/docs/baselines.md; the committed docs/baselines.md with --update-committed) and, with
--json, every figure.
"""

from __future__ import annotations

import argparse
import sys

from gist_sim.cli import (
    ArgumentParser,
    add_update_committed,
    cap_selection,
    positive_int,
    random_seed,
    refuse_outputs_with_update_committed,
    run_cli,
    scene_count,
)
from gist_sim.env.baselines import (
    BaselineResult,
    cma_baseline,
    gist_nominal_figures,
    gist_refiner_figures,
    markdown,
)
from gist_sim.files import check_outputs, regenerated_path, write_json, write_text
from gist_sim.paths import REPO_ROOT
from gist_sim.progress import progress_bar

METHODS = ("gist", "cma", "ppo")


def methods(text: str) -> list[str]:
    """argparse type for --methods: a comma list of gist, cma, ppo."""
    chosen = [m.strip() for m in text.split(",") if m.strip()]
    unknown = [m for m in chosen if m not in METHODS]
    if unknown or not chosen:
        raise argparse.ArgumentTypeError(f"expected a comma list of {', '.join(METHODS)}, got {text!r}")
    return chosen


def parse(argv: list[str] | None = None) -> argparse.Namespace:
    p = ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__.split("\n\n", 2)[2],
                       formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    p.add_argument(
        "--cap", type=cap_selection, default=[1, 2, 3, 4], metavar="N|all", help="caps (default all)"
    )
    p.add_argument(
        "--methods", type=methods, default=list(METHODS), help="comma list of gist, cma, ppo (default all)"
    )
    p.add_argument(
        "--cma-budget", type=positive_int, default=600, help="CMA-ES rollouts per cap (default 600)"
    )
    p.add_argument(
        "--ppo-steps", type=positive_int, default=20_000, help="PPO environment steps per cap (default 20000)"
    )
    p.add_argument("--samples", type=scene_count, default=32, help="perturbed scenes per cap (default 32)")
    p.add_argument(
        "--seed", type=random_seed, default=0,
        help="seed of the searches: the gist refiner's nominal run, CMA-ES and PPO (default 0)",
    )  # fmt: skip
    p.add_argument(
        "--out", help="Markdown table (default out/docs/baselines.md; docs/baselines.md is committed)"
    )
    add_update_committed(p, "docs/baselines.md")
    p.add_argument("--json", metavar="OUT.json", help="also write every figure as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    args = p.parse_args(argv)
    refuse_outputs_with_update_committed(p, args, "--out")
    return args


def _report(cap: int, result: BaselineResult) -> BaselineResult:
    """Print one method's line and return it."""
    reach = "not reached" if result.to_reach is None else f"reached after {result.to_reach} {result.unit}"
    print(f"cap {cap} {result.method}: {reach} (budget {result.budget} {result.unit}), "
          f"rotation {result.rotation_deg:+.1f} deg, robust {result.robust_within}/"
          f"{result.robust_samples}, {result.wall_s:.0f} s")  # fmt: skip
    return result


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)

    def run() -> int:
        out = args.out or regenerated_path(REPO_ROOT / "docs" / "baselines.md", args.update_committed)
        outputs = check_outputs({"--out": (out, ".md"), "--json": (args.json, ".json")},
                                committed=["--out"] if args.update_committed else ())  # fmt: skip
        if "ppo" in args.methods:
            from gist_sim.env.ppo_baseline import ppo_baseline, require_sb3

            require_sb3()
        results = []
        for cap in progress_bar(args.cap, desc="caps", shown=not args.quiet and len(args.cap) > 1):
            for method in args.methods:
                if method == "gist":
                    results.append(_report(cap, gist_nominal_figures(cap, args.samples, args.seed)))
                    result = gist_refiner_figures(cap, args.samples)
                elif method == "cma":
                    result = cma_baseline(cap, args.cma_budget, args.seed, samples=args.samples,
                                          progress=not args.quiet)  # fmt: skip
                else:
                    result = ppo_baseline(
                        cap, args.ppo_steps, args.seed, args.samples, progress=not args.quiet
                    )
                results.append(_report(cap, result))
        table = markdown(results)
        write_text(outputs["--out"], table + "\n")
        print(f"wrote {outputs['--out']}")
        if outputs["--json"] is not None:
            write_json(outputs["--json"], [r.to_json() for r in results])
            print(f"wrote {outputs['--json']}")
        return 0

    return run_cli(run)


if __name__ == "__main__":
    sys.exit(main())
