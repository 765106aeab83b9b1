"""The gist policy as an agent of the cap environment: the policy's group steps, tick by tick.

`GistAgent.for_cap(cap)` takes what the replay executes for that cap (the magnitudes, timing and
demonstration window of `gist_sim.replay.choose_magnitudes`, the gist of `gist_sim.trial`) and
emits, per tick, the (5, 3) group steps in degrees that `gist_sim.policy.scene_controls`
integrates; after the gist and its hold it emits zeros (targets held). Run through an
environment in "steps" mode that does not end early (`end_at_target=False`, `time_limit_s` =
`agent.duration_s`) it gives the replay's cap rotation (`tests/test_env.py`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import dm_env
import numpy as np

from gist_sim.gist import ActionGist
from gist_sim.policy import DEFAULT_TIMING, PolicyTiming, StepMagnitudes, executed_motions, group_steps_deg
from gist_sim.replay import choose_magnitudes
from gist_sim.trial import load_trial


@dataclass
class GistAgent:
    """Per-tick group steps (ntick, 5, 3) in degrees; `step(timestep)` gives the next one."""

    steps_deg: np.ndarray
    timing: PolicyTiming = DEFAULT_TIMING
    tick: int = 0

    @classmethod
    def from_gist(
        cls, gist: ActionGist, magnitudes: StepMagnitudes, timing: PolicyTiming = DEFAULT_TIMING
    ) -> GistAgent:
        """The agent executing `gist` (already cut to its executed window) at `magnitudes`."""
        return cls(group_steps_deg(executed_motions(gist, timing), magnitudes), timing)

    @classmethod
    def for_cap(cls, cap: int = 3, cap_diameter: float | None = None, magnitudes: str | Path | None = None):
        """What `gist_sim.replay.replay(cap, cap_diameter=..., magnitudes=...)` executes, as an agent."""
        choice = choose_magnitudes(cap, magnitudes, cap_diameter)
        trial = load_trial(cap, choice.demo, choice.frames, choice.preset or "robust", choice.named_by)
        return cls.from_gist(trial.executed, choice.magnitudes, choice.timing or DEFAULT_TIMING)

    @property
    def ticks(self) -> int:
        return len(self.steps_deg)

    @property
    def duration_s(self) -> float:
        """The gist's stroke and hold: how long the replay simulates."""
        return self.ticks * self.timing.tick_s

    def step(self, timestep: dm_env.TimeStep) -> np.ndarray:
        """The next tick's steps (zeros past the gist); a FIRST timestep starts the gist again."""
        if timestep.first():
            self.tick = 0
        action = self.steps_deg[self.tick] if self.tick < self.ticks else np.zeros(self.steps_deg.shape[1:])
        self.tick += 1
        return action


def run_episode(env: dm_env.Environment, agent: GistAgent) -> list[dm_env.TimeStep]:
    """Every timestep of one episode of `agent` in `env`, the FIRST one first."""
    timestep = env.reset()
    timesteps = [timestep]
    while not timestep.last():
        timestep = env.step(agent.step(timestep))
        timesteps.append(timestep)
    return timesteps
