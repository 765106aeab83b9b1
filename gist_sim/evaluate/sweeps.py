"""The same trials re-sensed: rest-flicker levels, sweeps of the sensor model and of sigma, and
the ablation of the paper's nuisances."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

from gist_sim import demo
from gist_sim.demo import Demonstration, SensorModel
from gist_sim.errors import GistSimError
from gist_sim.evaluate.methods import Method, gmrf
from gist_sim.evaluate.scoring import SetResult, evaluate_set, score_methods
from gist_sim.progress import progress_bar


def resensable(d: Demonstration) -> bool:
    """Whether the demonstrator can generate `d` again: its truth names a table cap, the trial
    and the seed (a truth file written for another recording need not)."""
    t = d.truth
    return t.cap in demo.CAP_DIAMETERS_MM and t.trial is not None and t.seed is not None


def resense(demonstrations: Sequence[Demonstration], sensor: SensorModel) -> list[Demonstration]:
    """The same trials (same intended motion and seeds) through another sensor model; an error
    names the first that the demonstrator cannot generate again (`resensable`)."""
    for d in demonstrations:
        if not resensable(d):
            where = d.recording.source or "a demonstration"
            raise GistSimError(
                f"{where}: re-sensing needs the demonstrator's table cap (1-4), trial and seed in its "
                f"truth file, got cap {d.truth.cap}, trial {d.truth.trial}, seed {d.truth.seed}"
            )
    return [
        demo.generate_trial(
            int(d.truth.cap),
            int(d.truth.trial),
            sensor=sensor,
            seed=int(d.truth.seed),
            cap_diameter_mm=_sized(d),
            variant=d.truth.variant,
        )
        for d in demonstrations
    ]


def _sized(d: Demonstration) -> float | None:
    """The trial's own cap diameter when it is not its table cap's (it was re-sensed as that one)."""
    diameter = float(d.truth.cap_diameter_mm)
    return None if diameter == demo.CAP_DIAMETERS_MM[int(d.truth.cap)] else diameter


#: Rest-flicker rates (changes/s of a still channel) of `flicker_evaluation`: the DB-KS
#: calibration session's quiet 0.2, half and all of the calibrated `demo.FLICKER_PER_S` (2.6,
#: the annotated final rest), then 2x and 10x beyond anything measured.
FLICKER_LEVELS: tuple[float, ...] = (0.0, 0.2, 1.3, 2.6, 5.2, 26.0)


NOISE_LEVELS: tuple[float, ...] = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0)
TREMOR_LEVELS: tuple[float, ...] = (0.0, 0.3, 1.0, 2.0, 3.0, 5.0)
WANDER_LEVELS: tuple[float, ...] = (0.0, 0.85, 1.7, 2.5, 3.4)
SIGMA_SWEEP: tuple[float, ...] = (1.0, 2.0, 3.0, 5.0, 7.0, 10.0, 15.0, 20.0, 30.0)


def flicker_evaluation(
    demonstrations: Sequence[Demonstration], levels: Sequence[float], methods: Sequence[Method]
) -> dict[str, SetResult]:
    """The same trials re-sensed at each rest-flicker rate (other sensor settings kept)."""
    base = demonstrations[0].truth.sensor_model
    return {
        f"{level:g}": evaluate_set(resense(demonstrations, replace(base, flicker_per_s=level)), methods)
        for level in levels
    }


def sensor_sweep(
    demonstrations: Sequence[Demonstration],
    parameter: str,
    values: Sequence[float],
    methods: Sequence[Method],
    progress: bool = False,
) -> dict:
    """Accuracy and edit score of every method as one `SensorModel` parameter varies."""
    base = demonstrations[0].truth.sensor_model
    out: dict = {"parameter": parameter, "values": list(values), "default": getattr(base, parameter)}
    rows = {m.name: {"accuracy": [], "edit": []} for m in methods}
    for value in progress_bar(values, desc=f"sweep {parameter}", shown=progress):
        scores = score_methods(resense(demonstrations, replace(base, **{parameter: value})), methods)
        for name, s in scores.items():
            summary = s.overall().summary()
            rows[name]["accuracy"].append(summary["accuracy"])
            rows[name]["edit"].append(summary["edit"])
    out["methods"] = rows
    return out


def sigma_sweep(demonstrations: Sequence[Demonstration], sigmas: Sequence[float]) -> dict:
    """GMRF accuracy, edit score and conciseness against sigma on the given demonstrations."""
    rows: dict[str, list[float]] = {"accuracy": [], "edit": [], "segments_per_truth_segment": []}
    for sigma in sigmas:
        summary = score_methods(demonstrations, [gmrf(sigma)])[gmrf(sigma).name].overall().summary()
        for key in rows:
            rows[key].append(summary[key])
    return {"sigmas": list(sigmas), **rows}


def disturbance_ablation(demonstrations: Sequence[Demonstration], methods: Sequence[Method]) -> dict:
    """Edit score and accuracy with each nuisance of the paper switched off, one at a time."""
    base = demonstrations[0].truth.sensor_model
    variants = {
        "default": base,
        "no tremor": replace(base, tremor_deg=0.0),
        "no contact spikes": replace(base, spike_deg=0.0),
        "no short movements": replace(base, unnecessary_deg=0.0),
        # the rest flicker is sensor noise too (0 on the shipped demos, 2.6/s on demos_flicker)
        "no noise or wander": replace(base, noise_counts=0.0, wander_counts=0.0, flicker_per_s=0.0),
        "no nuisance at all": replace(
            base, tremor_deg=0.0, spike_deg=0.0, unnecessary_deg=0.0, noise_counts=0.0, wander_counts=0.0,
            flicker_per_s=0.0,
        ),
    }
    out = {}
    for name, sensor in variants.items():
        trials = demonstrations if name == "default" else resense(demonstrations, sensor)
        scores = score_methods(trials, methods)
        out[name] = {
            m: {k: s.overall().summary()[k] for k in ("accuracy", "edit")} for m, s in scores.items()
        }
    return out
