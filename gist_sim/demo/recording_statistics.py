"""Over-polling statistics of a glove recording (frame differences and their step sizes), to
calibrate the sensor model against the real recordings and check the demonstrations."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SensorStatistics:
    """Over-polling statistics of a recording: the mean fraction of non-zero frame-to-frame
    differences per varying channel, and the histogram of non-zero steps in quantisation steps
    (index k = k+1 steps; the last bin collects 9 and more)."""

    nonzero_fraction: float
    step_fractions: tuple[float, ...]
    n_channels: int
    n_steps: int

    @property
    def modal_step(self) -> int:
        return int(np.argmax(self.step_fractions)) + 1


def channel_quantum(column: np.ndarray, tolerance: float = 0.06) -> float | None:
    """The quantisation step of one channel (approximate GCD of its steps and value gaps).

    None for a constant channel or one whose values lie on no lattice (e.g. the DB-KS DIP
    angles, estimated from other joints).
    """
    diffs = np.abs(np.diff(column))
    gaps = np.diff(np.unique(np.round(column, 9)))
    evidence = np.concatenate([diffs[diffs > 1e-9], gaps[gaps > 1e-9]])
    if len(evidence) == 0:
        return None
    smallest = evidence.min()
    for k in range(1, 9):
        q = smallest / k
        ratio = evidence / q
        if np.mean(np.abs(ratio - np.round(ratio)) < tolerance) > 0.97:
            return float(q)
    return None


def sensor_statistics(values: np.ndarray, quantum: float | None = None) -> SensorStatistics:
    """Zero-difference and step-size statistics of (N, C) values, over the channels that vary.

    `quantum` fixes the step (1 for raw counts); otherwise each channel's is estimated, and
    channels whose lattice is finer than half the median one are left out (derived channels,
    such as DB-KS abductions converted through a non-linear calibration).
    """
    columns = np.asarray(values, dtype=np.float64).T
    quanta = [quantum if quantum is not None else channel_quantum(c) for c in columns]
    known = [q for q in quanta if q is not None]
    floor = 0.5 * float(np.median(known)) if known else 0.0
    fractions, steps = [], []
    for column, q in zip(columns, quanta, strict=True):
        d = np.abs(np.diff(column))
        if q is None or q < floor or not np.any(d > 1e-9):
            continue
        fractions.append(float(np.mean(d > 1e-9)))
        steps.append(np.round(d[d > 1e-9] / q).astype(int))
    if not steps:
        return SensorStatistics(0.0, (0.0,) * 9, 0, 0)
    all_steps = np.clip(np.concatenate(steps), 1, 9)
    hist = np.bincount(all_steps, minlength=10)[1:]
    return SensorStatistics(
        nonzero_fraction=float(np.mean(fractions)),
        step_fractions=tuple(float(x) for x in hist / hist.sum()),
        n_channels=len(fractions),
        n_steps=int(hist.sum()),
    )
