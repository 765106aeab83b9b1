"""Raw mj_step throughput of the project's Shadow hand alone, beside the Menagerie hand.

Two workloads per model, single thread: the hand at rest (zero controls) and random in-range
controls redrawn every 0.1 s (fingers hit each other and the palm, so contacts are exercised).
Usage: python scripts/bench_hand.py [--steps N] [--seed S]
"""

from __future__ import annotations

# isort: off
import gist_sim  # noqa: F401  (first: it checks MUJOCO_GL, which mujoco's import would refuse in a traceback)
# isort: on

import time
from pathlib import Path

import mujoco
import numpy as np

from gist_sim.cli import ArgumentParser, positive_int, random_seed, run_cli
from gist_sim.paths import HAND_XML, shared_dir


def steps_per_second(model: mujoco.MjModel, steps: int, seed: int | None) -> tuple[float, float]:
    """(mj_step calls per second, mean contacts) with zero controls, or random ones if seeded."""
    data = mujoco.MjData(model)
    rng = np.random.default_rng(seed)
    low, high = model.actuator_ctrlrange.T
    redraw = round(0.1 / model.opt.timestep)
    contacts = 0
    start = time.perf_counter()
    for i in range(steps):
        if seed is not None and i % redraw == 0:
            data.ctrl[:] = rng.uniform(low, high)
        mujoco.mj_step(model, data)
        contacts += data.ncon
    return steps / (time.perf_counter() - start), contacts / steps


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=positive_int, default=20000,
                        help="mj_step calls per workload (default 20000)")
    parser.add_argument("--seed", type=random_seed, default=0, help="seed of the random controls (default 0)")
    args = parser.parse_args(argv)
    hands = {"gist-sim": HAND_XML}
    shared = shared_dir()
    menagerie = shared / "menagerie_shadow_hand" / "right_hand.xml" if shared else Path()
    if menagerie.is_file():
        hands["menagerie"] = menagerie
    print(f"{'hand':<10} {'workload':<16} {'steps/s':>9} {'contacts':>9}")
    for name, path in hands.items():
        model = mujoco.MjModel.from_xml_path(str(path))
        for workload, seed in (("rest", None), ("random controls", args.seed)):
            rate, contacts = steps_per_second(model, args.steps, seed)
            print(f"{name:<10} {workload:<16} {rate:>9.0f} {contacts:>9.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
