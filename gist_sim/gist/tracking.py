"""Noise floor and dead-zone tracking: what of a glove channel's change is motion (robust preset).

The floor h of a channel is its still jitter width times a scale: the count step of a quantised
channel (one reported step), or on a continuous channel the larger of that and the range of
its stiller windows (`noise_floor`). The dead-zone ("play") operator y_i = clamp(y_(i-1),
x_i - h, x_i + h) then moves only when the raw value leaves [y - h, y + h], and only by the
excess (`play_operator`): a toggle between two levels within 2h moves it at most once, a
motion of amplitude A by A - h. See `gist_sim.gist.robust` for how the labelling uses both.
Both passes are vectorised over channels and blocked over frames, so a whole glove is fast.
"""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import as_strided

#: Quantiles of a channel's changes are taken over at most this many frames (`nonzero_quantile`).
QUANTILE_SAMPLE = 1 << 16
#: Nodes per chunk of the element-wise stages: a chunk's temporaries stay in cache.
CHUNK = 1 << 13


def sample_step(m: int) -> int:
    """Stride of the evenly spaced sample of at most `QUANTILE_SAMPLE` of m entries."""
    return -(-m // QUANTILE_SAMPLE) or 1


def nonzero_quantile(magnitudes: np.ndarray, q: float) -> np.ndarray:
    """(R, M) magnitudes -> (R,) the q quantile of each row's non-zero entries (0 if none).

    Rows longer than `QUANTILE_SAMPLE` use that many evenly spaced entries: a quantile of a
    glove's changes needs no more, and long recordings stay fast.
    """
    sample = np.ascontiguousarray(magnitudes[:, :: sample_step(magnitudes.shape[1])])
    out = np.zeros(sample.shape[0])
    for row, m in enumerate(sample):
        moved = m[m > 0]
        if moved.size:
            out[row] = np.quantile(moved, q)
    return out


def window_ranges(x: np.ndarray, w: int) -> np.ndarray:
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


def noise_floor(
    values: np.ndarray,
    scale: float,
    window: int,
    step_quantile: float,
    band_quantile: float,
    continuous_share: float,
) -> np.ndarray:
    """(N, C) values -> (C,) floors: `scale` x the count step (the `step_quantile` quantile of the
    non-zero changes), or on a continuous channel (one that changes on at least
    `continuous_share` of its frames) x max(count step, still band: the `band_quantile`
    quantile of the ranges of `window`-frame windows); 0 if constant.

    A quantised channel holds its value between reported steps, so its still windows have a
    range of 0 or one step and the count step alone is its jitter; the still band would only
    add the motion of a recording that seldom rests. The count step's changes and the share
    are taken only at the frames `nonzero_quantile` samples.
    """
    x = np.asarray(values, dtype=np.float64)
    k = sample_step(x.shape[0] - 1)
    changes = np.abs(x[1::k] - x[:-1:k]).T
    step = nonzero_quantile(changes, step_quantile)
    w = int(window)
    continuous = np.count_nonzero(changes, axis=1) >= continuous_share * changes.shape[1]
    if x.shape[0] // w == 0 or not continuous.any():
        return scale * step
    band = np.quantile(window_ranges(x[:, continuous], w), band_quantile, axis=0)
    floor = step.copy()
    floor[continuous] = np.maximum(step[continuous], band)
    return scale * floor


def block_length(n: int) -> int:
    """Block length of the blocked sequential passes: about sqrt(n), balancing both loops."""
    return max(16, int(np.sqrt(n)))


def clamp(y: np.ndarray, x: np.ndarray, floor: np.ndarray) -> np.ndarray:
    """One step of the dead-zone tracking: y clamped to [x - floor, x + floor]."""
    return np.minimum(np.maximum(y, x - floor), x + floor)


def play(x: np.ndarray, floor: np.ndarray, y: np.ndarray, out: np.ndarray, steps: bool = False) -> None:
    """Dead-zone tracking of (N, C) values x from the entry y (C,) (the value before frame 0),
    written into out (N, C), which may have any strides: the tracked values, or with `steps`
    their changes y_i - y_(i-1).

    Blocked: the composition of clamps is a clamp, so each block's map is found in one pass
    vectorised over blocks, the blocks' entry values by a short sequential pass over blocks,
    and the outputs by a second pass from those entry values; the frames after the last full
    block run sequentially.
    """
    n, c = x.shape
    b = block_length(n)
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
        tracked = clamp(y, x[i], floor)
        out[i] = tracked - y if steps else tracked
        y = tracked


def play_operator(values: np.ndarray, floor: np.ndarray, initial: np.ndarray | None = None) -> np.ndarray:
    """Dead-zone tracking of (N, C) values with per-channel floors (C,): y_i = clamp(y_(i-1), x_i -+ h),
    from y_(-1) = `initial` (C,) (default: x_0, so that y_0 = x_0). Blocked (`play`).
    """
    x = np.asarray(values, dtype=np.float64)
    y = x[0].copy() if initial is None else clamp(initial, x[0], floor)
    out = np.empty(x.shape)
    play(x, floor, y, out)
    return out
