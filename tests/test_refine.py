"""The refiner: the optimiser on synthetic objectives, then on a real cap scene."""

from __future__ import annotations

import argparse
import copy
import dataclasses
import importlib.util
import json
import subprocess
import sys

import numpy as np
import pytest
from earlier_records import CAP1_BEFORE_AXIS_RULE

from gist_sim import policy, replay
from gist_sim import scene as scenes
from gist_sim.cli import cap_selection
from gist_sim.errors import GistSimError
from gist_sim.glove import FINGERS
from gist_sim.grasp import GraspParams
from gist_sim.paths import REPO_ROOT
from gist_sim.policy import StepMagnitudes
from gist_sim.refine import (
    COPY_SEED_OFFSET,
    PERTURBATIONS,
    ROBUST_REFINEMENT,
    TRAINING_MM,
    Candidate,
    Evaluation,
    Outcome,
    RefineSettings,
    RobustnessReport,
    SeededCMA,
    TransferCell,
    copy_seed,
    gain_study,
    law_path,
    load_law,
    load_refined,
    optimise,
    plot_history,
    recorded_trial,
    refine,
    refine_cap,
    refined_name,
    robustness,
    save_refined,
    transfer_markdown,
)
from gist_sim.refine.directions import Line, centre_proposals, line_proposals
from gist_sim.refine.objective import MIN_BATCH_SIZE
from gist_sim.refine.polish import polish, polish_squeezes
from gist_sim.signature import GistName
from gist_sim.validate import MAX_SEED

#: Per (digit, group), the degrees of cap rotation `PER` quanta add: some groups work against
#: unscrewing (negative), as on the real hand. (`PER`: the default start is 4 such units.)
WEIGHTS = np.array(
    [[0.30, -0.20, 0.10], [0.50, 0.10, 0.40], [0.20, -0.30, 0.30], [0.10, 0.60, -0.40], [0.5, 0.5, 0.5]]
)
PER = 4


class SyntheticCap:
    """A cap whose rotation saturates (120 tanh) and which slips out when a travel exceeds 70 x `PER` quanta.

    Its `copies` perturbed copies turn it by the nominal rotation times 1 -+ 0.05 k (copy k).
    """

    def __init__(self, copies: int = 0, reachable: bool = True) -> None:
        self.copies = copies
        self.reachable = reachable
        self.seen: list[StepMagnitudes] = []
        self.rollouts = 0

    def rotation(self, quanta: np.ndarray) -> float:
        if not self.reachable:
            return 30.0 * np.tanh(float(np.sum(quanta)) / 100.0 / PER)
        return 120.0 * np.tanh(float(np.sum(WEIGHTS * quanta)) / 120.0 / PER)

    def __call__(self, candidates: list[Candidate], with_copies: bool = False) -> list[Outcome]:
        out = []
        for c in candidates:
            self.seen.append(c.magnitudes)
            q = c.magnitudes.quanta
            digits = ("thumb", "first", "middle") if q.max() <= 70 * PER else ("first",)
            r = self.rotation(q)
            factors = [1.0 + 0.05 * (k + 1) * (-1) ** k for k in range(self.copies if with_copies else 0)]
            self.rollouts += 1 + len(factors)
            out.append(Outcome(r, digits, 0.3, (r, *(r * f for f in factors)) if factors else ()))
        return out


def test_optimiser_converges_on_a_synthetic_cap_within_budget() -> None:
    cap = SyntheticCap()
    result = optimise(cap, StepMagnitudes.default(), RefineSettings(seed=0))
    assert result.converged
    assert abs(result.best.outcome.rotation_deg - 90.0) <= 5.0
    assert result.best.held
    assert result.rollouts <= 60
    assert result.rollouts == len(result.history) == len(cap.seen)
    # The best is the one the evaluator computed for these magnitudes.
    assert result.best.outcome.rotation_deg == pytest.approx(cap.rotation(result.magnitudes.quanta))


def test_candidates_stay_on_the_lattice_and_signs_never_change() -> None:
    signs = copy.deepcopy(policy.JOINT_SIGNS)
    start = StepMagnitudes.default()
    settings = RefineSettings(seed=3, max_quanta=80 * PER)
    cap = SyntheticCap()
    optimise(cap, start, settings)
    assert signs == policy.JOINT_SIGNS
    little = FINGERS.index("little")
    for m in cap.seen:
        assert m.quanta.dtype.kind == "i"
        assert m.quantum_deg == start.quantum_deg
        assert np.all(m.quanta >= 0) and np.all(m.quanta <= 80 * PER)
        np.testing.assert_array_equal(m.quanta[little], start.quanta[little])  # not tuned
    assert any(np.any(m.quanta[:little] == 0) for m in cap.seen)  # groups can be switched off


def test_optimiser_is_deterministic_under_a_seed() -> None:
    def run(seed: int) -> list[list[list[int]]]:
        result = optimise(SyntheticCap(), StepMagnitudes.default(), RefineSettings(seed=seed, budget=40))
        return [e.candidate.magnitudes.quanta.tolist() for e in result.history]

    assert run(5) == run(5)
    assert run(5) != run(6)
    assert run(0) == run(0)


@pytest.mark.parametrize("seed", [-1, -2, 2**32 - 1, 1.5, True])
def test_a_seed_the_search_cannot_reproduce_is_refused(seed: object) -> None:
    """cma takes seed + 1 and reads 0 as "seed from the clock" (seed -1 ran differently each
    time); numpy refuses a negative seed with its own error."""
    with pytest.raises(GistSimError, match=r"the refine seed must be 0 to 4294967294, got"):
        RefineSettings(seed=seed)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("sweep_gains", (), "the sweep gains must be one or more positive numbers"),  # was max() of nothing
        ("sigma_fraction", 0.0, "sigma_fraction"),  # was "step magnitudes must be ... whole numbers"
        ("target_deg", float("nan"), "the target must be finite"),
        ("robust_window_deg", -1.0, "the robust window must be positive"),  # could never accept
        ("polish_gains", (float("nan"),), "the polish gains must be positive"),
        ("batch_size", 5, "the batch size must be at least 6"),  # cma mirrored it (1: a ValueError)
        ("line_candidates", 7, "the line candidates must be 0 to the batch size 6, got 7"),
    ],
)
def test_settings_the_search_cannot_use_are_refused(field: str, value: object, message: str) -> None:
    with pytest.raises(GistSimError, match=message):
        RefineSettings(**{field: value})


def test_cma_returns_the_line_proposals_first_and_unchanged_in_a_batch_of_the_smallest_size() -> None:
    """The search labels and runs the first samples of each batch as its line proposals; `cma`
    keeps that promise only from `MIN_BATCH_SIZE` on (at 5 it breaks on the second batch)."""

    def proposals_back(popsize: int) -> list[bool]:
        es = SeededCMA(np.full(12, 40.0), 8.0, {"popsize": popsize, "bounds": [0, 400], "verbose": -9,
                                               "CMA_active": False}, 0)  # fmt: skip
        back, near = [], np.full(12, 40.0)
        for _ in range(6):
            proposals = [np.round(near * (1.02 + 0.02 * j)) for j in range(2)]
            es.inject(proposals)
            xs = es.ask()
            back.append(all(np.allclose(x, p, atol=1e-9) for x, p in zip(xs, proposals, strict=False)))
            scores = [float(np.sum((np.asarray(x) - 60.0) ** 2)) for x in xs]
            es.tell(xs, scores)
            near = np.asarray(xs[int(np.argmin(scores))], dtype=float)
        return back

    assert all(proposals_back(MIN_BATCH_SIZE))
    assert not all(proposals_back(MIN_BATCH_SIZE - 1))


