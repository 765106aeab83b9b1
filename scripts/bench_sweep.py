"""What a sweep costs: a 1,000-cell replay sweep on this machine, Ray against local, and a projection.

1. A replay-only sweep (no ablation) of --demos x --diameters x --seeds cells (default: the 20
   shipped demonstrations x 10 diameters 25-80 mm x the nominal scene and 4 perturbed copies =
   1,000 cells, 50 scenes) on the local backend, every core. Target: <= 120 s on 2 cores.
2. The same grid cut to its first diameters (--ray-cells, default 200: 2 diameters, every demo and
   seed, the full grid's 20 cells per scene), on local and on Ray with 2 workers
   (`ray.init(num_cpus=2)` and a 2-cell warm-up sweep before the clock: the start-up is printed
   apart), --repeat runs of each interleaved in this run; the best of each counts.
   Target: Ray's wall time per cell <= 1.1x local's.
3. A projection for N nodes of --cores-per-node cores: the measured core-seconds per cell
   (scene builds included) spread over N x cores, times the measured Ray/local ratio, plus the
   Ray start-up measured here.

With --warp DEVICE it measures instead the warp backend (MuJoCo Warp on DEVICE: cuda, or cpu to
try it here, slowly) against local on --warp-cells replay cells on one scene (generated trials at
55 mm): rollouts per second of both and the largest difference in final cap angle
(`gist_sim.sweep.warp_check`; scripts/device_check.sh runs it on a GPU machine).

The machine may be shared: the load average is printed before and after; compare only the
figures of one run. Usage:
    python scripts/bench_sweep.py [--ray-cells 200] [--repeat 3] [--nodes 1 2 4 8 16] [--no-ray]
    python scripts/bench_sweep.py --warp cpu --warp-cells 8     # MJWarp on this CPU: minutes
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
import time
from pathlib import Path

from gist_sim.cli import ArgumentParser, positive_int, run_cli
from gist_sim.progress import progress_bar
from gist_sim.sim import default_threads
from gist_sim.sweep import DEVICES, SweepConfig, WarpSettings, parse_config, require, run_sweep
from gist_sim.sweep.warp_check import compare_backends, many_cells


def grid(demos: str, diameters: int, seeds: int) -> SweepConfig:
    """The benchmark's replay sweep: every demo x `diameters` sizes x nominal + (`seeds` - 1) copies."""
    axes = {"demos": [demos], "cap_diameters_mm": {"start": 25, "stop": 80, "count": diameters},
            "perturbation_seeds": [-1, *range(seeds - 1)]}  # fmt: skip
    return parse_config({"axes": axes}, "--demos", Path.cwd())  # a path given here is the shell's


