"""Batched open-loop rollouts of control sequences in a cap scene, with `mujoco.rollout`.

Every rollout starts from the scene's pre-grasp (qpos, zero velocity, the squeeze targets),
taken with `mj_getState(mjSTATE_FULLPHYSICS)`, and runs one `ControlSequence`.
`Simulator` keeps one persistent thread pool and one `MjData` per thread, so the refiner can
simulate batch after batch without set-up cost; `rollout()` is the one-call form.

What a `RolloutResult` holds and how it is measured:

- the cap angle after every step (degrees, positive = unscrewing) and the full state;
- contacts at the end: the final state is replayed into an `MjData` (`mj_setState` +
  `mj_forward`), and `Scene.cap_contacts` says which distal links and other links touch;
- penetration: the deepest hand-cap contact over states probed every `probe_every_s`
  (default 0.1 s: `mj_kinematics` + `mj_collision` on the recorded state, about 25 us
  each, about 2% of the rollout) and at the end;
- slip: per digit (meaningful for those on the cap), how far its fingertip site moved *over
  the cap's surface* between the start and the end, measured in the cap's own rotating frame
  in cylindrical coordinates: sqrt((r dphi)^2 + dz^2) with r the cap radius, so a tip that
  turns with the cap has zero slip, and pressing into the rim (radial motion) is not counted;
- clipping: the ticks on which each group's target hit its control range (from the policy);
- MuJoCo warnings: `mujoco.rollout` clears the warning counters per rollout and stops a
  rollout at its first warning, filling the remaining states with the last one; a stopped
  clock, a reset (bad qacc) or a non-finite state is therefore detected from the states and
  raised as `GistSimError` (the failing rollout is re-run step by step to name the warning
  and its time). Warnings raised by the final `mj_forward` are reported in `warnings`;
- blow-ups MuJoCo does not warn about (e.g. a far too large timestep, where every step is
  finite but the cap spins -3000 deg): the recorded states must stay inside `BlowUpBounds`
  (joint speed, joint motion per step, limited joints within their range, the cap angle),
  else a one-line `GistSimError` names the quantity, the joint and the time. Healthy rollouts
  of the four caps stay far inside (at most 7.3 rad/s, 0.015 rad per step, 0.044 rad past a
  limit, 91 deg); the check is a few vectorised passes over the states.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import mujoco.rollout
import numpy as np

from gist_sim.errors import GistSimError
from gist_sim.glove import FINGERS
from gist_sim.policy import ControlSequence, check_timestep
from gist_sim.scene import MOUNT_BODY, TIMESTEP_S, CapContacts, Scene

FULLPHYSICS = mujoco.mjtState.mjSTATE_FULLPHYSICS
#: How often the recorded states are checked for hand-cap penetration (seconds of simulation).
PROBE_EVERY_S = 0.1


def default_threads() -> int:
    """The number of cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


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

    @classmethod
    def of(cls, model: mujoco.MjModel, cap_qpos: int, bounds: BlowUpBounds = BLOW_UP) -> BlowUpCheck:
        moving = (model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE) | (
            model.jnt_type == mujoco.mjtJoint.mjJNT_SLIDE
        )
        limited = np.flatnonzero(model.jnt_limited.astype(bool) & moving)
        low, high = model.jnt_range[limited].T.copy()
        return cls(model, cap_qpos, bounds, limited, model.jnt_qposadr[limited].copy(), low, high)

    def within(self, qpos: np.ndarray, qvel: np.ndarray) -> bool:
        """Whether one state is inside every bound but the per-step motion (False if non-finite)."""
        bounds = self.bounds
        ranged = qpos[self.limited_qpos]
        return bool(
            np.abs(qvel).max() <= bounds.speed
            and np.maximum(ranged - self.high, self.low - ranged).max() <= bounds.overshoot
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


def pregrasp_state(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """The pre-grasp every rollout starts from: (FULLPHYSICS state, qacc warm start).

    `mujoco.rollout` sets exactly these before its first step; `gist_sim.env` does the same.
    """
    data = mujoco.MjData(scene.model)
    scene.reset(data)
    state = np.empty(mujoco.mj_stateSize(scene.model, FULLPHYSICS))
    mujoco.mj_getState(scene.model, data, state, FULLPHYSICS)
    return state, data.qacc_warmstart.copy()


@dataclass(frozen=True)
class RolloutResult:
    """What one rollout did. Arrays have one row per state: the initial one, then every step."""

    states: np.ndarray  # (nstep + 1, nstate) mjSTATE_FULLPHYSICS
    cap_angle_deg: np.ndarray  # (nstep + 1,)
    contacts: CapContacts  # at the end
    slip_mm: dict[str, float]  # per digit, start to end, over the cap surface
    max_penetration_mm: float  # deepest hand-cap contact over the probed states and the end
    clipped: dict[str, dict[str, int]]  # ticks with a clipped target, per digit and group
    warnings: dict[str, int]  # MuJoCo warnings raised by the final forward pass
    timestep: float
    layout: StateLayout

    @property
    def rotation_deg(self) -> float:
        """The final cap angle in degrees (positive = unscrewing)."""
        return float(self.cap_angle_deg[-1])

    @property
    def steps(self) -> int:
        return int(len(self.states) - 1)

    @property
    def sim_time_s(self) -> float:
        return self.steps * self.timestep

    @property
    def time_s(self) -> np.ndarray:
        return self.states[:, self.layout.time] - self.states[0, self.layout.time]

    @property
    def qpos(self) -> np.ndarray:
        """(nstep + 1, nq) joint positions."""
        return self.states[:, self.layout.qpos]

    @property
    def holding(self) -> tuple[str, ...]:
        """Digits whose distal link touches the cap at the end."""
        return self.contacts.touching

    def summary(self) -> dict:
        """A JSON-ready digest: rotation, contacts, slip, penetration, clipping, warnings."""
        c = self.contacts
        return {
            "rotation_deg": self.rotation_deg,
            "sim_time_s": self.sim_time_s,
            "steps": self.steps,
            "contacts": {
                "tips": list(c.touching),
                "other_links": {f: list(links) for f, links in c.other_links.items() if links},
                "palm_or_wrist": list(c.palm_or_wrist),
                "final_penetration_mm": c.max_penetration_mm,
            },
            "slip_mm": self.slip_mm,
            "max_penetration_mm": self.max_penetration_mm,
            "clipped_ticks": self.clipped,
            "warnings": self.warnings,
        }


class Simulator:
    """A persistent `mujoco.rollout` pool for one scene (or perturbed copies of it).

    Use as a context manager (`with Simulator(scene, nthread=2) as sim: sim.run(controls)`)
    or call `close()`; rollouts of a batch run on `nthread` threads, one `MjData` each.
    """

    def __init__(
        self, scene: Scene, nthread: int | None = None, probe_every_s: float = PROBE_EVERY_S
    ) -> None:
        self.scene = scene
        self.probe_every_s = probe_every_s
        self.nthread = nthread or default_threads()
        # nthread 0 runs the rollouts on the calling thread: no hand-off for a single thread.
        self._pool = mujoco.rollout.Rollout(nthread=0 if self.nthread == 1 else self.nthread)
        self._datas = [mujoco.MjData(scene.model) for _ in range(self.nthread)]
        self._probe = mujoco.MjData(scene.model)
        self._initial: dict[int, tuple[Scene, np.ndarray, np.ndarray]] = {}

    def __enter__(self) -> Simulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._pool.close()

    def initial_state(self, scene: Scene) -> tuple[np.ndarray, np.ndarray]:
        """The pre-grasp as (FULLPHYSICS state, qacc warm start) for `scene` (cached per scene)."""
        key = id(scene)
        if key not in self._initial:
            # The scene is kept with its state so that its id cannot be reused by another scene.
            self._initial[key] = (scene, *pregrasp_state(scene))
        _, state, warmstart = self._initial[key]
        return state, warmstart

    def run(
        self, controls: Sequence[ControlSequence], scenes: Sequence[Scene] | None = None
    ) -> list[RolloutResult]:
        """Simulate every control sequence; `scenes[k]` (default: this scene) runs `controls[k]`.

        Sequences of different lengths are padded with their last targets; each result ends
        at its own length. Raises `GistSimError` if any rollout goes unstable.
        """
        controls = list(controls)
        scenes = [self.scene] * len(controls) if scenes is None else list(scenes)
        trajectories = self.states(controls, scenes)
        return [
            self._result(scenes[k], controls[k], trajectories[k], self.initial_state(scenes[k])[1], k)
            for k in range(len(controls))
        ]

    def states(
        self, controls: Sequence[ControlSequence], scenes: Sequence[Scene] | None = None
    ) -> list[np.ndarray]:
        """The bare batched rollout: per sequence its (nstep + 1, nstate) states, initial first.

        No measurements and no stability check: `run` adds those.
        """
        controls = list(controls)
        if not controls:
            return []
        scenes = [self.scene] * len(controls) if scenes is None else list(scenes)
        if len(scenes) != len(controls):
            raise GistSimError(f"{len(scenes)} scenes for {len(controls)} control sequences: give one each")
        for k, scene in enumerate(scenes):
            check_timestep(scene.model.opt.timestep, f"scene {k}: the model's opt.timestep")
        ctrl = padded_controls(controls, self.scene.model.nu)
        initial = [self.initial_state(s) for s in scenes]
        state0 = np.stack([s for s, _ in initial])
        warm0 = np.stack([w for _, w in initial])
        models = [s.model for s in scenes]
        out, _ = self._pool.rollout(models, self._datas, state0, ctrl, initial_warmstart=warm0)
        return [np.vstack([state0[k], out[k, : c.nstep]]) for k, c in enumerate(controls)]

    def _result(
        self, scene: Scene, control: ControlSequence, states: np.ndarray, warm0: np.ndarray, index: int
    ) -> RolloutResult:
        model, data = scene.model, self._probe
        layout = StateLayout.of(model)
        self._check_stable(scene, control, states, warm0, layout, index)
        hand_geoms = model.body_rootid[model.geom_bodyid] == model.body(MOUNT_BODY).id
        stride = max(1, int(round(self.probe_every_s / model.opt.timestep)))
        penetration = max(self._penetration_mm(scene, hand_geoms, s) for s in states[::stride])
        start_tips = self._tips_in_cap_frame(scene, states[0])
        end_tips = self._tips_in_cap_frame(scene, states[-1])
        contacts = self._contacts_at(scene, states[-1])
        warnings = {mujoco.mjtWarning(i).name: int(w.number) for i, w in enumerate(data.warning) if w.number}
        return RolloutResult(
            states=states,
            cap_angle_deg=np.degrees(states[:, layout.qpos][:, scene.cap_qpos_index]),
            contacts=contacts,
            slip_mm={f: surface_slip_mm(start_tips[f], end_tips[f], scene.cap.radius_m) for f in FINGERS},
            max_penetration_mm=max(penetration, contacts.max_penetration_mm),
            clipped=control.clipping_report(),
            warnings=warnings,
            timestep=float(model.opt.timestep),
            layout=layout,
        )

    def _set(self, scene: Scene, state: np.ndarray) -> mujoco.MjData:
        data = self._probe
        mujoco.mj_resetData(scene.model, data)
        mujoco.mj_setState(scene.model, data, state, FULLPHYSICS)
        return data

    def _contacts_at(self, scene: Scene, state: np.ndarray) -> CapContacts:
        """Hand-cap contacts of a recorded state after a full forward pass (warnings counted)."""
        data = self._set(scene, state)
        mujoco.mj_forward(scene.model, data)
        return scene.cap_contacts(data)

    def _penetration_mm(self, scene: Scene, hand_geoms: np.ndarray, state: np.ndarray) -> float:
        """Deepest hand-cap contact of a recorded state, from kinematics and collision only."""
        model, data = scene.model, self._probe
        mujoco.mj_setState(model, data, state, FULLPHYSICS)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        if data.ncon == 0:
            return 0.0
        geoms = data.contact.geom
        on_cap = model.geom_bodyid[geoms] == scene.cap_body_id
        on_hand = hand_geoms[geoms]
        pairs = (on_cap[:, 0] & on_hand[:, 1]) | (on_cap[:, 1] & on_hand[:, 0])
        return float(max(0.0, -1000.0 * data.contact.dist[pairs].min())) if pairs.any() else 0.0

    def _tips_in_cap_frame(self, scene: Scene, state: np.ndarray) -> dict[str, np.ndarray]:
        data = self._set(scene, state)
        mujoco.mj_kinematics(scene.model, data)
        centre = data.xpos[scene.cap_body_id]
        rotation = data.xmat[scene.cap_body_id].reshape(3, 3)
        return {f: rotation.T @ (data.site_xpos[scene.tip_sites[f]] - centre) for f in FINGERS}

    def _check_stable(
        self, scene: Scene, control: ControlSequence, states: np.ndarray, warm0: np.ndarray,
        layout: StateLayout, index: int,
    ) -> None:  # fmt: skip
        """Raise `GistSimError` if the rollout stopped early, was reset, went non-finite or blew up."""
        dt = scene.model.opt.timestep
        times = states[:, layout.time]
        expected = times[0] + dt * np.arange(len(states))
        finite = np.all(np.isfinite(states))
        if not finite or not np.allclose(times, expected, rtol=0.0, atol=0.25 * dt):
            raise GistSimError(diagnose_instability(scene, control.ctrl, states[0], warm0, index))
        blown = blow_up(scene.model, states, layout, scene.cap_qpos_index)
        if blown is not None:
            raise GistSimError(
                f"rollout {index} {blown}, with no MuJoCo warning; the simulation is not trustworthy: "
                f"check the model's timestep ({dt:g} s; the scenes use {TIMESTEP_S:g}) and its actuator "
                "gains, or use smaller step magnitudes"
            )


def padded_controls(controls: Sequence[ControlSequence], nu: int) -> np.ndarray:
    """(sequence, step, nu) targets, each sequence padded to the longest by holding its last targets."""
    for k, c in enumerate(controls):
        if c.ctrl.ndim != 2 or c.ctrl.shape[1] != nu or c.nstep < 1:
            raise GistSimError(f"control sequence {k} has shape {c.ctrl.shape}, expected (nstep >= 1, {nu})")
    nstep = max(c.nstep for c in controls)
    ctrl = np.empty((len(controls), nstep, nu))
    for k, c in enumerate(controls):
        ctrl[k, : c.nstep] = c.ctrl
        ctrl[k, c.nstep :] = c.ctrl[-1]
    return ctrl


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


def surface_slip_mm(start: np.ndarray, end: np.ndarray, radius_m: float) -> float:
    """Slip over a cylinder's surface between two points in its frame (axis z), in mm.

    sqrt((r dphi)^2 + dz^2): arc length at radius r plus axial travel; radial motion ignored.
    """
    dphi = np.arctan2(end[1], end[0]) - np.arctan2(start[1], start[0])
    dphi = (dphi + np.pi) % (2.0 * np.pi) - np.pi
    return float(1000.0 * np.hypot(radius_m * dphi, end[2] - start[2]))


def rollout(
    scene: Scene, controls: ControlSequence | Sequence[ControlSequence], *, nthread: int | None = None
) -> RolloutResult | list[RolloutResult]:
    """Simulate one control sequence (-> one result) or many (-> a list), from the pre-grasp.

    A one-off pool; hold a `Simulator` to run many batches.
    """
    single = isinstance(controls, ControlSequence)
    batch = [controls] if single else list(controls)
    threads = 1 if single else min(nthread or default_threads(), max(1, len(batch)))
    with Simulator(scene, nthread=threads) as simulator:
        results = simulator.run(batch)
    return results[0] if single else results
