"""The cap scenes: the CapSpec table, composition, the pre-grasp hold and the viewer files."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from gist_sim import scene
from gist_sim.errors import GistSimError
from gist_sim.paths import SCENES_DIR

HOLD_S = 2.0
GRASPING = ("thumb", "first", "middle", "ring")
WARNINGS = {n: w for n, w in mujoco.mjtWarning.__members__.items() if n != "mjNWARNING"}


@pytest.fixture(scope="module", params=sorted(scene.CAPS))
def cap_scene(request) -> scene.Scene:
    return scene.load(cap=request.param)


def hold(s: scene.Scene, seconds: float = HOLD_S) -> dict:
    """Step the scene from its pre-grasp with the squeeze commanded; collect what the bars need."""
    data = s.reset(mujoco.MjData(s.model))
    worst_penetration = 0.0
    for i in range(int(round(seconds / s.model.opt.timestep))):
        mujoco.mj_step(s.model, data)
        if i % 5 == 0:
            worst_penetration = max(worst_penetration, s.cap_contacts(data).max_penetration_mm)
    return {
        "data": data,
        "penetration_mm": worst_penetration,
        "drift_deg": abs(s.cap_angle(data)),
        "contacts": s.cap_contacts(data),
        "warnings": {name: data.warning[w].number for name, w in WARNINGS.items()},
    }


def assert_holds(s: scene.Scene) -> None:
    result = hold(s)
    data = result["data"]
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    assert not any(result["warnings"].values()), result["warnings"]
    assert result["penetration_mm"] < 1.0
    assert result["drift_deg"] < 1.0
    touching = result["contacts"].touching
    assert all(f in touching for f in GRASPING), touching


def test_cap_table_sizes() -> None:
    assert [scene.CAPS[n].diameter_mm for n in (1, 2, 3, 4)] == [30.0, 40.0, 55.0, 70.0]
    for cap in scene.CAPS.values():
        assert 15.0 <= cap.height_mm <= 20.0
        assert cap.mass_kg > 0 and cap.friction > 0 and cap.damping_nms > 0
        assert 0.01 <= cap.thread_friction_nm <= 0.04


def test_cap_diameter_interpolates_between_table_rows() -> None:
    cap = scene.cap_spec(cap_diameter=47.5)
    assert cap.number is None and cap.diameter_mm == 47.5
    lo, hi = scene.CAPS[2], scene.CAPS[3]
    for field in ("height_mm", "mass_kg", "thread_friction_nm", "mount_lateral_mm"):
        a, b = getattr(lo, field), getattr(hi, field)
        assert min(a, b) <= getattr(cap, field) <= max(a, b)
    assert cap.mass_kg == pytest.approx((lo.mass_kg + hi.mass_kg) / 2)


@pytest.mark.parametrize("diameter", [24.9, 80.1, -5.0])
def test_cap_diameter_outside_range_is_a_clear_error(diameter: float) -> None:
    with pytest.raises(GistSimError, match="outside 25-80 mm"):
        scene.cap_spec(cap_diameter=diameter)


@pytest.mark.parametrize("diameter", [float("nan"), float("inf")])
def test_a_cap_diameter_that_is_no_number_is_said_to_be_none(diameter: float) -> None:
    """NaN read "outside 25-80 mm" here and "the size law covers 25-80 mm, not nan mm" there."""
    from gist_sim.refine import load_law

    with pytest.raises(GistSimError, match="the cap diameter must be a finite number"):
        scene.cap_spec(cap_diameter=diameter)
    with pytest.raises(GistSimError, match="the cap diameter must be a finite number"):
        load_law().magnitudes(diameter)


def test_unknown_cap_number_is_a_clear_error() -> None:
    with pytest.raises(GistSimError, match="unknown cap 7"):
        scene.load(cap=7)


def test_unknown_variation_is_a_clear_error() -> None:
    with pytest.raises(GistSimError, match="unknown scene variation"):
        scene.load(cap=3, grip=2.0)


def test_missing_hand_file_is_a_clear_error(tmp_path) -> None:
    with pytest.raises(GistSimError, match="not found"):
        scene.load(cap=3, hand_xml=tmp_path / "nope.xml")


def test_scene_compiles_with_hand_and_cap_joint(cap_scene: scene.Scene) -> None:
    m = cap_scene.model
    hand_joints = [m.joint(j).name for j in range(m.njnt) if m.joint(j).name.startswith("rh_")]
    assert len(hand_joints) == 24
    assert m.nu == 20
    cap_joint = m.joint(scene.CAP_JOINT)
    assert m.jnt_type[cap_joint.id] == mujoco.mjtJoint.mjJNT_HINGE
    assert np.allclose(cap_joint.axis, [0, 0, 1])
    assert m.dof_frictionloss[m.jnt_dofadr[cap_joint.id]] == pytest.approx(cap_scene.cap.thread_friction_nm)
    assert m.camera(scene.CAMERA).id >= 0
    # The hand hangs from the fixed mount: every hand geom has the mount as its root body.
    mount = m.body(scene.MOUNT_BODY).id
    assert m.body_parentid[m.body("rh_forearm").id] == mount
    hand_geoms = [g for g in range(m.ngeom) if m.body(m.geom_bodyid[g]).name.startswith("rh_")]
    assert hand_geoms and all(m.body_rootid[m.geom_bodyid[g]] == mount for g in hand_geoms)


def test_pregrasp_holds_for_two_seconds(cap_scene: scene.Scene) -> None:
    assert all(f in cap_scene.cap_contacts().touching for f in GRASPING)  # in contact from the start
    assert_holds(cap_scene)


def test_cap_diameter_scene_holds() -> None:
    assert_holds(scene.load(cap_diameter=47.5))


def test_menagerie_hand_holds_its_pregrasp(shared) -> None:
    hand = shared / "menagerie_shadow_hand" / "right_hand.xml"
    s = scene.load(cap=3, hand_xml=hand)
    assert s.hand_xml == hand
    assert all(s.model.site(s.tip_sites[f]).name == scene.tip_site_name(f) for f in s.tip_sites)
    assert_holds(s)


def test_positive_cap_angle_is_anticlockwise_seen_from_above() -> None:
    s = scene.load(cap=3)
    m = s.model
    data = mujoco.MjData(m)  # the open hand (qpos0) does not touch the cap
    dof = m.jnt_dofadr[m.joint(scene.CAP_JOINT).id]
    data.qfrc_applied[dof] = s.cap.thread_friction_nm + 0.002  # just above the thread friction
    for _ in range(25):
        mujoco.mj_step(m, data)
    assert 1.0 < s.cap_angle(data) < 90.0
    x_axis = data.xmat[s.cap_body_id].reshape(3, 3)[:, 0]
    assert x_axis[1] > 0  # the cap's +x swung towards +y: anticlockwise about +z


def test_reset_returns_to_the_pregrasp(cap_scene: scene.Scene) -> None:
    s = cap_scene
    for _ in range(50):
        mujoco.mj_step(s.model, s.data)
    s.reset()
    assert s.data.time == 0.0
    np.testing.assert_array_equal(s.data.qpos, s.pregrasp_qpos)
    np.testing.assert_array_equal(s.data.ctrl, s.pregrasp_ctrl)
    assert not s.data.qvel.any()
    assert s.cap_angle() == 0.0


def test_finger_groups_name_the_transfer_actuators() -> None:
    s = scene.load(cap=2)
    g = s.finger_groups
    assert g["thumb"].flexion_names == ("rh_A_THJ2", "rh_A_THJ1")
    assert g["thumb"].v3_names == ("rh_A_THJ5",) and g["thumb"].v4_names == ("rh_A_THJ4",)
    for finger, code in (("first", "FF"), ("middle", "MF"), ("ring", "RF"), ("little", "LF")):
        assert g[finger].flexion_names == (f"rh_A_{code}J0",)
        assert g[finger].v3_names == (f"rh_A_{code}J4",) and g[finger].v4_names == (f"rh_A_{code}J3",)
    for group in g.values():
        for ids, names in ((group.flexion, group.flexion_names), (group.v3, group.v3_names)):
            assert [s.model.actuator(i).name for i in ids] == list(names)
    assert [s.model.joint(j).name for j in g["little"].joints] == [f"rh_LFJ{n}" for n in (5, 4, 3, 2, 1)]


def test_variations_change_the_model() -> None:
    base = scene.load(cap=3)
    varied = scene.load(
        cap=3, friction_scale=0.5, thread_friction_scale=2.0, kp_scale=1.2, mount_offset=(0.0, 0.0, 0.002)
    )
    a = base.model.actuator("rh_A_FFJ3").id
    assert varied.model.actuator_gainprm[a, 0] == pytest.approx(1.2 * base.model.actuator_gainprm[a, 0])
    assert varied.model.actuator_biasprm[a, 1] == pytest.approx(1.2 * base.model.actuator_biasprm[a, 1])
    g = base.model.geom(scene.CAP_GEOM).id
    assert varied.model.geom_friction[g, 0] == pytest.approx(0.5 * base.model.geom_friction[g, 0])
    dof = base.model.jnt_dofadr[base.model.joint(scene.CAP_JOINT).id]
    assert varied.model.dof_frictionloss[dof] == pytest.approx(2.0 * base.model.dof_frictionloss[dof])
    palm = base.model.body("rh_palm").id
    d0, d1 = mujoco.MjData(base.model), mujoco.MjData(varied.model)
    mujoco.mj_kinematics(base.model, d0)
    mujoco.mj_kinematics(varied.model, d1)
    np.testing.assert_allclose(d1.xpos[palm] - d0.xpos[palm], [0.0, 0.0, 0.002], atol=1e-9)


def test_cap_contacts_names_links_and_depth() -> None:
    s = scene.load(cap=3)
    contacts = s.cap_contacts()
    assert set(contacts.distal) == set(scene.FINGER_CODES)
    m, d = s.model, s.data
    cap_body = m.body(scene.CAP_BODY).id
    depths = [
        -d.contact[i].dist
        for i in range(d.ncon)
        if cap_body in (m.geom_bodyid[d.contact[i].geom1], m.geom_bodyid[d.contact[i].geom2])
    ]
    # The pre-grasp presses the four tips into the cap by a few hundredths of a millimetre
    # (measured: the thumb 0.040, the others 0.003-0.010 mm).
    assert contacts.max_penetration_mm == pytest.approx(1000.0 * max(depths))
    assert 0.02 < contacts.max_penetration_mm < 0.1
    open_hand = mujoco.MjData(s.model)
    mujoco.mj_forward(s.model, open_hand)
    assert s.cap_contacts(open_hand).touching == ()


@pytest.mark.parametrize("number", sorted(scene.CAPS))
def test_viewer_scene_files_compile_and_are_up_to_date(number: int) -> None:
    path = SCENES_DIR / f"cap{number}.xml"
    model = mujoco.MjModel.from_xml_path(str(path))
    assert model.nu == 20 and model.njnt == 25
    key = model.key(scene.PREGRASP_KEY).id
    fresh = scene.load(cap=number)
    assert model.nbody == fresh.model.nbody and model.ngeom == fresh.model.ngeom
    np.testing.assert_allclose(model.body_pos, fresh.model.body_pos, atol=1e-6)
    np.testing.assert_allclose(model.geom_size, fresh.model.geom_size, atol=1e-6)
    stale = "out of date: run python scripts/make_scenes.py --update-committed"
    assert np.allclose(model.key_qpos[key], fresh.pregrasp_qpos, atol=1e-3), stale
    assert np.allclose(model.key_ctrl[key], fresh.pregrasp_ctrl, atol=1e-3), stale


@pytest.mark.parametrize(
    ("variation", "message"),
    [
        ({"friction_scale": -1.0}, "friction_scale must be > 0"),  # compiled into a negative friction
        ({"kp_scale": 0.0}, "kp_scale must be > 0"),
        ({"thread_friction_scale": float("nan")}, "thread_friction_scale must be a finite number"),
        ({"mount_offset": (0.0, 0.0)}, "mount_offset (x, y, z in m) must have 3 items"),  # a numpy error
        ({"mount_offset": 5}, "mount_offset (x, y, z in m) must be a list"),  # a TypeError
        ({"mount_offset": (0.0, "1", 0.0)}, "mount_offset (m)[1] must be a finite number"),
    ],
)
def test_a_scene_variation_out_of_range_is_a_one_line_error(variation: dict, message: str) -> None:
    with pytest.raises(GistSimError) as refused:
        scene.SceneVariation(**variation)
    assert message in str(refused.value)


@pytest.mark.parametrize(
    ("diameter", "off"), [(25.0, ("first", "middle")), (26.0, ()), (74.0, ()), (75.0, ("first",))]
)
def test_the_pre_grasp_reports_the_digits_it_leaves_off_the_cap(diameter: float, off: tuple) -> None:
    """The documented size range is 25-80 mm, but the placement keeps all four grasping digits
    on the rim only from 26 to 74 mm (measured 2026-12-17)."""
    loaded = scene.load(cap=3, cap_diameter=diameter)
    assert loaded.pregrasp_off_cap() == off
    if len(off) == 2:
        assert loaded.pregrasp_notice() == (
            "the pre-grasp leaves the first finger and the middle finger off the 25 mm cap: the turn starts "
            "without them"
        )


@pytest.mark.parametrize(
    ("offset", "message"),
    [
        ((True, 0.0, 0.0), "mount_offset (m)[0] must be a finite number, got True"),  # was a 1 m shift
        ("abc", "mount_offset (x, y, z in m) must be a list, got str"),  # a bare ValueError
        (5, "mount_offset (x, y, z in m) must be a list, got int"),  # a bare TypeError
    ],
)
def test_a_loaded_scenes_mount_offset_is_checked_before_it_is_read(offset: object, message: str) -> None:
    with pytest.raises(GistSimError) as refused:
        scene.load(cap=3, mount_offset=offset)
    assert message in str(refused.value)
    shifted = scene.load(cap=3, mount_offset=np.array([0.001, 0.0, 0.0]))  # an array, as before
    assert shifted.variation.mount_offset == (0.001, 0.0, 0.0)
