"""The whole evaluation: `evaluate` runs it, `Evaluation` holds it (targets, JSON, markdown), and
`save_json` writes it."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gist_sim import demo
from gist_sim.demo import TWIST_GIST, kinetic_motions
from gist_sim.evaluate.fidelity import CEILING, consensus_summary
from gist_sim.evaluate.methods import BASELINES, ROBUST, SIGMAS, Method, default_methods, gmrf
from gist_sim.evaluate.metrics import BOUNDARY_MARGIN
from gist_sim.evaluate.real_data import REAL_FINGERS, calibration_comparison, real_data_agreement
from gist_sim.evaluate.scores import MethodScores
from gist_sim.evaluate.scoring import SetResult, evaluate_set, load_demos
from gist_sim.evaluate.sweeps import (
    NOISE_LEVELS,
    SIGMA_SWEEP,
    TREMOR_LEVELS,
    WANDER_LEVELS,
    disturbance_ablation,
    flicker_evaluation,
    sensor_sweep,
    sigma_sweep,
)
from gist_sim.files import write_json
from gist_sim.gist import PRESETS
from gist_sim.paths import repo_relative

#: The open/close runs the Manus fist-opening recording should give (10 fists: 20 strokes), and
#: by how many the robust preset may miss them (the gist-fidelity issue's target).
MANUS_RUNS = 20
MANUS_RUNS_TOLERANCE = 2


@dataclass
class Evaluation:
    """Everything `gist-sim evaluate` reports; `to_json()` is what `--json` writes."""

    directory: str
    n_trials: int
    methods: dict[str, MethodScores]
    consensus: dict
    calibration: dict | None = None
    real_data: dict | None = None
    sweeps: dict = field(default_factory=dict)
    ablation: dict | None = None
    twist: dict = field(default_factory=dict)
    flicker: dict[str, SetResult] = field(default_factory=dict)
    #: The rest flicker (changes/s) every trial of the set was sensed with; None if they differ.
    flicker_per_s: float | None = None

    def targets(self) -> dict:
        """The issue's targets at the default sensor model, each with the measured value (the
        paper preset's only when its GMRF sigma-5 row was scored)."""
        if gmrf(5.0).name not in self.methods:
            return self.robust_targets()
        main = self.methods[gmrf(5.0).name].overall().summary()
        baselines = {
            name: s.overall().summary()["edit"]
            for name, s in self.methods.items()
            if name in {b.name for b in BASELINES}
        }
        return {
            "gmrf5_accuracy_ge_90": {"value": main["accuracy"], "met": main["accuracy"] >= 90.0},
            "gmrf5_edit_ge_85": {"value": main["edit"], "met": main["edit"] >= 85.0},
            "gmrf5_beats_every_baseline_on_edit": {
                "value": main["edit"],
                "baselines": baselines,
                "met": all(main["edit"] > v for v in baselines.values()),
            },
            # None (n/a): no trial of the paper's gist, whose consensus these two are about
            "same_consensus_for_sigma_5_10_20": {"met": self.consensus["same_across_sigmas"]},
            "consensus_recovers_paper_gist_every_cap": {
                "met": all(all(v["recovers_paper_gist"].values()) for v in self.consensus["sigmas"].values())
                if self.consensus.get("trials", 1) else None
            },
            **self.robust_targets(),
        }

    def _flickery(self) -> tuple[dict[str, MethodScores], dict] | None:
        """The robust labeller's scores and twist consensus on trials with the calibrated rest
        flicker (`demo.FLICKER_PER_S`): the set itself when it was sensed so (`data/demos_flicker`),
        else its re-sensed level; None if neither was evaluated."""
        if self.flicker_per_s == demo.FLICKER_PER_S and ROBUST in self.methods:
            return self.methods, self.twist
        level = self.flicker.get(f"{demo.FLICKER_PER_S:g}")
        if level is None or ROBUST not in level.methods:
            return None
        return level.methods, level.twist

    def robust_targets(self) -> dict:
        """The gist-fidelity targets of the robust labeller on trials with the calibrated flicker
        (`_flickery`), each with the `visible_truth` ceiling's value where it has one, and on
        the real recordings (`real_targets`)."""
        flickery = self._flickery()
        if flickery is None:
            return self.real_targets()
        methods, twists = flickery
        ceiling = methods[CEILING].overall().summary() if CEILING in methods else {}
        r = methods[ROBUST].overall().summary()
        twist = twists[ROBUST]
        rows = {  # name: (summary key or None, value, met)
            "accuracy_ge_90": ("accuracy", r["accuracy"], r["accuracy"] >= 90.0),
            "edit_ge_85": ("edit", r["edit"], r["edit"] >= 85.0),
            "f1@25_ge_90": ("f1@25", r["f1@25"], r["f1@25"] >= 90.0),
            "rest_pause_idle_ge_95": ("rest_pause_idle", r["rest_pause_idle"], r["rest_pause_idle"] >= 95.0),
            "still_finger_idle_ge_99_every_trial": (
                "still_finger_idle_min",
                r["still_finger_idle_min"],
                r["still_finger_idle_min"] >= 99.0,
            ),
            "twist_consensus_right_pct": (
                None,
                100.0 * twist["right"] / twist["of"],
                twist["right"] == twist["of"],
            ),
            "segments_le_1.5x_truth": (
                "segments_per_truth_segment",
                r["segments_per_truth_segment"],
                r["segments_per_truth_segment"] <= 1.5,
            ),
        }
        out = {}
        for name, (key, value, met) in rows.items():  # no value (e.g. no still finger-trial): n/a
            out[f"robust_flicker_{name}"] = {"value": value, "met": None if np.isnan(value) else bool(met)}
            if key in ceiling:
                out[f"robust_flicker_{name}"]["ceiling"] = ceiling[key]
        return {**out, **self.real_targets()}

    def real_targets(self) -> dict:
        """The robust preset's targets on the real recordings (`real_data_agreement`), where
        they were read: Manus fist opening `MANUS_RUNS` +- `MANUS_RUNS_TOLERANCE` open/close runs
        for first, middle and ring (the value: the farthest from it), and as many runs as the
        file's own strokes per finger, +- the same tolerance (the file holds 16 strokes per
        finger, not the issue's 20; the value: the farthest finger's runs minus its strokes);
        the DB-KS annotated final rest >= 90% idle and its retract-opening labelled opening as
        the paper preset labels it (the values: the worst finger's %)."""
        out: dict = {}
        manus = (self.real_data or {}).get(ROBUST, {}).get("manus_fist_opening")
        if manus:
            runs = manus["runs"]
            out["robust_real_manus_runs_20pm2"] = {
                "value": max(runs.values(), key=lambda n: abs(n - MANUS_RUNS)),
                "runs": runs,
                "met": all(abs(n - MANUS_RUNS) <= MANUS_RUNS_TOLERANCE for n in runs.values()),
            }
            excess = {f: n - manus["strokes_in_file"][f] for f, n in runs.items()}
            out["robust_real_manus_runs_as_file_strokes_pm2"] = {
                "value": max(excess.values(), key=abs),
                "runs_minus_strokes": excess,
                "met": all(abs(d) <= MANUS_RUNS_TOLERANCE for d in excess.values()),
            }
        robust, paper = (self._dbks_worst(preset) for preset in (ROBUST, "paper"))
        if ".rest" in robust:
            out["robust_real_dbks_final_rest_idle_ge_90"] = {
                "value": robust[".rest"],
                "met": robust[".rest"] >= 90.0,
            }
        if "retract-opening" in robust and "retract-opening" in paper:
            opening, as_paper = robust["retract-opening"], paper["retract-opening"]
            out["robust_real_dbks_retract_opening_as_paper"] = {
                "value": opening,
                "paper": as_paper,
                "met": opening >= as_paper,
            }
        return out

    def _dbks_worst(self, preset: str) -> dict[str, float]:
        """Per annotated DB-KS phase with an expected label, the worst of first / middle / ring
        in % (a repeated phase name: its last occurrence, so ".rest" is the final rest)."""
        phases = (self.real_data or {}).get(preset, {}).get("dbks_annotated", {}).get("phases", [])
        return {
            p["phase"]: 100.0 * min(p["first/middle/ring"].values())
            for p in phases
            if p["expected"] is not None
        }

    def to_json(self) -> dict:
        return {
            "directory": self.directory,
            "n_trials": self.n_trials,
            "boundary_margin_frames": BOUNDARY_MARGIN,
            "methods": {name: s.to_json() for name, s in self.methods.items()},
            "targets": self.targets(),
            "consensus": self.consensus,
            "calibration": self.calibration,
            "real_data": self.real_data,
            "sweeps": self.sweeps,
            "ablation": self.ablation,
            "twist_consensus": self.twist,
            "flicker": {level: r.to_json() for level, r in self.flicker.items()},
        }

    def markdown(self) -> str:
        """The results table (overall, then per finger for GMRF sigma 5, or the robust preset
        when the paper's was not scored) and the targets."""
        keys = ["accuracy", "edit", "f1@10", "f1@25", "f1@50", "boundary_precision", "boundary_recall"]
        head = "| method | acc % | edit | F1@10 | F1@25 | F1@50 | bnd P | bnd R | segs/true |"
        lines = [head, "|" + "---|" * 9]
        for name, s in self.methods.items():
            summary = s.overall().summary()
            cells = " | ".join(f"{summary[k]:.1f}" for k in keys)
            lines.append(f"| {name} | {cells} | {summary['segments_per_truth_segment']:.2f} |")
        main = next((m for m in (gmrf(5.0).name, ROBUST) if m in self.methods), next(iter(self.methods)))
        lines += [
            "",
            f"| finger ({main}) | acc % | edit | F1@10 | F1@25 | F1@50 | bnd P | bnd R | segs/true |",
        ]
        lines.append("|" + "---|" * 9)
        for f, s in self.methods[main].fingers.items():
            summary = s.summary()
            cells = " | ".join(f"{summary[k]:.1f}" for k in keys)
            lines.append(f"| {f} | {cells} | {summary['segments_per_truth_segment']:.2f} |")
        lines += ["", *fidelity_table(self.methods, self.twist)]
        for level, r in self.flicker.items():
            lines += ["", f"Re-sensed with rest flicker {level}/s ({r.n_trials} trials):", ""]
            lines += fidelity_table(r.methods, r.twist)
        lines += ["", f"| target | measured | {CEILING} | met |", "|---|---|---|---|"]
        for name, t in self.targets().items():
            value, ceiling = (_target_cell(t.get(k)) for k in ("value", "ceiling"))
            met = "n/a" if t["met"] is None else "yes" if t["met"] else "NO"
            lines.append(f"| {name} | {value} | {ceiling} | {met} |")
        lines += ["", "| twist consensus (kinetic motions) | " + " | ".join(TWIST_GIST) + " |"]
        lines.append("|" + "---|" * (len(TWIST_GIST) + 1))
        lines.append("| paper | " + " | ".join(str(m) for m in TWIST_GIST.values()) + " |")
        for sigma, entry in self.consensus["sigmas"].items():
            for cap, sequences in entry["caps"].items():
                cells = [" ".join(map(str, kinetic_motions(sequences[f]))) or "idle" for f in TWIST_GIST]
                group = f"cap {cap}" if cap.isdigit() else cap
                lines.append(f"| paper preset, sigma={sigma}, {group} | " + " | ".join(cells) + " |")
        for group, fingers in self.twist.get(ROBUST, {}).get("groups", {}).items():
            cells = [_consensus_cell(fingers[f]) for f in TWIST_GIST]
            name = f"cap {group}" if group.isdigit() else group
            lines.append(f"| robust preset, {name} | " + " | ".join(cells) + " |")
        if self.calibration is not None:
            lines += ["", "| sensor statistics | non-zero differences | steps 1-3 | 4 | 5 | >= 6 |"]
            lines.append("|---|---|---|---|---|---|")
            rows = dict(self.calibration.get("real") or {})
            rows.update({k: v for k, v in self.calibration.items() if k.startswith("synthetic")})
            for name, row in rows.items():
                f = row["step_fractions_1_to_9plus"]
                cells = [sum(f[:3]), f[3], f[4], sum(f[5:])]
                lines.append(
                    f"| {name} | {100 * row['nonzero_fraction']:.1f}% | "
                    + " | ".join(f"{100 * c:.0f}%" for c in cells)
                    + " |"
                )
        lines += real_data_table(self.real_data)
        return "\n".join(lines) + "\n"


