"""The bottle-cap scenes: a fixed bottle, a cap on a threaded hinge, a Shadow hand over it.

Model composition (`compose_spec`) is kept apart from physics (`Scene`): the spec is built
with `mujoco.MjSpec` from the `CAPS` table and any Shadow-hand MJCF that uses Shadow's joint,
tendon and actuator names, attached palm-down at a fixed wrist mount. Everything in the hand
is found by name, so the project hand and the MuJoCo Menagerie hand both work.

Conventions: the cap axis is world +z, the cap angle is the hinge angle in degrees and
positive = unscrewing = anticlockwise seen from above. The hand's fingers point along world
+x (the far side of the cap), its thumb side is world +y.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import re
import time
import warnings
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from gist_sim.errors import GistSimError
from gist_sim.files import write_text
from gist_sim.glove import FINGERS
from gist_sim.grasp import (
    FINGER_CODES,
    HAND_PREFIX,
    CapGeometry,
    GraspParams,
    PregraspResult,
    distal_body_name,
    solve_pregrasp,
    tip_site_name,
)
from gist_sim.grasp import GRASP_FINGERS as GRASP_FINGERS  # re-exported: the digits the pre-grasp places
from gist_sim.paths import HAND_XML, SCENES_DIR

#: Distance from the distal joint to the fingertip, used when a hand model has no tip sites.
TIP_LENGTH_M: dict[str, float] = {
    "thumb": 0.0275,
    "first": 0.026,
    "middle": 0.026,
    "ring": 0.026,
    "little": 0.026,
}
CAP_JOINT = "cap_hinge"
CAP_BODY = "cap"
CAP_GEOM = "cap_shell"
MOUNT_BODY = "hand_mount"
CAMERA = "closeup"
SIDE_CAMERA = "thumb_side"
DIAMETER_RANGE_MM = (25.0, 80.0)
TIMESTEP_S = 0.002
BOTTLE_HEIGHT_M = 0.16
#: Impedance of the thread's dry friction. MuJoCo's default (0.9) lets a held cap creep at
#: about 5 deg/s under half its friction torque; 0.9999 brings that below 0.01 deg/s.
THREAD_SOLIMP = [0.9999, 0.99999, 0.001, 0.5, 2.0]


@dataclass(frozen=True)
class CapSpec:
    """One bottle cap: its geometry, mass and the friction of its thread and surface."""

    diameter_mm: float
    height_mm: float
    mass_kg: float
    friction: float  # sliding friction coefficient of the cap surface (used for all its contacts)
    thread_friction_nm: float  # dry friction torque of the thread (hinge frictionloss)
    damping_nms: float  # viscous damping of the thread, N m s / rad
    # Wrist mount: where the palm frame origin (the WRJ1 axis) sits relative to the centre of
    # the cap's top face, in mm: behind = towards the wrist (-x), lateral = towards the thumb (+y).
    mount_behind_mm: float = 125.0
    mount_lateral_mm: float = -25.0
    mount_above_mm: float = 50.0
    number: int | None = None  # 1..4 for the table caps, None for an interpolated size

    @property
    def radius_m(self) -> float:
        return self.diameter_mm / 2000.0

    @property
    def height_m(self) -> float:
        return self.height_mm / 1000.0

    @property
    def name(self) -> str:
        return f"cap{self.number}" if self.number is not None else f"cap_{self.diameter_mm:g}mm"


#: The single source of truth for the four caps of the study.
CAPS: dict[int, CapSpec] = {
    n: CapSpec(
        diameter_mm=d,
        height_mm=h,
        mass_kg=m,
        friction=1.0,
        thread_friction_nm=tf,
        damping_nms=0.001,
        mount_behind_mm=behind,
        mount_lateral_mm=lateral,
        mount_above_mm=above,
        number=n,
    )
    for n, d, h, m, tf, behind, lateral, above in [
        (1, 30.0, 15.0, 0.003, 0.020, 118.0, -11.0, 50.0),
        (2, 40.0, 16.0, 0.005, 0.020, 125.0, -11.0, 50.0),
        (3, 55.0, 18.0, 0.009, 0.025, 125.0, -18.0, 55.0),
        (4, 70.0, 20.0, 0.014, 0.030, 120.0, -25.0, 45.0),
    ]
}


def cap_spec(cap: int = 3, cap_diameter: float | None = None) -> CapSpec:
    """The table cap `cap`, or a cap of `cap_diameter` mm with properties interpolated from the table."""
    if cap_diameter is None:
        if cap not in CAPS:
            raise GistSimError(f"unknown cap {cap!r}: choose one of {sorted(CAPS)} or give --cap-diameter MM")
        return CAPS[cap]
    lo, hi = DIAMETER_RANGE_MM
    if not lo <= float(cap_diameter) <= hi:
        raise GistSimError(
            f"cap diameter {cap_diameter:g} mm is outside {lo:g}-{hi:g} mm: choose a size in that range"
        )
    table = sorted(CAPS.values(), key=lambda c: c.diameter_mm)
    xs = [c.diameter_mm for c in table]
    values = {
        f.name: float(np.interp(cap_diameter, xs, [getattr(c, f.name) for c in table]))
        for f in dataclasses.fields(CapSpec)
        if f.name not in ("diameter_mm", "number")
    }
    return CapSpec(diameter_mm=float(cap_diameter), number=None, **values)


@dataclass(frozen=True)
class SceneVariation:
    """Perturbations of a scene for robustness studies; the defaults leave it untouched."""

    friction_scale: float = 1.0  # scales the cap's contact friction
    thread_friction_scale: float = 1.0  # scales the thread's frictionloss
    kp_scale: float = 1.0  # scales every hand actuator's position gain
    mount_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)  # wrist mount shift in the world, m


@dataclass(frozen=True)
class MountPose:
    """Where the palm frame sits relative to the centre of the cap's top face (world frame, m)."""

    behind_m: float  # palm origin (the WRJ1 axis) this far on the wrist side (-x) of the cap axis
    lateral_m: float  # palm origin shift along world y (thumb side positive)
    above_m: float  # palm origin this far above the cap top


