"""The pre-grasp: thumb, first, middle and ring fingertips on the cap's rim, solved with mink.

Rim angles are measured about the cap axis from world +x (the side the fingers point to),
anticlockwise seen from above. The middle finger sits at `middle_angle_deg`, first and ring
one spacing either side (first towards the thumb side, +y), and the thumb
`thumb_offset_deg` past the point opposite the middle finger, on the ring finger's side.

mink knows nothing of the J0 = J1 + J2 tendon (mink issue #98), so the IK follows the hand's
own coupling: a J1 with a return spring (the real hand's J2-first mechanism) is held on its
stop, otherwise an equality constraint keeps J1 = J2; the J0 target is read back from the
model's transmission (`actuator_length`), which works for any tendon or joint actuator. The
wrist and cap joints are frozen. After the IK the fingertip surface gap to the rim is
measured with `mj_geomDistance` and corrected; the squeeze moves every tip a few mm further
in along the radial direction (a least-squares step on its Jacobian), and the hand settles
against the cap under that command; the settled state is the pre-grasp.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import mink
import mujoco
import numpy as np

from gist_sim import validate
from gist_sim.errors import GistSimError
from gist_sim.glove import FINGERS

SOLVER = "daqp"
#: Weight of the pad-towards-the-axis alignment against the 1.0 of the tip position (in m):
#: a soft preference, the tip positions win.
PAD_COST = 0.005
HAND_PREFIX = "rh_"
#: Shadow's two-letter code of each digit, in the order of `gist_sim.glove.FINGERS`.
FINGER_CODES: dict[str, str] = {"thumb": "TH", "first": "FF", "middle": "MF", "ring": "RF", "little": "LF"}
#: The digits the pre-grasp places on the rim (the little finger stays curled away).
GRASP_FINGERS: tuple[str, ...] = ("thumb", "first", "middle", "ring")


def tip_site_name(finger: str) -> str:
    return f"{HAND_PREFIX}{FINGER_CODES[finger].lower()}tip"


def distal_body_name(finger: str) -> str:
    return f"{HAND_PREFIX}{FINGER_CODES[finger].lower()}distal"


@dataclass(frozen=True)
class CapGeometry:
    """What the pre-grasp needs to know of the cap in a compiled scene."""

    top_centre: np.ndarray  # world position of the centre of the cap's top face
    radius_m: float
    geom: int  # the cap's collision geom
    joint: int  # the cap hinge


#: The IK stops when a step moves the joints less than this (a fixed point, reachable or not).
MIN_STEP_RAD = 1e-4
#: Damping of the least-squares squeeze step (m^2).
SQUEEZE_DAMPING = 1e-6
#: Re-solves that correct the fingertip surface gap (measured with mj_geomDistance).
GAP_PASSES = 4
#: The gap correction never moves a fingertip target further than this from the rim.
MAX_CORRECTION_M = 0.025


@dataclass(frozen=True)
class GraspParams:
    """Where the digits go on the rim and how hard they squeeze (the transfer stage tunes these)."""

    middle_angle_deg: float = -20.0  # rim angle of the middle fingertip
    finger_spacing_mm: float = 20.0  # arc length between neighbouring fingertips on the rim
    max_finger_spread_deg: float = 65.0  # cap on the angle between neighbours (small caps)
    thumb_offset_deg: float = 30.0  # thumb this far past the point opposite the middle finger, ring side
    tip_gap_mm: float = 1.0  # surface gap between each fingertip and the rim before the squeeze
    tip_depth_mm: float = 7.0  # fingertip site this far below the cap top
    pad_tilt_deg: float = 20.0  # finger pad normals tilted up from horizontal-inward by this angle
    thumb_pad_tilt_deg: float = 45.0  # the same for the thumb, whose tip comes in at a flatter angle
    squeeze_mm: float = 3.0  # actuator targets this far further in, along the radial direction
    headroom_deg: float = 8.0  # J3/J4 and THJ4/THJ5 kept this far inside their limits
    settle_s: float = 0.6  # simulated time the hand settles against the cap under the squeeze
    max_iterations: int = 300
    tolerance_mm: float = 0.2

    def __post_init__(self) -> None:
        """Every field within `GRASP_RANGES`: a NaN or huge value would reach MuJoCo's kinematics."""
        for name, (lo, hi) in GRASP_RANGES.items():
            if name == "max_iterations":
                validate.whole(self.max_iterations, name, int(lo), int(hi))
            else:
                validate.number(getattr(self, name), name, lo, hi)


