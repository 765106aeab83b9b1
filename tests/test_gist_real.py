"""Gists of a real, annotated DB-KS CyberGlove trial (read from ../shared; skipped when absent).

Trial r_01_11_ex03-rad-004-grasp-su04 (ball, Feix power sphere): the annotation beside it
marks (1-based, inclusive) rest 1-24, reach 25-81, grasp 82-164, retract-opening 165-233,
rest 234-282.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from gist_reference import reference_gist, truncation_radius

from gist_sim.gist import extract, extract_finger
from gist_sim.glove import load

DBKS = Path("glove-real") / "dbks_hbrs_grasp2014"
TRIAL = "r_01_11_ex03-rad-004-grasp-su04.txt"
ANNOTATION = "01_11_ex03-rad-004-grasp-su04_annot-.txt"
FINGERS_THAT_GRASP = ("first", "middle", "ring")
OPENING = (1, 2, 3, 4)


def annotation(path: Path) -> dict[str, tuple[int, int]]:
    """Phase name -> 0-based half-open frame range (the last of a repeated name wins)."""
    phases = {}
    for line in path.read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            first, last, name = line.split()
            phases[name] = (int(first) - 1, int(last))
    return phases


@pytest.fixture(scope="module")
def trial(shared: Path):
    folder = shared / DBKS
    if not (folder / TRIAL).is_file():
        pytest.skip(f"{folder / TRIAL} is absent")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # duplicated frames and the missing DIP sensors
        recording = load(folder / TRIAL, format="dbks")
    return extract(recording), annotation(folder / ANNOTATION)


def test_annotation_matches_the_recording(trial) -> None:
    gist, phases = trial
    assert gist.n_frames == 282
    assert phases["retract-opening"] == (164, 233) and phases[".rest"] == (233, 282)


@pytest.mark.parametrize("finger", FINGERS_THAT_GRASP)
def test_fingers_are_mostly_idle_while_holding(trial, finger: str) -> None:
    labels = trial[0].fingers[finger].labels
    assert np.mean(labels[100:146] == 9) > 0.5


@pytest.mark.parametrize("finger", FINGERS_THAT_GRASP)
def test_fingers_are_mostly_opening_while_retracting(trial, finger: str) -> None:
    gist, phases = trial
    start, end = phases["retract-opening"]
    assert np.mean(np.isin(gist.fingers[finger].labels[start:end], OPENING)) > 0.5


@pytest.mark.parametrize("finger", FINGERS_THAT_GRASP)
def test_fingers_end_idle_in_the_final_rest(trial, finger: str) -> None:
    """The final rest ends idle; before that the opening may still run on.

    The data do not make the whole annotated rest idle: the first and ring fingers still
    open there (v2 steps of -0.058 rad at frame 248 and -0.072 rad at frame 243) and both
    abduct slightly at frame 254, so Eq. 3 (more than 18 of 20 nodes still) finds them idle
    only from frames 259 and 254. What holds for all three: within the rest there is only
    opening then idle, and the recording ends in an idle segment of at least 20 frames.
    """
    gist, phases = trial
    start, end = phases[".rest"]
    finger_gist = gist.fingers[finger]
    last = finger_gist.segments[-1]
    assert last.motion == 9 and last.end == end == gist.n_frames
    assert last.end - last.start >= 20
    rest = finger_gist.labels[start:end]
    assert set(rest.tolist()) <= {*OPENING, 9}
    assert np.all(np.diff((rest == 9).astype(int)) >= 0)  # once idle, idle to the end


def test_fast_path_equals_the_reference_on_real_recordings(shared: Path) -> None:
    folder = shared / DBKS
    files = [p for p in (folder / TRIAL, folder / "02_i_r_ex02-rad-021-grasp-su01.txt") if p.is_file()]
    if not files:
        pytest.skip(f"no DB-KS recordings in {folder}")
    for path in files:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            recording = load(path, format="dbks")
        for finger in recording.channel_map:
            values = recording.finger_values(finger)
            for sigma in (5.0, 20.0):
                np.testing.assert_array_equal(
                    extract_finger(values, sigma=sigma),
                    reference_gist(values, sigma=sigma, radius=truncation_radius(sigma)).labels,
                    err_msg=f"{path.name} {finger} sigma {sigma}",
                )
