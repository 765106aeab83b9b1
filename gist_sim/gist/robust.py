"""Robust per-finger action gists: a documented departure from the paper's extractor (Sec. 3-4).

The paper's labelling (`gist_sim.gist`) treats every change of a glove value as motion. Real
gloves change on a still finger (the DB-KS CyberGlove by one reported step, a raw 8-bit
CyberGlove by toggling between two adjacent counts), so the paper's idle test fails on most
rest frames and moving fingers get spurious segments. This module keeps the paper's node
convention and evidence (Eq. 1-2) and replaces the rest:

1. **Per-channel noise floor** h (`noise_floor="auto"`, or a number in the recording's
   units used for every channel): `floor_scale` times the still jitter width w:
   * the *count step*: the `step_quantile` quantile of the non-zero frame-to-frame changes
     (on a quantised glove the smallest common change: one count, or one reported step);
   * on a *continuous* channel (one that changes on at least `continuous_share` of its
     frames: Manus 53-69%; quantised gloves hold their value, DB-KS <= 23%, the
     demonstrator <= 8%) the larger of that and the *still band*: the `band_quantile`
     quantile of the value ranges of consecutive windows of `floor_window` frames (the
     jitter of the stiller half of the windows). A quantised channel's still windows span 0
     or one step, so there the band could only add the motion of a recording that seldom
     rests (the 282-frame DB-KS trial).
2. **Dead-zone tracking** (the "play" hysteresis operator): y_i = min(max(y_(i-1), x_i - h),
   x_i + h), from the mid-range of the first `floor_window` frames (so a recording that
   starts on one side of a toggle does not start with a step). The tracked value moves only
   when the raw value leaves [y - h, y + h], and then only by the excess: a jitter of width
   <= 2h moves it at most once, by its excess, and then never; a real motion of amplitude A
   moves it by A - h with its sign. With h = 0.6 w a toggle between two adjacent levels is
   absorbed and a stroke loses only 0.6 of a step. Unlike re-latching hysteresis (y = x
   after a departure > h) it cannot oscillate on a jitter. The open/close sign, the quadrant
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
   (`potts_viterbi`). A cost of 1 is one frame of full evidence, so the penalty is in frames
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
   over the segment and the rival the best label that differs in idle, direction or a
   determined quadrant sign; a finger's confidence is the margin of its dominant kinetic
   segment (the one with the most evidence), NaN if it never moves.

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
from the still band, 0.05-0.49 deg. The still band assumes that at least a quarter of the
16-frame windows are still; for a recording that moves throughout, give `noise_floor`.

Defaults (`RobustParams`): sigma 5 and eps 0.05 as the paper; floor_scale 0.6, idle_weight
0.1 and switch_penalty 2 frames of evidence (0.02 s at 100 Hz, 0.032 s at 62.5 Hz) were
chosen by a sweep on the shipped demonstrations with and without added flicker
(`scripts/robust_figures.py --grid`): higher idle weights or penalties drop the short
strokes of the demonstrator's slow glove, lower ones let still-finger steps through.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.lib.stride_tricks import as_strided

from gist_sim import validate
from gist_sim.gist.paper import IDLE, MAX_EPS, TRUNCATE_SIGMAS, check_sigma, gaussian, kinetic_intensities
from gist_sim.glove import FINGERS, MAX_FRAMES, ChannelMap, GloveRecording
from gist_sim.validate import InputError

N_LABELS = IDLE
#: Quadrant signs (v3, v4) of the kinetic motions 1-4 (5-8 repeat them): +1 means >= 0, -1 <= 0.
QUADRANT_SIGNS: tuple[tuple[int, int], ...] = ((1, 1), (-1, 1), (-1, -1), (1, -1))
#: Quantiles of a channel's changes are taken over at most this many frames (`nonzero_quantile`).
QUANTILE_SAMPLE = 1 << 16
#: Nodes per chunk of the element-wise stages (evidence, costs): a chunk's temporaries stay in cache.
CHUNK = 1 << 13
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
    floor_window: int = 32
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


# --------------------------------------------------------------------------------------------
# Noise floor and dead-zone tracking


def _sample_step(m: int) -> int:
    """Stride of the evenly spaced sample of at most `QUANTILE_SAMPLE` of m entries."""
    return -(-m // QUANTILE_SAMPLE) or 1


def nonzero_quantile(magnitudes: np.ndarray, q: float) -> np.ndarray:
    """(R, M) magnitudes -> (R,) the q quantile of each row's non-zero entries (0 if none).

    Rows longer than `QUANTILE_SAMPLE` use that many evenly spaced entries: a quantile of a
    glove's changes needs no more, and long recordings stay fast.
    """
    sample = np.ascontiguousarray(magnitudes[:, :: _sample_step(magnitudes.shape[1])])
    out = np.zeros(sample.shape[0])
    for row, m in enumerate(sample):
        moved = m[m > 0]
        if moved.size:
            out[row] = np.quantile(moved, q)
    return out


def _window_ranges(x: np.ndarray, w: int) -> np.ndarray:
    """(N, C) values -> (N // w, C) value range of each window of w frames.

    A chunk of windows at a time, each window's rows folded in halves (max and min are exact
    in any order), so that every operation runs on long rows that stay in cache.
    """
    n_windows, c = x.shape[0] // w, x.shape[1]
    rows = np.ascontiguousarray(x[: n_windows * w]).reshape(n_windows, w * c)
    out = np.empty((n_windows, c))
    step = max(1, CHUNK // w)
    for start in range(0, n_windows, step):
        hi = lo = rows[start : start + step]
        height = w
        while height > 1:
            half = height // 2
            new_hi = np.maximum(hi[:, : half * c], hi[:, half * c : 2 * half * c])
            new_lo = np.minimum(lo[:, : half * c], lo[:, half * c : 2 * half * c])
            if height % 2:
                np.maximum(new_hi[:, :c], hi[:, 2 * half * c :], out=new_hi[:, :c])
                np.minimum(new_lo[:, :c], lo[:, 2 * half * c :], out=new_lo[:, :c])
            hi, lo, height = new_hi, new_lo, half
        np.subtract(hi, lo, out=out[start : start + step])
    return out


def estimate_noise_floor(values: np.ndarray, params: RobustParams = DEFAULT_PARAMS) -> np.ndarray:
    """(N, C) values -> (C,) floors: `floor_scale` x the count step, or on a continuous channel
    (one that changes on at least `continuous_share` of its frames) x max(count step, still
    band); 0 if constant.

    A quantised channel holds its value between reported steps, so its still windows have a
    range of 0 or one step and the count step alone is its jitter; the still band would only
    add the motion of a recording that seldom rests. The count step's changes and the share
    are taken only at the frames `nonzero_quantile` samples.
    """
    x = np.asarray(values, dtype=np.float64)
    k = _sample_step(x.shape[0] - 1)
    changes = np.abs(x[1::k] - x[:-1:k]).T
    step = nonzero_quantile(changes, params.step_quantile)
    w = int(params.floor_window)
    continuous = np.count_nonzero(changes, axis=1) >= params.continuous_share * changes.shape[1]
    if x.shape[0] // w == 0 or not continuous.any():
        return params.floor_scale * step
    band = np.quantile(_window_ranges(x[:, continuous], w), params.band_quantile, axis=0)
    floor = step.copy()
    floor[continuous] = np.maximum(step[continuous], band)
    return params.floor_scale * floor


def _block_length(n: int) -> int:
    """Block length of the blocked sequential passes: about sqrt(n), balancing both loops."""
    return max(16, int(np.sqrt(n)))


def _clamp(y: np.ndarray, x: np.ndarray, floor: np.ndarray) -> np.ndarray:
    """One step of the dead-zone tracking: y clamped to [x - floor, x + floor]."""
    return np.minimum(np.maximum(y, x - floor), x + floor)


def _play(x: np.ndarray, floor: np.ndarray, y: np.ndarray, out: np.ndarray, steps: bool = False) -> None:
    """Dead-zone tracking of (N, C) values x from the entry y (C,) (the value before frame 0),
    written into out (N, C), which may have any strides: the tracked values, or with `steps`
    their changes y_i - y_(i-1).

    Blocked: the composition of clamps is a clamp, so each block's map is found in one pass
    vectorised over blocks, the blocks' entry values by a short sequential pass over blocks,
    and the outputs by a second pass from those entry values; the frames after the last full
    block run sequentially.
    """
    n, c = x.shape
    b = _block_length(n)
    full = n // b
    if full:
        xb = as_strided(x, (full, b, c), (b * x.strides[0], *x.strides), writeable=False)
        ob = as_strided(out, (full, b, c), (b * out.strides[0], *out.strides))
        lo, hi = np.empty((full, c)), np.empty((full, c))
        maps = np.empty((2, full, c))  # each block's map: clamp to [maps[0], maps[1]]
        np.subtract(xb[:, 0], floor, out=maps[0])
        np.add(xb[:, 0], floor, out=maps[1])
        for t in range(1, b):
            np.subtract(xb[:, t], floor, out=lo)
            np.add(xb[:, t], floor, out=hi)
            np.minimum(np.maximum(maps, lo, out=maps), hi, out=maps)
        previous = np.empty((full, c))  # each block's entry value, then the value before frame t
        for k in range(full):
            previous[k] = y
            y = np.minimum(np.maximum(y, maps[0, k]), maps[1, k])
        for t in range(b):
            np.subtract(xb[:, t], floor, out=lo)
            np.add(xb[:, t], floor, out=hi)
            np.maximum(previous, lo, out=lo)
            if steps:
                np.subtract(np.minimum(lo, hi, out=hi), previous, out=ob[:, t])
                previous, hi = hi, previous
            else:
                previous = np.minimum(lo, hi, out=ob[:, t])
    for i in range(full * b, n):
        tracked = _clamp(y, x[i], floor)
        out[i] = tracked - y if steps else tracked
        y = tracked


def play_operator(values: np.ndarray, floor: np.ndarray, initial: np.ndarray | None = None) -> np.ndarray:
    """Dead-zone tracking of (N, C) values with per-channel floors (C,): y_i = clamp(y_(i-1), x_i -+ h),
    from y_(-1) = `initial` (C,) (default: x_0, so that y_0 = x_0). Blocked (`_play`).
    """
    x = np.asarray(values, dtype=np.float64)
    y = x[0].copy() if initial is None else _clamp(initial, x[0], floor)
    out = np.empty(x.shape)
    _play(x, floor, y, out)
    return out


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
    sample = diffs[..., :: _sample_step(diffs.shape[-1])].reshape(rows, -1)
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
# Exact MAP of the Potts chain


def _forward(costs: np.ndarray, state: np.ndarray, penalty: float, states: np.ndarray) -> np.ndarray:
    """Advance normalised Viterbi states (K, lanes) through costs (B, K, lanes), storing the
    state before every step in `states` (B, K, lanes); returns the state after the last."""
    b = costs.shape[0]
    states[0] = state
    raw = np.empty_like(state)
    for t in range(b):
        np.minimum(states[t], penalty, out=raw)
        raw += costs[t]
        np.subtract(raw, raw.min(axis=0), out=states[t + 1] if t + 1 < b else raw)
    return raw


def _best(states: np.ndarray, dtype: type = np.intp) -> np.ndarray:
    """The smallest label whose normalised state is 0 (the argmin): (..., K, lanes) -> (..., lanes)."""
    best = np.zeros(states.shape[:-2] + states.shape[-1:], dtype=dtype)
    for j in range(states.shape[-2] - 1, -1, -1):
        np.copyto(best, j, where=states[..., j, :] == 0)
    return best


def _word_type(k: int) -> type:
    """The unsigned type of the stay-bit words and labels of K labels: 16 bits while they fit
    (faster), else 64 bits (then several words per node)."""
    return np.uint16 if k <= 16 else np.uint64


def _back_pointers(states: np.ndarray, penalty: float) -> tuple[np.ndarray, np.ndarray]:
    """(B, K, lanes) states -> stay bits (B, W, lanes), bit j % w of word j // w (w bits per
    `_word_type` word) set where label j is within the penalty of the best (so that label j at
    that node comes from itself), and switch sources (B, lanes) (`_best`), in the word type;
    a few steps at a time, in cache."""
    b, k, lanes = states.shape
    word = _word_type(k)
    width = np.iinfo(word).bits
    words = np.zeros((b, -(-k // width), lanes), dtype=word)
    source = np.empty((b, lanes), dtype=word)
    rows = max(1, CHUNK * 32 // (k * lanes))
    flag = np.empty((rows, lanes), dtype=word)
    for start in range(0, b, rows):
        chunk = states[start : start + rows]
        flags = flag[: chunk.shape[0]]
        for j in range(k):
            np.less_equal(chunk[:, j], penalty, out=flags, casting="unsafe")
            words[start : start + rows, j // width] |= np.left_shift(flags, word(j % width), out=flags)
        source[start : start + rows] = _best(chunk, word)
    return words, source


def _map_labels(blocks: np.ndarray, s: int, penalty: float) -> np.ndarray:
    """The MAP labels (s, nb * b) of step-major costs (b, K, s * nb): s sequences cut into nb
    blocks of b nodes (lane sequence * nb + block), each ending in at least one padding node
    of zero cost."""
    b, k, lanes = blocks.shape
    nb = lanes // s
    states = np.empty_like(blocks)
    entry = np.zeros((k, lanes), dtype=blocks.dtype)
    exit_state = _forward(blocks, entry, penalty, states)
    later = np.flatnonzero(np.arange(lanes) % nb != 0)
    while True:
        wanted = np.zeros_like(entry)
        wanted[:, later] = exit_state[:, later - 1]
        todo = np.flatnonzero(np.any(wanted != entry, axis=0))
        if todo.size == 0:
            break
        active, state = todo, wanted[:, todo]
        for t in range(b):
            differs = np.any(state != states[t][:, active], axis=0)
            active, state = active[differs], state[:, differs]
            if active.size == 0:
                break
            states[t][:, active] = state
            raw = blocks[t][:, active] + np.minimum(state, penalty)
            state = raw - raw.min(axis=0)
        else:
            exit_state[:, active] = state
        entry[:, todo] = wanted[:, todo]
    last = _best(exit_state.reshape(k, s, nb)[:, :, -1])
    return _backtrack(*_back_pointers(states, penalty), last, k)


def potts_viterbi(costs: np.ndarray, penalty: float) -> np.ndarray:
    """argmin over l of sum_i costs[s, i, l_i] + penalty * #{i: l_i != l_(i-1)} for each sequence s.

    costs (S, N, K) -> labels (S, N), 0-based; exact, O(K N) per sequence. Ties: a label keeps
    itself rather than switch, and the smaller label wins. The recursion D_i(j) = c_i(j) +
    min(D_(i-1)(j), min D_(i-1) + penalty) runs normalised (min 0), in the costs' float type,
    in blocks: all blocks at once from a guessed entry state; then each block again from its
    predecessor's exit state until the new run meets the stored one bit for bit (from there
    on they are identical), repeated until no entry state changes, so the result is exactly
    that of the sequential recursion. The back-tracking is blocked the same way (`_backtrack`).
    """
    costs = np.asarray(costs)
    if costs.dtype not in (np.float32, np.float64):
        costs = costs.astype(np.float64)
    s, n, k = costs.shape
    if n == 0:
        return np.zeros((s, 0), dtype=np.int64)
    b = _block_length(s * n)
    nb = n // b + 1  # at least one padding frame (zero cost), so every sequence ends in a full block
    blocks = np.zeros((b, k, s, nb), dtype=costs.dtype)
    full = n // b
    by_block = blocks.transpose(2, 3, 0, 1)  # (s, nb, b, k) view
    by_block[:, :full] = costs[:, : full * b].reshape(s, full, b, k)
    by_block[:, full, : n - full * b] = costs[:, full * b :]
    return _map_labels(blocks.reshape(b, k, s * nb), s, penalty)[:, :n]


def _backtrack(stay: np.ndarray, source: np.ndarray, last: np.ndarray, k: int) -> np.ndarray:
    """Labels (s, nb * b) of K labels from the blocked forward pass: stay bits (b, W, lanes) and
    switch sources (b, lanes) (`_back_pointers`) and each sequence's last label (s,). A
    label at node i comes from itself if it stays, else from source[i].

    Blocked like the forward pass: each block's map from its last label to its predecessor's
    last label (all K at once), then the blocks' last labels from the end of each sequence,
    then the labels within every block.
    """
    b, words, lanes = stay.shape
    s = last.size
    nb = lanes // s
    columns = np.arange(lanes)
    word = stay.dtype.type
    width = np.iinfo(word).bits
    one, low, shift = word(1), word(width - 1), word(width.bit_length() - 1)

    def back(t: int, current: np.ndarray) -> np.ndarray:
        """The labels at node t - 1 of paths at labels `current` (..., lanes) at node t."""
        bits = stay[t, 0] if words == 1 else stay[t][(current >> shift).astype(np.intp), columns]
        return np.where((bits >> (current & low)) & one, current, source[t])

    current = np.repeat(np.arange(k, dtype=word)[:, None], lanes, axis=1)
    for t in range(b - 1, -1, -1):
        current = back(t, current)
    maps = current.astype(np.intp).reshape(k, s, nb)
    ends = np.empty((s, nb), dtype=word)
    label = last
    for block in range(nb - 1, -1, -1):
        ends[:, block] = label
        label = maps[label, np.arange(s), block]
    labels = np.empty((b, lanes), dtype=word)
    current = ends.reshape(lanes)
    for t in range(b - 1, -1, -1):
        labels[t] = current
        current = back(t, current)
    out = np.empty((s, nb * b), dtype=np.int64)
    out.reshape(s, nb, b)[...] = labels.reshape(b, s, nb).transpose(1, 2, 0)
    return out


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


def _rivals(motion: int, determined: tuple[bool, bool]) -> np.ndarray:
    """Mask (9,) of the labels that differ from `motion` in idle, direction or a determined sign."""
    if motion == IDLE:
        return np.arange(N_LABELS) != IDLE - 1
    own = _canonical(motion, determined)
    return np.array([j == IDLE or _canonical(j, determined) != own for j in range(1, N_LABELS + 1)])


_FLAGS = ((False, False), (False, True), (True, False), (True, True))  # index 2 * v3 + v4
_SIGNS = ((-1, -1), (-1, 1), (1, -1), (1, 1))  # index 2 * (v3 net >= 0) + (v4 net >= 0)
#: [motion, flags, signs] -> the segment's motion: its direction, the net signs on determined
#: axes, the tie rule on the others (row 0 unused).
_SEGMENT_MOTION = np.array(
    [[[0] * 4] * 4]
    + [[[_canonical(m, f, g) if m != IDLE else IDLE for g in _SIGNS] for f in _FLAGS] for m in range(1, 10)]
)
#: [motion, flags] -> the mask of its rivals (row 0 unused).
_RIVALS = np.array([[[False] * N_LABELS] * 4] + [[_rivals(m, f) for f in _FLAGS] for m in range(1, 10)])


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
    rival = np.where(_RIVALS[motions, flags].T, totals, -np.inf).max(axis=0)
    margins = np.where(own > 0, (own - rival) / np.where(own > 0, own, 1.0), 0.0)
    kinetic = np.flatnonzero(motions != IDLE)
    confidence = float(margins[kinetic[np.argmax(own[kinetic])]]) if kinetic.size else float("nan")
    frame_starts, frame_ends = np.where(starts == 0, 0, starts + 1).tolist(), (ends + 1).tolist()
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
    _play(columns, floors, _clamp(initial, columns[0], floors), steps, steps=True)
    diffs = steps[1:].reshape(n - 1, f, 4)  # node-major tracked differences
    floors = floors.reshape(f, 4)
    scales = motion_scale(diffs.transpose(1, 2, 0), floors / params.floor_scale)
    flat, intensities = _spread_buffer(f * N_LABELS, n - 1, params.sigma, params.truncate)
    by_channel = np.empty((f, 4, n - 1))
    _evidence(diffs, scales, params, intensities.reshape(f, N_LABELS, n - 1), by_channel)
    evidence = _spread(flat, n - 1, params.sigma, params.truncate).reshape(f, N_LABELS, n - 1)
    b = _block_length(f * (n - 1))
    nodes = _map_labels(_cost_blocks(evidence, b), f, params.switch_penalty)[:, : n - 1] + 1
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
