"""Directions in quanta space and the gain along them.

Along a good direction of the magnitudes (a pattern of per-group ratios) the cap rotation
grows with a common gain from about 0 at zero steps. The screen's per-group effects give
informed directions; a `Line` keeps what was seen along one direction and proposes the gain
that should hit the target next.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from gist_sim.refine.objective import Evaluation, RefineSettings, aimed_rotation_deg


def group_effects(x: np.ndarray, rotation: float, without: Sequence[Evaluation]) -> np.ndarray:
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
class Line:
    """A direction in quanta space and the (gain, rotation, held) seen along it (origin included)."""

    direction: np.ndarray  # unit sum
    points: list[tuple[float, float, bool]]

    @classmethod
    def through(cls, x: np.ndarray, rotation: float, held: bool) -> Line:
        """The line from the origin through lattice point `x`, which turned the cap `rotation`
        deg and kept it `held` or not."""
        gain = float(np.sum(x))
        return cls(x / gain, [(0.0, 0.0, True), (gain, rotation, held)])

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
        proposal (half-way to it); no step goes beyond x2 or below x0.5 of the best gain. A line
        whose only held point is the origin has nothing to offer. A point whose rotation is not
        finite (an unstable rollout among its copies: the robust objective's median is NaN)
        counts as lost.
        """
        held = sorted((g, r) for g, r, h in self.points if h and np.isfinite(r))
        if len(held) < 2:
            return None
        lost = [g for g, r, h in self.points if not (h and np.isfinite(r)) and g >= best_gain]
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


def at_gain(x: np.ndarray, gain: float | None) -> np.ndarray:
    """`x` scaled to sum `gain` (unchanged when there is no gain to match or `x` is all zero)."""
    total = float(np.sum(x))
    return x if gain is None or total <= 0 else x * (gain / total)


def line_of(
    e: Evaluation,
    lines: dict[int, Line],
    ranked: Sequence[Evaluation],
    quanta_of: Callable[[Evaluation], np.ndarray],
    settings: RefineSettings,
) -> Line:
    """The line of `lines` that holds `e`'s point, or a new one through it (entered in `lines`
    under `e.index`) with the points of the `ranked` evaluations that lie on it."""
    x = quanta_of(e)
    line = next((line for line in lines.values() if line.holds(x)), None)
    if line is None:
        line = lines.setdefault(e.index, Line.through(x, aimed_rotation_deg(e.outcome, settings), e.held))
        line.points += [
            (float(np.sum(quanta_of(o))), aimed_rotation_deg(o.outcome, settings), o.held)
            for o in ranked
            if o.index != e.index and line.holds(quanta_of(o))
        ]
    return line


def line_proposals(
    ranked: Sequence[Evaluation],
    lines: dict[int, Line],
    quanta_of: Callable[[Evaluation], np.ndarray],
    settings: RefineSettings,
) -> tuple[list[np.ndarray], float | None]:
    """Gain-corrected copies of the best distinct directions that turned the cap the right way.

    Returns the proposals and the gain predicted for the best direction (None if there is none).
    """
    proposals: list[np.ndarray] = []
    used: list[Line] = []
    best_gain = None
    for e in ranked:
        if len(proposals) >= settings.line_candidates:
            break
        x = quanta_of(e)
        rotation = aimed_rotation_deg(e.outcome, settings)
        if np.sum(x) <= 0 or not rotation > 0 or any(line.holds(x) for line in used):
            continue
        line = line_of(e, lines, ranked, quanta_of, settings)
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


def centre_proposals(
    hit: Evaluation,
    ranked: Sequence[Evaluation],
    lines: dict[int, Line],
    quanta_of: Callable[[Evaluation], np.ndarray],
    settings: RefineSettings,
) -> list[np.ndarray]:
    """The one step the centre stage takes from `hit`: on the hit's own line (from `lines`, or
    one through it with the points of `ranked` on it), none when that line has nothing to
    offer. `lines` is not changed."""
    own = {hit.index: line_of(hit, dict(lines), ranked, quanta_of, settings)}
    proposals, _ = line_proposals([hit], own, quanta_of, replace(settings, line_candidates=1))
    return proposals
