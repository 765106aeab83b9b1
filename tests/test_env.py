"""gist_sim.env: dm_env conformance, Gymnasium's checker, the gist agent against the replay, episode ends."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import unittest
from pathlib import Path

import numpy as np
import pytest
from dm_env import test_utils
from test_cli_safety import script

from gist_sim.env import GistAgent, cap_environment, run_episode
from gist_sim.errors import GistSimError
from gist_sim.glove import FINGERS
from gist_sim.paths import HAND_XML, REPO_ROOT
from gist_sim.refine import load_refined, recorded_trial
from gist_sim.replay import refined_path, replay
from gist_sim.scene import SceneVariation, build, cap_spec

QUIET = {"progress": False, "notify": lambda message: None, "controls": False}


@pytest.fixture(scope="module")
def env3():
    return cap_environment(3, time_limit_s=0.2)


class TestDmEnvConformance(test_utils.EnvironmentTestMixin, unittest.TestCase):
    """dm_env's own checks (specs against every timestep, reset and step order) with random actions."""

    def make_object_under_test(self):
        return cap_environment(3, time_limit_s=0.1)

    def make_action_sequence(self):  # short episodes: 3 of 5 ticks each
        spec = self.environment.action_spec()
        rng = np.random.default_rng(0)
        for _ in range(15):
            yield rng.uniform(spec.minimum, spec.maximum) * 0.02


@pytest.mark.parametrize("time_scale", [1.0, 2.0])
def test_by_default_an_episode_lasts_as_long_as_the_gist_agents_replay(time_scale: float) -> None:
    """The default time limit is the timing's stroke (times its scale) and hold: 110 ticks at the
    default timing, 160 with the stroke stretched twofold (it was a fixed 2 s: 100 ticks)."""
    policy = load_refined(refined_path(3))
    timing = dataclasses.replace(policy.timing, time_scale=time_scale)
    agent = GistAgent.from_gist(recorded_trial(policy.record).executed, policy.magnitudes, timing)
    env = cap_environment(3, end_at_target=False, timing=timing)
    timesteps = run_episode(env, agent)
    assert len(timesteps) - 1 == round(agent.duration_s / timing.tick_s) == {1.0: 110, 2.0: 160}[time_scale]
    assert env.outcome == "time limit"


@pytest.mark.parametrize("cap", [1, 2, 3, 4])
def test_gist_agent_through_the_env_gives_the_replays_rotation(cap: int) -> None:
    replayed = replay(cap=cap, **QUIET)
    agent = GistAgent.for_cap(cap)
    env = cap_environment(cap, end_at_target=False, time_limit_s=agent.duration_s)
    timesteps = run_episode(env, agent)
    angles = np.array([t.observation["cap_angle_deg"][0] for t in timesteps])
    assert len(timesteps) - 1 == agent.ticks == replayed.rotation.steps // 10
    assert angles[-1] == pytest.approx(replayed.rotation_deg, abs=1e-9)
    np.testing.assert_allclose(angles, replayed.rotation.cap_angle_deg[::10], rtol=0, atol=1e-9)
    assert env.outcome == "time limit" and timesteps[-1].discount == 1.0


@pytest.mark.parametrize("where", ["50 mm cap", "Menagerie hand"])
def test_gist_agent_equals_the_replay_at_any_size_and_on_either_hand(where: str, request) -> None:
    options: dict = {"cap_diameter": 50.0}
    if where == "Menagerie hand":
        options = {"hand_xml": request.getfixturevalue("shared") / "menagerie_shadow_hand" / "right_hand.xml"}
    agent = GistAgent.for_cap(3, cap_diameter=options.get("cap_diameter"))
    env = cap_environment(3, end_at_target=False, time_limit_s=agent.duration_s, **options)
    angle = run_episode(env, agent)[-1].observation["cap_angle_deg"][0]
    assert env.scene.cap.diameter_mm == options.get("cap_diameter", 55.0)  # cap 3's, or the one asked for
    assert env.scene.hand_xml.resolve() == Path(options.get("hand_xml", HAND_XML)).resolve()
    assert angle == pytest.approx(replay(cap=3, **options, **QUIET).rotation_deg, abs=1e-9)


def test_episode_ends_at_the_target() -> None:
    agent = GistAgent.for_cap(1)  # the replay turns cap 1 by 91.0 deg
    env = cap_environment(1, time_limit_s=agent.duration_s)
    timesteps = run_episode(env, agent)
    last = timesteps[-1]
    assert env.outcome == "target" and last.discount == 0.0, env.message
    assert abs(last.observation["cap_angle_deg"][0] - 90.0) <= 5.0
    assert len(timesteps) - 1 <= agent.ticks
    rewards = sum(t.reward for t in timesteps[1:])
    assert rewards == pytest.approx(1.0 - abs(90.0 - last.observation["cap_angle_deg"][0]) / 90.0)


