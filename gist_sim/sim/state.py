"""The state a rollout starts from and where its parts sit in a `mjSTATE_FULLPHYSICS` vector."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from gist_sim.scene import Scene

FULLPHYSICS = mujoco.mjtState.mjSTATE_FULLPHYSICS


@dataclass(frozen=True)
class StateLayout:
    """Where time, qpos and qvel sit in a `mjSTATE_FULLPHYSICS` vector of a model."""

    size: int
    time: int
    qpos: slice
    qvel: slice

    @classmethod
    def of(cls, model: mujoco.MjModel) -> StateLayout:
        t = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_TIME)
        return cls(
            size=mujoco.mj_stateSize(model, FULLPHYSICS),
            time=0,
            qpos=slice(t, t + model.nq),
            qvel=slice(t + model.nq, t + model.nq + model.nv),
        )


def pregrasp_state(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """The pre-grasp every rollout starts from: (FULLPHYSICS state, qacc warm start).

    `mujoco.rollout` sets exactly these before its first step; `gist_sim.env` does the same.
    """
    data = mujoco.MjData(scene.model)
    scene.reset(data)
    state = np.empty(mujoco.mj_stateSize(scene.model, FULLPHYSICS))
    mujoco.mj_getState(scene.model, data, state, FULLPHYSICS)
    return state, data.qacc_warmstart.copy()
