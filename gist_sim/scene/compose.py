"""Model composition, apart from physics: the scene's `mujoco.MjSpec`, built from a cap of the
`CAPS` table and any Shadow-hand MJCF that uses Shadow's joint, tendon and actuator names,
attached palm-down at a fixed wrist mount. Everything in the hand is found by name, so the
project hand and the MuJoCo Menagerie hand both work."""

from __future__ import annotations

import contextlib
import os
import re
import warnings
from collections.abc import Iterator
from pathlib import Path

import mujoco
import numpy as np

from gist_sim.errors import GistSimError
from gist_sim.grasp import FINGER_CODES, HAND_PREFIX
from gist_sim.paths import HAND_XML
from gist_sim.scene.caps import (
    BOTTLE_HEIGHT_M,
    CAMERA,
    CAP_BODY,
    CAP_GEOM,
    CAP_JOINT,
    MOUNT_BODY,
    SIDE_CAMERA,
    THREAD_SOLIMP,
    TIMESTEP_S,
    CapSpec,
    SceneVariation,
    mount_pose,
)

#: Distance from the distal joint to the fingertip, used when a hand model has no tip sites.
TIP_LENGTH_M: dict[str, float] = {
    "thumb": 0.0275,
    "first": 0.026,
    "middle": 0.026,
    "ring": 0.026,
    "little": 0.026,
}


def resolve_hand_xml(hand_xml: str | Path | None) -> Path:
    """The hand MJCF to use: the given path, else the project hand."""
    path = HAND_XML if hand_xml is None else Path(hand_xml)
    if path.is_dir():
        what = "is a folder"
    elif not path.exists():
        what = "not found"
    elif not path.is_file():
        what = "is not a regular file"
    elif path.suffix != ".xml":  # MuJoCo picks its reader by the suffix, case and all
        what = "is not an MJCF .xml file"
    elif not os.access(path, os.R_OK):
        what = "cannot be read (permission denied)"
    else:
        return path
    raise GistSimError(f"hand model {path} {what}: pass an existing MJCF file to --hand-xml")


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


def _hand_spec(hand_path: Path) -> tuple[mujoco.MjSpec, mujoco.MjModel]:
    """The hand MJCF as a spec, with tip sites where missing and gravity compensation, and the
    file's hand compiled (`_compiled_hand`).

    MuJoCo's notes while parsing and compiling become warnings once the file is accepted (not
    lines in ./MUJOCO_LOG.TXT).
    """
    with quiet_hand_attach():
        try:
            hand = mujoco.MjSpec.from_file(str(hand_path))
        except ValueError as exc:
            raise GistSimError(f"cannot read hand model {hand_path}: {exc}") from exc
        if hand.body(HAND_PREFIX + "palm") is None:
            raise GistSimError(
                f"hand model {hand_path} has no body {HAND_PREFIX}palm: is it a right Shadow hand?"
            )
        model = _compiled_hand(hand, hand_path)
    _add_missing_tip_sites(hand)
    # The real hand's position controllers hold the fingers against gravity; gravity
    # compensation gives the simulated position servos the same behaviour.
    for body in hand.bodies:
        body.gravcomp = 1.0
    return hand, model


def _compiled_hand(hand: mujoco.MjSpec, hand_path: Path) -> mujoco.MjModel:
    """A compiled copy of the hand, every real number of it finite: a NaN or inf in the MJCF (MuJoCo
    compiles `damping="nan"` with a note only) made the pre-grasp 'unstable while settling'."""
    try:
        model = hand.copy().compile()
    except ValueError as exc:
        raise GistSimError(f"cannot compile hand model {hand_path}: {exc}") from None
    for name in dir(model):
        values = getattr(model, name) if not name.startswith("_") else None
        if isinstance(values, np.ndarray) and values.dtype.kind == "f" and not np.isfinite(values).all():
            raise GistSimError(f"hand model {hand_path}: {name} holds {values[~np.isfinite(values)][0]}; "
                               "every number must be finite")  # fmt: skip
    unlimited = np.flatnonzero(model.actuator_ctrllimited == 0)
    if unlimited.size:  # MuJoCo stores (0, 0) there, and the policy clips its targets to the range
        raise GistSimError(
            f"hand model {hand_path}: actuator {model.actuator(int(unlimited[0])).name!r} has no ctrlrange; "
            "give every actuator a ctrlrange (the policy keeps its targets within it)"
        )
    return model


def _palm_pose(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """Position and rotation of the palm in the hand file's own world frame, at qpos0."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    palm = model.body(HAND_PREFIX + "palm").id
    return data.xpos[palm].copy(), data.xmat[palm].reshape(3, 3).copy()


#: The element lists of an MjSpec whose names must be unique in a compiled model, and the name
#: of one element of each.
_NAMED = {"bodies": "body", "geoms": "geom", "sites": "site", "cameras": "camera", "lights": "light",
          "materials": "material", "textures": "texture", "meshes": "mesh", "joints": "joint"}  # fmt: skip


def _shared_names(scene: mujoco.MjSpec, hand: mujoco.MjSpec) -> str:
    """The first element the hand names as the scene does ("geom 'floor'"), or ''. A hand file
    that is a whole scene (its own floor, lights) would otherwise fail to compile. The world body
    is everyone's: attaching merges it. The scene's cameras, added after the hand, count too."""
    later = {"cameras": {CAMERA, SIDE_CAMERA}}
    for kind, one in _NAMED.items():
        taken = {e.name for e in getattr(scene, kind) if e.name and e.name != "world"}
        taken |= later.get(kind, set())
        for element in getattr(hand, kind):
            if element.name in taken:
                return f"{one} '{element.name}'"
    return ""


def compose_spec(
    cap: CapSpec, hand_xml: str | Path | None = None, variation: SceneVariation = SceneVariation()
) -> mujoco.MjSpec:
    """The scene as an MjSpec: floor, lights, bottle, cap on its hinge, the hand on its mount, cameras.

    The hand file is attached, names unchanged, to a frame of the fixed body `hand_mount`,
    placed so that the palm frame lands palm-down at the cap's `mount_pose`. Compile the
    result inside `quiet_hand_attach()`.
    """
    hand_path = resolve_hand_xml(hand_xml)
    hand, model = _hand_spec(hand_path)
    palm_pos_h, palm_rot_h = _palm_pose(model)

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
    clash = _shared_names(spec, hand)
    if clash:
        raise GistSimError(
            f"hand model {hand_path} names {clash} as the scene does: give the hand's own MJCF, not a "
            f"scene that includes it (the scene adds its floor, lights and cameras), e.g. {HAND_XML}"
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
