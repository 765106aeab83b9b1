"""The cap task as a Gymnasium environment, `gist_sim/CapUnscrew-v0` (registered by `gist_sim.env`).

`gymnasium.make("gist_sim/CapUnscrew-v0", cap=3)` after `import gist_sim.env` (or in one string,
`gymnasium.make("gist_sim.env:gist_sim/CapUnscrew-v0", cap=3)`). Keyword arguments are
`cap_environment`'s (cap, cap_diameter, hand_xml, scene, action, time_limit_s, timing and the
task options) plus `render_mode` ("rgb_array": 640x480 frames of the scene's close-up camera
through `gist_sim.render.OffscreenRenderer`).

Observations and actions are the dm_env ones (`gist_sim.env.spaces`) as `Dict`/`Box` spaces.
`terminated` is the task's end (target, lost grasp, instability), `truncated` the time limit;
`info["outcome"]` and `info["message"]` say which and why. Seeding: the physics and the start
are deterministic, so `reset(seed=...)` only seeds `np_random` (and with it nothing the
environment does): the same actions give the same numbers whatever the seed.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from dm_env import specs
from gymnasium import spaces

from gist_sim.env.task import CapEnvironment, cap_environment
from gist_sim.errors import GistSimError
from gist_sim.scene import CAMERA

RENDER_SIZE = (640, 480)


def box(spec: specs.Array) -> spaces.Box:
    """The Gymnasium box of a dm_env array spec (unbounded where the spec has no bounds)."""
    if isinstance(spec, specs.BoundedArray):
        low = np.broadcast_to(spec.minimum, spec.shape).astype(spec.dtype)
        high = np.broadcast_to(spec.maximum, spec.shape).astype(spec.dtype)
        return spaces.Box(low, high, dtype=spec.dtype)
    return spaces.Box(-np.inf, np.inf, shape=spec.shape, dtype=spec.dtype)


class CapUnscrewEnv(gymnasium.Env):
    """Gymnasium view of a `CapEnvironment` (see the module)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(self, render_mode: str | None = None, **options: Any) -> None:
        if render_mode not in (None, "rgb_array"):
            raise GistSimError(f"render_mode {render_mode!r} is not supported: use 'rgb_array' or none")
        self.render_mode = render_mode
        self.dm_env: CapEnvironment = cap_environment(**options)
        self.observation_space = spaces.Dict({k: box(s) for k, s in self.dm_env.observation_spec().items()})
        self.action_space = box(self.dm_env.action_spec())
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.dm_env.timing.tick_s)}
        self._renderer = None
        self._started = self._running = False  # reset once / an episode to step

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """The pre-grasp (the same every time; `seed` seeds only `np_random`). `options` has none:
        another cap or scene is another environment."""
        if options:
            raise GistSimError(
                f"reset() takes no options, got {sorted(options)}: make another env for another cap"
            )
        super().reset(seed=seed)
        timestep = self.dm_env.reset()
        self._started = self._running = True
        return timestep.observation, dict(self.dm_env.info())

    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """One control tick; a `GistSimError` before `reset()` and after the episode ended (the
        dm_env side would start a new episode and return its first timestep, which has no reward)."""
        if not self._running:
            ended = f"the episode ended ({self.dm_env.outcome}: {self.dm_env.message})"
            raise GistSimError(f"{ended if self._started else 'no episode yet'}: call reset() before step()")
        timestep = self.dm_env.step(action)
        ended = timestep.last()
        self._running = not ended
        terminated = ended and timestep.discount == 0.0
        return (
            timestep.observation,
            float(timestep.reward),
            terminated,
            ended and not terminated,
            dict(self.dm_env.info()),
        )

    def render(self) -> np.ndarray | None:
        """The current frame (height, width, 3) uint8, where `render_mode="rgb_array"`; before the
        first `reset()` a `GistSimError` (the physics holds no scene state yet: a black frame)."""
        if self.render_mode is None:
            return None
        if not self._started:
            raise GistSimError("no episode yet: call reset() before render()")
        if self._renderer is None:
            from gist_sim.render import OffscreenRenderer

            self._renderer = OffscreenRenderer(self.dm_env.scene.model, *RENDER_SIZE, camera=CAMERA)
        return self._renderer.render(self.dm_env.physics.data)

    def __getstate__(self) -> dict[str, Any]:
        """Everything but the renderer: its GL context cannot be pickled or copied, and `render()`
        makes a new one."""
        return {**self.__dict__, "_renderer": None}

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
