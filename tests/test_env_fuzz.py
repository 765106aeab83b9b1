"""gist_sim.env under an RL user's abuse: bad actions and options, the order of calls, seeding,
observations against their spaces on every tick, instabilities, vectorised Gymnasium envs."""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
import pytest

from gist_sim.env import OUTCOMES, CapTask, cap_environment
from gist_sim.errors import GistSimError


@pytest.fixture(scope="module")
def env3():
    return cap_environment(3, time_limit_s=0.1)


def _state(env) -> bytes:
    return env.physics.data.qpos.tobytes() + env.physics.data.ctrl.tobytes()


@pytest.mark.parametrize(
    ("action", "message"),
    [
        (None, "got NoneType of dtype object"),
        ("abc", "got str of dtype <U3"),
        ({"thumb": 1.0}, "got dict of dtype object"),
        ([[0.0, 0.0], [0.0]], "got a ragged list"),
        (np.zeros((5, 3)) + 1j, "got ndarray of dtype complex128"),  # was: imaginary part dropped
        (np.zeros(15), r"got shape \(15,\)"),
        (0.0, r"got shape \(\)"),
        (np.where(np.eye(5, 3) > 0, np.nan, 0.0), r"got 3 NaN or inf, the first at \(0, 0\)"),
        (np.full((5, 3), -np.inf), r"got 15 NaN or inf"),
    ],
)
def test_a_bad_action_is_one_line_and_leaves_the_episode_as_it_was(env3, action, message: str) -> None:
    env3.reset()
    before = _state(env3)
    with pytest.raises(
        GistSimError, match=r"^an action must be \(5, 3\) finite numbers \(group_steps_deg\), " + message
    ):
        env3.step(action)
    assert _state(env3) == before and env3.outcome is None


def test_lists_ints_and_float32_act_as_their_float64_values(env3) -> None:
    step = np.zeros((5, 3))
    step[1, 0] = 2.0  # 2 deg of the first finger's flexion: exact in float32 and as an int
    results = []
    for action in (step, step.tolist(), step.astype(np.int64), step.astype(np.float32)):
        env3.reset()
        env3.step(action)
        results.append(_state(env3))
    assert results[0] == results[1] == results[2] == results[3]


@pytest.mark.parametrize(
    ("option", "message"),
    [
        ({"target_deg": 0.0}, "target_deg must be > 0 deg, got 0.0"),  # was: ZeroDivisionError
        (
            {"target_deg": math.inf},
            r"target_deg must be a finite number \(deg\), got inf",
        ),  # was: NaN rewards
        ({"tolerance_deg": -1.0}, "tolerance_deg must be >= 0 deg, got -1.0"),
        ({"settle_deg_s": math.nan}, r"settle_deg_s must be a finite number \(deg/s\), got nan"),
        ({"min_digits": 6}, r"min_digits must be a whole number in \[0, 5\], got 6"),
        (
            {"lost_grasp_s": math.nan},
            r"lost_grasp_s must be a finite number \(s\), got nan",
        ),  # was: ValueError
        ({"end_at_target": "no"}, "end_at_target must be true or false, got 'no'"),
        ({"max_step_deg": "2"}, r"max_step_deg must be a finite number \(deg\), got '2'"),
    ],
)
def test_a_bad_task_option_is_one_line(env3, option: dict, message: str) -> None:
    with pytest.raises(GistSimError, match=f"^{message}$"):
        CapTask(env3.scene, **option)


def test_a_bad_environment_option_is_one_line() -> None:
    with pytest.raises(
        GistSimError, match=r"^unknown environment option\(s\) max_steps; choose from max_step_deg, "
    ):
        cap_environment(3, max_steps=2.0)
    with pytest.raises(
        GistSimError, match=r"^time_limit_s \(at least one tick\) must be a finite number \(s\), got '1'$"
    ):
        cap_environment(3, time_limit_s="1")


def test_an_unstable_scene_ends_the_episode_and_the_next_reset_works(env3) -> None:
    model = copy.deepcopy(env3.scene.model)  # position servos 10^4 times stiffer, no force limit
    model.actuator_gainprm[:, 0] *= 1e4
    model.actuator_biasprm[:, 1] *= 1e4
    model.actuator_forcelimited[:] = 0
    env = cap_environment(
        3, scene=dataclasses.replace(env3.scene, model=model), time_limit_s=1.2, min_digits=0
    )
    spec = env.action_spec()
    for _ in range(2):  # the second episode starts from a clean pre-grasp
        timestep = env.reset()
        assert timestep.observation["cap_angle_deg"][0] == pytest.approx(0.0, abs=1e-6)
        ticks = 0
        while not timestep.last():  # every group's largest step, alternating in sign each tick
            timestep = env.step(spec.maximum if ticks % 2 else spec.minimum)
            ticks += 1
        assert env.outcome == "unstable" and timestep.discount == 0.0, env.message
        assert env.message.startswith("MuJoCo mjWARN_BADQACC in the tick from t = ") and ticks < 60
        assert float(env.message.split("t = ")[1].split()[0]) == pytest.approx((ticks - 1) * 0.02)
        assert math.isfinite(timestep.reward)
        assert all(np.isfinite(v).all() for v in timestep.observation.values())


