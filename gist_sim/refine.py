"""The iterative refiner: step magnitudes (and, declared, the pre-grasp) that turn a cap by 90 degrees.

The problem is one equation in many unknowns: the final cap rotation must hit the target
(90 +- 5 deg) with the cap still held (at least two digits in contact, penetration under
2 mm). Its solutions form a large set, and along any good *direction* of the magnitudes
(a pattern of per-group ratios) the rotation grows with a common *gain* from about 0 at
zero steps. The method uses both facts, in batches that keep every rollout thread busy:

1. Screen. The start magnitudes at gains x1..x4; at the gain that turned the cap furthest
   (held preferred), the start with each tuned group switched off in turn, which measures
   what every group contributes in context (some work against unscrewing and must be free to
   reach zero); then two informed directions from those effects, each at the gain a linear
   model predicts for the target. Further pre-grasp options (the declared grasp tunables:
   placement angles and squeeze, `grasp_variants`, each its own pre-grasp solve) run the
   best candidates so far; the option with the best candidate is kept.
2. Search. CMA-ES (`cma`, seeded) over the tuned quanta, started at the best candidate. Each
   batch holds line-search proposals (the best directions at the gain a secant predicts:
   regula falsi once the target is bracketed, below any gain where the cap was lost) and
   CMA-ES samples run at the gain the best line predicts, so CMA-ES explores directions and
   every sample is a real attempt. Every candidate is rounded onto the lattice (whole,
   non-negative quanta, at most `max_quanta`); no lattice point runs twice; signs are never
   touched: they live in `gist_sim.policy.JOINT_SIGNS`.
3. Verify (robust optima). With perturbed copies of the scene, every nominal hit (within
   tolerance, held) is run on the copies too; it is accepted when every copy ends within the
   robust window (90 +- 10), otherwise the search goes on (its score now includes the copies).
4. Stop at the first accepted hit, or when the budget (rollouts, every scene copy counted) is
   spent. A hit in the outer half of the tolerance gets one more secant step (kept if better).
   The result says converged (the target met nominally) or not, whether the copies agreed,
   the best candidate and the whole history.

The score of a candidate is the mean |rotation - target| over the scenes it ran on, plus a
penalty when the cap is not held and a smaller one when the thumb has left the cap (a turn
between thumb and fingers is preferred, as a person does it).
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import cma
import numpy as np

from gist_sim import validate
from gist_sim.errors import GistSimError
from gist_sim.files import write_atomically
from gist_sim.gist import PRESETS, ActionGist
from gist_sim.glove import FINGERS, MAX_FRAMES
from gist_sim.grasp import GraspParams
from gist_sim.paths import DATA_DIR, HAND_XML, REPO_ROOT
from gist_sim.policy import DEFAULT_TIMING, GROUPS, PolicyTiming, StepMagnitudes, scene_controls
from gist_sim.provenance import software_versions
from gist_sim.scene import Scene, SceneVariation, build, cap_spec
from gist_sim.scene import load as load_scene
from gist_sim.sim import RolloutResult, Simulator, rollout
from gist_sim.trial import Trial, load_trial

#: The digits whose magnitudes are tuned (the little finger is curled away from the cap).
TUNED_FINGERS: tuple[str, ...] = ("thumb", "first", "middle", "ring")


@dataclass(frozen=True)
class RefineSettings:
    """What the refiner aims for and how much it may spend."""

    target_deg: float = 90.0
    tolerance_deg: float = 5.0
    robust_window_deg: float = 10.0  # with perturbed copies, every copy must end within this
    budget: int = 60  # rollouts
    batch_size: int = 6  # candidates per search batch (a multiple of the rollout threads)
    line_candidates: int = 2  # line-search proposals in each search batch
    min_digits: int = 2  # digits that must still touch the cap at the end
    max_penetration_mm: float = 2.0
    unheld_penalty_deg: float = 45.0
    thumb_off_penalty_deg: float = 3.0
    max_quanta: int = 100  # upper end of the lattice (5 deg per tick at 0.05 deg)
    sweep_gains: tuple[float, ...] = (1.0, 2.0, 3.0, 4.0)  # the start's gain sweep in the screen
    screen_tolerance_deg: float = 1.0  # a group whose removal adds more than this works against
    grasp_probes: int = 2  # candidates each further pre-grasp option runs in the screen
    max_gain_factor: float = 4.0  # the informed directions scale the start's gain by at most this
    sigma_fraction: float = 0.5  # CMA-ES initial step, as a fraction of the mean tuned quanta
    centre: bool = True  # after a hit in the outer half of the tolerance, one more step toward the target
    tuned_fingers: tuple[str, ...] = TUNED_FINGERS
    seed: int = 0

    def __post_init__(self) -> None:
        if self.budget < 1:
            raise GistSimError(f"the refine budget must be at least 1 rollout, got {self.budget}")
        if self.tolerance_deg <= 0:
            raise GistSimError(f"the tolerance must be positive, got {self.tolerance_deg}")
        if self.batch_size < 1 or not 0 <= self.line_candidates <= self.batch_size:
            raise GistSimError("the batch size must be positive and the line candidates within it")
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
    stage: str  # "screen", "line" or "cma"
    candidate: Candidate
    outcome: Outcome
    held: bool
    within_tolerance: bool
    score: float
    rollouts: int  # what it cost: 1, or 1 + copies when run on the perturbed copies too
    robust: bool | None  # every perturbed copy within the robust window (None: not run on copies)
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


@dataclass
class RefineResult:
    """The outcome of a refinement: converged or not, the best candidate and the whole history."""

    converged: bool
    best: Evaluation
    history: list[Evaluation]
    rollouts: int
    settings: RefineSettings
    notes: list[str] = field(default_factory=list)
    grasps: list[GraspParams] = field(default_factory=list)  # the pre-grasp options, by index
    wall_time_s: float = 0.0
    robust: bool | None = None  # the best also ended within the robust window on every copy (None: no copies)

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


# ---------------------------------------------------------------------------------------------
# The lattice


def tuned_mask(settings: RefineSettings) -> np.ndarray:
    """(5, 3) bool: the magnitude entries the refiner changes."""
    mask = np.zeros((len(FINGERS), len(GROUPS)), dtype=bool)
    for finger in settings.tuned_fingers:
        mask[FINGERS.index(finger)] = True
    return mask


def to_lattice(x: np.ndarray, start: StepMagnitudes, mask: np.ndarray, max_quanta: int) -> StepMagnitudes:
    """The start magnitudes with the tuned entries set to `x` rounded to whole quanta in [0, max_quanta]."""
    quanta = start.quanta.copy()
    quanta[mask] = np.clip(np.round(np.asarray(x, dtype=float)), 0, max_quanta)
    return StepMagnitudes(quanta, start.quantum_deg)


def _effects(x: np.ndarray, rotation: float, without: Sequence[Evaluation]) -> np.ndarray:
    """Per tuned group, the rotation it contributes at `x` (rotation minus the rotation without it)."""
    effects = np.zeros(x.size)
    rotations = iter(e.outcome.rotation_deg for e in without)
    for i in range(x.size):
        if x[i] > 0:
            effects[i] = rotation - next(rotations)
    return np.nan_to_num(effects)


def informed_directions(x0: np.ndarray, effects: np.ndarray, settings: RefineSettings) -> list[np.ndarray]:
    """Two directions from the screen, each at the gain a linear model predicts for the target.

    "helpful": the start with every group that turned the cap backwards (effect below
    -`screen_tolerance_deg`) switched off; "weighted": each group scaled by 1 + effect / the
    largest |effect| (0 to 2: the strongest helper doubled, the strongest hinderer off).
    The model is r(x) = sum_i (effect_i / x0_i) x_i; without a positive prediction the gain
    stays that of the start.
    """
    active = x0 > 0
    per_quantum = np.where(active, effects / np.where(active, x0, 1.0), 0.0)
    helpful = np.where(effects < -settings.screen_tolerance_deg, 0.0, x0)
    largest = float(np.max(np.abs(effects))) or 1.0
    weighted = x0 * np.clip(1.0 + effects / largest, 0.0, 2.0)
    directions = []
    for x in (helpful, weighted):
        predicted = float(per_quantum @ x)
        scale = settings.target_deg / predicted if predicted > 0 else 1.0
        directions.append(x * float(np.clip(scale, 0.5, settings.max_gain_factor)))
    return directions


@dataclass
class _Line:
    """A direction in quanta space and the (gain, rotation, held) seen along it (origin included)."""

    direction: np.ndarray  # unit sum
    points: list[tuple[float, float, bool]]

    @classmethod
    def through(cls, x: np.ndarray, rotation: float) -> _Line:
        gain = float(np.sum(x))
        return cls(x / gain, [(0.0, 0.0, True), (gain, rotation, True)])

    def holds(self, x: np.ndarray) -> bool:
        """Whether lattice point `x` is this direction at some gain (to within rounding)."""
        gain = float(np.sum(x))
        return gain > 0 and bool(np.all(np.abs(np.round(self.direction * gain) - x) <= 1.0))

    def next_gain(self, target: float, best_gain: float) -> float | None:
        """The gain to try next on this line, or None when the line has nothing new to offer.

        Regula falsi inside the tightest bracket of the target; without a bracket, a secant
        through the two held points nearest the target, unless a larger gain already turned
        the cap less (the rotation peaks below it: then half-way there). Only points where the
        cap stayed held enter the secant; the smallest gain at which it was lost caps the
        proposal (half-way to it); no step goes beyond x2 or below x0.5 of the best gain.
        """
        held = sorted((g, r) for g, r, h in self.points if h)
        lost = [g for g, _, h in self.points if not h and g > best_gain]
        below = [p for p in held if p[1] < target]
        above = [p for p in held if p[1] >= target]
        peak_g, peak_r = max(held, key=lambda p: p[1])
        past_peak = [g for g, r in held if g > peak_g]
        if below and above:
            (g0, r0), (g1, r1) = max(below, key=lambda p: p[1]), min(above, key=lambda p: p[1])
            gain = g0 + (target - r0) * (g1 - g0) / (r1 - r0)
        elif not above and past_peak:
            gain = 0.5 * (peak_g + min(past_peak))
        else:
            (g0, r0), (g1, r1) = sorted(held, key=lambda p: abs(p[1] - target))[:2]
            if r1 == r0 or (g1 - g0) * (r1 - r0) <= 0:
                gain = best_gain * (1.3 if peak_r < target else 0.75)
            else:
                gain = g0 + (target - r0) * (g1 - g0) / (r1 - r0)
        gain = float(np.clip(gain, 0.5 * best_gain, 2.0 * best_gain))
        if lost and gain >= min(lost):
            gain = 0.5 * (best_gain + min(lost))
        if any(abs(gain - g) < 1.0 for g, _, _ in self.points):
            return None
        return gain


def _ranked(history: Sequence[Evaluation]) -> list[Evaluation]:
    return sorted(history, key=lambda e: (e.score, e.index))


def _same(a: Evaluation, b: Evaluation) -> bool:
    """The same candidate (grasp option and magnitudes)."""
    return a.candidate.grasp == b.candidate.grasp and np.array_equal(
        a.candidate.magnitudes.quanta, b.candidate.magnitudes.quanta
    )


def _current(history: Sequence[Evaluation]) -> list[Evaluation]:
    """The history without nominal-only evaluations that a later run on the copies superseded."""
    checked = [e for e in history if e.robust is not None]
    return [e for e in history if e.robust is not None or not any(_same(e, c) for c in checked)]


def _robust(outcome: Outcome, settings: RefineSettings) -> bool:
    """Every perturbed copy (the rotations after the nominal one) within the robust window."""
    copies = np.asarray(outcome.all_rotations[1:])
    return bool(np.all(np.abs(copies - settings.target_deg) <= settings.robust_window_deg))


# ---------------------------------------------------------------------------------------------
# The optimiser


def optimise(
    evaluate: EvaluateFn,
    start: StepMagnitudes,
    settings: RefineSettings = RefineSettings(),
    grasp_options: int = 1,
    on_batch: Callable[[list[Evaluation], int], None] | None = None,
) -> RefineResult:
    """Refine `start` until the cap turns by the target (see the module docstring for the method).

    `evaluate(candidates, with_copies)` runs a batch (see `Evaluator`; its `copies` attribute,
    default 0, is how many perturbed scene copies the search stage adds to each candidate);
    `grasp_options` is how many pre-grasp options it offers; `on_batch` is called after each
    batch with the new evaluations and the rollouts spent so far.
    """
    copies = int(getattr(evaluate, "copies", 0))
    if 1 + copies > settings.budget:
        raise GistSimError(
            f"one candidate costs {1 + copies} rollouts: raise the budget above {settings.budget}"
        )
    mask = tuned_mask(settings)
    x0 = start.quanta[mask].astype(float)
    history: list[Evaluation] = []
    notes: list[str] = []

    def spent() -> int:
        return sum(e.rollouts for e in history)

    def run(
        xs: Sequence[np.ndarray], grasps: Sequence[int], stages: Sequence[str], with_copies: bool = False
    ) -> list[Evaluation]:
        cost = 1 + (copies if with_copies else 0)
        affordable = (settings.budget - spent()) // cost
        xs, grasps, stages = list(xs)[:affordable], list(grasps)[:affordable], list(stages)[:affordable]
        if not xs:
            return []
        lattice = [to_lattice(x, start, mask, settings.max_quanta) for x in xs]
        candidates = [Candidate(m, g) for m, g in zip(lattice, grasps, strict=True)]
        outcomes = list(evaluate(candidates, with_copies) if copies else evaluate(candidates))
        if len(outcomes) != len(candidates):
            raise GistSimError(
                f"the evaluator returned {len(outcomes)} outcomes for {len(candidates)} candidates"
            )
        batch = 1 + (history[-1].batch if history else 0)
        new = []
        for candidate, outcome, stage in zip(candidates, outcomes, stages, strict=True):
            held = bool(is_held(outcome, settings))
            within = bool(abs(outcome.rotation_deg - settings.target_deg) <= settings.tolerance_deg)
            robust = _robust(outcome, settings) if with_copies and copies else None
            converged = held and within and (copies == 0 or robust is True)
            index = len(history) + len(new)
            scored = score(outcome, settings)
            new.append(
                Evaluation(
                    index, batch, stage, candidate, outcome, held, within, scored, cost, robust, converged
                )
            )
        history.extend(new)
        if on_batch is not None:
            on_batch(new, spent())
        return new

    def finished() -> bool:
        return any(e.converged for e in history) or settings.budget - spent() < 1 + copies

    def verify() -> None:
        """With copies, run every nominal hit on them too (it converges if they all agree)."""
        pending = [e for e in history if copies and e.robust is None and e.held and e.within_tolerance]
        pending = [e for e in pending if not any(o.robust is not None and _same(o, e) for o in history)]
        if pending and not finished():
            run([quanta_of(e) for e in pending], [e.candidate.grasp for e in pending],
                ["verify"] * len(pending), with_copies=True)  # fmt: skip

    def quanta_of(e: Evaluation) -> np.ndarray:
        return e.candidate.magnitudes.quanta[mask].astype(float)

    # 1. Screen on option 0: the start at a few gains; then, at the gain that turned the cap
    # furthest (held preferred), the start with each tuned group switched off in turn.
    gains = settings.sweep_gains
    sweep = run([x0 * g for g in gains], [0] * len(gains), ["sweep"] * len(gains))
    verify()
    base = max(sweep, key=lambda e: (e.held, abs(e.outcome.rotation_deg)))
    xs = quanta_of(base)
    n = xs.size
    informed: list[np.ndarray] = []
    if not finished():
        screen = [np.where(np.arange(n) == i, 0.0, xs) for i in range(n) if xs[i] > 0]
        screened = run(screen, [0] * len(screen), ["screen"] * len(screen))
        if len(screened) == len(screen):
            effects = _effects(xs, base.outcome.rotation_deg, screened)
            informed = informed_directions(xs, effects, settings)
        verify()
    # The informed directions on option 0; every other pre-grasp option runs option 0's
    # best candidates so far (a better placement turns the same steps further).
    if not finished():
        run(informed, [0] * len(informed), ["probe"] * len(informed))
        verify()
    leaders = [quanta_of(e) for e in _ranked(history)[: settings.grasp_probes]]
    for grasp in range(1, grasp_options):
        if not finished():
            run(leaders, [grasp] * len(leaders), ["probe"] * len(leaders))
            verify()
    grasp = _ranked(history)[0].candidate.grasp
    if grasp_options > 1:
        notes.append(f"pre-grasp option {grasp} kept after the screen")

    # 2. Search on the kept option: CMA-ES samples plus line-search proposals.
    on_grasp = [e for e in history if e.candidate.grasp == grasp]
    best = _ranked(on_grasp)[0]
    mean = quanta_of(best)
    sigma0 = settings.sigma_fraction * max(1.0, float(np.mean(mean)))
    es = cma.CMAEvolutionStrategy(
        mean, sigma0,
        {"popsize": settings.batch_size, "seed": settings.seed + 1, "bounds": [0, settings.max_quanta],
         "verbose": -9, "CMA_active": False},
    )  # fmt: skip
    lines: dict[int, _Line] = {}
    while not finished():
        ranked = _ranked([e for e in _current(history) if e.candidate.grasp == grasp])
        proposals, gain = _line_proposals(ranked, lines, quanta_of, settings)
        # A lattice point already run (e.g. a proposal clipped at the top of the lattice) is
        # not run again: the rollouts are deterministic.
        seen = {tuple(quanta_of(e)) for e in ranked}
        proposals = [x for x in proposals if tuple(x) not in seen]
        for x in proposals:
            es.inject([x], force=True)
        xs = es.ask()
        # CMA-ES searches directions: each sample runs at the gain the best line predicts
        # for the target, so every sample is a real attempt at it (the objective CMA-ES sees
        # is scale-free).
        trials = [np.asarray(x, dtype=float) for x in xs[: len(proposals)]]
        trials += [_at_gain(np.asarray(x, dtype=float), gain) for x in xs[len(proposals) :]]
        stages = ["line"] * len(proposals) + ["cma"] * (len(xs) - len(proposals))
        new = run(trials, [grasp] * len(xs), stages)
        for e in new:
            x = quanta_of(e)
            for line in lines.values():
                if line.holds(x):
                    line.points.append((float(np.sum(x)), e.outcome.rotation_deg, e.held))
        if len(new) == len(xs):
            es.tell(xs, [min(e.score, 1e6) for e in new])
        verify()

    # 3. Centre: a hit near the edge of the tolerance gets one more secant step on its line,
    # so the reported rotation keeps a margin (the best converged candidate is kept).
    hits = _ranked([e for e in history if e.converged])
    if (
        settings.centre
        and hits
        and abs(hits[0].outcome.rotation_deg - settings.target_deg) > settings.tolerance_deg / 2
    ):
        line = next((line for line in lines.values() if line.holds(quanta_of(hits[0]))), None)
        ranked = [hits[0]] + [e for e in _ranked(_current(history)) if e is not hits[0]]
        proposals, _ = _line_proposals(ranked, {} if line is None else {hits[0].index: line}, quanta_of,
                                       dataclasses.replace(settings, line_candidates=1))  # fmt: skip
        seen = {tuple(quanta_of(e)) for e in history}
        proposals = [x for x in proposals if tuple(x) not in seen]
        run(
            proposals,
            [hits[0].candidate.grasp] * len(proposals),
            ["centre"] * len(proposals),
            with_copies=True,
        )

    accepted = [e for e in history if e.converged]
    # With copies and no hit that they all agree on, the nominal hits still meet the target:
    # the one verified on the copies with the lowest score (their mean error) is reported.
    nominal = [e for e in _current(history) if e.held and e.within_tolerance]
    verified = [e for e in nominal if e.robust is not None]
    best = _ranked(accepted or verified or nominal or _current(history))[0]
    converged = bool(accepted or nominal)
    robust = None if not copies else best.robust is True
    if not converged:
        notes.append(f"not converged in {spent()} rollouts: best {best.outcome.rotation_deg:.1f} deg")
    elif copies and not robust:
        notes.append(
            f"no hit agreed on all {copies} perturbed copies within +-{settings.robust_window_deg:g} deg"
        )
    return RefineResult(converged, best, history, spent(), settings, notes, robust=robust)


def _at_gain(x: np.ndarray, gain: float | None) -> np.ndarray:
    """`x` scaled to sum `gain` (unchanged when there is no gain to match or `x` is all zero)."""
    total = float(np.sum(x))
    return x if gain is None or total <= 0 else x * (gain / total)


def _line_proposals(
    ranked: Sequence[Evaluation],
    lines: dict[int, _Line],
    quanta_of: Callable[[Evaluation], np.ndarray],
    settings: RefineSettings,
) -> tuple[list[np.ndarray], float | None]:
    """Gain-corrected copies of the best distinct directions that turned the cap the right way.

    Returns the proposals and the gain predicted for the best direction (None if there is none).
    """
    proposals: list[np.ndarray] = []
    used: list[_Line] = []
    best_gain = None
    for e in ranked:
        if len(proposals) >= settings.line_candidates:
            break
        x = quanta_of(e)
        if np.sum(x) <= 0 or not e.outcome.rotation_deg > 0 or any(line.holds(x) for line in used):
            continue
        line = next((line for line in lines.values() if line.holds(x)), None)
        if line is None:
            line = lines.setdefault(e.index, _Line.through(x, e.outcome.rotation_deg))
            line.points += [
                (float(np.sum(quanta_of(o))), o.outcome.rotation_deg, o.held)
                for o in ranked
                if o.index != e.index and line.holds(quanta_of(o))
            ]
        gain = line.next_gain(settings.target_deg, float(np.sum(x)))
        if gain is None:
            continue
        best_gain = gain if best_gain is None else best_gain
        proposal = np.clip(np.round(line.direction * gain), 0, settings.max_quanta)
        if np.array_equal(proposal, np.round(x)):
            continue
        used.append(line)
        proposals.append(proposal)
    return proposals, best_gain


# ---------------------------------------------------------------------------------------------
# The physical problem: a gist executed on a cap scene


class SceneEvaluator(Evaluator):
    """Runs candidates as rollouts of one gist on a cap's scenes.

    `options[k]` holds the scenes of pre-grasp option k: the nominal scene first, then its
    perturbed copies (`with_copies` runs a candidate on all of them: 1 + copies rollouts).
    """

    def __init__(self, simulator: Simulator, options: Sequence[Sequence[Scene]], gist: ActionGist,
                 timing: PolicyTiming = DEFAULT_TIMING) -> None:  # fmt: skip
        sizes = {len(scenes) for scenes in options}
        if not options or len(sizes) != 1 or 0 in sizes:
            raise GistSimError("every pre-grasp option needs the same, non-zero number of scenes")
        self.simulator = simulator
        self.options = [list(scenes) for scenes in options]
        self.gist = gist
        self.timing = timing
        self.copies = sizes.pop() - 1

    def __call__(self, candidates: Sequence[Candidate], with_copies: bool = False) -> list[Outcome]:
        n = 1 + (self.copies if with_copies else 0)
        jobs = [(scene, c.magnitudes) for c in candidates for scene in self.options[c.grasp][:n]]
        try:
            results: list[RolloutResult | None] = list(self.run(jobs))
        except GistSimError:
            # One unstable candidate must not end the refinement: run them one by one and
            # score the unstable ones as failures.
            results = []
            for job in jobs:
                try:
                    results += self.run([job])
                except GistSimError:
                    results.append(None)
        return [_outcome(results[k * n : (k + 1) * n]) for k in range(len(candidates))]

    def run(self, jobs: Sequence[tuple[Scene, StepMagnitudes]]) -> list[RolloutResult]:
        """Roll out (scene, magnitudes) pairs in one batch."""
        controls = [scene_controls(scene, self.gist, mags, self.timing) for scene, mags in jobs]
        return self.simulator.run(controls, [scene for scene, _ in jobs])


def _outcome(results: Sequence[RolloutResult | None]) -> Outcome:
    """A candidate's outcome from its rollouts (nominal first); an unstable one counts as lost."""
    rotations = tuple(float("nan") if r is None else r.rotation_deg for r in results)
    nominal = results[0]
    if nominal is None:
        return Outcome(float("nan"), (), float("inf"), rotations)
    return Outcome(nominal.rotation_deg, nominal.holding, nominal.max_penetration_mm, rotations)


