"""Figures of the robust labelling (gist_sim.gist.robust) against the paper's extractor.

Prints: the noise-floor calibration on still stretches of the real DB-KS and Manus
recordings; frame accuracy / edit score on the shipped demonstrations and on the same trials
re-sensed with the demonstrator's rest flicker (`SensorModel.flicker_per_s`: a still channel
toggling by one reported step, at the rate measured on DB-KS, and at 10x); the DB-KS
annotated trial's final-rest idle fraction; the Manus fist-opening open/close run counts
(against the strokes in the file); DB-KS calibration-session segment counts. `--grid` adds
the idle-weight x switch-penalty sweep the defaults were chosen from.

    python scripts/robust_figures.py [--grid]
"""

from __future__ import annotations

from dataclasses import replace
from itertools import product
from pathlib import Path

import numpy as np

from gist_sim import evaluate, gist, glove
from gist_sim.cli import ArgumentParser, run_cli
from gist_sim.demo import DEMO_SETS, FLICKER_PER_S, Demonstration
from gist_sim.evaluate import real_data
from gist_sim.evaluate.real_data import direction_runs, load_quietly
from gist_sim.gist import robust as rg
from gist_sim.glove import FINGERS
from gist_sim.paths import shared_dir

DBKS_TRIAL = f"{real_data.DBKS_FOLDER}/{real_data.DBKS_TRIAL}"
DBKS_CALIBRATION = f"{real_data.DBKS_FOLDER}/{real_data.DBKS_CALIBRATION}"
DBKS_FINAL_REST = (233, 282)  # annotation frames 234-282 (1-based)
#: Annotated phases (0-based frames) and what their labels should be.
DBKS_PHASES = (
    ("rest (idle)", (0, 24), lambda labels: labels == gist.IDLE),
    ("grasp hold (idle)", (81, 164), lambda labels: labels == gist.IDLE),
    ("retract-opening (open 1-4)", (164, 233), lambda labels: labels <= 4),
    ("final rest (idle)", DBKS_FINAL_REST, lambda labels: labels == gist.IDLE),
)
MANUS_FIST = real_data.MANUS_FIST


def demo_scores(demos: list[Demonstration], methods: list[evaluate.Method]) -> dict[str, dict[str, float]]:
    """Accuracy, edit score and % of the truth's idle frames labelled idle, per method."""
    scores = evaluate.score_methods(demos, methods)
    keys = ("accuracy", "edit", "rest_pause_idle")
    return {name: {k: s.overall().summary()[k] for k in keys} for name, s in scores.items()}


def still_stretch_rates(recording: glove.GloveRecording, window_s: float = 1.0) -> dict[str, list[float]]:
    """Per finger and channel: changes per second on still stretches (every channel of the
    finger within one count step over a window), and the fraction of the frames that are still."""
    w = max(2, int(round(window_s * recording.rate_hz)))
    out = {}
    for f in FINGERS:
        x = recording.finger_values(f)
        step = rg.estimate_noise_floor(x, rg.RobustParams(floor_scale=1.0))
        n_windows = x.shape[0] // w
        windows = x[: n_windows * w].reshape(n_windows, w, 4)
        still = np.all(np.ptp(windows, axis=1) <= 1.01 * step, axis=1)
        changes = np.count_nonzero(np.diff(windows[still], axis=1), axis=(0, 1))
        seconds = still.sum() * (w - 1) / recording.rate_hz
        out[f] = [100 * still.mean()] + list(changes / max(seconds, 1e-9))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", action="store_true", help="sweep idle_weight x switch_penalty")
    args = parser.parse_args(argv)
    params = rg.RobustParams()
    paper = evaluate.gmrf(5.0)
    demos = evaluate.load_demos(DEMO_SETS["demos"].folder)
    sensor = demos[0].truth.sensor_model
    flickery, heavy = (
        evaluate.resense(demos, replace(sensor, flicker_per_s=rate))
        for rate in (FLICKER_PER_S, 10 * FLICKER_PER_S)
    )
    print(f"robust defaults: {params}")
    conditions = (
        ("shipped demos", demos),
        (f"demos + flicker {FLICKER_PER_S:g}/s", flickery),
        (f"demos + flicker {10 * FLICKER_PER_S:g}/s", heavy),
    )
    for label, trials in conditions:
        for name, row in demo_scores(trials, [paper, evaluate.robust_method(**params._asdict())]).items():
            print(
                f"{label:28s} {name:16s} accuracy {row['accuracy']:5.1f}%  edit {row['edit']:5.1f}  "
                f"rest frames idle {row['rest_pause_idle']:5.1f}%"
            )
    if args.grid:
        for weight, penalty in product((0.05, 0.1, 0.2), (1.0, 2.0, 4.0, 8.0)):
            grid_params = params._replace(idle_weight=weight, switch_penalty=penalty)
            method = evaluate.robust_method(**grid_params._asdict())
            rows = [demo_scores(t, [method])["robust"] for t in (demos, flickery)]
            cells = "  ".join(f"acc {r['accuracy']:5.1f} edit {r['edit']:5.1f}" for r in rows)
            print(f"grid idle_weight {weight:4.2f} penalty {penalty:4.1f}: clean {cells} (flicker second)")
    shared = shared_dir()
    if shared is None:
        print("no shared/ folder: real-data figures skipped")
        return 0
    real_data(shared / "glove-real", params)
    return 0


