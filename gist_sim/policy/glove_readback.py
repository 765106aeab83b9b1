"""The policy's inverse: what the robot did, in glove space (for the round trip through the extractor)."""

from __future__ import annotations

import mujoco
import numpy as np

from gist_sim.glove import FINGERS
from gist_sim.policy.motions import JOINT_SIGNS

#: Per digit, the Shadow joints read back as v1 (distal), v2 (proximal-intermediate), v3, v4.
GLOVE_SLOT_JOINTS: dict[str, tuple[str, str, str, str]] = {
    "thumb": ("THJ1", "THJ2", "THJ5", "THJ4"),
    "first": ("FFJ1", "FFJ2", "FFJ4", "FFJ3"),
    "middle": ("MFJ1", "MFJ2", "MFJ4", "MFJ3"),
    "ring": ("RFJ1", "RFJ2", "RFJ4", "RFJ3"),
    "little": ("LFJ1", "LFJ2", "LFJ4", "LFJ3"),
}


def joints_to_glove(model: mujoco.MjModel, qpos: np.ndarray) -> dict[str, np.ndarray]:
    """Joint positions (T, nq) -> per digit (T, 4) glove-space v1..v4 in radians.

    v1, v2 carry the flexion sign, v3 and v4 their groups' signs from `JOINT_SIGNS`, so that
    `gist_sim.gist.extract_finger` labels the robot's motion in the demonstrator's terms.
    """
    qpos = np.atleast_2d(np.asarray(qpos, dtype=float))
    out = {}
    for finger in FINGERS:
        flexion, v3, v4 = JOINT_SIGNS[finger]
        signs = np.array([flexion, flexion, v3, v4], dtype=float)
        columns = [model.jnt_qposadr[model.joint(f"rh_{name}").id] for name in GLOVE_SLOT_JOINTS[finger]]
        out[finger] = qpos[:, columns] * signs
    return out