@dataclass(frozen=True)
class PerturbationRanges:
    """Half-widths of the uniform perturbations of a scene (the robustness study's defaults)."""

    friction: float = 0.25  # contact friction x (1 +- 0.25)
    thread_friction: float = 0.5  # thread frictionloss x (1 +- 0.5)
    kp: float = 0.2  # every hand actuator's gain x (1 +- 0.2)
    mount_mm: float = 2.0  # wrist mount shifted by +- 2 mm along each world axis

    def sample(self, count: int, seed: int, antithetic: bool = False) -> list[SceneVariation]:
        """`count` seeded variations, uniform within the ranges.

        `antithetic`: in pairs, each draw followed by its mirror image about the nominal scene
        (a small set of copies then brackets the nominal on every axis).
        """
        rng = np.random.default_rng(seed)
        u = rng.uniform(-1.0, 1.0, size=((count + 1) // 2 if antithetic else count, 6))
        if antithetic:
            u = np.stack([u, -u], axis=1).reshape(-1, 6)[:count]
        return [
            SceneVariation(
                friction_scale=float(1.0 + self.friction * row[0]),
                thread_friction_scale=float(1.0 + self.thread_friction * row[1]),
                kp_scale=float(1.0 + self.kp * row[2]),
                mount_offset=tuple(float(v) for v in self.mount_mm / 1000.0 * row[3:]),
            )
            for row in u
        ]


PERTURBATIONS = PerturbationRanges()
#: Perturbed copies every nominal hit is verified on by default (two antithetic pairs). Measured
#: on caps 1, 3, 4 (32 perturbed samples, two seeds): 4 copies raise the mean rate within
#: 90 +- 10 from 60% (none) to 68%; 2 copies reach 65%.
DEFAULT_ROBUST_COPIES = 4
#: Added to the refinement seed for its perturbed copies (the robustness study uses its own seed).
COPY_SEED_OFFSET = 1000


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
    robust_copies: int = DEFAULT_ROBUST_COPIES,
    progress: bool = False,
    nthread: int | None = None,
) -> RefineResult:
    """Refine the step magnitudes that execute `gist` in `scene` (built with pre-grasp `grasp`).

    `initial` defaults to `StepMagnitudes.default()`. With `tune_grasp`, the declared
    `grasp_variants` compete in the screen (each is a new pre-grasp solve). Every nominal hit
    is verified on `robust_copies` perturbed copies of the scene (`PERTURBATIONS`, antithetic,
    seeded by the settings' seed plus `COPY_SEED_OFFSET`); each copy costs a rollout per
    verification. `progress` shows a tqdm bar.
    """
    settings = settings or RefineSettings()
    if robust_copies < 0:
        raise GistSimError(f"the number of perturbed copies must be >= 0, got {robust_copies}")
    if robust_copies + 1 > settings.budget:
        raise GistSimError(
            f"verifying a hit on {robust_copies} perturbed copies costs {robust_copies + 1} rollouts, "
            f"more than the budget of {settings.budget}: lower --robust or raise --budget"
        )
    clock = time.perf_counter()
    grasp = grasp or GraspParams()
    grasps = [grasp, *grasp_variants(grasp)] if tune_grasp else [grasp]
    # The copies' seed is offset so they are not the robustness study's samples.
    variations = PERTURBATIONS.sample(robust_copies, COPY_SEED_OFFSET + settings.seed, antithetic=True)
    options = []
    for k, params in enumerate(grasps):
        nominal = scene if k == 0 else build(scene.cap, scene.hand_xml, scene.variation, params)
        options.append([nominal] + [build(scene.cap, scene.hand_xml, v, params) for v in variations])
    bar = _progress_bar(settings.budget, scene.cap.name) if progress else None

    best: list[Evaluation] = []

    def on_batch(new: list[Evaluation], spent: int) -> None:
        best[:] = _ranked(best + new)[:1]
        if bar is not None:
            bar.update(spent - bar.n)
            bar.set_postfix_str(f"best {best[0].outcome.rotation_deg:+.1f} deg")

    try:
        with Simulator(scene, nthread=nthread) as simulator:
            evaluator = SceneEvaluator(simulator, options, gist, timing)
            result = optimise(evaluator, initial or StepMagnitudes.default(), settings, len(grasps), on_batch)
    finally:
        if bar is not None:
            bar.close()
    result.grasps = grasps
    result.wall_time_s = time.perf_counter() - clock
    return result


def _progress_bar(total: int, label: str):
    from tqdm import tqdm

    return tqdm(total=total, desc=f"refine {label}", unit="rollout", leave=False)


# ---------------------------------------------------------------------------------------------
# One cap end to end, and the refined files (`data/refined/capN.json`)

#: Where the committed refined records live (`capN.json` per table cap).
REFINED_DIR = DATA_DIR / "refined"
REFINED_FORMAT = "gist-sim-refined"
REFINED_VERSION = 1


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
            "history": [e.to_dict() for e in self.result.history],
        }

    def policy(self) -> RefinedPolicy:
        """The refined policy as a committed file would give it."""
        return RefinedPolicy(
            self.result.magnitudes, self.result.grasp or GraspParams(), self.record(), self.timing
        )

    def record(self) -> dict:
        """The refined file: magnitudes, the pre-grasp they need, how they were found."""
        result, r = self.result, self.replay
        return {
            "format": REFINED_FORMAT,
            "version": REFINED_VERSION,
            "cap": self.cap,
            "cap_diameter_mm": self.scene.cap.diameter_mm,
            "hand": _repo_relative(self.scene.hand_xml),
            "gist_source": {
                "demo": _repo_relative(self.trial.path),
                "frames": list(self.trial.frames),
                "window": self.trial.window,
                "preset": self.trial.gist.preset,
            },
            "timing": dataclasses.asdict(self.timing),
            "magnitudes": result.magnitudes.to_dict(),
            "grasp": dataclasses.asdict(result.grasp or GraspParams()),
            "grasp_is_default": (result.grasp or GraspParams()) == GraspParams(),
            "rotation_deg": r.rotation_deg,
            "within_tolerance": self.within_tolerance,
            "converged": result.converged,
            "robust": result.robust,
            "holding": list(r.holding),
            "max_penetration_mm": r.max_penetration_mm,
            "rollouts": result.rollouts,
            "budget": result.settings.budget,
            "wall_time_s": self.wall_time_s,
            "seed": self.seed,
            "versions": software_versions(),
            "method": "leave-one-out screen + line search on the gain + CMA-ES (gist_sim.refine)",
            "notes": list(result.notes),
            "history": [e.to_dict() for e in result.history],
        }


