#!/usr/bin/env python
"""Run a sweep of replays or refinements declared in TOML; one row per cell in a Parquet file.

    mkdir -p out && python scripts/sweep.py --example > out/example.toml
    python scripts/sweep.py out/example.toml --out out/example.parquet                # local: every core
    python scripts/sweep.py out/example.toml --backend ray --out out/example.parquet  # a local Ray cluster
    python scripts/sweep.py out/example.toml --backend ray --address HOST:6379 --out out/example.parquet
    python scripts/sweep.py out/example.toml --backend warp --out out/example.parquet # MuJoCo Warp, GPU
    python scripts/sweep.py --report out/example.parquet                              # table + figures
    python scripts/sweep.py out/example.toml --compare baseline.parquet               # the regression gate

Interrupted (Ctrl-C, SIGTERM, even SIGKILL), the same command resumes: finished cells are kept
(journal RESULTS.parquet.parts/) and none is run twice. --compare exits 1 and lists every cell
whose certified verdict flipped or whose rotation moved by more than the tolerance (without
--out it runs the sweep afresh into a temporary file, so stale rows can never pass the gate).
Needs the [sweep] extra: pip install -e '.[sweep]' (--backend warp also '.[warp]', and a CUDA
device unless --device cpu). All logic lives in gist_sim.sweep.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

from gist_sim.cli import ArgumentParser, run_cli
from gist_sim.errors import GistSimError
from gist_sim.files import check_outputs, make_folders
from gist_sim.progress import progress_bar
from gist_sim.sim import MAX_THREADS
from gist_sim.sweep import (
    BACKENDS,
    DEVICES,
    EXAMPLE,
    MUJOCO_C,
    WarpSettings,
    compare_rows,
    figure_paths,
    load_config,
    numerics_of,
    read_results,
    run_sweep,
    success_table,
    write_figures,
)

#: The warp backend's options, named as `WarpSettings` fields.
WARP_OPTIONS = ("device", "nconmax", "njmax", "worlds")


def parse(argv: list[str] | None = None) -> argparse.Namespace:
    p = ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__.split("\n\n", 1)[1],
                       formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    p.add_argument("config", nargs="?", metavar="CONFIG", help="the sweep's TOML file (see --example)")
    p.add_argument(
        "--backend", choices=BACKENDS, default="local", help="where cells run (default: %(default)s)"
    )
    p.add_argument("--address", metavar="HOST:PORT", help="with --backend ray: join this Ray cluster")
    p.add_argument("--out", metavar="RESULTS.parquet",
                   help="results file (default: out/sweeps/<config name>.parquet; with --compare a "
                   "temporary file)")  # fmt: skip
    p.add_argument("--threads", type=int, metavar="N", help="local backend: rollout threads (default: cores)")
    p.add_argument(
        "--device", choices=DEVICES, help="warp backend: where MJWarp runs (default: cuda; cpu: for tests)"
    )
    p.add_argument(
        "--nconmax", type=int, metavar="N", help="warp backend: contacts per world (default: MJWarp)"
    )
    p.add_argument(
        "--njmax", type=int, metavar="N", help="warp backend: constraint rows per world (default: MJWarp)"
    )
    p.add_argument(
        "--worlds", type=int, metavar="N",
        help=f"warp backend: rollouts per launch at most (default: {WarpSettings.worlds})",
    )  # fmt: skip
    p.add_argument("--example", action="store_true",
                   help="print a small example config (48 cells, about 10 s on 2 cores)")  # fmt: skip
    p.add_argument("--report", metavar="RESULTS", help="print the success table of RESULTS, write figures")
    p.add_argument("--figures", metavar="STEM",
                   help="--report: figure path stem, or a folder to write them in (default: RESULTS "
                   "without .parquet; _rotation.png, _heatmap.png, _rates.png are added)")  # fmt: skip
    p.add_argument("--compare", metavar="BASELINE.parquet", help="run CONFIG, then gate it against BASELINE")
    p.add_argument(
        "--tolerance",
        type=float,
        metavar="DEG",
        help="--compare: allowed rotation change (default: the config's compare.tolerance_deg, 1)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = p.parse_args(argv)
    chosen = sum(x is not None and x is not False for x in (args.config, args.report, args.example or None))
    if chosen != 1:
        p.error("give exactly one of CONFIG, --report RESULTS or --example")
    if args.config is None:  # --report or --example: nothing runs, so no option of a run applies
        mode = "--report" if args.report is not None else "--example"
        running = ["out", "threads", "compare", "tolerance", "address", *WARP_OPTIONS]
        unused = [f"--{k}" for k in running if getattr(args, k) is not None]
        unused += ["--backend"] if args.backend != "local" else []
        if unused:
            p.error(f"{', '.join(unused)}: options of a run, which {mode} does not start; give a CONFIG")
    if args.address is not None and args.backend != "ray":
        p.error("--address joins a Ray cluster: use it with --backend ray")
    if args.threads is not None and not 1 <= args.threads <= MAX_THREADS:
        p.error(f"--threads must be 1 to {MAX_THREADS}, got {args.threads}")
    if args.threads is not None and args.backend != "local":
        p.error("--threads sets the local backend's rollout threads: use it with --backend local")
    if args.tolerance is not None and not 0 <= args.tolerance < math.inf:  # nan passed every cell
        p.error(f"--tolerance must be a finite number of degrees >= 0, got {args.tolerance}")
    for option, needs in (("figures", "report"), ("tolerance", "compare")):
        if getattr(args, option) is not None and getattr(args, needs) is None:
            p.error(f"--{option} goes with --{needs}: add --{needs}, or leave --{option} out")
    warp_options = [f"--{k}" for k in WARP_OPTIONS if getattr(args, k) is not None]
    if warp_options and args.backend != "warp":
        p.error(f"{', '.join(warp_options)}: MJWarp settings go with --backend warp")
    try:  # their ranges, before the config is read and a progress bar drawn
        warp_settings(args)
    except GistSimError as error:
        p.error(str(error))
    return args


def warp_settings(args: argparse.Namespace) -> WarpSettings | None:
    """The warp backend's settings from the command line (None for the other backends)."""
    if args.backend != "warp":
        return None
    given = {k: getattr(args, k) for k in WARP_OPTIONS if getattr(args, k) is not None}
    return WarpSettings(**given)


