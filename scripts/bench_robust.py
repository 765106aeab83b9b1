"""Benchmark the robust labelling (gist_sim.gist.robust) on one core: whole-glove frames/s and stages.

Target: >= 500,000 glove frames/s (5 fingers) at sigma 5, on the synthetic raw-count stream
of `bench_extract.py` (integer random walks with holds). The stage times come from cProfile
(cumulative seconds in each stage function during one extra run, with profiling overhead).

    python scripts/bench_robust.py [--frames 540000] [--seed 0] [--repeats 3]
"""

from __future__ import annotations

import cProfile
import pstats
import time

from bench_extract import best_time, synthetic_recording  # sets one BLAS thread before numpy loads

from gist_sim.cli import ArgumentParser, run_cli
from gist_sim.gist import robust as rg

TARGET = 500_000
STAGES = (
    "estimate_noise_floor",
    "play_operator",
    "motion_scale",
    "finger_evidence",
    "spread",
    "unary_costs",
    "potts_viterbi",
    "_backtrack",
    "finger_result",
)


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=540_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=3, help="best of this many runs")
    args = parser.parse_args(argv)

    recording = synthetic_recording(args.frames, args.seed)
    params = rg.RobustParams()
    seconds = best_time(lambda: rg.robust_extract(recording, params), args.repeats)
    cpu = []
    for _ in range(args.repeats):
        start = time.process_time()
        rg.robust_extract(recording, params)
        cpu.append(time.process_time() - start)
    for clock, t in (("wall clock", seconds), ("CPU time", min(cpu))):
        rate = args.frames / t
        verdict = "ok" if rate >= TARGET else "BELOW TARGET"
        print(
            f"robust, sigma {params.sigma:g}, {clock}: {args.frames} frames x 5 fingers in {t:.3f} s = "
            f"{rate:,.0f} frames/s (target {TARGET:,}: {verdict})"
        )
    profile = cProfile.Profile()
    profile.runcall(rg.robust_extract, recording, params)
    stats = pstats.Stats(profile).stats  # {(file, line, name): (calls, ..., tottime, cumtime, ...)}
    for stage in STAGES:
        cumulative = sum(
            row[3] for (path, _, name), row in stats.items() if name == stage and "robust" in path
        )
        print(f"  {stage:22s} {cumulative:.3f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