def _repo_relative(path: Path) -> str:
    path = Path(path).resolve()
    try:
        return str(path.relative_to(REPO_ROOT))
    except ValueError:
        return str(path)


def refine_cap(
    cap: int,
    hand_xml: str | Path | None = None,
    cap_diameter: float | None = None,
    demo: str | Path | None = None,
    settings: RefineSettings | None = None,
    tune_grasp: bool = False,
    robust_copies: int = DEFAULT_ROBUST_COPIES,
    timing: PolicyTiming = DEFAULT_TIMING,
    progress: bool = False,
    preset: str = "paper",
) -> CapRefinement:
    """Refine the gist (extracted with `preset`) of cap `cap`'s demonstration (the one the replay
    executes) on its scene."""
    settings = settings or RefineSettings()
    clock = time.perf_counter()
    scene = load_scene(cap, hand_xml=hand_xml, cap_diameter=cap_diameter)
    trial = load_trial(cap, demo, preset=preset)
    result = refine(scene, trial.executed, timing=timing, settings=settings, tune_grasp=tune_grasp,
                    robust_copies=robust_copies, progress=progress)  # fmt: skip
    best_scene = (
        scene
        if result.best.candidate.grasp == 0
        else build(scene.cap, scene.hand_xml, grasp_params=result.grasp)
    )
    replayed = rollout(best_scene, scene_controls(best_scene, trial.executed, result.magnitudes, timing))
    return CapRefinement(
        cap, best_scene, trial, result, replayed, timing, settings.seed, time.perf_counter() - clock
    )


