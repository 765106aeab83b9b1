"""Glove-space signs of the Shadow hand's joints, measured on the MuJoCo model.

For each digit and glove slot v1..v4 the slot's joint is stepped by +0.05 rad and the
fingertip's motion in the palm frame (+x toward the thumb side, -y toward the palm) is
compared with what a *rising* glove value means:

* v1 (distal), v2 (proximal-intermediate), finger v4 (MCP): closing (paper Sec. 4: these
  angles increase in close movement) - a finger tip moves toward the palm (-y), the thumb
  tip toward the first finger's tip;
* v3: every digit moves toward the little finger (-x): the CyberGlove's spread sensors
  read higher as the spread closes (the little finger reads its sensor negated), and the
  thumb-rotation sensor higher as the thumb swings across the palm;
* thumb v4: the thumb comes back toward the palm plane (+y): the thumb-abduction sensor
  reads lower as the thumb abducts.

Nothing here reads `gist_sim.policy`; the tests compare its `JOINT_SIGNS` and
`joints_to_glove` with these measurements.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from gist_sim.glove import FINGERS

CODES = {"first": "ff", "middle": "mf", "ring": "rf", "little": "lf"}
#: The thumb is measured opposed (in front of the palm), where each of its joints moves its tip.
THUMB_POSE = {"rh_THJ4": 1.1, "rh_THJ5": 0.5}
TIP_LENGTH_M = {"th": 0.0275, **dict.fromkeys(CODES.values(), 0.026)}
STEP_RAD = 0.05
#: Less tip motion than this (metres) for a 0.05 rad step means the criterion does not apply.
MIN_MOTION_M = 5e-4


def tip_in_palm(model: mujoco.MjModel, qpos: np.ndarray, code: str) -> np.ndarray:
    """Digit `code`'s fingertip in the palm frame: its tip site, else 26 / 27.5 mm along the distal z."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    palm = model.body("rh_palm").id
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"rh_{code}tip")
    if site >= 0:
        point = data.site_xpos[site]
    else:
        distal = model.body(f"rh_{code}distal").id
        point = data.xpos[distal] + data.xmat[distal].reshape(3, 3)[:, 2] * TIP_LENGTH_M[code]
    return data.xmat[palm].reshape(3, 3).T @ (point - data.xpos[palm])


Rise = Callable[[mujoco.MjModel, np.ndarray], float]


def _toward_palm(code: str) -> Rise:
    return lambda model, q: -tip_in_palm(model, q, code)[1]


def _toward_little_finger(code: str) -> Rise:
    return lambda model, q: -tip_in_palm(model, q, code)[0]


def _thumb_closing(model: mujoco.MjModel, q: np.ndarray) -> float:
    return -float(np.linalg.norm(tip_in_palm(model, q, "th") - tip_in_palm(model, q, "ff")))


def _thumb_to_palm_plane(model: mujoco.MjModel, q: np.ndarray) -> float:
    return tip_in_palm(model, q, "th")[1]


#: Per digit, for v1..v4: (joint, the quantity a rising glove value raises).
SLOTS: dict[str, tuple[tuple[str, Rise], ...]] = {
    "thumb": (
        ("rh_THJ1", _thumb_closing),
        ("rh_THJ2", _thumb_closing),
        ("rh_THJ5", _toward_little_finger("th")),
        ("rh_THJ4", _thumb_to_palm_plane),
    ),
    **{
        finger: (
            (f"rh_{code.upper()}J1", _toward_palm(code)),
            (f"rh_{code.upper()}J2", _toward_palm(code)),
            (f"rh_{code.upper()}J4", _toward_little_finger(code)),
            (f"rh_{code.upper()}J3", _toward_palm(code)),
        )
        for finger, code in CODES.items()
    },
}


def measured_signs(model: mujoco.MjModel) -> dict[str, tuple[int, int, int, int]]:
    """Per digit, the sign of the joint step that raises v1..v4 (+1: a positive step)."""
    qpos = model.qpos0.copy()
    for joint, angle in THUMB_POSE.items():
        qpos[model.joint(joint).qposadr[0]] = angle
    signs = {}
    for finger in FINGERS:
        row = []
        for joint, rise in SLOTS[finger]:
            stepped = qpos.copy()
            stepped[model.joint(joint).qposadr[0]] += STEP_RAD
            change = rise(model, stepped) - rise(model, qpos)
            assert abs(change) > MIN_MOTION_M, f"{joint}: the tip moves {change * 1e3:.2f} mm"
            row.append(int(np.sign(change)))
        signs[finger] = tuple(row)
    return signs


def glove_values(model: mujoco.MjModel, qpos: np.ndarray) -> dict[str, np.ndarray]:
    """Joint positions (T, nq) -> per digit (T, 4) v1..v4, each slot's joint times its measured sign."""
    signs = measured_signs(model)
    columns = {f: [model.joint(joint).qposadr[0] for joint, _ in SLOTS[f]] for f in FINGERS}
    qpos = np.atleast_2d(qpos)
    return {f: qpos[:, columns[f]] * np.array(signs[f], dtype=float) for f in FINGERS}
