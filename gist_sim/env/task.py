"""The cap task as a dm_control environment (dm_env API) on the project's own scene and physics.

`cap_environment(cap=3)` gives a `CapEnvironment` (a `dm_control.rl.control.Environment`):
`reset()` puts the scene at its pre-grasp exactly as a `gist_sim.sim` rollout starts (the same
FULLPHYSICS state and qacc warm start, `gist_sim.sim.pregrasp_state`); one `step(action)` is one
control tick of the policy (`PolicyTiming.tick_s`, 10 simulation steps of 2 ms by default): the
action sets the targets, then `mj_step` runs with them on every sub-step, as `mujoco.rollout`
does, so an agent emitting the policy's steps reproduces the replay (`GistAgent`).

Reward: the tick's progress toward the target, (|target - angle before| - |target - angle
after|) / target, so an episode's return is 1 - (final error) / target. The episode ends
(discount 0) at the target (within `tolerance_deg`, turning slower than `settle_deg_s` and held by
at least max(1, `min_digits`) distal links: a cap knocked to 90 deg is no success), on a
lost grasp (fewer than `min_digits` distal links on the cap for `lost_grasp_s`) or an
instability (a MuJoCo warning, a non-finite state or a blow-up, `gist_sim.sim.BlowUpCheck`), whose
tick's reward takes back the episode's progress (its return is 0), and is cut (discount 1) at
`time_limit_s`. `CapEnvironment.outcome` says which, `message` why.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Mapping
from pathlib import Path

import dm_env
import mujoco
import numpy as np
from dm_control.rl import control

from gist_sim import validate
from gist_sim.env.spaces import Observer, action_spec
from gist_sim.errors import GistSimError
from gist_sim.glove import FINGERS
from gist_sim.policy import DEFAULT_TIMING, GROUPS, GroupMap, PolicyTiming, steps_per_tick
from gist_sim.replay import TARGET_DEG, TOLERANCE_DEG, choose_magnitudes
from gist_sim.scene import Scene
from gist_sim.scene import load as load_scene
from gist_sim.sim import FULLPHYSICS, BlowUpCheck, StateLayout, pregrasp_state

#: Why an episode ended (None while it runs).
OUTCOMES = ("target", "lost grasp", "unstable", "time limit")


def checked_action(action: object, spec: dm_env.specs.BoundedArray) -> np.ndarray:
    """`action` as float64 of the spec's shape, or a one-line `GistSimError` saying what is wrong:
    not real numbers (strings, None, complex, ragged lists), the wrong shape, or NaN/inf (never
    clipped: a NaN has no nearest bound). Runs every tick: the messages are made only on failure."""
    try:
        array = np.asarray(action)
    except ValueError:  # a ragged nest of lists
        raise _bad_action(spec, f"a ragged {type(action).__name__}") from None
    if array.dtype.kind not in "biuf":
        raise _bad_action(spec, f"{type(action).__name__} of dtype {array.dtype}")
    if array.shape != spec.shape:
        raise _bad_action(spec, f"shape {array.shape}")
    array = array.astype(np.float64, copy=False)
    finite = np.isfinite(array)
    if np.count_nonzero(finite) != array.size:
        bad = np.argwhere(~finite)
        raise _bad_action(spec, f"{len(bad)} NaN or inf, the first at {tuple(bad[0].tolist())}")
    return array


def _bad_action(spec: dm_env.specs.BoundedArray, got: str) -> GistSimError:
    return GistSimError(f"an action must be {spec.shape} finite numbers ({spec.name}), got {got}")


class CapPhysics(control.Physics):
    """A scene's model with one `MjData`, stepped by plain `mj_step` (no dm_control render stack)."""

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self.model = scene.model
        self.data = mujoco.MjData(scene.model)

    def step(self, n_sub_steps: int = 1) -> None:
        """`n_sub_steps` of `mj_step` with the current controls; instabilities are the task's to report."""
        mujoco.mj_step(self.model, self.data, nstep=n_sub_steps)

    def time(self) -> float:
        return float(self.data.time)

    def timestep(self) -> float:
        return float(self.model.opt.timestep)

    def set_control(self, control: np.ndarray) -> None:
        self.data.ctrl[:] = control

    def reset(self) -> None:
        mujoco.mj_resetData(self.model, self.data)

    def after_reset(self) -> None:
        """Nothing: the task sets the state a rollout starts from, and a forward pass would add nothing."""


