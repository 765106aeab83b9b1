"""The cap environment's step cost against raw mj_step at the same control tick, per table cap.

Each cap runs the gist agent's episode (gist_sim.env.GistAgent, 110 ticks of 10 steps: the
stroke and the hold) through the dm_env environment, and the same controls through a bare loop
of `data.ctrl = target; mj_step` from the same pre-grasp, one right after the other, --repeats
times. The verdict is the median of the pairs' ratios: a pair shares the machine's state, so a
burst of load on this shared machine moves both of its timings and not their ratio. The best
timings of each are printed too. Also prints how far the environment's final cap angle is from
the replay's (target: 0 within 1e-9 deg). Target: environment step <= 1.2x the raw ticks.
"""

from __future__ import annotations

# isort: off
import gist_sim  # noqa: F401  (first: it checks MUJOCO_GL, which mujoco's import would refuse in a traceback)
# isort: on

import time

import mujoco
import numpy as np

from gist_sim.cli import ArgumentParser, run_cli
from gist_sim.env import GistAgent, cap_environment, run_episode
from gist_sim.policy import scene_controls
from gist_sim.replay import choose_magnitudes, replay
from gist_sim.sim import FULLPHYSICS, pregrasp_state
from gist_sim.trial import load_trial

TARGET_RATIO = 1.2


def raw_seconds(env, ctrl: np.ndarray) -> float:  # noqa: ANN001
    """Wall time of `ctrl` (nstep, nu) stepped by bare mj_step from the pre-grasp."""
    model = env.scene.model
    data = mujoco.MjData(model)
    state, warm = pregrasp_state(env.scene)
    mujoco.mj_setState(model, data, state, FULLPHYSICS)
    data.qacc_warmstart[:] = warm
    clock = time.perf_counter()
    for row in ctrl:
        data.ctrl[:] = row
        mujoco.mj_step(model, data)
    return time.perf_counter() - clock


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=21, help="timed pairs per cap (default 21)")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error(f"--repeats must be at least 1, got {args.repeats}")
    print(
        f"{'cap':>4} {'env us/tick':>12} {'raw us/tick':>12} {'ratio of bests':>15}"
        f" {'median ratio':>13} {'env - replay (deg)':>19}  verdict"
    )
    ok = True
    for cap in (1, 2, 3, 4):
        agent = GistAgent.for_cap(cap)
        env = cap_environment(cap, end_at_target=False, time_limit_s=agent.duration_s)
        choice = choose_magnitudes(cap)
        trial = load_trial(cap, choice.demo, choice.frames, choice.preset or "robust")
        ctrl = scene_controls(env.scene, trial.executed, choice.magnitudes, choice.timing).ctrl
        env_s, raw_s = np.empty(args.repeats), np.empty(args.repeats)
        for i in range(args.repeats):
            clock = time.perf_counter()
            timesteps = run_episode(env, agent)
            env_s[i] = time.perf_counter() - clock
            raw_s[i] = raw_seconds(env, ctrl)
        drift = (
            timesteps[-1].observation["cap_angle_deg"][0]
            - replay(cap=cap, progress=False, notify=lambda message: None, controls=False).rotation_deg
        )
        per_env, per_raw = 1e6 * env_s.min() / agent.ticks, 1e6 * raw_s.min() / agent.ticks
        ratio = float(np.median(env_s / raw_s))
        passed = ratio <= TARGET_RATIO and abs(drift) <= 1e-9
        ok &= passed
        verdict = "ok" if passed else "MISS"
        print(
            f"{cap:>4} {per_env:>12.0f} {per_raw:>12.0f} {per_env / per_raw:>15.2f} {ratio:>13.2f}"
            f" {drift:>19.2e}  {verdict}"
        )
    print(
        f"target: environment <= {TARGET_RATIO}x raw mj_step per tick (median of the pairs' ratios);"
        " final angle equal to the replay's"
    )
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
