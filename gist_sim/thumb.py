"""Why the thumb leaves the cap: its contact over the twist, where its gist moves its tip, and
what holds it on.

Issue 10 asks the thumb to hold the cap through the twist, or for the measured reason it cannot.
Three measurements on a cap's committed policy, all through the cap environment's gist agent
(which executes exactly the replay, `gist_sim.env.GistAgent`):

- `contact_course`: per tick, whether the thumb's distal link touches the cap, its surface gap
  (`mj_geomDistance`, mm; negative = penetration), its normal force on the cap (N) and the cap
  angle; summarised as the tick the thumb leaves the cap for good and the angle then.
- `commanded_travel`: where the thumb's executed travel (each group's net degrees over the
  gist) would move its tip with no cap in the way: forward kinematics from the pre-grasp with
  the thumb joints moved by their groups' travel, split into the cap's radial (+ = away from the
  axis, lifting off), tangential (+ = the unscrewing direction at the tip) and axial (+ = up) mm.
- `interventions`: the same episode with the thumb's groups held or reversed one at a time, and
  with the thumb's targets pushed further into the cap (a deeper squeeze): final angle, ticks
  with the thumb on the cap, the digits holding at the end.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from gist_sim.env import GistAgent, cap_environment
from gist_sim.env.task import CapEnvironment
from gist_sim.errors import GistSimError
from gist_sim.files import write_atomically
from gist_sim.glove import FINGERS
from gist_sim.grasp import GraspParams, distal_body_name, tip_site_name
from gist_sim.policy import GROUPS, GroupMap
from gist_sim.replay import choose_magnitudes
from gist_sim.scene import CAP_GEOM, CAP_JOINT, Scene
from gist_sim.scene import load as load_scene

THUMB = FINGERS.index("thumb")
#: Extra thumb squeeze tried by `interventions`, mm further into the cap than the pre-grasp's.
SQUEEZES_MM = (3.0, 6.0, 12.0)
#: Thumb placements tried by `interventions`: deg along the rim from the record's `thumb_offset_deg`.
PLACEMENTS_DEG = (-15.0, 15.0)


@dataclass(frozen=True)
class ContactCourse:
    """The thumb against the cap, tick by tick (index 0: the pre-grasp, before the first tick)."""

    on_cap: np.ndarray  # (ntick + 1,) bool
    gap_mm: np.ndarray  # (ntick + 1,) surface gap of the thumb's distal link to the cap shell
    force_n: np.ndarray  # (ntick + 1,) normal force of the thumb's distal link on the cap
    cap_deg: np.ndarray  # (ntick + 1,)
    tick_s: float

    @property
    def leaves_at(self) -> int | None:
        """The first tick after which the thumb never touches the cap again (None: it stays on)."""
        on = np.flatnonzero(self.on_cap)
        if len(on) == 0:
            return 0
        last = int(on[-1])
        return None if last == len(self.on_cap) - 1 else last + 1

    def summary(self) -> dict[str, object]:
        leaves = self.leaves_at
        return {
            "ticks_on_cap": int(self.on_cap[1:].sum()),
            "ticks": len(self.on_cap) - 1,
            "leaves_at_tick": leaves,
            "leaves_at_s": None if leaves is None else round(leaves * self.tick_s, 3),
            "cap_deg_when_it_leaves": None if leaves is None else round(float(self.cap_deg[leaves]), 2),
            "gap_at_end_mm": round(float(self.gap_mm[-1]), 2),
            "max_gap_mm": round(float(self.gap_mm.max()), 2),
            "force_at_start_n": round(float(self.force_n[0]), 3),
            "final_cap_deg": round(float(self.cap_deg[-1]), 2),
        }


@dataclass(frozen=True)
class ThumbGeometry:
    """Indices of the thumb and cap in one scene's model."""

    distal_geoms: np.ndarray
    cap_geom: int
    cap_body: int
    cap_joint: int
    tip_site: int
    group_dofs: tuple[tuple[int, ...], ...]  # per group: the dof of each of its actuators' joints
    group_actuators: tuple[tuple[int, ...], ...]

    @classmethod
    def of(cls, scene: Scene) -> ThumbGeometry:
        model = scene.model
        groups = scene.finger_groups["thumb"]
        actuators = tuple(tuple(int(a) for a in getattr(groups, g)) for g in GROUPS)
        for a in (a for ids in actuators for a in ids):
            if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
                raise GistSimError(f"thumb actuator {model.actuator(a).name} does not drive a joint")
        dofs = tuple(
            tuple(int(model.jnt_dofadr[model.actuator_trnid[a, 0]]) for a in ids) for ids in actuators
        )
        return cls(
            distal_geoms=np.flatnonzero(model.geom_bodyid == model.body(distal_body_name("thumb")).id),
            cap_geom=model.geom(CAP_GEOM).id,
            cap_body=scene.cap_body_id,
            cap_joint=model.joint(CAP_JOINT).id,
            tip_site=model.site(tip_site_name("thumb")).id,
            group_dofs=dofs,
            group_actuators=actuators,
        )

    def gap_mm(self, model: mujoco.MjModel, data: mujoco.MjData) -> float:
        """Surface gap of the thumb's distal link to the cap shell (capped at 50 mm)."""
        return 1000.0 * min(
            mujoco.mj_geomDistance(model, data, int(g), self.cap_geom, 0.05, None) for g in self.distal_geoms
        )

    def force_n(self, model: mujoco.MjModel, data: mujoco.MjData) -> float:
        """Summed normal force of the thumb's distal link's contacts with the cap body."""
        total, wrench = 0.0, np.zeros(6)
        for i in range(data.ncon):
            a, b = data.contact.geom[i]
            pair = {int(model.geom_bodyid[a]), int(model.geom_bodyid[b])}
            if self.cap_body in pair and (a in self.distal_geoms or b in self.distal_geoms):
                mujoco.mj_contactForce(model, data, i, wrench)
                total += wrench[0]
        return total

    def cylinder_frame(self, data: mujoco.MjData, point: np.ndarray) -> np.ndarray:
        """(3, 3) rows: radial (from the cap axis through `point`), tangential (unscrewing), axial."""
        axis = data.xaxis[self.cap_joint] / np.linalg.norm(data.xaxis[self.cap_joint])
        offset = point - data.xanchor[self.cap_joint]
        radial = offset - (offset @ axis) * axis
        radial /= np.linalg.norm(radial)
        return np.array([radial, np.cross(axis, radial), axis])


