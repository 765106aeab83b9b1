"""The presets' parameter sets: which NamedTuple each preset takes, its checks and its overrides.

`paper` takes `GistParams` (the paper's extractor, `gist_sim.gist.paper`); `robust` takes
`RobustParams` (`gist_sim.gist.robust`). Every check raises an `InputError` naming the
parameter, so a bad override and a bad gist file give the same one-line message.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from gist_sim import validate
from gist_sim.gist.paper import MAX_EPS, TRUNCATE_SIGMAS, GistParams, check_params, check_sigma
from gist_sim.gist.robust import RobustParams
from gist_sim.glove import MAX_FRAMES
from gist_sim.validate import InputError

#: The parameters of either preset.
Params = GistParams | RobustParams


def check_robust_params(params: RobustParams) -> RobustParams:
    """The robust parameters as floats and an int window, or an InputError naming the bad one.

    The ranges are those of `robust.check_params`, plus the paper's limits on sigma and eps
    and `truncate` <= TRUNCATE_SIGMAS (beyond it the Gaussian is below float precision).
    """
    floor = params.noise_floor
    if isinstance(floor, str) and floor != "auto":
        raise InputError(f"noise_floor must be 'auto' or a number >= 0, got {floor!r:.60}")
    return RobustParams(
        sigma=check_sigma(params.sigma),
        eps=validate.number(params.eps, "eps", 0.0, MAX_EPS, lo_open=True),
        noise_floor=floor if floor == "auto" else validate.number(floor, "noise_floor", 0.0),
        floor_scale=validate.number(params.floor_scale, "floor_scale", 0.0, lo_open=True),
        idle_weight=validate.number(params.idle_weight, "idle_weight", 0.0, lo_open=True),
        switch_penalty=validate.number(params.switch_penalty, "switch_penalty", 0.0),
        truncate=validate.number(params.truncate, "truncate", 0.0, TRUNCATE_SIGMAS, lo_open=True),
        floor_window=validate.whole(params.floor_window, "floor_window", 1, MAX_FRAMES),
        step_quantile=validate.number(params.step_quantile, "step_quantile", 0.0, 1.0),
        band_quantile=validate.number(params.band_quantile, "band_quantile", 0.0, 1.0),
    )


#: Per preset: its parameter type and the check that returns them normalised (or raises).
PRESETS: dict[str, tuple[type[Params], Callable[[Any], Params]]] = {
    "paper": (GistParams, check_params),
    "robust": (RobustParams, check_robust_params),
}


def check_preset(preset: object) -> str:
    """A known preset name, or an InputError that lists them."""
    return validate.choice(preset, "preset", tuple(PRESETS))


def preset_params(preset: str, **overrides: Any) -> Params:
    """The preset's defaults with `overrides`, checked; an unknown preset or parameter is an InputError."""
    kind, check = PRESETS[check_preset(preset)]
    unknown = sorted(set(overrides) - set(kind._fields))
    if unknown:
        raise InputError(
            f"unknown parameter {', '.join(map(repr, unknown))} for preset {preset!r}; "
            f"its parameters are {', '.join(kind._fields)}"
        )
    return check(kind(**overrides))