def test_the_top_refine_seed_draws_its_copies_from_a_seed_in_range() -> None:
    """The copies' seed is the refine seed + 1000, wrapped: seed 4294967294 was accepted, then
    refused as "the perturbation seed ... got 4294968294"."""
    assert copy_seed(0) == COPY_SEED_OFFSET and copy_seed(MAX_SEED) == COPY_SEED_OFFSET - 1
    scene, gist = scenes.load(cap=3), replay.load_trial(3, preset="robust").executed
    settings = RefineSettings(budget=3, seed=MAX_SEED, sweep_gains=(1.0,), objective="robust")
    result = refine(scene, gist, settings=settings, robust_copies=2)
    assert len(result.history[0].outcome.all_rotations) == 3  # the nominal scene and 2 copies


class NoisyNeighbour(SyntheticCap):
    """A synthetic cap whose every batch also draws from numpy's global generator, as other code
    in the process may (a library seeded the legacy way, a user's script)."""

    batches = 0

    def __call__(self, candidates: list[Candidate], with_copies: bool = False) -> list[Outcome]:
        self.batches += 1
        np.random.random_sample(3)  # noqa: NPY002 (the point: another user of the global generator)
        return super().__call__(candidates, with_copies)


def test_a_search_draws_apart_from_numpys_global_generator() -> None:
    """CMA-ES drew from numpy's global generator: a draw from it between two batches changed the
    search, and every search reseeded the caller's generator."""
    settings = RefineSettings(seed=5, budget=40)

    def quanta(cap: SyntheticCap) -> list[list[list[int]]]:
        result = optimise(cap, StepMagnitudes.default(), settings)
        assert len({e.batch for e in result.history if e.stage == "cma"}) > 1  # asked again after a batch
        return [e.candidate.magnitudes.quanta.tolist() for e in result.history]

    alone = quanta(SyntheticCap(reachable=False))  # never converges: the search runs to the budget
    np.random.seed(11)  # noqa: NPY002
    neighbour = NoisyNeighbour(reachable=False)
    assert quanta(neighbour) == alone
    # The global generator went on from its seed, by the neighbour's draws only.
    caller = np.random.RandomState(11)
    caller.random_sample(3 * neighbour.batches)
    assert np.random.random_sample() == caller.random_sample()  # noqa: NPY002


def test_unreachable_target_spends_the_budget_and_says_so() -> None:
    cap = SyntheticCap(reachable=False)
    result = optimise(cap, StepMagnitudes.default(), RefineSettings(budget=25))
    assert not result.converged
    assert result.rollouts == 25 == len(result.history)
    assert result.best.outcome.rotation_deg < 31.0
    assert result.best.score == min(e.score for e in result.history)
    assert any("not converged" in note for note in result.notes)


def test_nominal_hits_are_verified_on_perturbed_copies_within_the_budget() -> None:
    cap = SyntheticCap(copies=2)
    result = optimise(cap, StepMagnitudes.default(), RefineSettings(budget=60))
    assert result.rollouts <= 60
    assert result.rollouts == cap.rollouts == sum(e.rollouts for e in result.history)
    verified = [e for e in result.history if e.rollouts == 3]
    assert verified and all(e.stage == "verify" and e.held and e.within_tolerance for e in verified)
    assert all(e.rollouts == 1 for e in result.history if e.stage != "verify")
    assert result.converged and result.robust and result.best.robust and result.best.stage == "verify"
    assert all(abs(r - 90.0) <= 10.0 for r in result.best.outcome.all_rotations)
    # Copies 5-15% off the nominal never agree within a 1 deg window: the target is still met
    # nominally (converged), but not robustly, and the budget is spent looking.
    settings = RefineSettings(budget=40, robust_window_deg=1.0)
    strict = optimise(SyntheticCap(copies=3), StepMagnitudes.default(), settings)
    assert strict.converged and strict.robust is False and strict.best.robust is False
    assert 36 < strict.rollouts <= 40
    assert any("perturbed copies" in note for note in strict.notes)
    with pytest.raises(GistSimError, match="raise the budget"):
        optimise(SyntheticCap(copies=3), StepMagnitudes.default(), RefineSettings(budget=2))


class UnstableCopyCap(SyntheticCap):
    """The out-of-reach cap whose last perturbed copy goes unstable (NaN) on the default start."""

    def __call__(self, candidates: list[Candidate], with_copies: bool = False) -> list[Outcome]:
        out = super().__call__(candidates, with_copies)
        start = int(StepMagnitudes.default().quanta.sum())
        return [
            dataclasses.replace(o, rotations_deg=(*o.rotations_deg[:-1], np.nan))
            if int(c.magnitudes.quanta.sum()) == start and o.rotations_deg else o
            for c, o in zip(candidates, out, strict=True)
        ]  # fmt: skip


class FarCap(SyntheticCap):
    """A cap held at any travel that needs travels near the top of the lattice (where cma moves
    a proposal inland)."""

    def rotation(self, quanta: np.ndarray) -> float:
        return 120.0 * np.tanh(float(np.sum(WEIGHTS * quanta)) / 2000.0)

    def __call__(self, candidates: list[Candidate], with_copies: bool = False) -> list[Outcome]:
        held = ("thumb", "first", "middle")
        return [dataclasses.replace(o, digits=held) for o in super().__call__(candidates, with_copies)]


def _repeats(history: list[Evaluation]) -> list[int]:
    """Indices of entries that ran a (grasp, lattice point, cost) an earlier entry ran."""
    keys = [(e.candidate.grasp, e.candidate.magnitudes.quanta.tobytes(), e.rollouts) for e in history]
    return [k for k, key in enumerate(keys) if key in keys[:k]]


@pytest.mark.parametrize(
    ("cap", "settings"),
    [
        (FarCap(), RefineSettings(seed=0, budget=200, tolerance_deg=0.2)),  # 56 of 200 rollouts were repeats
        (SyntheticCap(reachable=False), RefineSettings(seed=3, budget=200)),  # a probe repeated a probe
        (SyntheticCap(copies=4, reachable=False), RefineSettings(seed=0, budget=300, objective="robust")),
    ],
)
def test_no_lattice_point_runs_twice(cap: SyntheticCap, settings: RefineSettings) -> None:
    result = optimise(cap, StepMagnitudes.default(), settings)
    assert _repeats(result.history) == []
    assert result.rollouts == cap.rollouts <= settings.budget


def test_sweep_gains_that_land_on_one_point_run_it_once() -> None:
    cap = SyntheticCap()
    result = optimise(cap, StepMagnitudes.default(), RefineSettings(budget=8, sweep_gains=(1.0, 1.0, 2.0)))
    assert [e.stage for e in result.history[:2]] == ["sweep", "sweep"] and result.history[2].stage != "sweep"
    assert _repeats(result.history) == []


