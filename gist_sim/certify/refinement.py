"""A refinement, certified: the controls and the ablation with the refinement's own settings,
for a `refine` result (`certify_refinement`) or a `refine_cap` one (`certify_cap`); the
report's lines."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from gist_sim.certify.ablation import ablation
from gist_sim.certify.decision import (
    SKIPPED_CONTROLS,
    Certification,
    certify,
)
from gist_sim.certify.specificity import specificity
from gist_sim.gist import ActionGist
from gist_sim.policy import (
    DEFAULT_TIMING,
    PolicyTiming,
    StepMagnitudes,
)
from gist_sim.refine import CapRefinement, RefineResult
from gist_sim.refine.carrying import axis_ablation
from gist_sim.scene import Scene, build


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

    The ablations (digits, undetermined axes) run the best candidate on `refined_scene` (its
    pre-grasp; default `scene` when the best ran on the base pre-grasp, else built). With
    `controls`, the mirrored gist is refined with the result's settings, pre-grasp options and
    `robust_copies` (those the own refinement was given); without, `certified` is at most None.
    """
    if refined_scene is None:
        same = result.best.candidate.grasp == 0
        refined_scene = scene if same else build(scene.cap, scene.hand_xml, scene.variation, result.grasp)
    held = ablation(refined_scene, gist, result.magnitudes, timing, nthread)
    axes = axis_ablation(refined_scene, gist, result.magnitudes, timing, nthread)
    rotation, settings = result.best.outcome.rotation_deg, result.settings
    measured = None
    if controls:
        measured = specificity(
            scene, gist, rotation, settings, initial=initial, timing=timing,
            grasp=result.grasps[0] if result.grasps else None, tune_grasp=result.tune_grasp,
            robust_copies=robust_copies, nthread=nthread,
        )  # fmt: skip
    return certify(
        measured, held, gist, rotation_deg=rotation, missing_controls=SKIPPED_CONTROLS,
        target_deg=settings.target_deg, tolerance_deg=settings.tolerance_deg, axis_ablation=axes,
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
    axes = keys["certification"].get("undetermined_axes")
    if axes:
        axes_held = ", ".join(f"{axis} {deg:+.1f}" for axis, deg in axes.items())
        lines.append(f"undetermined axes, the rotation with their travel held (deg): {axes_held}")
    controls = keys["specificity"]
    if controls is not None:
        lines.append(
            f"controls: mirrored gist {controls['mirrored_deg']:+.1f} deg, idle gist "
            f"{controls['idle_deg']:+.1f} deg, margin {controls['margin_deg']:.1f} deg"
        )
    verdict = {True: "certified", False: "NOT certified", None: "certified: unknown"}[keys["certified"]]
    return [*lines, verdict + "".join(f"; {reason}" for reason in keys["certification"]["reasons"])]
