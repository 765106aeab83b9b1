"""Blow-ups MuJoCo does not warn about are errors, and healthy rollouts of all four caps are not."""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest

from gist_sim import replay
from gist_sim import scene as scenes
from gist_sim.errors import GistSimError
from gist_sim.policy import scene_controls
from gist_sim.refine import load_refined, recorded_trial
from gist_sim.sim import BLOW_UP, BlowUpCheck, StateLayout, blow_up, rollout


@pytest.fixture(scope="module")
def cap3() -> scenes.Scene:
    return scenes.load(cap=3)


def _replay_controls(scene: scenes.Scene, cap: int):
    refined = load_refined(replay.refined_path(cap))
    return scene_controls(scene, recorded_trial(refined.record).executed, refined.magnitudes)


@pytest.mark.parametrize(
    ("timestep", "message"),
    [
        (0.5, "must be <= 0.01 s, got 0.5"),  # the case: thousands of degrees, no error
        (0.05, "must be <= 0.01 s, got 0.05"),  # 375 deg with nothing out of bounds
        (0.0, "must be >= 1e-05 s, got 0.0"),  # a ZeroDivisionError
        (-0.002, "must be >= 1e-05 s, got -0.002"),  # MuJoCo warnings and MUJOCO_LOG.TXT first
    ],
)
def test_a_timestep_out_of_range_is_refused_before_any_step(
    cap3: scenes.Scene, timestep: float, message: str, tmp_path, monkeypatch
) -> None:
    monkeypatch.chdir(tmp_path)
    model = copy.deepcopy(cap3.model)
    model.opt.timestep = timestep
    odd = dataclasses.replace(cap3, model=model)
    with pytest.raises(GistSimError, match=f"^the model's opt.timestep {message}$"):
        scene_controls(odd, replay.load_trial(3).executed, replay.choose_magnitudes(3).magnitudes)
    with pytest.raises(GistSimError, match=f"^scene 0: the model's opt.timestep {message}$"):
        rollout(odd, _replay_controls(cap3, 3))
    assert list(tmp_path.iterdir()) == []  # nothing stepped: no MUJOCO_LOG.TXT


@pytest.mark.parametrize("cap", [1, 2, 3, 4])
def test_healthy_rollouts_stay_far_inside_the_bounds(cap: int) -> None:
    scene = scenes.load(cap=cap)
    result = rollout(scene, _replay_controls(scene, cap))
    assert 80.0 < result.rotation_deg < 100.0  # the committed refinement, unchanged
    qvel = result.states[:, result.layout.qvel]
    assert np.abs(qvel).max() < BLOW_UP.speed / 20  # a twentieth of the bound at most
    assert np.abs(np.diff(result.qpos, axis=0)).max() < BLOW_UP.step / 20


def _states(scene: scenes.Scene, steps: int = 100) -> tuple[np.ndarray, StateLayout]:
    result = rollout(scene, _replay_controls(scene, 3))
    return result.states[:steps].copy(), result.layout


@pytest.mark.parametrize(
    ("change", "row", "named"),
    [
        ("speed", 6, "speed 600/s (bound 500/s)"),
        ("step", 6, "motion in one step 2 (bound 1)"),
        ("overshoot", 4, "overshoot of its range 1.2 (bound 1)"),  # 0.3 a step: no jump
        ("cap", 73, "the cap angle 3650 deg (bound 3600 deg)"),  # 50 deg a step: no jump
    ],
)
def test_blow_up_names_the_quantity_the_joint_and_the_time(cap3: scenes.Scene, change: str, row: int,
                                                           named: str) -> None:  # fmt: skip
    states, layout = _states(cap3)
    model = cap3.model
    assert blow_up(model, states, layout, cap3.cap_qpos_index) is None
    joint = 3  # a limited finger hinge
    qpos_col = layout.qpos.start + model.jnt_qposadr[joint]
    ramp = np.arange(len(states), dtype=float)
    if change == "speed":
        states[6, layout.qvel.start + model.jnt_dofadr[joint]] = 600.0
    elif change == "step":
        states[6:, qpos_col] += 2.0
    elif change == "overshoot":
        states[:, qpos_col] = model.jnt_range[joint, 1] + 0.3 * ramp
    else:
        states[:, layout.qpos.start + cap3.cap_qpos_index] = np.radians(50.0 * ramp)
    message = blow_up(model, states, layout, cap3.cap_qpos_index)
    assert message is not None and named in message, message
    assert message.startswith(f"blew up at t = {row * model.opt.timestep:.3f} s (step {row}): ")
    if change != "cap":
        assert f"joint {model.joint(joint).name} " in message


@pytest.mark.filterwarnings("ignore:invalid value encountered in subtract:RuntimeWarning")  # inf - inf
def test_the_per_tick_check_agrees_with_the_explained_one(cap3: scenes.Scene) -> None:
    """`BlowUpCheck.within` (the environment's every-tick test) passes exactly the single states in
    which `BlowUpCheck.__call__` finds nothing, on states just inside and just past each bound, and
    fails non-finite ones."""
    model, cap = cap3.model, cap3.cap_qpos_index
    check = BlowUpCheck.of(model, cap)
    layout = StateLayout.of(model)
    rng = np.random.default_rng(5)
    verdicts = []
    for _ in range(300):
        state = np.zeros(layout.size)
        qpos = np.zeros(model.nq)
        j = check.limited_qpos
        qpos[j] = rng.uniform(check.low - 0.99, check.high + 0.99)  # the overshoot bound is 1 rad
        qpos[cap] = np.radians(rng.uniform(-3590.0, 3590.0))
        qvel = rng.uniform(-499.0, 499.0, model.nv)
        past = rng.integers(4)  # 0: nothing past a bound; else one range, the cap angle or one speed
        if past == 1:
            k = rng.integers(len(j))
            qpos[j[k]] = rng.choice([check.low[k] - 1.01, check.high[k] + 1.01])
        elif past == 2:
            qpos[cap] = np.radians(rng.choice([-3610.0, 3610.0]))
        elif past == 3:
            qvel[rng.integers(model.nv)] = rng.choice([-501.0, 501.0])
        state[layout.qpos], state[layout.qvel] = qpos, qvel
        within = check.within(qpos, qvel)
        assert within == (check(state[None], layout) is None)
        assert within == (past == 0)
        verdicts.append(within)
    assert 0 < sum(verdicts) < len(verdicts)
    for bad in (np.nan, np.inf, -np.inf):
        for coordinate in (int(check.limited_qpos[0]), cap):
            qpos = np.zeros(model.nq)
            qpos[coordinate] = bad
            assert not check.within(qpos, np.zeros(model.nv))
