"""The certification decision: within the target, a margin of at least `MIN_MARGIN_DEG` over the
best control, no weak digit (idle, or below `MIN_CONFIDENCE`) carrying the rotation, and no
undetermined axis (a direction the demonstration did not give) carrying it."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from gist_sim.certify.specificity import Specificity
from gist_sim.errors import GistSimError
from gist_sim.gist import IDLE, ActionGist, FingerGist
from gist_sim.glove import FINGERS
from gist_sim.policy import unoriented_axes
from gist_sim.refine import RefineSettings
from gist_sim.refine.carrying import CARRY_FRACTION, carrying_axes, carrying_digits

#: The least margin (deg) of the own rotation over the best control (the issue's number): a third
#: of the 90 deg target, six times the +-5 deg tolerance. Measured when it was chosen, on the
#: records of that time (nominal objective, 60 rollouts; today's margins are in docs/transfer.md,
#: Certification), the mirrored gist's furthest rotation is +23.7 / +54.1 /
#: +32.5 / +62.5 deg, margins 62.9 / 31.9 / 57.8 / 26.9 deg; held only: +23.7 / +37.0 / none
#: / none (on caps 2-4 the furthest mirrored candidates ended with at most the thumb on the cap).
MIN_MARGIN_DEG = 30.0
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


@dataclass(frozen=True)
class Certification:
    """Whether the demonstrated gist turns the cap, and in words each condition that failed."""

    certified: bool | None  # None: the controls were not run and nothing else failed
    reasons: tuple[str, ...]  # empty when certified
    specificity: Specificity | None  # None: the controls were not run
    ablation: dict[str, float]
    weak_digits: tuple[str, ...]  # idle in the gist, or below the confidence threshold
    carrying_digits: tuple[str, ...]  # holding them loses at least CARRY_FRACTION of the rotation
    #: Per undetermined axis ("ring v3"), and for all of them together ("thumb v3 + ring v3"),
    #: the rotation with that travel held (`axis_ablation`);
    #: None: not measured (a caller that runs no axis ablation).
    undetermined_axes: dict[str, float] | None = None
    carrying_axes: tuple[str, ...] = ()  # undetermined axes whose holding loses CARRY_FRACTION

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
                "undetermined_axes": None if self.undetermined_axes is None else dict(self.undetermined_axes),
                "carrying_axes": list(self.carrying_axes),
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
    axis_ablation: Mapping[str, float] | None = None,
) -> Certification:
    """Certified when the own rotation (`specificity.own_deg`) is within `target_deg` +-
    `tolerance_deg`, its margin over the best control is at least `min_margin_deg`, no weak
    digit of `gist` carries it (`ablation`: per digit, the rotation with that digit held) and no
    undetermined axis carries it (`axis_ablation`, per axis the rotation with its travel held:
    such a turn comes from the tie rule's direction, not the demonstration's).

    Without `specificity` (the controls were not run) the own rotation is `rotation_deg` and the
    margin is unknown; without `axis_ablation` for a gist with undetermined axes, whether they
    carry the turn is unknown. Either way `certified` is False when another condition fails, else
    None, with what is missing (`missing_controls`, or the axes not held) among the reasons.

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
    unknown = []  # what was not measured: certified is then None unless something failed
    if specificity is None:
        unknown.append(missing_controls)
    elif math.isnan(specificity.margin_deg) and math.isfinite(rotation):
        unknown.append("a control gave no rotation (its rollouts all went unstable): the margin is unknown")
    reasons += unknown
    margin = math.nan if specificity is None else specificity.margin_deg
    if specificity is not None and math.isfinite(margin) and margin < min_margin_deg:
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
    axes = {} if axis_ablation is None else dict(axis_ablation)
    carrying_ones = carrying_axes(rotation, axes, carry_fraction)
    for axis in carrying_ones:
        held = f"held: {axes[axis]:+.1f} of {rotation:+.1f} deg"
        reasons.append(f"{axis} travel carries the rotation ({held}) but the demonstration did not orient it")
    unoriented = unoriented_axes(gist)
    if axis_ablation is None and unoriented:  # it passed as certified without the check
        names = ", ".join(f"{digit} {axis}" for digit, axis in unoriented)
        unknown.append(f"the undetermined axes ({names}) were not held: pass axis_ablation")
        reasons.append(unknown[-1])
    certified = None if unknown and len(reasons) == len(unknown) else not reasons
    return Certification(certified, tuple(reasons), specificity, dict(ablation), weak, carrying,
                         None if axis_ablation is None else axes, carrying_ones)  # fmt: skip