class CapTask(control.Task):
    """Turn the cap `target_deg` from the pre-grasp with group steps or raw targets (see the module)."""

    def __init__(
        self,
        scene: Scene,
        action: str = "steps",
        max_step_deg: float | None = None,
        target_deg: float = TARGET_DEG,
        tolerance_deg: float = TOLERANCE_DEG,
        settle_deg_s: float = 30.0,
        end_at_target: bool = True,
        min_digits: int = 1,
        lost_grasp_s: float = 0.1,
        tick_s: float = DEFAULT_TIMING.tick_s,
    ) -> None:
        self.scene, self.mode = scene, action
        self._action_spec = action_spec(scene, action, max_step_deg)
        self.target_deg = validate.number(target_deg, "target_deg", 0.0, lo_open=True, unit="deg")
        self.tolerance_deg = validate.number(tolerance_deg, "tolerance_deg", 0.0, unit="deg")
        self.settle_deg_s = validate.number(settle_deg_s, "settle_deg_s", 0.0, unit="deg/s")
        self.end_at_target = validate.flag(end_at_target, "end_at_target")
        self.min_digits = validate.whole(min_digits, "min_digits", 0, len(FINGERS))
        lost_grasp_s = validate.number(lost_grasp_s, "lost_grasp_s", 0.0, unit="s")
        self.lost_grasp_ticks = max(1, int(round(lost_grasp_s / tick_s)))
        self.observer = Observer.of(scene)
        self._state0, self._warm0 = pregrasp_state(scene)
        self._layout = StateLayout.of(scene.model)
        self._blow_up = BlowUpCheck.of(scene.model, self.observer.cap_qpos)
        self._state = np.empty(self._layout.size)
        self._groups = GroupMap.of(scene.finger_groups, scene.model.actuator_ctrlrange)
        self._touching = np.zeros(len(FINGERS))
        self.outcome: str | None = None
        self.message = ""
        self.clipped = np.zeros((len(FINGERS), len(GROUPS)), dtype=np.int64)
        self._targets = scene.pregrasp_ctrl.astype(float)
        self._angle = self._previous = self._start = 0.0
        self._tick_from_s = 0.0  # when the tick being judged began (MuJoCo may reset data.time)
        self._off_ticks = 0

    def initialize_episode(self, physics: CapPhysics) -> None:
        """The rollouts' start: the pre-grasp's FULLPHYSICS state, its warm start and squeeze targets."""
        data = physics.data
        mujoco.mj_setState(physics.model, data, self._state0, FULLPHYSICS)
        data.qacc_warmstart[:] = self._warm0
        self._targets = self.scene.pregrasp_ctrl.astype(float)
        data.ctrl[:] = self._targets
        mujoco.mj_forward(physics.model, data)  # contacts and sensors for the first observation
        self.outcome, self.message, self._off_ticks = None, "", 0
        self.clipped[:] = 0
        self._angle = self._previous = self._start = float(np.degrees(data.qpos[self.observer.cap_qpos]))
        self._touching = self.observer.touching(data)

    def action_spec(self, physics: CapPhysics) -> dm_env.specs.BoundedArray:
        return self._action_spec

    def observation_spec(self, physics: CapPhysics) -> dict[str, dm_env.specs.Array]:
        return self.observer.specs(physics.model.nu)

    def before_step(self, action: np.ndarray, physics: CapPhysics) -> None:
        """Set the tick's targets: check the action, clip it to its spec, then step or set the targets."""
        spec = self._action_spec
        action = checked_action(action, spec)
        action = np.minimum(np.maximum(action, spec.minimum), spec.maximum)  # np.clip, without its wrapper
        if self.mode == "steps":
            self._groups.step(self._targets, np.deg2rad(action), self.clipped)
        else:
            self._targets = action
        physics.set_control(self._targets)
        self._tick_from_s = physics.data.time

    def after_step(self, physics: CapPhysics) -> None:
        """Judge the new state: an instability first, then the target and the grasp."""
        data, observer = physics.data, self.observer
        qpos, qvel = data.qpos, data.qvel
        self._previous, self._angle = self._angle, math.degrees(qpos[observer.cap_qpos])
        self._touching = observer.touching(data)
        warned = np.count_nonzero(data.warning.number)
        if warned or not self._blow_up.within(qpos, qvel):  # NaN is never within
            self._end_unstable(physics)
            return
        speed = abs(math.degrees(qvel[observer.cap_dof]))
        held = np.count_nonzero(self._touching)
        if (self.end_at_target and abs(self._angle - self.target_deg) <= self.tolerance_deg
                and speed <= self.settle_deg_s and held >= max(1, self.min_digits)):  # fmt: skip
            self._end("target", f"cap at {self._angle:.1f} deg, turning {speed:.1f} deg/s, held by {held}")
            return
        self._off_ticks = self._off_ticks + 1 if held < self.min_digits else 0
        if self._off_ticks >= self.lost_grasp_ticks:
            self._end(
                "lost grasp",
                f"{held} digit(s) on the cap for {self._off_ticks} ticks at t = {data.time:.3f} s",
            )

    def _end_unstable(self, physics: CapPhysics) -> None:
        """End on the MuJoCo warning, the non-finite state or the blow-up that `after_step` saw."""
        data = physics.data
        fired = [mujoco.mjtWarning(i).name for i, w in enumerate(data.warning) if w.number]
        if fired or not (np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()):
            what = ", ".join(fired) or "non-finite state"
            self._end("unstable", f"MuJoCo {what} in the tick from t = {self._tick_from_s:.3f} s")
            return
        mujoco.mj_getState(physics.model, data, self._state, FULLPHYSICS)
        blown = self._blow_up(self._state[None], self._layout)
        why = blown.split(": ", 1)[1]
        self._end("unstable", f"blew up in the tick from t = {self._tick_from_s:.3f} s: {why}")

    def _end(self, outcome: str, message: str) -> None:
        self.outcome, self.message = outcome, message

    def get_observation(self, physics: CapPhysics) -> dict[str, np.ndarray]:
        return self.observer.observe(physics.data, self._touching)

    def get_reward(self, physics: CapPhysics) -> float:
        """The tick's progress toward the target; an unstable tick takes back the episode's."""
        after = self._start if self.outcome == "unstable" else self._angle
        progress = abs(self.target_deg - self._previous) - abs(self.target_deg - after)
        return float(progress / self.target_deg)

    def get_termination(self, physics: CapPhysics) -> float | None:
        return None if self.outcome is None else 0.0


