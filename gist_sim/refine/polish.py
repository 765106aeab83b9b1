"""The refiner's last stage: one common gain on the accepted travels, chosen by success under perturbation.

The search ranks candidates by their mean error over a few perturbed copies (16 by default)
and stops at the first hit that enough of them accept. Among such hits it cannot tell a turn
that stays within 90 +- 10 under perturbation from one that fails in a corner of the ranges:
on cap 3 every gain from 0.86 to 1.0 on the first finger's travel brought all 16 copies
within. The polish runs the accepted magnitudes times each of a few common gains (every tuned
digit's travel) on many more copies, drawn as a scrambled Sobol design over the same ranges
(`PerturbationRanges.quasi_random`), and keeps the gain with the most of them within the robust
window, then the most within the tolerance, then the one nearest 1. A gain is eligible only
where the search itself would accept it: the nominal scene held and within the tolerance, and
its own copies within the robust window in the share the search asks for. Gain 1 (the
accepted hit) always is, so the polish never makes a refinement worse on its copies.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from gist_sim.policy import StepMagnitudes
from gist_sim.refine.objective import (
    Candidate,
    Evaluation,
    GainCount,
    Outcome,
    Polish,
    RefineSettings,
    is_held,
    is_robust,
    score,
)

#: Runs magnitudes on the nominal scene, the search's copies, then the polish copies (in that order).
RunFn = Callable[[Sequence[StepMagnitudes]], Sequence[Outcome]]


def polish(
    run: RunFn,
    accepted: Evaluation,
    settings: RefineSettings,
    search_copies: int,
    seed: int,
    first_index: int,
) -> tuple[Polish, list[Evaluation]]:
    """The polish of `accepted` (a converged evaluation of the search, which ran on
    `search_copies` copies, perhaps none): `settings.polish_gains` on its tuned digits' travels,
    each run by `run` (the polish copies drawn with `seed`, which the polish records). Returns
    the polish and one history entry per gain (stage "polish", indices from `first_index`,
    outcomes on the nominal scene and the search's copies, so that `score`, `robust` and
    `converged` mean what they mean in the search); the kept gain's entry is the refinement's
    best."""
    gains = polish_gains(settings)
    magnitudes = [accepted.candidate.magnitudes.scaled(settings.tuned_fingers, g) for g in gains]
    outcomes = list(run(magnitudes))
    batch = accepted.batch + 1
    cost = 1 + search_copies + settings.polish_copies
    counts, entries, rotations = [], [], []
    for k, (gain, m, outcome) in enumerate(zip(gains, magnitudes, outcomes, strict=True)):
        own = Outcome(outcome.rotation_deg, outcome.digits, outcome.penetration_mm,
                      outcome.rotations_deg[: 1 + search_copies])  # fmt: skip
        extra = np.asarray(outcome.rotations_deg[1 + search_copies :], dtype=float)
        held = is_held(own, settings)
        within = bool(abs(own.rotation_deg - settings.target_deg) <= settings.tolerance_deg)
        robust = is_robust(own, settings) if search_copies else None
        converged = held and within and robust is not False  # what the search itself would accept
        errors = np.abs(extra - settings.target_deg)
        counts.append(GainCount(gain, own.rotation_deg, int(np.sum(errors <= settings.robust_window_deg)),
                                int(np.sum(errors <= settings.tolerance_deg)),
                                gain == 1.0 or converged))  # fmt: skip
        rotations.append(tuple(float(r) for r in extra))
        candidate = Candidate(m, accepted.candidate.grasp)
        entries.append(Evaluation(first_index + k, batch, "polish", candidate, own, held, within,
                                  score(own, settings), cost, robust, converged))  # fmt: skip
    kept = max((c for c in counts if c.eligible), key=GainCount.rank)
    copies = settings.polish_copies
    rollouts = polish_rollouts(settings, search_copies)
    return Polish(kept.gain, tuple(counts), copies, seed, rollouts, tuple(rotations)), entries


def polish_gains(settings: RefineSettings) -> tuple[float, ...]:
    """The gains the polish runs, ascending: `settings.polish_gains` and 1 (the accepted hit)."""
    return tuple(sorted({float(g) for g in settings.polish_gains} | {1.0}))


def polish_rollouts(settings: RefineSettings, search_copies: int) -> int:
    """What the polish costs: every gain on the nominal scene, the search's and the polish copies."""
    return (1 + search_copies + settings.polish_copies) * len(polish_gains(settings))
