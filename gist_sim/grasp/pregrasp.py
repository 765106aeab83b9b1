"""The pre-grasp solve: mink puts the tips on the rim, the gap is corrected, the hand squeezes, settles.

The J0 target is read back from the model's transmission (`actuator_length`), which works for
any tendon or joint actuator. The wrist and cap joints are frozen. After the IK the fingertip
surface gap to the rim is measured with `mj_geomDistance` and corrected; the squeeze moves
every tip a few mm further in along the radial direction (a least-squares step on its
Jacobian), and the hand settles against the cap under that command; the settled state is the
pre-grasp.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence

import mink
import mujoco
import numpy as np

from gist_sim.errors import GistSimError
from gist_sim.glove import FINGERS
from gist_sim.grasp.ik import (
    JointEqualityTask,
    _collision_limit,
    _digit_geoms,
    _distal_coupling,
    _ik_model,
    _jid,
    _pad_normal_local,
    _rest_posture,
)
from gist_sim.grasp.params import (
    GRASP_FINGERS,
    CapGeometry,
    GraspParams,
    PregraspResult,
    distal_body_name,
    rim_angles,
)

SOLVER = "daqp"
#: Weight of the pad-towards-the-axis alignment against the 1.0 of the tip position (in m):
#: a soft preference, the tip positions win.
PAD_COST = 0.005

#: The IK stops when a step moves the joints less than this (a fixed point, reachable or not).
MIN_STEP_RAD = 1e-4
#: Damping of the least-squares squeeze step (m^2).
SQUEEZE_DAMPING = 1e-6
#: Re-solves that correct the fingertip surface gap (measured with mj_geomDistance).
GAP_PASSES = 4
#: The gap correction never moves a fingertip target further than this from the rim.
MAX_CORRECTION_M = 0.025


def _surface_gap(model: mujoco.MjModel, data: mujoco.MjData, geoms: list[int], cap_geom: int) -> float:
    """Smallest signed distance between the given geoms and the cap (m)."""
    return min(mujoco.mj_geomDistance(model, data, g, cap_geom, 0.05, None) for g in geoms)


def solve_pregrasp(
    model: mujoco.MjModel,
    cap: CapGeometry,
    digit_joints: Mapping[str, Sequence[int]],
    tips: Mapping[str, int],
    params: GraspParams | None = None,
) -> PregraspResult:
    """Solve, correct, squeeze and settle the pre-grasp in the compiled scene `model`.

    `digit_joints` maps each digit to its hinge joint ids (proximal first), `tips` to its
    fingertip site id.
    """
    params = params or GraspParams()
    start = time.perf_counter()
    data = mujoco.MjData(model)
    q0 = _rest_posture(model)
    data.qpos[:] = q0
    mujoco.mj_kinematics(model, data)
    centre = np.asarray(cap.top_centre, dtype=float)
    radius = cap.radius_m
    angles = rim_angles(params, radius)
    cap_geom = cap.geom

    ik_model = _ik_model(model, np.radians(params.headroom_deg))
    config = mink.Configuration(ik_model, q0)
    frame_tasks: dict[str, mink.FrameTask] = {}
    tasks: list[mink.Task] = []
    distal_joint = {f: digit_joints[f][-1] for f in FINGERS}
    radial = {}
    for finger in GRASP_FINGERS:
        theta = np.radians(angles[finger])
        r_hat = np.array([np.cos(theta), np.sin(theta), 0.0])
        radial[finger] = r_hat
        site_name = model.site(tips[finger]).name
        task = mink.FrameTask(site_name, "site", position_cost=1.0, orientation_cost=0.0)
        frame_tasks[finger] = task
        tilt = np.radians(params.thumb_pad_tilt_deg if finger == "thumb" else params.pad_tilt_deg)
        pad_dir = -np.cos(tilt) * r_hat + np.sin(tilt) * np.array([0.0, 0.0, 1.0])
        local = _pad_normal_local(model, data, tips[finger], distal_joint[finger])
        tasks += [task, mink.AxisAlignTask(site_name, "site", axis=local, cost=PAD_COST)]
        tasks[-1].set_target(pad_dir)
    posture = mink.PostureTask(ik_model, cost=1e-4)
    posture.set_target(q0)
    tasks.append(posture)

    frozen = [model.jnt_dofadr[_jid(model, n)] for n in ("rh_WRJ2", "rh_WRJ1")] + [
        model.jnt_dofadr[cap.joint]
    ]
    sprung, pairs = _distal_coupling(model)
    frozen += [model.jnt_dofadr[j] for j in sprung]
    constraints = [mink.DofFreezingTask(ik_model, dof_indices=frozen)]
    if pairs:
        constraints.append(JointEqualityTask(ik_model, pairs))
    limits = [mink.ConfigurationLimit(ik_model), _collision_limit(ik_model, digit_joints, cap_geom)]

    def target(finger: str, outward_m: float) -> np.ndarray:
        p = centre - [0.0, 0.0, params.tip_depth_mm / 1000.0]
        return p + (radius + outward_m) * radial[finger]

    iterations = 0

    def solve(offsets: dict[str, float]) -> dict[str, float]:
        nonlocal iterations
        goals = {f: target(f, offsets[f]) for f in GRASP_FINGERS}
        for f, goal in goals.items():
            frame_tasks[f].set_target(mink.SE3.from_translation(goal))
        dt = 0.02
        for _ in range(params.max_iterations):
            vel = mink.solve_ik(
                config, tasks, dt, SOLVER, damping=1e-3, limits=limits, constraints=constraints
            )
            config.integrate_inplace(vel, dt)
            iterations += 1
            errors = {f: np.linalg.norm(config.data.site_xpos[tips[f]] - goals[f]) for f in GRASP_FINGERS}
            if max(errors.values()) < params.tolerance_mm / 1000.0 or np.linalg.norm(vel) * dt < MIN_STEP_RAD:
                break
        return {f: 1000.0 * e for f, e in errors.items()}

    # Place the tip sites on the rim, then correct each digit so its surface gap is `tip_gap_mm`.
    gap = params.tip_gap_mm / 1000.0
    offsets = {f: gap for f in GRASP_FINGERS}
    distal_geoms = {f: _digit_geoms(model, model.body(distal_body_name(f)).id) for f in GRASP_FINGERS}
    errors = solve(offsets)
    for _ in range(GAP_PASSES):
        data.qpos[:] = config.q
        mujoco.mj_kinematics(model, data)
        gaps = {f: _surface_gap(model, data, distal_geoms[f], cap_geom) for f in GRASP_FINGERS}
        if max(abs(gaps[f] - gap) for f in GRASP_FINGERS) < 2e-4:
            break
        offsets = {
            f: float(np.clip(offsets[f] + gap - gaps[f], -MAX_CORRECTION_M, MAX_CORRECTION_M))
            for f in GRASP_FINGERS
        }
        errors = solve(offsets)
    ik_q = config.q.copy()

    # The squeeze: each fingertip's target moves radially inward by its remaining gap plus
    # squeeze_mm, through the digit's own Jacobian (a linear step, so it presses even where the
    # IK ran out of reach).
    data.qpos[:] = ik_q
    mujoco.mj_kinematics(model, data)
    gaps = {f: _surface_gap(model, data, distal_geoms[f], cap_geom) for f in GRASP_FINGERS}
    pushes = {f: -(max(gaps[f], 0.0) + params.squeeze_mm / 1000.0) * radial[f] for f in GRASP_FINGERS}
    squeezed = _squeeze_pose(model, ik_q, tips, pushes, digit_joints, sprung)
    data.qpos[:] = squeezed
    mujoco.mj_fwdPosition(model, data)
    ctrl = _clip_ctrl(model, data.actuator_length.copy())

    qpos = _settle(model, ik_q, ctrl, params.settle_s, cap.joint)
    elapsed = time.perf_counter() - start
    return PregraspResult(
        qpos=qpos,
        ctrl=ctrl,
        ik_qpos=ik_q,
        rim_angles_deg=angles,
        tip_error_mm=errors,
        iterations=iterations,
        solve_time_s=elapsed,
        extra={f"offset_{f}_mm": 1000 * o for f, o in offsets.items()},
    )


def _squeeze_pose(
    model: mujoco.MjModel,
    qpos: np.ndarray,
    tips: Mapping[str, int],
    pushes: Mapping[str, np.ndarray],
    digit_joints: Mapping[str, Sequence[int]],
    held: Sequence[int],
) -> np.ndarray:
    """`qpos` with each digit moved so its tip goes by `pushes[digit]` (m, world), to first order.

    Damped least squares on the digit's tip Jacobian; a finger's J1 moves with its J2 (J1 = J2)
    unless it is in `held` (J1 on its stop), matching the IK's coupling.
    """
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    moved = qpos.copy()
    for finger, push in pushes.items():
        jac = np.zeros((3, model.nv))
        mujoco.mj_jacSite(model, data, jac, None, tips[finger])
        columns: dict[int, list[int]] = {}  # leading joint -> joints that move together
        for j in digit_joints[finger]:
            name = model.joint(j).name
            if finger != "thumb" and name.endswith("J1"):
                if j not in held:
                    columns[_jid(model, name[:-1] + "2")].append(j)
                continue
            columns[j] = [j]
        groups = list(columns.values())
        a = np.column_stack([jac[:, [model.jnt_dofadr[j] for j in g]].sum(axis=1) for g in groups])
        step = a.T @ np.linalg.solve(a @ a.T + SQUEEZE_DAMPING * np.eye(3), push)
        for g, delta in zip(groups, step, strict=True):
            for j in g:
                adr = model.jnt_qposadr[j]
                moved[adr] = np.clip(moved[adr] + delta, *model.jnt_range[j])
    return moved


def _clip_ctrl(model: mujoco.MjModel, ctrl: np.ndarray) -> np.ndarray:
    limited = model.actuator_ctrllimited.astype(bool)
    lo, hi = model.actuator_ctrlrange.T
    ctrl[limited] = np.clip(ctrl[limited], lo[limited], hi[limited])
    return ctrl


#: The warnings on which MuJoCo resets the simulation (a pose out of the numbers' range).
BAD_STATE_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADQACC,
)


def _settle(
    model: mujoco.MjModel, qpos: np.ndarray, ctrl: np.ndarray, duration: float, cap_joint: int
) -> np.ndarray:
    """Let the hand close on the cap under `ctrl`; the cap angle is zeroed after (it is axisymmetric)."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    data.ctrl[:] = ctrl
    for _ in range(int(round(duration / model.opt.timestep))):
        mujoco.mj_step(model, data)
    # MuJoCo resets the data on a bad state and steps on, so qpos ends finite: its warnings tell
    reset = any(data.warning[w].number for w in BAD_STATE_WARNINGS)
    if reset or not np.all(np.isfinite(data.qpos)):
        raise GistSimError("the pre-grasp went unstable while settling: try a smaller squeeze_mm")
    settled = data.qpos.copy()
    settled[model.jnt_qposadr[cap_joint]] = 0.0
    return settled