class CapEnvironment(control.Environment):
    """The dm_control environment of a `CapTask`; `outcome` and `message` say how the episode ended."""

    def __init__(self, task: CapTask, time_limit_s: float, timing: PolicyTiming = DEFAULT_TIMING) -> None:
        physics = CapPhysics(task.scene)
        substeps = steps_per_tick(timing.tick_s, physics.timestep())
        tick = physics.timestep() * substeps
        #: Ticks an episode lasts: the time limit in whole ticks (a hair of float error ignored).
        self.ticks = math.ceil(time_limit_s / tick - 1e-9)
        # dm_control ends at step_count >= time_limit / tick, a float quotient: 0.14 s of 0.02 s
        # ticks came out 7.000000000000001 and ran 8. Half a tick below the last one is exact.
        super().__init__(physics, task, time_limit=(self.ticks - 0.5) * tick, n_sub_steps=substeps)
        self.timing = timing

    @property
    def scene(self) -> Scene:
        return self.task.scene

    @property
    def outcome(self) -> str | None:
        return self.task.outcome

    @property
    def message(self) -> str:
        return self.task.message

    def step(self, action: np.ndarray) -> dm_env.TimeStep:
        timestep = super().step(action)
        if timestep.last() and self.task.outcome is None:
            self.task.outcome, self.task.message = "time limit", f"{self.physics.time():.3f} s simulated"
        elif timestep.last() and timestep.discount != 0.0:  # the task ended on the time limit's tick
            timestep = timestep._replace(discount=0.0)
        return timestep

    def info(self) -> Mapping[str, object]:
        """How the episode stands: outcome, message, cap angle, digits on the cap, clipped group ticks."""
        touching = self.task.observer.touching(self.physics.data)
        return {
            "outcome": self.task.outcome,
            "message": self.task.message,
            "cap_angle_deg": self.task._angle,
            "holding": tuple(f for f, on in zip(FINGERS, touching, strict=True) if on),
            "clipped_ticks": self.task.clipped.copy(),
        }


def cap_environment(
    cap: int = 3,
    *,
    hand_xml: str | Path | None = None,
    cap_diameter: float | None = None,
    scene: Scene | None = None,
    action: str = "steps",
    time_limit_s: float | None = None,
    timing: PolicyTiming | None = None,
    **task: object,
) -> CapEnvironment:
    """The environment of table cap `cap` (or a cap of `cap_diameter` mm, 25-80), either hand.

    The pre-grasp and timing are the replay's for that cap (`gist_sim.replay.choose_magnitudes`:
    the committed refined record, or the size law at another diameter), unless `scene` (e.g. a
    perturbed copy) or `timing` is given. An episode lasts `time_limit_s`, by default the
    timing's stroke (times its time scale) and hold: as long as the replay (2.2 s by default).
    `task` holds `CapTask`'s options (max_step_deg, target_deg, tolerance_deg, settle_deg_s,
    end_at_target, min_digits, lost_grasp_s).
    """
    options = [
        name for name in inspect.signature(CapTask).parameters if name not in ("scene", "action", "tick_s")
    ]
    unknown = sorted(set(task) - set(options))
    if unknown:
        raise GistSimError(
            f"unknown environment option(s) {', '.join(unknown)}; choose from {', '.join(options)}"
        )
    if scene is not None and (hand_xml is not None or cap_diameter is not None):  # the scene has its own
        raise GistSimError("a given scene has its hand and cap: pass hand_xml and cap_diameter to its build")
    choice = choose_magnitudes(cap, None, cap_diameter)
    timing = timing or choice.timing or DEFAULT_TIMING
    if time_limit_s is None:
        time_limit_s = timing.stroke_s * timing.time_scale + timing.hold_s
    time_limit_s = validate.number(time_limit_s, "time_limit_s (at least one tick)", timing.tick_s, unit="s")
    if scene is None:
        scene = load_scene(cap, hand_xml, cap_diameter, grasp_params=choice.grasp)
    return CapEnvironment(CapTask(scene, action, tick_s=timing.tick_s, **task), time_limit_s, timing)
