"""What the refiner aims for and what it records.

The settings (target, tolerance, budget, the search's knobs), a candidate (magnitudes on a
pre-grasp option) and its outcome, the evaluator interface that runs candidates, the score
that ranks them, and the history entries and result of a refinement.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from gist_sim.errors import GistSimError
from gist_sim.glove import FINGERS
from gist_sim.grasp import GraspParams
from gist_sim.policy import StepMagnitudes
from gist_sim.validate import MAX_BUDGET, MAX_SEED, is_power_of_two

#: The start's gain sweep when the start is already a refined policy (a size law or a record):
#: chosen on the law's check sizes 27.5, 35, 47.5 and 75 mm, where it reached 90 +- 5 in 2, 4, 1
#: and 18 rollouts (with 1, 0.9, 1.1, 1.2: 3, none, 1, 18 of 20).
WARM_SWEEP_GAINS: tuple[float, ...] = (1.0, 1.05, 1.1, 0.95)

#: The common gains the polish tries on an accepted hit's travels (1.0: the hit itself).
POLISH_GAINS: tuple[float, ...] = (0.90, 0.92, 0.94, 0.96, 0.98, 1.0, 1.02, 1.04)

#: The lighter pre-grasp squeezes the robust refinement's polish also tries, relative to the
#: accepted hit's (mm; 0, the hit's own, is always tried). Chosen on the committed travels' 64
#: Sobol copies: 2.0 / 2.5 / 3.0 mm brought cap 1 51 / 55 / 59, cap 2 63 / 62 / 62, cap 3
#: 64 / 63 / 62 and cap 4 63 / 63 / 63 within 90 +- 10; 1.5 mm cost cap 1 most (44).
POLISH_SQUEEZE_OFFSETS_MM: tuple[float, ...] = (-1.0, -0.5)

#: The smallest search batch: `cma` mirrors populations below 6 (its `CMA_mirrors` default), and
#: a mirrored `ask` does not return the injected line proposals first (measured with cma 4.6:
#: altered or moved back on every second batch at 2 to 5), so the search would run and label
#: other points than it proposed. From 6 on they come back first and unchanged.
MIN_BATCH_SIZE = 6

#: What a candidate is scored on: "nominal", the nominal scene (perturbed copies only verify its
#: hits), or "robust", the nominal scene and every perturbed copy (the mean error over them).
OBJECTIVES: tuple[str, ...] = ("nominal", "robust")

#: The digits whose magnitudes are tuned (the little finger is curled away from the cap).
TUNED_FINGERS: tuple[str, ...] = ("thumb", "first", "middle", "ring")


@dataclass(frozen=True)
class RefineSettings:
    """What the refiner aims for and how much it may spend."""

    target_deg: float = 90.0
    tolerance_deg: float = 5.0
    robust_window_deg: float = 10.0  # with perturbed copies, an accepted hit's copies end within this
    robust_share: float = 1.0  # ... this share of them at least
    objective: str = "nominal"  # see OBJECTIVES
    budget: int = 60  # rollouts
    batch_size: int = 6  # candidates per search batch (a multiple of the rollout threads)
    line_candidates: int = 2  # line-search proposals in each search batch
    min_digits: int = 2  # digits that must still touch the cap at the end
    max_penetration_mm: float = 2.0
    unheld_penalty_deg: float = 45.0
    thumb_off_penalty_deg: float = 3.0
    max_quanta: int = 400  # upper end of the lattice (200 deg of travel at 0.5 deg)
    sweep_gains: tuple[float, ...] = (1.0, 2.0, 3.0, 4.0)  # the start's gain sweep in the screen
    screen_tolerance_deg: float = 1.0  # a group whose removal adds more than this works against
    grasp_probes: int = 2  # candidates each further pre-grasp option runs in the screen
    max_gain_factor: float = 4.0  # the informed directions scale the start's gain by at most this
    sigma_fraction: float = 0.5  # CMA-ES initial step, as a fraction of the mean tuned quanta
    centre: bool = True  # after a hit in the outer half of the tolerance, one more step toward the target
    tuned_fingers: tuple[str, ...] = TUNED_FINGERS
    #: After an accepted hit, its travels at each of `polish_gains` on this many further copies (a
    #: power of two: a Sobol design; 0: no polish); see `gist_sim.refine.polish`.
    polish_copies: int = 0
    polish_gains: tuple[float, ...] = POLISH_GAINS
    #: ... at the accepted hit's pre-grasp squeeze plus each of these (mm; empty: its own only)
    polish_squeeze_offsets_mm: tuple[float, ...] = ()
    seed: int = 0

    def __post_init__(self) -> None:
        if not 1 <= self.budget <= MAX_BUDGET:
            raise GistSimError(f"the refine budget must be 1 to {MAX_BUDGET:,} rollouts, got {self.budget}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed <= MAX_SEED:
            # cma takes seed + 1 and reads 0 as "seed from the clock": a negative seed is not reproducible
            raise GistSimError(f"the refine seed must be 0 to {MAX_SEED}, got {self.seed!r:.20}")
        if self.tolerance_deg <= 0:
            raise GistSimError(f"the tolerance must be positive, got {self.tolerance_deg}")
        if not self.screen_tolerance_deg >= 0:  # 0: any group whose removal adds a turn works against
            raise GistSimError(f"the screen tolerance must be >= 0, got {self.screen_tolerance_deg}")
        positive = {
            "robust window": self.robust_window_deg,
            "maximum gain factor": self.max_gain_factor,
            "CMA-ES step fraction (sigma_fraction)": self.sigma_fraction,
        }
        for name, value in {"target": self.target_deg, **positive}.items():
            if not math.isfinite(value) or (name in positive and value <= 0):
                kind = "positive" if name in positive else "finite"
                raise GistSimError(f"the {name} must be {kind}, got {value}")
        if not self.sweep_gains or not all(math.isfinite(g) and g > 0 for g in self.sweep_gains):
            gains = list(self.sweep_gains)
            raise GistSimError(f"the sweep gains must be one or more positive numbers, got {gains}")
        if self.min_digits < 0 or self.grasp_probes < 0:
            raise GistSimError("the minimum digits held and the pre-grasp probes cannot be negative")
        if self.objective not in OBJECTIVES:
            raise GistSimError(f"the objective must be one of {list(OBJECTIVES)}, got {self.objective!r:.40}")
        if not 0.0 < self.robust_share <= 1.0:
            raise GistSimError(f"the robust share must be in (0, 1], got {self.robust_share}")
        if self.batch_size < MIN_BATCH_SIZE:
            raise GistSimError(
                f"the batch size must be at least {MIN_BATCH_SIZE} (CMA-ES mirrors smaller populations and "
                f"then returns other points than the line proposals it was given), got {self.batch_size}"
            )
        if not 0 <= self.line_candidates <= self.batch_size:
            raise GistSimError(
                f"the line candidates must be 0 to the batch size {self.batch_size}, "
                f"got {self.line_candidates}"
            )
        if self.polish_copies and not is_power_of_two(self.polish_copies):
            raise GistSimError(f"the polish copies must be 0 or a power of two, got {self.polish_copies}")
        if not self.polish_gains or not all(math.isfinite(g) and g > 0 for g in self.polish_gains):
            raise GistSimError(f"the polish gains must be positive, got {list(self.polish_gains)}")
        offsets = list(self.polish_squeeze_offsets_mm)
        if not np.all(np.isfinite(offsets)):
            raise GistSimError(f"the polish squeeze offsets must be finite, got {offsets}")
        unknown = sorted(set(self.tuned_fingers) - set(FINGERS))
        if unknown or not self.tuned_fingers:
            raise GistSimError(f"tuned fingers must be a non-empty subset of {list(FINGERS)}, got {unknown}")


@dataclass(frozen=True)
class Candidate:
    """Magnitudes to try, on pre-grasp option `grasp` (an index into the evaluator's options)."""

    magnitudes: StepMagnitudes
    grasp: int = 0


@dataclass(frozen=True)
class Outcome:
    """What one candidate did: the nominal scene's result and the rotation on every copy."""

    rotation_deg: float  # nominal scene
    digits: tuple[str, ...]  # digits whose distal link touches the cap at the end (nominal)
    penetration_mm: float  # deepest hand-cap contact during the rollout (nominal)
    rotations_deg: tuple[float, ...] = ()  # every scene copy, nominal first (empty: nominal only)

    @property
    def all_rotations(self) -> tuple[float, ...]:
        return self.rotations_deg or (self.rotation_deg,)


class Evaluator:
    """Runs a batch of candidates on the nominal scene, and with `with_copies` also on `copies`
    perturbed copies of it (a candidate then costs 1 + copies rollouts)."""

    copies: int = 0

    def __call__(self, candidates: Sequence[Candidate], with_copies: bool = False) -> list[Outcome]:
        raise NotImplementedError  # pragma: no cover - interface


EvaluateFn = Callable[..., Sequence[Outcome]]


@dataclass(frozen=True)
class Evaluation:
    """One entry of the history."""

    index: int
    batch: int
    stage: str  # the search stage: "screen", "sweep", "probe", "line", "cma", "centre", "verify" or "polish"
    candidate: Candidate
    outcome: Outcome
    held: bool
    within_tolerance: bool
    score: float
    rollouts: int  # what it cost: 1, or 1 + copies when run on the perturbed copies too
    #: `robust_share` of the perturbed copies within the robust window (None: not run on copies)
    robust: bool | None
    converged: bool  # held, within tolerance, and robust when the refinement has copies

    def to_dict(self) -> dict:
        o = self.outcome
        return {
            "index": self.index,
            "batch": self.batch,
            "stage": self.stage,
            "grasp": self.candidate.grasp,
            "quanta": self.candidate.magnitudes.quanta.tolist(),
            "rotation_deg": o.rotation_deg,
            "rotations_deg": list(o.all_rotations),
            "digits": list(o.digits),
            "penetration_mm": o.penetration_mm,
            "rollouts": self.rollouts,
            "held": self.held,
            "within_tolerance": self.within_tolerance,
            "robust": self.robust,
            "converged": self.converged,
            "score": self.score,
        }


@dataclass(frozen=True)
class GainCount:
    """One gain of the polish at one pre-grasp squeeze: its nominal rotation and its count on
    the polish copies."""

    gain: float
    squeeze_mm: float  # the pre-grasp's squeeze it ran on
    rotation_deg: float  # nominal scene
    within_window: int  # polish copies within target +- robust window
    within_tolerance: int  # ... within target +- tolerance
    #: the accepted hit itself (gain 1, its squeeze), or the search would accept it (held, within
    #: tolerance, its copies agreeing)
    eligible: bool

    def rank(self, squeeze_mm: float) -> tuple[int, int, float, float]:
        """Higher is better: the count within the window, then within the tolerance, then the
        gain nearest 1, then the squeeze nearest `squeeze_mm` (the accepted hit's). A tie left
        (gains 0.98 and 1.02) goes to the pair the polish ran first: the lower gain."""
        return (self.within_window, self.within_tolerance, -abs(self.gain - 1.0),
                -abs(self.squeeze_mm - squeeze_mm))  # fmt: skip


@dataclass(frozen=True)
class Polish:
    """What the polish tried and kept (the record's `polish` key)."""

    gain: float  # the kept gain (1.0: the accepted hit's travels unchanged)
    squeeze_mm: float  # the kept pre-grasp squeeze
    counts: tuple[GainCount, ...]
    copies: int  # polish copies (Sobol design)
    seed: int  # the design's scramble seed
    rollouts: int
    rotations_deg: tuple[tuple[float, ...], ...]  # per count, every polish copy's rotation

    def to_json(self) -> dict:
        return {
            "gain": self.gain,
            "squeeze_mm": self.squeeze_mm,
            "copies": self.copies,
            "design": "scrambled Sobol",
            "seed": self.seed,
            "rollouts": self.rollouts,
            "gains": [
                {"gain": c.gain, "squeeze_mm": c.squeeze_mm, "rotation_deg": c.rotation_deg,
                 "within_window": c.within_window, "within_tolerance": c.within_tolerance,
                 "eligible": c.eligible,
                 "rotations_deg": [None if np.isnan(r) else r for r in rotations]}
                for c, rotations in zip(self.counts, self.rotations_deg, strict=True)
            ],
        }  # fmt: skip


@dataclass
class RefineResult:
    """The outcome of a refinement: converged or not, the best candidate and the whole history."""

    converged: bool
    best: Evaluation
    history: list[Evaluation]
    rollouts: int
    settings: RefineSettings
    notes: list[str] = field(default_factory=list)
    #: the pre-grasp options, by index: the search's, then any the polish added (its squeezes)
    grasps: list[GraspParams] = field(default_factory=list)
    tune_grasp: bool = False  # the declared pre-grasp options competed in the search
    wall_time_s: float = 0.0
    #: the best also ended within the robust window on `robust_share` of the copies (None: no copies,
    #: or the budget ran out before the reported hit ran on them)
    robust: bool | None = None
    #: Undetermined axes ("ring v3") whose travel this search held because they carried an earlier
    #: search's turn (`gist_sim.refine.carrying`), and those earlier searches: held_axes, rollouts,
    #: rotation_deg (their best's), furthest_deg and furthest_held_deg (`furthest_rotation_deg`),
    #: carrying_axes. `rollouts` counts them all; `history` is this search's.
    held_axes: tuple[str, ...] = ()
    axis_passes: list[dict] = field(default_factory=list)
    polish: Polish | None = None  # the last stage's gains (None: not polished); `best` is its kept entry

    @property
    def magnitudes(self) -> StepMagnitudes:
        return self.best.candidate.magnitudes

    @property
    def grasp(self) -> GraspParams | None:
        """The pre-grasp the best candidate ran on (None when the evaluator had no named options)."""
        return self.grasps[self.best.candidate.grasp] if self.grasps else None

    def to_json(self) -> dict:
        """JSON-ready: converged, rollouts, the best candidate, the grasp and the whole history."""
        best = self.best.to_dict()
        return {
            "converged": self.converged,
            "robust": self.robust,
            "rollouts": self.rollouts,
            "held_axes": list(self.held_axes),
            "axis_passes": list(self.axis_passes),
            "polish": None if self.polish is None else self.polish.to_json(),
            "rotation_deg": self.best.outcome.rotation_deg,
            "magnitudes": self.magnitudes.to_dict(),
            "grasp": None if self.grasp is None else dataclasses.asdict(self.grasp),
            "grasp_options": [dataclasses.asdict(g) for g in self.grasps],
            "best": best,
            "wall_time_s": self.wall_time_s,
            "settings": dataclasses.asdict(self.settings),
            "notes": list(self.notes),
            "history": [e.to_dict() for e in self.history],
        }


def is_held(outcome: Outcome, settings: RefineSettings) -> bool:
    """At least `min_digits` digits on the cap and penetration below the limit."""
    return len(outcome.digits) >= settings.min_digits and outcome.penetration_mm < settings.max_penetration_mm


def is_robust(outcome: Outcome, settings: RefineSettings) -> bool:
    """At least `robust_share` of the perturbed copies (the rotations after the nominal one)
    within the robust window (an unstable copy, NaN, counts as outside)."""
    copies = np.asarray(outcome.all_rotations[1:])
    within = np.abs(copies - settings.target_deg) <= settings.robust_window_deg
    return bool(np.mean(within) >= settings.robust_share - 1e-9)


def aimed_rotation_deg(outcome: Outcome, settings: RefineSettings) -> float:
    """The rotation the line search aims at the target: the nominal one, or with the robust
    objective the median over every scene the candidate ran on."""
    if settings.objective == "robust":
        return float(np.median(outcome.all_rotations))
    return outcome.rotation_deg


def score(outcome: Outcome, settings: RefineSettings) -> float:
    """Mean |rotation - target| over the copies, plus the not-held and thumb-off penalties (lower: better)."""
    error = float(np.mean(np.abs(np.asarray(outcome.all_rotations) - settings.target_deg)))
    if not np.isfinite(error):
        return float("inf")
    if not is_held(outcome, settings):
        error += settings.unheld_penalty_deg
    if "thumb" not in outcome.digits:
        error += settings.thumb_off_penalty_deg
    return error


def furthest_rotation_deg(history: Sequence[Evaluation], held_only: bool = False) -> float | None:
    """The most positive nominal rotation among the evaluations of `history` (None: none).

    A control succeeds if the refiner can make it turn the cap at all, so its strongest
    attempt counts, not the one the refiner reports as closest to the target; by default held
    or not (a cap turned and dropped was still turned), with `held_only` only those that kept
    the cap held (the refiner's own rule for a success). Unstable candidates (NaN) are skipped.
    """
    rotations = [
        e.outcome.rotation_deg
        for e in history
        if math.isfinite(e.outcome.rotation_deg) and (e.held or not held_only)
    ]
    return max(rotations, default=None)


def best_first(history: Sequence[Evaluation]) -> list[Evaluation]:
    """The evaluations by score, lowest (best) first; ties go to the earlier."""
    return sorted(history, key=lambda e: (e.score, e.index))
