"""Robust per-finger action gists: a documented departure from the paper's extractor (Sec. 3-4).

The paper's labelling (`gist_sim.gist`) treats every change of a glove value as motion. Real
gloves change on a still finger (the DB-KS CyberGlove by one reported step, a raw 8-bit
CyberGlove by toggling between two adjacent counts), so the paper's idle test fails on most
rest frames and moving fingers get spurious segments. This module keeps the paper's node
convention and evidence (Eq. 1-2) and replaces the rest:

1. **Per-channel noise floor** h (`gist_sim.gist.tracking`; `noise_floor="auto"`, or a number
   in the recording's units used for every channel): `floor_scale` times the still jitter width w:
   * the *count step*: the `step_quantile` quantile of the non-zero frame-to-frame changes
     (on a quantised glove the smallest common change: one count, or one reported step);
   * on a *continuous* channel (one that changes on at least `continuous_share` of its
     frames: Manus 53-69%; quantised gloves hold their value, DB-KS <= 23%, the
     demonstrator <= 8%) the larger of that and the *still band*: the `band_quantile`
     quantile of the value ranges of consecutive windows of `floor_window` frames (the
     jitter of the stiller half of the windows). A quantised channel's still windows span 0
     or one step, so there the band could only add the motion of a recording that seldom
     rests (the 282-frame DB-KS trial).
2. **Dead-zone tracking** (the "play" hysteresis operator, `tracking.play_operator`): y_i =
   min(max(y_(i-1), x_i - h), x_i + h), from the mid-range of the first `floor_window` frames
   (so a recording that starts on one side of a toggle does not start with a step). The tracked
   value moves only when the raw value leaves [y - h, y + h], and then only by the excess: a
   jitter of width <= 2h moves it at most once, by its excess, and then never; a real motion of
   amplitude A moves it by A - h with its sign. With h = 0.6 w a toggle between two adjacent
   levels is absorbed and a stroke loses only 0.6 of a step. Unlike re-latching hysteresis (y =
   x after a departure > h) it cannot oscillate on a jitter. The open/close sign, the quadrant
   and the idle test all use the differences u of y, so flicker enters none of them. Clamps
   compose into clamps, so the operator runs blocked (`play_operator`).
3. **Evidence** per node (node i = frame i, u_i = y_i - y_(i-1), frame 0 takes node 1's
   label): Eq. 1 on u divided by each channel's typical tracked step (`motion_scale`: the
   median non-zero |u|, at least w; one threshold then fits counts, radians and degrees),
   the idle intensity `idle_weight` on nodes where all four u are 0, and Eq. 2's Gaussian
   spread of all nine (cut at `truncate` sigma). A stretch is idle unless the finger moves
   more than about `idle_weight` typical steps per frame (summed over v1..v4).
4. **Chain MRF**: the unary cost of label j at node i is 1 - P_i^j / max_k P_i^k (0 for the
   best-supported label, 1 for a label without evidence; 1 for all where there is none), a
   Potts penalty `switch_penalty` per label change, and the exact MAP by Viterbi
   (`gist_sim.gist.potts`). A cost of 1 is one frame of full evidence, so the penalty is in frames
   of evidence: a segment must out-evidence its surroundings by twice the penalty to exist.
5. **Quadrant and undetermined axes**: the MAP decides the segments and their open/close
   direction; a kinetic segment's quadrant is then decided by the net tracked displacement
   of v3 and v4 over the segment. An axis that moved net by at least one floor is
   determined and gives its sign; otherwise `axes_determined` says so and the label takes
   the smallest motion compatible with the determined signs (the paper's tie rule for nodes
   on an axis), so a policy need not move a joint group the human did not move. (Eq. 1
   sees v3 only on nodes where v1 or v2 also changes; a glove that updates its channels at
   different frames seldom puts an abduction step on such a node, and the paper's quadrant
   then falls to the tie rule even where the axis clearly moved.) Equal neighbours merge.
6. **Confidence**: a segment's margin is (E_own - E_rival) / E_own, E the evidence summed
   over the segment, the own the best label of the segment's direction (idle, or any quadrant
   of its open / close) and the rival the best label that differs in idle or direction (open /
   close); a finger's confidence is the margin of its longest kinetic segment
   (`finger_confidence`; of the part kept when a gist is cut to a window, e.g. the twist),
   NaN if it never moves. The quadrant is left out of the margin: its doubt is what
   `axes_determined` reports (until 2026-12-17 the own was the label's quadrant, chosen after
   the MAP from the net displacement, which gave a synthetic stream 21 margins below -1 where
   the direction was clear, and no shipped demonstration a different twist confidence); with it
   among the rivals, correct twist segments had a median margin of
   0 (a quadrant neighbour as strong as the label), wrong ones 0.32. Without it, the twist
   segments of fingers that move in truth have margins of 0.29 / 0.46 / 0.56 (10 / 50 / 75%
   quantiles, 184 finger-trials of the flicker and variant sets, seeds 2024 and 7); of 62
   still finger-trials, 60 have no kinetic segment in the twist (confidence NaN).

Calibration on the real recordings (`scripts/robust_figures.py` prints every number): DB-KS
CyberGlove values (rad) lie on per-sensor lattices of q = 0.014-0.018 rad (thumb abduction
0.005) and change by at least 4 q (0.058-0.073 rad, 3.3-4.2 deg; the derived abductions by
0.0045 rad), so the count step is 4 q. Still stretches: on the annotated trial's final rest
a mapped channel of first/middle/ring changes 0-2.6 times/s, each time by one step; on the
calibration session's still stretches (1 s windows within one step on every channel, 38-47%
of the windows) 0-0.2 times/s. The auto floor there is 0.6 steps (first v2 0.035 rad, v3
0.0027 rad, v4 0.039 rad): one step, or a toggle between two levels, is no motion; two steps
in one direction are. Manus Metagloves values (deg) lie on no lattice (1e-4 deg resolution)
and wander 0.05-0.4 deg within 16 frames when the hand pauses; the auto floor there comes
from the still band, the median range of 16-frame windows: 0.3-3.4 deg on the fist-opening
recording (first/middle/ring), whose pauses wander 0.1-0.5 deg (with the 0.25 quantile,
0.04-0.3 deg, they read as strokes: 30 open/close runs of the first finger for 16 strokes;
with 32-frame windows the floors grow to 1-12 deg, too coarse for a twist). The still band
assumes that at least half of the windows are still; for a continuous recording that moves
throughout, give `noise_floor`.

Defaults (`RobustParams`): sigma 5 and eps 0.05 as the paper; floor_scale 0.6, idle_weight
0.1 and switch_penalty 2 frames of evidence (0.02 s at 100 Hz, 0.032 s at 62.5 Hz) were
chosen by a sweep on the shipped demonstrations with and without added flicker
(`scripts/robust_figures.py --grid`): higher idle weights or penalties drop the short
strokes of the demonstrator's slow glove, lower ones let still-finger steps through.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from gist_sim import validate
from gist_sim.gist.evidence import (
    N_LABELS,
    cost_blocks,
    evidence_into,
    motion_scale,
    spread_blocks,
    spread_buffer,
)
from gist_sim.gist.paper import MAX_EPS, TRUNCATE_SIGMAS, check_magnitudes, check_sigma
from gist_sim.gist.potts import map_labels
from gist_sim.gist.robust_segments import RobustFingerResult, RobustSegment, finger_result
from gist_sim.gist.tracking import block_length, clamp, noise_floor, play
from gist_sim.glove import FINGERS, MAX_FRAMES, ChannelMap, GloveRecording
from gist_sim.validate import InputError

__all__ = [
    "DEFAULT_PARAMS",
    "RobustFingerResult",
    "RobustParams",
    "RobustSegment",
    "check_params",
    "estimate_noise_floor",
    "robust_extract",
    "robust_finger_labels",
    "robust_labels",
]


class RobustParams(NamedTuple):
    """Every parameter of the robust labelling, with its default (see the module docstring).

    `noise_floor` is "auto" (`floor_scale` x the jitter width estimated with `floor_window`,
    `step_quantile` and `band_quantile`) or the floor h in the recording's units for every
    channel (0: no tracking); `idle_weight` is the idle intensity of a still node, in typical
    steps (`motion_scale`); `switch_penalty` is in frames of full evidence; `truncate` cuts
    the Gaussian at that many sigma.
    """

    sigma: float = 5.0
    eps: float = 0.05
    noise_floor: float | str = "auto"
    floor_scale: float = 0.6
    idle_weight: float = 0.1
    switch_penalty: float = 2.0
    truncate: float = 4.0
    floor_window: int = 16
    step_quantile: float = 0.1
    band_quantile: float = 0.5
    continuous_share: float = 1 / 3


DEFAULT_PARAMS = RobustParams()
#: Largest idle weight (typical steps per frame; the default 0.1): beyond any glove's motion, and
#: far below where the float32 evidence overflows (3.4e38 made the costs NaN and the MAP hang).
MAX_IDLE_WEIGHT = 1e6


def estimate_noise_floor(values: np.ndarray, params: RobustParams = DEFAULT_PARAMS) -> np.ndarray:
    """(N, C) values -> (C,) noise floors with the parameters' floor settings (`tracking.noise_floor`)."""
    return noise_floor(
        values, params.floor_scale, params.floor_window, params.step_quantile, params.band_quantile,
        params.continuous_share,
    )  # fmt: skip