def test_an_unstable_copy_is_a_lost_point_of_its_line_not_the_end_of_the_search() -> None:
    """The robust objective aims a line at the median over the copies, NaN when one went
    unstable: that point counts as lost (its secant gain was NaN, and the search then ended on
    an invalid lattice point)."""
    line = Line(np.ones(12) / 12, [(0.0, 0.0, True), (50.0, np.nan, True), (100.0, 60.0, True)])
    gain = line.next_gain(90.0, 100.0)
    assert gain == pytest.approx(150.0)  # the secant through the held (0, 0) and (100, 60)
    cap = UnstableCopyCap(copies=4, reachable=False)
    result = optimise(cap, StepMagnitudes.default(), RefineSettings(budget=300, objective="robust"))
    assert not result.converged and result.rollouts == cap.rollouts > 250
    assert any(np.isnan(e.outcome.all_rotations[-1]) for e in result.history)


def test_a_hit_the_budget_left_no_copies_for_is_not_called_unrobust() -> None:
    """Under the nominal objective a search batch may spend the budget to its last rollout:
    a hit found there never ran on its copies, so its robustness is unknown, not false."""
    result = optimise(SyntheticCap(copies=4), StepMagnitudes.default(), RefineSettings(seed=0, budget=23))
    assert result.converged and result.best.robust is None and result.robust is None
    assert any("did not run on its 4 perturbed copies" in note for note in result.notes)
    assert not any("no hit had" in note for note in result.notes)


class TwoPlacementCap:
    """Pre-grasp option 0 turns the start 90 deg nominally but its 4 copies 50 (a hit the copies
    refuse: score 0 nominal, 32 verified) and anything else 70; option 1 turns everything 84."""

    copies = 4

    def __init__(self, start: StepMagnitudes) -> None:
        self.start = start.quanta

    def __call__(self, candidates: list[Candidate], with_copies: bool = False) -> list[Outcome]:
        out = []
        for c in candidates:
            at_start = np.array_equal(c.magnitudes.quanta, self.start)
            nominal, copy = (84.0, 84.0) if c.grasp == 1 else (90.0, 50.0) if at_start else (70.0, 70.0)
            out.append(Outcome(nominal, ("thumb", "first", "middle"), 0.3,
                               (nominal, *[copy] * self.copies) if with_copies else ()))  # fmt: skip
        return out


def test_the_kept_pre_grasp_is_ranked_without_the_nominal_runs_the_copies_superseded() -> None:
    """The start's nominal +90 on option 0 was superseded by its run on the copies (mean error
    32); option 1's +84 (error 6) is then the best placement. The option was chosen over the
    whole history, so the superseded nominal run (error 0) kept option 0."""
    start = StepMagnitudes.default()
    result = optimise(TwoPlacementCap(start), start, RefineSettings(seed=0, budget=80), grasp_options=2)
    assert "pre-grasp option 1 kept after the screen" in result.notes
    assert {e.candidate.grasp for e in result.history if e.stage in ("line", "cma")} == {1}


def test_robust_objective_scores_every_candidate_on_the_copies() -> None:
    # Copies at x1.05, x0.90, x1.15, x0.80 of the nominal: near 90 two of four end within 90 +- 10.
    settings = RefineSettings(budget=200, objective="robust", robust_share=0.5)
    cap = SyntheticCap(copies=4)
    result = optimise(cap, StepMagnitudes.default(), settings)
    assert result.rollouts == cap.rollouts and all(e.rollouts == 5 for e in result.history)
    assert all(len(e.outcome.all_rotations) == 5 and e.robust is not None for e in result.history)
    assert not any(e.stage == "verify" for e in result.history)  # nothing left to verify
    best = result.best.outcome.all_rotations
    assert result.converged and result.robust and abs(best[0] - 90.0) <= 5.0
    assert sum(abs(r - 90.0) <= 10.0 for r in best[1:]) >= 2
    # All four copies within the window is out of reach: converged nominally, not robust.
    strict = optimise(SyntheticCap(copies=4), StepMagnitudes.default(),
                      RefineSettings(budget=100, objective="robust"))  # fmt: skip
    assert strict.converged and strict.robust is False and 95 < strict.rollouts <= 100
    with pytest.raises(GistSimError, match="needs perturbed copies"):
        optimise(SyntheticCap(), StepMagnitudes.default(), settings)
    with pytest.raises(GistSimError, match="objective must be one of"):
        RefineSettings(objective="best")
    with pytest.raises(GistSimError, match="robust share"):
        RefineSettings(robust_share=0.0)


def test_line_search_brackets_and_stays_below_a_lost_grip() -> None:
    line = Line.through(np.array([50.0, 50.0]), 60.0, held=True)
    line.points.append((200.0, 120.0, True))
    assert line.next_gain(90.0, 100.0) == pytest.approx(150.0)  # regula falsi in [100, 200]
    line.points.append((140.0, 0.0, False))  # the cap slipped out at gain 140
    assert line.next_gain(90.0, 100.0) == pytest.approx(120.0)
    peaked = Line.through(np.array([50.0, 50.0]), 60.0, held=True)
    peaked.points.append((200.0, 40.0, True))  # a larger gain turned less: the peak lies below
    assert peaked.next_gain(90.0, 100.0) == pytest.approx(150.0)


def test_a_line_from_a_candidate_that_lost_the_cap_never_proposes_more_gain() -> None:
    """The start's loss enters no secant and caps the proposal: held only at the origin, the
    line has nothing to offer; with a held point at half its gain, the secant's 150 (past the
    lost 100) is pulled back to 100, where the line already is."""
    lost = Line.through(np.array([50.0, 50.0]), 60.0, held=False)
    assert lost.points[-1] == (100.0, 60.0, False) and lost.next_gain(90.0, 100.0) is None
    lost.points.append((50.0, 30.0, True))
    assert lost.next_gain(90.0, 100.0) is None
    lost.points.append((20.0, 5.0, True))  # more held points below: their secant still lies past the loss
    assert lost.next_gain(90.0, 100.0) is None


def test_the_line_search_records_the_starting_candidates_grip() -> None:
    """`line_proposals` starts a line from an unheld candidate with that point unheld."""
    settings = RefineSettings()
    start = StepMagnitudes.default()
    unheld = Evaluation(0, 0, "screen", Candidate(start), Outcome(60.0, ("thumb",), 0.0), False, False,
                        30.0, 1, None, False)  # fmt: skip
    lines: dict[int, Line] = {}
    line_proposals([unheld], lines, lambda e: e.candidate.magnitudes.quanta.ravel().astype(float), settings)
    assert [h for _, _, h in lines[0].points] == [True, False]


def _evaluation(index: int, quanta: np.ndarray, rotation: float, held: bool = True) -> Evaluation:
    magnitudes = dataclasses.replace(StepMagnitudes.default(), quanta=quanta.reshape(5, 3).astype(int))
    return Evaluation(index, 0, "cma", Candidate(magnitudes), Outcome(rotation, ("thumb", "first"), 0.0),
                      held, abs(rotation - 90) <= 5, abs(rotation - 90), 1, True, held)  # fmt: skip