def mount_pose(cap: CapSpec) -> MountPose:
    """The wrist mount for a cap, from its row of the `CAPS` table."""
    return MountPose(
        behind_m=cap.mount_behind_mm / 1000.0,
        lateral_m=cap.mount_lateral_mm / 1000.0,
        above_m=cap.mount_above_mm / 1000.0,
    )


# ---------------------------------------------------------------------------------------------
# Model composition


def resolve_hand_xml(hand_xml: str | Path | None) -> Path:
    """The hand MJCF to use: the given path, else the project hand."""
    path = HAND_XML if hand_xml is None else Path(hand_xml)
    if not path.is_file():
        raise GistSimError(f"hand model {path} not found: pass an existing MJCF file to --hand-xml")
    return path


def _add_missing_tip_sites(hand: mujoco.MjSpec) -> None:
    """Give each distal link a fingertip site `rh_xxtip` where the hand model lacks one."""
    for finger, code in FINGER_CODES.items():
        site = f"{HAND_PREFIX}{code.lower()}tip"
        if hand.site(site) is not None:
            continue
        distal = hand.body(f"{HAND_PREFIX}{code.lower()}distal")
        if distal is None:
            raise GistSimError(
                f"hand model has no body {HAND_PREFIX}{code.lower()}distal: is it a Shadow hand?"
            )
        distal.add_site(name=site, pos=[0.0, 0.0, TIP_LENGTH_M[finger]], size=[0.002, 0, 0], group=4)


def _quat_from_matrix(mat: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(mat).ravel())
    return quat