#: The range of each `GraspParams` field: wide around the defaults, but a fingertip target stays
#: within a few cm of the rim, angles within one turn, the IK runs at least once and ends.
GRASP_RANGES: dict[str, tuple[float, float]] = {
    "middle_angle_deg": (-360.0, 360.0),
    "finger_spacing_mm": (1.0, 100.0),
    "max_finger_spread_deg": (1.0, 180.0),
    "thumb_offset_deg": (-360.0, 360.0),
    "tip_gap_mm": (-10.0, 25.0),
    "tip_depth_mm": (-25.0, 50.0),
    "pad_tilt_deg": (-90.0, 90.0),
    "thumb_pad_tilt_deg": (-90.0, 90.0),
    "squeeze_mm": (-10.0, 25.0),
    "headroom_deg": (0.0, 45.0),
    "settle_s": (0.0, 10.0),
    "max_iterations": (1, 10_000),
    "tolerance_mm": (1e-3, 10.0),
}


@dataclass
class PregraspResult:
    """The pre-grasp state and how the solve went."""

    qpos: np.ndarray  # settled pre-grasp (cap angle 0)
    ctrl: np.ndarray  # actuator targets of the squeeze
    ik_qpos: np.ndarray  # IK pose before settling (gap `tip_gap_mm` to the rim)
    rim_angles_deg: dict[str, float]
    tip_error_mm: dict[str, float]  # IK fingertip residual per digit
    iterations: int  # mink iterations over all passes
    solve_time_s: float
    extra: dict[str, float] = field(default_factory=dict)


def rim_angles(params: GraspParams, radius_m: float) -> dict[str, float]:
    """Rim angle (deg) of each grasping digit for a cap of `radius_m`."""
    spread = min(np.degrees(params.finger_spacing_mm / 1000.0 / radius_m), params.max_finger_spread_deg)
    mid = params.middle_angle_deg
    return {
        "middle": mid,
        "first": mid + spread,
        "ring": mid - spread,
        "thumb": mid + 180.0 + params.thumb_offset_deg,
    }


class JointEqualityTask(mink.Task):
    """Rows q[a] - q[b] = 0 for pairs of hinge joints (mink has no tendon couplings)."""

    def __init__(self, model: mujoco.MjModel, pairs: list[tuple[int, int]]):
        super().__init__(cost=np.ones(len(pairs)), gain=1.0)
        self._qpos = [(model.jnt_qposadr[a], model.jnt_qposadr[b]) for a, b in pairs]
        self._jac = np.zeros((len(pairs), model.nv))
        for row, (a, b) in enumerate(pairs):
            self._jac[row, model.jnt_dofadr[a]] = 1.0
            self._jac[row, model.jnt_dofadr[b]] = -1.0

    def compute_error(self, configuration: mink.Configuration) -> np.ndarray:
        q = configuration.q
        return np.array([q[a] - q[b] for a, b in self._qpos])

    def compute_jacobian(self, configuration: mink.Configuration) -> np.ndarray:
        return self._jac


def _jid(model: mujoco.MjModel, name: str) -> int:
    return model.joint(name).id


def _rest_posture(model: mujoco.MjModel) -> np.ndarray:
    """A relaxed hand: fingers half flexed, little finger curled away, thumb forward; clipped to range."""
    q = model.qpos0.copy()
    deg = np.radians
    wanted = {}
    for code in ("FF", "MF", "RF"):
        wanted |= {
            f"rh_{code}J4": 0.0,
            f"rh_{code}J3": deg(45),
            f"rh_{code}J2": deg(35),
            f"rh_{code}J1": deg(35),
        }
    wanted |= {"rh_LFJ5": 0.0, "rh_LFJ4": 0.0, "rh_LFJ3": deg(60), "rh_LFJ2": deg(80), "rh_LFJ1": deg(80)}
    wanted |= {"rh_THJ5": deg(55), "rh_THJ4": deg(65), "rh_THJ3": 0.0, "rh_THJ2": 0.0, "rh_THJ1": deg(20)}
    for code in ("FF", "MF", "RF", "LF"):
        if model.jnt_stiffness[_jid(model, f"rh_{code}J1")] > 0:  # J2-first coupling: J1 rests on its stop
            wanted[f"rh_{code}J2"] += wanted[f"rh_{code}J1"]
            wanted[f"rh_{code}J1"] = 0.0
    for name, value in wanted.items():
        j = _jid(model, name)
        lo, hi = model.jnt_range[j]
        q[model.jnt_qposadr[j]] = np.clip(value, lo, hi)
    return q


