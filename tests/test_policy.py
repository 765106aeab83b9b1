"""The joint-step policy: signs per meta motion, the convention table, quantisation, clipping, timing."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import mujoco
import numpy as np
import pytest
from hand_kinematics import glove_values, measured_signs

from gist_sim import demo
from gist_sim.baseline import SHADOW_GENERIC_MAPPING, SHADOW_JOINTS
from gist_sim.errors import GistSimError
from gist_sim.gist import ActionGist, FingerGist, GistParams
from gist_sim.glove import CYBERGLOVE_MAP, FINGERS
from gist_sim.paths import HAND_XML
from gist_sim.policy import (
    DEFAULT_TIMING,
    GROUPS,
    JOINT_SIGNS,
    MOTION_DIRECTIONS,
    GroupMap,
    PolicyTiming,
    StepMagnitudes,
    build_controls,
    joints_to_glove,
    stroke_gist,
    tick_motions,
    unoriented_axes,
)

#: Per digit the joint signs of v1..v4 measured on the hand's kinematics (tests/hand_kinematics.py).
HAND_SIGNS = measured_signs(mujoco.MjModel.from_xml_path(str(HAND_XML)))

# A toy actuator layout: digit i, group j drives actuator 3 i + j (the thumb's flexion two).
NU = 16
GROUPS_OF = {
    f: SimpleNamespace(flexion=(0, 15) if i == 0 else (3 * i,), v3=(3 * i + 1,), v4=(3 * i + 2,))
    for i, f in enumerate(FINGERS)
}
WIDE = np.tile([-10.0, 10.0], (NU, 1))


def _controls(
    motions: np.ndarray, magnitudes: StepMagnitudes, ctrlrange=WIDE, initial=None, timing=DEFAULT_TIMING
):
    initial = np.zeros(NU) if initial is None else initial
    return build_controls(motions, magnitudes, GROUPS_OF, initial, ctrlrange, 0.002, timing)


@pytest.mark.parametrize("motion", range(1, 10))
def test_each_motion_moves_every_group_by_its_sign(motion: int) -> None:
    magnitudes = StepMagnitudes.uniform(4)  # 2 deg of travel
    controls = _controls(np.full((3, len(FINGERS)), motion), magnitudes)
    final = controls.ctrl[-1]
    for finger in FINGERS:
        for j, group in enumerate(GROUPS):
            expected = MOTION_DIRECTIONS[motion][j] * HAND_SIGNS[finger][j + 1] * np.deg2rad(2.0 / 3) * 3
            for actuator in getattr(GROUPS_OF[finger], group):
                assert final[actuator] == pytest.approx(expected, abs=1e-15)


def test_open_close_and_quadrants_follow_the_papers_fig3() -> None:
    for motion in range(1, 9):
        flexion, v3, v4 = MOTION_DIRECTIONS[motion]
        assert flexion == (-1 if motion <= 4 else 1)
        quadrant = (motion - 1) % 4 + 1
        assert (v3, v4) == {1: (1, 1), 2: (-1, 1), 3: (-1, -1), 4: (1, -1)}[quadrant]
    assert MOTION_DIRECTIONS[9] == (0, 0, 0)


def _calibration_sign(channel: int) -> int:
    gain, _ = demo.calibration_gain_offset()
    return int(np.sign(gain[channel]))


def test_joint_signs_are_shadows_mapping_in_raw_count_space() -> None:
    """sign = (Shadow's matrix entry) x (calibration gain of the sensor) x (channel-map sign)."""
    rows = {"first": "FFJ4", "middle": "MFJ4", "little": "LFJ4"}
    for finger, joint in rows.items():
        sensor = CYBERGLOVE_MAP[finger][2]
        entry = SHADOW_GENERIC_MAPPING[sensor.index, SHADOW_JOINTS.index(joint)]
        assert JOINT_SIGNS[finger][1] == np.sign(entry) * _calibration_sign(sensor.index) * sensor.sign
    # RFJ4 is set by Shadow's abduction post-processing, opposite to FF/MF: +RFJ4 = +PinkieRingAb.
    ring_v3 = CYBERGLOVE_MAP["ring"][2]
    assert JOINT_SIGNS["ring"][1] == _calibration_sign(ring_v3.index) * ring_v3.sign
    for joint, slot in (("THJ5", 2), ("THJ4", 3)):
        sensor = CYBERGLOVE_MAP["thumb"][slot]
        entry = SHADOW_GENERIC_MAPPING[sensor.index, SHADOW_JOINTS.index(joint)]
        assert JOINT_SIGNS["thumb"][slot - 1] == np.sign(entry) * _calibration_sign(sensor.index)
    for finger, (code, mcp) in {"first": ("FF", 4), "middle": ("MF", 7), "ring": ("RF", 11)}.items():
        assert SHADOW_GENERIC_MAPPING[mcp, SHADOW_JOINTS.index(f"{code}J3")] > 0
        assert JOINT_SIGNS[finger][0] == JOINT_SIGNS[finger][2] == 1
    assert JOINT_SIGNS["thumb"][0] == 1


def test_generic_mapping_matches_shadows_file(shared: Path) -> None:
    path = shared / "glove-real" / "shadow_sr_cyberglove_config" / "mappings_GloveToHandMappings_generic"
    np.testing.assert_array_equal(np.loadtxt(path), SHADOW_GENERIC_MAPPING)


@pytest.mark.parametrize("hand", ["project", "menagerie"])
def test_joint_signs_follow_the_hands_kinematics(hand: str, request: pytest.FixtureRequest) -> None:
    """Each group's sign is the joint direction that raises its glove values on the model
    (tests/hand_kinematics.py): flexion closes, v3 moves toward the little finger, thumb v4
    back toward the palm plane, finger v4 flexes the MCP; v1 and v2 of a digit agree."""
    path = HAND_XML
    if hand == "menagerie":
        path = request.getfixturevalue("shared") / "menagerie_shadow_hand" / "right_hand.xml"
    measured = measured_signs(mujoco.MjModel.from_xml_path(str(path)))
    for finger in FINGERS:
        v1, v2, v3, v4 = measured[finger]
        assert v1 == v2, finger
        assert JOINT_SIGNS[finger] == (v2, v3, v4), finger


def test_magnitudes_live_on_the_quantised_lattice() -> None:
    m = StepMagnitudes.from_degrees(np.full((5, 3), 1.23))
    assert np.all(m.quanta == 2) and np.allclose(m.degrees, 1.0)
    assert np.all(StepMagnitudes.from_degrees(np.full((5, 3), -1.0)).quanta == 0)
    coarse = StepMagnitudes.from_degrees(np.full((5, 3), 0.3), quantum_deg=0.25)
    assert np.allclose(coarse.degrees, 0.25)
    with pytest.raises(GistSimError, match="whole numbers"):
        StepMagnitudes(np.full((5, 3), 1.5))
    with pytest.raises(GistSimError, match="shape"):
        StepMagnitudes(np.ones((4, 3)))


def test_magnitudes_round_trip_and_load_from_a_refiner_file(tmp_path: Path) -> None:
    quanta = np.arange(15).reshape(5, 3)
    m = StepMagnitudes(quanta)
    assert np.array_equal(StepMagnitudes.from_dict(m.to_dict()).quanta, quanta)
    refined = tmp_path / "cap3.json"
    refined.write_text(json.dumps({"cap": 3, "magnitudes": m.to_dict()}))
    assert np.array_equal(StepMagnitudes.load(refined).quanta, quanta)
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(GistSimError, match="travel_deg"):
        StepMagnitudes.load(tmp_path / "bad.json")
    per_tick = {"quantum_deg": 0.05, "degrees_per_tick": {f: dict.fromkeys(GROUPS, 0.5) for f in FINGERS}}
    (tmp_path / "old.json").write_text(json.dumps(per_tick))
    with pytest.raises(
        GistSimError, match="holds degrees per tick, the unit before travel per gist: refine again"
    ):
        StepMagnitudes.load(tmp_path / "old.json")


def test_zero_magnitude_switches_a_group_off() -> None:
    quanta = np.full((5, 3), 3)
    quanta[1, 1] = 0  # first finger v3 off
    controls = _controls(np.full((5, len(FINGERS)), 5), StepMagnitudes(quanta))
    assert np.all(controls.ctrl[:, GROUPS_OF["first"].v3[0]] == 0.0)
    assert np.all(controls.ctrl[-1, GROUPS_OF["first"].v4[0]] != 0.0)


def test_clipping_is_counted_per_group_and_tick() -> None:
    ctrlrange = WIDE.copy()
    flexion = GROUPS_OF["middle"].flexion[0]
    ctrlrange[flexion] = (-10.0, np.deg2rad(1.5))  # room for 1 of 6 steps of 1 deg
    controls = _controls(np.full((6, len(FINGERS)), 5), StepMagnitudes.uniform(12), ctrlrange=ctrlrange)
    assert controls.clipped[FINGERS.index("middle"), 0] == 5
    assert controls.clipped.sum() == 5
    assert controls.ctrl[-1, flexion] == pytest.approx(np.deg2rad(1.5))
    assert controls.clipping_report()["middle"]["flexion"] == 5


def test_a_group_step_clips_moving_groups_only_and_counts_each_group_once() -> None:
    """GroupMap.step against the rule written out per actuator, on targets in and out of range."""
    low, high = np.full(NU, -0.5), np.full(NU, 0.5)
    groups = GroupMap.of(GROUPS_OF, np.stack([low, high], axis=1))
    owner = {
        a: (i, j)
        for i, f in enumerate(FINGERS)
        for j, g in enumerate(GROUPS)
        for a in getattr(GROUPS_OF[f], g)
    }
    rng = np.random.default_rng(7)
    # wide targets and steps: mostly ticks that clip (the exact rule); narrow ones: none clips
    for reach, size in [(0.7, 0.3)] * 300 + [(0.4, 0.02)] * 100:
        target = rng.uniform(-reach, reach, NU)
        target[rng.integers(NU)] = np.nan  # a NaN target of a group that does not move stays uncounted
        steps = rng.normal(0.0, size, (len(FINGERS), len(GROUPS)))
        steps[rng.random(steps.shape) < 0.4] = 0.0
        expected, hits = target.copy(), np.zeros(steps.shape, dtype=bool)
        for a, (i, j) in owner.items():
            if steps[i, j] != 0.0:
                expected[a] = min(max(target[a] + steps[i, j], low[a]), high[a])
                hits[i, j] |= expected[a] != target[a] + steps[i, j]  # a NaN is never equal: clipped
        clipped = np.zeros(steps.shape, dtype=np.int64)
        groups.step(target, steps, clipped)
        np.testing.assert_array_equal(target, expected)
        np.testing.assert_array_equal(clipped, hits.astype(np.int64))


def test_travel_is_spread_over_each_digits_kinetic_ticks() -> None:
    """However long a digit moves, and with pauses, its group travels the same: 6 deg here."""
    magnitudes = StepMagnitudes.uniform(12)
    short = np.full((10, len(FINGERS)), 9)
    short[2:5] = 5
    long = np.full((40, len(FINGERS)), 9)
    long[5:15], long[25:37] = 5, 5  # two strokes, with a pause
    for motions in (short, long):
        ctrl = _controls(motions, magnitudes).ctrl
        assert np.allclose(
            np.rad2deg(ctrl[-1, [3 * i + 1 for i in range(1, 5)]]), 6.0 * np.array([1, 1, -1, -1])
        )


def test_the_stroke_drops_idle_and_starts_every_digit_together() -> None:
    """`stroke_gist`: each digit's kinetic labels in order over stroke_s; an idle digit stays idle."""
    labels = {f: np.full(300, 9) for f in FINGERS}
    labels["thumb"][40:100] = 7
    labels["first"][120:150], labels["first"][200:230] = 5, 6  # later, two motions
    gist = ActionGist({f: FingerGist(v) for f, v in labels.items()}, GistParams(), 100.0, "toy")
    stroke = stroke_gist(gist, PolicyTiming(stroke_s=0.5))
    assert stroke.n_frames == 50
    assert set(stroke.fingers["thumb"].labels) == {7}
    first = stroke.fingers["first"].labels
    assert np.all(first[:25] == 5) and np.all(first[25:] == 6)
    assert set(stroke.fingers["middle"].labels) == {9}


def test_timing_maps_gist_frames_to_ticks_and_steps() -> None:
    labels = {f: np.r_[np.full(50, 5), np.full(50, 1)] for f in FINGERS}  # 1 s at 100 Hz
    timing = PolicyTiming(tick_s=0.02, time_scale=1.5, hold_s=0.1)
    motions = tick_motions(labels, 100.0, timing)
    assert motions.shape == (75 + 5, len(FINGERS))  # 1.5 s of 20 ms ticks, then 0.1 s of hold
    assert np.all(motions[:38, 0] == 5) and np.all(motions[38:75, 0] == 1) and np.all(motions[75:] == 9)
    controls = _controls(motions, StepMagnitudes.uniform(1), timing=timing)
    assert controls.steps_per_tick == 10 and controls.nstep == 800
    assert np.all(controls.ctrl[0] == controls.ctrl[9]) and np.any(controls.ctrl[10] != controls.ctrl[9])
    assert np.all(controls.ctrl[-1] == controls.ctrl[750])  # the hold keeps the last targets
    with pytest.raises(GistSimError):
        PolicyTiming(hold_s=-1.0)


def test_a_hold_of_part_of_a_tick_or_a_stroke_under_a_tick_is_refused() -> None:
    """Rounded to whole ticks, a 0.01 s hold at 20 ms ticks held nothing and a 0.05 s stroke at
    1 s ticks lasted 1 s."""
    hold = r"a hold of 0.01 s \(hold_s, --hold\) is not a whole number of the policy's 0.02 s ticks"
    with pytest.raises(GistSimError, match=hold):
        PolicyTiming(hold_s=0.01)
    with pytest.raises(GistSimError, match=r"stroke_s 0.05 s is shorter than a tick \(1 s\)"):
        PolicyTiming(tick_s=1.0, hold_s=1.0, stroke_s=0.05)
    assert PolicyTiming(tick_s=0.03, hold_s=0.3).hold_s == 0.3  # ten ticks, float rounding aside



@pytest.mark.parametrize("rate_hz", [100.0, 99.99999999999991, 100.00000000000102])
def test_a_tick_that_starts_on_a_frame_reads_that_frame_whatever_the_rate_rounding(rate_hz: float) -> None:
    """A rate estimated from timestamps is off by an ulp or so (99.99999999999991 Hz on caps 1 and 4,
    trial 1); the ticks must still split a 50 + 50 frame stroke 25 + 25, not 26 + 24."""
    labels = {f: np.r_[np.full(50, 5), np.full(50, 1)] for f in FINGERS}
    motions = tick_motions(labels, rate_hz, PolicyTiming(tick_s=0.02, hold_s=0.0))
    assert np.count_nonzero(motions[:, 1] == 5) == 25 and np.count_nonzero(motions[:, 1] == 1) == 25
    frames = np.flatnonzero(np.diff(motions[:, 1])) + 1
    assert frames.tolist() == [25]

def test_joints_to_glove_reads_each_joint_with_its_measured_sign() -> None:
    """v1..v4 are J1, J2, J4, J3 (thumb THJ1, THJ2, THJ5, THJ4) times the kinematic signs."""
    model = mujoco.MjModel.from_xml_path(str(HAND_XML))
    qpos = model.qpos0 + np.random.default_rng(0).uniform(-0.3, 0.3, size=(3, model.nq))
    expected = glove_values(model, qpos)
    for finger, values in joints_to_glove(model, qpos).items():
        np.testing.assert_array_equal(values, expected[finger], err_msg=finger)


def test_unoriented_axes_are_those_no_kinetic_segment_of_a_moving_digit_determined() -> None:
    """Per digit two kinetic segments (and an idle one): the first finger's determine v3 once and
    v4 never, the thumb's both; the little finger never moves. A paper gist records no axes."""
    labels = np.array([9, 9, 5, 5, 1, 1])
    axes = {
        "thumb": ((False, False), (True, False), (False, True)),
        "first": ((False, False), (False, False), (True, False)),
        "middle": ((False, False), (True, True), (True, True)),
        "ring": ((False, False), (False, False), (False, False)),
    }
    fingers = {f: FingerGist(labels, axes_determined=a) for f, a in axes.items()}
    fingers["little"] = FingerGist(np.full(6, 9), axes_determined=((False, False),))
    gist = ActionGist(fingers, GistParams(), 100.0)
    assert unoriented_axes(gist) == (("first", "v4"), ("ring", "v3"), ("ring", "v4"))
    travel = StepMagnitudes.uniform(40).without(unoriented_axes(gist)).quanta
    expected = np.full((5, 3), 40)
    expected[1, 2] = expected[3, 1] = expected[3, 2] = 0
    np.testing.assert_array_equal(travel, expected)
    paper = ActionGist({f: FingerGist(labels) for f in FINGERS}, GistParams(), 100.0)
    assert unoriented_axes(paper) == ()


def test_a_tick_that_is_no_whole_number_of_model_steps_is_refused() -> None:
    """A 3 ms tick on the 2 ms scenes was rounded to 4 ms: 2.93 s simulated for a 2.2 s execution."""
    from gist_sim.policy import steps_per_tick

    assert steps_per_tick(0.02, 0.002) == 10 and steps_per_tick(0.006, 0.002) == 3
    for tick in (0.003, 0.001, 0.0201):
        with pytest.raises(GistSimError, match=f"a tick of {tick:g} s is not a whole number of the model's"):
            steps_per_tick(tick, 0.002)


def test_step_magnitudes_compare_and_hash_by_their_travels() -> None:
    """`a == b` raised 'the truth value of an array is ambiguous', and `{a}` was unhashable."""
    a, b = StepMagnitudes.uniform(40), StepMagnitudes.from_degrees(np.full((5, 3), 20.0))
    assert a == b and len({a, b}) == 1 and a != StepMagnitudes.uniform(41)
    assert a != StepMagnitudes.uniform(20, quantum_deg=1.0)  # the same degrees on another lattice