def real_data(real: Path, params: rg.RobustParams) -> None:
    """Calibration numbers and robust-vs-paper figures on the real DB-KS and Manus recordings."""
    trial = load_quietly(real / DBKS_TRIAL)
    a, b = DBKS_FINAL_REST
    for f in ("first", "middle", "ring"):
        x = trial.finger_values(f)[a:b]
        rate = np.count_nonzero(np.diff(x, axis=0), axis=0) / ((b - a - 1) / trial.rate_hz)
        print(f"DB-KS final rest, {f}: changes/s v1..v4 {np.round(rate, 2)}")
    for name, recording in (("DB-KS calibration", load_quietly(real / DBKS_CALIBRATION)),):
        for f, row in still_stretch_rates(recording).items():
            print(f"{name} {f}: still {row[0]:.0f}% of 1 s windows, changes/s v1..v4 {np.round(row[1:], 2)}")
    for name in (DBKS_TRIAL, DBKS_CALIBRATION, MANUS_FIST):
        recording = load_quietly(real / name)
        floors = {
            f: np.round(rg.estimate_noise_floor(recording.finger_values(f), params), 4) for f in FINGERS
        }
        print(f"auto floors v1..v4 ({recording.units}), {Path(name).name}: {floors}")
    paper_gist = gist.extract(trial)
    robust = rg.robust_extract(trial, params)
    for phase, (start, end), wanted in DBKS_PHASES:
        cells = []
        for f in ("first", "middle", "ring"):
            paper_labels, robust_labels = paper_gist.fingers[f].labels[start:end], robust[f].labels[start:end]
            cells.append(
                f"{f} {100 * np.mean(wanted(paper_labels)):.0f}/{100 * np.mean(wanted(robust_labels)):.0f}%"
            )
        print(f"DB-KS annotated {phase} [{start}, {end}), paper/robust: " + ", ".join(cells))
    for f in ("first", "middle", "ring"):
        paper_idle = 100 * np.mean(paper_gist.fingers[f].labels[a:b] == gist.IDLE)
        robust_idle = 100 * np.mean(robust[f].labels[a:b] == gist.IDLE)
        print(
            f"DB-KS final rest idle, {f}: paper {paper_idle:.0f}%, robust {robust_idle:.0f}%; gist robust "
            f"{[s.motion for s in robust[f].segments]}, paper {list(paper_gist.fingers[f].motions)}"
        )
    manus = load_quietly(real / MANUS_FIST)
    paper_gist = gist.extract(manus)
    robust = rg.robust_extract(manus, params)
    for f in ("first", "middle", "ring"):
        pip = manus.finger_values(f)[:, 1]
        closed = pip > (pip.min() + pip.max()) / 2
        strokes = np.count_nonzero(closed[1:] != closed[:-1])
        paper_runs, robust_runs = (
            direction_runs(paper_gist.fingers[f].labels),
            direction_runs(robust[f].labels),
        )
        print(
            f"Manus fist opening, {f}: strokes in the file (PIP crossing mid-range) {strokes}; open/close "
            f"runs paper {paper_runs}, robust {robust_runs}, confidence {robust[f].confidence:.2f}"
        )
    calibration = load_quietly(real / DBKS_CALIBRATION)
    paper_gist = gist.extract(calibration)
    robust = rg.robust_extract(calibration, params)
    print(
        "DB-KS calibration session segments per finger: paper "
        + ", ".join(f"{f} {len(paper_gist.fingers[f].segments)}" for f in FINGERS)
        + "; robust "
        + ", ".join(f"{f} {len(robust[f].segments)}" for f in FINGERS)
    )


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