def refined_name(cap: int, hand_xml: str | Path | None = None, cap_diameter: float | None = None) -> str:
    """`capN.json` for the project hand on a table cap; other hands and sizes get a suffix."""
    name = f"cap{cap}"
    if hand_xml is not None and Path(hand_xml).resolve() != HAND_XML.resolve():
        name += f"_{Path(hand_xml).parent.name}_{Path(hand_xml).stem}"
    if cap_diameter is not None:
        name += f"_{cap_diameter:g}mm"
    return name + ".json"


def save_refined(record: dict, path: str | Path) -> Path:
    """Write a refined record atomically (nothing is left behind on failure)."""
    path = Path(path)
    text = json.dumps(record, indent=1) + "\n"
    write_atomically(path, lambda p: p.write_text(text))
    return path


@dataclass(frozen=True)
class GistSource:
    """Which gist a refined record executes: the demonstration (None: the cap's bundled trial),
    its window (None: the annotated twist) and the extractor preset."""

    demo: Path | None = None
    frames: tuple[int, int] | None = None
    preset: str = "paper"  # records from before presets were refined on the paper's gist


@dataclass(frozen=True)
class RefinedPolicy:
    """What a refined file says to execute: the magnitudes and the pre-grasp they were refined with."""

    magnitudes: StepMagnitudes
    grasp: GraspParams
    record: dict
    timing: PolicyTiming = DEFAULT_TIMING
    gist_source: GistSource = GistSource()