def contact_course(env: CapEnvironment, agent: GistAgent) -> ContactCourse:
    """Run `agent` through `env` (which must not end early) and record the thumb against the cap."""
    geometry = ThumbGeometry.of(env.scene)
    model, data = env.physics.model, env.physics.data
    rows = []
    timestep = env.reset()
    while True:
        rows.append((
            timestep.observation["touching"][THUMB] > 0,
            geometry.gap_mm(model, data),
            geometry.force_n(model, data),
            timestep.observation["cap_angle_deg"][0],
        ))  # fmt: skip
        if timestep.last():
            break
        timestep = env.step(agent.step(timestep))
    on, gap, force, angle = (np.array(column) for column in zip(*rows, strict=True))
    return ContactCourse(on.astype(bool), gap, force, angle, agent.timing.tick_s)


def commanded_travel(scene: Scene, agent: GistAgent) -> dict[str, dict[str, float]]:
    """Where the thumb's executed targets would carry its tip with no cap in the way, per group
    alone and all three together: each group's steps integrated as the policy does (clipped to
    the control ranges), its joints moved from the pre-grasp by that change of target (within
    their ranges), forward kinematics; mm in the cap's cylinder frame at the tip's start."""
    geometry = ThumbGeometry.of(scene)
    model = scene.model
    data = mujoco.MjData(model)
    scene.reset(data)
    start = data.site_xpos[geometry.tip_site].copy()
    frame = geometry.cylinder_frame(data, start)
    stepper = GroupMap.of(scene.finger_groups, model.actuator_ctrlrange)
    out: dict[str, dict[str, float]] = {}
    for name, groups in [*((g, [j]) for j, g in enumerate(GROUPS)), ("all", list(range(len(GROUPS))))]:
        steps = np.zeros_like(agent.steps_deg)
        steps[:, THUMB, groups] = agent.steps_deg[:, THUMB, groups]
        targets, clipped = scene.pregrasp_ctrl.astype(float), np.zeros((len(FINGERS), len(GROUPS)), int)
        for tick in np.deg2rad(steps):
            stepper.step(targets, tick, clipped)
        qpos = scene.pregrasp_qpos.copy()
        for j in groups:
            for actuator, dof in zip(geometry.group_actuators[j], geometry.group_dofs[j], strict=True):
                joint = model.dof_jntid[dof]
                moved = qpos[model.jnt_qposadr[joint]] + targets[actuator] - scene.pregrasp_ctrl[actuator]
                qpos[model.jnt_qposadr[joint]] = np.clip(moved, *model.jnt_range[joint])
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        radial, tangential, axial = 1000.0 * frame @ (data.site_xpos[geometry.tip_site] - start)
        out[name] = {"radial_mm": round(float(radial), 2), "tangential_mm": round(float(tangential), 2),
                     "axial_mm": round(float(axial), 2)}  # fmt: skip
        if len(groups) == 1:  # a group's actuators move together: their mean change is its step sum
            ids = list(geometry.group_actuators[groups[0]])
            change = np.degrees(targets[ids] - scene.pregrasp_ctrl[ids]).mean()
            out[name]["target_change_deg"] = round(float(change), 2)
    return out


def squeezed(scene: Scene, extra_mm: float) -> Scene:
    """`scene` with the thumb's pre-grasp targets `extra_mm` further toward the cap axis (a
    least-squares step of the thumb's joints on its tip Jacobian, as the pre-grasp's squeeze)."""
    geometry = ThumbGeometry.of(scene)
    model = scene.model
    data = mujoco.MjData(model)
    scene.reset(data)
    tip = data.site_xpos[geometry.tip_site].copy()
    radial = geometry.cylinder_frame(data, tip)[0]
    jacp = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jacp, None, geometry.tip_site)
    actuators = [a for ids in geometry.group_actuators for a in ids]
    dofs = [d for ids in geometry.group_dofs for d in ids]
    dq, *_ = np.linalg.lstsq(jacp[:, dofs], -radial * extra_mm / 1000.0, rcond=None)
    ctrl = scene.pregrasp_ctrl.astype(float).copy()
    ctrl[actuators] += dq
    low, high = model.actuator_ctrlrange[actuators].T
    ctrl[actuators] = np.clip(ctrl[actuators], low, high)
    return dataclasses.replace(scene, pregrasp_ctrl=ctrl)


