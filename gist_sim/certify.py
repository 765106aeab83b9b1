"""Does the demonstrated gist, and not something else, turn the cap? Controls, ablation, certification.

`converged` says the refiner met 90 +- 5 deg. It does not say the *demonstration* did it: a
refiner that tunes magnitudes might turn the cap with any gist, or with one digit the
demonstration barely moved. Three measurements answer that:

- *specificity*: the same refiner budget is spent on two controls, the mirrored gist (each
  kinetic motion replaced by its opposite, `mirrored_gist`: the tightening twist) and the
  all-idle gist (`idle_gist`); the margin is the own rotation minus the best control's;
- *ablation*: the refined policy re-run with each digit held (its gist idle, `held_gist`);
- *certification*: `certified` only when the rotation is within the target, the margin is at
  least `MIN_MARGIN_DEG`, and no weak digit (idle, or below `MIN_CONFIDENCE`) carries the
  rotation (holding it loses at least `CARRY_FRACTION` of it).

A refinement is certified by `certify_refinement` (a `refine` result) or `certify_cap` (a
`refine_cap` one), which run both with the refinement's own settings; the pieces alone:

    from gist_sim.certify import ablation, certify, specificity

    controls = specificity(scene, gist, rotation_deg, settings, timing=timing)
    held = ablation(refined_scene, gist, magnitudes, timing)  # refined_scene: built with the refined grasp
    report.update(certify(controls, held, gist).to_json())  # specificity, ablation, certified, ...

Without the controls (skipped for speed, or a replay whose record has none),
`certify(None, held, gist, rotation_deg=..., missing_controls=why)` still attributes the
rotation; `certified` is then None (False when another condition fails) and the reasons say why.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from gist_sim import validate
from gist_sim.errors import GistSimError
from gist_sim.gist import IDLE, ActionGist, FingerGist, runs
from gist_sim.glove import FINGERS
from gist_sim.grasp import GraspParams
from gist_sim.policy import (
    DEFAULT_TIMING,
    MOTION_DIRECTIONS,
    ControlSequence,
    PolicyTiming,
    StepMagnitudes,
    scene_controls,
)
from gist_sim.refine import CapRefinement, RefineResult, RefineSettings, refine
from gist_sim.scene import Scene, build
from gist_sim.sim import rollout

#: The least margin (deg) of the own rotation over the best control (the issue's number): a third
#: of the 90 deg target, six times the +-5 deg tolerance. Measured on the committed caps 1-4 at
#: the default budget (60 rollouts), the mirrored gist's furthest rotation is +23.7 / +54.1 /
#: +32.5 / +62.5 deg, margins 62.9 / 31.9 / 57.8 / 26.9 deg; held only: +23.7 / +37.0 / none
#: / none (on caps 2-4 the furthest mirrored candidates ended with at most the thumb on the cap).
MIN_MARGIN_DEG = 30.0
#: A digit carries the rotation when holding it loses at least this fraction of it (90 -> 45 deg
#: or less). Measured on the committed caps 1-4 the losses fall in two groups with a gap between:
#: holding the first finger leaves 36% (cap 3, +32.4 of +90.3 deg) or turns the cap backwards
#: (caps 1, 2, 4: -2.8, -4.8, -9.6 deg); holding any other digit loses at most 11% (cap 2's
#: thumb: +77.2 of +86.0) or turns the cap further (cap 3's middle finger: +198.5).
CARRY_FRACTION = 0.5
#: A digit whose gist has a confidence below this is weak. The robust preset's confidence is
#: (E_label - E_rival) / E_label of the finger's longest kinetic segment in the executed window,
#: the rival being idle or the opposite direction: below 0.1 the motion had barely more
#: evidence than no motion or the reverse one. The twist segments of fingers that move in
#: truth have 0.29 / 0.46 / 0.56 (10 / 50 / 75% quantiles, 184 finger-trials, flicker and
#: variant sets, seeds 2024 and 7), all of them >= 0.1 (an earlier definition with quadrant
#: rivals gave 0.00 at the median, so every twisting first finger read weak).
MIN_CONFIDENCE = 0.1
#: Why a refinement whose controls were skipped for speed is not certified either way.
SKIPPED_CONTROLS = "the controls were skipped (--no-controls)"


def _opposites() -> dict[int, int]:
    """Each meta motion's opposite: the one whose (flexion, v3, v4) direction is negated."""
    by_direction = {direction: motion for motion, direction in MOTION_DIRECTIONS.items()}
    return {m: by_direction[tuple(-x for x in d)] for m, d in MOTION_DIRECTIONS.items()}


