"""Ablation: the refined policy re-run with each digit held (its gist idle), one batch; and with
each undetermined axis held (`axis_ablation`), another."""

from __future__ import annotations

from gist_sim.certify.controls import held_gist
from gist_sim.gist import IDLE, ActionGist
from gist_sim.glove import FINGERS
from gist_sim.policy import (
    DEFAULT_TIMING,
    GROUPS,
    ControlSequence,
    PolicyTiming,
    StepMagnitudes,
    scene_controls,
)
from gist_sim.scene import Scene
from gist_sim.sim import rollout

#: The glove axes whose direction a robust segment determines or not (`axes_determined`), as the
#: policy's joint groups.
AXES = ("v3", "v4")


def ablation_controls(
    scene: Scene, gist: ActionGist, magnitudes: StepMagnitudes, timing: PolicyTiming = DEFAULT_TIMING
) -> list[ControlSequence]:
    """The controls of `gist` with each digit held in turn, in `FINGERS` order (the ablation's rollouts)."""
    return [scene_controls(scene, held_gist(gist, digit), magnitudes, timing) for digit in FINGERS]


def ablation(
    scene: Scene,
    gist: ActionGist,
    magnitudes: StepMagnitudes,
    timing: PolicyTiming = DEFAULT_TIMING,
    nthread: int | None = None,
) -> dict[str, float]:
    """Per digit, the rotation (deg) of the refined policy with that digit held: one batch of rollouts.

    `scene` is built with the refined pre-grasp; `magnitudes` and `timing` are the refined ones.
    """
    results = rollout(scene, ablation_controls(scene, gist, magnitudes, timing), nthread=nthread)
    return {digit: r.rotation_deg for digit, r in zip(FINGERS, results, strict=True)}


def undetermined_axes(gist: ActionGist, magnitudes: StepMagnitudes) -> tuple[tuple[str, str], ...]:
    """(digit, axis) pairs that the policy moves but the demonstration did not orient.

    An axis (v3 or v4) is undetermined on a digit when none of the digit's kinetic segments
    determined it (`FingerGist.axes_determined`: the robust preset's net displacement stayed
    below one noise floor there), so its direction is the tie rule's, not the human's; it counts
    when its group travels (a non-zero magnitude). A gist without `axes_determined` (the paper
    preset, a consensus gist) names none: nothing says which axes it oriented.
    """
    pairs = []
    for row, digit in enumerate(FINGERS):
        finger = gist.fingers[digit]
        if finger.axes_determined is None:
            continue
        kinetic = [axes for segment, axes in zip(finger.segments, finger.axes_determined, strict=True)
                   if segment.motion != IDLE]  # fmt: skip
        for k, axis in enumerate(AXES):
            moved = magnitudes.quanta[row, GROUPS.index(axis)] > 0
            if kinetic and moved and not any(axes[k] for axes in kinetic):
                pairs.append((digit, axis))
    return tuple(pairs)


def axis_ablation(
    scene: Scene,
    gist: ActionGist,
    magnitudes: StepMagnitudes,
    timing: PolicyTiming = DEFAULT_TIMING,
    nthread: int | None = None,
) -> dict[str, float]:
    """The rotation (deg) of the refined policy with undetermined axes (`undetermined_axes`) held,
    their travel set to zero: each alone ("ring v3") and, where there are several, all of them
    together ("thumb v3 + ring v3"), so that axes which carry the turn only jointly are caught.
    One batch of rollouts; none without such axes."""
    pairs = undetermined_axes(gist, magnitudes)
    held_sets = [[pair] for pair in pairs] + ([list(pairs)] if len(pairs) > 1 else [])
    controls = []
    for held in held_sets:
        quanta = magnitudes.quanta.copy()
        for digit, axis in held:
            quanta[FINGERS.index(digit), GROUPS.index(axis)] = 0
        controls.append(scene_controls(scene, gist, StepMagnitudes(quanta, magnitudes.quantum_deg), timing))
    results = rollout(scene, controls, nthread=nthread) if controls else []
    names = [" + ".join(f"{digit} {axis}" for digit, axis in held) for held in held_sets]
    return {name: r.rotation_deg for name, r in zip(names, results, strict=True)}
