"""Replay a demonstration on the simulated hand: gist -> policy -> rollout -> rotation (and video).

`replay()` is what `scripts/replay_gist.py` runs. The executed part of the demonstration is
the twist phase (grasped -> cap turned) from the demonstration's phase annotation, or any
`frames=(start, end)` (`gist_sim.trial`). Step magnitudes come from the committed refined
file `data/refined/capN.json` unless given; without that file the documented defaults
(`StepMagnitudes.default()`) are used, with a notice. `baseline="joint-replay"` replays the
glove's joint angles instead of the gist (`gist_sim.baseline`).

Every gist replay reports its attribution (`gist_sim.certify`): the ablation (the policy with
each digit held, one batch) and `certified`, its own rotation beside the controls of the
refinement its magnitudes came from: those of `--refine` (run unless `controls=False`), or
those a refined record carries when the replay executes that record's own gist (no other
demo, frames, preset, timing, hand or size). Otherwise there are no controls: `certified` is
None (False when another condition fails) and the reasons say why.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gist_sim import demo as demos
from gist_sim import refine as refiner
from gist_sim import scene as scenes
from gist_sim import validate
from gist_sim.certify import (
    SKIPPED_CONTROLS,
    Certification,
    ablation,
    axis_ablation,
    certify,
    certify_refinement,
    report_lines,
)
from gist_sim.choice import MagnitudeChoice, choose_magnitudes, refined_path

# re-exported: which magnitudes a replay executes lives in gist_sim.choice, the names stay here
from gist_sim.choice import law_magnitudes as law_magnitudes
from gist_sim.choice import read_magnitudes as read_magnitudes
from gist_sim.errors import GistSimError
from gist_sim.files import check_outputs, write_json
from gist_sim.policy import (
    DEFAULT_TIMING,
    ControlSequence,
    PolicyTiming,
    StepMagnitudes,
    scene_controls,
)
from gist_sim.refine import REFINED_DIR as REFINED_DIR
from gist_sim.refine import law_files
from gist_sim.render import require_window_display
from gist_sim.replay_video import SLOWMO_RANGE, VideoInfo, write_replay_video
from gist_sim.replay_video import VIDEO_FPS as VIDEO_FPS  # re-exported: the public names stay here
from gist_sim.replay_video import VIDEO_SIZE as VIDEO_SIZE
from gist_sim.signature import GistName, check_match
from gist_sim.sim import RolloutResult, rollout
from gist_sim.trial import Trial, demo_path, load_trial

TARGET_DEG = 90.0
TOLERANCE_DEG = 5.0
BASELINES = ("joint-replay",)


@dataclass
class ReplayResult:
    """A replay's outcome; `to_json()` has the keys of the script's --json output."""

    cap: int
    cap_diameter_mm: float
    method: str  # "gist" or a baseline name
    rotation: RolloutResult
    magnitudes: MagnitudeChoice | None
    trial: Trial
    timing: PolicyTiming
    wall_s: dict[str, float] = field(default_factory=dict)  # load, extract, refine, simulate, ablation, video
    video: Path | None = None
    video_info: VideoInfo | None = None  # its length and how it was written
    refine: dict[str, Any] | None = None
    certification: Certification | None = None  # None for a baseline (it executes no gist)
    scene: scenes.Scene | None = field(default=None, repr=False)  # the scene it ran on (for a viewer)
    pregrasp_off_cap: tuple[str, ...] = ()  # grasping digits that do not touch the cap at the pre-grasp

    @property
    def rotation_deg(self) -> float:
        return self.rotation.rotation_deg

    @property
    def within_tolerance(self) -> bool:
        return abs(self.rotation_deg - TARGET_DEG) <= TOLERANCE_DEG

    @property
    def wall_time_s(self) -> float:
        """Everything but the video: scene load with its pre-grasp, extraction, simulation."""
        return sum(v for k, v in self.wall_s.items() if k != "video")

    def to_json(self) -> dict[str, Any]:
        r = self.rotation
        out: dict[str, Any] = {
            "cap": self.cap,
            "cap_diameter_mm": self.cap_diameter_mm,
            "method": self.method,
            "rotation_deg": self.rotation_deg,
            "target_deg": TARGET_DEG,
            "tolerance_deg": TOLERANCE_DEG,
            "within_tolerance": self.within_tolerance,
            "sim_time_s": r.sim_time_s,
            "wall_time_s": self.wall_time_s,
            "wall_breakdown_s": dict(self.wall_s),
            "steps": r.steps,
            "magnitudes": None if self.magnitudes is None else self.magnitudes.magnitudes.to_dict(),
            "magnitudes_source": None if self.magnitudes is None else self.magnitudes.source,
            "contacts": r.summary()["contacts"],
            "slip_mm": r.slip_mm,
            "max_penetration_mm": r.max_penetration_mm,
            "pregrasp_off_cap": list(self.pregrasp_off_cap),
            "clipped_ticks": r.clipped,
            "warnings": r.warnings,
            "demo": str(self.trial.path),
            "frames": list(self.trial.frames),
            "window": self.trial.window,
            "preset": None if self.magnitudes is None else self.trial.gist.preset,  # baseline: no gist
            "timing": dataclasses.asdict(self.timing),  # as a record writes it, the stroke included
            "video": None if self.video is None else str(self.video),
            "video_info": None if self.video_info is None else dataclasses.asdict(self.video_info),
        }
        empty = dict.fromkeys(("specificity", "ablation", "certified", "certification"))
        out |= empty if self.certification is None else self.certification.to_json()
        if self.refine is not None:
            out["refine"] = self.refine
        return out

    def report(self) -> str:
        """The lines the script prints."""
        r, trial = self.rotation, self.trial
        c = r.contacts
        held = ", ".join(c.touching) or "no fingertip"
        other = [f"{f} ({', '.join(links)})" for f, links in c.other_links.items() if links]
        # the baseline executes the glove's joint angles: no gist, so no preset to name
        executed = f"gist ({trial.gist.preset} preset)" if self.method == "gist" else self.method
        lines = [
            f"cap {self.cap} ({self.cap_diameter_mm:g} mm), {trial.path.name} "
            f"frames {trial.frames[0]}:{trial.frames[1]} ({trial.window}), {executed}"
            + ("" if self.magnitudes is None else f", magnitudes: {self.magnitudes.source}"),
            f"rotation {self.rotation_deg:+.1f} deg (target {TARGET_DEG:g} +- {TOLERANCE_DEG:g}: "
            f"{'within' if self.within_tolerance else 'outside'})",
            f"held by {held}"
            + (f"; other links on the cap: {'; '.join(other)}" if other else "")
            + (f"; palm/wrist: {', '.join(c.palm_or_wrist)}" if c.palm_or_wrist else "")
            + f"; max penetration {r.max_penetration_mm:.2f} mm",
            f"simulated {r.sim_time_s:.2f} s ({r.steps} steps) "
            f"in {self.wall_s.get('simulate', 0.0):.3f} s wall; "
            f"scene load + pre-grasp {self.wall_s.get('load', 0.0):.2f} s; "
            f"total without video {self.wall_time_s:.2f} s",
        ]
        if self.certification is not None:
            lines += report_lines(self.certification.to_json())
        if self.video is not None and self.video_info is not None:
            lines.append(self.video_info.line(self.video))
        return "\n".join(lines)


def replay(
    cap: int = 3,
    demo: str | Path | None = None,
    frames: tuple[int, int] | None = None,
    magnitudes: str | Path | StepMagnitudes | None = None,
    refine: bool = False,
    hand_xml: str | Path | None = None,
    cap_diameter: float | None = None,
    video: str | Path | None = None,
    json_path: str | Path | None = None,
    baseline: str | None = None,
    timing: PolicyTiming | None = None,
    progress: bool = True,
    notify: Callable[[str], None] | None = None,
    preset: str | None = None,
    controls: bool = True,
    slowmo: float | None = None,
) -> ReplayResult:
    """Extract, (optionally refine), simulate, and write the video and JSON if asked.

    A refined record brings the pre-grasp and the timing it was refined with; `timing`
    overrides the latter (default: the record's, else `DEFAULT_TIMING`). The joint-replay
    baseline starts from the same pre-grasp as the gist replay of that cap. `notify(message)`
    receives notices (default: print to stderr). `controls` runs the controls of a `refine` (its
    mirrored gist's refinement doubles the cost). The preset defaults to the refined record's,
    else robust. Output paths are checked before the work
    starts (never over an input: the magnitudes, the refined record, the demonstration and
    its truth, the hand) and written only when everything succeeded. `slowmo` is the video's
    slow-motion factor (default `default_slowmo`).
    """
    notify = notify or (lambda message: print(f"notice: {message}", file=sys.stderr))
    if baseline is not None and baseline not in BASELINES:
        raise GistSimError(f"unknown baseline {baseline!r}: choose {', '.join(BASELINES)}")
    if baseline is not None and (refine or magnitudes is not None or preset is not None):
        raise GistSimError("--baseline replays joint angles: it takes no --magnitudes, --refine or --preset")
    if slowmo is not None:
        validate.number(slowmo, "--slowmo", *SLOWMO_RANGE)
    wall: dict[str, float] = {}

    if isinstance(magnitudes, StepMagnitudes):
        choice = MagnitudeChoice(magnitudes, "given")
    elif refine and magnitudes is None and (cap_diameter is None or not law_files()):
        choice = MagnitudeChoice(StepMagnitudes.default(), "defaults")
    else:  # --refine at another size starts from the size law (of the demonstration's gist)
        played_gist = None
        if cap_diameter is not None and magnitudes is None and demo is not None:
            played_gist = GistName.of(load_trial(cap, demo, frames, preset or "robust").executed)
        choice = choose_magnitudes(cap, magnitudes, cap_diameter, played_gist)
    # The record's controls stand only for the record's own gist on its scene (or for a replay that
    # executes exactly its controls: another demonstration or window of the same gist, below): the
    # table cap `cap` on the project hand, as the record was refined (cap 3's on cap 2 certified).
    records_scene = all(a is None for a in (timing, hand_xml, cap_diameter)) and choice.refined_on in (
        None, refiner.table_scene(cap)
    )
    own_gist = records_scene and all(a is None for a in (demo, frames)) and preset in (None, choice.preset)
    timing = timing or choice.timing or DEFAULT_TIMING
    named_by, frames_given = None, frames is not None
    if demo is None:  # a refined record replays the recording it was refined on (--frames: a window of it)
        demo, named_by = choice.demo, choice.named_by
        frames = choice.frames if frames is None else frames
    preset = preset or choice.preset or "robust"
    played = demo_path(cap, demo)
    recorded = [] if choice.demo is None else [choice.demo, demos.truth_path(choice.demo)]
    read = [played, demos.truth_path(played), *recorded, hand_xml, refined_path(cap), *law_files(),
            None if isinstance(magnitudes, StepMagnitudes) else magnitudes]  # fmt: skip
    outputs = check_outputs({"--video": (video, ".mp4"), "--json": (json_path, ".json")}, read)
    video_path, json_out = outputs["--video"], outputs["--json"]
    if video_path is not None:
        require_window_display()  # before the work, not after it

    clock = time.perf_counter()
    scene = scenes.load(cap=cap, hand_xml=hand_xml, cap_diameter=cap_diameter, grasp_params=choice.grasp)
    wall["load"] = time.perf_counter() - clock
    off_cap = scene.pregrasp_off_cap()
    if (notice := scene.pregrasp_notice(off_cap)) is not None:
        notify(notice)

    clock = time.perf_counter()
    trial = load_trial(cap, demo, frames, preset, named_by, frames_given)
    wall["extract"] = time.perf_counter() - clock
    mismatch = None if choice.gist is None else check_match(choice.gist, trial.executed, choice.source)
    if mismatch is not None and baseline is None and not refine:  # a refinement refines this very gist
        notify(mismatch)
    if not own_gist and records_scene and mismatch is None and choice.specificity is not None:
        own_gist = _executes_the_records_controls(cap, scene, trial, choice, timing)

    refine_report = None
    if refine:
        clock = time.perf_counter()
        scene, choice, refine_report = refine_on_scene(scene, trial, timing, choice, progress, controls)
        wall["refine"] = time.perf_counter() - clock
        own_gist = True
        if (placed := scene.pregrasp_off_cap()) != off_cap:  # the refiner chose another pre-grasp
            notify(scene.pregrasp_notice(placed) or "the refined pre-grasp puts all four digits on the cap")
            off_cap = placed
    elif baseline is None and choice.notice:
        notify(choice.notice)

    clock = time.perf_counter()
    result = rollout(scene, _controls(scene, trial, choice, timing, baseline))
    wall["simulate"] = time.perf_counter() - clock
    verdict = None
    if baseline is None:
        clock = time.perf_counter()
        verdict = choice.certification  # refined just now: its ablations are this replay's
        if verdict is None:
            verdict = _certify(scene, trial, choice, timing, result.rotation_deg, own_gist)
        wall["ablation"] = time.perf_counter() - clock

    replayed = ReplayResult(
        cap=cap,
        cap_diameter_mm=scene.cap.diameter_mm,
        method=baseline or "gist",
        rotation=result,
        magnitudes=None if baseline else choice,
        trial=trial,
        timing=timing,
        wall_s=wall,
        refine=refine_report,
        certification=verdict,
        scene=scene,
        pregrasp_off_cap=off_cap,
    )
    if video_path is not None:
        info = write_replay_video(scene, replayed, video_path, slowmo=slowmo, target_deg=TARGET_DEG,
                                  tolerance_deg=TOLERANCE_DEG, progress=progress)  # fmt: skip
        wall["video"] = info.wall_s
        replayed.video, replayed.video_info = video_path, info
    if json_out is not None:
        write_json(json_out, replayed.to_json(), indent=2)
    return replayed


def _controls(
    scene: scenes.Scene, trial: Trial, choice: MagnitudeChoice, timing: PolicyTiming, baseline: str | None
) -> ControlSequence:
    if baseline == "joint-replay":
        from gist_sim.baseline import joint_replay_controls

        return joint_replay_controls(scene, trial.recording, trial.frames, timing, labels=trial.executed)
    return scene_controls(scene, trial.executed, choice.magnitudes, timing)


def _executes_the_records_controls(
    cap: int, scene: scenes.Scene, trial: Trial, choice: MagnitudeChoice, timing: PolicyTiming
) -> bool:
    """Whether `trial` executes exactly the controls of the demonstration `choice`'s record was
    refined and certified on (the travel policy gives every demonstration of one gist name the
    same controls, so the record's controls then stand for this replay too)."""
    if choice.demo is None or not choice.demo.is_file():  # moved or not shared: certification unknown
        return False
    recorded = load_trial(cap, choice.demo, choice.frames, choice.preset or "robust", choice.named_by)
    ours = scene_controls(scene, trial.executed, choice.magnitudes, timing).ctrl
    theirs = scene_controls(scene, recorded.executed, choice.magnitudes, timing).ctrl
    return ours.shape == theirs.shape and bool(np.array_equal(ours, theirs))


def _certify(
    scene: scenes.Scene,
    trial: Trial,
    choice: MagnitudeChoice,
    timing: PolicyTiming,
    rotation_deg: float,
    own_gist: bool,
) -> Certification:
    """The replayed policy's ablation, certified against its refinement's controls where they stand."""
    held = ablation(scene, trial.executed, choice.magnitudes, timing)
    axes = axis_ablation(scene, trial.executed, choice.magnitudes, timing)
    if choice.specificity is None:
        missing = (
            SKIPPED_CONTROLS
            if choice.source == "refined now"
            else f"{choice.source} carries no controls: run --refine or re-refine (scripts/refine_gist.py)"
        )
        return certify(None, held, trial.executed, rotation_deg=rotation_deg, missing_controls=missing,
                       axis_ablation=axes)
    if not own_gist:
        missing = (
            f"the controls of {choice.source} were run on its own gist and scene, not on this replay's "
            "(another cap, size or hand; --demo, --frames or --preset executing other controls, timing, "
            "--hand-xml or --cap-diameter)"
        )
        return certify(None, held, trial.executed, rotation_deg=rotation_deg, missing_controls=missing,
                       axis_ablation=axes)
    own = dataclasses.replace(choice.specificity, own_deg=rotation_deg)
    return certify(own, held, trial.executed, axis_ablation=axes)


def refine_on_scene(
    scene: scenes.Scene,
    trial: Trial,
    timing: PolicyTiming,
    start: MagnitudeChoice,
    progress: bool,
    controls: bool,
    settings: refiner.RefineSettings | None = None,
    nthread: int | None = None,
) -> tuple[scenes.Scene, MagnitudeChoice, dict[str, Any]]:
    """Run the refiner (`gist_sim.refine`) from `start` on this scene (a refined start, e.g. the
    size law, with gains near 1), and certify it (`controls`: with the controls; its report has
    the keys of `gist_sim.certify`). `settings` default to the quick nominal search
    (`RefineSettings()`), with the warm gain sweep for a refined start; `nthread` rollout
    threads (default: the cores)."""
    if settings is None:  # the quick nominal search; scripts/refine_gist.py runs the robust objective
        settings = refiner.RefineSettings()
    if start.gist:
        settings = dataclasses.replace(settings, sweep_gains=refiner.WARM_SWEEP_GAINS)
    outcome = refiner.refine(
        scene, trial.executed, initial=start.magnitudes, timing=timing, settings=settings, progress=progress,
        nthread=nthread,
    )  # fmt: skip
    refined = scene
    if outcome.best.candidate.grasp != 0:  # the refiner chose another pre-grasp: replay on it
        refined = scenes.build(scene.cap, scene.hand_xml, scene.variation, outcome.grasp)
    verdict = certify_refinement(scene, trial.executed, outcome, refined_scene=refined,
                                 initial=start.magnitudes, timing=timing, controls=controls,
                                 nthread=nthread)  # fmt: skip
    choice = MagnitudeChoice(outcome.magnitudes, "refined now", grasp=outcome.grasp, timing=timing,
                             specificity=verdict.specificity, certification=verdict)  # fmt: skip
    return refined, choice, outcome.to_json() | verdict.to_json()


def baseline_table(caps: tuple[int, ...] = (1, 2, 3, 4)) -> str:
    """A Markdown table: per cap, the gist policy's rotation (committed magnitudes) beside the
    joint-replay baseline's, on the trial the cap replays, both from the same pre-grasp."""
    lines = [
        "| cap | gist policy (committed magnitudes) | digits holding | joint replay | digits holding |",
        "|---|---|---|---|---|",
    ]
    for cap in caps:
        gist = replay(cap=cap, progress=False, notify=lambda message: None)
        joints = replay(cap=cap, baseline="joint-replay", progress=False)
        lines.append(
            f"| {cap} ({gist.cap_diameter_mm:g} mm) | {gist.rotation_deg:+.1f} deg | "
            f"{', '.join(gist.rotation.holding) or '-'} | {joints.rotation_deg:+.1f} deg | "
            f"{', '.join(joints.rotation.holding) or '-'} |"
        )
    return "\n".join(lines)
