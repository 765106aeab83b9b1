"""The demonstration slice a cap executes: a recording, its gist and the executed window.

The window is the twist phase (grasped -> cap turned) from the demonstration's phase
annotation, or any `frames=(start, end)`; the gist is extracted from the whole recording and
then cut to that window, so the smoothing near the window's edges sees the frames around it.
The refiner tunes the magnitudes of this slice and the replay executes it.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

from gist_sim import demo as demos
from gist_sim import gist as gists
from gist_sim import glove
from gist_sim.errors import GistSimError


@dataclass(frozen=True)
class Trial:
    """The recording to replay, its gist and the executed window [start, end) in frames."""

    recording: glove.GloveRecording
    gist: gists.ActionGist  # of the whole recording
    frames: tuple[int, int]
    path: Path
    window: str  # "twist" (from the annotation) or "frames" (given)

    @property
    def executed(self) -> gists.ActionGist:
        return self.gist.slice(*self.frames)


#: The bundled trial each cap replays and refines by default. Measured with the travel policy on
#: the robust gists (rotation, rollouts of 60, perturbed copies agreed): cap 1 trial 1 90.4 deg,
#: 57, no (trials 2-4 not converged: the robust extractor sees too little of the small cap's
#: finger motion); cap 2 trial 2 85.0, 40, yes; cap 3 trial 1 86.6, 58, no (trials 2-4 share its
#: gist and so its controls; none agreed with budget 120 or seeds 1-4 either); cap 4 trial 1
#: 86.6, 56, yes (trial 4's gist, middle 1 then 2, did not converge: 77.9). Trials 1 of caps 3
#: and 4 carry the paper's common twist gist (thumb 7, first 5, middle 2, ring 1). The committed
#: records use the robust objective and the 1.2 s hold: cap 1 (32 copies, 7,920 rollouts a
#: search) 90.1 deg, 15,840 in two searches (the first one's turn rested on the ring finger's v3,
#: an undetermined axis), 31 of 32 copies within 90 +- 10 (30 needed; with 16 copies: 90.3, 13 of
#: 16); caps 2-4 (16 copies, 2,040 a search) 89.0, 1,632; 88.1, 1,326; 86.5, 731; 16 of 16 each.
DEFAULT_TRIALS: dict[int, int] = {1: 1, 2: 2, 3: 1, 4: 1}


def demo_path(cap: int, demo: str | Path | None = None) -> Path:
    """The recording `demo`, else cap `cap`'s bundled trial `DEFAULT_TRIALS[cap]`."""
    return Path(demo) if demo is not None else demos.bundled_demo(cap, DEFAULT_TRIALS.get(cap, 1))


def load_trial(
    cap: int,
    demo: str | Path | None = None,
    frames: tuple[int, int] | None = None,
    preset: str = "paper",
    named_by: str | None = None,
    frames_given: bool = False,
) -> Trial:
    """Cap `cap`'s bundled trial `DEFAULT_TRIALS[cap]` (or the recording `demo`) with its window,
    its gist extracted with `preset` ("paper" or "robust").

    `named_by` is where `demo` and `frames` came from when not the options --demo and --frames
    (e.g. "cap3.json: gist_source"): the messages send the user there; `frames_given`: the
    frames came from --frames all the same (a record's recording, the user's window).
    """
    path = demo_path(cap, demo)
    if not path.is_file():
        what = "is a folder" if path.is_dir() else "not found"
        if named_by is None:
            raise GistSimError(f"demonstration {path} {what}: pass an existing recording to --demo")
        raise GistSimError(f"{named_by}.demo {path} {what}: give an existing recording there")
    has_truth = demos.truth_path(path).is_file()
    notes: list[warnings.WarningMessage] = []
    if has_truth:
        demonstration = demos.load_demo(path)
        recording, annotated = demonstration.recording, demonstration.truth.phase_range("twist")
    else:
        with warnings.catch_warnings(record=True) as notes:  # a file that is no recording says so first
            warnings.simplefilter("always")
            try:
                recording, annotated = glove.load(path), None
            except glove.UnknownFormatError:  # the replay and refiner take no --format
                given = "--demo" if named_by is None else f"{named_by}.demo"
                raise GistSimError(
                    f"{given} {path}: cannot tell its glove format from the content: give a recording of one "
                    f"of {', '.join(glove.FORMATS)} (docs/glove.md)"
                ) from None
        if frames is None:
            todo = "pass --frames START:END" if named_by is None else f"give {named_by}.frames [START, END]"
            raise GistSimError(
                f"{path} has no phase annotation ({demos.truth_path(path).name}): {todo} "
                "for the part to execute (grasped -> cap turned)"
            )
    window = frames if frames is not None else annotated
    start, end = window
    if not 0 <= start < end <= recording.n_frames:
        given = f"{named_by}.frames [{start}, {end}]"
        if named_by is None or frames_given:
            given = f"--frames {start}:{end}"
        n = recording.n_frames
        what = "is empty or reversed" if start >= end else f"is outside the recording's {n} frames"
        raise GistSimError(f"{given} {what}: choose 0 <= START < END <= {n}")
    for note in notes:  # the recording's own warnings, once the window is known to be good
        warnings.warn_explicit(note.message, note.category, note.filename, note.lineno)
    return Trial(
        recording,
        gists.extract(recording, preset),
        (start, end),
        path,
        "frames" if frames is not None else "twist",
    )
