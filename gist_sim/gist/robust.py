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
6. **Confidence**: a segment's margin is (E_label - E_rival) / E_label, E the evidence summed
   over the segment and the rival the best label that differs in idle or direction (open /
   close); a finger's confidence is the margin of its longest kinetic segment
   (`finger_confidence`; of the part kept when a gist is cut to a window, e.g. the twist),
   NaN if it never moves. The quadrant is left out of the rivals: its doubt is what
   `axes_determined` reports, and with it in, correct twist segments had a median margin of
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

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.lib.stride_tricks import as_strided

from gist_sim import validate
from gist_sim.gist.paper import IDLE, MAX_EPS, TRUNCATE_SIGMAS, check_sigma, gaussian, kinetic_intensities
from gist_sim.gist.potts import map_labels
from gist_sim.gist.tracking import (
    CHUNK,
    block_length,
    clamp,
    noise_floor,
    nonzero_quantile,
    play,
    sample_step,
)
from gist_sim.glove import FINGERS, MAX_FRAMES, ChannelMap, GloveRecording
from gist_sim.validate import InputError

N_LABELS = IDLE
#: Quadrant signs (v3, v4) of the kinetic motions 1-4 (5-8 repeat them): +1 means >= 0, -1 <= 0.
QUADRANT_SIGNS: tuple[tuple[int, int], ...] = ((1, 1), (-1, 1), (-1, -1), (1, -1))
#: Output block of the Gaussian spreading (`_spread`).
SPREAD_BLOCK = 32
#: Viterbi blocks whose costs are computed and transposed together (`_cost_blocks`).
COST_GROUP = 32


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


class RobustSegment(NamedTuple):
    """A maximal run of one motion over frames [start, end), with what it determines.

    `axes_determined` is (v3, v4): whether the tracked value of that axis moved net by at
    least one floor in the segment (always (False, False) for idle); `margin` is the
    segment's evidence margin over the runner-up (see the module docstring).
    """

    motion: int
    start: int
    end: int
    axes_determined: tuple[bool, bool]
    margin: float


class RobustFingerResult(NamedTuple):
    """One finger's robust labels (N,) in 1..9, its segments, confidence and noise floors (4,)."""

    labels: np.ndarray
    segments: tuple[RobustSegment, ...]
    confidence: float
    noise_floor: np.ndarray


def estimate_noise_floor(values: np.ndarray, params: RobustParams = DEFAULT_PARAMS) -> np.ndarray:
    """(N, C) values -> (C,) noise floors with the parameters' floor settings (`tracking.noise_floor`)."""
    return noise_floor(
        values, params.floor_scale, params.floor_window, params.step_quantile, params.band_quantile,
        params.continuous_share,
    )  # fmt: skip


# --------------------------------------------------------------------------------------------
# Evidence and unary costs