def _look_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Camera quaternion that looks from `eye` at `target` with world +z up in the image."""
    back = eye - target
    back /= np.linalg.norm(back)
    right = np.cross([0.0, 0.0, 1.0], back)
    right /= np.linalg.norm(right)
    up = np.cross(back, right)
    return _quat_from_matrix(np.column_stack([right, up, back]))


#: Palm frame in the world: x (thumb side) -> world +y, y (back of the hand) -> world +z (palm
#: down), z (towards the fingertips) -> world +x.
PALM_ROTATION_WORLD = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


#: MuJoCo's notes on attaching a hand spec without a name prefix: expected here, because the
#: hand's names must stay exactly as in its file (the scene's options replace the hand's own).
_ATTACH_NOTES = ("Attaching a spec with an empty prefix", "Attach conflict when attaching")


@contextlib.contextmanager
def quiet_hand_attach() -> Iterator[None]:
    """Silence only MuJoCo's expected notes about the prefix-free hand attach (compile, to_xml)."""
    previous = mujoco.get_mju_user_warning()
    other: list[str] = []
    mujoco.set_mju_user_warning(
        lambda message: None if message.startswith(_ATTACH_NOTES) else other.append(message)
    )
    try:
        with warnings.catch_warnings():
            for note in _ATTACH_NOTES:
                warnings.filterwarnings("ignore", message=re.escape(note), category=UserWarning)
            yield
    finally:
        mujoco.set_mju_user_warning(previous)
    for message in other:
        warnings.warn(message, stacklevel=3)


def _hand_spec(hand_path: Path) -> mujoco.MjSpec:
    """The hand MJCF as a spec, with tip sites where missing and gravity compensation."""
    try:
        hand = mujoco.MjSpec.from_file(str(hand_path))
    except ValueError as exc:
        raise GistSimError(f"cannot read hand model {hand_path}: {exc}") from exc
    if hand.body(HAND_PREFIX + "palm") is None:
        raise GistSimError(
            f"hand model {hand_path} has no body {HAND_PREFIX}palm: is it a right Shadow hand?"
        )
    _add_missing_tip_sites(hand)
    # The real hand's position controllers hold the fingers against gravity; gravity
    # compensation gives the simulated position servos the same behaviour.
    for body in hand.bodies:
        body.gravcomp = 1.0
    return hand


def _palm_pose(hand: mujoco.MjSpec) -> tuple[np.ndarray, np.ndarray]:
    """Position and rotation of the palm in the hand file's own world frame, at qpos0."""
    model = hand.copy().compile()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    palm = model.body(HAND_PREFIX + "palm").id
    return data.xpos[palm].copy(), data.xmat[palm].reshape(3, 3).copy()