def _target_cell(value: float | None) -> str:
    """A target table's figure: blank where the target has none, '-' where nothing was measured."""
    return "" if value is None else "-" if np.isnan(value) else f"{value:.1f}"


def _consensus_cell(row: dict) -> str:
    """A finger's consensus twist motions, with the demonstrated ones where they differ."""
    found = " ".join(map(str, row["found"])) or "idle"
    return found if row["right"] else f"{found} (shown: {' '.join(map(str, row['demonstrated'])) or 'idle'})"


def real_data_table(real: dict | None) -> list[str]:
    """Markdown rows: each preset's agreement with the real recordings' phases, the Manus
    open/close runs and the DB-KS calibration session's segments (nothing without them)."""
    if not real:
        return []
    presets = [p for p in real if real[p]]
    lines = [
        "",
        "| real recording (expected) | " + " | ".join(f"{p}: first / middle / ring" for p in presets) + " |",
    ]
    lines.append("|" + "---|" * (len(presets) + 1))
    rows: dict[str, list[str]] = {}

    def add(row: str, preset: str, values: list[str]) -> None:
        rows.setdefault(row, [""] * len(presets))[presets.index(preset)] = " / ".join(values)

    for preset in presets:
        dbks = real[preset].get("dbks_annotated", {})
        for phase in dbks.get("phases", []):
            if phase["expected"] is not None:
                row = f"DB-KS {phase['phase']} {phase['frames']} ({phase['expected']})"
                add(row, preset, [f"{100 * v:.0f}%" for v in phase["first/middle/ring"].values()])
        if "calibration_segments" in dbks:
            row = "DB-KS calibration session, segments (thumb first middle ring little)"
            segments = dbks["calibration_segments"]
            add(row, preset, [" ".join(str(segments[f]) for f in demo.FINGERS)])
        manus = real[preset].get("manus_fist_opening")
        if manus:
            for kind in ("close", "open", "idle"):
                row = f"Manus fist opening, {kind} ({manus['frames'][kind]} frames)"
                add(
                    row,
                    preset,
                    [f"{100 * manus['agreement'][f][kind]:.0f}%" for f in REAL_FINGERS],
                )
            strokes = "/".join(str(n) for n in manus["strokes_in_file"].values())
            add(
                f"Manus fist opening, open/close runs (PIP strokes {strokes})",
                preset,
                [str(n) for n in manus["runs"].values()],
            )
    lines += [f"| {row} | " + " | ".join(cells) + " |" for row, cells in rows.items()]
    return lines


