"""Real recordings (optional: ../shared): the sensor statistics against the synthetic ones, and
phase-level agreement on annotated real trials."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import NamedTuple

import numpy as np
from scipy.ndimage import uniform_filter1d

from gist_sim import demo, gist, glove
from gist_sim.demo import IDLE, Demonstration
from gist_sim.evaluate.sweeps import resensable, resense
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
    if all(resensable(d) for d in demonstrations):  # else not the demonstrator's trials: no 62.5 Hz row
        slow = resense(demonstrations, replace(demonstrations[0].truth.sensor_model, rate_hz=62.5))
        out["synthetic_62.5hz"] = row(_pooled_statistics([d.recording.values for d in slow]))
    if shared is None:
        out["real"] = None
        return out
    real = {}
    folder = shared / "glove-real" / DBKS_FOLDER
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


#: Settings per preset on the real recordings: the paper's idle test needs a deadband on the
#: Manus glove's float degrees; the robust preset finds its own noise floor.
MANUS_SETTINGS: dict[str, dict[str, float]] = {"paper": {"deadband": 0.5}, "robust": {}}
#: The DB-KS annotated trial, its annotation and the calibration session (../shared/glove-real/...).
DBKS_FOLDER = "dbks_hbrs_grasp2014"
DBKS_TRIAL = "r_01_11_ex03-rad-004-grasp-su04.txt"
DBKS_ANNOTATION = "01_11_ex03-rad-004-grasp-su04_annot-.txt"
DBKS_CALIBRATION = "00_calib-rad-su01.txt"
MANUS_FIST = "manus_metaglove_ciirc/angles_only/fist_opening_10times_CIIRC_L_angles.csv"
#: The fingers the real-data checks score, and those whose mean flexion gives the Manus phases.
REAL_FINGERS = ("first", "middle", "ring")
MANUS_FINGERS = ("first", "middle", "ring", "little")


def direction_runs(labels: np.ndarray) -> int:
    """Maximal runs of opening (1-4) or closing (5-8), idle frames left out: the strokes a
    labelling sees."""
    kinetic = labels[labels != IDLE]
    closing = kinetic >= 5
    return int(closing.size and 1 + np.count_nonzero(closing[1:] != closing[:-1]))


def load_quietly(path: Path) -> glove.GloveRecording:
    """A real recording, its data warnings (repeated frames, saturation) not shown: the checks
    here score labels, and those notes are the recordings' known traits."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", glove.GloveDataWarning)
        return glove.load(path)


def _dbks_agreement(
    trial: glove.GloveRecording,
    phases: list[tuple[str, int, int]],
    calibration: glove.GloveRecording | None,
    preset: str,
    sigma: float,
) -> dict:
    """The annotated trial's `phases` against their expected labels, and the calibration
    session's segments per finger, with one preset."""
    g = gist.extract(trial, preset, sigma=sigma)
    expected_of = {".rest": "idle", ".grasp": "idle", "retract-opening": "open"}
    scored = []
    for name, start, end in phases:
        expected = expected_of.get(name)
        fingers = {}
        for f in REAL_FINGERS:
            labels = g.fingers[f].labels[start:end]
            fingers[f] = _phase_agreement(labels, expected) if expected else _label_fractions(labels)
        scored.append(
            {"phase": name, "frames": [start, end], "expected": expected, "first/middle/ring": fingers}
        )
    out: dict = {"file": DBKS_TRIAL, "sigma": sigma, "phases": scored}
    if calibration is not None:
        segments = gist.extract(calibration, preset, sigma=sigma).fingers
        out["calibration_segments"] = {
            "file": DBKS_CALIBRATION,
            **{f: len(s.segments) for f, s in segments.items()},
        }
    return out


class _ManusReference(NamedTuple):
    """What the Manus fist-opening recording itself says: each frame's phase ("close", "open",
    "idle" or ""), and each scored finger's strokes (crossings of its PIP mid-range)."""

    phase: np.ndarray
    strokes: dict[str, int]


def _manus_reference(recording: glove.GloveRecording) -> _ManusReference:
    """Phases from the mean finger flexion smoothed over 0.25 s: rising (closing, > 20 deg/s),
    falling (opening, < -20) or still (< 5 deg/s)."""
    flexion = np.mean([recording.finger_values(f)[:, [1, 3]].sum(axis=1) for f in MANUS_FINGERS], axis=0)
    width = max(1, int(round(0.25 * recording.rate_hz)))
    speed = np.gradient(uniform_filter1d(flexion, width, mode="nearest")) * recording.rate_hz
    phase = np.where(speed > 20.0, "close", np.where(speed < -20.0, "open", ""))
    phase = np.where(np.abs(speed) < 5.0, "idle", phase)
    strokes = {}
    for f in REAL_FINGERS:
        pip = recording.finger_values(f)[:, 1]
        closed = pip > (pip.min() + pip.max()) / 2
        strokes[f] = int(np.count_nonzero(closed[1:] != closed[:-1]))
    return _ManusReference(phase, strokes)


def _manus_agreement(
    recording: glove.GloveRecording, reference: _ManusReference, preset: str, sigma: float
) -> dict:
    """Agreement with the recording's own phases, and the open/close runs per finger against
    the strokes in the file, with one preset."""
    g = gist.extract(recording, preset, sigma=sigma, **MANUS_SETTINGS[preset])
    kinds = ("close", "open", "idle")
    agreement = {
        f: {
            k: _phase_agreement(g.fingers[f].labels[reference.phase == k], k)
            for k in kinds
            if np.any(reference.phase == k)
        }
        for f in MANUS_FINGERS
    }
    return {
        "file": Path(MANUS_FIST).name,
        "sigma": sigma,
        **MANUS_SETTINGS[preset],
        "frames": {k: int(np.sum(reference.phase == k)) for k in kinds},
        "agreement": agreement,
        "runs": {f: direction_runs(g.fingers[f].labels) for f in REAL_FINGERS},
        "strokes_in_file": reference.strokes,
    }


def real_data_agreement(
    shared: Path | None, sigma: float = 5.0, presets: Sequence[str] = tuple(MANUS_SETTINGS)
) -> dict | None:
    """Per preset: phase-level agreement on the annotated DB-KS trial (the rest and grasp-hold
    sections should be idle, retract-opening should open (1-4); reach-overopen-closing opens and
    then closes, so only its fractions are reported), the DB-KS calibration session's segments
    per finger, and the Manus fist-opening recording's phases and open/close runs (60 Hz, float
    degrees). None without ../shared; a preset's entry lacks a recording that is missing. Each
    recording is read once for all presets."""
    if shared is None:
        return None
    real, dbks = shared / "glove-real", shared / "glove-real" / DBKS_FOLDER
    out: dict = {preset: {} for preset in presets}
    if (dbks / DBKS_TRIAL).exists() and (dbks / DBKS_ANNOTATION).exists():
        trial = load_quietly(dbks / DBKS_TRIAL)
        phases = read_dbks_annotation(dbks / DBKS_ANNOTATION, trial.n_frames)
        calibration = load_quietly(dbks / DBKS_CALIBRATION) if (dbks / DBKS_CALIBRATION).exists() else None
        for preset in presets:
            out[preset]["dbks_annotated"] = _dbks_agreement(trial, phases, calibration, preset, sigma)
    if (real / MANUS_FIST).is_file():
        manus = load_quietly(real / MANUS_FIST)
        reference = _manus_reference(manus)
        for preset in presets:
            out[preset]["manus_fist_opening"] = _manus_agreement(manus, reference, preset, sigma)
    return out
