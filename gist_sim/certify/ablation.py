"""Ablation: the refined policy re-run with each digit held (its gist idle), one batch. (The
undetermined axes held, `axis_ablation`, live with the refiner, which runs them too:
`gist_sim.refine.carrying`.)"""

from __future__ import annotations

from gist_sim.certify.controls import held_gist
from gist_sim.gist import ActionGist
from gist_sim.glove import FINGERS
from gist_sim.policy import (
    DEFAULT_TIMING,
    ControlSequence,
    PolicyTiming,
    StepMagnitudes,
    scene_controls,
)
from gist_sim.scene import Scene
from gist_sim.sim import rotations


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
    A rollout that goes unstable gives NaN (it once ended the whole certification).
    """
    turned = rotations(scene, ablation_controls(scene, gist, magnitudes, timing), nthread=nthread)
    return dict(zip(FINGERS, turned, strict=True))  # an unstable one NaN: it counts as carrying
