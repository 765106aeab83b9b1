"""The project's Shadow hand: names, J0/J1/J2 coupling, kinematic conventions, mass, stability.

The kinematic convention table below is the one in assets/shadow_hand/README.md; the same table is
checked on the Menagerie hand so that policy code written against one runs on the other.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from gist_sim.paths import HAND_XML

FINGERS = ("FF", "MF", "RF", "LF")
JOINTS = (
    ["rh_WRJ2", "rh_WRJ1"]
    + [f"rh_{f}J{i}" for f in ("FF", "MF", "RF") for i in (4, 3, 2, 1)]
    + [f"rh_LFJ{i}" for i in (5, 4, 3, 2, 1)]
    + [f"rh_THJ{i}" for i in (5, 4, 3, 2, 1)]
)
ACTUATED = (
    ["rh_WRJ2", "rh_WRJ1"]
    + [f"rh_THJ{i}" for i in (5, 4, 3, 2, 1)]
    + [f"rh_{f}J{i}" for f in FINGERS for i in (4, 3, 0)]
    + ["rh_LFJ5"]
)
TIP_LENGTH = {"ff": 0.026, "mf": 0.026, "rf": 0.026, "lf": 0.026, "th": 0.0275}
BODIES = (
    ["rh_forearm", "rh_wrist", "rh_palm", "rh_lfmetacarpal"]
    + [
        f"rh_{f}{seg}"
        for f in ("ff", "mf", "rf", "lf")
        for seg in ("knuckle", "proximal", "middle", "distal")
    ]
    + ["rh_thbase", "rh_thproximal", "rh_thhub", "rh_thmiddle", "rh_thdistal"]
)

# Palm frame: +x toward the thumb side, -y the palm (grasping) side, +z toward the finger tips.
THUMBWARD, LITTLEWARD = np.array([1.0, 0, 0]), np.array([-1.0, 0, 0])
PALMWARD, DISTAL = np.array([0, -1.0, 0]), np.array([0, 0, 1.0])
FLAT: dict[str, float] = {}
OPPOSED = {"rh_THJ4": 1.1, "rh_THJ5": 0.5}
# joint -> (reference pose, documented direction of the tip for a small positive step, in the palm
# frame at that pose); wrist joints are seen on the middle finger tip.
CONVENTIONS: dict[str, tuple[dict[str, float], np.ndarray]] = {
    "rh_WRJ2": (FLAT, THUMBWARD),
    "rh_WRJ1": (FLAT, PALMWARD),
    **{f"rh_{f}J4": (FLAT, LITTLEWARD) for f in ("FF", "MF")},
    **{f"rh_{f}J4": (FLAT, THUMBWARD) for f in ("RF", "LF")},
    **{f"rh_{f}J{i}": (FLAT, PALMWARD) for f in FINGERS for i in (3, 2, 1)},
    "rh_LFJ5": (FLAT, PALMWARD),
    "rh_THJ4": (OPPOSED, np.array([-0.78, -0.40, -0.48])),
    "rh_THJ3": (OPPOSED, np.array([-0.78, -0.40, -0.48])),
    "rh_THJ5": (OPPOSED, np.array([-0.62, 0.48, 0.62])),
    "rh_THJ2": (OPPOSED, np.array([-0.62, 0.48, 0.62])),
    "rh_THJ1": (OPPOSED, np.array([-0.62, 0.48, 0.62])),
}


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(HAND_XML))


def _menagerie(shared: Path) -> mujoco.MjModel:
    path = shared / "menagerie_shadow_hand" / "right_hand.xml"
    if not path.is_file():
        pytest.skip(f"{path} is absent")
    return mujoco.MjModel.from_xml_path(str(path))


def _tip_in_palm(model: mujoco.MjModel, data: mujoco.MjData, finger: str, rot: np.ndarray) -> np.ndarray:
    """Tip of `finger` (ff..th) in the palm-aligned frame `rot`; needs no tip sites (Menagerie)."""
    distal = data.body(f"rh_{finger}distal")
    tip = distal.xpos + distal.xmat.reshape(3, 3) @ np.array([0.0, 0.0, TIP_LENGTH[finger]])
    return rot.T @ (tip - data.body("rh_palm").xpos)


def _tip_direction(model: mujoco.MjModel, joint: str, pose: dict[str, float]) -> np.ndarray:
    """Unit direction the tip moves for a small positive step of `joint` from `pose`."""
    data = mujoco.MjData(model)
    for name, value in pose.items():
        data.joint(name).qpos[0] = value
    mujoco.mj_kinematics(model, data)
    rot = data.body("rh_palm").xmat.reshape(3, 3).copy()
    finger = "mf" if joint.startswith("rh_WR") else joint[3:5].lower()
    before = _tip_in_palm(model, data, finger, rot)
    data.joint(joint).qpos[0] += 1e-3
    mujoco.mj_kinematics(model, data)
    step = _tip_in_palm(model, data, finger, rot) - before
    return step / np.linalg.norm(step)


def _assert_conventions(model: mujoco.MjModel) -> None:
    for joint, (pose, documented) in CONVENTIONS.items():
        cosine = _tip_direction(model, joint, pose) @ (documented / np.linalg.norm(documented))
        assert cosine > 0.95, f"{joint}: tip moves {cosine=:.2f} off the documented direction"


def test_compiles_with_shadow_names(model: mujoco.MjModel) -> None:
    assert [model.joint(i).name for i in range(model.njnt)] == JOINTS
    assert (model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE).all()
    assert sorted(model.actuator(i).name for i in range(model.nu)) == sorted(
        f"rh_A_{j[3:]}" for j in ACTUATED
    )
    for finger in FINGERS:
        tendon = model.tendon(f"rh_{finger}J0")
        assert model.actuator(f"rh_A_{finger}J0").trnid[0] == tendon.id
    for body in BODIES:
        model.body(body)
    assert model.body("rh_forearm").parentid[0] == 0 and model.body("rh_forearm").jntnum[0] == 0
    model.site("rh_palm")
    assert model.opt.timestep == pytest.approx(0.002)
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert model.opt.impratio == pytest.approx(10)


def test_tip_sites_sit_at_documented_lengths_beyond_distal_joint(model: mujoco.MjModel) -> None:
    for finger, length in TIP_LENGTH.items():
        site = model.site(f"rh_{finger}tip")
        assert model.body(site.bodyid[0]).name == f"rh_{finger}distal"
        assert site.pos == pytest.approx([0.0, 0.0, length])


def test_visual_geoms_never_collide_and_rest_pose_is_contact_free(model: mujoco.MjModel) -> None:
    visual = model.geom_group == 2
    assert visual.any() and not (model.geom_contype[visual] | model.geom_conaffinity[visual]).any()
    assert (model.geom_group[~visual] == 3).all()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert data.ncon == 0


def test_hand_mass_without_forearm(model: mujoco.MjModel) -> None:
    assert 0.6 <= model.body("rh_wrist").subtreemass[0] <= 1.0


@pytest.mark.parametrize(("command_deg", "j2_deg", "j1_deg"), [(90, 90, 0), (180, 90, 90)])
def test_j0_flexes_j2_first_then_j1(
    model: mujoco.MjModel, command_deg: float, j2_deg: float, j1_deg: float
) -> None:
    data = mujoco.MjData(model)
    for finger in FINGERS:
        data.actuator(f"rh_A_{finger}J0").ctrl[0] = np.radians(command_deg)
    mujoco.mj_step(model, data, nstep=1000)
    assert data.ncon == 0
    for finger in FINGERS:
        j2 = np.degrees(data.joint(f"rh_{finger}J2").qpos[0])
        j1 = np.degrees(data.joint(f"rh_{finger}J1").qpos[0])
        assert abs(j2 - j2_deg) < 10 and abs(j1 - j1_deg) < 10, f"{finger}: J2 {j2:.1f}, J1 {j1:.1f}"


def test_kinematic_conventions(model: mujoco.MjModel) -> None:
    _assert_conventions(model)


def test_menagerie_hand_follows_the_same_conventions(shared: Path) -> None:
    _assert_conventions(_menagerie(shared))


def test_random_controls_stay_stable_and_keep_j1_behind_j2(model: mujoco.MjModel) -> None:
    rng = np.random.default_rng(7)
    data = mujoco.MjData(model)
    low, high = model.actuator_ctrlrange.T
    j1 = [model.joint(f"rh_{f}J1").qposadr[0] for f in FINGERS]
    j2 = [model.joint(f"rh_{f}J2").qposadr[0] for f in FINGERS]
    worst_lead = 0.0
    for _ in range(20):  # 20 x 0.1 s = 2 s
        data.ctrl[:] = rng.uniform(low, high)
        mujoco.mj_step(model, data, nstep=50)
        worst_lead = max(worst_lead, float(np.max(data.qpos[j1] - data.qpos[j2])))
    assert np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()
    assert all(w.number == 0 for w in data.warning), [w.number for w in data.warning]
    assert np.degrees(worst_lead) < 3.0


def test_viewer_scene_holds_the_hand_a_floor_and_a_camera() -> None:
    scene = mujoco.MjModel.from_xml_path(str(HAND_XML.with_name("scene.xml")))
    assert scene.njnt == 24 and scene.nu == 20
    scene.geom("floor")
    scene.camera("hand_view")
