"""Refine a gist's size law once, jointly: every candidate on the four table caps, hits (or, with
`screen=False`, every candidate) also on the check sizes.

A candidate is a law (`size_law.SizeLaw`: each tuned group's travel at 55 mm and each digit's
exponent of the diameter); it runs the law's gist on the four table caps at the travels the law
gives there, in one batch of rollouts, where it must meet the target (90 +- 5 deg, held); a law
that does also runs on the check sizes of `TRAINING_MM` between and just beyond them, where it
must stay within the refiner's robust window (90 +- 10): they keep the law from fitting four
points with a grasp that fails a few millimetres away (as verification copies do for one cap).
The score is the mean of the per-size scores (`objective.score`: the error from 90 deg, plus the
lost-grip and thumb-off penalties). With `screen=False` every candidate runs on every size
(2.25 times the rollouts of a candidate): slower, but a search that never meets the table then
still scores its laws between the table's sizes, instead of fitting the four table caps alone
(the laws of the gists that lack a digit of the common twist, caps 1 and 2's). The search: the
proportional start (r * theta: every exponent 1) at a few gains, then CMA-ES (`cma`, seeded)
over the travels and the exponents from the best, until a candidate meets the target or the
rollout budget (every size counted) is spent.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from gist_sim.errors import GistSimError
from gist_sim.gist import ActionGist
from gist_sim.glove import FINGERS
from gist_sim.policy import DEFAULT_TIMING, PolicyTiming, StepMagnitudes, scene_controls
from gist_sim.progress import progress_bar
from gist_sim.provenance import software_versions
from gist_sim.refine.objective import Outcome, RefineSettings, is_held, score
from gist_sim.refine.optimiser import SeededCMA, tuned_mask
from gist_sim.refine.scene_evaluator import outcome_of
from gist_sim.refine.size_law import EXPONENT_RANGE, SizeLaw
from gist_sim.scene import CAPS, Scene, build, cap_spec
from gist_sim.signature import GistName
from gist_sim.sim import Simulator

#: The sizes the law is refined on (mm): the table caps (target 90 +- 5) and, as checks within the
#: robust window 90 +- 10, the midpoints between them and two sizes just beyond them.
TABLE_MM: tuple[float, ...] = tuple(c.diameter_mm for c in CAPS.values())
TRAINING_MM: tuple[float, ...] = (27.5, 30.0, 35.0, 40.0, 47.5, 55.0, 62.5, 70.0, 75.0)
#: Gains of the proportional start tried first.
START_GAINS: tuple[float, ...] = (0.5, 1.0, 1.5, 2.0, 3.0, 4.0)
#: Law candidates per CMA-ES batch, and CMA-ES's initial step as a fraction of the mean start
#: (measured with the earlier 0.2 s hold, seed 0: 2361 rollouts to the target; at 0.5, 4813;
#: with batches of 6 or 12 at 0.5, not within 6000).
LAW_BATCH = 8
LAW_SIGMA_FRACTION = 0.3
#: The exponent in CMA-ES's coordinates: this many lattice quanta per unit, so that a step of
#: the search moves it about as far as it moves a travel.
EXPONENT_QUANTA = 50.0
#: Rollouts of the joint refinement by default (all sizes counted): the committed law met the
#: target after 2582 (47 s on this 2-core machine; 2361 with the earlier 0.2 s hold).
LAW_BUDGET = 3000


@dataclass
class LawCandidate:
    """One law tried: its outcome per size, score and whether it met the target."""

    law: SizeLaw
    stage: str
    outcomes: dict[float, Outcome]
    score: float
    converged: bool

    def to_dict(self) -> dict:
        return {
            "stage": self.stage,
            "quanta": self.law.travel.quanta.tolist(),
            "exponents": list(self.law.exponents),
            "rotations_deg": {f"{d:g}": o.rotation_deg for d, o in self.outcomes.items()},
            "score": self.score,
            "converged": self.converged,
        }


@dataclass
class LawRefinement:
    """The joint refinement's outcome: the best law, whether it met the target, and every candidate."""

    best: LawCandidate
    history: list[LawCandidate]
    rollouts: int
    wall_time_s: float
    settings: RefineSettings
    gist_source: dict = field(default_factory=dict)  # the demonstration window the gist came from
    screen: bool = True  # the check sizes ran only for laws that met the table caps

    @property
    def converged(self) -> bool:
        return self.best.converged

    def record(self) -> dict:
        """The committed law record: the law, what it reached per size and how it was found."""
        best = self.best
        return {
            **best.law.to_dict(),
            "rotations_deg": {f"{d:g}": o.rotation_deg for d, o in best.outcomes.items()},
            "holding": {f"{d:g}": list(o.digits) for d, o in best.outcomes.items()},
            "converged": self.converged,
            "rollouts": self.rollouts,
            "budget": self.settings.budget,
            "wall_time_s": self.wall_time_s,
            "seed": self.settings.seed,
            "gist_source": self.gist_source,
            "versions": software_versions(),
            "method": "r*theta start at a few gains, then CMA-ES over travels and exponent on every size",
            "screen": self.screen,
            "history": [c.to_dict() for c in self.history],
        }


def _met(diameter: float, outcome: Outcome, settings: RefineSettings) -> bool:
    """Held, and within the tolerance on a table cap, within the robust window elsewhere."""
    band = settings.tolerance_deg if diameter in TABLE_MM else settings.robust_window_deg
    return is_held(outcome, settings) and abs(outcome.rotation_deg - settings.target_deg) <= band