def first_sizes(config: SweepConfig, cells: int) -> SweepConfig:
    """The grid's first diameters, about `cells` cells: the same cells per scene as the whole grid."""
    sizes = sorted({c.cap_diameter_mm for c in config.cells})
    keep = set(sizes[: max(1, cells * len(sizes) // len(config.cells))])
    return dataclasses.replace(config, cells=tuple(c for c in config.cells if c.cap_diameter_mm in keep))


def timed(config: SweepConfig, folder: Path, name: str, backend: str = "local") -> float:
    """The wall time of one fresh sweep of `config`, with a progress bar that is gone after it."""
    with progress_bar(total=len(config.cells), desc=f"{name} ({backend})", unit="cell", leave=False) as bar:
        clock = time.perf_counter()
        run = run_sweep(config, folder / f"{name}.parquet", backend, progress=bar.update)
        wall = time.perf_counter() - clock
    assert run.complete and run.ran == len(config.cells)
    return wall


def load() -> str:
    return ", ".join(f"{x:.1f}" for x in os.getloadavg())


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demos", default="data/demos/*.csv", help="demonstrations (default: %(default)s)")
    parser.add_argument("--diameters", type=positive_int, default=10,
                        help="how many sizes, spread over 25-80 mm (default: %(default)s)")  # fmt: skip
    parser.add_argument("--seeds", type=positive_int, default=5, help="scenes per size: nominal + copies (5)")
    parser.add_argument("--ray-cells", type=positive_int,
                        help="Ray comparison: about this many cells, whole diameters (200)")  # fmt: skip
    parser.add_argument("--nodes", type=positive_int, nargs="+", default=[1, 2, 4, 8, 16, 64],
                        help="node counts for the projection (default 1 2 4 8 16 64)")  # fmt: skip
    parser.add_argument("--cores-per-node", type=positive_int, default=2, help="for the projection (2)")
    parser.add_argument("--repeat", type=positive_int, help="Ray comparison: runs each, best counts (3)")
    parser.add_argument("--no-ray", action="store_true", help="only the local sweep")
    parser.add_argument("--warp", choices=DEVICES, metavar="DEVICE",
                        help="instead: the warp backend on DEVICE (cuda or cpu) against local")  # fmt: skip
    parser.add_argument("--warp-cells", type=positive_int,
                        help="--warp: cells on one scene, one world each (default 1024)")  # fmt: skip
    parser.add_argument("--nconmax", type=positive_int, help="--warp: contacts per world (default: MJWarp)")
    parser.add_argument("--njmax", type=positive_int,
                        help="--warp: constraint rows per world (default: MJWarp)")  # fmt: skip
    args = parser.parse_args(argv)
    warp_only = [o for o in ("warp_cells", "nconmax", "njmax") if getattr(args, o) is not None]
    if warp_only and args.warp is None:
        parser.error(f"--{warp_only[0].replace('_', '-')} goes with --warp DEVICE")
    ray_only = [o for o in ("ray_cells", "repeat") if getattr(args, o) is not None]
    if ray_only and (args.no_ray or args.warp is not None):
        parser.error(f"--{ray_only[0].replace('_', '-')} is the Ray comparison's: leave out "
                     f"{'--no-ray' if args.no_ray else '--warp'}")  # fmt: skip
    args.warp_cells, args.ray_cells = args.warp_cells or 1024, args.ray_cells or 200
    args.repeat = args.repeat or 3

    def warp() -> int:
        settings = WarpSettings(args.warp, args.nconmax, args.njmax, worlds=args.warp_cells)
        print(f"{default_threads()} cores, load average {load()} (1, 5, 15 min)")
        with tempfile.TemporaryDirectory(prefix="gist-sim-bench-") as folder:
            print(compare_backends(many_cells(args.warp_cells), settings, Path(folder)).report())
        print(f"load average after: {load()}")
        return 0

    def run() -> int:
        if args.warp is not None:
            return warp()
        cores = default_threads()
        config = grid(args.demos, args.diameters, args.seeds)
        scenes = len({(c.cap_diameter_mm, c.hand, c.perturbation_seed) for c in config.cells})
        print(f"{cores} cores, load average {load()} (1, 5, 15 min)")
        with tempfile.TemporaryDirectory(prefix="gist-sim-bench-") as folder:
            wall = timed(config, Path(folder), "full")
            n = len(config.cells)
            per_cell = wall * cores / n
            print(f"1. local, {n} replay cells on {scenes} scenes: {wall:.1f} s wall "
                  f"({n / wall:.1f} cells/s, {per_cell * 1000:.0f} core-ms per cell with the scene builds); "
                  f"target <= 120 s: {'met' if wall <= 120 else 'NOT met'}")  # fmt: skip
            if args.no_ray:
                return 0
            ray = require("ray")
            small = first_sizes(config, args.ray_cells)
            clock = time.perf_counter()
            ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
            try:  # warm-up: both workers import gist-sim and build a scene (a one-off per worker process)
                two = dataclasses.replace(config, cells=config.cells[:: len(config.cells) // 2])
                timed(two, Path(folder), "warm-up", "ray")
                start_up = time.perf_counter() - clock
                runs: dict[str, list[float]] = {"local": [], "ray": []}
                for k in range(args.repeat):  # interleaved, so that a change of load hits both
                    for backend, times in runs.items():
                        times.append(timed(small, Path(folder), f"{backend}{k}", backend))
            finally:
                ray.shutdown()
            local, remote = min(runs["local"]), min(runs["ray"])
            ratio = remote / local
            m = len(small.cells)
            print("   runs, interleaved (s): " + "; ".join(
                f"{b} {', '.join(f'{t:.2f}' for t in times)}" for b, times in runs.items()))  # fmt: skip
            verdict = "met" if ratio <= 1.10 else "NOT met"
            print(f"2. {m} cells: local {local:.2f} s ({local / m * 1000:.0f} ms/cell), Ray with 2 workers "
                  f"{remote:.2f} s ({remote / m * 1000:.0f} ms/cell): Ray/local {ratio:.2f}x, overhead "
                  f"{(ratio - 1) * 100:+.0f}% per cell (target <= +10%: {verdict}); "
                  f"start-up (ray.init, the workers' imports, a warm-up batch) {start_up:.1f} s, "
                  "not counted")  # fmt: skip
            print(f"3. projection from {per_cell * 1000:.0f} core-ms per cell x {ratio:.2f} (Ray/local) "
                  f"+ {start_up:.0f} s start-up, {args.cores_per_node} cores per node:")  # fmt: skip
            sizes = (1_000, 10_000, 100_000)
            print("| nodes | " + " | ".join(f"{s:,} cells" for s in sizes) + " |")
            print("|---|" + "---|" * len(sizes))
            for nodes in args.nodes:
                times = [start_up + s * per_cell * ratio / (nodes * args.cores_per_node) for s in sizes]
                print(f"| {nodes} | " + " | ".join(f"{t / 60:.1f} min" for t in times) + " |")
        print(f"load average after: {load()}")
        return 0

    return run_cli(run)


if __name__ == "__main__":
    raise SystemExit(main())
