"""What carries a turn: the share of the rotation lost when part of a policy is held, and the
check that no undetermined axis (a joint direction the demonstration did not give) carries it.

The refiner runs the check on its best candidate and, when such axes carry the turn, searches
again with their travel held (`refine`); certification applies the same rule to every policy
(`gist_sim.certify`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from gist_sim.gist import ActionGist
from gist_sim.glove import FINGERS
from gist_sim.policy import (
    DEFAULT_TIMING,
    GROUPS,
    PolicyTiming,
    StepMagnitudes,
    scene_controls,
    unoriented_axes,
)
from gist_sim.scene import Scene
from gist_sim.sim import rotations

#: A digit (or an axis) carries the rotation when holding it loses at least this fraction of it
#: (90 -> 45 deg or less). Measured when it was chosen, on the records of that time (nominal
#: objective; today's ablations are in each record), the losses fall in two groups with a gap
#: between: holding the first finger leaves 36% (cap 3, +32.4 of +90.3 deg) or turns the
#: cap backwards (caps 1, 2, 4: -2.8, -4.8, -9.6 deg); holding any other digit loses at most 11%
#: (cap 2's thumb: +77.2 of +86.0) or turns the cap further (cap 3's middle finger: +198.5).
CARRY_FRACTION = 0.5
#: How `axis_ablation` names a set of axes held together ("thumb v3 + ring v3").
JOINED = " + "


def carrying_digits(
    rotation_deg: float,
    held: Mapping[str, float],
    carry_fraction: float = CARRY_FRACTION,
    names: tuple[str, ...] = FINGERS,
) -> tuple[str, ...]:
    """Of `names` (digits, or axes of `axis_ablation`), those whose holding leaves at most
    (1 - `carry_fraction`) of a positive `rotation_deg`."""
    if not rotation_deg > 0:
        return ()
    return tuple(d for d in names if not held[d] > (1.0 - carry_fraction) * rotation_deg)


def carrying_axes(
    rotation_deg: float, axis_ablation: Mapping[str, float], carry_fraction: float = CARRY_FRACTION
) -> tuple[str, ...]:
    """The entries of `axis_ablation` that carry `rotation_deg`: the axes that do alone, else the
    joint entry when only all of them together do."""
    carrying = carrying_digits(rotation_deg, axis_ablation, carry_fraction, names=tuple(axis_ablation))
    alone = tuple(axis for axis in carrying if JOINED not in axis)
    return alone or carrying


def axis_pairs(names: Iterable[str]) -> tuple[tuple[str, str], ...]:
    """The (digit, axis) pairs of `axis_ablation` entries: ["ring v3", "first v3 + thumb v3"] ->
    (("ring", "v3"), ("first", "v3"), ("thumb", "v3"))."""
    parts = (part.split(" ") for name in names for part in name.split(JOINED))
    return tuple((digit, axis) for digit, axis in parts)


def axis_pass_note(axis_pass: Mapping) -> str:
    """One line on a search whose turn undetermined axes carried (`RefineResult.axis_passes`)."""
    return (
        f"{' and '.join(axis_pass['carrying_axes'])} carried the turn of a search "
        f"({axis_pass['rotation_deg']:+.1f} deg, {axis_pass['rollouts']} rollouts): searched again "
        "with that travel held"
    )


def undetermined_axes(gist: ActionGist, magnitudes: StepMagnitudes) -> tuple[tuple[str, str], ...]:
    """(digit, axis) pairs that the policy moves but the demonstration did not orient.

    An axis (v3 or v4) is undetermined on a digit when none of the digit's kinetic segments
    determined it (`gist_sim.policy.unoriented_axes`: the robust preset's net displacement stayed
    below one noise floor there), so its direction is the tie rule's, not the human's; it counts
    when its group travels (a non-zero magnitude).
    """
    return tuple(
        (digit, axis) for digit, axis in unoriented_axes(gist)
        if magnitudes.quanta[FINGERS.index(digit), GROUPS.index(axis)] > 0
    )  # fmt: skip


def axis_ablation(
    scene: Scene,
    gist: ActionGist,
    magnitudes: StepMagnitudes,
    timing: PolicyTiming = DEFAULT_TIMING,
    nthread: int | None = None,
) -> dict[str, float]:
    """The rotation (deg) of the policy with undetermined axes (`undetermined_axes`) held, their
    travel set to zero: each alone ("ring v3") and, where there are several, all of them together
    ("thumb v3 + ring v3"), so that axes which carry the turn only jointly are caught. One batch
    of rollouts; none without such axes."""
    pairs = undetermined_axes(gist, magnitudes)
    held_sets = [[pair] for pair in pairs] + ([list(pairs)] if len(pairs) > 1 else [])
    controls = [scene_controls(scene, gist, magnitudes.without(held), timing) for held in held_sets]
    names = [JOINED.join(f"{digit} {axis}" for digit, axis in held) for held in held_sets]
    return dict(zip(names, rotations(scene, controls, nthread=nthread), strict=True))  # unstable: NaN
