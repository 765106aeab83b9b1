"""`gist_sim.replay.replay` paths the transfer regressions do not take: its errors (each before
any file is written), the defaults' notice when no refined record exists, the ablation and the
certification against a record's controls, and the video's gist strip under a time scale other
than 1."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from gist_sim import choice, demo, render, replay
from gist_sim import scene as scenes
from gist_sim.errors import GistSimError
from gist_sim.glove import FINGERS
from gist_sim.policy import PolicyTiming, StepMagnitudes, stroke_gist, tick_motions

QUIET = {"progress": False, "notify": lambda message: None}


#: (replay arguments, the error, raised before the scene is loaded); {tmp} is the test's folder,
#: {copy} a bundled recording copied there without its annotation.
ERRORS = [
    ({"baseline": "tendon-replay"}, "unknown baseline 'tendon-replay': choose joint-replay", True),
    ({"baseline": "joint-replay", "refine": True}, "it takes no --magnitudes, --refine or --preset", True),
    ({"baseline": "joint-replay", "preset": "paper"}, "it takes no --magnitudes, --refine or --preset", True),
    ({"baseline": "joint-replay", "magnitudes": StepMagnitudes.default()}, "it takes no --magnitudes", True),
    ({"video": "{tmp}/replay.avi"}, "replay.avi: the output must end in .mp4", True),
    ({"video": "{tmp}/no/replay.mp4"}, "folder {tmp}/no does not exist", True),
    ({"json_path": "{tmp}/no/replay.json"}, "folder {tmp}/no does not exist", True),
    ({"magnitudes": "{tmp}/absent.json"}, "{tmp}/absent.json: no such step magnitudes file", True),
    ({"demo": "{tmp}/absent.csv"}, "absent.csv not found: pass an existing recording to --demo", False),
    ({"demo": "{copy}"}, "has no phase annotation (cap3_copy.truth.json): pass --frames START:END", False),
    ({"frames": (100, 9000)}, "--frames 100:9000 is outside the recording's 673 frames", False),
    ({"frames": (300, 300)}, "--frames 300:300 is empty or reversed: choose 0 <= START < END <= 673", False),
]


@pytest.mark.parametrize(("arguments", "message", "before_load"), ERRORS)
def test_replay_errors_name_the_problem_and_write_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, arguments: dict, message: str, before_load: bool
) -> None:
    copy = tmp_path / "cap3_copy.csv"
    shutil.copyfile(demo.bundled_demo(3, 1), copy)

    def fill(value: object) -> object:
        return value.format(tmp=tmp_path, copy=copy) if isinstance(value, str) else value

    if before_load:
        monkeypatch.setattr(scenes, "load", lambda *a, **k: pytest.fail("the scene was loaded first"))
    arguments = {"json_path": tmp_path / "replay.json", **{k: fill(v) for k, v in arguments.items()}}
    with pytest.raises(GistSimError) as error:
        replay.replay(cap=3, **arguments, **QUIET)
    assert fill(message) in str(error.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cap3_copy.csv"]


def test_a_refined_record_with_bad_timing_is_refused(tmp_path: Path) -> None:
    record = json.loads(replay.refined_path(3).read_text())
    record["timing"] = {"tick_s": 0.02, "speed": 2.0}
    path = tmp_path / "cap3.json"
    path.write_text(json.dumps(record))
    with pytest.raises(GistSimError, match=r"cap3\.json: timing has unknown field 'speed'"):
        replay.replay(cap=3, magnitudes=path, **QUIET)


def test_a_refined_record_replays_its_own_window_and_preset(tmp_path: Path) -> None:
    record = json.loads(replay.refined_path(3).read_text())
    record["gist_source"].update(window="frames", frames=[300, 380], preset="robust")
    path = tmp_path / "cap3.json"
    path.write_text(json.dumps(record))
    result = replay.replay(cap=3, magnitudes=path, **QUIET)
    assert result.trial.frames == (300, 380) and result.trial.window == "frames"
    assert result.trial.gist.preset == "robust"
    record["gist_source"]["frames"] = [414, 314]
    path.write_text(json.dumps(record))
    with pytest.raises(GistSimError, match=r"gist_source\.frames must be \[START, END\] with START < END"):
        replay.replay(cap=3, magnitudes=path, **QUIET)


def test_without_a_refined_record_the_defaults_run_with_a_notice(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(choice, "DATA_DIR", tmp_path / "data")
    monkeypatch.setattr(choice, "REFINED_DIR", tmp_path / "data" / "refined")
    notices: list[str] = []
    result = replay.replay(cap=3, progress=False, notify=notices.append)
    assert notices == [
        "no refined magnitudes for cap 3 (data/refined/cap3.json is absent): using the defaults, "
        "20 deg of travel for every group; run scripts/refine_gist.py --update-committed or pass --refine"
    ]
    assert result.magnitudes.source == "defaults"
    np.testing.assert_array_equal(result.magnitudes.magnitudes.quanta, StepMagnitudes.default().quanta)
    # Without a record the gist is the robust preset's; the defaults barely turn the cap (6.7 deg,
    # measured; 1.5 with the per-tick policy): what refinement is for.
    given = replay.replay(cap=3, magnitudes=StepMagnitudes.default(), **QUIET)
    assert result.rotation_deg == pytest.approx(given.rotation_deg, abs=1e-9)
    assert result.trial.gist.preset == "robust" and result.rotation_deg == pytest.approx(6.7, abs=1.0)
    baseline: list[str] = []
    joints = replay.replay(cap=3, baseline="joint-replay", progress=False, notify=baseline.append)
    assert baseline == []  # the baseline uses no magnitudes: nothing to say
    assert joints.to_json()["ablation"] is None and joints.to_json()["certified"] is None  # no gist
    assert joints.to_json()["preset"] is None  # it wrote the robust preset, which it never ran


def test_a_pre_grasp_that_leaves_a_digit_off_the_cap_says_so() -> None:
    """At 80 mm the first finger's placement falls short and the scene loaded as any other (the
    size law's +23.8 deg there started from it without a word); the table cap's pre-grasp has all
    four grasping digits on the rim."""
    notices: list[str] = []
    large = replay.replay(cap=3, cap_diameter=80.0, progress=False, notify=notices.append)
    assert notices == ["the pre-grasp leaves the first finger off the 80 mm cap: the turn starts without it"]
    assert large.to_json()["pregrasp_off_cap"] == ["first"]
    assert replay.replay(cap=3, **QUIET).to_json()["pregrasp_off_cap"] == []


def record_naming(folder: Path, demo: Path) -> Path:
    """Cap 3's committed record with its gist_source.demo moved to `demo`."""
    record = json.loads(replay.refined_path(3).read_text())
    record["gist_source"]["demo"] = str(demo)
    path = folder / f"record_{demo.stem}.json"
    path.write_text(json.dumps(record))
    return path