def recorded_trial(record: dict) -> Trial:
    """The demonstration window a refined record was refined on (its gist is what it executes)."""
    source = refined_policy(record).gist_source
    return load_trial(int(record["cap"]), source.demo, source.frames, source.preset)


def load_refined(path: str | Path) -> RefinedPolicy:
    """Read `data/refined/capN.json` (or any refined record); see `refined_policy` for the checks."""
    return refined_policy(validate.read_json(path, "refined record"), str(path))


def refined_policy(record: object, where: str = "refined record") -> RefinedPolicy:
    """The policy a refined record describes, with every field it uses checked (named under `where`).

    Unknown grasp fields are ignored (records may carry more than this version tunes).
    """
    record = validate.mapping(record, where, ("format", "magnitudes"))
    if record["format"] != REFINED_FORMAT:
        raise GistSimError(f"{where} is not a refined record (format {record['format']!r:.60})")
    if "cap" in record:
        validate.whole(record["cap"], f"{where}: cap", 1, 1000)
    magnitudes = StepMagnitudes.from_dict(record["magnitudes"], f"{where}: magnitudes")
    grasp = validate.from_fields(GraspParams, record.get("grasp", {}), f"{where}: grasp", ignore_unknown=True)
    timing = validate.from_fields(PolicyTiming, record.get("timing", {}), f"{where}: timing")
    return RefinedPolicy(magnitudes, grasp, record, timing, _gist_source(record, where))


