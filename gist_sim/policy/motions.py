"""Meta motions per control tick: the convention tables (glove-space direction of each motion, the
Shadow joint sign of each group), the executed stroke of a gist and its tick-by-tick motions."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np

from gist_sim.errors import GistSimError
from gist_sim.gist import ActionGist, FingerGist
from gist_sim.glove import FINGERS
from gist_sim.policy.timing import DEFAULT_TIMING, MAX_TICKS, PolicyTiming

GROUPS: tuple[str, ...] = ("flexion", "v3", "v4")

#: Glove-space direction of (flexion, v3, v4) for each meta motion (paper Fig. 3).
#: Open (1-4) = values falling, close (5-8) = rising; quadrants 1/5 (+,+), 2/6 (-,+),
#: 3/7 (-,-), 4/8 (+,-) in (v3, v4); idle (9) holds every group.
MOTION_DIRECTIONS: dict[int, tuple[int, int, int]] = {
    1: (-1, +1, +1), 2: (-1, -1, +1), 3: (-1, -1, -1), 4: (-1, +1, -1),
    5: (+1, +1, +1), 6: (+1, -1, +1), 7: (+1, -1, -1), 8: (+1, +1, -1),
    9: (0, 0, 0),
}  # fmt: skip

#: Sign linking a glove-space change of (flexion, v3, v4) to the Shadow joint targets.
#:
#: Glove space is the extractor's: values normalised "closing increases the value"; for the
#: CyberGlove that is the raw count stream, where every flexion count rises with flexion but
#: the abduction sensors (10, 14, 18) *fall* as the spread between neighbours grows and the
#: thumb-abduction sensor (3) falls as the thumb abducts (Shadow's calibration,
#: `sr_cyberglove_config/calibrations/cyberglove.cal`: e.g. G_MiddleIndexAb raw 0.47 -> 0 deg,
#: 0.39 -> 50 deg). Shadow's generic mapping (`mappings/GloveToHandMappings_generic`) acts on
#: the *calibrated* degrees, so each sign here is (sign in Shadow's matrix) x (sign of the
#: sensor's calibration gain):
#:   thumb:  THJ1 = +ThumbIJ, THJ2 = +ThumbMPJ (gain +) -> +1; THJ5 = +ThumbRotate (gain +)
#:           -> v3 +1; THJ4 = +ThumbAb (gain -) -> v4 -1.
#:   first:  FFJ0 = +(IndexPIJ + IndexDIJ), FFJ3 = +IndexMPJ -> +1, +1;
#:           FFJ4 = -MiddleIndexAb (gain -) -> v3 +1.
#:   middle: MFJ4 = -RingMiddleAb (gain -) -> v3 +1.
#:   ring:   RFJ4 is 0 in the matrix and set by Shadow's abduction post-processing with the
#:           convention opposite to FF/MF: +RFJ4 = +PinkieRingAb (gain -) -> v3 -1.
#:   little: v3 = -little_ring counts, LFJ4 = -PinkieRingAb -> v3 -1.
#: The hand's kinematic conventions (assets/shadow_hand/README.md) agree: a rising v3 brings
#: every finger toward the little finger (+FFJ4, +MFJ4, -RFJ4, -LFJ4 move it there), a rising
#: thumb v4 brings the thumb back toward the index (THJ4 falls). `tests/test_policy.py`
#: checks both derivations. The refiner never changes these signs.
JOINT_SIGNS: dict[str, tuple[int, int, int]] = {
    "thumb": (+1, +1, -1),
    "first": (+1, +1, +1),
    "middle": (+1, +1, +1),
    "ring": (+1, -1, +1),
    "little": (+1, -1, +1),
}

IDLE_MOTION = 9
#: Frames by which a tick's start may fall short of a frame and still read it (float rounding).
FRAME_TOLERANCE = 1e-6


def tick_motions(labels: Mapping[str, np.ndarray], rate_hz: float, timing: PolicyTiming) -> np.ndarray:
    """(ntick, 5) meta motion per tick and digit: the gist label at the tick's start time.

    The gist covers `n_frames / rate_hz * time_scale` seconds of simulated time; `hold_s`
    of idle ticks follow it.
    """
    n_frames = len(next(iter(labels.values())))
    duration = n_frames / rate_hz * timing.time_scale
    n_ticks = max(1, round(duration / timing.tick_s))
    if n_ticks > MAX_TICKS:
        raise GistSimError(
            f"{duration:g} s of gist at {timing.tick_s:g} s per tick is {n_ticks} ticks; at most "
            f"{MAX_TICKS} are supported (cut the gist or use longer ticks)"
        )
    starts = np.arange(n_ticks) * timing.tick_s
    # a start on a frame reads that frame, whatever the rounding of the rate (99.99999999999991 Hz)
    frames = np.floor(starts / timing.time_scale * rate_hz + FRAME_TOLERANCE).astype(np.int64)
    frames = np.minimum(frames, n_frames - 1)
    motions = np.stack([np.asarray(labels[f])[frames] for f in FINGERS], axis=1)
    hold = np.full((int(round(timing.hold_s / timing.tick_s)), len(FINGERS)), IDLE_MOTION)
    return np.concatenate([motions, hold]).astype(np.int64)


def stroke_gist(gist: ActionGist, timing: PolicyTiming = DEFAULT_TIMING) -> ActionGist:
    """The gist the policy executes: per digit its kinetic labels in order (idle dropped), stretched
    over `timing.stroke_s` at the gist's rate; a digit that never moves stays idle.

    What a demonstration's timing adds to its gist (pauses, finger onsets, stroke lengths and
    count) is left out, so every demonstration of one gist executes (nearly) the same controls.
    The fingers carry labels only: the robust preset's per-segment extras (`axes_determined`,
    `margins`, `confidence`) stay with the demonstration's gist, where the callers read them.
    """
    n = max(1, round(timing.stroke_s * gist.rate_hz))
    fingers = {}
    for name, finger in gist.fingers.items():
        kinetic = finger.labels[finger.labels != IDLE_MOTION]
        labels = kinetic[np.arange(n) * kinetic.size // n] if kinetic.size else np.full(n, IDLE_MOTION)
        fingers[name] = FingerGist(labels.astype(np.int64))
    return dataclasses.replace(gist, fingers=fingers)


def kinetic_ticks(motions: np.ndarray) -> np.ndarray:
    """(5,) ticks at which each digit executes a kinetic motion (1-8): what its travel is spread over."""
    return np.count_nonzero(np.asarray(motions) != IDLE_MOTION, axis=0)


def executed_motions(gist: ActionGist, timing: PolicyTiming = DEFAULT_TIMING) -> np.ndarray:
    """(ntick, 5) meta motions the policy executes for `gist`: its stroke (`stroke_gist`), then the hold."""
    stroke = stroke_gist(gist, timing)
    return tick_motions({f: stroke.fingers[f].labels for f in FINGERS}, stroke.rate_hz, timing)
