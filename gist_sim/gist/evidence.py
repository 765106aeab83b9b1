"""Evidence of the robust labelling: Eq. 1 on tracked differences, Eq. 2 spread, unary costs.

Items 3 and 4 of the design in `gist_sim.gist.robust`: per node the paper's kinetic intensities
of the dead-zone-tracked differences in typical steps (`motion_scale`), the idle intensity
`idle_weight` on nodes where nothing moved, the Gaussian spread of all nine (`spread`, cut at
`truncate` sigma, in float32), and the chain MRF's unary costs 1 - P^j / max_k P^k
(`unary_costs`, and `cost_blocks` laid out step-major for `gist_sim.gist.potts.map_labels`).
"""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import as_strided

from gist_sim.gist.paper import IDLE, gaussian, kinetic_intensities
from gist_sim.gist.tracking import CHUNK, nonzero_quantile, sample_step

#: Labels per node: the 8 kinetic motions and idle.
N_LABELS = IDLE
#: Output block of the Gaussian spreading (`spread_blocks`).
SPREAD_BLOCK = 32
#: Viterbi blocks whose costs are computed and transposed together (`cost_blocks`).
COST_GROUP = 32


def spread_buffer(channels: int, m: int, sigma: float, truncate: float) -> tuple[np.ndarray, np.ndarray]:
    """The zero-padded float32 input of `spread_blocks` for (channels, m) intensities and the (channels, m)
    view of it that the intensities go into."""
    radius = max(1, int(np.ceil(truncate * sigma)))
    width = -(-m // SPREAD_BLOCK) * SPREAD_BLOCK + 2 * radius
    flat = np.empty((channels, width), dtype=np.float32)
    flat[:, :radius] = 0
    flat[:, radius + m :] = 0
    return flat, flat[:, radius : radius + m]


def spread_blocks(flat: np.ndarray, m: int, sigma: float, truncate: float) -> np.ndarray:
    """Eq. 2 of the intensities in a `spread_buffer`: (channels, m) float32.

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
    kernel[np.abs(offsets) > radius] = 0  # the window reaches past R for a block's outer nodes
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
    """Eq. 2 with the Gaussian cut at `truncate` sigma, in float32: (C, M) -> (C, M) (`spread_blocks`).

    Cutting at 4 sigma drops a relative 3e-4 of the kernel, immaterial for costs; float32
    halves the work.
    """
    flat, data = spread_buffer(intensities.shape[0], intensities.shape[1], sigma, truncate)
    data[...] = intensities
    return spread_blocks(flat, intensities.shape[1], sigma, truncate)


def motion_scale(diffs: np.ndarray, width: np.ndarray) -> np.ndarray:
    """(..., 4, M) tracked differences -> (..., 4) typical step: the median non-zero |u|, at
    least the jitter width `width` (..., 4) (so a lone jitter excess stays small); 1 if neither."""
    rows = int(np.prod(diffs.shape[:-1]))
    sample = diffs[..., :: sample_step(diffs.shape[-1])].reshape(rows, -1)
    median = nonzero_quantile(np.abs(sample), 0.5)
    scale = np.maximum(median, np.asarray(width, dtype=np.float64).reshape(rows))
    return np.where(scale > 0, scale, 1.0).reshape(diffs.shape[:-1])


def evidence_into(
    diffs: np.ndarray,
    scale: np.ndarray,
    eps: float,
    idle_weight: float,
    out: np.ndarray,
    channels: np.ndarray | None,
) -> None:
    """Eq. 1 intensities of F fingers into out (F, 9, M) float32 from (M, F, 4) tracked differences
    and (F, 4) typical steps, a chunk of nodes at a time (all fingers side by side); `channels`
    (F, 4, M), if given, receives the differences channel-major."""
    m, f, _ = diffs.shape
    divisor = np.asarray(scale, dtype=np.float64).T[:, :, None]
    idle = np.float32(idle_weight)
    for start in range(0, m, CHUNK):
        stop = min(m, start + CHUNK)
        u = np.empty((4, f, stop - start))
        u[...] = diffs[start:stop].transpose(2, 1, 0)  # channel-major copy, fast to reduce over
        if channels is not None:
            channels[:, :, start:stop] = u.transpose(1, 0, 2)
        kinetic = kinetic_intensities((u / divisor).reshape(4, -1), eps).reshape(8, f, -1)
        out[:, :-1, start:stop] = kinetic.transpose(1, 0, 2)
        np.multiply(~u.any(axis=0), idle, out=out[:, -1, start:stop])  # Eq. 3's I^9, deadband 0


def finger_evidence(
    tracked_diffs: np.ndarray, scale: np.ndarray, eps: float, idle_weight: float
) -> np.ndarray:
    """Eq. 1 intensities of the 8 kinetic motions and idle: (4, M) tracked differences -> (9, M) float32.

    Magnitudes are in typical steps (`motion_scale`), so `idle_weight` means the same on any glove.
    """
    out = np.empty((1, N_LABELS, tracked_diffs.shape[1]), dtype=np.float32)
    evidence_into(np.asarray(tracked_diffs).T[:, None], np.asarray(scale)[None], eps, idle_weight, out, None)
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


def cost_blocks(evidence: np.ndarray, b: int) -> np.ndarray:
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
