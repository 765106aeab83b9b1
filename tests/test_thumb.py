"""The thumb study (gist_sim.thumb): when the thumb leaves the cap, where its gist moves its tip,
and the interventions, checked against the committed records and plain kinematics."""

from __future__ import annotations

import json
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from gist_sim.demo import truth_path
from gist_sim.env import GistAgent, cap_environment
from gist_sim.paths import REPO_ROOT
from gist_sim.policy import GROUPS
from gist_sim.replay import REFINED_DIR, choose_magnitudes, demo_path
from gist_sim.thumb import ThumbGeometry, commanded_travel, contact_course, interventions, squeezed


@pytest.fixture(scope="module")
def cap3() -> tuple:
    agent = GistAgent.for_cap(3)
    return agent, cap_environment(3, end_at_target=False, time_limit_s=agent.duration_s)


def test_the_thumb_leaves_cap_3_before_the_twist(cap3: tuple) -> None:
    agent, env = cap3
    course = contact_course(env, agent)
    assert course.on_cap[0] and course.force_n[0] > 1.0  # the pre-grasp squeezes the cap with it
    assert course.leaves_at is not None and course.leaves_at <= 5
    assert abs(course.cap_deg[course.leaves_at]) < 1.0
    assert course.gap_mm[-1] > 10.0  # and it ends far off the surface
    assert course.cap_deg[-1] == pytest.approx(env.scene.cap_angle(env.physics.data))


def test_the_thumbs_rotation_travel_carries_its_tip_off_and_against_the_twist(cap3: tuple) -> None:
    agent, env = cap3
    travel = commanded_travel(env.scene, agent)
    assert set(travel) == {*GROUPS, "all"}
    assert travel["v3"]["target_change_deg"] < -30.0
    assert travel["v3"]["radial_mm"] > 10.0 and travel["v3"]["tangential_mm"] < -10.0
    assert travel["all"]["radial_mm"] > 10.0


def test_the_cylinder_frame_is_the_caps(cap3: tuple) -> None:
    """Orthonormal, and unscrewing the cap (its hinge angle up) carries a point fixed on its rim
    along +tangential, not radially, at the height of the cap."""
    _, env = cap3
    scene = env.scene
    geometry = ThumbGeometry.of(scene)
    data = scene.reset(mujoco.MjData(scene.model))
    cap = scene.cap_body_id
    on_rim = np.array([scene.cap.radius_m, 0.0, 0.0])  # in the cap body's frame

    def rim_point() -> np.ndarray:
        return data.xpos[cap] + data.xmat[cap].reshape(3, 3) @ on_rim

    start, angle = rim_point(), scene.cap_angle(data)
    frame = geometry.cylinder_frame(data, start)
    np.testing.assert_allclose(frame @ frame.T, np.eye(3), atol=1e-12)
    data.qpos[scene.cap_qpos_index] += 0.01
    mujoco.mj_kinematics(scene.model, data)
    moved = rim_point() - start
    assert scene.cap_angle(data) > angle
    assert moved @ frame[1] > 0.9 * np.linalg.norm(moved) and abs(moved @ frame[2]) < 1e-9


def test_a_deeper_squeeze_moves_the_thumb_target_toward_the_axis(cap3: tuple) -> None:
    _, env = cap3
    scene = env.scene
    geometry = ThumbGeometry.of(scene)
    deeper = squeezed(scene, 4.0)
    changed = np.flatnonzero(deeper.pregrasp_ctrl != scene.pregrasp_ctrl)
    thumb = {a for ids in geometry.group_actuators for a in ids}
    assert len(changed) and set(changed.tolist()) <= thumb
    data = scene.reset(mujoco.MjData(scene.model))
    start = data.site_xpos[geometry.tip_site].copy()
    radial = geometry.cylinder_frame(data, start)[0]
    for ids, dofs in zip(geometry.group_actuators, geometry.group_dofs, strict=True):
        for a, dof in zip(ids, dofs, strict=True):
            qpos_address = scene.model.jnt_qposadr[scene.model.dof_jntid[dof]]
            data.qpos[qpos_address] += deeper.pregrasp_ctrl[a] - scene.pregrasp_ctrl[a]
    mujoco.mj_kinematics(scene.model, data)
    assert 1000.0 * (data.site_xpos[geometry.tip_site] - start) @ radial == pytest.approx(-4.0, abs=1.0)


def test_interventions_hold_the_thumb_as_the_records_ablation_does() -> None:
    rows = {row["variant"]: row for row in interventions(4, squeezes_mm=(), placements_deg=())}
    record = json.loads((REFINED_DIR / "cap4.json").read_text())
    assert rows["as executed"]["final_cap_deg"] == pytest.approx(record["rotation_deg"], abs=0.01)
    assert rows["thumb held"]["final_cap_deg"] == pytest.approx(record["ablation"]["thumb"], abs=0.01)
    assert rows["thumb held"]["thumb_ticks_on_cap"] > rows["as executed"]["thumb_ticks_on_cap"]
    assert {"thumb v3 held", "thumb v4 reversed", "thumb v3 and v4 reversed"} <= set(rows)


def test_the_script_writes_its_json_and_plot_and_never_over_a_record(tmp_path) -> None:  # noqa: ANN001
    out, plot = tmp_path / "thumb.json", tmp_path / "thumb.png"
    script = [sys.executable, str(REPO_ROOT / "scripts" / "thumb_study.py"), "--cap", "4"]
    done = subprocess.run(
        [*script, "--json", str(out), "--plot", str(plot)], capture_output=True, text=True, cwd=tmp_path,
        timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f"wrote {plot}" in done.stdout
    report = json.loads(out.read_text())["caps"][0]
    assert report["cap"] == 4 and "leaves at tick" in done.stdout
    assert report["thumb_ablation_deg"] == pytest.approx(
        report["interventions"][1]["final_cap_deg"] - report["interventions"][0]["final_cap_deg"], abs=0.02
    )
    for read in (REFINED_DIR / "cap4.json", truth_path(demo_path(4, choose_magnitudes(4).demo))):
        before = read.read_bytes()
        refused = subprocess.run([*script, "--json", str(read)], capture_output=True, text=True, timeout=300)
        assert refused.returncode == 2 and "is the input" in refused.stderr, refused.stderr
        assert len(refused.stderr.strip().splitlines()) == 1 and read.read_bytes() == before
