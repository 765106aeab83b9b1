"""The compiled cap scene (`Scene`): model, data and the pre-grasp every rollout starts from;
`build` compiles a cap's spec and solves its pre-grasp, `load` does that for a table cap or any
size; `CapContacts` says which hand links touch the cap."""

from __future__ import annotations

import dataclasses
import functools
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from gist_sim.errors import GistSimError
from gist_sim.glove import FINGERS
from gist_sim.grasp import (
    GRASP_FINGERS,
    HAND_PREFIX,
    CapGeometry,
    GraspParams,
    PregraspResult,
    distal_body_name,
    solve_pregrasp,
    tip_site_name,
)
from gist_sim.scene.caps import CAP_BODY, CAP_GEOM, CAP_JOINT, CapSpec, SceneVariation, cap_spec
from gist_sim.scene.compose import compose_spec, quiet_hand_attach, resolve_hand_xml
from gist_sim.scene.groups import FingerGroups, element_id, finger_groups


@dataclass(frozen=True)
class CapContacts:
    """Which hand links touch the cap: per digit, its distal link and any other of its links."""

    distal: dict[str, bool]  # finger -> its distal link touches the cap
    other_links: dict[str, tuple[str, ...]]  # finger -> names of its other bodies touching the cap
    palm_or_wrist: tuple[str, ...]  # other hand bodies (palm, wrist, ...) touching the cap
    max_penetration_mm: float  # deepest hand-cap contact, >= 0

    @property
    def touching(self) -> tuple[str, ...]:
        """Digits whose distal link touches the cap."""
        return tuple(f for f, on in self.distal.items() if on)


@dataclass
class Scene:
    """A compiled cap scene with its pre-grasp; `reset()` returns to it."""

    model: mujoco.MjModel
    data: mujoco.MjData
    cap: CapSpec
    pregrasp_qpos: np.ndarray
    pregrasp_ctrl: np.ndarray
    tip_sites: dict[str, int]
    finger_groups: dict[str, FingerGroups]
    hand_xml: Path
    variation: SceneVariation = field(default_factory=SceneVariation)
    grasp_report: PregraspResult | None = None  # how the pre-grasp solve went
    grasp_params: GraspParams = field(default_factory=GraspParams)  # what the pre-grasp was solved for

    @functools.cached_property
    def cap_qpos_index(self) -> int:
        return int(self.model.jnt_qposadr[self.model.joint(CAP_JOINT).id])

    @functools.cached_property
    def cap_body_id(self) -> int:
        return self.model.body(CAP_BODY).id

    def cap_angle(self, data: mujoco.MjData | None = None) -> float:
        """The cap's rotation in degrees; positive = unscrewing (anticlockwise seen from above)."""
        d = self.data if data is None else data
        return float(np.degrees(d.qpos[self.cap_qpos_index]))

    def reset(self, data: mujoco.MjData | None = None) -> mujoco.MjData:
        """Put `data` (default: the scene's own) at the pre-grasp with the squeeze commanded."""
        d = self.data if data is None else data
        mujoco.mj_resetData(self.model, d)
        d.qpos[:] = self.pregrasp_qpos
        d.ctrl[:] = self.pregrasp_ctrl
        mujoco.mj_forward(self.model, d)
        return d

    @functools.cached_property
    def _hand_body_finger(self) -> dict[int, str | None]:
        """Hand body id (every `rh_` body) -> the digit it belongs to (None: palm, wrist, forearm)."""
        m = self.model
        owner: dict[int, str | None] = {}
        for finger, group in self.finger_groups.items():
            for j in group.joints:
                owner[int(m.jnt_bodyid[j])] = finger
        for b in range(m.nbody):
            if not m.body(b).name.startswith(HAND_PREFIX) or b in owner:
                continue
            parent = b
            while parent != 0 and parent not in owner:
                parent = int(m.body_parentid[parent])
            owner[b] = owner.get(parent)
        return owner

    def cap_contacts(self, data: mujoco.MjData | None = None) -> CapContacts:
        """Which hand links touch the cap in `data` (default: the scene's own) and the max penetration."""
        d = self.data if data is None else data
        m = self.model
        owner = self._hand_body_finger
        distal_ids = {m.body(distal_body_name(f)).id: f for f in FINGERS}
        distal = {f: False for f in FINGERS}
        others: dict[str, set[str]] = {f: set() for f in FINGERS}
        base: set[str] = set()
        depth = 0.0
        for i in range(d.ncon):
            con = d.contact[i]
            b1, b2 = int(m.geom_bodyid[con.geom1]), int(m.geom_bodyid[con.geom2])
            if self.cap_body_id not in (b1, b2):
                continue
            other = b2 if b1 == self.cap_body_id else b1
            if other not in owner:
                continue
            depth = max(depth, -float(con.dist))
            finger = owner[other]
            if other in distal_ids:
                distal[distal_ids[other]] = True
            elif finger is not None:
                others[finger].add(m.body(other).name)
            else:
                base.add(m.body(other).name)
        return CapContacts(
            distal=distal,
            other_links={f: tuple(sorted(s)) for f, s in others.items()},
            palm_or_wrist=tuple(sorted(base)),
            max_penetration_mm=1000.0 * depth,
        )

    def pregrasp_off_cap(self) -> tuple[str, ...]:
        """The grasping digits whose distal link does not touch the cap at the pre-grasp (the IK
        or its reach fell short: at the ends of the size range, or with a placement far from the
        default); the turn then starts without them."""
        touching = self.cap_contacts(self.reset(mujoco.MjData(self.model))).touching
        return tuple(f for f in GRASP_FINGERS if f not in touching)

    def pregrasp_notice(self, off: tuple[str, ...] | None = None) -> str | None:
        """What a replay or refinement says of `pregrasp_off_cap` (`off`, when the caller has it;
        None: all four are on)."""
        off = self.pregrasp_off_cap() if off is None else off
        if not off:
            return None
        digits = " and the ".join(f if f == "thumb" else f"{f} finger" for f in off)
        size = f"{self.cap.diameter_mm:g} mm"
        them = "it" if len(off) == 1 else "them"
        return f"the pre-grasp leaves the {digits} off the {size} cap: the turn starts without {them}"