def _gist_source(record: dict, where: str) -> GistSource:
    """The record's `gist_source`, checked: a "frames" window needs 0 <= START < END."""
    source = validate.mapping(record.get("gist_source") or {}, f"{where}: gist_source")
    demo = validate.text(source.get("demo"), f"{where}: gist_source.demo", optional=True)
    window = source.get("window", "twist")
    validate.choice(window, f"{where}: gist_source.window", ("twist", "frames"))
    frames = None
    if window == "frames" or "frames" in source:
        validate.sequence(source.get("frames"), f"{where}: gist_source.frames", 2)
        label = f"{where}: gist_source.frames"
        start, end = validate.each(validate.whole, source["frames"], label, 0, MAX_FRAMES)
        if not start < end:
            raise GistSimError(f"{label} must be [START, END] with START < END, got [{start}, {end}]")
        frames = (start, end) if window == "frames" else None
    preset = source.get("preset", "paper")
    validate.choice(preset, f"{where}: gist_source.preset", tuple(PRESETS))
    path = None if demo is None else (REPO_ROOT / demo if not Path(demo).is_absolute() else Path(demo))
    return GistSource(path, frames, preset)


# ---------------------------------------------------------------------------------------------
# Robustness of a refined policy under perturbed physics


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
        return [bool(abs(r - self.target_deg) <= self.window_deg) for r in self.rotations_deg]

    @property
    def rate(self) -> float:
        """Fraction of samples within target +- window."""
        return float(np.mean(self.within)) if self.within else 0.0

    def to_json(self) -> dict:
        rotations = np.asarray(self.rotations_deg)
        return {
            "cap": self.cap,
            "samples": len(self.rotations_deg),
            "within": int(sum(self.within)),
            "rate": self.rate,
            "target_deg": self.target_deg,
            "window_deg": self.window_deg,
            "mean_deg": float(np.nanmean(rotations)),
            "sd_deg": float(np.nanstd(rotations)),
            "min_deg": float(np.nanmin(rotations)),
            "wall_time_s": self.wall_time_s,
            "runs": [
                {"rotation_deg": r, "holding": list(h), **dataclasses.asdict(v)}
                for r, h, v in zip(self.rotations_deg, self.holding, self.variations, strict=True)
            ],
        }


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
    from tqdm import tqdm

    clock = time.perf_counter()
    timing = timing or PolicyTiming(**refined.record.get("timing", {}))
    variations = ranges.sample(samples, seed)
    spec = cap_spec(cap, cap_diameter)
    scenes = [
        build(spec, hand_xml, v, refined.grasp)
        for v in tqdm(variations, desc=f"perturbed scenes cap{cap}", leave=False, disable=not progress)
    ]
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


