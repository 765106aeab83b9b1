"""Benchmark the robust labelling (gist_sim.gist.robust) on one core: whole-glove frames/s and stages.

Target: >= 500,000 glove frames/s (5 fingers) at sigma 5, on the synthetic raw-count stream
of `bench_extract.py` (integer random walks with holds). The stage times come from cProfile
(cumulative seconds in each stage function during one extra run, with profiling overhead;
`potts.map_labels`, the Viterbi, includes the three stages after it). `--baseline FILE` times
another version of the module (e.g. `git show REV:gist_sim/gist/robust.py > old.py`; it must import
with this checkout's package) in the same process, interleaved with this one, on CPU time.

    python scripts/bench_robust.py [--frames 540000] [--seed 0] [--repeats 3] [--baseline FILE]
"""

from __future__ import annotations

import cProfile
import importlib.util
import pstats
import time
from pathlib import Path
from types import ModuleType

from bench_extract import best_time, synthetic_recording  # sets one BLAS thread before numpy loads

from gist_sim.cli import ArgumentParser, frame_count, positive_int, random_seed, run_cli
from gist_sim.errors import GistSimError
from gist_sim.gist import robust as rg
from gist_sim.glove import GloveRecording

TARGET = 500_000
#: The stage functions, each in the module of the robust pipeline that holds it.
STAGES = (
    ("robust", "estimate_noise_floor"),
    ("tracking", "play"),
    ("evidence", "motion_scale"),
    ("evidence", "evidence_into"),
    ("evidence", "spread_blocks"),
    ("evidence", "cost_blocks"),
    ("potts", "map_labels"),
    ("potts", "_forward"),
    ("potts", "_back_pointers"),
    ("potts", "_backtrack"),
    ("robust_segments", "finger_result"),
)


def load_module(path: Path) -> ModuleType:
    """Import the module at `path` under a name of its own; it must define `robust_extract`."""
    spec = importlib.util.spec_from_file_location("robust_baseline", path)
    if spec is None or spec.loader is None:
        raise GistSimError(f"{path}: not a Python module; give a copy of gist_sim/gist/robust.py")
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except Exception as error:  # noqa: BLE001 - whatever the copy raises, it is the copy's
        raise GistSimError(f"{path}: cannot import it ({type(error).__name__}: {error}); "
                           "give a working copy of gist_sim/gist/robust.py") from error  # fmt: skip
    if not callable(getattr(module, "robust_extract", None)):
        raise GistSimError(f"{path} has no robust_extract: give a copy of gist_sim/gist/robust.py")
    return module


def cpu_times(modules: dict[str, ModuleType], recording: GloveRecording, repeats: int) -> dict[str, float]:
    """The best CPU time of each module's `robust_extract`, the modules taking turns."""
    times: dict[str, list[float]] = {name: [] for name in modules}
    for _ in range(repeats):
        for name, module in modules.items():
            start = time.process_time()
            module.robust_extract(recording)
            times[name].append(time.process_time() - start)
    return {name: min(t) for name, t in times.items()}


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=frame_count, default=540_000,
                        help="frames of the synthetic recording (default 540000)")
    parser.add_argument("--seed", type=random_seed, default=0,
                        help="seed of the synthetic recording (default 0)")
    parser.add_argument("--repeats", type=positive_int, default=3, help="best of this many runs (default 3)")
    parser.add_argument("--baseline", type=Path, help="another copy of gist/robust.py to time alongside")
    args = parser.parse_args(argv)

    recording = synthetic_recording(args.frames, args.seed)
    params = rg.RobustParams()
    seconds = best_time(lambda: rg.robust_extract(recording, params), args.repeats)
    modules = {"this": rg} if args.baseline is None else {"baseline": load_module(args.baseline), "this": rg}
    cpu = cpu_times(modules, recording, args.repeats)
    for clock, t in (("wall clock", seconds), ("CPU time", cpu["this"])):
        rate = args.frames / t
        verdict = "ok" if rate >= TARGET else "BELOW TARGET"
        print(
            f"robust, sigma {params.sigma:g}, {clock}: {args.frames} frames x 5 fingers in {t:.3f} s = "
            f"{rate:,.0f} frames/s (target {TARGET:,}: {verdict})"
        )
    if args.baseline is not None:
        print(
            f"baseline {args.baseline}, CPU time, interleaved: {cpu['baseline']:.3f} s = "
            f"{args.frames / cpu['baseline']:,.0f} frames/s; this version is "
            f"{cpu['baseline'] / cpu['this']:.2f}x faster"
        )
    profile = cProfile.Profile()
    profile.runcall(rg.robust_extract, recording, params)
    stats = pstats.Stats(profile).stats  # {(file, line, name): (calls, ..., tottime, cumtime, ...)}
    for module, stage in STAGES:
        cumulative = sum(
            row[3] for (path, _, name), row in stats.items() if name == stage and Path(path).stem == module
        )
        print(f"  {module + '.' + stage:38s} {cumulative:.3f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
