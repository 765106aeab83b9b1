"""The presets' parameter sets: which NamedTuple each preset takes, its checks and its overrides.

`paper` takes `GistParams` (the paper's extractor, `gist_sim.gist.paper`); `robust` takes
`RobustParams` (`gist_sim.gist.robust`). Every check raises an `InputError` naming the
parameter, so a bad override and a bad gist file give the same one-line message.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from gist_sim import validate
from gist_sim.gist.paper import GistParams, check_params
from gist_sim.gist.robust import RobustParams
from gist_sim.gist.robust import check_params as check_robust_params
from gist_sim.validate import InputError

#: The parameters of either preset.
Params = GistParams | RobustParams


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
