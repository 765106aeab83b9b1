"""The mink IK pieces of the pre-grasp: the hand's coupling, its rest posture, limits and collisions.

mink knows nothing of the J0 = J1 + J2 tendon (mink issue #98), so the IK follows the hand's
own coupling: a J1 with a return spring (the real hand's J2-first mechanism) is held on its
stop, otherwise an equality constraint (`JointEqualityTask`) keeps J1 = J2. The IK model's
MCP/abduction limits are narrowed by a headroom, and neighbouring digits are kept apart.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence

import mink
import mujoco
import numpy as np

from gist_sim.grasp.params import distal_body_name


class JointEqualityTask(mink.Task):
    """Rows q[a] - q[b] = 0 for pairs of hinge joints (mink has no tendon couplings)."""

    def __init__(self, model: mujoco.MjModel, pairs: list[tuple[int, int]]):
        super().__init__(cost=np.ones(len(pairs)), gain=1.0)
        self._qpos = [(model.jnt_qposadr[a], model.jnt_qposadr[b]) for a, b in pairs]
        self._jac = np.zeros((len(pairs), model.nv))
        for row, (a, b) in enumerate(pairs):
            self._jac[row, model.jnt_dofadr[a]] = 1.0
            self._jac[row, model.jnt_dofadr[b]] = -1.0

    def compute_error(self, configuration: mink.Configuration) -> np.ndarray:
        q = configuration.q
        return np.array([q[a] - q[b] for a, b in self._qpos])

    def compute_jacobian(self, configuration: mink.Configuration) -> np.ndarray:
        return self._jac


def _jid(model: mujoco.MjModel, name: str) -> int:
    return model.joint(name).id


def _rest_posture(model: mujoco.MjModel) -> np.ndarray:
    """A relaxed hand: fingers half flexed, little finger curled away, thumb forward; clipped to range."""
    q = model.qpos0.copy()
    deg = np.radians
    wanted = {}
    for code in ("FF", "MF", "RF"):
        wanted |= {
            f"rh_{code}J4": 0.0,
            f"rh_{code}J3": deg(45),
            f"rh_{code}J2": deg(35),
            f"rh_{code}J1": deg(35),
        }
    wanted |= {"rh_LFJ5": 0.0, "rh_LFJ4": 0.0, "rh_LFJ3": deg(60), "rh_LFJ2": deg(80), "rh_LFJ1": deg(80)}
    wanted |= {"rh_THJ5": deg(55), "rh_THJ4": deg(65), "rh_THJ3": 0.0, "rh_THJ2": 0.0, "rh_THJ1": deg(20)}
    for code in ("FF", "MF", "RF", "LF"):
        if model.jnt_stiffness[_jid(model, f"rh_{code}J1")] > 0:  # J2-first coupling: J1 rests on its stop
            wanted[f"rh_{code}J2"] += wanted[f"rh_{code}J1"]
            wanted[f"rh_{code}J1"] = 0.0
    for name, value in wanted.items():
        j = _jid(model, name)
        lo, hi = model.jnt_range[j]
        q[model.jnt_qposadr[j]] = np.clip(value, lo, hi)
    return q


def _distal_coupling(model: mujoco.MjModel) -> tuple[list[int], list[tuple[int, int]]]:
    """How the IK keeps each finger's J1 consistent with the hand's J0 = J1 + J2 drive.

    A J1 with a return spring (the real hand's J2-first coupling) rests extended on its
    stop below J0 = 90 deg, so the IK holds it there; a J1 without one shares the tendon
    torque with J2, so the IK keeps J1 = J2. Returns (J1 joints held still, (J1, J2) pairs).
    """
    sprung, pairs = [], []
    for code in ("FF", "MF", "RF", "LF"):
        j1, j2 = _jid(model, f"rh_{code}J1"), _jid(model, f"rh_{code}J2")
        if model.jnt_stiffness[j1] > 0:
            sprung.append(j1)
        else:
            pairs.append((j1, j2))
    return sprung, pairs


def _ik_model(model: mujoco.MjModel, headroom: float) -> mujoco.MjModel:
    """A copy of the model whose MCP/abduction limits are narrowed by `headroom` rad."""
    m = copy.copy(model)
    for code in ("FF", "MF", "RF", "LF"):
        for n in (3, 4):
            j = _jid(m, f"rh_{code}J{n}")
            _shrink(m, j, headroom)
    for name in ("rh_THJ4", "rh_THJ5"):
        _shrink(m, _jid(m, name), headroom)
    return m


def _shrink(m: mujoco.MjModel, j: int, headroom: float) -> None:
    lo, hi = m.jnt_range[j]
    margin = min(headroom, 0.25 * (hi - lo))
    m.jnt_range[j] = (lo + margin, hi - margin)


def _pad_normal_local(model: mujoco.MjModel, data: mujoco.MjData, site: int, distal_joint: int) -> np.ndarray:
    """In the tip site's frame, the direction the tip moves when the distal joint flexes (the pad normal)."""
    axis = data.xaxis[distal_joint]
    lever = data.site_xpos[site] - data.xanchor[distal_joint]
    normal = np.cross(axis, lever)
    normal /= np.linalg.norm(normal)
    return data.site_xmat[site].reshape(3, 3).T @ normal


#: Digit pairs kept apart in the IK (neighbours touch first when the fingers converge on a small cap).
NEIGHBOURS = (("first", "middle"), ("middle", "ring"), ("ring", "little"), ("thumb", "first"))


def _collision_limit(
    model: mujoco.MjModel, digit_joints: Mapping[str, Sequence[int]], cap_geom: int
) -> mink.CollisionAvoidanceLimit:
    """Keep neighbouring digits apart, and the fingers' links other than their tips off the cap."""
    links: dict[str, list[int]] = {}
    for finger, joints in digit_joints.items():
        bodies = {int(model.jnt_bodyid[j]) for j in joints}
        links[finger] = [g for b in sorted(bodies) for g in _digit_geoms(model, b)]
    pairs = [(links[a], links[b]) for a, b in NEIGHBOURS]
    for finger in ("first", "middle", "ring", "little"):  # the thumb may lean on the cap with any link
        distal = model.body(distal_body_name(finger)).id
        proximal = [g for g in links[finger] if model.geom_bodyid[g] != distal]
        pairs.append((proximal, [cap_geom]))
    return mink.CollisionAvoidanceLimit(
        model, pairs, minimum_distance_from_collisions=0.001, collision_detection_distance=0.01
    )


def _digit_geoms(model: mujoco.MjModel, body: int) -> list[int]:
    return [
        g
        for g in range(model.ngeom)
        if model.geom_bodyid[g] == body and (model.geom_contype[g] or model.geom_conaffinity[g])
    ]