def test_the_records_own_demonstration_is_an_input_and_may_be_absent(tmp_path: Path) -> None:
    """With --demo X the replay also reads the record's own demonstration (to tell whether X executes
    its controls): --json could overwrite that truth file, and a record whose demonstration was
    moved refused to replay anything, although that file is never executed."""
    for suffix in (".csv", ".truth.json"):
        shutil.copy(demo.DEMOS_DIR / f"cap3_trial1{suffix}", tmp_path)
    record = record_naming(tmp_path, tmp_path / "cap3_trial1.csv")
    other = demo.DEMOS_DIR / "cap3_trial2.csv"
    truth = tmp_path / "cap3_trial1.truth.json"
    with pytest.raises(GistSimError, match="writing it would destroy the input"):
        replay.replay(cap=3, magnitudes=record, demo=other, json_path=truth, **QUIET)
    gone = record_naming(tmp_path, tmp_path / "gone.csv")
    moved = replay.replay(cap=3, magnitudes=gone, demo=other, **QUIET)
    assert moved.to_json()["certified"] is None and moved.trial.path == other  # unknown, not refused


def test_frames_without_a_demo_cut_the_recording_the_replay_executes() -> None:
    """Cap 4 at 70 mm replays the size law's recording (cap 3's trial 1, frames 314:414); given those
    frames it switched to cap 4's own trial 1 (+41.6 deg instead of +86.5)."""
    law = replay.replay(cap=4, cap_diameter=70.0, **QUIET)
    window = replay.replay(cap=4, cap_diameter=70.0, frames=law.trial.frames, **QUIET)
    assert window.trial.path == law.trial.path and window.rotation_deg == pytest.approx(law.rotation_deg)
    with pytest.raises(GistSimError, match=r"^--frames 314:99999 is outside the recording's 673 frames"):
        replay.replay(cap=4, cap_diameter=70.0, frames=(314, 99999), **QUIET)


