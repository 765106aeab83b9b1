"""Whether a rollout stayed trustworthy: blow-ups MuJoCo does not warn about (`BlowUpBounds`,
`BlowUpCheck`), and the step-by-step re-run that names the MuJoCo warning of one that did."""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from gist_sim.scene import Scene
from gist_sim.sim.state import FULLPHYSICS, StateLayout


@dataclass(frozen=True)
class BlowUpBounds:
    """Where a rollout is taken to have blown up; generous so that no real motion trips them."""

    speed: float = 500.0  # |qvel| of any joint, rad/s (or m/s)
    step: float = 1.0  # change of any qpos in one step, rad (or m)
    overshoot: float = 1.0  # how far a limited hinge or slide may go past its range, rad (or m)
    cap_deg: float = 3600.0  # |cap angle|: ten turns


BLOW_UP = BlowUpBounds()


@dataclass(frozen=True)
class BlowUpCheck:
    """`blow_up` for one model, its joint tables read once: the environment checks every tick."""

    model: mujoco.MjModel
    cap_qpos: int
    bounds: BlowUpBounds
    limited: np.ndarray  # limited hinge and slide joints
    limited_qpos: np.ndarray  # their qpos addresses
    low: np.ndarray
    high: np.ndarray
    qpos_low: np.ndarray  # (nq,) `low` and `high` spread over every qpos, -inf / +inf where unlimited,
    qpos_high: np.ndarray  # so that `within` compares without a gather (it runs every tick)

    @classmethod
    def of(cls, model: mujoco.MjModel, cap_qpos: int, bounds: BlowUpBounds = BLOW_UP) -> BlowUpCheck:
        moving = (model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE) | (
            model.jnt_type == mujoco.mjtJoint.mjJNT_SLIDE
        )
        limited = np.flatnonzero(model.jnt_limited.astype(bool) & moving)
        low, high = model.jnt_range[limited].T.copy()
        qpos_low, qpos_high = np.full(model.nq, -np.inf), np.full(model.nq, np.inf)
        qpos_low[model.jnt_qposadr[limited]], qpos_high[model.jnt_qposadr[limited]] = low, high
        return cls(
            model,
            cap_qpos,
            bounds,
            limited,
            model.jnt_qposadr[limited].copy(),
            low,
            high,
            qpos_low,
            qpos_high,
        )

    def within(self, qpos: np.ndarray, qvel: np.ndarray) -> bool:
        """Whether one state is inside every bound but the per-step motion (False if non-finite; an
        infinite qpos on an unlimited coordinate also gives numpy's invalid-value warning)."""
        bounds = self.bounds
        return bool(
            # the 2-norm bounds every |qvel| from above: one cheap C call decides the usual case
            (mujoco.mju_norm(qvel) <= bounds.speed or np.abs(qvel).max() <= bounds.speed)
            and np.maximum(qpos - self.qpos_high, self.qpos_low - qpos).max() <= bounds.overshoot
            and abs(math.degrees(qpos[self.cap_qpos])) <= bounds.cap_deg
        )

    def __call__(self, states: np.ndarray, layout: StateLayout) -> str | None:
        """What blew up first in finite `states` (rows) and when (None if nothing did)."""
        model, bounds, limited = self.model, self.bounds, self.limited
        qpos, qvel = states[:, layout.qpos], states[:, layout.qvel]
        ranged = qpos[:, self.limited_qpos]
        moved = np.abs(np.diff(qpos, axis=0)) if len(qpos) > 1 else qpos[:0]  # one state: no step

        def joint(index: int) -> str:
            return f"joint {model.joint(index).name or index}"

        checks = [  # (per state and coordinate: how far out, first state, bound, what, unit, column name)
            (np.abs(qvel), 0, bounds.speed, "speed", "/s", lambda col: joint(model.dof_jntid[col])),
            (moved, 1, bounds.step, "motion in one step", "",
             lambda col: joint(_joint_of_qpos(model, col))),
            (np.maximum(ranged - self.high, self.low - ranged), 0, bounds.overshoot,
             "overshoot of its range", "", lambda col: joint(limited[col])),
            (np.abs(np.degrees(qpos[:, [self.cap_qpos]])), 0, bounds.cap_deg, "angle", " deg",
             lambda col: "the cap"),
        ]  # fmt: skip
        first: tuple[int, str] | None = None
        for values, offset, bound, what, unit, name in checks:
            if values.size == 0 or values.max() <= bound:  # the usual case: one pass, no search
                continue
            rows, cols = np.nonzero(values > bound)
            row, col = int(rows[0]), int(cols[0])
            if first is None or row + offset < first[0]:
                first = (
                    row + offset,
                    f"{name(col)} {what} {values[row, col]:.4g}{unit} (bound {bound:g}{unit})",
                )
        if first is None:
            return None
        row, what = first
        t = states[row, layout.time] - states[0, layout.time]
        return f"blew up at t = {t:.3f} s (step {row}): {what}"


def blow_up(model: mujoco.MjModel, states: np.ndarray, layout: StateLayout, cap_qpos: int,
            bounds: BlowUpBounds = BLOW_UP) -> str | None:  # fmt: skip
    """What blew up first in a rollout's finite states and when (None if nothing did)."""
    return BlowUpCheck.of(model, cap_qpos, bounds)(states, layout)


def _joint_of_qpos(model: mujoco.MjModel, index: int) -> int:
    """The joint whose qpos block holds coordinate `index`."""
    return int(np.searchsorted(model.jnt_qposadr, index, side="right") - 1)


def diagnose_instability(
    scene: Scene, ctrl: np.ndarray, state0: np.ndarray, warm0: np.ndarray, index: int
) -> str:
    """Re-run a failed rollout step by step; say which MuJoCo warning fired first and when."""
    model = scene.model
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, state0, FULLPHYSICS)
    data.qacc_warmstart[:] = warm0
    t0 = data.time
    for step in range(len(ctrl)):
        data.ctrl[:] = ctrl[step]
        mujoco.mj_step(model, data)
        fired = [mujoco.mjtWarning(i).name for i, w in enumerate(data.warning) if w.number]
        if fired or not np.all(np.isfinite(data.qacc)):
            what = ", ".join(fired) or "non-finite accelerations"
            t = (step + 1) * model.opt.timestep
            return (
                f"rollout {index} went unstable at t = {t:.3f} s (step {step + 1}, "
                f"MuJoCo {what}); the targets moved too fast or too far: use smaller step magnitudes "
                f"or a smaller squeeze"
            )
    return (
        f"rollout {index} went unstable after t = {data.time - t0:.3f} s in the batch but not when re-run "
        "alone: report this as a bug"
    )
