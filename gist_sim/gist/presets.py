"""`extract`: a recording's action gist with the `paper` or the `robust` preset.

`paper` is the paper's extractor (`gist_sim.gist.paper`, Eq. 1-3) bit for bit; `robust` is
the noise-floor, chain-MRF labelling of `gist_sim.gist.robust`, whose gists also carry the
per-segment determined axes and margins and the per-finger confidence and noise floors.
Overrides are the preset's parameter fields (`GistParams` or `RobustParams`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from gist_sim.gist.paper import GistParams, extract_finger
from gist_sim.gist.params import Params, preset_params
from gist_sim.gist.robust import RobustParams, robust_extract, robust_finger_labels
from gist_sim.gist.robust_segments import RobustFingerResult
from gist_sim.gist.schema import ActionGist, FingerGist
from gist_sim.glove import FINGERS, ChannelMap, GloveRecording


def _paper_fingers(
    recording: GloveRecording, params: GistParams, channel_map: ChannelMap
) -> dict[str, FingerGist]:
    return {
        name: FingerGist(extract_finger(recording.finger_values(name, channel_map), *params))
        for name in FINGERS
    }


def _robust_finger(result: RobustFingerResult) -> FingerGist:
    """A robust labelling as a `FingerGist` with its extras."""
    return FingerGist(
        result.labels,
        axes_determined=tuple(s.axes_determined for s in result.segments),
        margins=tuple(s.margin for s in result.segments),
        confidence=result.confidence,
        noise_floor=tuple(result.noise_floor.tolist()),
    )


def _robust_fingers(
    recording: GloveRecording, params: RobustParams, channel_map: ChannelMap
) -> dict[str, FingerGist]:
    return {name: _robust_finger(r) for name, r in robust_extract(recording, params, channel_map).items()}


#: Per preset: the per-finger gists of a recording.
_EXTRACTORS: dict[str, Callable[[GloveRecording, Any, ChannelMap], dict[str, FingerGist]]] = {
    "paper": _paper_fingers,
    "robust": _robust_fingers,
}

#: Per preset: the labels (N,) of one finger's (N, 4) v1..v4 values.
_LABELLERS: dict[str, Callable[[np.ndarray, Any], np.ndarray]] = {
    "paper": lambda values, params: extract_finger(values, *params),
    "robust": lambda values, params: robust_finger_labels(values, params).labels,
}


def extract(
    recording: GloveRecording, preset: str = "paper", channel_map: ChannelMap | None = None, **overrides: Any
) -> ActionGist:
    """The action gist of a recording, through its own channel map unless `channel_map` is given.

    `overrides` replace the preset's defaults (e.g. sigma=10, or switch_penalty=4 for robust);
    an unknown preset or parameter, or one out of range, is a one-line InputError.
    """
    params: Params = preset_params(preset, **overrides)
    fingers = _EXTRACTORS[preset](recording, params, channel_map or recording.channel_map)
    source = None if recording.source is None else str(recording.source)
    return ActionGist(fingers, params, float(recording.rate_hz), source, preset=preset)


def label_finger(values: np.ndarray, preset: str = "paper", **overrides: Any) -> np.ndarray:
    """Labels 1..9 for every frame of one finger's (N, 4) v1..v4 values with a preset."""
    params = preset_params(preset, **overrides)
    return _LABELLERS[preset](values, params)
