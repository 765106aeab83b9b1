"""The paper's per-finger action gist extractor (Sec. 3-4, Eq. 1-3, Fig. 3): the `paper` preset.

Conventions (issue 2, Sec. 3), for one finger with source values x (N frames, v1..v4):

* Node i is frame i for i >= 1 with v_i = x_i - x_{i-1}; frame 0 takes the label of frame 1.
* s = sign(v2), or sign(v1) where v2 == 0. s < 0 opens (motions 1-4), s > 0 closes (5-8),
  s == 0 is no kinetic motion. Quadrants have inclusive bounds, so a node on an axis counts
  for both neighbours: 1/5 v3 >= 0, v4 >= 0; 2/6 v3 <= 0, v4 >= 0; 3/7 v3 <= 0, v4 <= 0;
  4/8 v3 >= 0, v4 <= 0.
* Eq. 1: I_i^j = |v1| + |v2| + |v3| + |v4| + eps for every motion j whose condition holds.
* Eq. 2: P_i^j = sum_t I_t^j G(t, i, sigma) over all nodes (no wrap-around); the label is the
  smallest j with P_i^j >= (1 - 1e-6) max_j P_i^j (ties within relative 1e-6 go to smaller j).
  A finger with no kinetic node is idle throughout.
* Eq. 3: I_i^9 = 1 where all four |v| <= deadband. Node i is idle when the mean of I^9 over
  nodes [i - window//2, i - window//2 + window), clipped to the nodes 1..N-1, exceeds
  `threshold`; the mean divides by the number of nodes left after clipping (frame 0 is no
  node and never enters a window). Maximal idle runs shorter than sigma nodes are not idle.
  Idle overrides the kinetic label.

The production path (`extract_finger`) evaluates Eq. 2 with the Gaussian truncated at
`TRUNCATE_SIGMAS` sigma as banded block matrix products: O(N) per finger, and because every
term is non-negative its sums keep full relative precision, so it reproduces the direct
O(N^2) evaluation (`reference_finger`) on every node within 6 sigma of a kinetic node. Nodes
with no kinetic node within the truncation radius have no evidence (all P are 0); they take
the label of the nearest node that has evidence (the earlier one when both are equally far).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from gist_sim import validate
from gist_sim.glove import MAX_ABS_VALUE, MAX_FRAMES
from gist_sim.validate import InputError

IDLE = 9
KINETIC_MOTIONS = 8
#: Likelihoods within this relative distance of the maximum are ties (the smaller motion wins).
TIE_RTOL = 1e-6
#: The fast path truncates the Gaussian here; the tails beyond are below float precision
#: relative to any node within 6 sigma of a kinetic node.
TRUNCATE_SIGMAS = 12.0
#: Smallest block of the banded evaluation (small blocks make slow matrix products).
BLOCK_MIN = 256
#: Widest Gaussian accepted (frames): the banded evaluation builds a (24 sigma)^2 float64 kernel
#: block, 46 MB here; the paper uses 5.
MAX_SIGMA = 100.0
#: Narrowest Gaussian: below it the kernel is a delta to float precision (a neighbour weighs
#: exp(-5e5) = 0), so nothing is lost, and its 1/sigma normalisation cannot overflow.
MIN_SIGMA = 1e-3
#: Largest eps: Eq. 1 adds it to sums of |v| <= 4 x 2 MAX_ABS_VALUE, and beyond this it swamps them.
MAX_EPS = 1e9


class GistParams(NamedTuple):
    """The extraction parameters (paper defaults: sigma 5, eps 0.05, threshold 0.9, d_sw 20)."""

    sigma: float = 5.0
    eps: float = 0.05
    threshold: float = 0.9
    window: int = 20
    deadband: float = 0.0


# --------------------------------------------------------------------------------------------
# The math: small pure functions shared by the production path and the reference.


def check_magnitudes(values: np.ndarray) -> None:
    """InputError unless every value is a number within MAX_ABS_VALUE (so that differences, and
    the evidence built on them, stay finite); both presets check their input with it."""
    if not np.all(np.abs(values) <= MAX_ABS_VALUE):
        raise InputError(f"values contain NaN, inf or magnitudes above {MAX_ABS_VALUE:g}")


def node_differences(values: np.ndarray) -> np.ndarray:
    """(N, 4) source values -> (4, N-1) differences v1..v4; column k is node k+1.

    Channel-major, so that each of v1..v4 is a contiguous row.
    """
    values = np.asarray(values, dtype=np.float64)
    if values.ndim != 2 or values.shape[1] != 4 or values.shape[0] < 1:
        raise ValueError(f"values must have shape (N >= 1, 4), got {values.shape}")
    check_magnitudes(values)
    return np.diff(values.T, axis=1)


def kinetic_intensities(diffs: np.ndarray, eps: float) -> np.ndarray:
    """Eq. 1 with the Fig. 3 conditions: (4, M) node differences -> (8, M) intensities I^1..I^8.

    Channel-major (row j-1 is motion j) so that each motion's row is contiguous.
    """
    v1, v2, v3, v4 = diffs
    s = np.where(v2 != 0, v2, v1)
    magnitude = np.abs(diffs).sum(axis=0) + eps
    v3_up, v3_down, v4_up, v4_down = v3 >= 0, v3 <= 0, v4 >= 0, v4 <= 0
    quadrants = (v3_up & v4_up, v3_down & v4_up, v3_down & v4_down, v3_up & v4_down)
    out = np.empty((KINETIC_MOTIONS, diffs.shape[1]))
    for row, direction in ((0, s < 0), (4, s > 0)):
        directed = magnitude * direction
        for offset, quadrant in enumerate(quadrants):
            np.multiply(directed, quadrant, out=out[row + offset])
    return out


def gaussian(distance: np.ndarray, sigma: float) -> np.ndarray:
    """G(t, i, sigma) of Eq. 2 as a function of t - i."""
    return np.exp(-0.5 * (distance / sigma) ** 2) / (sigma * np.sqrt(2.0 * np.pi))


def reference_likelihoods(intensities: np.ndarray, sigma: float) -> np.ndarray:
    """Eq. 2 evaluated directly, every node against every node: O(M^2) time, O(M) memory.

    (8, M) intensities -> (8, M) likelihoods P^1..P^8.
    """
    m = intensities.shape[1]
    nodes = np.arange(m, dtype=np.float64)
    out = np.empty_like(intensities)
    rows = max(1, 2**22 // max(m, 1))
    for start in range(0, m, rows):
        stop = min(m, start + rows)
        weights = gaussian(nodes[None, :] - nodes[start:stop, None], sigma)
        out[:, start:stop] = intensities @ weights.T
    return out


def banded_likelihoods(intensities: np.ndarray, sigma: float) -> np.ndarray:
    """Eq. 2 with the Gaussian truncated at TRUNCATE_SIGMAS sigma: O(M) time and memory.

    The nodes are cut into blocks of at least twice the kernel radius R, so an output block
    sees its own input block fully and only the last (first) R nodes of the block before
    (after) it; the three contributions are dense Toeplitz matrix products, which BLAS runs
    near peak speed. (8, M) intensities -> (8, M) likelihoods.
    """
    channels, m = intensities.shape
    radius = max(1, int(np.ceil(TRUNCATE_SIGMAS * sigma)))
    block = max(2 * radius, BLOCK_MIN)
    n_blocks = -(-m // block)
    padded = np.zeros((channels, (n_blocks + 2) * block))
    padded[:, block : block + m] = intensities
    blocks = padded.reshape(channels, n_blocks + 2, block)
    inner = np.arange(block)
    edge = np.arange(radius)
    # Toeplitz matrices indexed [source offset, target offset], value G(source - target).
    own = gaussian(inner[:, None] - inner[None, :], sigma)
    own[np.abs(inner[:, None] - inner[None, :]) > radius] = 0.0
    before = gaussian(edge[:, None] - edge[None, :] - radius, sigma) * (edge[:, None] >= edge)
    after = gaussian(edge[:, None] - edge[None, :] + radius, sigma) * (edge[:, None] <= edge)
    out = np.matmul(blocks[:, 1:-1], own)
    out[:, :, :radius] += blocks[:, :-2, block - radius :] @ before
    out[:, :, block - radius :] += blocks[:, 2:, :radius] @ after
    return out.reshape(channels, n_blocks * block)[:, :m]


def kinetic_labels(likelihoods: np.ndarray) -> np.ndarray:
    """argmax_j P^j with the tie rule (smaller j within relative TIE_RTOL); 0 where all P are 0.

    (8, M) likelihoods -> (M,) labels.
    """
    best = likelihoods.max(axis=0)
    floor = best * (1.0 - TIE_RTOL)
    labels = np.zeros(best.size, dtype=np.int64)
    for j in range(KINETIC_MOTIONS, 0, -1):
        labels[likelihoods[j - 1] >= floor] = j
    labels[best <= 0.0] = 0
    return labels


def fill_from_nearest(labels: np.ndarray) -> np.ndarray:
    """Replace 0 (no evidence) by the label of the nearest non-zero entry (the earlier on a tie)."""
    known = labels != 0
    if known.all() or not known.any():
        return labels
    index = np.arange(labels.size)
    previous = np.maximum.accumulate(np.where(known, index, -1))
    following = np.minimum.accumulate(np.where(known, index, labels.size)[::-1])[::-1]
    use_previous = (previous >= 0) & ((following >= labels.size) | (index - previous <= following - index))
    return labels[np.where(use_previous, previous, following)]


def idle_indicator(diffs: np.ndarray, deadband: float) -> np.ndarray:
    """I^9 of Eq. 3: True where all four |v| <= deadband; (4, M) differences -> (M,)."""
    v1, v2, v3, v4 = diffs
    return (
        (np.abs(v1) <= deadband)
        & (np.abs(v2) <= deadband)
        & ((np.abs(v3) <= deadband) & (np.abs(v4) <= deadband))
    )


def idle_nodes(indicator: np.ndarray, threshold: float, window: int, min_run: float) -> np.ndarray:
    """Eq. 3 plus the minimum-length rule: which nodes are idle.

    The window of node k is [k - window//2, k - window//2 + window) clipped to the nodes;
    its mean divides by the clipped length. Idle runs shorter than `min_run` nodes are dropped.
    """
    m = indicator.size
    counts = np.concatenate(([0], np.cumsum(indicator, dtype=np.int64)))
    k = np.arange(m)
    lo = np.clip(k - window // 2, 0, m)
    hi = np.clip(k - window // 2 + window, 0, m)
    idle = (counts[hi] - counts[lo]) / (hi - lo) > threshold
    edges = np.flatnonzero(np.diff(idle.astype(np.int8), prepend=0, append=0))
    starts, ends = edges[0::2], edges[1::2]  # the idle runs [start, end)
    short = ends - starts < min_run
    toggles = np.zeros(m + 1, dtype=np.int8)  # runs are disjoint: +1 at start, -1 at end
    toggles[starts[short]] = 1
    toggles[ends[short]] = -1
    return idle & (np.cumsum(toggles[:m]) == 0)


def _finger_labels(
    values: np.ndarray,
    params: GistParams,
    likelihoods: Callable[[np.ndarray, float], np.ndarray],
) -> np.ndarray:
    """The whole per-finger pipeline with a pluggable Eq. 2 evaluator."""
    diffs = node_differences(values)
    n_nodes = diffs.shape[1]
    if not (diffs[0].any() or diffs[1].any()):
        return np.full(n_nodes + 1, IDLE, dtype=np.int64)
    intensities = kinetic_intensities(diffs, params.eps)
    nodes = fill_from_nearest(kinetic_labels(likelihoods(intensities, params.sigma)))
    idle = idle_nodes(idle_indicator(diffs, params.deadband), params.threshold, params.window, params.sigma)
    nodes = np.where(idle, IDLE, nodes).astype(np.int64)
    return np.concatenate((nodes[:1], nodes))


def check_sigma(sigma: object, name: str = "sigma") -> float:
    """The Gaussian width as a float in [MIN_SIGMA, MAX_SIGMA], or an InputError naming it `name`
    (both presets use it; a command passes its option)."""
    sigma = validate.number(sigma, name, 0.0, MAX_SIGMA, lo_open=True)
    if sigma < MIN_SIGMA:
        raise InputError(f"{name} must be >= {MIN_SIGMA:g} frames, got {sigma!r}")
    return sigma


def check_params(params: GistParams) -> GistParams:
    """The parameters as floats and an int window, or an InputError naming the bad one."""
    return GistParams(
        check_sigma(params.sigma),
        validate.number(params.eps, "eps", 0.0, MAX_EPS, lo_open=True),
        validate.number(params.threshold, "threshold", 0.0, 1.0, lo_open=True),
        validate.whole(params.window, "window", 1, MAX_FRAMES),
        validate.number(params.deadband, "deadband", 0.0),
    )


def extract_finger(
    values: np.ndarray,
    sigma: float = 5.0,
    eps: float = 0.05,
    threshold: float = 0.9,
    window: int = 20,
    deadband: float = 0.0,
) -> np.ndarray:
    """Labels 1..9 for every frame of one finger's (N, 4) v1..v4 source values; O(N)."""
    params = check_params(GistParams(sigma, eps, threshold, window, deadband))
    return _finger_labels(values, params, banded_likelihoods)


def reference_finger(
    values: np.ndarray,
    sigma: float = 5.0,
    eps: float = 0.05,
    threshold: float = 0.9,
    window: int = 20,
    deadband: float = 0.0,
) -> np.ndarray:
    """`extract_finger` with Eq. 2 evaluated directly in O(N^2): the reference for tests."""
    params = check_params(GistParams(sigma, eps, threshold, window, deadband))
    return _finger_labels(values, params, reference_likelihoods)