#: 1 <-> 7, 2 <-> 8, 3 <-> 5, 4 <-> 6, 9 -> 9 (derived from `MOTION_DIRECTIONS`).
OPPOSITE_MOTIONS: dict[int, int] = _opposites()


def mirrored_motion(motion: int) -> int:
    """The meta motion opposite `motion` (idle stays idle)."""
    if motion not in OPPOSITE_MOTIONS:
        raise GistSimError(f"meta motion {motion!r} is not one of 1-9")
    return OPPOSITE_MOTIONS[motion]


def mirrored_gist(gist: ActionGist) -> ActionGist:
    """`gist` with every kinetic label replaced by its opposite: the same timing, the reverse twist.

    The segments keep their frames, so `axes_determined` (which axes moved; negation moves the
    same ones) and the noise floors stay; `margins` and `confidence` were evidence for the
    demonstrated labels, not for their opposites, and are dropped. The consensus record is
    dropped too (no trial demonstrated the mirror).
    """
    table = np.zeros(IDLE + 1, dtype=np.int64)
    for motion, opposite in OPPOSITE_MOTIONS.items():
        table[motion] = opposite
    fingers = {
        name: dataclasses.replace(f, labels=table[f.labels], margins=None, confidence=None)
        for name, f in gist.fingers.items()
    }
    return dataclasses.replace(gist, fingers=fingers, consensus=None)


def _idle_finger(finger: FingerGist) -> FingerGist:
    """`finger` idle throughout, with the extras the robust extractor gives a finger that never
    moves (no axis determined, NaN confidence) where `finger` has them."""
    labels = np.full_like(finger.labels, IDLE)
    unmoved = tuple((False, False) for _ in runs(labels))
    return FingerGist(
        labels,
        axes_determined=None if finger.axes_determined is None else unmoved,
        confidence=None if finger.confidence is None else math.nan,
        noise_floor=finger.noise_floor,
    )


def idle_gist(gist: ActionGist) -> ActionGist:
    """Every finger idle for the gist's frames, at its rate and with its parameters."""
    fingers = {name: _idle_finger(f) for name, f in gist.fingers.items()}
    return dataclasses.replace(gist, fingers=fingers, consensus=None)


def held_gist(gist: ActionGist, digit: str) -> ActionGist:
    """`gist` with `digit` idle throughout (held at its pre-grasp targets), the others unchanged."""
    if digit not in gist.fingers:
        raise GistSimError(f"unknown digit {digit!r}: choose one of {', '.join(gist.fingers)}")
    fingers = {name: _idle_finger(f) if name == digit else f for name, f in gist.fingers.items()}
    return dataclasses.replace(gist, fingers=fingers, consensus=None)


# ---------------------------------------------------------------------------------------------
# Specificity: the controls under the same refiner budget


@dataclass(frozen=True)
class Specificity:
    """The own rotation beside the best rotation of each control (deg).

    `mirrored_held_deg` is the mirrored gist's furthest rotation among the candidates that
    kept the cap held (None: none did); it is reported, the margin uses `mirrored_deg`.
    """

    own_deg: float
    mirrored_deg: float
    idle_deg: float
    mirrored_held_deg: float | None = None

    @property
    def margin_deg(self) -> float:
        """Own rotation minus the best control's."""
        return self.own_deg - max(self.mirrored_deg, self.idle_deg)

    def to_json(self) -> dict[str, float | None]:
        return {
            "mirrored_deg": self.mirrored_deg,
            "mirrored_held_deg": self.mirrored_held_deg,
            "idle_deg": self.idle_deg,
            "margin_deg": self.margin_deg,
        }

    @classmethod
    def from_json(cls, doc: object, own_deg: float, where: str) -> Specificity:
        """A report's controls (`to_json`, named under `where`) beside another own rotation.

        The margin is recomputed from `own_deg`: a replay compares its own rotation with the
        controls its refined record ran.
        """
        doc = validate.mapping(doc, where, ("mirrored_deg", "idle_deg"))
        held = doc.get("mirrored_held_deg")
        return cls(
            float(own_deg),
            validate.number(doc["mirrored_deg"], f"{where}.mirrored_deg"),
            validate.number(doc["idle_deg"], f"{where}.idle_deg"),
            None if held is None else validate.number(held, f"{where}.mirrored_held_deg"),
        )