def _distal_coupling(model: mujoco.MjModel) -> tuple[list[int], list[tuple[int, int]]]:
    """How the IK keeps each finger's J1 consistent with the hand's J0 = J1 + J2 drive.

    A J1 with a return spring (the real hand's J2-first coupling) rests extended on its
    stop below J0 = 90 deg, so the IK holds it there; a J1 without one shares the tendon
    torque with J2, so the IK keeps J1 = J2. Returns (J1 joints held still, (J1, J2) pairs).
    """
    sprung, pairs = [], []
    for code in ("FF", "MF", "RF", "LF"):
        j1, j2 = _jid(model, f"rh_{code}J1"), _jid(model, f"rh_{code}J2")
        if model.jnt_stiffness[j1] > 0:
            sprung.append(j1)
        else:
            pairs.append((j1, j2))
    return sprung, pairs


def _ik_model(model: mujoco.MjModel, headroom: float) -> mujoco.MjModel:
    """A copy of the model whose MCP/abduction limits are narrowed by `headroom` rad."""
    m = copy.copy(model)
    for code in ("FF", "MF", "RF", "LF"):
        for n in (3, 4):
            j = _jid(m, f"rh_{code}J{n}")
            _shrink(m, j, headroom)
    for name in ("rh_THJ4", "rh_THJ5"):
        _shrink(m, _jid(m, name), headroom)
    return m


def _shrink(m: mujoco.MjModel, j: int, headroom: float) -> None:
    lo, hi = m.jnt_range[j]
    margin = min(headroom, 0.25 * (hi - lo))
    m.jnt_range[j] = (lo + margin, hi - margin)


def _pad_normal_local(model: mujoco.MjModel, data: mujoco.MjData, site: int, distal_joint: int) -> np.ndarray:
    """In the tip site's frame, the direction the tip moves when the distal joint flexes (the pad normal)."""
    axis = data.xaxis[distal_joint]
    lever = data.site_xpos[site] - data.xanchor[distal_joint]
    normal = np.cross(axis, lever)
    normal /= np.linalg.norm(normal)
    return data.site_xmat[site].reshape(3, 3).T @ normal


#: Digit pairs kept apart in the IK (neighbours touch first when the fingers converge on a small cap).
NEIGHBOURS = (("first", "middle"), ("middle", "ring"), ("ring", "little"), ("thumb", "first"))


def _collision_limit(
    model: mujoco.MjModel, digit_joints: Mapping[str, Sequence[int]], cap_geom: int
) -> mink.CollisionAvoidanceLimit:
    """Keep neighbouring digits apart, and the fingers' links other than their tips off the cap."""
    links: dict[str, list[int]] = {}
    for finger, joints in digit_joints.items():
        bodies = {int(model.jnt_bodyid[j]) for j in joints}
        links[finger] = [g for b in sorted(bodies) for g in _digit_geoms(model, b)]
    pairs = [(links[a], links[b]) for a, b in NEIGHBOURS]
    for finger in ("first", "middle", "ring", "little"):  # the thumb may lean on the cap with any link
        distal = model.body(distal_body_name(finger)).id
        proximal = [g for g in links[finger] if model.geom_bodyid[g] != distal]
        pairs.append((proximal, [cap_geom]))
    return mink.CollisionAvoidanceLimit(
        model, pairs, minimum_distance_from_collisions=0.001, collision_detection_distance=0.01
    )


def _digit_geoms(model: mujoco.MjModel, body: int) -> list[int]:
    return [
        g
        for g in range(model.ngeom)
        if model.geom_bodyid[g] == body and (model.geom_contype[g] or model.geom_conaffinity[g])
    ]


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


def _settle(
    model: mujoco.MjModel, qpos: np.ndarray, ctrl: np.ndarray, duration: float, cap_joint: int
) -> np.ndarray:
    """Let the hand close on the cap under `ctrl`; the cap angle is zeroed after (it is axisymmetric)."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    data.ctrl[:] = ctrl
    for _ in range(int(round(duration / model.opt.timestep))):
        mujoco.mj_step(model, data)
    if not np.all(np.isfinite(data.qpos)):
        raise GistSimError("the pre-grasp went unstable while settling: try a smaller squeeze_mm")
    settled = data.qpos.copy()
    settled[model.jnt_qposadr[cap_joint]] = 0.0
    return settled
