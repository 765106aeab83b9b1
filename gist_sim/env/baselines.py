"""What the gist is worth: learning the cap task without it, beside the gist refiner.

Every method starts from the cap's refined pre-grasp (the replay's, `cap_environment`) and is
judged the same way: "reached" is a rollout ending within 90 +- 5 deg with at least
`RefineSettings.min_digits` distal links on the cap (the refiner's "within tolerance" and held);
robustness is the fraction of the robustness study's perturbed scenes (`PERTURBATIONS`, the
same seeded samples as `gist_sim.refine.robustness`) ending within 90 +- 10 deg.

- `cma_baseline`: CMA-ES (`cma`) over the open-loop group velocities, (5, 3) degrees per tick
  with free signs held over the gist's stroke, then the hold (the policy's time line without
  the gist), batch-evaluated with `Simulator`; it stops at the first reached rollout.
- `ppo_baseline`: PPO (stable-baselines3, the `[rl]` extra) on `CapUnscrewEnv` in "steps" mode,
  for a stated budget of environment steps; "reached" counts training episodes.
- `gist_refiner_figures`: the committed record's history (rollouts to its first reached
  evaluation; the robust objective, every perturbed copy counted) and its robustness study;
  `gist_nominal_figures`: the refiner run now with the nominal objective (hits verified on 4
  perturbed copies), the same kind of search as the CMA-ES baseline's.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np

from gist_sim.env.task import cap_environment
from gist_sim.glove import FINGERS
from gist_sim.policy import GROUPS, ControlSequence, PolicyTiming, integrate_steps
from gist_sim.progress import progress_bar
from gist_sim.refine import (
    PERTURBATIONS,
    RefinedPolicy,
    RefineSettings,
    SeededCMA,
    first_reached_rollout,
    load_refined,
    recorded_trial,
    refine_cap,
    robustness,
)
from gist_sim.replay import TARGET_DEG, TOLERANCE_DEG, refined_path
from gist_sim.scene import Scene, build, cap_spec
from gist_sim.sim import RolloutResult, Simulator

ROBUST_WINDOW_DEG = 10.0
#: Score of a rollout that went unstable (deg): worse than any held rollout.
UNSTABLE_SCORE = 360.0


@dataclass
class BaselineResult:
    """One method on one cap: effort to the first reached rollout, and the robustness of its answer."""

    cap: int
    method: str
    budget: int  # rollouts (CMA-ES) or environment steps (PPO)
    to_reach: int | None  # rollouts or steps until the first reached one (None: not within the budget)
    rotation_deg: float  # of the answer (best or reached), nominal scene
    robust_within: int  # perturbed scenes within 90 +- 10
    robust_samples: int
    wall_s: float
    unit: str  # "rollouts" or "steps"

    def to_json(self) -> dict:
        return asdict(self)


def perturbed_scenes(cap: int, samples: int = 32, seed: int = 0) -> list[Scene]:
    """The robustness study's perturbed copies of cap `cap`'s scene, on its refined pre-grasp."""
    grasp = load_refined(refined_path(cap)).grasp
    return [build(cap_spec(cap), None, v, grasp) for v in PERTURBATIONS.sample(samples, seed)]


def velocity_controls(scene: Scene, velocity_deg: np.ndarray, timing: PolicyTiming) -> ControlSequence:
    """Open-loop controls: the (5, 3) group velocities in deg per tick over the stroke (stretched by
    `time_scale`, as the gist policy's and the environment's episode are), then the hold."""
    stroke = max(1, round(timing.stroke_s * timing.time_scale / timing.tick_s))
    hold = round(timing.hold_s / timing.tick_s)
    steps = np.zeros((stroke + hold, len(FINGERS), len(GROUPS)))
    steps[:stroke] = np.deg2rad(np.reshape(velocity_deg, (len(FINGERS), len(GROUPS))))
    no_gist = np.zeros((stroke + hold, len(FINGERS)), dtype=np.int64)  # 0: no gist motion
    model = scene.model
    return integrate_steps(steps, no_gist, scene.finger_groups, scene.pregrasp_ctrl,
                           model.actuator_ctrlrange, model.opt.timestep, timing)  # fmt: skip


def reached(result: RolloutResult | None, min_digits: int) -> bool:
    return (result is not None and abs(result.rotation_deg - TARGET_DEG) <= TOLERANCE_DEG
            and len(result.holding) >= min_digits)  # fmt: skip


def cma_baseline(
    cap: int, budget: int = 600, seed: int = 0, sigma_deg: float = 0.5, bound_deg: float = 3.0,
    samples: int = 32, progress: bool = False,
) -> BaselineResult:  # fmt: skip
    """CMA-ES on the 15 group velocities (start 0, step `sigma_deg`, within +-`bound_deg` per tick)."""
    clock = time.perf_counter()
    settings = RefineSettings()
    env = cap_environment(cap)
    scene, timing = env.scene, env.timing

    def score(result: RolloutResult | None) -> float:
        if result is None:
            return UNSTABLE_SCORE
        held = len(result.holding) >= settings.min_digits
        return abs(result.rotation_deg - TARGET_DEG) + (0.0 if held else settings.unheld_penalty_deg)

    options = {"bounds": [-bound_deg, bound_deg], "verbose": -9, "maxfevals": budget}
    strategy = SeededCMA(np.zeros(len(FINGERS) * len(GROUPS)), sigma_deg, options, seed)
    used, found, best = 0, None, (np.inf, None, None)
    with (
        Simulator(scene) as simulator,
        progress_bar(total=budget, desc=f"CMA-ES cap{cap}", shown=progress) as bar,
    ):
        while used < budget and found is None and not strategy.stop():
            candidates = strategy.ask()[: budget - used]
            results = simulator.run_each([velocity_controls(scene, x, timing) for x in candidates])
            scores = [score(r) for r in results]
            for k, (x, r, s) in enumerate(zip(candidates, results, scores, strict=True)):
                if s < best[0]:
                    best = (s, x, r)
                if found is None and reached(r, settings.min_digits):
                    found = (used + k + 1, x, r)
            used += len(candidates)
            bar.update(len(candidates))
            if len(candidates) == strategy.popsize:
                strategy.tell(candidates, scores)
        bar.close()
        answer = (found[1], found[2]) if found else (best[1], best[2])
        scenes = perturbed_scenes(cap, samples)
        perturbed = simulator.run_each([velocity_controls(s, answer[0], timing) for s in scenes], scenes)
    return BaselineResult(
        cap=cap, method="CMA-ES, no gist", budget=budget, to_reach=found[0] if found else None,
        rotation_deg=float("nan") if answer[1] is None else answer[1].rotation_deg,
        robust_within=sum(r is not None and abs(r.rotation_deg - TARGET_DEG) <= ROBUST_WINDOW_DEG
                          for r in perturbed),
        robust_samples=samples, wall_s=time.perf_counter() - clock, unit="rollouts",
    )  # fmt: skip


def gist_refiner_figures(cap: int, samples: int = 32) -> BaselineResult:
    """The committed refined record (first reached rollout in its history, its rotation) and its
    robustness study (seed 0)."""
    clock = time.perf_counter()
    refined = load_refined(refined_path(cap))
    record = refined.record
    return _refiner_result(cap, f"gist refiner ({record.get('objective', 'nominal')} objective)", refined,
                           samples, clock)  # fmt: skip


def gist_nominal_figures(cap: int, samples: int = 32, seed: int = 0) -> BaselineResult:
    """The gist refiner run now with the nominal objective from the default magnitudes, its
    search seeded by `seed`: the first reached rollout in its history, its answer's rotation and
    robustness study (that study's perturbations always seed 0, as every method's are)."""
    clock = time.perf_counter()
    refinement = refine_cap(cap, settings=RefineSettings(seed=seed))
    policy = refinement.policy()
    return _refiner_result(cap, "gist refiner (nominal objective)", policy, samples, clock)


def _refiner_result(
    cap: int, method: str, refined: RefinedPolicy, samples: int, clock: float
) -> BaselineResult:
    """A refined record's figures: rollouts to its first reached one (`first_reached_rollout`), its
    budget (per search: a search whose turn undetermined axes carried may spend it too), its
    rotation and its robustness study."""
    record = refined.record
    report = robustness(cap, refined, recorded_trial(record).executed, samples=samples,
                        window_deg=ROBUST_WINDOW_DEG)  # fmt: skip
    budget = (1 + len(record.get("axis_passes", []))) * int(record["budget"])
    return BaselineResult(
        cap=cap, method=method, budget=budget, to_reach=first_reached_rollout(record),
        rotation_deg=float(record["rotation_deg"]), robust_within=sum(report.within),
        robust_samples=samples, wall_s=time.perf_counter() - clock, unit="rollouts",
    )  # fmt: skip


def markdown(results: list[BaselineResult]) -> str:
    """The page: what is counted, then per cap and method the effort to 90 +- 5, the answer's
    rotation and its robustness."""
    lines = [
        "# Baselines: the gist refiner beside CMA-ES and PPO without the gist",
        "",
        'Written by `scripts/baseline_rl.py` (see [environment.md](environment.md)). "to reach": rollouts',
        "(the refiner: its history, every perturbed copy counted, and a search whose turn undetermined",
        "axes carried counts whole, its budget too; CMA-ES) or environment steps (PPO: training",
        "episodes) until",
        'the first rollout ends within 90 +- 5 deg held by two digits. "robust": perturbed scenes of the',
        "robustness study (seed 0) that the answer (the refined record, CMA-ES's first reached or best",
        'candidate, PPO\'s final deterministic policy) turns within 90 +- 10 deg. "wall": this machine.',
        "",
        "| cap | method | to reach 90 +- 5 | budget | rotation of the answer | robust (90 +- 10) | wall |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in results:
        reach = f"{r.to_reach} {r.unit}" if r.to_reach is not None else f"not reached in {r.budget}"
        lines.append(
            f"| {r.cap} | {r.method} | {reach} | {r.budget} {r.unit} | {r.rotation_deg:+.1f} deg | "
            f"{r.robust_within}/{r.robust_samples} | {r.wall_s:.0f} s |"
        )
    return "\n".join(lines)
