"""What every reader shares: the caller's request, the checks and warnings, and the final wrap."""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gist_sim import validate
from gist_sim.glove.channels import ChannelMap, load_channel_map, validate_channel_map
from gist_sim.glove.errors import GloveDataError, GloveDataWarning
from gist_sim.glove.recording import DEFAULT_RATE_HZ, RATE_RANGE_HZ, GloveRecording, check_values


@dataclass(frozen=True)
class Request:
    """What the caller of `load` asked for, beyond the file: units, rate and channel map."""

    units: str | None = None
    rate_hz: float | None = None
    channel_map: ChannelMap | Path | None = None


def finish(
    path: Path,
    values: np.ndarray,
    locate: Sequence[str],
    request: Request,
    *,
    channels: Sequence[str],
    units: str,
    fmt: str,
    channel_map: ChannelMap | None,
    time_s: np.ndarray | None = None,
    rate_hz: float | None = None,
    limits: tuple[float, float] | None = None,
    missing: Sequence[str] = (),
) -> GloveRecording:
    """Validate decoded frames and wrap them; `locate[i]` says where frame i is in the file.

    `channel_map` is the format's own map (None when the format cannot know one); the
    caller's `request.channel_map` replaces it.
    """
    n = values.shape[0]
    if n < 2:
        raise GloveDataError(f"{path}: {n} frame{'' if n == 1 else 's'}; a gist needs at least 2 frames")
    check_values(str(path), values, locate, channels)
    if time_s is not None:
        stored, rate_hz = rate_hz, rate_from_time(path, time_s, locate)
        if stored and not math.isclose(stored, rate_hz, rel_tol=0.01):  # read at the timestamps' silently
            raise GloveDataError(
                f"{path}: its timestamps give {rate_hz:.4g} Hz, its stored rate {stored:g} Hz; "
                "fix one of them"
            )
        if request.rate_hz and not math.isclose(request.rate_hz, rate_hz, rel_tol=0.01):
            raise GloveDataError(  # the duration would follow the timestamps, the rate not
                f"{path}: its timestamps give {rate_hz:.4g} Hz, not the {request.rate_hz:g} Hz of --rate; "
                "--rate is for files without time: leave it out"
            )
    else:
        if not (request.rate_hz or rate_hz):
            warnings.warn(
                f"{path}: no frame rate or timestamps in the file; read at {DEFAULT_RATE_HZ:g} Hz "
                "(pass --rate to give its rate)",
                GloveDataWarning,
                stacklevel=2,
            )
        rate_hz = request.rate_hz or rate_hz or DEFAULT_RATE_HZ
    validate.number(rate_hz, f"{path}: the frame rate", *RATE_RANGE_HZ, unit="Hz", error=GloveDataError)
    mapping = request.channel_map or channel_map
    where = str(path)
    if isinstance(mapping, Path):  # a map file that does not fit is named with the recording
        mapping, where = load_channel_map(mapping, channels), f"{mapping} (the channel map of {path})"
    if mapping is None:
        raise GloveDataError(
            f"{path}: cannot tell which of its {len(channels)} channels are v1..v4 of each "
            "finger; pass a channel map (--map map.json)"
        )
    validate_channel_map(mapping, len(channels), where)
    warn_repeats(path, values, rate_hz)
    if time_s is not None:
        warn_timing(path, time_s, rate_hz, locate)
    if limits is not None:
        absent = {channels.index(name) for name in missing}
        used = sorted({c.index for fingers in mapping.values() for c in fingers} - absent)
        warn_saturation(path, values, channels, limits, used)
    if missing:
        warn_missing(path, channels, mapping, missing)
    return GloveRecording(
        values=np.ascontiguousarray(values, dtype=np.float64),
        rate_hz=float(rate_hz),
        channels=tuple(channels),
        units=units,
        source=str(path),
        time_s=None if time_s is None else np.ascontiguousarray(time_s, dtype=np.float64),
        channel_map=mapping,
        format=fmt,
        missing=tuple(missing),
    )


def rate_from_time(path: Path, time_s: np.ndarray, locate: Sequence[str]) -> float:
    """The frame rate from the median time step; time must be finite and never decrease."""
    if not np.all(np.isfinite(time_s)):
        frame = int(np.flatnonzero(~np.isfinite(time_s))[0])
        raise GloveDataError(f"{path}, {locate[frame]}: timestamp {time_s[frame]} is not finite")
    steps = np.diff(time_s)
    backwards = np.flatnonzero(steps < 0)
    if backwards.size:
        i = int(backwards[0]) + 1
        raise GloveDataError(
            f"{path}, {locate[i]}: time goes backwards ({time_s[i]:g} s after "
            f"{time_s[i - 1]:g} s); sort the frames or fix the clock"
        )
    step = float(np.median(steps))
    if step <= 0:
        raise GloveDataError(f"{path}: the timestamps do not advance; cannot tell the frame rate")
    return 1.0 / step


def short_repeats(values: np.ndarray, longest: int) -> int:
    """Frames identical to their predecessor, in runs of at most `longest` between changes.

    Polling a glove faster than it updates repeats each frame a few times between real
    updates; a still hand gives long runs of identical frames, which are data.
    """
    same = np.all(values[1:] == values[:-1], axis=1).astype(np.int8)
    edges = np.diff(np.concatenate(([0], same, [0])))
    lengths = np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)
    return int(lengths[lengths <= longest].sum())