def _variation(variation: Mapping[str, object]) -> SceneVariation:
    known = {f.name for f in dataclasses.fields(SceneVariation)}
    unknown = sorted(set(variation) - known)
    if unknown:
        raise GistSimError(f"unknown scene variation {', '.join(unknown)}: use {', '.join(sorted(known))}")
    values = dict(variation)
    offset = values.get("mount_offset")
    if isinstance(offset, list | tuple | np.ndarray):
        values["mount_offset"] = tuple(offset)
    checked = SceneVariation(**values)  # type: ignore[arg-type]  (float() first took True as 1 m)
    return dataclasses.replace(checked, mount_offset=tuple(float(v) for v in checked.mount_offset))


def build(
    cap: CapSpec,
    hand_xml: str | Path | None = None,
    variation: SceneVariation = SceneVariation(),
    grasp_params: GraspParams | None = None,
) -> Scene:
    """Compile the scene for `cap` and solve its pre-grasp."""
    hand_path = resolve_hand_xml(hand_xml)
    spec = compose_spec(cap, hand_path, variation)
    with quiet_hand_attach():
        model = spec.compile()
    data = mujoco.MjData(model)
    named = f"hand model {hand_path}"
    groups = finger_groups(model, named)
    tips = {f: element_id(model, mujoco.mjtObj.mjOBJ_SITE, tip_site_name(f), named) for f in FINGERS}
    for f in FINGERS:  # the pre-grasp keeps each distal link off the cap: a missing one is the model's fault
        element_id(model, mujoco.mjtObj.mjOBJ_BODY, distal_body_name(f), named)
    data_top = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data_top)
    geometry = CapGeometry(
        top_centre=data_top.xpos[model.body(CAP_BODY).id] + [0.0, 0.0, cap.height_m],
        radius_m=cap.radius_m,
        geom=model.geom(CAP_GEOM).id,
        joint=model.joint(CAP_JOINT).id,
    )
    digit_joints = {f: g.joints for f, g in groups.items()}
    grasp_params = grasp_params or GraspParams()
    result = solve_pregrasp(model, geometry, digit_joints, tips, params=grasp_params)
    scene = Scene(
        model=model,
        data=data,
        cap=cap,
        pregrasp_qpos=result.qpos,
        pregrasp_ctrl=result.ctrl,
        tip_sites=tips,
        finger_groups=groups,
        hand_xml=hand_path,
        variation=variation,
        grasp_report=result,
        grasp_params=grasp_params,
    )
    scene.reset()
    return scene


def load(
    cap: int = 3,
    hand_xml: str | Path | None = None,
    cap_diameter: float | None = None,
    grasp_params: GraspParams | None = None,
    **variation: object,
) -> Scene:
    """The scene for table cap `cap` (or a cap of `cap_diameter` mm) at its pre-grasp.

    `hand_xml=None` means the project hand. Keyword variations (robustness studies):
    friction_scale, thread_friction_scale, kp_scale, mount_offset=(dx, dy, dz) in metres.
    `grasp_params` is a `gist_sim.grasp.GraspParams` (default placement when None).
    """
    return build(cap_spec(cap, cap_diameter), hand_xml, _variation(variation), grasp_params)


def step_rate(s: Scene, steps: int = 5000, repeats: int = 3) -> float:
    """Raw `mj_step` throughput (steps per second, single thread) from the pre-grasp; best of `repeats`."""
    data = mujoco.MjData(s.model)
    best = 0.0
    for _ in range(repeats):
        s.reset(data)
        start = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(s.model, data)
        best = max(best, steps / (time.perf_counter() - start))
    return best
