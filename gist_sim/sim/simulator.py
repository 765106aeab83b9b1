"""The persistent `mujoco.rollout` pool (`Simulator`) and the one-call `rollout`: batched open-loop
rollouts from the pre-grasp, measured and checked for stability."""

from __future__ import annotations

import os
from collections.abc import Sequence

import mujoco
import mujoco.rollout
import numpy as np

from gist_sim.errors import GistSimError, SimulatorLimitError
from gist_sim.glove import FINGERS
from gist_sim.policy import ControlSequence, check_timestep
from gist_sim.scene import MOUNT_BODY, TIMESTEP_S, CapContacts, Scene
from gist_sim.sim.result import RolloutResult, surface_slip_mm
from gist_sim.sim.stability import blow_up, diagnose_instability
from gist_sim.sim.state import FULLPHYSICS, StateLayout, pregrasp_state

#: How often the recorded states are checked for hand-cap penetration (seconds of simulation).
PROBE_EVERY_S = 0.1
#: Most rollout threads: each has its own MjData; 100,000 took minutes to start and ignored SIGTERM.
MAX_THREADS = 1024


def default_threads() -> int:
    """The number of cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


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
        if not 1 <= self.nthread <= MAX_THREADS:
            raise GistSimError(f"{self.nthread} rollout threads: give 1 to {MAX_THREADS}")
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

    def run_groups(
        self, controls: Sequence[ControlSequence], size: int, scenes: Sequence[Scene] | None = None
    ) -> list[list[RolloutResult] | GistSimError]:
        """`run` on consecutive groups of `size` sequences (a sweep cell and its ablations, or one
        rollout): the batch once, and where it raised, each group alone; a group that went unstable
        is its error instead of ending the batch (one unstable rollout ended a whole certification).
        A `SimulatorLimitError` (the batch cannot run as configured) is raised."""
        controls = list(controls)
        scenes = [self.scene] * len(controls) if scenes is None else list(scenes)
        starts = range(0, len(controls), size)
        try:
            results = list(self.run(controls, scenes))
            return [results[k : k + size] for k in starts]
        except SimulatorLimitError:  # the batch cannot run at all: no rollout's fault
            raise
        except GistSimError:
            groups: list[list[RolloutResult] | GistSimError] = []
            for k in starts:
                try:
                    groups.append(list(self.run(controls[k : k + size], scenes[k : k + size])))
                except SimulatorLimitError:
                    raise
                except GistSimError as error:
                    groups.append(error)
            return groups

    def run_each(
        self, controls: Sequence[ControlSequence], scenes: Sequence[Scene] | None = None
    ) -> list[RolloutResult | None]:
        """`run_groups` of single rollouts: each rollout that went unstable is None."""
        return [None if isinstance(g, GistSimError) else g[0] for g in self.run_groups(controls, 1, scenes)]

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
            self._check_same_structure(scene, k)
        ctrl = padded_controls(controls, self.scene.model.nu)
        initial = [self.initial_state(s) for s in scenes]
        state0 = np.stack([s for s, _ in initial])
        warm0 = np.stack([w for _, w in initial])
        models = [s.model for s in scenes]
        out, _ = self._pool.rollout(models, self._datas, state0, ctrl, initial_warmstart=warm0)
        return [np.vstack([state0[k], out[k, : c.nstep]]) for k, c in enumerate(controls)]

    def _check_same_structure(self, scene: Scene, index: int) -> None:
        """Refuse a scene whose model is not laid out as the simulator's: its MjData (one per
        thread, and the probe) are the simulator scene's, so another hand ran on the wrong sizes
        (the Menagerie hand's scenes on a project-hand simulator went unstable)."""
        own, other = self.scene.model, scene.model
        sizes = ("nq", "nv", "nu", "na", "nbody", "ngeom", "njnt", "nsensordata", "nmocap")
        differ = [f"{name} {getattr(other, name)} (not {getattr(own, name)})" for name in sizes
                  if getattr(other, name) != getattr(own, name)]  # fmt: skip
        if differ:  # not one rollout gone unstable: run_groups must let it through, not retry it
            raise SimulatorLimitError(
                f"scene {index} is another model ({', '.join(differ[:3])}) than the simulator's: "
                "a simulator runs perturbed copies of its own scene; open one per hand"
            )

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


def rotations(
    scene: Scene, controls: Sequence[ControlSequence], *, nthread: int | None = None
) -> list[float]:
    """The final cap angle (deg) of each control sequence from the pre-grasp, NaN where the rollout
    went unstable (`Simulator.run_each`): what an ablation reads, where NaN counts as carrying."""
    controls = list(controls)
    if not controls:
        return []
    with Simulator(scene, nthread=min(nthread or default_threads(), len(controls))) as simulator:
        results = simulator.run_each(controls)
    return [float("nan") if r is None else r.rotation_deg for r in results]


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