def furthest_rotation_deg(result: RefineResult, held_only: bool = False) -> float | None:
    """The most positive nominal rotation among the candidates a refinement ran (None: no candidate).

    A control succeeds if the refiner can make it turn the cap at all, so its strongest
    attempt counts, not the one the refiner reports as closest to the target; by default held
    or not (a cap turned and dropped was still turned), with `held_only` only those that kept
    the cap held (the refiner's own rule for a success). Unstable candidates (NaN) are skipped.
    """
    rotations = [
        e.outcome.rotation_deg
        for e in result.history
        if math.isfinite(e.outcome.rotation_deg) and (e.held or not held_only)
    ]
    return max(rotations, default=None)


def specificity(
    scene: Scene,
    gist: ActionGist,
    own_rotation_deg: float,
    settings: RefineSettings | None = None,
    *,
    initial: StepMagnitudes | None = None,
    timing: PolicyTiming = DEFAULT_TIMING,
    grasp: GraspParams | None = None,
    tune_grasp: bool = False,
    robust_copies: int | None = None,
    nthread: int | None = None,
) -> Specificity:
    """Refine the mirrored gist with exactly the own refinement's inputs and budget, and run the idle one.

    `scene`, `initial`, `timing`, `settings`, `grasp`, `tune_grasp` and `robust_copies` are
    what the own refinement of `gist` (the executed gist) was given; the mirrored gist's
    rotation is its `furthest_rotation_deg`, held or not (and, reported, held only). The idle
    gist moves no actuator whatever the magnitudes, so refining it would spend the budget on
    one outcome: its rotation is one rollout on `scene` (the pre-grasp settling under the
    squeeze).
    """
    mirrored = refine(
        scene,
        mirrored_gist(gist),
        initial=initial,
        timing=timing,
        settings=settings,
        grasp=grasp,
        tune_grasp=tune_grasp,
        robust_copies=robust_copies,
        nthread=nthread,
    )
    furthest = furthest_rotation_deg(mirrored)
    if furthest is None:
        raise GistSimError("every candidate of the mirrored gist's refinement went unstable: no rotation")
    still = scene_controls(scene, idle_gist(gist), initial or StepMagnitudes.default(), timing)
    idle_deg = rollout(scene, still).rotation_deg
    held = furthest_rotation_deg(mirrored, held_only=True)
    return Specificity(float(own_rotation_deg), furthest, idle_deg, held)


# ---------------------------------------------------------------------------------------------
# Ablation: the refined policy with each digit held


def ablation_controls(
    scene: Scene, gist: ActionGist, magnitudes: StepMagnitudes, timing: PolicyTiming = DEFAULT_TIMING
) -> list[ControlSequence]:
    """The controls of `gist` with each digit held in turn, in `FINGERS` order (the ablation's rollouts)."""
    return [scene_controls(scene, held_gist(gist, digit), magnitudes, timing) for digit in FINGERS]


def ablation(
    scene: Scene,
    gist: ActionGist,
    magnitudes: StepMagnitudes,
    timing: PolicyTiming = DEFAULT_TIMING,
    nthread: int | None = None,
) -> dict[str, float]:
    """Per digit, the rotation (deg) of the refined policy with that digit held: one batch of rollouts.

    `scene` is built with the refined pre-grasp; `magnitudes` and `timing` are the refined ones.
    """
    results = rollout(scene, ablation_controls(scene, gist, magnitudes, timing), nthread=nthread)
    return {digit: r.rotation_deg for digit, r in zip(FINGERS, results, strict=True)}


# ---------------------------------------------------------------------------------------------
# Certification


