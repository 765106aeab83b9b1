"""Names and groups: per digit, the actuators of its flexion, v3 and v4 groups (the transfer
stage's joint groups) and the joints they drive, found by Shadow's names in any hand model."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco

from gist_sim.errors import GistSimError
from gist_sim.glove import FINGERS
from gist_sim.grasp import FINGER_CODES, HAND_PREFIX


@dataclass(frozen=True)
class FingerGroups:
    """The actuators (and the joints they drive) of one digit, grouped as the transfer stage uses them.

    flexion: FF/MF/RF/LF the J0 (= J1 + J2) actuator; thumb THJ2 and THJ1.
    v3: fingers J4 (abduction); thumb THJ5 (rotation).  v4: fingers J3 (MCP); thumb THJ4.
    """

    finger: str
    flexion: tuple[int, ...]
    v3: tuple[int, ...]
    v4: tuple[int, ...]
    flexion_names: tuple[str, ...]
    v3_names: tuple[str, ...]
    v4_names: tuple[str, ...]
    joints: tuple[int, ...]  # every hinge of this digit, proximal first


def _group_names(finger: str) -> dict[str, tuple[str, ...]]:
    code = FINGER_CODES[finger]
    if finger == "thumb":
        joints = ("THJ2", "THJ1"), ("THJ5",), ("THJ4",)
    else:
        joints = (f"{code}J0",), (f"{code}J4",), (f"{code}J3",)
    return {
        g: tuple(f"{HAND_PREFIX}A_{j}" for j in js)
        for g, js in zip(("flexion", "v3", "v4"), joints, strict=True)
    }


def _finger_joint_names(finger: str) -> tuple[str, ...]:
    code = FINGER_CODES[finger]
    numbers = {"thumb": (5, 4, 3, 2, 1), "little": (5, 4, 3, 2, 1)}.get(finger, (4, 3, 2, 1))
    return tuple(f"{HAND_PREFIX}{code}J{n}" for n in numbers)


def element_id(
    model: mujoco.MjModel, kind: mujoco.mjtObj, name: str, model_name: str = "the hand model"
) -> int:
    """The id of the model's element `name` of `kind`; a hand without it is refused by name."""
    index = mujoco.mj_name2id(model, kind, name)
    if index < 0:
        kind_name = kind.name.removeprefix("mjOBJ_").lower()  # it said '_actuator'
        raise GistSimError(f"{model_name} has no {kind_name} named {name}: is it a Shadow hand?")
    return index


def finger_groups(model: mujoco.MjModel, model_name: str = "the hand model") -> dict[str, FingerGroups]:
    """Per digit, the actuator ids of its flexion, v3 and v4 groups and its joint ids, found by name
    (`model_name`, e.g. the hand file, names the model in the message when one is missing)."""
    groups = {}
    actuator, joint = mujoco.mjtObj.mjOBJ_ACTUATOR, mujoco.mjtObj.mjOBJ_JOINT
    for finger in FINGERS:
        names = _group_names(finger)
        ids = {g: tuple(element_id(model, actuator, n, model_name) for n in ns) for g, ns in names.items()}
        joints = tuple(element_id(model, joint, n, model_name) for n in _finger_joint_names(finger))
        groups[finger] = FingerGroups(
            finger, ids["flexion"], ids["v3"], ids["v4"], names["flexion"], names["v3"], names["v4"], joints
        )
    return groups
