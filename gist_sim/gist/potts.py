"""The exact MAP of a Potts chain by Viterbi: K labels, unary costs per node, a fixed switch cost.

`potts_viterbi(costs, penalty)` labels S sequences of N nodes in O(K N) each; `map_labels`
is the same on costs already laid out step-major in blocks (the robust preset builds them so,
`gist_sim.gist.robust`). Both the forward recursion and the back-tracking run blocked: all
blocks at once from a guessed entry state, then repaired until every block's entry equals
its predecessor's exit, so the result is exactly the sequential recursion's.
"""

from __future__ import annotations

import numpy as np

from gist_sim.gist.tracking import CHUNK, block_length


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


def map_labels(blocks: np.ndarray, s: int, penalty: float) -> np.ndarray:
    """The MAP labels (s, nb * b) of step-major costs (b, K, s * nb): s sequences cut into nb
    blocks of b nodes (lane sequence * nb + block), each ending in at least one padding node
    of zero cost."""
    b, k, lanes = blocks.shape
    nb = lanes // s
    states = np.empty_like(blocks)
    entry = np.zeros((k, lanes), dtype=blocks.dtype)
    exit_state = _forward(blocks, entry, penalty, states)
    later = np.flatnonzero(np.arange(lanes) % nb != 0)
    for _ in range(nb + 2):  # each round settles at least one more block of every sequence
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
    else:  # a NaN never equals itself: the entry states could not settle
        raise ValueError("the MAP costs hold NaN: every cost must be a number")
    if np.isnan(exit_state).any():
        raise ValueError("the MAP costs hold NaN: every cost must be a number")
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
    b = block_length(s * n)
    nb = n // b + 1  # at least one padding frame (zero cost), so every sequence ends in a full block
    blocks = np.zeros((b, k, s, nb), dtype=costs.dtype)
    full = n // b
    by_block = blocks.transpose(2, 3, 0, 1)  # (s, nb, b, k) view
    by_block[:, :full] = costs[:, : full * b].reshape(s, full, b, k)
    by_block[:, full, : n - full * b] = costs[:, full * b :]
    return map_labels(blocks.reshape(b, k, s * nb), s, penalty)[:, :n]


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
