"""One demonstration: `generate_trial` plans a trial, senses it and labels its truth.

Two random streams per trial (`trial_rngs`), one for the motion and one for the sensor, so that
a sensor sweep re-senses the same motion.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from gist_sim import validate
from gist_sim.demo.kinematics import counts_of_joints
from gist_sim.demo.plan import PHASES, plan_trial
from gist_sim.demo.sensor import DEFAULT_SENSOR, SensorModel, sense
from gist_sim.demo.truth import GroundTruth, truth_labels
from gist_sim.demo.variants import PAPER, check_variant
from gist_sim.errors import GistSimError
from gist_sim.glove import CYBERGLOVE_CHANNELS, CYBERGLOVE_MAP, FINGERS, GloveRecording
from gist_sim.validate import MAX_SEED

#: Cap diameters in mm (issue 3's CapSpec table: caps 1-4).
CAP_DIAMETERS_MM: dict[int, float] = {1: 30.0, 2: 40.0, 3: 55.0, 4: 70.0}

#: Seed of the shipped demonstrations (`scripts/make_demos.py`).
DEMO_SEED = 2024


@dataclass(frozen=True)
class Demonstration:
    """A glove recording (raw counts, flexion positive) with its ground truth."""

    recording: GloveRecording
    truth: GroundTruth


def demo_name(cap: int, trial: int, variant: str = PAPER) -> str:
    """`capN_trialK`, prefixed by the variant's name for a twist other than the paper's."""
    name = f"cap{cap}_trial{trial}"
    return name if variant == PAPER else f"{variant}_{name}"


def trial_rngs(seed: int, cap: int, trial: int) -> tuple[np.random.Generator, np.random.Generator]:
    """Independent (motion, sensor) random streams of one trial: a sweep changes only the sensor."""
    motion, sensor = np.random.SeedSequence([seed, cap, trial]).spawn(2)
    return np.random.default_rng(motion), np.random.default_rng(sensor)


#: Phases that begin when a movement begins; the others begin when the previous one ends.
_PHASES_OPENED_BY_MOTION = frozenset({"reach", "grasp", "twist", "relax"})


def _phase_frames(
    starts_s: Sequence[float], rate_hz: float, n_frames: int
) -> tuple[tuple[str, int, int], ...]:
    """Phase frame ranges from start times, in the node convention (node i spans t_{i-1}..t_i).

    A phase opened by a movement starts at the first node that contains it; a phase that
    follows the end of a movement starts at the first node entirely after it, so the twist
    range holds every node of the twist motion.
    """
    bounds = [0]
    for name, t in zip(PHASES[1:], starts_s[1:], strict=True):
        first = int(np.floor(t * rate_hz)) + (1 if name in _PHASES_OPENED_BY_MOTION else 2)
        bounds.append(min(max(first, bounds[-1]), n_frames))
    bounds.append(n_frames)
    return tuple((name, bounds[k], bounds[k + 1]) for k, name in enumerate(PHASES))


def generate_trial(
    cap: int,
    trial: int = 1,
    sensor: SensorModel = DEFAULT_SENSOR,
    seed: int = DEMO_SEED,
    cap_diameter_mm: float | None = None,
    variant: str = PAPER,
) -> Demonstration:
    """One seeded trial of unscrewing cap `cap` (1-4, or any `cap_diameter_mm`) with the twist
    `variant`: bit-for-bit reproducible for the same arguments."""
    check_variant(variant)
    if cap_diameter_mm is None:
        if cap not in CAP_DIAMETERS_MM:
            raise GistSimError(f"cap must be one of {sorted(CAP_DIAMETERS_MM)} (or give a diameter)")
        cap_diameter_mm = CAP_DIAMETERS_MM[cap]
    # the truth file's range; 0 mm made the twist start at infinity, -5 mm a tightening twist
    cap_diameter_mm = validate.number(
        cap_diameter_mm, "cap_diameter_mm", 1.0, 1000.0, unit="mm", error=GistSimError
    )
    seed = validate.seed(seed)  # numpy takes none below 0
    trial = validate.whole(trial, "trial", 0, MAX_SEED, error=GistSimError)
    motion_rng, sensor_rng = trial_rngs(seed, cap, trial)
    plan = plan_trial(cap_diameter_mm, motion_rng, variant)
    raw = sense(plan, sensor, sensor_rng)
    n = raw.shape[0]
    if n < 2:  # its truth had 0 frames, and the saved pair could not be read back
        raise GistSimError(
            f"at {sensor.rate_hz:g} Hz the trial has {n} frame; a recording needs at least 2: raise rate_hz"
        )
    frame_t = np.arange(n) / sensor.rate_hz
    intended = counts_of_joints(plan.joints(frame_t))
    recording = GloveRecording(
        values=raw.astype(np.float64),
        rate_hz=sensor.rate_hz,
        channels=CYBERGLOVE_CHANNELS,
        units="raw",
        source=f"demo {demo_name(cap, trial, variant)}".replace("_", " "),
        time_s=frame_t,
    )
    intended_recording = replace(recording, values=intended)
    labels = {f: truth_labels(intended_recording.finger_values(f, CYBERGLOVE_MAP)) for f in FINGERS}
    phases = _phase_frames(plan.phase_starts_s, sensor.rate_hz, n)
    truth = GroundTruth(
        labels=labels,
        phases=phases,
        rate_hz=sensor.rate_hz,
        cap=cap,
        trial=trial,
        cap_diameter_mm=float(cap_diameter_mm),
        seed=seed,
        n_strokes=plan.n_strokes,
        little_drifts=plan.little_drifts,
        sensor_model=sensor,
        variant=variant,
    )
    return Demonstration(recording, truth)