def test_the_centre_step_stays_on_the_hits_line_or_takes_none() -> None:
    """A hit at +86 whose own line lost the cap one quantum past it has no step to offer; the
    centre stage then runs nothing, not a secant step along another candidate's line (the
    runner-up's at +80 offers one)."""
    quanta_of = lambda e: e.candidate.magnitudes.quanta.ravel().astype(float)  # noqa: E731
    settings = RefineSettings()
    hit = _evaluation(0, np.full(15, 50), 86.0)
    other = _evaluation(1, np.tile([80, 20, 50], 5), 80.0)
    lost = _evaluation(2, np.r_[51, np.full(14, 50)], 95.0, held=False)  # on the hit's line, 1 quantum on
    assert line_proposals([other], {}, quanta_of, settings)[0]  # the other line has a step
    assert centre_proposals(hit, [hit, other, lost], {}, quanta_of, settings) == []
    # Without the loss the hit's own line offers its secant step toward 90 deg.
    (step,) = centre_proposals(hit, [hit, other], {}, quanta_of, settings)
    assert np.all(step == step[0]) and np.sum(step) == pytest.approx(750 * 90 / 86, abs=15)


def test_perturbations_are_seeded_and_within_their_ranges() -> None:
    a, b = PERTURBATIONS.sample(32, seed=1), PERTURBATIONS.sample(32, seed=1)
    assert a == b and a != PERTURBATIONS.sample(32, seed=2)
    # None drew from the OS, -1 (through CMA-ES's seed + 1) from the clock: no seed, no numbers
    for draw in (lambda: PERTURBATIONS.sample(2, None), lambda: PERTURBATIONS.quasi_random(2, -1),
                 lambda: SeededCMA(np.zeros(3), 0.5, {"verbose": -9}, -1)):  # fmt: skip
        with pytest.raises(GistSimError, match="seed must be a whole number in \\[0, 4294967294\\]"):
            draw()
    for v in a:
        assert 0.75 <= v.friction_scale <= 1.25 and 0.5 <= v.thread_friction_scale <= 1.5
        assert 0.8 <= v.kp_scale <= 1.2 and max(abs(x) for x in v.mount_offset) <= 0.002


