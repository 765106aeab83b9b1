"""The control gists of a certification: the mirrored gist (each kinetic motion replaced by its
opposite: the tightening twist), the all-idle gist, and the gist with one digit held."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from gist_sim.errors import GistSimError
from gist_sim.gist import IDLE, ActionGist, FingerGist, runs
from gist_sim.policy import (
    MOTION_DIRECTIONS,
)


def _opposites() -> dict[int, int]:
    """Each meta motion's opposite: the one whose (flexion, v3, v4) direction is negated."""
    by_direction = {direction: motion for motion, direction in MOTION_DIRECTIONS.items()}
    return {m: by_direction[tuple(-x for x in d)] for m, d in MOTION_DIRECTIONS.items()}


#: 1 <-> 7, 2 <-> 8, 3 <-> 5, 4 <-> 6, 9 -> 9 (derived from `MOTION_DIRECTIONS`).
OPPOSITE_MOTIONS: dict[int, int] = _opposites()


def mirrored_motion(motion: int) -> int:
    """The meta motion opposite `motion` (idle stays idle)."""
    if motion not in OPPOSITE_MOTIONS:
        raise GistSimError(f"meta motion {motion!r} is not one of 1-9")
    return OPPOSITE_MOTIONS[motion]


def mirrored_gist(gist: ActionGist) -> ActionGist:
    """`gist` with every kinetic label replaced by its opposite: the same timing, the reverse twist.

    The segments keep their frames, so `axes_determined` (which axes moved; negation moves the
    same ones) and the noise floors stay; `margins` and `confidence` were evidence for the
    demonstrated labels, not for their opposites, and are dropped. The consensus record is
    dropped too (no trial demonstrated the mirror).
    """
    table = np.zeros(IDLE + 1, dtype=np.int64)
    for motion, opposite in OPPOSITE_MOTIONS.items():
        table[motion] = opposite
    fingers = {
        name: dataclasses.replace(f, labels=table[f.labels], margins=None, confidence=None)
        for name, f in gist.fingers.items()
    }
    return dataclasses.replace(gist, fingers=fingers, consensus=None)


def _idle_finger(finger: FingerGist) -> FingerGist:
    """`finger` idle throughout, with the extras the robust extractor gives a finger that never
    moves (no axis determined, NaN confidence) where `finger` has them."""
    labels = np.full_like(finger.labels, IDLE)
    unmoved = tuple((False, False) for _ in runs(labels))
    return FingerGist(
        labels,
        axes_determined=None if finger.axes_determined is None else unmoved,
        confidence=None if finger.confidence is None else math.nan,
        noise_floor=finger.noise_floor,
    )


def idle_gist(gist: ActionGist) -> ActionGist:
    """Every finger idle for the gist's frames, at its rate and with its parameters."""
    fingers = {name: _idle_finger(f) for name, f in gist.fingers.items()}
    return dataclasses.replace(gist, fingers=fingers, consensus=None)


def held_gist(gist: ActionGist, digit: str) -> ActionGist:
    """`gist` with `digit` idle throughout (held at its pre-grasp targets), the others unchanged."""
    if digit not in gist.fingers:
        raise GistSimError(f"unknown digit {digit!r}: choose one of {', '.join(gist.fingers)}")
    fingers = {name: _idle_finger(f) if name == digit else f for name, f in gist.fingers.items()}
    return dataclasses.replace(gist, fingers=fingers, consensus=None)
