"""Batched rollouts: batch equals single, determinism, equality with a plain mj_step loop, the
measurements (contacts, slip, penetration) and the instability error."""

from __future__ import annotations

import copy
import dataclasses

import mujoco
import numpy as np
import pytest

from gist_sim import scene as scenes
from gist_sim.errors import GistSimError
from gist_sim.glove import FINGERS
from gist_sim.policy import ControlSequence, StepMagnitudes, build_controls
from gist_sim.sim import Simulator, rollout, surface_slip_mm


@pytest.fixture(scope="module")
def scene() -> scenes.Scene:
    return scenes.load(cap=3)


def _controls(scene: scenes.Scene, motions: dict[str, int], ticks: int, quanta: int = 10) -> ControlSequence:
    per_tick = np.array([[motions.get(f, 9) for f in FINGERS]] * ticks)
    m = scene.model
    return build_controls(
        per_tick, StepMagnitudes.uniform(quanta), scene.finger_groups, scene.pregrasp_ctrl,
        m.actuator_ctrlrange, m.opt.timestep,
    )  # fmt: skip


TWIST = {"thumb": 7, "first": 5, "middle": 2, "ring": 1}


def test_rollout_equals_a_plain_mj_step_loop(scene: scenes.Scene) -> None:
    controls = _controls(scene, TWIST, 15)
    result = rollout(scene, controls)
    data = mujoco.MjData(scene.model)
    scene.reset(data)
    for row in controls.ctrl:
        data.ctrl[:] = row
        mujoco.mj_step(scene.model, data)
    np.testing.assert_array_equal(result.qpos[-1], data.qpos)
    assert result.rotation_deg == scene.cap_angle(data)
    assert result.steps == controls.nstep == 150 and result.sim_time_s == pytest.approx(0.3)
    np.testing.assert_allclose(result.time_s[-1], 0.3)


def test_batch_on_two_threads_equals_single_rollouts_and_pads_shorter_sequences(scene: scenes.Scene) -> None:
    batch = [
        _controls(scene, TWIST, 20),
        _controls(scene, {"first": 5}, 12, quanta=4),
        _controls(scene, TWIST, 20, 6),
    ]
    with Simulator(scene, nthread=2) as simulator:
        together = simulator.run(batch)
        again = simulator.run(batch[::-1])[::-1]
    for controls, batched, repeated in zip(batch, together, again, strict=True):
        alone = rollout(scene, controls)
        np.testing.assert_array_equal(batched.states, alone.states)
        np.testing.assert_array_equal(repeated.states, alone.states)
        assert batched.steps == controls.nstep
    assert together[0].rotation_deg != together[2].rotation_deg  # different inputs, different outcomes


def test_same_inputs_give_the_same_angle(scene: scenes.Scene) -> None:
    controls = _controls(scene, TWIST, 25)
    first, second = rollout(scene, controls), rollout(scene, controls)
    assert abs(first.rotation_deg - second.rotation_deg) <= 1e-9
    assert first.rotation_deg != 0.0


def test_holding_the_pregrasp_keeps_the_cap_still_in_the_grasp(scene: scenes.Scene) -> None:
    result = rollout(scene, _controls(scene, {}, 50))
    assert abs(result.rotation_deg) < 0.5
    assert len(result.holding) >= 2
    assert all(slip < 1.0 for slip in result.slip_mm.values())
    assert 0.0 < result.max_penetration_mm < 2.0
    assert result.warnings == {}
    assert result.clipped == {f: {"flexion": 0, "v3": 0, "v4": 0} for f in FINGERS}
    assert result.summary()["contacts"]["tips"] == list(result.holding)


def test_slip_is_arc_length_over_the_cap_surface() -> None:
    r = 0.0275
    start = np.array([r, 0.0, 0.01])
    turned = np.array([r * np.cos(0.2), r * np.sin(0.2), 0.01])
    assert surface_slip_mm(start, turned, r) == pytest.approx(1000 * r * 0.2)
    assert surface_slip_mm(start, 1.1 * start * [1, 1, 0] + [0, 0, 0.01], r) == pytest.approx(
        0.0
    )  # radial only
    assert surface_slip_mm(start, start + [0, 0, 0.002], r) == pytest.approx(2.0)


def test_an_unstable_rollout_raises_a_clear_error(scene: scenes.Scene) -> None:
    model = copy.deepcopy(scene.model)
    model.actuator_gainprm[:, 0] *= 1e7  # absurdly stiff servos: the explicit part of the step diverges
    model.actuator_biasprm[:, 1] *= 1e7
    model.actuator_forcelimited[:] = 0
    model.opt.timestep = 0.01
    unstable = dataclasses.replace(scene, model=model)
    with pytest.raises(GistSimError, match=r"rollout 0 went unstable at t = .* s .*MuJoCo"):
        rollout(unstable, _controls(unstable, TWIST, 10))


def test_control_width_is_checked(scene: scenes.Scene) -> None:
    wrong = ControlSequence(np.zeros((10, 3)), np.full((1, 5), 9), np.zeros((5, 3), dtype=int), 10)
    with pytest.raises(GistSimError, match="expected"):
        rollout(scene, wrong)


def test_a_simulator_refuses_a_scene_of_another_model(scene: scenes.Scene) -> None:
    """Its MjData belong to its own scene's model: the Menagerie hand's scene run on a project-hand
    simulator went unstable and was reported as a bug. A model with one more geom is refused."""
    spec = mujoco.MjSpec.from_string(
        '<mujoco><worldbody><geom size="0.01"/><geom size="0.01" pos="1 0 0"/></worldbody></mujoco>'
    )
    other = dataclasses.replace(scene, model=spec.compile())
    controls = _controls(scene, TWIST, 10)
    with Simulator(scene, nthread=1) as simulator:
        with pytest.raises(GistSimError, match=r"scene 0 is another model \(nq 0 \(not"):
            simulator.run([controls], scenes=[other])
        with pytest.raises(GistSimError, match="is another model"):  # not retried as an unstable rollout
            simulator.run_each([controls], [other])
        assert simulator.run([controls], scenes=[scene])[0].steps > 0  # its own scene still runs
