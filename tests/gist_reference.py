"""The paper's Eq. 1-3 (Sec. 4, Fig. 3) written out directly, node by node: the reference that
`gist_sim.gist.extract_finger` is tested against.

It shares no code with `gist_sim.gist`; it follows the variant that module's docstring
documents:

* node i is frame i >= 1 with v_i = x_i - x_{i-1}; frame 0 takes the label of node 1;
* Eq. 1 with Fig. 3: open (motions 1-4) or close (5-8) by the sign of v2, or of v1 where
  v2 == 0; the quadrant bounds on v3, v4 are inclusive, so a node on an axis counts for
  both neighbours;
* Eq. 2: P_i^j = sum_t I_t^j G(t, i, sigma). The paper's Neigh(i) is the whole sequence
  (`radius=None`); the fast path truncates the kernel at 12 sigma, which its code rounds up
  to whole nodes, at least 1 (`radius=truncation_radius(sigma)`). The label is the smallest
  j with P_i^j >= (1 - 1e-6) max_j P_i^j;
* a node without evidence (every P_i^j is 0) takes the label of the nearest node with
  evidence, the earlier one when two are equally far; a finger without any kinetic node
  (v1 and v2 never change) is idle throughout;
* Eq. 3: I_i^9 = 1 where all four |v| <= deadband; node k is idle when the mean of I^9 over
  nodes [k - window//2, k - window//2 + window), clipped to the nodes, exceeds `threshold`;
  idle runs shorter than sigma nodes are not idle; idle overrides the kinetic label.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

IDLE = 9
#: Likelihoods within this relative distance of the largest tie; the smaller motion wins.
TIE_RTOL = 1e-6
#: Fig. 3: motion -> (open -1 / close +1, side of v3, side of v4); side +1 is ">= 0", -1 "<= 0".
FIG3 = {
    1: (-1, +1, +1), 2: (-1, -1, +1), 3: (-1, -1, -1), 4: (-1, +1, -1),
    5: (+1, +1, +1), 6: (+1, -1, +1), 7: (+1, -1, -1), 8: (+1, +1, -1),
}  # fmt: skip


def intensity(v: tuple[float, float, float, float], motion: int, eps: float) -> float:
    """Eq. 1: I_i^j of a node with differences v = (v1, v2, v3, v4) for kinetic motion j."""
    v1, v2, v3, v4 = v
    direction = v2 if v2 != 0 else v1
    closes, v3_side, v4_side = FIG3[motion]
    if direction * closes > 0 and v3 * v3_side >= 0 and v4 * v4_side >= 0:
        return abs(v1) + abs(v2) + abs(v3) + abs(v4) + eps
    return 0.0


def gaussian(distance: np.ndarray, sigma: float) -> np.ndarray:
    """G(t, i, sigma) = exp(-(t - i)^2 / (2 sigma^2)) / (sigma sqrt(2 pi)), of distance t - i."""
    return np.exp(-(distance**2) / (2.0 * sigma**2)) / (sigma * math.sqrt(2.0 * math.pi))


def truncation_radius(sigma: float) -> int:
    """The fast path's kernel radius in nodes: 12 sigma rounded up, at least 1."""
    return max(1, math.ceil(12.0 * sigma))


@dataclass(frozen=True)
class Reference:
    """The reference gist of one finger.

    labels: (N,) motion per frame; likelihoods: (N - 1, 8) P_i^1..P_i^8, row i - 1 for node
    i; decided_by: (N,) the node whose likelihoods gave the frame its label (the frame's own
    node, or the one it was filled from), 0 where the frame is idle.
    """

    labels: np.ndarray
    likelihoods: np.ndarray
    decided_by: np.ndarray


def reference_gist(
    values: np.ndarray,
    sigma: float = 5.0,
    eps: float = 0.05,
    threshold: float = 0.9,
    window: int = 20,
    deadband: float = 0.0,
    radius: int | None = None,
) -> Reference:
    """Labels 1..9 for every frame of (N, 4) source values v1..v4, by Eq. 1-3; O(N^2)."""
    x = np.asarray(values, dtype=float)
    n = len(x)
    nodes = list(range(1, n))
    v = {i: tuple(float(c) for c in x[i] - x[i - 1]) for i in nodes}
    if all(v[i][0] == 0 and v[i][1] == 0 for i in nodes):
        return Reference(np.full(n, IDLE), np.zeros((n - 1, 8)), np.zeros(n, dtype=int))

    strength = np.array([[intensity(v[i], j, eps) for j in range(1, 9)] for i in nodes]).reshape(-1, 8)
    positions = np.array(nodes)
    likelihoods = np.zeros((n - 1, 8))
    kinetic_label = {}
    for i in nodes:
        near = positions if radius is None else positions[np.abs(positions - i) <= radius]
        likelihoods[i - 1] = gaussian(near - i, sigma) @ strength[near - 1]
        p = likelihoods[i - 1]
        if p.max() > 0:
            kinetic_label[i] = next(j for j in range(1, 9) if p[j - 1] >= (1 - TIE_RTOL) * p.max())

    evidence = sorted(kinetic_label)
    decided_by = {}
    for i in nodes:
        if i in kinetic_label:
            decided_by[i] = i
            continue
        k = bisect.bisect_left(evidence, i)
        candidates = evidence[max(0, k - 1) : k + 1]
        decided_by[i] = min(candidates, key=lambda e: (abs(e - i), e))

    still = [all(abs(c) <= deadband for c in v[i]) for i in nodes]
    idle = []
    for k in range(n - 1):
        lo, hi = max(0, k - window // 2), min(n - 1, k - window // 2 + window)
        idle.append(sum(still[lo:hi]) / (hi - lo) > threshold)
    start = 0
    while start < len(idle):  # drop the idle runs shorter than sigma nodes
        end = start
        while end < len(idle) and idle[end] == idle[start]:
            end += 1
        if idle[start] and end - start < sigma:
            idle[start:end] = [False] * (end - start)
        start = end

    node_labels = [IDLE if idle[i - 1] else kinetic_label[decided_by[i]] for i in nodes]
    node_decided = [0 if idle[i - 1] else decided_by[i] for i in nodes]
    return Reference(
        np.array([node_labels[0], *node_labels]),
        likelihoods,
        np.array([node_decided[0], *node_decided]),
    )
