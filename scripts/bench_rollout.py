"""What a rollout costs: `gist_sim.sim` against raw mj_step, thread scaling, and replay wall time.

1. One rollout of the cap-3 twist gist (committed or default magnitudes) through
   `Simulator.run`, with all its measurements (contacts, slip, penetration probes, stability
   check), against a Python loop of raw `mj_step` calls over the same controls; the bare
   `Simulator.states` (mujoco.rollout only) is shown beside it. CPU time of the process.
   Target: <= 1.1x.
2. A batch of rollouts on 1 thread and on 2 threads (persistent pool), wall time: this needs
   two idle cores, so the load average is printed first. Target: >= 1.7x.
3. `gist_sim.replay.replay` per cap without video: scene load with its pre-grasp, gist
   extraction and simulation. Target: <= 1 s.

Each figure is the best of --repeat runs (the machine is shared). Usage:
    python scripts/bench_rollout.py [--repeat 5] [--batch 8]
"""

from __future__ import annotations

# isort: off
import gist_sim  # noqa: F401  (first: it checks MUJOCO_GL, which mujoco's import would refuse in a traceback)
# isort: on

import os
import time
from collections.abc import Callable

import mujoco

from gist_sim import replay, scene
from gist_sim.cli import ArgumentParser, positive_int, run_cli
from gist_sim.policy import scene_controls
from gist_sim.sim import Simulator


def best_of(repeat: int, work: Callable[[], object], clock: Callable[[], float] = time.perf_counter) -> float:
    """Smallest time of `repeat` runs of `work`, in seconds, on `clock`."""
    times = []
    for _ in range(repeat):
        start = clock()
        work()
        times.append(clock() - start)
    return min(times)


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--repeat", type=positive_int, default=5, help="runs per figure; the best counts (default 5)"
    )
    parser.add_argument(
        "--batch", type=positive_int, default=8, help="rollouts per batch for thread scaling (default 8)"
    )
    args = parser.parse_args(argv)

    cap3 = scene.load(cap=3)
    trial = replay.load_trial(3)
    controls = scene_controls(cap3, trial.executed, replay.choose_magnitudes(3).magnitudes)
    data = mujoco.MjData(cap3.model)

    def raw_steps() -> None:
        cap3.reset(data)
        for row in controls.ctrl:
            data.ctrl[:] = row
            mujoco.mj_step(cap3.model, data)

    with Simulator(cap3, nthread=1) as single:
        # One thread: CPU time of this process, which other work on a shared machine does not inflate.
        cpu = time.process_time
        raw = best_of(args.repeat, raw_steps, cpu)
        bare = best_of(args.repeat, lambda: single.states([controls]), cpu)
        ours = best_of(args.repeat, lambda: single.run([controls]), cpu)
        one_thread = best_of(args.repeat, lambda: single.run([controls] * args.batch))
    with Simulator(cap3, nthread=2) as double:
        two_threads = best_of(args.repeat, lambda: double.run([controls] * args.batch))
    n = controls.nstep
    print(
        f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores (thread scaling needs idle cores)"
    )
    print(f"rollout of {n} steps (cap 3, twist gist): raw mj_step {raw * 1e3:.1f} ms "
          f"({raw / n * 1e6:.1f} us/step); gist_sim.sim {ours * 1e3:.1f} ms = {ours / raw:.2f}x raw "
          f"(target <= 1.1x), of which the bare mujoco.rollout {bare * 1e3:.1f} ms and the measurements "
          f"(penetration probes, final contacts, slip) {(ours - bare) * 1e3:.1f} ms")  # fmt: skip
    print(f"batch of {args.batch}: 1 thread {one_thread * 1e3:.0f} ms, 2 threads {two_threads * 1e3:.0f} ms: "
          f"{one_thread / two_threads:.2f}x (target >= 1.7x)")  # fmt: skip

    print("replay without video (s): cap  load+pre-grasp  extract  simulate  total (target <= 1 s)")
    for cap in (1, 2, 3, 4):
        runs = [
            replay.replay(cap=cap, progress=False, notify=lambda message: None) for _ in range(args.repeat)
        ]
        best = min(runs, key=lambda r: r.wall_time_s)
        w = best.wall_s
        row = f"{w['load']:>14.3f}  {w['extract']:>7.3f}  {w['simulate']:>8.3f}  {best.wall_time_s:>5.3f}"
        print(f"{cap:>31}  {row}")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
