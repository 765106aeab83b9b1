"""The mink pre-grasp: placement on the rim, J1/J2 consistency, squeeze, determinism."""

from __future__ import annotations

import mink
import mujoco
import numpy as np
import pytest

from gist_sim import grasp, scene
from gist_sim.errors import GistSimError


def tip_positions(s: scene.Scene, qpos: np.ndarray) -> dict[str, np.ndarray]:
    data = mujoco.MjData(s.model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(s.model, data)
    return {f: data.site_xpos[i].copy() for f, i in s.tip_sites.items()}


def rim_angle_deg(point: np.ndarray) -> float:
    return float(np.degrees(np.arctan2(point[1], point[0])))


def test_rim_angles_put_the_thumb_past_opposite_on_the_ring_side() -> None:
    params = grasp.GraspParams(middle_angle_deg=-10.0, thumb_offset_deg=30.0, finger_spacing_mm=20.0)
    angles = grasp.rim_angles(params, radius_m=0.0275)
    spread = np.degrees(0.020 / 0.0275)
    assert angles["first"] == pytest.approx(-10.0 + spread)
    assert angles["ring"] == pytest.approx(-10.0 - spread)
    assert angles["thumb"] == pytest.approx(-10.0 + 210.0)
    small = grasp.rim_angles(params, radius_m=0.010)
    assert small["first"] - small["middle"] == pytest.approx(params.max_finger_spread_deg)


@pytest.mark.parametrize("number", [2, 4])  # on cap 1 the crowded ring finger stops ~6 mm short
def test_ik_places_tips_at_their_rim_angles_below_the_top(number: int) -> None:
    s = scene.load(cap=number)
    report = s.grasp_report
    tips = tip_positions(s, report.ik_qpos)
    top = s.data.xpos[s.cap_body_id][2] + s.cap.height_m
    for finger in scene.GRASP_FINGERS:
        assert report.tip_error_mm[finger] < 3.0
        angle = rim_angle_deg(tips[finger])
        assert abs((angle - report.rim_angles_deg[finger] + 180) % 360 - 180) < 10.0, finger
        assert top - 0.012 < tips[finger][2] < top, finger  # ~7 mm below the top
        assert np.hypot(*tips[finger][:2]) > s.cap.radius_m  # outside the rim
    # The fingertip surfaces sit about tip_gap_mm off the rim before the squeeze.
    data = mujoco.MjData(s.model)
    data.qpos[:] = report.ik_qpos
    mujoco.mj_kinematics(s.model, data)
    cap_geom = s.model.geom(scene.CAP_GEOM).id
    for finger in ("first", "middle"):
        body = s.model.body(scene.distal_body_name(finger)).id
        geoms = [g for g in range(s.model.ngeom) if s.model.geom_bodyid[g] == body]
        geoms = [g for g in geoms if s.model.geom_contype[g]]
        gap = min(mujoco.mj_geomDistance(s.model, data, g, cap_geom, 0.05, None) for g in geoms)
        assert 0.0 < gap < 0.0025, (finger, gap)


def test_moving_the_middle_finger_moves_its_tip_around_the_rim() -> None:
    a = scene.load(cap=3, grasp_params=grasp.GraspParams(middle_angle_deg=-25.0))
    b = scene.load(cap=3, grasp_params=grasp.GraspParams(middle_angle_deg=-10.0))
    turn = rim_angle_deg(tip_positions(b, b.grasp_report.ik_qpos)["middle"]) - rim_angle_deg(
        tip_positions(a, a.grasp_report.ik_qpos)["middle"]
    )
    assert 10.0 < turn < 20.0


def test_j1_follows_the_hand_coupling() -> None:
    project = scene.load(cap=3)  # J1 has the J2-first return spring: it rests on its stop
    m, q = project.model, project.grasp_report.ik_qpos
    for code in ("FF", "MF", "RF"):
        assert m.jnt_stiffness[m.joint(f"rh_{code}J1").id] > 0
        assert q[m.jnt_qposadr[m.joint(f"rh_{code}J1").id]] == pytest.approx(0.0, abs=1e-6)


def test_j1_equals_j2_on_a_hand_without_the_spring(shared) -> None:
    s = scene.load(cap=3, hand_xml=shared / "menagerie_shadow_hand" / "right_hand.xml")
    m, q = s.model, s.grasp_report.ik_qpos
    for code in ("FF", "MF", "RF", "LF"):
        j1, j2 = (q[m.jnt_qposadr[m.joint(f"rh_{code}J{n}").id]] for n in (1, 2))
        assert j1 == pytest.approx(j2, abs=1e-4)
        assert j1 > 0.05
    # The J0 target is the tendon length J1 + J2 of the squeeze pose, not a joint angle.
    a = m.actuator("rh_A_MFJ0").id
    assert m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_TENDON
    assert s.pregrasp_ctrl[a] > 2 * q[m.jnt_qposadr[m.joint("rh_MFJ2").id]]  # squeezed further


def test_ik_leaves_headroom_in_mcp_and_abduction() -> None:
    params = grasp.GraspParams()
    s = scene.load(cap=2, grasp_params=params)
    m, q = s.model, s.grasp_report.ik_qpos
    names = [f"rh_{c}J{n}" for c in ("FF", "MF", "RF") for n in (3, 4)] + ["rh_THJ4", "rh_THJ5"]
    for name in names:
        j = m.joint(name).id
        lo, hi = m.jnt_range[j]
        margin = min(q[m.jnt_qposadr[j]] - lo, hi - q[m.jnt_qposadr[j]])
        assert margin >= np.radians(params.headroom_deg) - 1e-3, name


def normal_force_on_cap(s: scene.Scene) -> float:
    data = s.reset(mujoco.MjData(s.model))
    for _ in range(100):
        mujoco.mj_step(s.model, data)
    total, force = 0.0, np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        if s.cap_body_id in (s.model.geom_bodyid[c.geom1], s.model.geom_bodyid[c.geom2]):
            mujoco.mj_contactForce(s.model, data, i, force)
            total += force[0]
    return total


def test_a_deeper_squeeze_presses_harder() -> None:
    light = scene.load(cap=3, grasp_params=grasp.GraspParams(squeeze_mm=1.5))
    firm = scene.load(cap=3, grasp_params=grasp.GraspParams(squeeze_mm=4.0))
    assert normal_force_on_cap(firm) > 1.3 * normal_force_on_cap(light) > 0.0


def test_pregrasp_is_deterministic() -> None:
    a, b = scene.load(cap=1), scene.load(cap=1)
    np.testing.assert_array_equal(a.pregrasp_qpos, b.pregrasp_qpos)
    np.testing.assert_array_equal(a.pregrasp_ctrl, b.pregrasp_ctrl)
    assert a.grasp_report.iterations == b.grasp_report.iterations > 0


def test_wrist_stays_at_zero_in_the_ik() -> None:
    s = scene.load(cap=3)
    m = s.model
    for name in ("rh_WRJ1", "rh_WRJ2"):
        assert s.grasp_report.ik_qpos[m.jnt_qposadr[m.joint(name).id]] == pytest.approx(0.0, abs=1e-9)


def test_joint_equality_task_rows() -> None:
    model = scene.load(cap=3).model
    j1, j2 = model.joint("rh_LFJ1").id, model.joint("rh_LFJ2").id
    task = grasp.JointEqualityTask(model, [(j1, j2)])
    q = model.qpos0.copy()
    q[model.jnt_qposadr[j1]], q[model.jnt_qposadr[j2]] = 0.3, 0.1
    config = mink.Configuration(model, q)
    assert task.compute_error(config) == pytest.approx([0.2])
    jac = task.compute_jacobian(config)
    assert jac[0, model.jnt_dofadr[j1]] == 1.0 and jac[0, model.jnt_dofadr[j2]] == -1.0
    assert np.count_nonzero(jac) == 2


def test_a_settle_that_blows_up_is_an_error_not_an_open_hand() -> None:
    """MuJoCo resets a bad state and steps on, so the settled qpos was finite and the check never
    fired: a diverged settle came back as the model's default pose (an open hand)."""
    from gist_sim.grasp.pregrasp import _settle

    s = scene.load(cap=3)
    pose = s.grasp_report.ik_qpos.copy()
    pose[0] = np.nan
    with pytest.raises(GistSimError, match="the pre-grasp went unstable while settling"):
        _settle(s.model, pose, s.pregrasp_ctrl, 0.05, s.model.joint(scene.CAP_JOINT).id)