def compose_spec(
    cap: CapSpec, hand_xml: str | Path | None = None, variation: SceneVariation = SceneVariation()
) -> mujoco.MjSpec:
    """The scene as an MjSpec: floor, lights, bottle, cap on its hinge, the hand on its mount, cameras.

    The hand file is attached, names unchanged, to a frame of the fixed body `hand_mount`,
    placed so that the palm frame lands palm-down at the cap's `mount_pose`. Compile the
    result inside `quiet_hand_attach()`.
    """
    hand = _hand_spec(resolve_hand_xml(hand_xml))
    palm_pos_h, palm_rot_h = _palm_pose(hand)

    spec = mujoco.MjSpec()
    spec.modelname = f"bottle_{cap.name}"
    spec.option.timestep = TIMESTEP_S
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960
    _add_environment(spec, cap)

    cap_top = np.array([0.0, 0.0, BOTTLE_HEIGHT_M + cap.height_m])
    pose = mount_pose(cap)
    palm_pos_w = cap_top + [-pose.behind_m, pose.lateral_m, pose.above_m] + np.asarray(variation.mount_offset)
    mount_rot = PALM_ROTATION_WORLD @ palm_rot_h.T  # rigid transform: hand-file world -> scene world
    mount_pos = palm_pos_w - mount_rot @ palm_pos_h
    mount = spec.worldbody.add_body(name=MOUNT_BODY, pos=mount_pos, quat=_quat_from_matrix(mount_rot))
    mount.add_geom(  # a visual bracket where the hand file's origin (the forearm's base) is
        name="mount_plate",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[0.045, 0.006, 0],
        material="mount",
        contype=0,
        conaffinity=0,
    )
    with quiet_hand_attach():
        spec.attach(hand, frame=mount.add_frame(), prefix="")

    for actuator in spec.actuators:
        if actuator.name.startswith(HAND_PREFIX) and variation.kp_scale != 1.0:
            actuator.gainprm[0] *= variation.kp_scale
            actuator.biasprm[1] *= variation.kp_scale
    cap_joint = spec.joint(CAP_JOINT)
    cap_joint.frictionloss = cap.thread_friction_nm * variation.thread_friction_scale
    spec.geom(CAP_GEOM).friction = [cap.friction * variation.friction_scale, 0.005, 0.0001]

    eye = cap_top + [0.05, -0.20, 0.10]
    target = cap_top + [-0.015, 0.0, 0.01]
    spec.worldbody.add_camera(name=CAMERA, pos=eye, quat=_look_at(eye, target), fovy=40.0)
    # Low, from the wrist and thumb side: shows the thumb opposing the fingers around the rim.
    eye = cap_top + [-0.17, 0.2, 0.06]
    spec.worldbody.add_camera(
        name=SIDE_CAMERA, pos=eye, quat=_look_at(eye, cap_top + [0.0, 0.0, 0.02]), fovy=40.0
    )
    return spec


def _add_environment(spec: mujoco.MjSpec, cap: CapSpec) -> None:
    """Floor, lights, the fixed bottle and the cap on its hinge (no hand)."""
    spec.add_texture(
        name="grid",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.32, 0.34, 0.38],
        rgb2=[0.26, 0.28, 0.31],
        width=256,
        height=256,
    )
    spec.add_material(name="floor", texrepeat=[8, 8], reflectance=0.1).textures[
        mujoco.mjtTextureRole.mjTEXROLE_RGB
    ] = "grid"
    spec.add_material(name="glass", rgba=[0.45, 0.7, 0.55, 0.85], specular=0.6, shininess=0.8)
    spec.add_material(name="cap", rgba=[0.85, 0.2, 0.15, 1.0], specular=0.3, shininess=0.3)
    spec.add_material(name="mark", rgba=[0.95, 0.95, 0.95, 1.0])
    spec.add_material(name="mount", rgba=[0.5, 0.52, 0.55, 1.0], specular=0.5)
    world = spec.worldbody
    world.add_light(
        name="key", pos=[0.3, -0.4, 0.8], dir=[-0.35, 0.5, -0.8], diffuse=[0.8, 0.8, 0.8], castshadow=True
    )
    world.add_light(
        name="fill",
        pos=[-0.4, 0.3, 0.7],
        dir=[0.45, -0.35, -0.8],
        diffuse=[0.35, 0.35, 0.35],
        castshadow=False,
    )
    world.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0.5, 0.5, 0.01],
        material="floor",
        contype=0,
        conaffinity=0,
    )
    height = BOTTLE_HEIGHT_M
    neck_h = 0.025
    body_r = max(1.25 * cap.radius_m, 0.03)
    bottle = world.add_body(name="bottle")
    bottle.add_geom(
        name="bottle_body",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[body_r, (height - neck_h) / 2, 0],
        pos=[0, 0, (height - neck_h) / 2],
        material="glass",
    )
    bottle.add_geom(
        name="bottle_neck",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[0.85 * cap.radius_m, neck_h / 2, 0],
        pos=[0, 0, height - neck_h / 2],
        material="glass",
    )
    r, h, m = cap.radius_m, cap.height_m, cap.mass_kg
    # Explicit inertia (a solid cylinder): hand files may restrict which geom groups carry mass.
    cap_body = world.add_body(
        name=CAP_BODY,
        pos=[0, 0, height],
        explicitinertial=True,
        mass=m,
        ipos=[0, 0, h / 2],
        inertia=[m * (3 * r * r + h * h) / 12, m * (3 * r * r + h * h) / 12, m * r * r / 2],
    )
    cap_body.add_joint(
        name=CAP_JOINT,
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[0, 0, 1],
        damping=cap.damping_nms,
        frictionloss=cap.thread_friction_nm,
        solref_friction=[0.02, 1.0],
        solimp_friction=THREAD_SOLIMP,
    )
    cap_body.add_geom(
        name=CAP_GEOM,
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[r, h / 2, 0],
        pos=[0, 0, h / 2],
        material="cap",
        priority=1,
        condim=3,
        solref=[0.004, 1.0],
        solimp=[0.95, 0.99, 0.001, 0.5, 2.0],
    )
    # A white stripe across the top shows the cap's rotation in videos (visual only).
    cap_body.add_geom(
        name="cap_mark",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.8 * r, 0.0025, 0.0005],
        pos=[0, 0, h + 0.0003],
        material="mark",
        contype=0,
        conaffinity=0,
        mass=0,
    )
    spec.add_exclude(bodyname1="bottle", bodyname2=CAP_BODY)