def test_a_refinement_that_places_the_pre_grasp_anew_says_what_it_leaves_off(monkeypatch) -> None:
    """The notice used to describe the pre-grasp before `--refine`, also where the refiner chose
    another one: here a stand-in refiner returns the 80 mm placement, then the 55 mm one."""
    def refined_on(diameter: float):
        def refine_on_scene(scene, trial, timing, start, progress, controls):
            return scenes.load(cap=3, cap_diameter=diameter), start, {}
        return refine_on_scene

    for start, placed, said, off in [
        (None, 80.0, "the pre-grasp leaves the first finger off the 80 mm cap: the turn starts without it",
         ["first"]),
        (80.0, 55.0, "the refined pre-grasp puts all four digits on the cap", []),
    ]:  # fmt: skip
        monkeypatch.setattr(replay, "refine_on_scene", refined_on(placed))
        notices: list[str] = []
        result = replay.replay(cap=3, cap_diameter=start, refine=True, progress=False, notify=notices.append)
        assert notices[-1] == said and result.to_json()["pregrasp_off_cap"] == off
    # a refinement of another gist refines that gist: it is not "not the refined one"
    other = demo.DEMOS_DIR / "cap4_trial4.csv"
    for refine, said in [(False, True), (True, False)]:
        notices = []
        replay.replay(cap=3, demo=other, magnitudes=replay.refined_path(3), refine=refine, progress=False,
                      notify=notices.append)  # fmt: skip
        assert any("is not the gist" in n for n in notices) is said


def test_a_replay_reports_its_ablation_and_certifies_only_with_its_records_controls(tmp_path: Path) -> None:
    """The committed record carries its controls: its own gist replays certified; the same record
    without them is not certified either way; a window whose gist differs (250:350 reaches into
    the grasp) is not certified on them, while one that executes the same controls is."""
    doc = replay.replay(cap=3, **QUIET).to_json()
    assert list(doc["ablation"]) == list(FINGERS) and doc["preset"] == "robust"  # the record's preset
    assert doc["ablation"]["first"] < 0.5 * doc["rotation_deg"]  # measured +29.1 of +89.2: first carries
    assert doc["ablation"]["little"] == doc["rotation_deg"]  # idle in the gist: holding changes nothing
    assert doc["specificity"]["margin_deg"] >= 30 and doc["certified"] is True  # measured 62.4
    record = json.loads(replay.refined_path(3).read_text())
    assert doc["timing"] == record["timing"] and "stroke_s" in doc["timing"]  # what ran, the stroke too
    del record["specificity"]
    path = tmp_path / "cap3.json"
    path.write_text(json.dumps(record))
    bare = replay.replay(cap=3, magnitudes=path, **QUIET).to_json()
    assert bare["specificity"] is None and bare["certified"] is None
    assert bare["certification"]["reasons"] == [
        f"{path} carries no controls: run --refine or re-refine (scripts/refine_gist.py)"
    ]
    record["specificity"] = {"mirrored_deg": 32.5, "mirrored_held_deg": None, "idle_deg": 0.2}
    path.write_text(json.dumps(record))
    result = replay.replay(cap=3, magnitudes=path, **QUIET)
    own = result.to_json()
    assert own["specificity"]["margin_deg"] == pytest.approx(own["rotation_deg"] - 32.5)
    assert own["certified"] is True and own["certification"]["reasons"] == []
    assert result.report().splitlines()[-1] == "certified"
    shifted = replay.replay(cap=3, magnitudes=path, frames=(300, 400), **QUIET).to_json()
    assert shifted["rotation_deg"] == own["rotation_deg"] and shifted["certified"] is True
    other = replay.replay(cap=3, magnitudes=path, frames=(250, 350), **QUIET).to_json()
    assert other["specificity"] is None and other["certified"] is not True
    why = "run on its own gist and scene, not on this replay's"
    assert any(why in reason for reason in other["certification"]["reasons"])
    # cap 3's record on cap 2's scene: its controls ran on 55 mm, not 40 (it printed 'certified')
    elsewhere = replay.replay(cap=2, magnitudes=path, **QUIET).to_json()
    assert elsewhere["cap"] == 2 and elsewhere["certified"] is None and elsewhere["specificity"] is None
    assert any(why in reason for reason in elsewhere["certification"]["reasons"])
    record["specificity"] = {"mirrored_deg": "far", "idle_deg": 0.2}
    path.write_text(json.dumps(record))
    with pytest.raises(GistSimError, match=r"cap3\.json: specificity\.mirrored_deg must be a finite number"):
        replay.replay(cap=3, magnitudes=path, **QUIET)


