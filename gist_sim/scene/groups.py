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


def _id(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    index = mujoco.mj_name2id(model, kind, name)
    if index < 0:
        kind_name = kind.name.removeprefix("mjOBJ_").lower()
        raise GistSimError(f"the hand model has no {kind_name} named {name}: is it a Shadow hand?")
    return index


def missing_hand_names(hand: mujoco.MjSpec) -> str | None:
    """The first actuator or joint `finger_groups` needs that the hand spec lacks, e.g.
    "actuator rh_A_THJ2", or None: checked when the hand file is read, so the message can name it."""
    for finger in FINGERS:
        for name in (n for names in _group_names(finger).values() for n in names):
            if hand.actuator(name) is None:
                return f"actuator {name}"
        for name in _finger_joint_names(finger):
            if hand.joint(name) is None:
                return f"joint {name}"
    return None


def finger_groups(model: mujoco.MjModel) -> dict[str, FingerGroups]:
    """Per digit, the actuator ids of its flexion, v3 and v4 groups and its joint ids, found by name."""
    groups = {}
    for finger in FINGERS:
        names = _group_names(finger)
        ids = {g: tuple(_id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in ns) for g, ns in names.items()}
        joints = tuple(_id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in _finger_joint_names(finger))
        groups[finger] = FingerGroups(
            finger, ids["flexion"], ids["v3"], ids["v4"], names["flexion"], names["v3"], names["v4"], joints
        )
    return groups
