"""What the cap environment observes and accepts: its dm_env specs and the observation of a state.

Observations (a dict of float64 arrays, the same in dm_env and Gymnasium):

- `joint_pos`, `joint_vel`: the hand's hinge joints (rad, rad/s), the cap hinge left out;
- `actuator_targets`: the commanded position targets (`data.ctrl`, rad);
- `cap_angle_deg`, `cap_speed_deg_s`: the cap hinge (positive = unscrewing);
- `touching`: per digit (thumb, first, middle, ring, little) 1.0 where its distal link touches the cap.

Actions are one of `ACTION_MODES`: "steps", the policy's per-digit group steps (5, 3) in degrees
per tick (rows `FINGERS`, columns `GROUPS`; every actuator of a group moves by its step, the
targets clipped to the control ranges, as `gist_sim.policy.GroupMap.step` does for the policy);
or "targets", raw actuator targets (nu,) in radians within the control ranges.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from dm_env import specs

from gist_sim.errors import GistSimError
from gist_sim.glove import FINGERS
from gist_sim.grasp import distal_body_name
from gist_sim.policy import GROUPS
from gist_sim.scene import CAP_JOINT, Scene

ACTION_MODES = ("steps", "targets")
OBSERVATIONS = ("joint_pos", "joint_vel", "actuator_targets", "cap_angle_deg", "cap_speed_deg_s", "touching")


def group_ranges(scene: Scene) -> np.ndarray:
    """(5, 3) width in degrees of each group's control range (its widest actuator's): the largest
    step a tick can usefully take."""
    ranges = scene.model.actuator_ctrlrange
    widths = np.empty((len(FINGERS), len(GROUPS)))
    for i, finger in enumerate(FINGERS):
        for j, group in enumerate(GROUPS):
            ids = np.asarray(getattr(scene.finger_groups[finger], group))
            widths[i, j] = np.degrees(np.max(ranges[ids, 1] - ranges[ids, 0]))
    return widths


def action_spec(scene: Scene, mode: str, max_step_deg: float | None = None) -> specs.BoundedArray:
    """The action spec of `mode`: group steps bounded by `group_ranges` (and by `max_step_deg`
    where given), or targets bounded by the control ranges."""
    if mode not in ACTION_MODES:
        raise GistSimError(f"unknown action mode {mode!r}: choose {', '.join(ACTION_MODES)}")
    if mode == "targets":
        low, high = scene.model.actuator_ctrlrange.T
        return specs.BoundedArray((scene.model.nu,), np.float64, low.copy(), high.copy(), name="targets")
    bound = group_ranges(scene)
    if max_step_deg is not None:
        if not np.isfinite(max_step_deg) or max_step_deg <= 0:
            raise GistSimError(f"max_step_deg must be a positive number of degrees, got {max_step_deg}")
        bound = np.minimum(bound, max_step_deg)
    return specs.BoundedArray(bound.shape, np.float64, -bound, bound, name="group_steps_deg")


@dataclass(frozen=True)
class Observer:
    """Reads the observation of an `MjData` of one scene's model; indices found once."""

    hand_qpos: np.ndarray  # qpos addresses of the hand's hinges
    hand_dof: np.ndarray  # their dof addresses
    cap_qpos: int
    cap_dof: int
    geom_digit: np.ndarray  # (ngeom,) digit index of a distal link's geom, else -1
    cap_geom: np.ndarray  # (ngeom,) the geom belongs to the cap body

    @classmethod
    def of(cls, scene: Scene) -> Observer:
        model = scene.model
        cap_joint = model.joint(CAP_JOINT).id
        hinges = [
            j
            for j in range(model.njnt)
            if j != cap_joint and model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
        ]
        geom_digit = np.full(model.ngeom, -1)
        for k, finger in enumerate(FINGERS):
            geom_digit[model.geom_bodyid == model.body(distal_body_name(finger)).id] = k
        return cls(
            hand_qpos=model.jnt_qposadr[hinges].copy(),
            hand_dof=model.jnt_dofadr[hinges].copy(),
            cap_qpos=int(model.jnt_qposadr[cap_joint]),
            cap_dof=int(model.jnt_dofadr[cap_joint]),
            geom_digit=geom_digit,
            cap_geom=model.geom_bodyid == scene.cap_body_id,
        )

    def specs(self, nu: int) -> dict[str, specs.Array]:
        sizes = {"joint_pos": self.hand_qpos.size, "joint_vel": self.hand_dof.size, "actuator_targets": nu,
                 "cap_angle_deg": 1, "cap_speed_deg_s": 1, "touching": len(FINGERS)}  # fmt: skip
        return {name: specs.Array((sizes[name],), np.float64, name=name) for name in OBSERVATIONS}

    def touching(self, data: mujoco.MjData) -> np.ndarray:
        """(5,) 1.0 per digit whose distal link touches the cap (`Scene.cap_contacts`' distal, vectorised)."""
        out = np.zeros(len(FINGERS))
        if data.ncon:
            geoms = data.contact.geom
            a, b = geoms[:, 0], geoms[:, 1]
            digit = np.concatenate(
                [self.geom_digit[b][self.cap_geom[a]], self.geom_digit[a][self.cap_geom[b]]]
            )
            out[digit[digit >= 0]] = 1.0
        return out

    def observe(self, data: mujoco.MjData, touching: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """The observation of `data`; `touching` where the caller has just computed it."""
        return {
            "joint_pos": data.qpos[self.hand_qpos],
            "joint_vel": data.qvel[self.hand_dof],
            "actuator_targets": data.ctrl.copy(),
            "cap_angle_deg": np.degrees(data.qpos[[self.cap_qpos]]),
            "cap_speed_deg_s": np.degrees(data.qvel[[self.cap_dof]]),
            "touching": self.touching(data) if touching is None else touching.copy(),
        }