def test_another_demonstration_of_the_records_gist_carries_its_controls(tmp_path: Path) -> None:
    """A new demonstration (demonstrator seed 2, not the committed 2024) whose gist has the record's
    name executes the record's controls, so the record's controls certify it; one whose gist
    differs (seed 1, trial 3: the ring finger idle) is not certified on them."""
    record = json.loads(replay.refined_path(3).read_text())
    same, _ = demo.save_demo(demo.generate_trial(3, 1, seed=2), tmp_path / "same.csv")
    other, _ = demo.save_demo(demo.generate_trial(3, 3, seed=1), tmp_path / "other.csv")
    notes: list[str] = []
    carried = replay.replay(cap=3, demo=same, progress=False, notify=notes.append).to_json()
    assert notes == [] and carried["certified"] is True
    assert carried["specificity"]["mirrored_deg"] == record["specificity"]["mirrored_deg"]
    assert carried["specificity"]["margin_deg"] == pytest.approx(
        carried["rotation_deg"] - record["specificity"]["mirrored_deg"]
    )
    differs = replay.replay(cap=3, demo=other, progress=False, notify=notes.append).to_json()
    assert len(notes) == 1 and "is not the gist" in notes[0]
    assert differs["specificity"] is None and differs["certified"] is not True
    assert any("not on this replay's" in reason for reason in differs["certification"]["reasons"])


def test_video_strip_follows_the_executed_ticks_at_a_time_scale_of_2(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The stroke of frames 350:420 (1 s) runs for 2 s; the strip must show, in the middle of
    every tick, the motion the policy executes on that tick. (The encoder is stubbed out: the
    script test renders a real video.)"""
    seen: dict = {}

    def capture(model, qpos, path, **options) -> int:
        seen.update(options, frames=len(qpos))
        return len(qpos)

    monkeypatch.setattr(render, "render_qpos_video", capture)
    timing = PolicyTiming(time_scale=2.0)
    result = replay.replay(
        cap=2, frames=(350, 420), timing=timing, video=tmp_path / "slow.mp4", slowmo=1.0, **QUIET
    )
    strip, executed = seen["strip"], stroke_gist(result.trial.executed, timing)
    assert strip.span == pytest.approx((0.0, 3.2), abs=1e-9)  # the whole video: the hold too
    ticks = tick_motions({f: executed.fingers[f].labels for f in FINGERS}, executed.rate_hz, timing)
    assert len(ticks) == 160  # 100 ticks of the stroke, 60 of hold
    assert set(ticks[:100].ravel().tolist()) - {9}  # the window holds motion, not only idle
    for k in range(160):  # the hold too: idle
        shown = strip.current_motions((k + 0.5) * timing.tick_s)
        assert shown == dict(zip(FINGERS, ticks[k].tolist(), strict=True)), f"tick {k}"
    # One video frame per 1/30 s of the whole rollout, the hold included (no slow motion).
    assert seen["fps"] == replay.VIDEO_FPS and seen["frames"] == 97
    assert seen["times"][-1] == pytest.approx(result.rotation.sim_time_s) == pytest.approx(3.2)