def _common_flicker(demonstrations: Sequence[demo.Demonstration]) -> float | None:
    """The rest flicker (changes/s) every trial was sensed with; None if they differ."""
    rates = {d.truth.sensor_model.flicker_per_s for d in demonstrations}
    return rates.pop() if len(rates) == 1 else None


def fidelity_table(methods: dict[str, MethodScores], twist: dict[str, dict]) -> list[str]:
    """Markdown rows: the scores the gist-fidelity targets name, per method."""
    lines = [
        "| method | acc % | edit | F1@25 | rest/pause idle % | still finger idle % (min) | "
        "twist consensus right | segs per finger-trial (truth) | confidence |",
        "|" + "---|" * 9,
    ]
    for name, scores in methods.items():
        m = scores.overall().summary()
        still = (
            "n/a"
            if m["still_finger_trials"] == 0
            else f"{m['still_finger_idle']:.1f} ({m['still_finger_idle_min']:.1f})"
        )
        right = f"{twist[name]['right']}/{twist[name]['of']}" if name in twist else ""
        confidence = "" if np.isnan(m["confidence"]) else f"{m['confidence']:.2f}"
        scores = " | ".join(f"{m[k]:.1f}" for k in ("accuracy", "edit", "f1@25", "rest_pause_idle"))
        segments = f"{m['segments_per_finger_trial']:.1f} ({m['true_segments_per_finger_trial']:.1f})"
        lines.append(f"| {name} | {scores} | {still} | {right} | {segments} | {confidence} |")
    return lines


