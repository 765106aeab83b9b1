"""What the cap environment observes and accepts: its dm_env specs and the observation of a state.

Observations (a dict of float64 arrays, the same in dm_env and Gymnasium):

- `joint_pos`, `joint_vel`: the hand's hinge joints (rad, rad/s), the cap hinge left out;
- `actuator_targets`: the commanded position targets (`data.ctrl`, rad);
- `cap_angle_deg`, `cap_speed_deg_s`: the cap hinge (positive = unscrewing);
- `touching`: per digit (thumb, first, middle, ring, little) 1.0 where its distal link touches the cap,
  else 0.0 (the one bounded spec, [0, 1]).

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

from gist_sim import validate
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
        max_step_deg = validate.number(max_step_deg, "max_step_deg", 0.0, lo_open=True, unit="deg")
        bound = np.minimum(bound, max_step_deg)
    return specs.BoundedArray(bound.shape, np.float64, -bound, bound, name="group_steps_deg")


@dataclass(frozen=True)
class Observer:
    """Reads the observation of an `MjData` of one scene's model; indices found once."""

    hinges: int  # the hand's hinge joints
    hand_qpos: np.ndarray | slice  # their qpos addresses (a slice where contiguous: a view is faster)
    hand_dof: np.ndarray | slice  # their dof addresses
    cap_qpos: int
    cap_dof: int
    pair_digit: dict[tuple[int, int], int]  # digit of each (cap geom, distal geom) pair, either order

    @classmethod
    def of(cls, scene: Scene) -> Observer:
        model = scene.model
        cap_joint = model.joint(CAP_JOINT).id
        hinges = [
            j
            for j in range(model.njnt)
            if j != cap_joint and model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
        ]

        def geoms(body: int) -> list[int]:
            return np.flatnonzero(model.geom_bodyid == body).tolist()

        cap = geoms(scene.cap_body_id)
        pair_digit = {}
        for k, finger in enumerate(FINGERS):
            for distal in geoms(model.body(distal_body_name(finger)).id):
                pair_digit.update({(c, distal): k for c in cap} | {(distal, c): k for c in cap})
        return cls(
            hinges=len(hinges),
            hand_qpos=_contiguous(model.jnt_qposadr[hinges]),
            hand_dof=_contiguous(model.jnt_dofadr[hinges]),
            cap_qpos=int(model.jnt_qposadr[cap_joint]),
            cap_dof=int(model.jnt_dofadr[cap_joint]),
            pair_digit=pair_digit,
        )

    def specs(self, nu: int) -> dict[str, specs.Array]:
        sizes = {"joint_pos": self.hinges, "joint_vel": self.hinges, "actuator_targets": nu,
                 "cap_angle_deg": 1, "cap_speed_deg_s": 1, "touching": len(FINGERS)}  # fmt: skip
        arrays = {name: specs.Array((sizes[name],), np.float64, name=name) for name in OBSERVATIONS}
        arrays["touching"] = specs.BoundedArray((len(FINGERS),), np.float64, 0.0, 1.0, name="touching")
        return arrays  # the rest unbounded: joints overshoot their soft limits, speeds have no bound

    def touching(self, data: mujoco.MjData) -> np.ndarray:
        """(5,) 1.0 per digit whose distal link touches the cap (`Scene.cap_contacts`' distal).

        A dict lookup per contact: an episode has 1-5 contacts a tick, where this takes a third
        of the time of the same lookup in arrays (numpy's call overhead dominates)."""
        out = np.zeros(len(FINGERS))
        pair_digit = self.pair_digit
        for pair in data.contact.geom.tolist():
            digit = pair_digit.get(tuple(pair))
            if digit is not None:
                out[digit] = 1.0
        return out

    def observe(self, data: mujoco.MjData, touching: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """The observation of `data` (fresh arrays); `touching` where the caller has just computed it."""
        cap_qpos, cap_dof = self.cap_qpos, self.cap_dof
        return {
            "joint_pos": data.qpos[self.hand_qpos].copy(),
            "joint_vel": data.qvel[self.hand_dof].copy(),
            "actuator_targets": data.ctrl.copy(),
            "cap_angle_deg": np.degrees(data.qpos[cap_qpos : cap_qpos + 1]),
            "cap_speed_deg_s": np.degrees(data.qvel[cap_dof : cap_dof + 1]),
            "touching": self.touching(data) if touching is None else touching.copy(),
        }


def _contiguous(addresses: np.ndarray) -> np.ndarray | slice:
    """`addresses` as a slice where they are consecutive, else a copy of the index array."""
    first = int(addresses[0]) if len(addresses) else 0
    if np.array_equal(addresses, np.arange(first, first + len(addresses))):
        return slice(first, first + len(addresses))
    return addresses.copy()
