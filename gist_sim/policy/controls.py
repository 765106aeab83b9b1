"""Open-loop controls: per-tick group steps integrated into actuator targets, clipped to their ranges."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from gist_sim.errors import GistSimError
from gist_sim.gist import ActionGist
from gist_sim.glove import FINGERS
from gist_sim.policy.magnitudes import StepMagnitudes
from gist_sim.policy.motions import GROUPS, JOINT_SIGNS, MOTION_DIRECTIONS, executed_motions, kinetic_ticks
from gist_sim.policy.timing import DEFAULT_TIMING, MAX_SIM_STEPS, PolicyTiming, steps_per_tick

if TYPE_CHECKING:
    from gist_sim.scene import Scene


@dataclass(frozen=True)
class ControlSequence:
    """The open-loop controls of one policy execution.

    ctrl: (nstep, nu) actuator targets for every simulation step; tick_motions: (ntick, 5)
    meta motion each digit executes per tick (the hold included); clipped: (5, 3) number of
    ticks on which a group's target hit its control range.
    """

    ctrl: np.ndarray
    tick_motions: np.ndarray
    clipped: np.ndarray
    steps_per_tick: int

    @property
    def nstep(self) -> int:
        return int(self.ctrl.shape[0])

    def clipping_report(self) -> dict[str, dict[str, int]]:
        return {f: {g: int(self.clipped[i, j]) for j, g in enumerate(GROUPS)} for i, f in enumerate(FINGERS)}


def group_steps_deg(motions: np.ndarray, magnitudes: StepMagnitudes) -> np.ndarray:
    """(ntick, 5, 3) signed joint-target step in degrees per tick, digit and group.

    Each digit's travel is divided evenly over its kinetic ticks; the tick's motion gives the sign.
    Degrees are the unit of the environment's group-step actions (`gist_sim.env`), so the gist
    agent's actions convert to exactly the policy's radians.
    """
    directions = np.array([MOTION_DIRECTIONS[int(m)] for m in range(1, 10)])  # (9, 3)
    glove_sign = directions[motions - 1]  # (ntick, 5, 3)
    joint_sign = np.array([JOINT_SIGNS[f] for f in FINGERS])  # (5, 3)
    per_tick = magnitudes.degrees / np.maximum(kinetic_ticks(motions), 1)[:, None]
    return glove_sign * joint_sign * per_tick


def group_steps(motions: np.ndarray, magnitudes: StepMagnitudes) -> np.ndarray:
    """(ntick, 5, 3) `group_steps_deg` in radians: what the targets move by per tick."""
    return np.deg2rad(group_steps_deg(motions, magnitudes))


@dataclass(frozen=True)
class GroupMap:
    """Which actuators each digit's groups drive, and their control ranges, flattened once for
    stepping targets fast.

    `actuators` lists every group's actuator ids, group by group; `group` is the flat group
    index (digit * 3 + group) of each; `low` and `high` are their control ranges. The policy's
    controls and the environment's group-step actions (`gist_sim.env`) both step targets with
    `step`.
    """

    actuators: np.ndarray
    group: np.ndarray
    low: np.ndarray
    high: np.ndarray

    @classmethod
    def of(cls, finger_groups: Mapping, ctrlrange: np.ndarray) -> GroupMap:
        """From `finger_groups[finger]` with `flexion`, `v3`, `v4` (tuples of actuator ids) and
        the (nu, 2) control ranges."""
        ids = [(a, i * len(GROUPS) + j) for i, finger in enumerate(FINGERS)
               for j, group in enumerate(GROUPS) for a in getattr(finger_groups[finger], group)]  # fmt: skip
        actuators = np.array([a for a, _ in ids], dtype=np.int64)
        if len(set(actuators.tolist())) != len(actuators):
            raise GistSimError("an actuator belongs to two digit groups: the hand's groups must be disjoint")
        low, high = np.asarray(ctrlrange, dtype=float)[actuators].T.copy()
        return cls(actuators, np.array([g for _, g in ids], dtype=np.int64), low, high)

    def step(self, target: np.ndarray, steps: np.ndarray, clipped: np.ndarray) -> None:
        """Move `target` (nu,) in place by one tick's (5, 3) group steps in radians, clipped to the ranges.

        Every actuator of a group moves by its group's step; a zero step leaves the group as it
        is (unclipped). Adds 1 to the (5, 3) int counter `clipped` for each moving group whose
        target hit its range, once per group however many of its actuators did.
        """
        delta = np.asarray(steps).reshape(-1)[self.group]
        wanted = target[self.actuators] + delta
        moved = np.minimum(np.maximum(wanted, self.low), self.high)  # np.clip, without its wrapper
        hit = moved != wanted
        if np.count_nonzero(hit):  # keep the groups that did not move as they were, count the clipped
            hit &= delta != 0.0
            moved = np.where(hit, moved, wanted)
            clipped.flat[self.group[hit]] += 1  # a repeated index adds once: once per group
        target[self.actuators] = moved


def integrate_steps(
    steps: np.ndarray,
    motions: np.ndarray,
    finger_groups: Mapping,
    initial_ctrl: np.ndarray,
    ctrlrange: np.ndarray,
    timestep: float,
    timing: PolicyTiming = DEFAULT_TIMING,
) -> ControlSequence:
    """Integrate (ntick, 5, 3) group steps in radians per tick into actuator targets.

    Targets move at the start of each tick (`GroupMap.step`) and are held for `tick_s / timestep`
    simulation steps; `motions` (ntick, 5) is recorded as the sequence's `tick_motions`.
    """
    substeps = steps_per_tick(timing.tick_s, timestep)
    if len(steps) * substeps > MAX_SIM_STEPS:
        raise GistSimError(
            f"{len(steps)} ticks of {substeps} simulation steps exceed {MAX_SIM_STEPS} steps; "
            "cut the gist or use shorter ticks"
        )
    target = np.array(initial_ctrl, dtype=float)
    per_tick = np.empty((len(steps), target.size))
    clipped = np.zeros((len(FINGERS), len(GROUPS)), dtype=np.int64)
    groups = GroupMap.of(finger_groups, ctrlrange)
    for t in range(len(steps)):
        groups.step(target, steps[t], clipped)
        per_tick[t] = target
    ctrl = np.repeat(per_tick, substeps, axis=0)
    return ControlSequence(ctrl, np.asarray(motions), clipped, substeps)


def build_controls(
    motions: np.ndarray,
    magnitudes: StepMagnitudes,
    finger_groups: Mapping,
    initial_ctrl: np.ndarray,
    ctrlrange: np.ndarray,
    timestep: float,
    timing: PolicyTiming = DEFAULT_TIMING,
) -> ControlSequence:
    """The controls of per-tick meta motions (ntick, 5) at `magnitudes`: `group_steps` integrated.

    `finger_groups[finger]` has `flexion`, `v3` and `v4`: tuples of actuator ids; targets are
    clipped to `ctrlrange` (nu, 2).
    """
    return integrate_steps(
        group_steps(motions, magnitudes), motions, finger_groups, initial_ctrl, ctrlrange, timestep, timing
    )


def scene_controls(
    scene: Scene, gist: ActionGist, magnitudes: StepMagnitudes, timing: PolicyTiming = DEFAULT_TIMING
) -> ControlSequence:
    """The controls that execute `gist` (already cut to the part to execute) in `scene`: its stroke
    (`stroke_gist`), from the scene's pre-grasp with its squeeze targets."""
    return build_controls(
        executed_motions(gist, timing), magnitudes, scene.finger_groups, scene.pregrasp_ctrl,
        scene.model.actuator_ctrlrange, scene.model.opt.timestep, timing,
    )  # fmt: skip