def evaluate(
    directory: str | Path,
    sigmas: Sequence[float] = SIGMAS,
    shared: Path | None = None,
    sweeps: bool = False,
    progress: bool = False,
    *,
    preset: str | None = None,
    methods: Sequence[Method] | None = None,
    flicker_levels: Sequence[float] = (),
) -> Evaluation:
    """Score the methods on the demonstrations in `directory`; optionally sweep the sensor model.

    `shared` (the ../shared folder, or None) adds the calibration comparison and the real data;
    `methods` defaults to `default_methods(sigmas, preset)` (GMRF for the paper preset, the robust
    preset, the baselines; `preset` keeps one of the two); each of `flicker_levels` re-senses the
    trials with that rest flicker (`flicker_evaluation`).
    """
    demonstrations = load_demos(directory)
    methods = default_methods(sigmas, preset) if methods is None else tuple(methods)
    own = evaluate_set(demonstrations, methods, progress)
    result = Evaluation(
        directory=repo_relative(directory),
        n_trials=len(demonstrations),
        methods=own.methods,
        consensus=consensus_summary(demonstrations if preset != ROBUST else [], sigmas),  # the paper's GMRF
        calibration=calibration_comparison(shared, demonstrations),
        real_data=real_data_agreement(shared, presets=(preset,) if preset else tuple(PRESETS)),
        twist=own.twist,
        flicker_per_s=_common_flicker(demonstrations),
        flicker=flicker_evaluation(demonstrations, flicker_levels, methods) if flicker_levels else {},
    )
    if sweeps:
        result.sweeps = {
            "noise_counts": sensor_sweep(demonstrations, "noise_counts", NOISE_LEVELS, methods, progress),
            "tremor_deg": sensor_sweep(demonstrations, "tremor_deg", TREMOR_LEVELS, methods, progress),
            "wander_counts": sensor_sweep(demonstrations, "wander_counts", WANDER_LEVELS, methods, progress),
            "sigma": sigma_sweep(demonstrations, SIGMA_SWEEP),
        }
        result.ablation = disturbance_ablation(demonstrations, methods)
    return result


def save_json(evaluation: Evaluation, path: str | Path) -> Path:
    """Write the evaluation JSON atomically."""
    return write_json(path, evaluation.to_json())