def check_params(params: RobustParams) -> RobustParams:
    """The parameters as floats and an int window, or an InputError (a ValueError) naming the bad
    one: the paper's limits on sigma and eps, `truncate` <= TRUNCATE_SIGMAS (beyond it the
    Gaussian is below float precision), quantiles in [0, 1], `switch_penalty` <= MAX_FRAMES (a
    penalty above the frame count already forbids every switch; larger ones overflow the float32
    costs)."""
    floor = params.noise_floor
    if isinstance(floor, str) and floor != "auto":
        raise InputError(f"noise_floor must be 'auto' or a number >= 0, got {floor!r:.60}")
    return RobustParams(
        sigma=check_sigma(params.sigma),
        eps=validate.number(params.eps, "eps", 0.0, MAX_EPS, lo_open=True),
        noise_floor=floor if floor == "auto" else validate.number(floor, "noise_floor", 0.0),
        floor_scale=validate.number(params.floor_scale, "floor_scale", 0.0, lo_open=True),
        idle_weight=validate.number(params.idle_weight, "idle_weight", 0.0, MAX_IDLE_WEIGHT, lo_open=True),
        switch_penalty=validate.number(params.switch_penalty, "switch_penalty", 0.0, MAX_FRAMES),
        truncate=validate.number(params.truncate, "truncate", 0.0, TRUNCATE_SIGMAS, lo_open=True),
        floor_window=validate.whole(params.floor_window, "floor_window", 1, MAX_FRAMES),
        step_quantile=validate.number(params.step_quantile, "step_quantile", 0.0, 1.0),
        band_quantile=validate.number(params.band_quantile, "band_quantile", 0.0, 1.0),
        continuous_share=validate.number(params.continuous_share, "continuous_share", 0.0, 1.0),
    )


