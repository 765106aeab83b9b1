"""The refiner's method: the search for step magnitudes (and pre-grasp option) that turn a cap by 90 deg.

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
   non-negative quanta, at most `max_quanta`); no lattice point runs twice (one that ran
   before is told CMA-ES from that run; after `STALE_BATCHES` batches with no new point the
   search stops); signs are never touched: they live in `gist_sim.policy.JOINT_SIGNS`.
3. Verify (robust optima). With perturbed copies of the scene, every nominal hit (within
   tolerance, held) is run on the copies too; it is accepted when `robust_share` of the
   copies (default all) end within the robust window (90 +- 10), otherwise the search goes on
   (its score now includes the copies). With the robust objective every candidate runs on
   the copies from the start, so the whole search ranks candidates by their error under
   perturbation, and the line search aims the copies' median rotation at the target.
4. Stop at the first accepted hit, or when the budget (rollouts, every scene copy counted) is
   spent. A hit in the outer half of the tolerance gets one more secant step (kept if better).
   The result says converged (the target met nominally) or not, whether the copies agreed,
   the best candidate and the whole history.

The score of a candidate is the mean |rotation - target| over the scenes it ran on, plus a
penalty when the cap is not held and a smaller one when the thumb has left the cap (a turn
between thumb and fingers is preferred, as a person does it; `objective.score`).
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Callable, Iterable, Iterator, Sequence

import cma
import numpy as np

from gist_sim import validate
from gist_sim.errors import GistSimError
from gist_sim.glove import FINGERS
from gist_sim.policy import GROUPS, StepMagnitudes
from gist_sim.refine.directions import (
    Line,
    at_gain,
    centre_proposals,
    group_effects,
    informed_directions,
    line_proposals,
)
from gist_sim.refine.objective import (
    Candidate,
    EvaluateFn,
    Evaluation,
    RefineResult,
    RefineSettings,
    aimed_rotation_deg,
    best_first,
    is_held,
    is_robust,
    score,
)


class SeededCMA:
    """CMA-ES (`cma.CMAEvolutionStrategy`) whose random numbers are its own, seeded by `seed`.

    `cma` seeds numpy's global legacy generator and draws from it in `ask` (its normal samples
    and a stochastic rounding), so any other use of `np.random` in the process between two
    batches changed the search, and every search reseeded the caller's generator. Here each call
    runs on the search's own generator state, swapped in for the global one and back, so the
    numbers are exactly those of a bare `cma` search (the committed records') and nothing outside
    sees them. `seed` is a refinement seed: `cma` takes seed + 1 (its 0 means "from the clock").
    """

    def __init__(self, mean: np.ndarray, sigma: float, options: dict, seed: int) -> None:
        seed = validate.seed(seed, "the CMA-ES seed")
        self._state = np.random.RandomState(seed + 1).get_state()
        with self._own_generator():
            self._es = cma.CMAEvolutionStrategy(mean, sigma, {**options, "seed": seed + 1})

    @contextlib.contextmanager
    def _own_generator(self) -> Iterator[None]:
        """Run the block on this search's state of the global generator (the one `cma` uses)."""
        outside = np.random.get_state()  # noqa: NPY002 (cma's generator is numpy's legacy global one)
        np.random.set_state(self._state)  # noqa: NPY002
        try:
            yield
        finally:
            self._state = np.random.get_state()  # noqa: NPY002
            np.random.set_state(outside)  # noqa: NPY002

    @property
    def popsize(self) -> int:
        return int(self._es.popsize)

    def stop(self) -> dict:
        return self._es.stop()

    def ask(self) -> list[np.ndarray]:
        with self._own_generator():
            return self._es.ask()

    def tell(self, xs: Sequence[np.ndarray], scores: Sequence[float]) -> None:
        with self._own_generator():
            self._es.tell(xs, scores)

    def inject(self, xs: Sequence[np.ndarray]) -> None:
        """Candidates the next `ask` returns first (forced; cma's boundary transform still moves a
        point within about 4% of a bound inland: 400 of 400 comes back as 395)."""
        with self._own_generator():
            self._es.inject(xs, force=True)


#: Consecutive search batches that propose no lattice point not run before, after which the
#: search stops (CMA-ES collapsed onto points already run, e.g. at the top of the lattice).
STALE_BATCHES = 20


def tuned_mask(settings: RefineSettings, held: Iterable[tuple[str, str]] = ()) -> np.ndarray:
    """(5, 3) bool: the magnitude entries the refiner changes, the groups of the tuned fingers
    but the `held` (digit, group) pairs."""
    mask = np.zeros((len(FINGERS), len(GROUPS)), dtype=bool)
    for finger in settings.tuned_fingers:
        mask[FINGERS.index(finger)] = True
    for digit, group in held:
        mask[FINGERS.index(digit), GROUPS.index(group)] = False
    return mask


def to_lattice(x: np.ndarray, start: StepMagnitudes, mask: np.ndarray, max_quanta: int) -> StepMagnitudes:
    """The start magnitudes with the tuned entries set to `x` rounded to whole quanta in [0, max_quanta]."""
    quanta = start.quanta.copy()
    quanta[mask] = np.clip(np.round(np.asarray(x, dtype=float)), 0, max_quanta)
    return StepMagnitudes(quanta, start.quantum_deg)


def _same(a: Evaluation, b: Evaluation) -> bool:
    """The same candidate (grasp option and magnitudes)."""
    return a.candidate.grasp == b.candidate.grasp and np.array_equal(
        a.candidate.magnitudes.quanta, b.candidate.magnitudes.quanta
    )


def _current(history: Sequence[Evaluation]) -> list[Evaluation]:
    """The history without nominal-only evaluations that a later run on the copies superseded."""
    checked = [e for e in history if e.robust is not None]
    return [e for e in history if e.robust is not None or not any(_same(e, c) for c in checked)]


def optimise(
    evaluate: EvaluateFn,
    start: StepMagnitudes,
    settings: RefineSettings = RefineSettings(),  # noqa: B008 (frozen: one shared default is safe)
    grasp_options: int = 1,
    on_batch: Callable[[list[Evaluation], int], None] | None = None,
    tuned: np.ndarray | None = None,
) -> RefineResult:
    """Refine `start` until the cap turns by the target (see the module docstring for the method).

    `evaluate(candidates, with_copies)` runs a batch (see `Evaluator`; its `copies` attribute,
    default 0, is how many perturbed scene copies the search stage adds to each candidate);
    `grasp_options` is how many pre-grasp options it offers; `on_batch` is called after each
    batch with the new evaluations and the rollouts spent so far; `tuned` (5, 3) bool are the
    entries it changes (default `tuned_mask(settings)`), the others keep `start`'s.
    """
    copies = int(getattr(evaluate, "copies", 0))
    robust_objective = settings.objective == "robust"
    if robust_objective and not copies:
        raise GistSimError("the robust objective needs perturbed copies of the scene (at least one)")
    # The lattice reaches at least the start (a size law's travels may exceed the default top).
    settings = dataclasses.replace(settings, max_quanta=max(settings.max_quanta, int(start.quanta.max())))
    if 1 + copies > settings.budget:
        raise GistSimError(
            f"one candidate costs {1 + copies} rollouts: raise the budget above {settings.budget}"
        )
    mask = tuned_mask(settings) if tuned is None else np.asarray(tuned, dtype=bool)
    x0 = start.quanta[mask].astype(float)
    history: list[Evaluation] = []
    notes: list[str] = []

    def spent() -> int:
        return sum(e.rollouts for e in history)

    def run(
        xs: Sequence[np.ndarray], grasps: Sequence[int], stages: Sequence[str], with_copies: bool = False
    ) -> list[Evaluation]:
        with_copies = with_copies or robust_objective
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
            robust = is_robust(outcome, settings) if with_copies and copies else None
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
        pending = [e for k, e in enumerate(pending) if not any(_same(o, e) for o in pending[:k])]
        if pending and not finished():
            run([quanta_of(e) for e in pending], [e.candidate.grasp for e in pending],
                ["verify"] * len(pending), with_copies=True)  # fmt: skip

    def quanta_of(e: Evaluation) -> np.ndarray:
        return e.candidate.magnitudes.quanta[mask].astype(float)

    def point(x: np.ndarray, grasp: int) -> tuple:
        """The lattice point `x` runs as on option `grasp` (rollouts are deterministic: a point
        that ran once is never run again)."""
        return (grasp, *to_lattice(x, start, mask, settings.max_quanta).quanta[mask].tolist())

    def point_of(e: Evaluation) -> tuple:
        return (e.candidate.grasp, *quanta_of(e).tolist())

    def unrun(xs: Sequence[np.ndarray], grasp: int) -> list[int]:
        """The indices of `xs` whose point has not run on `grasp`, each point once."""
        done = {point_of(e) for e in history}
        fresh = []
        for k, x in enumerate(xs):
            key = point(x, grasp)
            if key not in done:
                done.add(key)
                fresh.append(k)
        return fresh

    # 1. Screen on option 0: the start at a few gains; then, at the gain that turned the cap
    # furthest either way (held preferred; a backward turn shows each group's effect as well),
    # the start with each tuned group switched off in turn.
    swept = [x0 * g for g in settings.sweep_gains]
    swept = [swept[k] for k in unrun(swept, 0)]  # gains that round or clip onto one point run once
    sweep = run(swept, [0] * len(swept), ["sweep"] * len(swept))
    verify()
    base = max(sweep, key=lambda e: (e.held, np.nan_to_num(abs(e.outcome.rotation_deg), nan=-np.inf)))
    xs = quanta_of(base)
    n = xs.size
    informed: list[np.ndarray] = []
    if not finished():
        screen = [np.where(np.arange(n) == i, 0.0, xs) for i in range(n) if xs[i] > 0]
        screened = run(screen, [0] * len(screen), ["screen"] * len(screen))
        if len(screened) == len(screen):
            effects = group_effects(xs, base.outcome.rotation_deg, screened)
            informed = informed_directions(xs, effects, settings)
        verify()
    # The informed directions on option 0; every other pre-grasp option runs option 0's
    # best candidates so far (a better placement turns the same steps further).
    if not finished():
        informed = [informed[k] for k in unrun(informed, 0)]
        run(informed, [0] * len(informed), ["probe"] * len(informed))
        verify()
    ranked = [quanta_of(e) for e in best_first(_current(history))]
    leaders = [ranked[k] for k in unrun(ranked, -1)][: settings.grasp_probes]  # distinct (no option -1)
    for grasp in range(1, grasp_options):
        if not finished():
            probes = [leaders[k] for k in unrun(leaders, grasp)]
            run(probes, [grasp] * len(probes), ["probe"] * len(probes))
            verify()
    grasp = best_first(_current(history))[0].candidate.grasp
    if grasp_options > 1:
        notes.append(f"pre-grasp option {grasp} kept after the screen")

    # 2. Search on the kept option: CMA-ES samples plus line-search proposals.
    on_grasp = [e for e in _current(history) if e.candidate.grasp == grasp]
    best = best_first(on_grasp)[0]
    mean = quanta_of(best)
    sigma0 = settings.sigma_fraction * max(1.0, float(np.mean(mean)))
    es = SeededCMA(
        mean, sigma0,
        {"popsize": settings.batch_size, "bounds": [0, settings.max_quanta], "verbose": -9,
         "CMA_active": False},
        settings.seed,
    )  # fmt: skip
    lines: dict[int, Line] = {}
    idle = 0  # consecutive search batches with no new lattice point
    while not finished():
        ranked = best_first([e for e in _current(history) if e.candidate.grasp == grasp])
        proposals, gain = line_proposals(ranked, lines, quanta_of, settings)
        # A lattice point already run (e.g. a proposal clipped at the top of the lattice) is
        # not run again: the rollouts are deterministic.
        seen = {tuple(quanta_of(e)) for e in ranked}
        proposals = [x for x in proposals if tuple(x) not in seen]
        for x in proposals:
            es.inject([x])
        xs = es.ask()
        # CMA-ES searches directions: each sample runs at the gain the best line predicts
        # for the target, so every sample is a real attempt at it (the objective CMA-ES sees
        # is scale-free).
        trials = [np.asarray(x, dtype=float) for x in xs[: len(proposals)]]
        trials += [at_gain(np.asarray(x, dtype=float), gain) for x in xs[len(proposals) :]]
        stages = ["line"] * len(proposals) + ["cma"] * (len(xs) - len(proposals))
        # A point that already ran (cma moves a proposal at the top of the lattice inland, two
        # samples clipped there coincide) is told CMA-ES from its earlier run, not run again.
        fresh = unrun(trials, grasp)
        new = run([trials[k] for k in fresh], [grasp] * len(fresh), [stages[k] for k in fresh])
        for e in new:
            x = quanta_of(e)
            for line in lines.values():
                if line.holds(x):
                    line.points.append((float(np.sum(x)), aimed_rotation_deg(e.outcome, settings), e.held))
        idle = idle + 1 if not fresh else 0
        if idle >= STALE_BATCHES:
            notes.append(f"the search stopped after {idle} batches that proposed no new lattice point")
            break
        if len(new) == len(fresh):
            ran = {point_of(e): e for e in _current(history)}
            es.tell(xs, [min(ran[point(t, grasp)].score, 1e6) for t in trials])
        verify()

    # 3. Centre: a hit near the edge of the tolerance gets one more secant step on its line,
    # so the reported rotation keeps a margin (the best converged candidate is kept).
    hits = best_first([e for e in history if e.converged])
    if (
        settings.centre
        and hits
        and abs(hits[0].outcome.rotation_deg - settings.target_deg) > settings.tolerance_deg / 2
    ):
        proposals = centre_proposals(hits[0], best_first(_current(history)), lines, quanta_of, settings)
        proposals = [proposals[k] for k in unrun(proposals, hits[0].candidate.grasp)]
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
    best = best_first(accepted or verified or nominal or _current(history))[0]
    converged = bool(accepted or nominal)
    # None without copies, or when the budget ran out before the reported hit ran on them.
    robust = None if not copies or (converged and best.robust is None) else best.robust is True
    if not converged:
        notes.append(f"not converged in {spent()} rollouts: best {best.outcome.rotation_deg:.1f} deg")
    elif copies and robust is None:
        notes.append(f"the hit did not run on its {copies} perturbed copies: the budget ran out first")
    elif copies and not robust:
        notes.append(
            f"no hit had {settings.robust_share:.0%} of its {copies} perturbed copies within "
            f"+-{settings.robust_window_deg:g} deg"
        )
    return RefineResult(converged, best, history, spent(), settings, notes, robust=robust)
