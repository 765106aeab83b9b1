"""Benchmark the robust labelling (gist_sim.robust_gist) on one core: whole-glove frames/s per stage.

Target: >= 500,000 glove frames/s (5 fingers) at sigma 5, on the synthetic raw-count stream
of `bench_extract.py` (integer random walks with holds).

    python scripts/bench_robust.py [--frames 540000] [--seed 0] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from bench_extract import best_time, synthetic_recording  # sets one BLAS thread before numpy loads it

from gist_sim import robust_gist as rg
from gist_sim.glove import FINGERS

TARGET = 500_000


def stage_times(values: np.ndarray, params: rg.RobustParams) -> dict[str, float]:
    """Seconds spent in each stage of `robust_labels` on (F, N, 4) values (one run)."""
    f, n, _ = values.shape
    times: dict[str, float] = {}
    clock = time.perf_counter()

    def lap(name: str) -> None:
        nonlocal clock
        now = time.perf_counter()
        times[name] = now - clock
        clock = now

    columns = values.transpose(1, 0, 2).reshape(n, f * 4)
    floors = rg.estimate_noise_floor(columns, params)
    lap("noise floor")
    tracked = rg.play_operator(columns, floors)
    lap("dead-zone tracking")
    diffs = np.diff(tracked, axis=0).T.reshape(f, 4, n - 1)
    floors = floors.reshape(f, 4)
    scales = rg.motion_scale(diffs)
    intensities = np.concatenate([rg.finger_evidence(diffs[i], scales[i], params) for i in range(f)])
    lap("Eq. 1 intensities")
    evidence = rg.spread(intensities, params.sigma, params.truncate).reshape(f, rg.N_LABELS, n - 1)
    lap("Eq. 2 spreading")
    costs = rg.unary_costs(evidence)
    lap("unary costs")
    nodes = rg.potts_viterbi(costs, params.switch_penalty) + 1
    lap("Viterbi")
    for i in range(f):
        rg.finger_result(nodes[i], diffs[i], evidence[i], floors[i])
    lap("segments")
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=540_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=3, help="best of this many runs")
    args = parser.parse_args()

    recording = synthetic_recording(args.frames, args.seed)
    params = rg.RobustParams()
    values = np.stack([recording.finger_values(f) for f in FINGERS])
    seconds = best_time(lambda: rg.robust_extract(recording, params), args.repeats)
    rate = args.frames / seconds
    verdict = "ok" if rate >= TARGET else "BELOW TARGET"
    print(
        f"robust, sigma {params.sigma:g}: {args.frames} frames x 5 fingers in {seconds:.3f} s = "
        f"{rate:,.0f} frames/s (target {TARGET:,}: {verdict})"
    )
    for name, t in stage_times(values, params).items():
        print(f"  {name:20s} {t:.3f} s")


if __name__ == "__main__":
    main()
