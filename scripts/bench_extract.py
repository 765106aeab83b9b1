"""Benchmark gist extraction on one core: frames/s, speed-up over the O(N^2) reference, memory.

Targets (issue 2, Sec. 5): whole-glove extraction (5 fingers) of 540,000 frames at
>= 500,000 frames/s for sigma 5 and >= 150,000 frames/s for sigma 20; >= 100x the
reference at 10,000 frames; peak memory linear in N. The robust preset (gist fidelity issue),
through the same `extract(recording, "robust")` call: >= 500,000 frames/s at sigma 5
(`bench_robust.py` times its stages).

    python scripts/bench_extract.py [--frames 540000] [--seed 0] [--repeats 3]
"""

from __future__ import annotations

import os

# One core: must be set before numpy loads its BLAS.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import time  # noqa: E402
import tracemalloc  # noqa: E402

import numpy as np  # noqa: E402

from gist_sim.cli import ArgumentParser, frame_count, positive_int, random_seed, run_cli  # noqa: E402
from gist_sim.gist import extract, reference_finger  # noqa: E402
from gist_sim.glove import CYBERGLOVE_CHANNELS, FINGERS, GloveRecording  # noqa: E402

RATE_HZ = 150.0


def synthetic_recording(n_frames: int, seed: int) -> GloveRecording:
    """A raw-count CyberGlove-like stream: integer random walks with holds (many zero steps)."""
    rng = np.random.default_rng(seed)
    channels = len(CYBERGLOVE_CHANNELS)
    moving = rng.random((n_frames, channels)) < 0.35
    holding = np.repeat(rng.random(n_frames // 150 + 1) < 0.3, 150)[:n_frames, None]
    steps = rng.integers(-3, 4, size=(n_frames, channels)) * (moving & ~holding)
    values = 128.0 + np.cumsum(steps, axis=0)
    return GloveRecording(values, RATE_HZ, CYBERGLOVE_CHANNELS, "raw", source="synthetic")


def best_time(run, repeats: int) -> float:
    """The fastest of `repeats` wall-clock runs, in seconds."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times)


def reference_extract(recording: GloveRecording, sigma: float) -> None:
    for finger in FINGERS:
        reference_finger(recording.finger_values(finger), sigma=sigma)


def peak_bytes(recording: GloveRecording, sigma: float) -> int:
    tracemalloc.start()
    extract(recording, sigma=sigma)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=frame_count, default=540_000,
                        help="frames for the speed test (default 540000)")
    parser.add_argument("--reference-frames", type=frame_count, default=10_000,
                        help="frames for the reference implementation's timing (default 10000)")
    parser.add_argument("--seed", type=random_seed, default=0,
                        help="seed of the synthetic recording (default 0)")
    parser.add_argument("--repeats", type=positive_int, default=3, help="best of this many runs (default 3)")
    args = parser.parse_args(argv)

    big = synthetic_recording(args.frames, args.seed)
    runs = (("paper", 5.0, 500_000), ("paper", 20.0, 150_000), ("robust", 5.0, 500_000))
    for preset, sigma, target in runs:
        seconds = best_time(lambda p=preset, s=sigma: extract(big, p, sigma=s), args.repeats)
        rate = args.frames / seconds
        verdict = "ok" if rate >= target else "BELOW TARGET"
        print(
            f"{preset:>6} preset, sigma {sigma:4.1f}: {args.frames} frames x 5 fingers in {seconds:.3f} s = "
            f"{rate:,.0f} frames/s (target {target:,}: {verdict})"
        )

    small = synthetic_recording(args.reference_frames, args.seed)
    fast = best_time(lambda: extract(small, sigma=5.0), args.repeats)
    slow = best_time(lambda: reference_extract(small, 5.0), 1)
    verdict = "ok" if slow / fast >= 100 else "BELOW TARGET"
    print(
        f"reference at {args.reference_frames} frames, sigma 5: {slow:.3f} s vs {fast * 1e3:.1f} ms"
        f" = {slow / fast:,.0f}x (target 100x: {verdict})"
    )

    sizes = (args.frames // 10, args.frames)
    peaks = [peak_bytes(synthetic_recording(n, args.seed), 20.0) for n in sizes]
    for n, peak in zip(sizes, peaks, strict=True):
        print(f"peak memory, {n} frames, sigma 20: {peak / 2**20:.1f} MiB ({peak / n:.0f} B/frame)")
    print(f"memory ratio for 10x the frames: {peaks[1] / peaks[0]:.2f} (linear: about 10)")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