def refine_law(
    gist: ActionGist,
    preset: str,
    start: StepMagnitudes | None = None,
    timing: PolicyTiming = DEFAULT_TIMING,
    settings: RefineSettings | None = None,
    diameters_mm: Sequence[float] = TRAINING_MM,
    nthread: int | None = None,
    screen: bool = True,
    progress: bool = False,
) -> LawRefinement:
    """Refine the size law of `gist` jointly on `diameters_mm` (see the module docstring; `screen`:
    the check sizes only for laws that meet the table caps; `progress`: a bar of the rollouts).

    `start` (default `StepMagnitudes.default()`) is the travel at 55 mm of the proportional
    start; `settings.budget` counts rollouts (default `LAW_BUDGET` when `settings` is None).
    """
    settings = settings or RefineSettings(budget=LAW_BUDGET)
    first = len({d for d in diameters_mm if d in TABLE_MM or not screen})  # one candidate's first rollouts
    if not diameters_mm:
        raise GistSimError("a size law is refined on at least one diameter: give diameters_mm")
    if not first:
        table = ", ".join(f"{d:g}" for d in TABLE_MM)
        raise GistSimError(
            f"a screened size-law refinement runs each candidate first on the table caps ({table} mm), "
            "and none is among the diameters: add one, or refine with screen=False"
        )
    if settings.budget < first:
        raise GistSimError(
            f"a size-law candidate runs first on {first} sizes: a budget of {settings.budget} rollouts "
            f"runs none; give a budget of at least {first}"
        )
    clock = time.perf_counter()
    scenes: dict[float, Scene] = {d: build(cap_spec(3, d)) for d in diameters_mm}
    base = SizeLaw(
        start or StepMagnitudes.default(), (1.0,) * len(FINGERS), GistName.of(gist), preset, timing
    )
    tuned = [FINGERS.index(f) for f in settings.tuned_fingers]
    mask = tuned_mask(settings)
    history: list[LawCandidate] = []

    def law_of(x: np.ndarray) -> SizeLaw:
        quanta = base.travel.quanta.copy()
        quanta[mask] = np.clip(np.round(x[: mask.sum()]), 0, settings.max_quanta)
        exponents = np.array(base.exponents)
        exponents[tuned] = np.clip(x[mask.sum() :] / EXPONENT_QUANTA, *EXPONENT_RANGE)
        return SizeLaw(
            StepMagnitudes(quanta, base.travel.quantum_deg),
            tuple(map(float, exponents)),
            base.gist,
            preset,
            timing,
        )

    def x_of(law: SizeLaw) -> np.ndarray:
        return np.r_[
            law.travel.quanta[mask].astype(float), EXPONENT_QUANTA * np.asarray(law.exponents)[tuned]
        ]

    table = [d for d in scenes if d in TABLE_MM or not screen]
    checks = [d for d in scenes if d not in table]
    spent = [0]

    bar = progress_bar(total=settings.budget, desc="size law", unit="rollout", shown=progress)
    with bar, Simulator(next(iter(scenes.values())), nthread=nthread) as simulator:

        def roll(laws: Sequence[SizeLaw], sizes: Sequence[float]) -> list[dict[float, Outcome]]:
            jobs = [(law, d) for law in laws for d in sizes]
            controls = [scene_controls(scenes[d], gist, law.magnitudes(d), timing) for law, d in jobs]
            # An unstable rollout scores as lost (NaN) instead of ending the whole refinement.
            results = simulator.run_each(controls, [scenes[d] for _, d in jobs]) if jobs else []
            spent[0] += len(jobs)
            bar.update(len(jobs))
            return [
                {d: outcome_of([r])
                 for d, r in zip(sizes, results[i * len(sizes) : (i + 1) * len(sizes)], strict=True)}
                for i in range(len(laws))
            ]  # fmt: skip

        def run(xs: Sequence[np.ndarray], stage: str) -> list[LawCandidate]:
            """The table caps first; a law that meets the target there also runs on the checks."""
            laws = [law_of(x) for x in xs[: max(0, (settings.budget - spent[0]) // len(table))]]
            outcomes = roll(laws, table)
            hits = [i for i, o in enumerate(outcomes) if all(_met(d, v, settings) for d, v in o.items())]
            hits = hits[: max(0, (settings.budget - spent[0]) // max(1, len(checks)))]
            for i, checked in zip(hits, roll([laws[i] for i in hits], checks), strict=True):
                outcomes[i] |= checked
            new = []
            for law, o in zip(laws, outcomes, strict=True):
                met = len(o) == len(scenes) and all(_met(d, v, settings) for d, v in o.items())
                new.append(
                    LawCandidate(law, stage, o, float(np.mean([score(v, settings) for v in o.values()])), met)
                )
            history.extend(new)
            return new

        x0, travels = x_of(base), np.arange(mask.sum() + len(tuned)) < mask.sum()
        run([np.where(travels, x0 * g, x0) for g in START_GAINS], "start")
        mean = x_of(min(history, key=lambda c: c.score).law)
        es = SeededCMA(
            mean, LAW_SIGMA_FRACTION * max(1.0, float(np.mean(mean))),
            {"popsize": LAW_BATCH, "verbose": -9,
             "bounds": [0, max(settings.max_quanta, EXPONENT_QUANTA * EXPONENT_RANGE[1])]},
            settings.seed,
        )  # fmt: skip
        while not any(c.converged for c in history) and settings.budget - spent[0] >= len(table):
            xs = [np.asarray(x, dtype=float) for x in es.ask()]
            new = run(xs, "cma")
            if len(new) == len(xs):
                es.tell(xs, [min(c.score, 1e6) for c in new])
    best = min(history, key=lambda c: (not c.converged, c.score))
    return LawRefinement(best, history, spent[0], time.perf_counter() - clock, settings, screen=screen)
