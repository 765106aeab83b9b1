"""Robustness of a refined policy under perturbed physics."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gist_sim.gist import ActionGist
from gist_sim.policy import PolicyTiming
from gist_sim.progress import progress_bar
from gist_sim.refine.objective import Candidate
from gist_sim.refine.record import RefinedPolicy
from gist_sim.refine.scene_evaluator import PERTURBATIONS, PerturbationRanges, SceneEvaluator
from gist_sim.scene import Scene, SceneVariation, build, cap_spec
from gist_sim.sim import Simulator


@dataclass
class RobustnessReport:
    """How a refined policy fares on perturbed copies of its scene."""

    cap: int
    rotations_deg: list[float]  # per sample (nan: the rollout went unstable)
    holding: list[tuple[str, ...]]  # digits on the cap at the end, per sample
    variations: list[SceneVariation]
    target_deg: float
    window_deg: float
    wall_time_s: float

    @property
    def within(self) -> list[bool]:
        return list(_within(self.rotations_deg, self.target_deg, self.window_deg))

    @property
    def rate(self) -> float:
        """Fraction of samples within target +- window."""
        return float(np.mean(self.within)) if self.within else 0.0

    def miss_profile(self) -> dict[str, tuple[float, float]]:
        """Per perturbation, its mean over the runs outside the window (unstable ones included)
        and over those within (NaN where there are none): which perturbation the misses share,
        e.g. a low contact friction, where the tip slides over the cap."""
        within = np.asarray(self.within, dtype=bool)
        values = {
            "friction_scale": [v.friction_scale for v in self.variations],
            "thread_friction_scale": [v.thread_friction_scale for v in self.variations],
            "kp_scale": [v.kp_scale for v in self.variations],
            "mount_offset_mm": [1000.0 * float(np.linalg.norm(v.mount_offset)) for v in self.variations],
        }

        def mean(x: np.ndarray) -> float:
            return float(x.mean()) if x.size else float("nan")

        return {
            name: (mean(np.asarray(x)[~within]), mean(np.asarray(x)[within])) for name, x in values.items()
        }

    def to_json(self) -> dict:
        rotations = np.asarray(self.rotations_deg, dtype=float)
        finite = bool(np.isfinite(rotations).any())
        return {
            "cap": self.cap,
            "samples": len(self.rotations_deg),
            "within": int(sum(self.within)),
            "rate": self.rate,
            "target_deg": self.target_deg,
            "window_deg": self.window_deg,
            "mean_deg": float(np.nanmean(rotations)) if finite else None,  # null: every run unstable
            "sd_deg": float(np.nanstd(rotations)) if finite else None,
            "min_deg": float(np.nanmin(rotations)) if finite else None,
            "wall_time_s": self.wall_time_s,
            "miss_profile": {  # null where no run is outside (or none within)
                name: {"outside": _number(outside), "within": _number(within)}
                for name, (outside, within) in self.miss_profile().items()
            },
            "runs": [
                {"rotation_deg": _number(r), "holding": list(h), **dataclasses.asdict(v)}  # null: unstable
                for r, h, v in zip(self.rotations_deg, self.holding, self.variations, strict=True)
            ],
        }


@dataclass(frozen=True)
class GainOutcome:
    """A refined policy with some digits' travels scaled by `gain`, on the nominal scene and on
    perturbed ones (`gain_study`)."""

    gain: float
    nominal_deg: float
    rotations_deg: tuple[float, ...]  # per perturbed scene (nan: unstable)
    within: tuple[bool, ...]  # per perturbed scene, within target +- window

    def to_json(self) -> dict:
        return {"gain": self.gain, "nominal_deg": _number(self.nominal_deg), "within": int(sum(self.within)),
                "samples": len(self.within),
                "rotations_deg": [_number(r) for r in self.rotations_deg]}  # fmt: skip (null: unstable)


def gain_study(
    cap: int,
    refined: RefinedPolicy,
    gist: ActionGist,
    gains: Sequence[float],
    digits: Sequence[str],
    variations: Sequence[SceneVariation],
    window_deg: float = 10.0,
    target_deg: float = 90.0,
    progress: bool = False,
) -> list[GainOutcome]:
    """`refined` with the travels of `digits` times each gain, on the nominal scene and on the
    perturbed `variations` (each solving its own pre-grasp, as in `robustness`): how a common
    gain trades the nominal turn against the share of perturbed scenes within the window. The
    scenes are built once; every gain runs in one batch."""
    scenes = _scenes(cap, [SceneVariation(), *variations], refined, progress=progress)  # nominal first
    with Simulator(scenes[0]) as simulator:
        evaluator = SceneEvaluator(simulator, [scenes], gist, refined.timing)
        candidates = [Candidate(refined.magnitudes.scaled(digits, g)) for g in gains]
        outcomes = evaluator(candidates, with_copies=True)
    return [
        GainOutcome(
            float(g),
            o.rotation_deg,
            o.rotations_deg[1:],
            _within(o.rotations_deg[1:], target_deg, window_deg),
        )
        for g, o in zip(gains, outcomes, strict=True)
    ]


def _within(rotations_deg: Sequence[float], target_deg: float, window_deg: float) -> tuple[bool, ...]:
    """Per rotation, whether it ends within target +- window (an unstable run's nan never does)."""
    return tuple(bool(abs(r - target_deg) <= window_deg) for r in rotations_deg)


def _scenes(
    cap: int,
    variations: Sequence[SceneVariation],
    refined: RefinedPolicy,
    hand_xml: str | Path | None = None,
    cap_diameter: float | None = None,
    progress: bool = False,
) -> list[Scene]:
    """Cap `cap`'s scene under each variation, each solving its own pre-grasp with `refined`'s options."""
    spec = cap_spec(cap, cap_diameter)
    return [
        build(spec, hand_xml, v, refined.grasp)
        for v in progress_bar(variations, desc=f"perturbed scenes cap{cap}", leave=False, shown=progress)
    ]


def _number(value: float) -> float | None:
    return None if np.isnan(value) else value


def robustness(
    cap: int,
    refined: RefinedPolicy,
    gist: ActionGist,
    samples: int = 32,
    seed: int = 0,
    ranges: PerturbationRanges = PERTURBATIONS,
    window_deg: float = 10.0,
    target_deg: float = 90.0,
    timing: PolicyTiming | None = None,
    hand_xml: str | Path | None = None,
    cap_diameter: float | None = None,
    progress: bool = False,
) -> RobustnessReport:
    """Run `refined` on `samples` seeded perturbations of cap `cap`'s scene (one batch of rollouts).

    Each perturbed scene solves its own pre-grasp (the scene module's definition of a varied
    scene: the hand still finds the cap), so the study tests the open-loop steps, not the IK.
    `timing` defaults to the one stored in the refined record.
    """
    clock = time.perf_counter()
    timing = timing or refined.timing
    variations = ranges.sample(samples, seed)
    scenes = _scenes(cap, variations, refined, hand_xml, cap_diameter, progress)
    with Simulator(scenes[0]) as simulator:
        evaluator = SceneEvaluator(simulator, [[s] for s in scenes], gist, timing)
        outcomes = evaluator([Candidate(refined.magnitudes, k) for k in range(len(scenes))])
    return RobustnessReport(
        cap=cap,
        rotations_deg=[o.rotation_deg for o in outcomes],
        holding=[o.digits for o in outcomes],
        variations=variations,
        target_deg=target_deg,
        window_deg=window_deg,
        wall_time_s=time.perf_counter() - clock,
    )
