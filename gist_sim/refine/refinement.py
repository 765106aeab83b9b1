"""A refinement on a cap scene: `refine` for one gist on one scene, `refine_cap` end to end.

`refine` builds the pre-grasp options (the declared grasp tunables with `tune_grasp`) and the
perturbed copies each hit is verified on, and runs the optimiser on them; `refine_cap` loads
the cap's scene and demonstration, refines, and replays the best candidate (`CapRefinement`,
which also gives its refined record).
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gist_sim import validate
from gist_sim.errors import GistSimError
from gist_sim.gist import ActionGist
from gist_sim.grasp import GraspParams
from gist_sim.paths import repo_relative
from gist_sim.policy import DEFAULT_TIMING, PolicyTiming, StepMagnitudes, scene_controls
from gist_sim.progress import progress_bar
from gist_sim.provenance import software_versions
from gist_sim.refine.carrying import axis_ablation, axis_pairs, axis_pass_note, carrying_axes
from gist_sim.refine.objective import (
    POLISH_SQUEEZE_OFFSETS_MM,
    Candidate,
    Evaluation,
    RefineResult,
    RefineSettings,
    best_first,
    furthest_rotation_deg,
)
from gist_sim.refine.optimiser import optimise, tuned_mask
from gist_sim.refine.polish import polish, polish_rollouts, polish_squeezes
from gist_sim.refine.record import REFINED_FORMAT, REFINED_VERSION, RefinedPolicy, refined_policy
from gist_sim.refine.scene_evaluator import PERTURBATIONS, SceneEvaluator
from gist_sim.scene import Scene, SceneVariation, build
from gist_sim.scene import load as load_scene
from gist_sim.signature import GistName
from gist_sim.sim import RolloutResult, Simulator, rollout
from gist_sim.trial import Trial, load_trial
from gist_sim.validate import MAX_SEED

#: Perturbed copies every nominal hit is verified on by default (two antithetic pairs). Measured
#: on caps 1, 3, 4 (32 perturbed samples, two seeds): 4 copies raise the mean rate within
#: 90 +- 10 from 60% (none) to 68%; 2 copies reach 65%.
DEFAULT_ROBUST_COPIES = 4
#: The robust objective's perturbed copies (eight antithetic pairs), the share of them an
#: accepted hit brings within 90 +- 10 (15 of 16), its budget (120 candidates on 17 scenes) and
#: the polish of the accepted hit on 64 Sobol copies (`gist_sim.refine.polish`).
#: Measured on the committed demonstrations (perturbation seeds 5 and 11, 32 samples each, not
#: the copies' seed): see docs/transfer.md, "Robust optimisation".
ROBUST_OBJECTIVE_COPIES = 16
ROBUST_REFINEMENT = RefineSettings(
    objective="robust",
    robust_share=15 / 16,
    budget=120 * 17,
    polish_copies=64,
    polish_squeeze_offsets_mm=POLISH_SQUEEZE_OFFSETS_MM,
)


def default_copies(settings: RefineSettings) -> int:
    """The perturbed copies a refinement with `settings` runs when none are asked for."""
    return ROBUST_OBJECTIVE_COPIES if settings.objective == "robust" else DEFAULT_ROBUST_COPIES


#: Added to the refinement seed for its perturbed copies (the robustness study uses its own seed).
COPY_SEED_OFFSET = 1000


def copy_seed(seed: int) -> int:
    """The seed of a refinement's perturbed copies (and its polish design): `seed` +
    `COPY_SEED_OFFSET`, wrapped into the seed range (a refine seed near the top of the range
    was accepted, then refused as a perturbation seed the user never gave)."""
    return (COPY_SEED_OFFSET + validate.seed(seed, "the refine seed")) % (MAX_SEED + 1)


#: The declared pre-grasp tunables: the whole placement turned along the rim, the thumb alone
#: moved along it, the squeeze (each option is one more pre-grasp solve).
GRASP_STEPS: tuple[dict[str, float], ...] = (
    {"middle_angle_deg": +8.0},
    {"middle_angle_deg": -8.0},
    {"thumb_offset_deg": +15.0},
    {"thumb_offset_deg": -15.0},
    {"squeeze_mm": -1.0},
)


def grasp_variants(base: GraspParams) -> list[GraspParams]:
    """`base` moved by each of `GRASP_STEPS`."""
    return [
        dataclasses.replace(base, **{k: getattr(base, k) + v for k, v in step.items()})
        for step in GRASP_STEPS
    ]


def refine(
    scene: Scene,
    gist: ActionGist,
    initial: StepMagnitudes | None = None,
    timing: PolicyTiming = DEFAULT_TIMING,
    settings: RefineSettings | None = None,
    grasp: GraspParams | None = None,
    tune_grasp: bool = False,
    robust_copies: int | None = None,
    progress: bool = False,
    nthread: int | None = None,
) -> RefineResult:
    """Refine the step magnitudes that execute `gist` in `scene` from its pre-grasp.

    `grasp`, if given, must be the pre-grasp the scene was built with (`Scene.grasp_params`):
    the perturbed copies and the report use it, so a scene of another pre-grasp is refused.

    `settings` default to `ROBUST_REFINEMENT`; `initial` to `StepMagnitudes.default()`. When
    undetermined axes (travel in a direction the gist did not give, `gist_sim.refine.carrying`)
    carry the best candidate's turn, the search runs again, with the full budget, with their
    travel held at zero, until none does: the result is the last search's. With
    `tune_grasp`, the declared `grasp_variants` compete in the screen (each is a new pre-grasp
    solve). `robust_copies` perturbed copies of the scene (`PERTURBATIONS`, antithetic, seeded
    by the settings' seed plus `COPY_SEED_OFFSET`; default `default_copies(settings)`) score
    every candidate (robust objective) or verify every nominal hit (nominal objective); each
    copy costs a rollout. `progress` shows a tqdm bar.
    """
    settings = settings or ROBUST_REFINEMENT
    robust_copies = default_copies(settings) if robust_copies is None else robust_copies
    if robust_copies < 0:
        raise GistSimError(f"the number of perturbed copies must be >= 0, got {robust_copies}")
    if robust_copies == 0 and settings.objective == "robust":  # before the scenes and the progress bar
        raise GistSimError("the robust objective needs perturbed copies of the scene (at least one)")
    if robust_copies + 1 > settings.budget:
        raise GistSimError(
            f"verifying a hit on {robust_copies} perturbed copies costs {robust_copies + 1} rollouts, "
            f"more than the budget of {settings.budget}: lower --robust or raise --budget"
        )
    clock = time.perf_counter()
    if grasp is not None and grasp != scene.grasp_params:
        raise GistSimError(
            f"the scene was built with the pre-grasp {scene.grasp_params}, not {grasp}: "
            "build it with the pre-grasp to refine from"
        )
    grasp = scene.grasp_params
    grasps = [grasp, *grasp_variants(grasp)] if tune_grasp else [grasp]
    # The copies' seed is offset so they are not the robustness study's samples.
    variations = PERTURBATIONS.sample(robust_copies, copy_seed(settings.seed), antithetic=True)
    options = []
    for k, params in enumerate(grasps):
        nominal = scene if k == 0 else build(scene.cap, scene.hand_xml, scene.variation, params)
        options.append([nominal] + [build(scene.cap, scene.hand_xml, v, params) for v in variations])
    bar = _progress_bar(settings.budget, scene.cap.name) if progress else None
    best: list[Evaluation] = []
    earlier = [0]  # rollouts of the searches before this one

    def on_batch(new: list[Evaluation], spent: int) -> None:
        best[:] = best_first(best + new)[:1]
        if bar is not None:
            bar.update(earlier[0] + spent - bar.n)
            bar.set_postfix_str(f"best {best[0].outcome.rotation_deg:+.1f} deg")

    start, held, passes = initial or StepMagnitudes.default(), (), []
    try:
        with Simulator(scene, nthread=nthread) as simulator:
            evaluator = SceneEvaluator(simulator, options, gist, timing)
            while True:
                best.clear()  # the progress bar shows this search's best
                pairs = axis_pairs(held)
                result = optimise(evaluator, start.without(pairs), settings, len(grasps), on_batch,
                                  tuned_mask(settings, pairs))  # fmt: skip
                rotation = result.best.outcome.rotation_deg
                on = options[result.best.candidate.grasp][0]  # the nominal scene of the best's pre-grasp
                axes = axis_ablation(on, gist, result.magnitudes, timing, nthread)
                carrying = carrying_axes(rotation, axes)
                if not carrying:
                    break
                passes.append({"held_axes": list(held), "rollouts": result.rollouts, "rotation_deg": rotation,
                               "furthest_deg": furthest_rotation_deg(result.history),
                               "furthest_held_deg": furthest_rotation_deg(result.history, held_only=True),
                               "carrying_axes": list(carrying)})  # fmt: skip
                held += carrying
                earlier[0] += result.rollouts
                if bar is not None:
                    bar.total += settings.budget
            if settings.polish_copies and result.best.converged:
                if bar is not None:
                    bar.total += polish_rollouts(settings, robust_copies)
                _polish(result, simulator, scene, options, grasps, variations, gist, timing)
                if bar is not None:
                    bar.update(earlier[0] + result.rollouts - bar.n)
    finally:
        if bar is not None:
            bar.close()
    result.notes[:0] = [axis_pass_note(done) for done in passes]
    result.rollouts += earlier[0]
    result.held_axes, result.axis_passes = held, passes
    result.grasps, result.tune_grasp = grasps, tune_grasp
    result.wall_time_s = time.perf_counter() - clock
    return result


def _polish(
    result: RefineResult,
    simulator: Simulator,
    scene: Scene,
    options: list[list[Scene]],
    grasps: list[GraspParams],
    variations: list[SceneVariation],
    gist: ActionGist,
    timing: PolicyTiming,
) -> None:
    """Polish `result`'s accepted best in place (`gist_sim.refine.polish`). Each squeeze the
    polish tries is a pre-grasp option: the best's own (its scenes in `options`) and each lighter
    one, appended to `grasps` and built on the nominal scene, the search's `variations` and the
    polish copies (a Sobol design over `PERTURBATIONS`, drawn with the search copies' seed)."""
    settings = result.settings
    on = result.best.candidate.grasp
    squeezes = polish_squeezes(settings, grasps[on].squeeze_mm)
    seed = copy_seed(settings.seed)
    polish_variations = PERTURBATIONS.quasi_random(settings.polish_copies, seed)
    indices, polish_options = [on], [options[on] + [build(scene.cap, scene.hand_xml, v, grasps[on])
                                                    for v in polish_variations]]  # fmt: skip
    for squeeze in squeezes[1:]:
        params = dataclasses.replace(grasps[on], squeeze_mm=squeeze)
        indices.append(len(grasps))
        grasps.append(params)
        polish_options.append([build(scene.cap, scene.hand_xml, v, params)
                               for v in [scene.variation, *variations, *polish_variations]])  # fmt: skip
    evaluator = SceneEvaluator(simulator, polish_options, gist, timing)
    done, entries = polish(
        lambda candidates: evaluator(candidates, with_copies=True),
        result.best, settings, squeezes, len(variations), seed, len(result.history),
        batch=result.history[-1].batch + 1,
    )  # fmt: skip
    entries = [dataclasses.replace(e, candidate=Candidate(e.candidate.magnitudes, indices[e.candidate.grasp]))
               for e in entries]  # fmt: skip
    pair = (done.gain, done.squeeze_mm)
    kept = next(k for k, c in enumerate(done.counts) if (c.gain, c.squeeze_mm) == pair)
    result.history.extend(entries)
    result.best, result.polish = entries[kept], done
    result.rollouts += done.rollouts
    result.notes.append(
        f"polish: gain {done.gain:g} on the travels, squeeze {done.squeeze_mm:g} mm "
        f"({done.counts[kept].within_window} of {done.copies} Sobol copies within "
        f"+-{settings.robust_window_deg:g} deg)"
    )


def _progress_bar(total: int, label: str):
    return progress_bar(total=total, desc=f"refine {label}", unit="rollout", leave=False)


@dataclass
class CapRefinement:
    """A refinement of one cap's gist on its scene, with the confirming replay of the best candidate."""

    cap: int
    scene: Scene
    trial: Trial
    result: RefineResult
    replay: RolloutResult  # the best candidate, simulated again as the replay does it
    timing: PolicyTiming
    seed: int
    wall_time_s: float  # scene load, extraction, refinement and the confirming replay
    robust_copies: int  # the perturbed copies candidates ran on (the record's robust_copies)
    #: The keys gist_sim.certify adds (specificity, ablation, certified, certification; see
    #: `certify_cap`) to the replay JSON and the record; None: not certified (keys absent).
    certification: dict[str, Any] | None = None

    @property
    def within_tolerance(self) -> bool:
        s = self.result.settings
        return abs(self.replay.rotation_deg - s.target_deg) <= s.tolerance_deg

    def replay_json(self) -> dict:
        """The replay's JSON keys for this cap, plus `converged`, `rollouts` and `history`."""
        r = self.replay
        return {
            "cap": self.cap,
            "cap_diameter_mm": self.scene.cap.diameter_mm,
            "rotation_deg": r.rotation_deg,
            "target_deg": self.result.settings.target_deg,
            "within_tolerance": self.within_tolerance,
            "sim_time_s": r.sim_time_s,
            "wall_time_s": self.wall_time_s,
            "steps": r.steps,
            "magnitudes": self.result.magnitudes.to_dict(),
            "contacts": r.summary()["contacts"],
            "video": None,
            "preset": self.trial.gist.preset,
            "converged": self.result.converged,
            "rollouts": self.result.rollouts,
            "held_axes": list(self.result.held_axes),
            "axis_passes": list(self.result.axis_passes),
            "polish": None if self.result.polish is None else self.result.polish.to_json(),
            **(self.certification or {}),
            "history": [e.to_dict() for e in self.result.history],
        }

    def policy(self) -> RefinedPolicy:
        """The refined policy as a committed file would give it (its gist source included)."""
        return refined_policy(self.record(), f"cap {self.cap}'s refinement")

    def record(self) -> dict:
        """The refined file: magnitudes, the pre-grasp they need, how they were found."""
        result, r = self.result, self.replay
        return {
            "format": REFINED_FORMAT,
            "version": REFINED_VERSION,
            "cap": self.cap,
            "cap_diameter_mm": self.scene.cap.diameter_mm,
            "hand": repo_relative(self.scene.hand_xml),
            "gist_source": {
                "demo": repo_relative(self.trial.path),
                "frames": list(self.trial.frames),
                "window": self.trial.window,
                "preset": self.trial.gist.preset,
            },
            "gist": GistName.of(self.trial.executed).to_dict(),
            "timing": dataclasses.asdict(self.timing),
            "magnitudes": result.magnitudes.to_dict(),
            "grasp": dataclasses.asdict(result.grasp or GraspParams()),
            "grasp_is_default": (result.grasp or GraspParams()) == GraspParams(),
            # what each history entry's "grasp" index ran on: the search's options, then the polish's squeezes
            "grasp_options": [dataclasses.asdict(g) for g in result.grasps],
            "rotation_deg": r.rotation_deg,
            "within_tolerance": self.within_tolerance,
            "converged": result.converged,
            "robust": result.robust,
            "holding": list(r.holding),
            "max_penetration_mm": r.max_penetration_mm,
            "rollouts": result.rollouts,
            "held_axes": list(result.held_axes),
            "axis_passes": list(result.axis_passes),
            "polish": None if result.polish is None else result.polish.to_json(),
            "budget": result.settings.budget,
            "robust_copies": self.robust_copies,
            "objective": result.settings.objective,
            "robust_share": result.settings.robust_share,
            **(self.certification or {}),
            "wall_time_s": self.wall_time_s,
            "seed": self.seed,
            "versions": software_versions(),
            "method": "leave-one-out screen + line search on the gain + CMA-ES (gist_sim.refine)",
            "notes": list(result.notes),
            "history": [e.to_dict() for e in result.history],
        }


def refine_cap(
    cap: int,
    hand_xml: str | Path | None = None,
    cap_diameter: float | None = None,
    demo: str | Path | None = None,
    settings: RefineSettings | None = None,
    tune_grasp: bool = False,
    robust_copies: int | None = None,
    timing: PolicyTiming = DEFAULT_TIMING,
    progress: bool = False,
    preset: str = "robust",
) -> CapRefinement:
    """Refine the gist (extracted with `preset`) of cap `cap`'s demonstration (the one the replay
    executes) on its scene; `gist_sim.certify.certify_cap` adds the controls and ablation."""
    settings = settings or ROBUST_REFINEMENT
    robust_copies = default_copies(settings) if robust_copies is None else robust_copies
    clock = time.perf_counter()
    scene = load_scene(cap, hand_xml=hand_xml, cap_diameter=cap_diameter)
    if (notice := scene.pregrasp_notice()) is not None:
        warnings.warn(notice, stacklevel=2)  # the scripts print it as one warning line
    trial = load_trial(cap, demo, preset=preset)
    result = refine(scene, trial.executed, timing=timing, settings=settings, tune_grasp=tune_grasp,
                    robust_copies=robust_copies, progress=progress)  # fmt: skip
    best_scene = (
        scene
        if result.best.candidate.grasp == 0
        else build(scene.cap, scene.hand_xml, scene.variation, result.grasp)
    )
    replayed = rollout(best_scene, scene_controls(best_scene, trial.executed, result.magnitudes, timing))
    wall = time.perf_counter() - clock
    return CapRefinement(cap, best_scene, trial, result, replayed, timing, settings.seed, wall, robust_copies)