# ---------------------------------------------------------------------------------------------
# Names and groups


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
        raise GistSimError(
            f"the hand model has no {kind.name[5:].lower()} named {name}: is it a Shadow hand?"
        )
    return index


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


# ---------------------------------------------------------------------------------------------
# The scene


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


def _variation(variation: Mapping[str, object]) -> SceneVariation:
    known = {f.name for f in dataclasses.fields(SceneVariation)}
    unknown = sorted(set(variation) - known)
    if unknown:
        raise GistSimError(f"unknown scene variation {', '.join(unknown)}: use {', '.join(sorted(known))}")
    values = dict(variation)
    if "mount_offset" in values:
        values["mount_offset"] = tuple(float(v) for v in values["mount_offset"])  # type: ignore[union-attr]
    return SceneVariation(**values)  # type: ignore[arg-type]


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
    groups = finger_groups(model)
    tips = {f: _id(model, mujoco.mjtObj.mjOBJ_SITE, tip_site_name(f)) for f in FINGERS}
    data_top = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data_top)
    geometry = CapGeometry(
        top_centre=data_top.xpos[model.body(CAP_BODY).id] + [0.0, 0.0, cap.height_m],
        radius_m=cap.radius_m,
        geom=model.geom(CAP_GEOM).id,
        joint=model.joint(CAP_JOINT).id,
    )
    digit_joints = {f: g.joints for f, g in groups.items()}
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


PREGRASP_KEY = "pregrasp"


def scene_xml(cap: CapSpec, hand_xml: str | Path | None = None) -> str:
    """The scene as one MJCF document, its pre-grasp stored as keyframe `pregrasp` (for the viewer)."""
    scene = build(cap, hand_xml)
    spec = compose_spec(cap, scene.hand_xml)
    spec.add_key(name=PREGRASP_KEY, qpos=scene.pregrasp_qpos, ctrl=scene.pregrasp_ctrl)
    with quiet_hand_attach():
        return spec.to_xml()


def write_scene_files(directory: Path = SCENES_DIR, hand_xml: str | Path | None = None) -> list[Path]:
    """Write `capN.xml` for every table cap; returns the paths written."""
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for number, cap in CAPS.items():
        path = directory / f"cap{number}.xml"
        text = scene_xml(cap, hand_xml)
        header = (
            f"<!-- Generated by scripts/make_scenes.py from gist_sim.scene.CAPS[{number}] and the project "
            "hand; do not edit.\n     View: python -m mujoco.viewer --mjcf "
            f"scenes/bottle_caps/cap{number}.xml (load key '{PREGRASP_KEY}' for the pre-grasp). -->\n"
        )
        written.append(write_text(path, header + text))
    return written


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