# ---------------------------------------------------------------------------------------------
# Cross-size transfer: the gist of cap k executed on cap m


@dataclass(frozen=True)
class TransferCell:
    """Cap k's gist on cap m's scene, with the magnitudes refined on k and those refined on m."""

    gist_cap: int
    scene_cap: int
    rotation_own_deg: float  # magnitudes refined on the gist's cap k
    rotation_scene_deg: float  # magnitudes refined on the scene's cap m


def transfer_table(
    caps: Sequence[int] = (1, 2, 3, 4), refined_dir: str | Path = REFINED_DIR
) -> list[TransferCell]:
    """Every (gist cap, scene cap) pair, each scene on the pre-grasp refined for it (2 rollouts per pair)."""
    refined = {}
    for cap in caps:
        path = Path(refined_dir) / f"cap{cap}.json"
        if not path.is_file():
            raise GistSimError(
                f"{path} is missing: run scripts/refine_gist.py --cap {cap} --update-committed first"
            )
        refined[cap] = load_refined(path)
    gists = {cap: recorded_trial(r.record).executed for cap, r in refined.items()}
    cells = []
    for m in caps:
        scene = load_scene(m, grasp_params=refined[m].grasp)
        timing = PolicyTiming(**refined[m].record.get("timing", {}))
        with Simulator(scene) as simulator:
            jobs = [(k, mags) for k in caps for mags in (refined[k].magnitudes, refined[m].magnitudes)]
            controls = [scene_controls(scene, gists[k], mags, timing) for k, mags in jobs]
            rotations = [r.rotation_deg for r in simulator.run(controls)]
        cells += [TransferCell(k, m, rotations[2 * i], rotations[2 * i + 1]) for i, k in enumerate(caps)]
    return cells