def _check_shape(shape: tuple[int, ...]) -> None:
    """Raise ValueError unless the fingers' values have shape (F, N >= 1, 4)."""
    if len(shape) != 3 or shape[2] != 4 or shape[1] < 1:
        raise ValueError(f"values must have shape (F, N >= 1, 4), got {shape}")


def _labels(columns: np.ndarray, params: RobustParams) -> list[RobustFingerResult]:
    """Robust labels of F fingers from their (N, 4F) values, finger-major (v1..v4 of finger 0, ...).

    All fingers go through each stage together (tracking, evidence, Viterbi), which is what
    makes the whole glove fast.
    """
    check_magnitudes(columns)
    n, f = columns.shape[0], columns.shape[1] // 4
    if params.noise_floor == "auto":
        floors = estimate_noise_floor(columns, params)
    else:
        floors = np.full(f * 4, float(params.noise_floor))
    head = columns[: int(params.floor_window)]
    initial = (head.min(axis=0) + head.max(axis=0)) / 2
    steps = np.empty((n, f * 4))
    play(columns, floors, clamp(initial, columns[0], floors), steps, steps=True)
    diffs = steps[1:].reshape(n - 1, f, 4)  # node-major tracked differences
    floors = floors.reshape(f, 4)
    scales = motion_scale(diffs.transpose(1, 2, 0), floors / params.floor_scale)
    flat, intensities = spread_buffer(f * N_LABELS, n - 1, params.sigma, params.truncate)
    by_channel = np.empty((f, 4, n - 1))
    intensities = intensities.reshape(f, N_LABELS, n - 1)
    evidence_into(diffs, scales, params.eps, params.idle_weight, intensities, by_channel)
    evidence = spread_blocks(flat, n - 1, params.sigma, params.truncate).reshape(f, N_LABELS, n - 1)
    b = block_length(f * (n - 1))
    nodes = map_labels(cost_blocks(evidence, b), f, params.switch_penalty)[:, : n - 1] + 1
    return [finger_result(nodes[i], by_channel[i], evidence[i], floors[i]) for i in range(f)]


def robust_labels(values: np.ndarray, params: RobustParams = DEFAULT_PARAMS) -> list[RobustFingerResult]:
    """Robust labels of several fingers at once: (F, N, 4) v1..v4 source values -> F results."""
    params = check_params(params)
    x = np.asarray(values, dtype=np.float64)
    _check_shape(x.shape)
    return _labels(x.transpose(1, 0, 2).reshape(x.shape[1], -1), params)


def robust_finger_labels(values: np.ndarray, params: RobustParams = DEFAULT_PARAMS) -> RobustFingerResult:
    """Robust labels of one finger's (N, 4) v1..v4 source values; one label in 1..9 per frame."""
    return robust_labels(np.asarray(values)[None], params)[0]


def robust_extract(
    recording: GloveRecording, params: RobustParams = DEFAULT_PARAMS, channel_map: ChannelMap | None = None
) -> dict[str, RobustFingerResult]:
    """The robust labelling of every finger of a recording (through its own map by default).

    The fingers' signed channels (`GloveRecording.fingers_values`) are gathered in one pass.
    """
    columns = recording.fingers_values(FINGERS, channel_map)
    params = check_params(params)
    _check_shape((len(FINGERS), columns.shape[0], 4))
    return dict(zip(FINGERS, _labels(columns, params), strict=True))
