"""Real recordings (optional: ../shared): the sensor statistics against the synthetic ones, and
phase-level agreement on annotated real trials."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.ndimage import uniform_filter1d

from gist_sim import demo, gist, glove
from gist_sim.demo import IDLE, Demonstration
from gist_sim.evaluate.sweeps import resense
from gist_sim.glove.cyberglove3 import read_cyberglove3_table
from gist_sim.glove.dbks import read_dbks_annotation, read_dbks_table
from gist_sim.glove.recording import check_values


def calibration_comparison(shared: Path | None, demonstrations: Sequence[Demonstration]) -> dict:
    """Zero-difference fraction and step histogram: the real DB-KS/CyberGlove III files vs synthetic."""

    def row(stats: demo.SensorStatistics) -> dict:
        return {
            "nonzero_fraction": stats.nonzero_fraction,
            "step_fractions_1_to_9plus": list(stats.step_fractions),
            "channels": stats.n_channels,
        }

    out: dict = {}
    out["synthetic_100hz"] = row(_pooled_statistics([d.recording.values for d in demonstrations]))
    slow = resense(demonstrations, replace(demonstrations[0].truth.sensor_model, rate_hz=62.5))
    out["synthetic_62.5hz"] = row(_pooled_statistics([d.recording.values for d in slow]))
    if shared is None:
        out["real"] = None
        return out
    real = {}
    folder = shared / "glove-real" / "dbks_hbrs_grasp2014"
    for path in sorted(folder.glob("*-su0*.txt")):
        if "annot" in path.name:
            continue
        table, locate = read_dbks_table(path)  # the 23 angles as stored: the DIP estimates kept
        real[path.name] = row(
            demo.sensor_statistics(_checked(path, table[:, 7:], locate, glove.DBKS_CHANNELS))
        )
    cg3 = shared / "glove-real" / "cyberglove3_yifeidu" / "Joint_Angle_Data_radian.csv"
    if cg3.exists():
        table = read_cyberglove3_table(cg3)[:, 1:].T  # column 1: the SDK's init sample
        columns, rows = (
            [f"column {c + 2}" for c in range(len(table))],
            [f"row {r + 1}" for r in range(table.shape[1])],
        )
        table = _checked(cg3, table, columns, rows)
        values, t = table[:, :15], table[:, -1] * 86400.0
        frames = np.searchsorted(t, np.arange(t[0], t[-1], 0.01), side="right") - 1
        real["cyberglove3 (~700 Hz polls resampled to 100 Hz)"] = row(demo.sensor_statistics(values[frames]))
    out["real"] = real
    return out


def _checked(path: Path, values: np.ndarray, locate: Sequence[str], channels: Sequence[str]) -> np.ndarray:
    """A real file's (frames, channels) `values`, checked as a recording's are (`glove.load` would
    change them: it flips signs and zeroes the DB-KS DIP estimates the statistics count)."""
    if len(values) < 2:
        raise glove.GloveDataError(f"{path}: {len(values)} frames; the sensor statistics need at least 2")
    check_values(str(path), values, locate, channels)
    return values


def _pooled_statistics(recordings: Sequence[np.ndarray]) -> demo.SensorStatistics:
    """Statistics over several raw recordings: mean non-zero fraction, pooled step histogram."""
    stats = [demo.sensor_statistics(v, quantum=1.0) for v in recordings]
    hist = np.sum([np.array(s.step_fractions) * s.n_steps for s in stats], axis=0)
    return demo.SensorStatistics(
        nonzero_fraction=float(np.mean([s.nonzero_fraction for s in stats])),
        step_fractions=tuple(float(x) for x in hist / hist.sum()),
        n_channels=int(np.mean([s.n_channels for s in stats])),
        n_steps=int(hist.sum()),
    )


def _phase_agreement(labels: np.ndarray, expected: str) -> float:
    ok = {
        "idle": labels == IDLE,
        "open": (labels >= 1) & (labels <= 4),
        "close": (labels >= 5) & (labels <= 8),
    }
    return float(np.mean(ok[expected])) if len(labels) else float("nan")


def _label_fractions(labels: np.ndarray) -> dict[str, float]:
    return {k: _phase_agreement(labels, k) for k in ("idle", "open", "close")}


def real_data_agreement(shared: Path | None, sigma: float = 5.0) -> dict | None:
    """Phase-level agreement on the annotated DB-KS trial and the Manus fist-opening recording.

    DB-KS: the annotation's rest and grasp-hold sections should be idle, retract-opening
    should open (1-4); reach-overopen-closing opens and then closes, so only its fractions are
    reported. Manus (60 Hz, float degrees, so a 0.5 degree deadband): phases come from the
    recording itself, the mean finger flexion smoothed over 0.25 s rising (closing, > 20 deg/s),
    falling (opening) or still (< 5 deg/s); fingers first..little.
    """
    if shared is None:
        return None
    out: dict = {}
    folder = shared / "glove-real" / "dbks_hbrs_grasp2014"
    trial = folder / "r_01_11_ex03-rad-004-grasp-su04.txt"
    annotation = folder / "01_11_ex03-rad-004-grasp-su04_annot-.txt"
    if trial.exists() and annotation.exists():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", glove.GloveDataWarning)
            recording = glove.load(trial)
        g = gist.extract(recording, sigma=sigma)
        expected_of = {".rest": "idle", ".grasp": "idle", "retract-opening": "open"}
        phases = []
        for name, start, end in read_dbks_annotation(annotation, recording.n_frames):
            expected = expected_of.get(name)
            fingers = {}
            for f in ("first", "middle", "ring"):
                labels = g.fingers[f].labels[start:end]
                fingers[f] = _phase_agreement(labels, expected) if expected else _label_fractions(labels)
            phases.append(
                {"phase": name, "frames": [start, end], "expected": expected, "first/middle/ring": fingers}
            )
        out["dbks_annotated"] = {"file": trial.name, "sigma": sigma, "phases": phases}
    manus = (
        shared
        / "glove-real"
        / "manus_metaglove_ciirc"
        / "angles_only"
        / "fist_opening_10times_CIIRC_L_angles.csv"
    )
    if manus.is_file():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", glove.GloveDataWarning)
            recording = glove.load(manus)
        g = gist.extract(recording, sigma=sigma, deadband=0.5)
        flexion = np.mean(
            [
                recording.finger_values(f)[:, [1, 3]].sum(axis=1)
                for f in ("first", "middle", "ring", "little")
            ],
            axis=0,
        )
        width = max(1, int(round(0.25 * recording.rate_hz)))
        speed = np.gradient(uniform_filter1d(flexion, width, mode="nearest")) * recording.rate_hz
        reference = np.where(speed > 20.0, "close", np.where(speed < -20.0, "open", ""))
        reference = np.where(np.abs(speed) < 5.0, "idle", reference)
        fingers = {}
        for f in ("first", "middle", "ring", "little"):
            labels = g.fingers[f].labels
            fingers[f] = {
                kind: _phase_agreement(labels[reference == kind], kind)
                for kind in ("close", "open", "idle")
                if np.any(reference == kind)
            }
        counts = {kind: int(np.sum(reference == kind)) for kind in ("close", "open", "idle")}
        out["manus_fist_opening"] = {
            "file": manus.name,
            "sigma": sigma,
            "deadband": 0.5,
            "frames": counts,
            "agreement": fingers,
        }
    return out