def transfer_markdown(cells: Sequence[TransferCell], diameters: dict[int, float] | None = None) -> str:
    """A Markdown table: rows the gist's cap, columns the scene's cap, "own / scene's" magnitudes."""
    caps = sorted({c.scene_cap for c in cells})
    size = {cap: f" ({diameters[cap]:g} mm)" if diameters else "" for cap in caps}
    lookup = {(c.gist_cap, c.scene_cap): c for c in cells}
    lines = [
        "| gist of \\ executed on | " + " | ".join(f"cap {m}{size[m]}" for m in caps) + " |",
        "|---" * (len(caps) + 1) + "|",
    ]
    for k in sorted({c.gist_cap for c in cells}):
        row = [f"{lookup[k, m].rotation_own_deg:.1f} / {lookup[k, m].rotation_scene_deg:.1f}" for m in caps]
        lines.append(f"| cap {k}{size.get(k, '')} | " + " | ".join(row) + " |")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# A picture of the search


STAGE_COLOURS = {"sweep": "#7f7f7f", "screen": "#bcbd22", "probe": "#17becf", "verify": "#9467bd",
                 "line": "#d62728", "cma": "#1f77b4", "centre": "#2ca02c"}  # fmt: skip


def plot_history(results: dict[str, RefineResult], path: str | Path) -> Path:
    """One panel per refinement: each candidate's rotation against the rollouts spent so far.

    Marker colour is the stage, hollow markers lost the cap, the band is target +- tolerance,
    the star the reported best.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    n = len(results)
    cols = min(n, 2)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(6.0 * cols, 3.6 * rows), squeeze=False)
    for ax, (label, result) in zip(axes.flat, results.items(), strict=False):
        s = result.settings
        ax.axhspan(
            s.target_deg - s.tolerance_deg, s.target_deg + s.tolerance_deg, color="#2ca02c", alpha=0.15
        )
        spent = np.cumsum([e.rollouts for e in result.history])
        for stage, colour in STAGE_COLOURS.items():
            for held in (True, False):
                picked = [(x, e.outcome.rotation_deg) for x, e in zip(spent, result.history, strict=True)
                          if e.stage == stage and e.held == held]  # fmt: skip
                if picked:
                    xs, ys = zip(*picked, strict=True)
                    ax.scatter(xs, ys, s=22, label=stage if held else None,
                               facecolors=colour if held else "none", edgecolors=colour)  # fmt: skip
        best = result.best
        ax.scatter(
            [spent[best.index]], [best.outcome.rotation_deg], marker="*", s=160, color="black", zorder=5
        )
        state = "converged" if result.converged else "not converged"
        ax.set_title(f"{label}: {best.outcome.rotation_deg:.1f} deg, {state} in {result.rollouts} rollouts")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_xlabel("rollouts spent")
        ax.set_ylabel("cap rotation (deg)")
        ax.set_ylim(min(-30.0, ax.get_ylim()[0]), max(150.0, min(ax.get_ylim()[1], 250.0)))
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    axes.flat[0].legend(loc="lower right", fontsize=8, ncol=2)
    fig.tight_layout()
    path = write_atomically(path, lambda temporary: fig.savefig(temporary, dpi=110, format="png"))
    plt.close(fig)
    return path
