"""PPO (stable-baselines3, the `[rl]` extra) on the Gymnasium cap environment, for a stated budget.

The policy sees the flattened observation (normalised by `VecNormalize`) and outputs group steps
in "steps" mode, at most `max_step_deg` per tick; episodes last the gist's stroke and hold
(the environment's default time limit: 2.2 s, 110 ticks) and end early at the target.
"Reached" is the first training episode that ends within 90 +- 5 deg with at least two digits
on the cap; the answer is the final deterministic policy, run on the nominal scene and on the
robustness study's perturbed scenes.
Runs on one CPU thread (`torch.set_num_threads(1)`).
"""

from __future__ import annotations

import contextlib
import random
import time
from collections.abc import Iterator

import numpy as np

from gist_sim import validate
from gist_sim.env.baselines import ROBUST_WINDOW_DEG, BaselineResult, perturbed_scenes
from gist_sim.errors import GistSimError
from gist_sim.progress import progress_bar
from gist_sim.refine import RefineSettings
from gist_sim.replay import TARGET_DEG, TOLERANCE_DEG

#: The episode and action settings PPO trains with (see the module).
PPO_ENV = {"action": "steps", "max_step_deg": 2.0}


def require_sb3() -> None:
    try:
        import stable_baselines3  # noqa: F401
    except ImportError as error:
        raise GistSimError("PPO needs stable-baselines3: pip install -e '.[rl]'") from error


def episode_angle(env, model, normaliser) -> tuple[float, int]:  # noqa: ANN001 (SB3 types are optional)
    """Final cap angle and digits on the cap of one deterministic episode of `model` in `env`."""
    from gymnasium.spaces import flatten

    obs, info = env.reset(seed=0)
    done = False
    while not done:
        flat = normaliser.normalize_obs(flatten(env.observation_space, obs)[None])
        action, _ = model.predict(flat, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action[0].reshape(env.action_space.shape))
        done = terminated or truncated
    return float(info["cap_angle_deg"]), len(info["holding"])


def ppo_baseline(cap: int, budget: int = 20_000, seed: int = 0, samples: int = 32,
                 progress: bool = False) -> BaselineResult:  # fmt: skip
    """Train PPO for `budget` environment steps on cap `cap`, rounded up to whole rollouts of
    `n_steps` as SB3 trains (20,000 -> 20 x 1,024 = 20,480); the result's budget is the steps trained.

    `seed` is required (SB3 draws from the OS without one); the caller's numpy, Python and torch
    generators and torch's thread count are as they were afterwards (SB3 reseeds all three).
    """
    require_sb3()
    seed = validate.seed(seed, "the PPO seed")
    with _callers_state_kept():
        return _train_and_judge(cap, budget, seed, samples, progress)


@contextlib.contextmanager
def _callers_state_kept() -> Iterator[None]:
    """Put back numpy's, Python's and torch's global generators and torch's thread count."""
    import torch

    saved = np.random.get_state(), random.getstate(), torch.get_rng_state(), torch.get_num_threads()  # noqa: NPY002
    try:
        yield
    finally:
        np.random.set_state(saved[0])  # noqa: NPY002
        random.setstate(saved[1])
        torch.set_rng_state(saved[2])
        torch.set_num_threads(saved[3])


def _train_and_judge(cap: int, budget: int, seed: int, samples: int, progress: bool) -> BaselineResult:
    """`ppo_baseline`'s work, on the caller's generators (see there)."""
    import torch
    from gymnasium.wrappers import FlattenObservation
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from gist_sim.env.gym_env import CapUnscrewEnv

    torch.set_num_threads(1)
    clock = time.perf_counter()
    min_digits = RefineSettings().min_digits
    train = VecNormalize(DummyVecEnv([lambda: FlattenObservation(CapUnscrewEnv(cap=cap, **PPO_ENV))]),
                         norm_obs=True, norm_reward=False)  # fmt: skip
    train.seed(seed)

    class FirstReached(BaseCallback):
        """Notes the environment steps taken when an episode first ends within 90 +- 5, held."""

        steps: int | None = None

        def _on_step(self) -> bool:
            bar.update(len(self.locals["dones"]))
            for done, info in zip(self.locals["dones"], self.locals["infos"], strict=True):
                ok = (
                    abs(info["cap_angle_deg"] - TARGET_DEG) <= TOLERANCE_DEG
                    and len(info["holding"]) >= min_digits
                )
                if done and ok and self.steps is None:
                    self.steps = self.num_timesteps
            return True

    first = FirstReached()
    rollout = max(64, min(1024, budget // 64 * 64))  # steps per update: SB3 never runs less than one
    model = PPO("MlpPolicy", train, seed=seed, n_steps=rollout, batch_size=64, device="cpu", verbose=0)
    trained = -(-budget // rollout) * rollout  # SB3 runs whole rollouts
    with progress_bar(total=trained, desc=f"PPO cap{cap}", unit="step", shown=progress) as bar:
        model.learn(total_timesteps=budget, callback=first)
    train.training = False
    angle, _ = episode_angle(CapUnscrewEnv(cap=cap, **PPO_ENV), model, train)
    within = 0
    for scene in perturbed_scenes(cap, samples):
        turned, _ = episode_angle(CapUnscrewEnv(cap=cap, scene=scene, **PPO_ENV), model, train)
        within += abs(turned - TARGET_DEG) <= ROBUST_WINDOW_DEG
    return BaselineResult(
        cap=cap, method="PPO, no gist", budget=model.num_timesteps, to_reach=first.steps, rotation_deg=angle,
        robust_within=within, robust_samples=samples, wall_s=time.perf_counter() - clock, unit="steps",
    )  # fmt: skip


def steps_per_second(cap: int = 3, steps: int = 2000) -> float:
    """Environment steps per second of random actions in the PPO settings (for the stated budget)."""
    from gist_sim.env.gym_env import CapUnscrewEnv

    env = CapUnscrewEnv(cap=cap, **PPO_ENV)
    env.reset(seed=0)
    env.action_space.seed(0)
    clock = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - clock)