#: Runs of identical frames shorter than this count as over-polling, longer ones as stillness.
REPEAT_RUN_S = 0.1


def warn(message: str) -> None:
    warnings.warn(GloveDataWarning(message), stacklevel=4)


#: The frame rates gloves stream at (Hz): a rate from the timestamps outside them is most likely
#: another time unit (milliseconds read as seconds give 0.1 Hz for a 100 Hz glove).
GLOVE_RATES_HZ = (10.0, 2000.0)
#: A time step this many times the median is a gap: the real recordings here reach 8.7 but for
#: one VMG30 file (vmg30_palumbo/pen/0.txt, a 0.66 s gap of 66 steps, which warns).
GAP_STEPS = 50.0


def warn_timing(path: Path, time_s: np.ndarray, rate_hz: float, locate: Sequence[str]) -> None:
    """Warn of timestamps a glove would not write: a rate outside `GLOVE_RATES_HZ`, or a gap of
    more than `GAP_STEPS` frame steps (the gist treats the frames as evenly spaced)."""
    low, high = GLOVE_RATES_HZ
    if not low <= rate_hz <= high:
        warn(f"{path}: its timestamps give {rate_hz:.4g} Hz, outside the {low:g} Hz to {high:g} Hz "
             "gloves stream at: check the unit of its time column")  # fmt: skip
    steps = np.diff(time_s)
    i = int(np.argmax(steps))
    if steps[i] > GAP_STEPS / rate_hz:
        gap = steps[i]
        warn(f"{path}, {locate[i + 1]}: a gap of {gap:.3g} s in the timestamps ({gap * rate_hz:.0f} frame "
             "steps); the gist reads the frames as evenly spaced")  # fmt: skip


def warn_repeats(path: Path, values: np.ndarray, rate_hz: float) -> None:
    longest = max(2, round(REPEAT_RUN_S * rate_hz))
    repeats = short_repeats(values, longest)
    if repeats:
        warn(
            f"{path}: {repeats} of {values.shape[0]} frames repeat the previous frame exactly "
            f"in runs under {REPEAT_RUN_S:g} s (the glove was polled faster than it updates); "
            "kept, so frame numbers match the file"
        )


def warn_saturation(
    path: Path,
    values: np.ndarray,
    channels: Sequence[str],
    limits: tuple[float, float],
    used: Sequence[int],
) -> None:
    low, high = limits
    counts = ((values[:, used] <= low) | (values[:, used] >= high)).sum(axis=0)
    hit = [f"{channels[used[c]]} {counts[c]}" for c in np.flatnonzero(counts)]
    if hit:
        warn(
            f"{path}: {int(counts.sum())} samples of mapped channels sit at the sensor limit "
            f"{low:g} or {high:g} (saturated frames per channel: {', '.join(hit)})"
        )


def warn_missing(
    path: Path, channels: Sequence[str], channel_map: ChannelMap, missing: Sequence[str]
) -> None:
    missing_index = {channels.index(name) for name in missing}
    affected = [
        f"{finger} v{slot + 1}"
        for finger, mapping in channel_map.items()
        for slot, channel in enumerate(mapping)
        if channel.index in missing_index
    ]
    warn(
        f"{path}: this glove has no sensor for {', '.join(missing)}; they read as a constant 0, "
        f"so {', '.join(affected) or 'no mapped value'} carry no motion"
    )


#: Guessed as angles although at least this share of the values are whole numbers: a few
#: fractional cells in a file of counts, most likely, so the guess is said.
WHOLE_SHARE_WARNED = 0.99


def guessed_units(path: Path, values: np.ndarray) -> str:
    """Whole numbers are raw counts; otherwise radians, or degrees beyond one turn. A warning says
    where a few fractional values decided it (one 78.5 among counts read the whole recording as
    degrees, its saturation check off)."""
    fractional = int(np.count_nonzero(values != np.round(values)))  # one pass over the values
    if not fractional:
        return "raw"
    finite = np.abs(values[np.isfinite(values)])  # NaN and inf are refused later, naming the frame
    units = "deg" if finite.size and finite.max() > 2 * np.pi else "rad"
    if fractional <= (1.0 - WHOLE_SHARE_WARNED) * values.size:
        warn(f"{path}: read as {units} because {fractional} of its {values.size} values are not whole "
             "numbers; pass --units raw if they are counts")  # fmt: skip
    return units


def fixed_units(path: Path, request: Request, units: str, fmt: str) -> str:
    """Formats that store one unit: refuse a contradicting `units=` instead of mislabelling."""
    if request.units not in (None, units):
        raise GloveDataError(f"{path}: {fmt} files hold {units}; --units {request.units} does not apply")
    return units


def with_constant(
    values: np.ndarray, channels: Sequence[str], absent: Sequence[str]
) -> tuple[np.ndarray, tuple[str, ...]]:
    """Append constant-zero columns for channels the glove has no sensor for."""
    extra = np.zeros((values.shape[0], len(absent)))
    return np.hstack([values, extra]), (*channels, *absent)