def report(args: argparse.Namespace) -> int:
    rows, meta = read_results(args.report, need_rows="to report")
    stem = Path(args.figures) if args.figures else Path(args.report).with_suffix("")
    if stem.is_dir():  # a folder: the figures go inside it, named after the results
        stem = stem / Path(args.report).stem
    elif stem.suffix.lower() in (".png", ".parquet"):  # figs.png made figs.png_rotation.png
        stem = stem.with_suffix("")
    if not stem.parent.is_dir():
        raise GistSimError(f"--figures {stem}: the folder {stem.parent} does not exist")
    paths = figure_paths(stem)
    check_outputs({f"--figures ({name})": (path, ".png") for name, path in paths.items()}, [args.report])
    print(f"{args.report}: {len(rows)} of {meta.get('cells', '?')} cells")
    print(success_table(rows))
    for path in write_figures(rows, stem):
        print(f"wrote {path}")
    return 0


def sweep(args: argparse.Namespace, out: Path) -> int:
    config = load_config(args.config)
    if args.compare is not None:
        # refuse a bad baseline before the work; an empty one passed every sweep
        baseline, meta = read_results(args.compare, need_rows="to compare against")
        settings = warp_settings(args)
        numerics = MUJOCO_C if settings is None else settings.numerics
        if numerics_of(meta) != numerics:
            raise GistSimError(
                f"--compare {args.compare}: a baseline of {numerics_of(meta)} rows, this run's are "
                f"{numerics} (the backends' angles differ by degrees): gate against a baseline of the "
                "same backend"
            )
    bar = progress_bar(total=len(config.cells), unit="cell", shown=not args.no_progress)
    finished = [0]  # cells in `out`, resumed or run (the bar counts none when disabled)

    def done(cells: int) -> None:
        finished[0] += cells
        bar.update(cells)

    def started(total: int, resumed: int) -> None:
        if resumed:
            print(f"resuming {out}: {resumed} of {total} cells done", file=sys.stderr)
        done(resumed)

    clock = time.perf_counter()
    temporary = args.compare is not None and args.out is None  # main's folder, removed after the gate
    try:
        run = run_sweep(config, out, args.backend, args.address, args.threads, done, started,
                        warp_settings(args))  # fmt: skip
    except BaseException:  # interrupted or failed: what finished is kept, unless it is the gate's own
        bar.close()
        if finished[0] and out.exists() and not temporary:  # else the error is the only line
            print(
                f"stopped: the finished rows are in {out}; rerun the same command to resume", file=sys.stderr
            )
        raise
    bar.close()
    wall = time.perf_counter() - clock
    kept = "the rows go to the gate, not kept (--out keeps them)" if temporary else f"wrote {run.out}"
    print(f"{run.cells} cells ({run.resumed} resumed, {run.ran} run) in {wall:.1f} s on {args.backend}; "
          f"{kept}")  # fmt: skip
    rows, _ = read_results(out)
    print(success_table(rows))
    if args.compare is None:
        return 0
    tolerance = config.tolerance_deg if args.tolerance is None else args.tolerance
    verdict = compare_rows(rows, baseline, tolerance)
    print(verdict.report())
    return 0 if verdict.passed else 1


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)

    def run() -> int:
        if args.example:
            print(EXAMPLE, end="")
            return 0
        if args.report is not None:
            return report(args)
        if args.out is None and args.compare is not None:
            with tempfile.TemporaryDirectory(prefix="gist-sim-gate-") as folder:
                return sweep(args, Path(folder) / "results.parquet")
        out = Path(args.out) if args.out else Path("out/sweeps") / f"{Path(args.config).stem}.parquet"
        if args.out is None:
            make_folders(out.parent)
        inputs = [args.config] + ([args.compare] if args.compare else [])
        check_outputs({"--out": (out, ".parquet")}, inputs)
        return sweep(args, out)

    return run_cli(run)


if __name__ == "__main__":
    raise SystemExit(main())