def interventions(
    cap: int,
    squeezes_mm: Sequence[float] = SQUEEZES_MM,
    placements_deg: Sequence[float] = PLACEMENTS_DEG,
) -> list[dict[str, object]]:
    """The committed policy of table cap `cap` as executed, with each thumb group held or
    reversed, the whole thumb held, deeper thumb squeezes and the thumb placed elsewhere on the
    rim: what the thumb does to the twist and how long it stays on the cap."""
    base = GistAgent.for_cap(cap)
    variants: list[tuple[str, np.ndarray]] = [("as executed", base.steps_deg)]
    held = base.steps_deg.copy()
    held[:, THUMB, :] = 0.0
    variants.append(("thumb held", held))
    for columns, label in (*(([j], group) for j, group in enumerate(GROUPS)), ([1, 2], "v3 and v4")):
        for verb, factor in (("held", 0.0), ("reversed", -1.0)):
            steps = base.steps_deg.copy()
            steps[:, THUMB, columns] *= factor
            variants.append((f"thumb {label} {verb}", steps))
    env = cap_environment(cap, end_at_target=False, time_limit_s=base.duration_s)
    scenes = {name: env.scene for name, _ in variants}
    for mm in squeezes_mm:
        name = f"thumb squeeze +{mm:g} mm"
        variants.append((name, base.steps_deg))
        scenes[name] = squeezed(env.scene, mm)
    grasp = choose_magnitudes(cap).grasp or GraspParams()
    for offset in placements_deg:
        name = f"thumb placed {offset:+g} deg along the rim"
        variants.append((name, base.steps_deg))
        moved = dataclasses.replace(grasp, thumb_offset_deg=grasp.thumb_offset_deg + offset)
        scenes[name] = load_scene(cap, grasp_params=moved)
    rows = []
    for name, steps in variants:
        run_env = env if scenes[name] is env.scene else cap_environment(
            cap, scene=scenes[name], end_at_target=False, time_limit_s=base.duration_s
        )  # fmt: skip
        course = contact_course(run_env, GistAgent(steps, base.timing))
        summary = course.summary()
        rows.append({
            "variant": name,
            "final_cap_deg": summary["final_cap_deg"],
            "thumb_ticks_on_cap": summary["ticks_on_cap"],
            "thumb_leaves_at_tick": summary["leaves_at_tick"],
            "holding_at_end": run_env.info()["holding"],
            "outcome": run_env.outcome,
        })  # fmt: skip
    return rows


def plot_contact_courses(courses: Mapping[int, ContactCourse], path: str | Path) -> Path:
    """One panel per cap: the thumb's surface gap to the cap (mm, left axis; shaded while its distal
    link touches it) and the cap angle (deg, right axis) over the episode, the lift-off marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(courses), figsize=(3.6 * len(courses), 3.2), squeeze=False)
    for ax, (cap, course) in zip(axes.flat, courses.items(), strict=True):
        time_s = np.arange(len(course.gap_mm)) * course.tick_s
        ax.fill_between(time_s, 0, 1, where=course.on_cap, transform=ax.get_xaxis_transform(),
                        color="#2ca02c", alpha=0.2, step="post", label="thumb on the cap")  # fmt: skip
        ax.plot(time_s, course.gap_mm, color="#1f77b4", label="thumb gap (mm)")
        leaves = "stays on"
        if course.leaves_at is not None:
            ax.axvline(course.leaves_at * course.tick_s, color="#1f77b4", linestyle=":")
            leaves = f"off at {course.leaves_at * course.tick_s:.2f} s"
        angle = ax.twinx()
        angle.plot(time_s, course.cap_deg, color="#d62728", label="cap angle (deg)")
        angle.axhline(90.0, color="#d62728", linestyle="--", linewidth=0.8)
        angle.set_ylim(-10.0, 110.0)
        ax.set_ylim(-2.0, max(10.0, float(np.nanmax(course.gap_mm)) * 1.05))
        ax.set_title(f"cap {cap}: thumb {leaves}", fontsize=10)
        ax.set_xlabel("time (s)")
        if cap == next(iter(courses)):
            ax.set_ylabel("thumb-cap surface gap (mm)")
            handles = ax.get_legend_handles_labels()[0] + angle.get_legend_handles_labels()[0]
            ax.legend(handles=handles, loc="center right", fontsize=7)
        if cap == list(courses)[-1]:
            angle.set_ylabel("cap angle (deg)")
    fig.tight_layout()
    path = write_atomically(path, lambda temporary: fig.savefig(temporary, dpi=110, format="png"))
    plt.close(fig)
    return path