def test_touching_is_the_scenes_distal_contact_on_every_tick() -> None:
    """The observation's per-digit lookup agrees with `Scene.cap_contacts`, which walks the contacts
    body by body, on every tick of cap 1's replay (fingers arrive, leave and slide on the cap)."""
    agent = GistAgent.for_cap(1)
    env = cap_environment(1, end_at_target=False, time_limit_s=agent.duration_s)
    timestep, seen = env.reset(), set()
    while True:
        distal = env.scene.cap_contacts(env.physics.data).distal
        expected = [float(distal[f]) for f in FINGERS]
        assert timestep.observation["touching"].tolist() == expected
        seen.add(tuple(expected))
        if timestep.last():
            break
        timestep = env.step(agent.step(timestep))
    assert len(seen) >= 2  # the test saw the set of touching digits change


def test_opening_the_hand_ends_the_episode_on_a_lost_grasp() -> None:
    env = cap_environment(3, action="targets", time_limit_s=1.0)
    timestep = env.reset()
    assert timestep.observation["touching"].sum() >= 2
    low = env.action_spec().minimum  # every joint to the open (low) end of its range
    while not timestep.last():
        timestep = env.step(low)
    assert env.outcome == "lost grasp" and timestep.discount == 0.0, env.message
    assert timestep.observation["touching"].sum() == 0
    assert env.info()["holding"] == ()


def test_a_cap_at_the_target_with_no_digit_on_it_is_no_success() -> None:
    """A cap knocked to 90 deg with the hand open ended the episode as "target" (return ~1), found
    by a review with random actions; the target asks the cap held too. Here the hand is mounted
    6 cm too high to reach the cap, and the target is the cap's start (1 +- 5 deg)."""
    scene = build(cap_spec(3), None, SceneVariation(mount_offset=(0.0, 0.0, 0.06)))
    assert scene.pregrasp_off_cap() == ("thumb", "first", "middle", "ring")
    env = cap_environment(3, scene=scene, target_deg=1.0, min_digits=0, time_limit_s=0.1)
    env.reset()
    timestep = env.step(np.zeros(env.action_spec().shape))
    assert abs(env.info()["cap_angle_deg"] - 1.0) <= 5.0 and env.info()["holding"] == ()
    assert env.outcome is None and not timestep.last(), env.message
    with pytest.raises(GistSimError, match="a given scene has its hand and cap"):
        cap_environment(3, scene=scene, cap_diameter=70.0)  # it built the 55 mm scene without a word
    held = cap_environment(3, target_deg=1.0, time_limit_s=0.1)  # the pre-grasp holds it: success
    held.reset()
    held.step(np.zeros(held.action_spec().shape))
    assert held.outcome == "target" and held.message.endswith("held by 4"), held.message


def test_an_instability_ends_the_episode_and_says_what(env3) -> None:
    env3.reset()
    env3.physics.data.qpos[env3.task.observer.cap_qpos] = np.radians(4000.0)  # past BlowUpBounds' ten turns
    timestep = env3.step(np.zeros((5, 3)))
    assert env3.outcome == "unstable" and timestep.last() and timestep.discount == 0.0
    assert env3.message == "blew up in the tick from t = 0.000 s: the cap angle 4000 deg (bound 3600 deg)"
    assert timestep.reward == pytest.approx(0.0, abs=1e-12)  # it was -43.4: the angle's 4000 deg as progress
    env3.reset()
    env3.physics.data.qvel[0] = np.nan  # MuJoCo warns and resets the data
    env3.step(np.zeros((5, 3)))
    assert env3.outcome == "unstable" and "mjWARN_BADQVEL" in env3.message


def test_a_bad_action_is_a_one_line_error(env3) -> None:
    env3.reset()
    with pytest.raises(GistSimError, match=r"an action must be \(5, 3\) finite numbers"):
        env3.step(np.full((5, 3), np.nan))
    with pytest.raises(GistSimError, match="unknown action mode 'joints'"):
        cap_environment(3, action="joints")


# check_env's advice on unbounded Box observations: joint speeds have no bound, and the joints
# overshoot their soft ranges (gist_sim.env.spaces), so -inf/+inf are the true bounds.
@pytest.mark.filterwarnings("ignore:.*Box observation space (minimum|maximum) value is:UserWarning")
def test_gymnasium_env_passes_the_checker_and_is_seeded() -> None:
    gymnasium = pytest.importorskip("gymnasium")
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make("gist_sim/CapUnscrew-v0", cap=3, time_limit_s=0.1)
    check_env(env.unwrapped, skip_render_check=True)
    runs = []
    for _ in range(2):
        obs, _ = env.reset(seed=7)
        env.action_space.seed(7)
        for _ in range(3):
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        runs.append((obs["cap_angle_deg"][0], obs["joint_pos"].copy(), reward))
    assert runs[0][0] == runs[1][0] and runs[0][2] == runs[1][2]
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    assert truncated is False  # 3 of the 0.1 s episode's 5 ticks
    for _ in range(2):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert (terminated, truncated, info["outcome"]) == (False, True, "time limit")
    # the scene is deterministic: the same actions give the same numbers whatever the seed
    ends = []
    for seed in (1, 2):
        env.reset(seed=seed)
        for _ in range(3):
            obs, *_ = env.step(np.zeros(env.action_space.shape, dtype=env.action_space.dtype))
        ends.append(obs["joint_pos"].copy())
    np.testing.assert_array_equal(ends[0], ends[1])