@dataclass(frozen=True)
class Certification:
    """Whether the demonstrated gist turns the cap, and in words each condition that failed."""

    certified: bool | None  # None: the controls were not run and nothing else failed
    reasons: tuple[str, ...]  # empty when certified
    specificity: Specificity | None  # None: the controls were not run
    ablation: dict[str, float]
    weak_digits: tuple[str, ...]  # idle in the gist, or below the confidence threshold
    carrying_digits: tuple[str, ...]  # holding them loses at least CARRY_FRACTION of the rotation

    def to_json(self) -> dict[str, Any]:
        """The report keys `specificity`, `ablation`, `certified`, and `certification` (why)."""
        return {
            "specificity": None if self.specificity is None else self.specificity.to_json(),
            "ablation": dict(self.ablation),
            "certified": self.certified,
            "certification": {
                "reasons": list(self.reasons),
                "weak_digits": list(self.weak_digits),
                "carrying_digits": list(self.carrying_digits),
            },
        }


def _is_idle(finger: FingerGist) -> bool:
    return bool(np.all(finger.labels == IDLE))


def weak_digits(gist: ActionGist, min_confidence: float = MIN_CONFIDENCE) -> tuple[str, ...]:
    """Digits idle throughout `gist`, or with a confidence below `min_confidence`.

    Only a recorded confidence counts (the paper preset records none; NaN marks a finger that
    never moves, which is idle anyway).
    """
    weak = []
    for name in FINGERS:
        finger = gist.fingers[name]
        confidence = finger.confidence
        unsure = confidence is not None and not math.isnan(confidence) and confidence < min_confidence
        if unsure or _is_idle(finger):
            weak.append(name)
    return tuple(weak)


def carrying_digits(
    rotation_deg: float, held: Mapping[str, float], carry_fraction: float = CARRY_FRACTION
) -> tuple[str, ...]:
    """Digits whose holding leaves at most (1 - `carry_fraction`) of a positive `rotation_deg`."""
    if not rotation_deg > 0:
        return ()
    return tuple(d for d in FINGERS if not held[d] > (1.0 - carry_fraction) * rotation_deg)


def certify(
    specificity: Specificity | None,
    ablation: Mapping[str, float],
    gist: ActionGist,
    *,
    rotation_deg: float | None = None,
    missing_controls: str = "the controls were not run",
    target_deg: float = RefineSettings.target_deg,
    tolerance_deg: float = RefineSettings.tolerance_deg,
    min_margin_deg: float = MIN_MARGIN_DEG,
    carry_fraction: float = CARRY_FRACTION,
    min_confidence: float = MIN_CONFIDENCE,
) -> Certification:
    """Certified when the own rotation (`specificity.own_deg`) is within `target_deg` +-
    `tolerance_deg`, its margin over the best control is at least `min_margin_deg`, and no weak
    digit of `gist` carries it (`ablation`: per digit, the rotation with that digit held).

    Without `specificity` (the controls were not run) the own rotation is `rotation_deg` and the
    margin is unknown: `certified` is False when another condition fails, else None, with
    `missing_controls` (why there are none) among the reasons.

    With hold-ablation a digit idle in the gist can never carry: holding it changes no control
    (a still digit that braces the cap is not measured; only the motions are attributed).
    """
    missing = [d for d in FINGERS if d not in ablation]
    if missing:
        raise GistSimError(f"the ablation has no rotation for {', '.join(missing)}: run ablation() first")
    if specificity is None and rotation_deg is None:
        raise GistSimError("certify needs the own rotation: pass the specificity or rotation_deg")
    rotation = specificity.own_deg if specificity is not None else float(rotation_deg)
    reasons = []
    if not abs(rotation - target_deg) <= tolerance_deg:
        reasons.append(f"rotation {rotation:+.1f} deg is outside {target_deg:g} +- {tolerance_deg:g} deg")
    if specificity is None:
        reasons.append(missing_controls)
    elif not specificity.margin_deg >= min_margin_deg:
        control, best = max(("mirrored", specificity.mirrored_deg), ("idle", specificity.idle_deg),
                            key=lambda c: c[1])  # fmt: skip
        reasons.append(
            f"margin {specificity.margin_deg:.1f} deg over the best control ({control} gist "
            f"{best:+.1f} deg) is below {min_margin_deg:g} deg"
        )
    weak = weak_digits(gist, min_confidence)
    carrying = carrying_digits(rotation, ablation, carry_fraction)
    for digit in carrying:
        if digit in weak:
            finger = gist.fingers[digit]
            why = (
                "its gist is idle"
                if _is_idle(finger)
                else f"its confidence {finger.confidence:.2f} is below {min_confidence:g}"
            )
            held = f"held: {ablation[digit]:+.1f} of {rotation:+.1f} deg"
            reasons.append(f"{digit} carries the rotation ({held}) but {why}")
    certified = None if reasons == [missing_controls] and specificity is None else not reasons
    return Certification(certified, tuple(reasons), specificity, dict(ablation), weak, carrying)