@pytest.fixture(scope="module")
def gymnasium():
    return pytest.importorskip("gymnasium")


def _random_episode(env, seed: int) -> list:
    """Every observation and reward of one seeded random episode (at most 10 ticks), each checked
    against the environment's spaces."""
    obs, info = env.reset(seed=seed)
    env.action_space.seed(seed)
    out = [obs]
    assert env.observation_space.contains(obs) and info["outcome"] is None
    for _ in range(10):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample() * 0.05)
        assert env.observation_space.contains(obs), {
            k: v
            for k, v in obs.items()
            if k not in env.observation_space or not env.observation_space[k].contains(v)
        }
        assert type(reward) is float and math.isfinite(reward)
        assert type(terminated) is bool and type(truncated) is bool
        out += [obs, reward]
        if terminated or truncated:
            assert info["outcome"] in OUTCOMES and truncated == (info["outcome"] == "time limit")
            break
        assert info["outcome"] is None
    return out


def _same(a: list, b: list) -> bool:
    """Bit for bit: every observation array's bytes and every reward."""
    pairs = list(zip(a, b, strict=True))
    return all(
        x.keys() == y.keys() and all(x[k].tobytes() == y[k].tobytes() for k in x)
        if isinstance(x, dict)
        else x == y
        for x, y in pairs
    )


@pytest.mark.parametrize(("action", "where"), [("steps", {"cap": 3}), ("targets", {"cap_diameter": 25.0})])
def test_gymnasium_episodes_are_in_their_spaces_and_repeat_bit_for_bit(
    gymnasium, action: str, where: dict
) -> None:
    first, second = (
        gymnasium.make("gist_sim/CapUnscrew-v0", action=action, time_limit_s=0.2, **where) for _ in range(2)
    )
    run = _random_episode(first, seed=4)
    assert _same(run, _random_episode(second, seed=4))  # another instance
    assert _same(run, _random_episode(first, seed=4))  # another reset of the same one
    assert not _same(run, _random_episode(first, seed=5))  # another seed samples other actions


def test_gymnasium_step_and_render_out_of_order_are_one_line(gymnasium) -> None:
    env = gymnasium.make(
        "gist_sim/CapUnscrew-v0", cap=3, time_limit_s=0.04, render_mode="rgb_array"
    ).unwrapped
    with pytest.raises(GistSimError, match=r"^no episode yet: call reset\(\) before step\(\)$"):
        env.step(np.zeros((5, 3)))
    with pytest.raises(GistSimError, match=r"^no episode yet: call reset\(\) before render\(\)$"):
        env.render()  # was: a black frame of the unreset physics
    env.reset(seed=0)
    first = env.render()
    assert first.shape == (480, 640, 3) and first.dtype == np.uint8 and first.max() > 0
    truncated = False
    while not truncated:
        _, _, terminated, truncated, _ = env.step(np.zeros((5, 3)))
        assert not terminated
    assert env.render().shape == first.shape  # the last frame of an ended episode is still there
    with pytest.raises(
        GistSimError, match=r"^the episode ended \(time limit: 0.040 s simulated\): call reset\(\)"
    ):
        env.step(np.zeros((5, 3)))  # was: TypeError from float(None), dm_env's reward after its auto-reset
    env.close()
    env.close()  # twice: nothing left to close
    env.reset()
    assert np.array_equal(env.render(), first)  # a new renderer after close


def test_gymnasium_env_pickles_and_copies_after_rendering(gymnasium) -> None:
    import pickle

    env = gymnasium.make("gist_sim/CapUnscrew-v0", cap=3, time_limit_s=0.2, render_mode="rgb_array").unwrapped
    env.reset(seed=0)
    frame = env.render()  # was: TypeError, cannot pickle 'mujoco._structs.MjvCamera' object
    env.step(np.ones((5, 3)))
    twins = [pickle.loads(pickle.dumps(env)), copy.deepcopy(env)]
    ahead = [env.step(np.full((5, 3), 0.5))[0]["joint_pos"].tobytes() for _ in range(3)]
    for twin in twins:  # mid-episode copies go on bit for bit
        assert [twin.step(np.full((5, 3), 0.5))[0]["joint_pos"].tobytes() for _ in range(3)] == ahead
        twin.reset()
        assert np.array_equal(twin.render(), frame)
    with pytest.raises(GistSimError, match=r"^reset\(\) takes no options, got \['cap'\]"):
        env.reset(options={"cap": 2})  # was: silently ignored


@pytest.mark.parametrize("vector", ["SyncVectorEnv", "AsyncVectorEnv"])
def test_vectorised_envs_run_through_an_autoreset(gymnasium, vector: str) -> None:
    import gymnasium.vector

    def make():
        return gymnasium.make("gist_sim/CapUnscrew-v0", cap=3, time_limit_s=0.04)

    envs = getattr(gymnasium.vector, vector)([make, make])
    try:
        obs, _ = envs.reset(seed=0)
        ended = []
        for _ in range(4):  # 2 ticks, the autoreset tick, 1 tick of the next episode
            obs, reward, terminated, truncated, info = envs.step(np.zeros((2, 5, 3)))
            assert envs.observation_space.contains(obs) and np.isfinite(reward).all()
            ended.append(bool(truncated.all()))
    finally:
        envs.close()
    assert ended == [False, True, False, False]