def _spread_buffer(channels: int, m: int, sigma: float, truncate: float) -> tuple[np.ndarray, np.ndarray]:
    """The zero-padded float32 input of `_spread` for (channels, m) intensities and the (channels, m)
    view of it that the intensities go into."""
    radius = max(1, int(np.ceil(truncate * sigma)))
    width = -(-m // SPREAD_BLOCK) * SPREAD_BLOCK + 2 * radius
    flat = np.empty((channels, width), dtype=np.float32)
    flat[:, :radius] = 0
    flat[:, radius + m :] = 0
    return flat, flat[:, radius : radius + m]


def _spread(flat: np.ndarray, m: int, sigma: float, truncate: float) -> np.ndarray:
    """Eq. 2 of the intensities in a `_spread_buffer`: (channels, m) float32.

    Each output block of b nodes is the product of its (b + 2R)-node input window with a fixed
    (b + 2R, b) Gaussian matrix. Taking every p-th block (p b >= b + 2R), the windows are rows
    of a strided view of the input that BLAS reads as it is, so p products do it all.
    """
    channels, width = flat.shape
    b = SPREAD_BLOCK
    radius = max(1, int(np.ceil(truncate * sigma)))
    nb = (width - 2 * radius) // b
    offsets = np.arange(b + 2 * radius)[:, None] - radius - np.arange(b)[None, :]
    kernel = gaussian(offsets.astype(np.float64), sigma).astype(np.float32)
    out = np.empty((channels, nb, b), dtype=np.float32)
    p = -(-(b + 2 * radius) // b)
    if nb < 2 * p:  # no single-row products: numpy sends those to BLAS's gemv, which rounds otherwise
        p = 1  # overlapping windows, which numpy copies for BLAS
    row, col = flat.strides
    for phase in range(p):
        windows = as_strided(
            flat[:, phase * b :],
            shape=(channels, len(range(phase, nb, p)), b + 2 * radius),
            strides=(row, p * b * col, col),
            writeable=False,
        )
        np.matmul(windows, kernel, out=out[:, phase::p])
    return out.reshape(channels, nb * b)[:, :m]


def spread(intensities: np.ndarray, sigma: float, truncate: float) -> np.ndarray:
    """Eq. 2 with the Gaussian cut at `truncate` sigma, in float32: (C, M) -> (C, M) (`_spread`).

    Cutting at 4 sigma drops a relative 3e-4 of the kernel, immaterial for costs; float32
    halves the work.
    """
    flat, data = _spread_buffer(intensities.shape[0], intensities.shape[1], sigma, truncate)
    data[...] = intensities
    return _spread(flat, intensities.shape[1], sigma, truncate)


def motion_scale(diffs: np.ndarray, width: np.ndarray) -> np.ndarray:
    """(..., 4, M) tracked differences -> (..., 4) typical step: the median non-zero |u|, at
    least the jitter width `width` (..., 4) (so a lone jitter excess stays small); 1 if neither."""
    rows = int(np.prod(diffs.shape[:-1]))
    sample = diffs[..., :: sample_step(diffs.shape[-1])].reshape(rows, -1)
    median = nonzero_quantile(np.abs(sample), 0.5)
    scale = np.maximum(median, np.asarray(width, dtype=np.float64).reshape(rows))
    return np.where(scale > 0, scale, 1.0).reshape(diffs.shape[:-1])


def _evidence(
    diffs: np.ndarray, scale: np.ndarray, params: RobustParams, out: np.ndarray, channels: np.ndarray | None
) -> None:
    """Eq. 1 intensities of F fingers into out (F, 9, M) float32 from (M, F, 4) tracked differences
    and (F, 4) typical steps, a chunk of nodes at a time (all fingers side by side); `channels`
    (F, 4, M), if given, receives the differences channel-major."""
    m, f, _ = diffs.shape
    divisor = np.asarray(scale, dtype=np.float64).T[:, :, None]
    idle = np.float32(params.idle_weight)
    for start in range(0, m, CHUNK):
        stop = min(m, start + CHUNK)
        u = np.empty((4, f, stop - start))
        u[...] = diffs[start:stop].transpose(2, 1, 0)  # channel-major copy, fast to reduce over
        if channels is not None:
            channels[:, :, start:stop] = u.transpose(1, 0, 2)
        kinetic = kinetic_intensities((u / divisor).reshape(4, -1), params.eps).reshape(8, f, -1)
        out[:, :-1, start:stop] = kinetic.transpose(1, 0, 2)
        np.multiply(~u.any(axis=0), idle, out=out[:, -1, start:stop])  # Eq. 3's I^9, deadband 0


def finger_evidence(tracked_diffs: np.ndarray, scale: np.ndarray, params: RobustParams) -> np.ndarray:
    """Eq. 1 intensities of the 8 kinetic motions and idle: (4, M) tracked differences -> (9, M) float32.

    Magnitudes are in typical steps (`motion_scale`), so `idle_weight` means the same on any glove.
    """
    out = np.empty((1, N_LABELS, tracked_diffs.shape[1]), dtype=np.float32)
    _evidence(np.asarray(tracked_diffs).T[:, None], np.asarray(scale)[None], params, out, None)
    return out[0]


def _costs(evidence: np.ndarray, out: np.ndarray) -> np.ndarray:
    """(..., 9, M) spread evidence -> costs 1 - P^j / max_k P^k into out (..., 9, M)."""
    best = evidence.max(axis=-2, keepdims=True)
    inverse = np.divide(1.0, best, out=np.zeros_like(best), where=best > 0)
    return np.subtract(1.0, np.multiply(evidence, inverse, out=out), out=out)


def unary_costs(evidence: np.ndarray) -> np.ndarray:
    """(..., 9, M) spread evidence -> (..., M, 9) costs 1 - P^j / max_k P^k.

    Where there is no evidence every label costs 1: equal costs, no preference.
    """
    return np.swapaxes(_costs(evidence, np.empty_like(evidence)), -1, -2)


def _cost_blocks(evidence: np.ndarray, b: int) -> np.ndarray:
    """Step-major unary costs (b, 9, F * nb) of (F, 9, M) spread evidence for `_map_labels`:
    node block * b + t of finger f at [t, :, f * nb + block], nb = M // b + 1, padding nodes of
    zero cost. Computed on `COST_GROUP` blocks at a time, each transposed while in cache."""
    f, k, m = evidence.shape
    nb = m // b + 1
    blocks = np.empty((b, k, f * nb), dtype=evidence.dtype)
    for finger in range(f):
        for g0 in range(0, nb, COST_GROUP):
            g1 = min(nb, g0 + COST_GROUP)
            start, stop = g0 * b, min(m, g1 * b)
            chunk = np.zeros((k, g1 - g0, b), dtype=evidence.dtype)
            _costs(evidence[finger, :, start:stop], chunk.reshape(k, -1)[:, : stop - start])
            blocks[:, :, finger * nb + g0 : finger * nb + g1] = chunk.transpose(2, 0, 1)
    return blocks


# --------------------------------------------------------------------------------------------
# Segments, axes and confidence


def _canonical(motion: int, determined: tuple[bool, bool], signs: tuple[int, int] | None = None) -> int:
    """The smallest kinetic motion of `motion`'s direction whose quadrant has, on each determined
    axis, the given sign (default: the sign of `motion`'s own quadrant)."""
    base = (motion - 1) // 4 * 4
    wanted = QUADRANT_SIGNS[(motion - 1) % 4] if signs is None else signs
    for q, candidate in enumerate(QUADRANT_SIGNS):
        if all(not d or c == w for d, c, w in zip(determined, candidate, wanted, strict=True)):
            return base + q + 1
    return motion


def _rivals(motion: int) -> np.ndarray:
    """Mask (9,) of the labels that differ from `motion` in idle or direction (open / close)."""
    if motion == IDLE:
        return np.arange(N_LABELS) != IDLE - 1
    closing = motion > 4
    return np.array([j == IDLE or (4 < j < IDLE) != closing for j in range(1, N_LABELS + 1)])


def finger_confidence(motions: Sequence[int], lengths: Sequence[int], margins: Sequence[float]) -> float:
    """The margin of the longest kinetic segment (the first of equals), NaN if every one is idle."""
    kinetic_lengths = np.where(np.asarray(motions) != IDLE, np.asarray(lengths), -1)
    if kinetic_lengths.size == 0 or kinetic_lengths.max() < 0:
        return float("nan")
    return float(np.asarray(margins)[np.argmax(kinetic_lengths)])


_FLAGS = ((False, False), (False, True), (True, False), (True, True))  # index 2 * v3 + v4
_SIGNS = ((-1, -1), (-1, 1), (1, -1), (1, 1))  # index 2 * (v3 net >= 0) + (v4 net >= 0)
#: [motion, flags, signs] -> the segment's motion: its direction, the net signs on determined
#: axes, the tie rule on the others (row 0 unused).
_SEGMENT_MOTION = np.array(
    [[[0] * 4] * 4]
    + [[[_canonical(m, f, g) if m != IDLE else IDLE for g in _SIGNS] for f in _FLAGS] for m in range(1, 10)]
)
#: [motion] -> the mask of its rivals (row 0 unused).
_RIVALS = np.array([[False] * N_LABELS] + [_rivals(m) for m in range(1, 10)])


def _node_segments(labels: np.ndarray, axes: np.ndarray, floor: np.ndarray) -> tuple[np.ndarray, ...]:
    """Runs of node labels (1-based): motions, starts, ends, the index 2 * v3 + v4 of the
    determined flags and the index 2 * (v3 >= 0) + (v4 >= 0) of the net displacement signs,
    from the (2, M) tracked differences of v3 and v4."""
    starts = np.flatnonzero(np.concatenate(([True], labels[1:] != labels[:-1])))
    ends = np.append(starts[1:], labels.size)
    motions = labels[starts]
    net = np.add.reduceat(axes, starts, axis=1)
    determined = (net != 0) & (np.abs(net) >= floor[2:, None]) & (motions != IDLE)
    positive = net >= 0
    return motions, starts, ends, 2 * determined[0] + determined[1], 2 * positive[0] + positive[1]


def finger_result(
    node_labels: np.ndarray, diffs: np.ndarray, evidence: np.ndarray, floor: np.ndarray
) -> RobustFingerResult:
    """Frame labels, segments, axes and margins of one finger from its MAP node labels (M,) in 1..9.

    `diffs` (4, M) are the tracked differences, `evidence` (9, M) the spread evidence. Each
    kinetic segment's quadrant follows its net displacement (module docstring, item 5).
    """
    if node_labels.size == 0:
        only = RobustSegment(IDLE, 0, 1, (False, False), 1.0)
        return RobustFingerResult(np.array([IDLE]), (only,), float("nan"), floor)
    nodes = node_labels
    axes = np.ascontiguousarray(diffs[2:])  # contiguous rows sum faster, in the same order
    while True:  # merging equal neighbours can determine an axis: relabel until stable
        motions, starts, ends, flags, signs = _node_segments(nodes, axes, floor)
        relabelled = _SEGMENT_MOTION[motions, flags, signs]
        if np.array_equal(relabelled, motions):
            break
        nodes = np.repeat(relabelled, ends - starts)
    totals = np.empty((N_LABELS, starts.size))
    for row, total in zip(evidence, totals, strict=True):  # row by row: faster, the same sums
        np.add.reduceat(row, starts, dtype=np.float64, out=total)
    columns = np.arange(motions.size)
    own = totals[motions - 1, columns]
    rival = np.where(_RIVALS[motions].T, totals, -np.inf).max(axis=0)
    margins = np.where(own > 0, (own - rival) / np.where(own > 0, own, 1.0), 0.0)
    first_frames = np.where(starts == 0, 0, starts + 1)
    confidence = finger_confidence(motions, ends + 1 - first_frames, margins)
    frame_starts, frame_ends = first_frames.tolist(), (ends + 1).tolist()
    determined = map(_FLAGS.__getitem__, flags.tolist())
    rows = zip(motions.tolist(), frame_starts, frame_ends, determined, margins.tolist(), strict=True)
    segments = tuple(map(RobustSegment._make, rows))
    labels = np.concatenate((nodes[:1], nodes)).astype(np.int64, copy=False)
    return RobustFingerResult(labels, segments, confidence, floor)


# --------------------------------------------------------------------------------------------
# Entry points


def check_params(params: RobustParams) -> RobustParams:
    """The parameters as floats and an int window, or an InputError (a ValueError) naming the bad
    one: the paper's limits on sigma and eps, `truncate` <= TRUNCATE_SIGMAS (beyond it the
    Gaussian is below float precision), quantiles in [0, 1]."""
    floor = params.noise_floor
    if isinstance(floor, str) and floor != "auto":
        raise InputError(f"noise_floor must be 'auto' or a number >= 0, got {floor!r:.60}")
    return RobustParams(
        sigma=check_sigma(params.sigma),
        eps=validate.number(params.eps, "eps", 0.0, MAX_EPS, lo_open=True),
        noise_floor=floor if floor == "auto" else validate.number(floor, "noise_floor", 0.0),
        floor_scale=validate.number(params.floor_scale, "floor_scale", 0.0, lo_open=True),
        idle_weight=validate.number(params.idle_weight, "idle_weight", 0.0, lo_open=True),
        switch_penalty=validate.number(params.switch_penalty, "switch_penalty", 0.0),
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
    if not np.all(np.isfinite(columns)):
        raise ValueError("values contain NaN or inf")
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
    flat, intensities = _spread_buffer(f * N_LABELS, n - 1, params.sigma, params.truncate)
    by_channel = np.empty((f, 4, n - 1))
    _evidence(diffs, scales, params, intensities.reshape(f, N_LABELS, n - 1), by_channel)
    evidence = _spread(flat, n - 1, params.sigma, params.truncate).reshape(f, N_LABELS, n - 1)
    b = block_length(f * (n - 1))
    nodes = map_labels(_cost_blocks(evidence, b), f, params.switch_penalty)[:, : n - 1] + 1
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
