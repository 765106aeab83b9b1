"""The demonstration slice a cap executes: a recording, its gist and the executed window.

The window is the twist phase (grasped -> cap turned) from the demonstration's phase
annotation, or any `frames=(start, end)`; the gist is extracted from the whole recording and
then cut to that window, so the smoothing near the window's edges sees the frames around it.
The refiner tunes the magnitudes of this slice and the replay executes it.
"""

from __future__ import annotations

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


#: The bundled trial each cap replays and refines by default: the first of trials 1-5 whose
#: refinement from the default magnitudes converges with its perturbed verification copies
#: agreeing (the refiner's own acceptance test; the robustness study's samples are seeded apart).
#: Measured (rotation, rollouts, copies agreed): cap 1 trial 1 86.7 deg, 55, yes. Cap 2 trial 1
#: 82.5, 60, not converged (its gist tops out at 82-84 deg on this hand); trial 2 86.0, 58, yes.
#: Cap 3 trial 1 90.3, 14, yes. Cap 4 trial 1 89.7, 56, no; trial 2 86.4, 60, no; trial 3 58.2,
#: not converged; trial 4 89.4, 41, yes. See the README's transfer section.
DEFAULT_TRIALS: dict[int, int] = {1: 1, 2: 2, 3: 1, 4: 4}


def demo_path(cap: int, demo: str | Path | None = None) -> Path:
    """The recording `demo`, else cap `cap`'s bundled trial `DEFAULT_TRIALS[cap]`."""
    return Path(demo) if demo is not None else demos.bundled_demo(cap, DEFAULT_TRIALS.get(cap, 1))


def load_trial(
    cap: int, demo: str | Path | None = None, frames: tuple[int, int] | None = None, preset: str = "paper"
) -> Trial:
    """Cap `cap`'s bundled trial `DEFAULT_TRIALS[cap]` (or the recording `demo`) with its window,
    its gist extracted with `preset` ("paper" or "robust")."""
    path = demo_path(cap, demo)
    if not path.is_file():
        raise GistSimError(f"demonstration {path} not found: pass an existing recording to --demo")
    has_truth = demos.truth_path(path).is_file()
    if has_truth:
        demonstration = demos.load_demo(path)
        recording, annotated = demonstration.recording, demonstration.truth.phase_range("twist")
    else:
        if frames is None:
            raise GistSimError(
                f"{path} has no phase annotation ({demos.truth_path(path).name}): pass --frames START:END "
                "for the part to execute (grasped -> cap turned)"
            )
        recording, annotated = glove.load(path), None
    window = frames if frames is not None else annotated
    start, end = window
    if not 0 <= start < end <= recording.n_frames:
        raise GistSimError(
            f"--frames {start}:{end} is outside the recording's {recording.n_frames} frames: "
            f"choose 0 <= START < END <= {recording.n_frames}"
        )
    return Trial(
        recording,
        gists.extract(recording, preset),
        (start, end),
        path,
        "frames" if frames is not None else "twist",
    )