def test_an_episode_lasts_its_time_limit_in_whole_ticks() -> None:
    """dm_control's step limit is a float quotient: 0.14 s of 0.02 s ticks ran 8 ticks, and the
    documented time_limit_s=agent.duration_s ran one more than the agent at time_scale 1.05."""
    for limit, ticks in ((0.14, 7), (0.1, 5), (2.26, 113)):
        env = cap_environment(3, end_at_target=False, time_limit_s=limit)
        step = env.reset()
        stepped = 0
        while not step.last():
            step, stepped = env.step(np.zeros(env.action_spec().shape)), stepped + 1
        assert stepped == env.ticks == ticks, (limit, stepped)


def test_import_gist_sim_does_not_import_gymnasium_and_env_works_without_it() -> None:
    code = (
        "import sys; import gist_sim; assert 'gymnasium' not in sys.modules; "
        "sys.modules['gymnasium'] = None; import gist_sim.env; print(gist_sim.env.gymnasium)"
    )
    done = subprocess.run([sys.executable, "-c", code], cwd=REPO_ROOT, capture_output=True, text=True)
    assert done.returncode == 0 and done.stdout.strip() == "None", done.stderr


def test_baseline_script_refuses_an_unknown_method_in_one_line() -> None:
    done = subprocess.run(
        [sys.executable, "scripts/baseline_rl.py", "--methods", "gist,sac"],
        cwd=REPO_ROOT, capture_output=True, text=True,
    )  # fmt: skip
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1
    assert "expected a comma list of gist, cma, ppo" in done.stderr


def test_baseline_seed_also_seeds_the_gist_refiners_search(monkeypatch, tmp_path) -> None:
    """--seed seeded CMA-ES and PPO only; the gist refiner's nominal run, a seeded search too, took seed 0."""
    from gist_sim.env import baselines

    seeds = []

    def refine_cap(cap: int, settings: baselines.RefineSettings) -> None:
        seeds.append(settings.seed)
        raise GistSimError("stopped once the seed was seen")

    monkeypatch.setattr(baselines, "refine_cap", refine_cap)
    argv = ["--cap", "3", "--methods", "gist", "--seed", "7", "--out", str(tmp_path / "b.md"), "--quiet"]
    assert script("baseline_rl").main(argv) == 2
    assert seeds == [7]


def test_ppo_baseline_reports_the_steps_it_trained_and_is_judged_on_the_perturbed_scenes() -> None:
    """SB3 trains whole rollouts (64 steps here): a budget of 100 trains 128, and says so (20,000
    trained 20,480 and reported 20,000)."""
    pytest.importorskip("stable_baselines3")
    import random

    import torch

    from gist_sim.env.ppo_baseline import ppo_baseline

    with pytest.raises(GistSimError, match="the PPO seed must be a whole number"):  # SB3 drew from the OS
        ppo_baseline(3, budget=100, seed=None)
    before = np.random.get_state()[1].copy(), random.getstate(), torch.get_num_threads()  # noqa: NPY002
    result = ppo_baseline(3, budget=100, samples=2)
    after = np.random.get_state()[1], random.getstate(), torch.get_num_threads()  # noqa: NPY002
    assert np.array_equal(before[0], after[0]) and before[1:] == after[1:]  # SB3 reseeded the caller's
    assert result.unit == "steps" and result.budget == 128 and result.robust_samples == 2
    assert result.to_reach is None or 1 <= result.to_reach <= 128
    assert np.isfinite(result.rotation_deg) and 0 <= result.robust_within <= 2


def test_baseline_velocity_controls_stretch_the_stroke_with_the_time_scale() -> None:
    """The CMA-ES baseline's open loop runs as long as the gist policy's episode at any time scale."""
    from gist_sim.env.baselines import velocity_controls

    env = cap_environment(3)
    velocity = np.full((len(FINGERS), 3), 0.5)
    for scale in (1.0, 1.5):
        timing = dataclasses.replace(env.timing, time_scale=scale)
        controls = velocity_controls(env.scene, velocity, timing)
        ticks = len(controls.ctrl) // controls.steps_per_tick
        stroke = round(timing.stroke_s * scale / timing.tick_s)
        assert ticks == stroke + round(timing.hold_s / timing.tick_s)
        moving = np.any(np.diff(controls.ctrl[:: controls.steps_per_tick], axis=0) != 0, axis=1)
        assert np.count_nonzero(moving) == stroke - 1