# ---------------------------------------------------------------------------------------------
# A refinement, certified


def certify_refinement(
    scene: Scene,
    gist: ActionGist,
    result: RefineResult,
    *,
    refined_scene: Scene | None = None,
    initial: StepMagnitudes | None = None,
    timing: PolicyTiming = DEFAULT_TIMING,
    robust_copies: int | None = None,
    controls: bool = True,
    nthread: int | None = None,
) -> Certification:
    """Certify `result`, the refinement of `gist` that started on `scene` from `initial` with `timing`.

    The ablation runs the best candidate on `refined_scene` (its pre-grasp; default `scene`
    when the best ran on the base pre-grasp, else built). With `controls`, the mirrored gist
    is refined with the result's settings, pre-grasp options and `robust_copies` (those the
    own refinement was given); without, `certified` is at most None.
    """
    if refined_scene is None:
        same = result.best.candidate.grasp == 0
        refined_scene = scene if same else build(scene.cap, scene.hand_xml, scene.variation, result.grasp)
    held = ablation(refined_scene, gist, result.magnitudes, timing, nthread)
    rotation, settings = result.best.outcome.rotation_deg, result.settings
    measured = None
    if controls:
        measured = specificity(
            scene, gist, rotation, settings, initial=initial, timing=timing,
            grasp=result.grasps[0] if result.grasps else None, tune_grasp=len(result.grasps) > 1,
            robust_copies=robust_copies, nthread=nthread,
        )  # fmt: skip
    return certify(
        measured, held, gist, rotation_deg=rotation, missing_controls=SKIPPED_CONTROLS,
        target_deg=settings.target_deg, tolerance_deg=settings.tolerance_deg,
    )  # fmt: skip


def certify_cap(refined: CapRefinement, controls: bool = True, nthread: int | None = None) -> CapRefinement:
    """`refined` with its certification's report keys (`certify_refinement`) in its replay JSON and record."""
    result, scene = refined.result, refined.scene
    start = scene if not result.grasps or result.best.candidate.grasp == 0 else None
    if start is None:  # the best ran on another pre-grasp option: the search started on the first
        start = build(scene.cap, scene.hand_xml, scene.variation, result.grasps[0])
    verdict = certify_refinement(
        start, refined.trial.executed, result, refined_scene=scene, timing=refined.timing,
        robust_copies=refined.robust_copies, controls=controls, nthread=nthread,
    )  # fmt: skip
    return dataclasses.replace(refined, certification=verdict.to_json())


def report_lines(keys: Mapping[str, Any]) -> list[str]:
    """The printed lines for a report's `Certification.to_json` keys: ablation, controls, verdict and why."""
    held = ", ".join(f"{digit} {deg:+.1f}" for digit, deg in keys["ablation"].items())
    lines = [f"ablation, the rotation with each digit held (deg): {held}"]
    controls = keys["specificity"]
    if controls is not None:
        lines.append(
            f"controls: mirrored gist {controls['mirrored_deg']:+.1f} deg, idle gist "
            f"{controls['idle_deg']:+.1f} deg, margin {controls['margin_deg']:.1f} deg"
        )
    verdict = {True: "certified", False: "NOT certified", None: "certified: unknown"}[keys["certified"]]
    return [*lines, verdict + "".join(f"; {reason}" for reason in keys["certification"]["reasons"])]