def test_history_plot_and_transfer_table_render(tmp_path) -> None:
    result = optimise(SyntheticCap(), StepMagnitudes.default(), RefineSettings(seed=0))
    path = plot_history({"synthetic": result, "again": result}, tmp_path / "history.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000
    cells = [TransferCell(k, m, 10.0 * k + m, -1.5) for k in (1, 2) for m in (1, 2)]
    table = transfer_markdown(cells, {1: 30.0, 2: 40.0}).splitlines()
    assert table[0] == "| gist of \\ executed on | cap 1 (30 mm) | cap 2 (40 mm) |"
    assert table[3] == "| cap 2 (40 mm) | 21.0 / -1.5 | 22.0 / -1.5 |"


def test_refined_file_names_keep_the_committed_ones_apart() -> None:
    assert refined_name(3) == "cap3.json"
    assert refined_name(3, cap_diameter=62.0) == "cap3_62mm.json"
    assert refined_name(2, hand_xml="/x/menagerie/right_hand.xml") == "cap2_menagerie_right_hand.json"


# ---------------------------------------------------------------------------------------------
# On the simulated hand

CAP = 3  # the cheapest cap to refine from the default magnitudes


@pytest.fixture(scope="module")
def refined_cap():
    return refine_cap(CAP, settings=RefineSettings(seed=0))


def test_refiner_converges_from_the_default_magnitudes_on_a_cap(refined_cap) -> None:
    result, replayed = refined_cap.result, refined_cap.replay
    assert result.converged, result.notes
    assert result.rollouts <= 60
    assert abs(replayed.rotation_deg - 90.0) <= 5.0  # the replay of the best agrees
    assert replayed.rotation_deg == pytest.approx(result.best.outcome.rotation_deg, abs=1e-9)
    assert len(replayed.holding) >= 2 and replayed.max_penetration_mm < 2.0
    keys = refined_cap.replay_json()
    replay_keys = ("cap", "cap_diameter_mm", "rotation_deg", "target_deg", "within_tolerance", "sim_time_s",
                   "wall_time_s", "steps", "magnitudes", "contacts", "video")  # fmt: skip
    for key in (*replay_keys, "converged", "rollouts", "history"):
        assert key in keys
    assert keys["within_tolerance"] and sum(e["rollouts"] for e in keys["history"]) == result.rollouts


def test_refined_record_round_trips(refined_cap, tmp_path) -> None:
    path = save_refined(refined_cap.record(), tmp_path / "cap3.json")
    loaded = load_refined(path)
    np.testing.assert_array_equal(loaded.magnitudes.quanta, refined_cap.result.magnitudes.quanta)
    assert loaded.grasp == (refined_cap.result.grasp or GraspParams())
    assert loaded.record["converged"] and loaded.record["seed"] == 0
    # The replay reads the same magnitudes.
    assert StepMagnitudes.load(path).quanta.tolist() == loaded.magnitudes.quanta.tolist()
    options = loaded.record["grasp_options"]
    assert options == [dataclasses.asdict(g) for g in refined_cap.result.grasps]
    assert loaded.record["grasp"] in options
    assert refined_cap.policy().gist_source == loaded.gist_source  # the robust gist it was refined on
    assert loaded.gist_source.preset == "robust"
    assert {e["grasp"] for e in loaded.record["history"]} <= set(range(len(options)))


@pytest.mark.parametrize("cap", [1, 2, 3, 4])
def test_a_committed_records_grasp_options_name_what_each_history_entry_ran_on(cap: int) -> None:
    """Each polish entry of the history ran on the squeeze its `grasp` index names, as the
    polish's own table says; the kept pre-grasp is one of the options."""
    record = json.loads((REPO_ROOT / "data" / "refined" / f"cap{cap}.json").read_text())
    options = record["grasp_options"]
    table = {(g["squeeze_mm"], g["rotation_deg"]) for g in record["polish"]["gains"]}
    polished = [e for e in record["history"] if e["stage"] == "polish"]
    assert len(polished) == len(table) == 24
    assert all((options[e["grasp"]]["squeeze_mm"], e["rotation_deg"]) in table for e in polished)
    assert record["grasp"] in options and record["grasp"]["squeeze_mm"] == record["polish"]["squeeze_mm"]


def test_robustness_study_runs_the_policy_on_seeded_perturbed_scenes(refined_cap) -> None:
    policy, gist = refined_cap.policy(), refined_cap.trial.executed
    report = robustness(CAP, policy, gist, samples=4, seed=11)
    again = robustness(CAP, policy, gist, samples=4, seed=11)
    assert report.rotations_deg == again.rotations_deg
    assert report.variations == PERTURBATIONS.sample(4, seed=11)
    assert len(set(report.rotations_deg)) == 4  # the perturbations change the outcome
    assert report.rate == np.mean([abs(r - 90.0) <= 10.0 for r in report.rotations_deg])
    summary = report.to_json()
    assert summary["samples"] == 4 and len(summary["runs"]) == 4 and "kp_scale" in summary["runs"][0]


def _script_module(name: str):
    """scripts/<name>.py as a module, to call its functions."""
    spec = importlib.util.spec_from_file_location(f"{name}_script", REPO_ROOT / "scripts" / f"{name}.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    return script


def test_the_robustness_script_tables_several_seeds_and_counts_those_at_the_target(tmp_path) -> None:
    """`robustness.py --seed 7 0`: each seed's count is the study's at that seed (cap 3's
    committed record, 2 scenes each, a 3-deg window so that runs fall outside), and the summary
    counts the seeds at --target and names the worst (every tied one, in the order given)."""
    refined = load_refined(replay.refined_path(3))
    gist = recorded_trial(refined.record).executed
    expected = {
        s: sum(robustness(3, refined, gist, samples=2, seed=s, window_deg=3.0).within) for s in (0, 7)
    }
    out = tmp_path / "robustness.json"
    args = ["--cap", "3", "--samples", "2", "--seed", "7", "0", "--window", "3", "--target", "100"]
    done = subprocess.run([sys.executable, str(REPO_ROOT / "scripts" / "robustness.py"), *args, "--quiet",
                           "--json", str(out)], capture_output=True, text=True, timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stderr
    written = json.loads(out.read_text())
    assert written["seeds"] == [7, 0]
    counts = {(c["cap"], c["seed"]): c["within"] for c in written["caps"]}
    assert counts == {(3, s): k for s, k in expected.items()}
    assert f"| 0 | {expected[0]}/2 |" in done.stdout and f"| 7 | {expected[7]}/2 |" in done.stdout
    low = min(expected.values())
    worst = [str(s) for s in (7, 0) if expected[s] == low]
    named = f"seed{'s' * (len(worst) > 1)} {', '.join(worst)}"
    reached = sum(k == 2 for k in expected.values())
    assert (
        f"cap 3: {sum(expected.values())}/4 ({25 * sum(expected.values()):.1f}%); {reached} of 2 seeds at "
        f">= 100% (worst: {named}, {low}/2)"
    ) in done.stdout


def test_the_transfer_benchmark_names_each_setting_a_record_was_refined_with_otherwise() -> None:
    differences = _script_module("bench_transfer").settings_differences
    committed = json.loads(replay.refined_path(3).read_text())
    fresh = copy.deepcopy(committed)
    assert differences(committed, fresh) == []
    fresh["seed"], fresh["polish"], fresh["robust_share"] = 1, None, 1.0
    fresh["timing"]["hold_s"], fresh["gist_source"]["preset"] = 0.2, "paper"
    timing = committed["timing"]
    assert differences(committed, fresh) == [
        f"seed {committed['seed']}", f"robust_share {committed['robust_share']}",
        f"polish copies {committed['polish']['copies']}", f"timing {timing}", "preset robust",
    ]  # fmt: skip


def test_the_transfer_benchmark_compares_the_pre_grasp_as_well_as_the_magnitudes() -> None:
    """A fresh refinement whose polish kept another squeeze is not the committed policy, though
    its travels are the same (cap 3's record: 2 mm; its 3 mm predecessor had the same travels)."""
    difference = _script_module("bench_transfer").policy_difference
    committed = load_refined(replay.refined_path(3))
    assert difference(committed, committed) == "same magnitudes, same pre-grasp"
    firmer = dataclasses.replace(committed, grasp=dataclasses.replace(committed.grasp, squeeze_mm=3.0))
    assert difference(committed, firmer) == "same magnitudes, DIFFERENT pre-grasp (squeeze_mm 2 -> 3)"
    other = dataclasses.replace(firmer, magnitudes=StepMagnitudes.default())
    assert difference(committed, other).startswith("DIFFERENT magnitudes, DIFFERENT pre-grasp")


def test_the_seed_table_names_every_tied_worst_seed_in_the_order_given() -> None:
    table = _script_module("robustness").seed_table
    within = {(1, 61): 28, (1, 5): 31, (1, 23): 28, (2, 61): 32, (2, 5): 30, (2, 23): 32}
    lines = table(within, [1, 2], [61, 5, 23], 32, 90.0).splitlines()
    assert lines[:5] == ["| seed | cap 1 | cap 2 |", "|---|---|---|", "| 61 | 28/32 | 32/32 |",
                         "| 5 | 31/32 | 30/32 |", "| 23 | 28/32 | 32/32 |"]  # fmt: skip
    assert lines[-2] == "cap 1: 87/96 (90.6%); 1 of 3 seeds at >= 90% (worst: seeds 61, 23, 28/32)"
    assert lines[-1] == "cap 2: 94/96 (97.9%); 3 of 3 seeds at >= 90% (worst: seed 5, 30/32)"


def test_a_robustness_report_with_unstable_runs_writes_strict_json_and_says_none_within() -> None:
    """An unstable run (NaN) is null in the JSON, which then parses strictly; with every run
    unstable the statistics are null and the miss line says there is no run within."""
    script = _script_module("robustness")
    varied = [scenes.SceneVariation(friction_scale=0.8), scenes.SceneVariation(friction_scale=1.2)]
    report = RobustnessReport(3, [float("nan"), 88.0], [(), ("first",)], varied, 90.0, 10.0, 0.1)
    written = json.loads(json.dumps(report.to_json(), allow_nan=False))
    assert [r["rotation_deg"] for r in written["runs"]] == [None, 88.0] and written["min_deg"] == 88.0
    assert "contact friction x0.80 (x1.20)" in script.miss_line(report)
    lost = RobustnessReport(3, [float("nan")] * 2, [(), ()], varied, 90.0, 10.0, 0.1)
    stats = json.loads(json.dumps(lost.to_json(), allow_nan=False))
    assert (stats["mean_deg"], stats["sd_deg"], stats["min_deg"], stats["within"]) == (None, None, None, 0)
    assert script.miss_line(lost).startswith("contact friction x1.00 (none within), thread friction")


def test_the_gain_study_script_swaps_the_squeeze_and_draws_the_polish_design(tmp_path, capsys) -> None:
    """`--squeeze` at the record's own 2 mm is the record's run; 3 mm (the squeeze cap 3's polish
    started from) is a different pre-grasp and turn (the lighter-squeeze study in
    docs/transfer.md); `--design sobol` draws the polish's copies."""
    main = _script_module("gain_study").main
    runs = {}
    for name, extra in {"record": [], "2 mm": ["--squeeze", "2"], "3 mm": ["--squeeze", "3"]}.items():
        out = tmp_path / f"{name}.json".replace(" ", "")
        args = ["--cap", "3", "--gains", "1", "--copies", "2", "--design", "sobol", "--quiet"]
        assert main([*args, "--json", str(out), *extra]) == 0
        runs[name] = json.loads(out.read_text())
    assert "(sobol, seed 1000)" in runs["record"]["perturbed"] and runs["record"]["squeeze_mm"] == 2.0
    assert runs["2 mm"]["gains"] == runs["record"]["gains"] and runs["3 mm"]["squeeze_mm"] == 3.0
    # measured +89.2 at 2 mm, +87.8 at 3 mm
    assert abs(runs["3 mm"]["gains"][0]["nominal_deg"] - runs["record"]["gains"][0]["nominal_deg"]) > 0.5
    sobol = PERTURBATIONS.quasi_random(2, 1000)
    assert sobol != PERTURBATIONS.sample(2, 1000, antithetic=True)  # the two designs differ
    capsys.readouterr()


def test_a_gain_study_at_gain_one_is_the_robustness_study_and_scales_only_its_digits() -> None:
    """Cap 3's committed record: gain 1 reproduces `robustness` on the same perturbed scenes and
    the replay's nominal turn; a gain scales the named digit's travels alone (to whole quanta)."""
    refined = load_refined(replay.refined_path(3))
    gist = recorded_trial(refined.record).executed
    study = robustness(3, refined, gist, samples=3, seed=7)
    one, scaled = gain_study(3, refined, gist, [1.0, 0.5], ["first"], study.variations)
    assert one.rotations_deg == tuple(study.rotations_deg) and one.within == tuple(study.within)
    replayed = replay.replay(cap=3, progress=False, notify=lambda message: None)
    assert one.nominal_deg == pytest.approx(replayed.rotation_deg)
    assert scaled.nominal_deg < one.nominal_deg - 20  # half the first finger's travel: it turns far less
    half = refined.magnitudes.scaled(["first"], 0.5)
    row = FINGERS.index("first")
    np.testing.assert_array_equal(half.quanta[row], np.round(refined.magnitudes.quanta[row] * 0.5))
    others = [i for i in range(len(FINGERS)) if i != row]
    np.testing.assert_array_equal(half.quanta[others], refined.magnitudes.quanta[others])


def test_the_miss_profile_says_what_the_runs_outside_the_window_share() -> None:
    """Means over the misses (an unstable run is one) and over the hits, per perturbation;
    null in the JSON where a side has no run."""
    variations = [
        scenes.SceneVariation(friction_scale=f, kp_scale=k, mount_offset=(0.003, 0.0, 0.004))
        for f, k in ((0.8, 1.1), (0.76, 0.9), (1.2, 1.0), (1.0, 1.0))
    ]
    report = RobustnessReport(3, [60.0, float("nan"), 91.0, 85.0], [()] * 4, variations, 90.0, 10.0, 0.0)
    profile = report.miss_profile()
    assert profile["friction_scale"] == pytest.approx((0.78, 1.1))
    assert profile["kp_scale"] == pytest.approx((1.0, 1.0))
    assert profile["thread_friction_scale"] == (1.0, 1.0)
    assert profile["mount_offset_mm"] == pytest.approx((5.0, 5.0))
    all_within = dataclasses.replace(report, rotations_deg=[90.0] * 4).to_json()["miss_profile"]
    assert all_within["friction_scale"] == {"outside": None, "within": pytest.approx(0.94)}
    json.dumps(all_within, allow_nan=False)  # valid JSON


def test_refine_script_writes_its_files_and_refuses_a_missing_folder(tmp_path) -> None:
    script = str(REPO_ROOT / "scripts" / "refine_gist.py")
    out = tmp_path / "refined.json"
    args = ["--cap", str(CAP), "--out-dir", str(tmp_path), "--json", str(out), "--quiet"]
    args += ["--objective", "nominal"]  # the quick search (the robust one costs minutes)
    done = subprocess.run([sys.executable, script, *args], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "converged" in done.stdout
    caps = json.loads(out.read_text())["caps"]
    assert [c["cap"] for c in caps] == [CAP] and caps[0]["within_tolerance"]
    assert load_refined(tmp_path / f"cap{CAP}.json").record["cap"] == CAP
    bad = subprocess.run(
        [sys.executable, script, "--cap", "3", "--out-dir", str(tmp_path / "missing")],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert bad.returncode == 2
    assert bad.stderr.strip().count("\n") == 0 and "does not exist" in bad.stderr


def test_replay_refine_runs_the_same_search_and_replays_its_best(refined_cap) -> None:
    """`replay(refine=True)` (the script's --refine) refines from the defaults on the replayed trial."""
    result = replay.replay(cap=CAP, refine=True, progress=False, notify=pytest.fail)
    assert result.magnitudes is not None and result.magnitudes.source == "refined now"
    np.testing.assert_array_equal(result.magnitudes.magnitudes.quanta, refined_cap.result.magnitudes.quanta)
    assert result.refine["converged"] and result.refine["rollouts"] == refined_cap.result.rollouts
    assert result.rotation_deg == pytest.approx(refined_cap.replay.rotation_deg, abs=1e-9)
    assert result.rotation_deg == pytest.approx(result.refine["rotation_deg"], abs=1e-9)
    assert result.within_tolerance and result.to_json()["refine"]["converged"]


def _script(*args: str) -> subprocess.CompletedProcess:
    script = str(REPO_ROOT / "scripts" / "refine_gist.py")
    return subprocess.run([sys.executable, script, *args], capture_output=True, text=True, timeout=300)


def test_refine_script_exits_1_when_not_converged_and_names_a_sized_cap_apart(tmp_path) -> None:
    """Three rollouts cannot reach 90 deg on a 62 mm cap: exit status 1, the record still written."""
    out = tmp_path / "refined.json"
    args = ["--cap", "3", "--cap-diameter", "62", "--objective", "nominal", "--budget", "3", "--robust", "0"]
    done = _script(*args, "--out-dir", str(tmp_path), "--json", str(out), "--quiet")
    assert done.returncode == 1, done.stderr
    assert "cap 3 (62 mm): rotation " in done.stdout and "NOT converged in 3 rollouts" in done.stdout
    (result,) = json.loads(out.read_text())["caps"]
    assert result["cap_diameter_mm"] == 62.0 and result["rollouts"] == 3
    assert not result["converged"] and not result["within_tolerance"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cap3_62mm.json", "refined.json"]
    record = load_refined(tmp_path / "cap3_62mm.json").record
    assert record["cap_diameter_mm"] == 62.0 and record["converged"] is False and record["budget"] == 3
    assert record["rotation_deg"] == pytest.approx(result["rotation_deg"])


def test_cap_selection_takes_1_to_4_or_all_and_the_scripts_say_what_else(capsys) -> None:
    assert cap_selection("all") == [1, 2, 3, 4] and cap_selection("2") == [2]
    for text in ("5", "0", "All", "", "3,4"):
        with pytest.raises(argparse.ArgumentTypeError, match=f"expected 1, 2, 3, 4 or all, got {text!r}"):
            cap_selection(text)
    script = _script_module("refine_gist")
    assert script.parse(["--cap", "all"]).cap == [1, 2, 3, 4]
    with pytest.raises(SystemExit) as exit_:
        script.parse(["--cap", "five"])
    assert exit_.value.code == 2
    assert "argument --cap: expected 1, 2, 3, 4 or all, got 'five'" in capsys.readouterr().err


def test_the_robust_objective_runs_every_candidate_on_the_copies_of_a_real_scene() -> None:
    scene = scenes.load(cap=CAP)
    gist = replay.load_trial(CAP).executed
    settings = dataclasses.replace(ROBUST_REFINEMENT, budget=18)
    result = refine(scene, gist, settings=settings, robust_copies=2)
    assert result.rollouts == 18 and [e.rollouts for e in result.history] == [3] * 6
    for e in result.history:
        nominal, *copies = e.outcome.all_rotations
        assert nominal == e.outcome.rotation_deg and len(copies) == 2 and len(set(copies)) == 2
        # a share of 15/16 of two copies: both within the window
        assert e.robust == all(abs(r - 90.0) <= settings.robust_window_deg for r in copies)


def test_more_copies_than_the_budget_is_refused_before_any_scene_is_built() -> None:
    scene = scenes.load(cap=CAP)
    gist = replay.load_trial(CAP).executed
    with pytest.raises(GistSimError, match=r"costs 100001 rollouts, more than the budget of 60: lower"):
        refine(scene, gist, settings=RefineSettings(), robust_copies=100_000)


def test_the_law_of_another_caps_gist_is_refined_on_every_size(tmp_path) -> None:
    """`--law --cap 1 --every-size` writes size_law_cap1.json, every candidate run on all nine
    training sizes (a budget of two candidates: not converged, exit 1)."""
    done = _script("--law", "--cap", "1", "--every-size", "--budget", "18", "--out-dir", str(tmp_path))
    assert done.returncode == 1, done.stderr
    assert "size law of cap 1's gist" in done.stdout and "NOT converged in 18 rollouts" in done.stdout
    record = json.loads((tmp_path / "size_law_cap1.json").read_text())
    assert record["screen"] is False and len(record["history"]) == 2
    assert len(record["rotations_deg"]) == len(TRAINING_MM)
    assert GistName.from_dict(record["gist"]).matches(load_law(law_path(1)).gist)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["size_law_cap1.json"]


def test_caps_that_share_a_gist_get_one_law(tmp_path) -> None:
    """`--law --cap all` refined the common twist twice (caps 3 and 4) and wrote size_law_cap4.json,
    a copy of size_law.json, doubling the time (a review). A budget of one candidate each."""
    done = _script("--law", "--cap", "all", "--budget", "6", "--quiet", "--out-dir", str(tmp_path))
    assert done.returncode == 1, done.stderr  # nothing converges on one candidate
    assert "cap 4's gist is cap 3's (thumb 7, first 5, middle 2, ring 1, little idle)" in done.stdout
    written = sorted(p.name for p in tmp_path.iterdir())
    assert written == ["size_law.json", "size_law_cap1.json", "size_law_cap2.json"]


def test_a_turn_an_undetermined_axis_carries_is_searched_again_with_that_travel_held() -> None:
    """From cap 1's travels before the rule (their ring v3 travel, a direction its robust gist
    did not give, carried the turn: +93.3 deg, held +5.1), the search meets the target at once;
    the ring's v3 carries it, so a second search runs with that travel held at zero, and the
    result is that search's."""
    start = StepMagnitudes.from_degrees(np.array([CAP1_BEFORE_AXIS_RULE[f] for f in FINGERS]))
    scene, gist = scenes.load(cap=1), replay.load_trial(1, preset="robust").executed
    settings = RefineSettings(budget=4, sweep_gains=(1.0, 1.5, 2.0, 3.0))
    result = refine(scene, gist, initial=start, settings=settings, robust_copies=0)
    first = result.axis_passes[0]
    assert first["held_axes"] == [] and first["carrying_axes"] == ["ring v3"]
    assert abs(first["rotation_deg"] - 90.0) <= 5.0 and first["rollouts"] == 4
    assert result.held_axes[0] == "ring v3" and "ring v3 carried the turn" in result.notes[0]
    ring_v3 = (FINGERS.index("ring"), 1)
    assert all(e.candidate.magnitudes.quanta[ring_v3] == 0 for e in result.history)
    assert result.rollouts == sum(p["rollouts"] for p in result.axis_passes) + sum(
        e.rollouts for e in result.history
    )


def _polish_run(start: StepMagnitudes, nominal: dict[float, float], extra: dict[float, list[float]],
                search_copies: int = 2, search: dict[float, list[float]] | None = None,
                dropped: frozenset[float] = frozenset(),
                lighter: dict[tuple[int, float], float] | None = None):  # fmt: skip
    """A `polish` run function on a made-up cap: per gain (of the travels against `start`'s),
    the nominal rotation, the search copies (`search[gain]`, else at +-1 deg of the nominal), and
    `extra` as the polish copies' rotations; at the gains in `dropped` only the thumb is left on
    the cap (not held). On squeeze option k > 0 the rotations are those of gain
    `lighter[(k, gain)]` (absent: the option's turn falls 30 deg short everywhere)."""

    def run(candidates: list[Candidate]) -> list[Outcome]:
        out = []
        for c in candidates:
            gain = round(float(c.magnitudes.quanta[1, 0] / start.quanta[1, 0]), 2)
            like = gain if c.grasp == 0 else (lighter or {}).get((c.grasp, gain))
            if like is None:
                short = (60.0,) * (1 + search_copies + len(extra[gain]))
                out.append(Outcome(60.0, ("thumb", "first"), 0.3, short))
                continue
            r = nominal[like]
            copies = (search or {}).get(like, [r + (-1) ** k for k in range(search_copies)])
            digits = ("thumb",) if like in dropped else ("thumb", "first")
            out.append(Outcome(r, digits, 0.3, (r, *copies, *extra[like])))
        return out

    return run


def test_the_polish_keeps_the_eligible_gain_with_most_copies_within_then_within_tolerance() -> None:
    settings = RefineSettings(polish_copies=4, polish_gains=(0.9, 0.95, 1.05))
    start = StepMagnitudes.from_degrees(np.full((5, 3), 40.0))
    accepted = optimise(lambda cs: [Outcome(90.0, ("thumb", "first"), 0.3)] * len(cs), start,
                        RefineSettings(budget=1, sweep_gains=(1.0,))).best  # fmt: skip
    assert accepted.converged
    nominal = {0.9: 84.0, 0.95: 88.0, 1.0: 90.0, 1.05: 93.0}
    extra = {
        0.9: [90.0, 90.0, 90.0, 90.0],  # every copy within, but the nominal misses the tolerance
        0.95: [88.0, 82.0, 81.0, 60.0],  # 3 within +-10, 1 within +-5
        1.0: [90.0, 70.0, 70.0, 70.0],  # the accepted hit: 1 within
        1.05: [92.0, 94.0, 99.0, 50.0],  # 3 within +-10, 2 within +-5: kept over 0.95
    }
    run = _polish_run(start, nominal, extra)
    done, entries = polish(run, accepted, settings, [3.0], 2, seed=7, first_index=5)
    assert done.gain == 1.05 and done.seed == 7 and done.copies == 4
    assert [(c.gain, c.within_window, c.within_tolerance, c.eligible) for c in done.counts] == [
        (0.9, 4, 4, False), (0.95, 3, 1, True), (1.0, 1, 1, True), (1.05, 3, 2, True)
    ]  # fmt: skip
    assert done.rollouts == 4 * (1 + 2 + 4) and all(e.rollouts == 7 for e in entries)
    assert [e.index for e in entries] == [5, 6, 7, 8] and {e.stage for e in entries} == {"polish"}
    # each entry's outcome is the nominal scene and the search's copies, as in the search
    assert entries[3].outcome.rotations_deg == (93.0, 94.0, 92.0) and entries[3].converged
    assert not entries[0].within_tolerance and not entries[0].converged
    # nothing better than the accepted hit: it stays (gain 1)
    worse = {g: [70.0] * 4 for g in nominal} | {1.0: [90.0, 70.0, 70.0, 70.0]}
    assert polish(_polish_run(start, nominal, worse), accepted, settings, [3.0], 2, 7, 0)[0].gain == 1.0


def test_a_gain_the_search_would_refuse_is_not_kept_however_many_polish_copies_it_brings() -> None:
    settings = RefineSettings(polish_copies=4, polish_gains=(0.9, 0.95, 1.05), robust_share=0.5)
    start = StepMagnitudes.from_degrees(np.full((5, 3), 40.0))
    accepted = optimise(lambda cs: [Outcome(90.0, ("thumb", "first"), 0.3)] * len(cs), start,
                        RefineSettings(budget=1, sweep_gains=(1.0,))).best  # fmt: skip
    nominal = {0.9: 89.0, 0.95: 91.0, 1.0: 90.0, 1.05: 92.0}
    extra = {0.9: [90.0] * 4, 0.95: [90.0] * 4, 1.0: [90.0, 70.0, 70.0, 70.0], 1.05: [90.0, 90.0, 90.0, 70.0]}
    # 0.9: nominal within, but only 1 of its 4 search copies within +-10 (the share asks 2);
    # 0.95: every copy within, but the cap is left with one digit on it
    search = {0.9: [89.0, 60.0, 60.0, 60.0]}
    run = _polish_run(start, nominal, extra, 4, search, dropped=frozenset({0.95}))
    done, entries = polish(run, accepted, settings, [3.0], 4, seed=7, first_index=0)
    assert [(c.gain, c.within_window, c.eligible) for c in done.counts] == [
        (0.9, 4, False), (0.95, 4, False), (1.0, 1, True), (1.05, 3, True)
    ]  # fmt: skip
    assert done.gain == 1.05
    assert entries[0].within_tolerance and entries[0].robust is False and not entries[0].converged
    assert not entries[1].held and entries[1].robust is True and not entries[1].converged
    # without search copies the search accepts on the nominal scene alone, and so does the polish
    alone = polish(_polish_run(start, nominal, extra, 0), accepted, settings, [3.0], 0, seed=7, first_index=0)
    # (0.9 and 0.95 tie on both counts; 0.95 is nearer 1)
    assert alone[0].gain == 0.95 and [c.eligible for c in alone[0].counts] == [True] * 4
    assert all(e.robust is None and e.converged for e in alone[1])
    assert alone[0].rollouts == 4 * (1 + 0 + 4)


def test_the_polish_keeps_a_lighter_squeeze_where_more_copies_end_within_ties_to_the_accepted() -> None:
    settings = RefineSettings(polish_copies=4, polish_gains=(0.95, 1.05),
                              polish_squeeze_offsets_mm=(-1.0, -0.5))  # fmt: skip
    assert polish_squeezes(settings, 3.0) == (3.0, 2.0, 2.5)
    start = StepMagnitudes.from_degrees(np.full((5, 3), 40.0))
    accepted = optimise(lambda cs: [Outcome(90.0, ("thumb", "first"), 0.3)] * len(cs), start,
                        RefineSettings(budget=1, sweep_gains=(1.0,))).best  # fmt: skip
    nominal = {0.95: 88.0, 1.0: 90.0, 1.05: 92.0, 0.9: 80.0}
    extra = {0.95: [90.0, 90.0, 70.0, 70.0], 1.0: [90.0, 90.0, 90.0, 70.0], 1.05: [90.0, 90.0, 90.0, 90.0],
             0.9: [90.0] * 4}  # fmt: skip
    # 2.0 mm (option 1) at gain 1 turns as gain 1.05 does at 3 mm: every copy within; at gain
    # 0.95 as gain 0.9 does (every copy within, but the nominal misses the tolerance)
    lighter = {(1, 1.0): 1.05, (1, 0.95): 0.9, (2, 1.0): 1.0}
    done, entries = polish(_polish_run(start, nominal, extra, lighter=lighter), accepted, settings,
                           [3.0, 2.0, 2.5], 2, seed=7, first_index=0)  # fmt: skip
    assert [(c.squeeze_mm, c.gain, c.within_window, c.eligible) for c in done.counts] == [
        (3.0, 0.95, 2, True), (3.0, 1.0, 3, True), (3.0, 1.05, 4, True),
        (2.0, 0.95, 4, False), (2.0, 1.0, 4, True), (2.0, 1.05, 0, False),
        (2.5, 0.95, 0, False), (2.5, 1.0, 3, True), (2.5, 1.05, 0, False),
    ]  # fmt: skip
    # 3.0 mm at 1.05 and 2.0 mm at 1.0 tie on both counts: the gain nearest 1 wins
    assert (done.gain, done.squeeze_mm) == (1.0, 2.0) and entries[4].candidate.grasp == 1
    assert done.rollouts == 9 * (1 + 2 + 4) and done.to_json()["squeeze_mm"] == 2.0
    # the same counts at the same gain: the accepted squeeze stays
    even = {(1, 0.95): 0.95, (1, 1.0): 1.0, (1, 1.05): 1.05}
    tie = polish(_polish_run(start, nominal, extra, lighter=even), accepted, settings, [3.0, 2.0], 2, 7, 0)[0]
    assert (tie.gain, tie.squeeze_mm) == (1.05, 3.0)
    with pytest.raises(GistSimError, match=r"polish squeezes \[-9.5, -10.5, -10.0\] mm leave"):
        polish_squeezes(settings, -9.5)


def test_the_polish_copies_are_a_seeded_sobol_design_one_scene_in_each_stratum() -> None:
    a, b = PERTURBATIONS.quasi_random(64, seed=3), PERTURBATIONS.quasi_random(64, seed=3)
    assert a == b and a != PERTURBATIONS.quasi_random(64, seed=4)
    friction = np.array([v.friction_scale for v in a])
    # a (t, m, s)-net in base 2: each 1/64th of the friction range holds exactly one scene
    strata = np.floor((friction - 0.75) / 0.5 * 64).astype(int)
    assert sorted(strata.tolist()) == list(range(64))
    for v in a:
        assert 0.5 <= v.thread_friction_scale <= 1.5 and 0.8 <= v.kp_scale <= 1.2
        assert max(abs(x) for x in v.mount_offset) <= 0.002
    with pytest.raises(GistSimError, match="power of two scenes, got 48"):
        PERTURBATIONS.quasi_random(48, seed=0)
    with pytest.raises(GistSimError, match="polish copies must be 0 or a power of two, got 12"):
        RefineSettings(polish_copies=12)


def test_a_refinement_from_a_records_pre_grasp_builds_its_copies_and_report_on_it(monkeypatch) -> None:
    """`replay --refine` from cap 2's record (squeeze 2 mm, not the default 3) refines on the
    record's pre-grasp: every perturbed copy is built with it and the report names it; a
    pre-grasp other than the scene's is refused."""
    from gist_sim.choice import read_magnitudes, refined_path
    from gist_sim.refine import refinement

    start = read_magnitudes(refined_path(2))
    assert start.grasp is not None and start.grasp.squeeze_mm == 2.0
    scene = scenes.load(cap=2, grasp_params=start.grasp)
    built: list[float] = []

    def spy(cap, hand_xml, variation, grasp_params):
        built.append(grasp_params.squeeze_mm)
        return scenes.build(cap, hand_xml, variation, grasp_params)

    monkeypatch.setattr(refinement, "build", spy)
    trial = replay.load_trial(2, start.demo, start.frames, start.preset)
    settings = RefineSettings(budget=6)
    _, choice, report = replay.refine_on_scene(scene, trial, start.timing, start, False, False, settings, 1)
    assert built == [2.0] * refinement.DEFAULT_ROBUST_COPIES
    assert report["grasp"]["squeeze_mm"] == 2.0 and choice.grasp.squeeze_mm == 2.0
    with pytest.raises(GistSimError, match="the scene was built with the pre-grasp"):
        refine(scene, trial.executed, settings=settings, grasp=GraspParams(), robust_copies=0)


def test_a_refinement_says_when_its_pre_grasp_leaves_a_digit_off_the_cap() -> None:
    with pytest.warns(UserWarning, match="the pre-grasp leaves the first finger off the 79 mm cap"):
        refine_cap(3, cap_diameter=79.0, settings=RefineSettings(budget=6), robust_copies=0)
