"""Glove recordings: one `GloveRecording` type, the per-finger channel map, and the readers.

Every reader normalises to one convention: flexion positive (closing a finger increases
the value). The channel map picks, per finger, the four channels the gist algorithm
needs (paper Sec. 4, Fig. 3), each with a sign:
v1 distal, v2 proximal-intermediate, v3 abduction (thumb: rotation), v4 MCP (thumb: abduction).

`load(path)` reads any supported format (detected from the content, or named with
`format=`); `save_csv` writes the project's canonical `cyberglove-csv`. Bad input raises
`GloveDataError` naming the file, the line and the problem; suspicious but usable input
(duplicated frames, saturated channels, missing sensors) gives a `GloveDataWarning`.
"""

from __future__ import annotations

import datetime
import functools
import io
import os
import subprocess
import sys
import tokenize
import warnings
import zipfile
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, NamedTuple

import numpy as np

from gist_sim import validate
from gist_sim.files import write_atomically
from gist_sim.paths import REPO_ROOT

FINGERS: tuple[str, ...] = ("thumb", "first", "middle", "ring", "little")

#: The 22-value CyberGlove stream, 0-based, as Shadow's driver and the CyberGlove manual order it.
CYBERGLOVE_CHANNELS: tuple[str, ...] = (
    "thumb_rotation", "thumb_mcp", "thumb_ip", "thumb_abduction",
    "index_mcp", "index_pip", "index_dip",
    "middle_mcp", "middle_pip", "middle_dip", "middle_index_abduction",
    "ring_mcp", "ring_pip", "ring_dip", "ring_middle_abduction",
    "little_mcp", "little_pip", "little_dip", "little_ring_abduction",
    "palm_arch", "wrist_pitch", "wrist_yaw",
)  # fmt: skip

UNITS: tuple[str, ...] = ("raw", "rad", "deg")

#: Raw CyberGlove counts are 8-bit: a channel at 0 or 255 has hit the end of its range.
CYBERGLOVE_RAW_LIMITS: tuple[float, float] = (0.0, 255.0)

#: Frame rate assumed for a cyberglove-csv without a `time_s` column (pass `rate_hz=` to change).
DEFAULT_RATE_HZ = 100.0

#: Frame rates accepted (Hz): gloves stream at 10 Hz to 2 kHz; the range leaves two decades
#: either side, and keeps frame times and tick counts far from overflow.
RATE_RANGE_HZ: tuple[float, float] = (0.1, 100_000.0)
#: Most frames in a recording or gist: 28 h at 100 Hz, 83 min at 2 kHz.
MAX_FRAMES = 10_000_000
#: Most values (frames x channels) in one recording: 800 MB as float64.
MAX_VALUES = 100_000_000
#: Largest |value| accepted: raw counts reach 1000, angles a few thousand degrees. The bound
#: keeps every sum and difference in the extractor finite (1e308 would overflow to inf/NaN).
MAX_ABS_VALUE = 1e9
#: Longest line of a text recording: a transposed CyberGlove III dump holds one channel of the
#: whole recording on a line (the bundled 7-minute one: 169 kB).
MAX_LINE_CHARS = 4 * 2**20
#: How messages name a recording ("no such file", "give a regular file").
RECORDING = "file"


class GloveDataError(validate.InputError):
    """A recording that cannot be read; the message names the file, the line and the problem."""


class GloveDataWarning(UserWarning):
    """A recording that loads but looks suspicious: repeated frames, saturated or absent sensors."""


class SignedChannel(NamedTuple):
    """One glove channel feeding one of v1..v4, with the sign that fits the convention."""

    index: int
    sign: float = 1.0


#: Per finger, the channels for (v1, v2, v3, v4).
ChannelMap = dict[str, tuple[SignedChannel, SignedChannel, SignedChannel, SignedChannel]]


def _signed(*pairs: tuple[int, float]) -> tuple[SignedChannel, ...]:
    return tuple(SignedChannel(i, s) for i, s in pairs)


#: The default map for the 22-channel CyberGlove stream (issue 2, Sec. 2).
CYBERGLOVE_MAP: ChannelMap = {
    "thumb": _signed((2, 1), (1, 1), (0, 1), (3, 1)),
    "first": _signed((6, 1), (5, 1), (10, 1), (4, 1)),
    "middle": _signed((9, 1), (8, 1), (14, 1), (7, 1)),
    "ring": _signed((13, 1), (12, 1), (18, 1), (11, 1)),
    "little": _signed((17, 1), (16, 1), (18, -1), (15, 1)),
}


@dataclass(frozen=True)
class GloveRecording:
    """A glove recording normalised to flexion-positive values.

    `values` is float64 (N frames, C channels); `units` is "raw", "rad" or "deg";
    `channel_map` is the map that fits these channels (used by `gist.extract` by default);
    `missing` names channels the glove has no sensor for (they hold a constant).
    """

    values: np.ndarray
    rate_hz: float
    channels: tuple[str, ...]
    units: str
    source: str | None = None
    time_s: np.ndarray | None = None
    channel_map: ChannelMap = field(default_factory=lambda: dict(CYBERGLOVE_MAP))
    format: str = "cyberglove-csv"
    missing: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        """Refuse what the extractor cannot use: a bad rate, non-finite, complex or huge values."""
        where = self.source or "recording"
        validate.number(self.rate_hz, f"{where}: rate_hz", *RATE_RANGE_HZ, unit="Hz", error=GloveDataError)
        validate.choice(self.units, f"{where}: units", UNITS, error=GloveDataError)
        values = self.values
        if not isinstance(values, np.ndarray) or values.ndim != 2 or values.dtype.kind not in "biuf":
            raise GloveDataError(f"{where}: values must be a real (frames, channels) array of numbers")
        if values.shape[1] != len(self.channels):
            raise GloveDataError(
                f"{where}: {values.shape[1]} value columns for {len(self.channels)} channels"
            )
        _check_values(where, values, None, self.channels)

    @property
    def n_frames(self) -> int:
        return int(self.values.shape[0])

    @property
    def duration_s(self) -> float:
        """Seconds from the first to the last frame."""
        if self.time_s is not None:
            return float(self.time_s[-1] - self.time_s[0])
        return (self.n_frames - 1) / self.rate_hz

    def finger_values(self, finger: str, channel_map: ChannelMap | None = None) -> np.ndarray:
        """The (N, 4) signed v1..v4 source values of one finger (before differencing)."""
        mapping = (channel_map or self.channel_map)[finger]
        columns = [self.values[:, ch.index] * ch.sign for ch in mapping]
        return np.stack(columns, axis=1)


# ---------------------------------------------------------------------------------------------
# Text tables with line numbers


def _split(line: str, delimiter: str | None) -> list[str]:
    return [cell.strip() for cell in line.split(delimiter)]


def _read_lines(path: Path) -> list[tuple[int, str]]:
    """Non-blank lines of a text file with their 1-based numbers; empty file is an error."""
    text = validate.read_text(path, RECORDING, validate.MAX_RECORDING_BYTES, GloveDataError)
    numbered = [(i + 1, line) for i, line in enumerate(text.splitlines()) if line.strip()]
    if not numbered:
        raise GloveDataError(f"{path}: the file is empty; record at least 2 frames")
    longest = max(numbered, key=lambda item: len(item[1]))
    if len(longest[1]) > MAX_LINE_CHARS:
        raise GloveDataError(
            f"{path}, line {longest[0]}: {len(longest[1])} characters; a recording line may have "
            f"at most {MAX_LINE_CHARS} (is this a glove recording?)"
        )
    return numbered


def _parse_rows(
    path: Path,
    numbered: Sequence[tuple[int, str]],
    delimiter: str | None,
    n_columns: int,
    usecols: Sequence[int] | None = None,
    column_names: Sequence[str] | None = None,
) -> np.ndarray:
    """Parse numeric rows, each with exactly `n_columns` cells; errors name the line and cell.

    numpy parses the whole block at once; only when that fails do we walk the rows to find
    the first bad cell, so good files stay fast and bad files get a precise message.
    """
    for number, text in numbered:
        found = len(_split(text, delimiter))
        if found != n_columns:
            raise GloveDataError(
                f"{path}, line {number}: {found} column{'' if found == 1 else 's'}, "
                f"expected {n_columns} "
                "(one value per column of the header)"
            )
    texts = [text for _, text in numbered]
    if not texts:
        return np.empty((0, len(usecols) if usecols is not None else n_columns))
    try:
        return np.loadtxt(texts, delimiter=delimiter, usecols=usecols, ndmin=2, dtype=np.float64)
    except ValueError as error:
        for number, text in numbered:
            cells = _split(text, delimiter)
            for position in usecols if usecols is not None else range(n_columns):
                if not _is_number(cells[position]):
                    name = column_names[position] if column_names else f"column {position + 1}"
                    raise GloveDataError(
                        f"{path}, line {number}: {cells[position]!r} in {name} is not a number"
                    ) from None
        raise GloveDataError(f"{path}: cannot parse the numbers ({error})") from None


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


# ---------------------------------------------------------------------------------------------
# Checks shared by every reader


@dataclass(frozen=True)
class _Request:
    """What the caller of `load` asked for, beyond the file: units, rate and channel map."""

    units: str | None = None
    rate_hz: float | None = None
    channel_map: ChannelMap | Path | None = None


def _finish(
    path: Path,
    values: np.ndarray,
    locate: Sequence[str],
    request: _Request,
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
    _check_values(str(path), values, locate, channels)
    if time_s is not None:
        rate_hz = _rate_from_time(path, time_s, locate)
    rate_hz = request.rate_hz or rate_hz or DEFAULT_RATE_HZ
    validate.number(rate_hz, f"{path}: the frame rate", *RATE_RANGE_HZ, unit="Hz", error=GloveDataError)
    mapping = request.channel_map or channel_map
    if isinstance(mapping, Path):
        mapping = load_channel_map(mapping, channels)
    if mapping is None:
        raise GloveDataError(
            f"{path}: cannot tell which of its {len(channels)} channels are v1..v4 of each "
            "finger; pass a channel map (--map map.json)"
        )
    validate_channel_map(mapping, len(channels), str(path))
    _warn_repeats(path, values, rate_hz)
    if limits is not None:
        absent = {channels.index(name) for name in missing}
        used = sorted({c.index for fingers in mapping.values() for c in fingers} - absent)
        _warn_saturation(path, values, channels, limits, used)
    if missing:
        _warn_missing(path, channels, mapping, missing)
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


def _check_values(
    where: str, values: np.ndarray, locate: Sequence[str] | None, channels: Sequence[str]
) -> None:
    """At most MAX_FRAMES frames, every value finite and within +-MAX_ABS_VALUE.

    `locate[i]` says where frame i is in the file (None: "frame i").
    """
    if values.shape[0] > MAX_FRAMES:
        raise GloveDataError(f"{where}: {values.shape[0]} frames; at most {MAX_FRAMES} are supported")
    bad = ~(np.abs(values) <= MAX_ABS_VALUE)  # NaN compares False
    if bad.any():
        frame, channel = np.argwhere(bad)[0]
        place = f"frame {frame}" if locate is None else locate[frame]
        raise GloveDataError(
            f"{where}, {place}: {values[frame, channel]} in {channels[channel]}; fill or cut the gap "
            f"(values must be finite and within +-{MAX_ABS_VALUE:g})"
        )


def _rate_from_time(path: Path, time_s: np.ndarray, locate: Sequence[str]) -> float:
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


def _warn(message: str) -> None:
    warnings.warn(GloveDataWarning(message), stacklevel=4)


def _warn_repeats(path: Path, values: np.ndarray, rate_hz: float) -> None:
    longest = max(2, round(REPEAT_RUN_S * rate_hz))
    repeats = short_repeats(values, longest)
    if repeats:
        _warn(
            f"{path}: {repeats} of {values.shape[0]} frames repeat the previous frame exactly "
            f"in runs under {REPEAT_RUN_S:g} s (the glove was polled faster than it updates); "
            "kept, so frame numbers match the file"
        )


def _warn_saturation(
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
        _warn(
            f"{path}: {int(counts.sum())} samples of mapped channels sit at the sensor limit "
            f"{low:g} or {high:g} (saturated frames per channel: {', '.join(hit)})"
        )


def _warn_missing(
    path: Path, channels: Sequence[str], channel_map: ChannelMap, missing: Sequence[str]
) -> None:
    missing_index = {channels.index(name) for name in missing}
    affected = [
        f"{finger} v{slot + 1}"
        for finger, mapping in channel_map.items()
        for slot, channel in enumerate(mapping)
        if channel.index in missing_index
    ]
    _warn(
        f"{path}: this glove has no sensor for {', '.join(missing)}; they read as a constant 0, "
        f"so {', '.join(affected) or 'no mapped value'} carry no motion"
    )


# ---------------------------------------------------------------------------------------------
# Channel maps


def validate_channel_map(channel_map: ChannelMap, n_channels: int, where: str = "map") -> None:
    """Raise `GloveDataError` unless every finger has four signed channels below n_channels."""
    absent = [finger for finger in FINGERS if finger not in channel_map]
    if absent:
        raise GloveDataError(f"{where}: the channel map has no entry for {', '.join(absent)}")
    for finger in FINGERS:
        mapping = channel_map[finger]
        if len(mapping) != 4:
            raise GloveDataError(f"{where}: {finger} maps {len(mapping)} channels; give four (v1 v2 v3 v4)")
        for slot, channel in enumerate(mapping):
            if not 0 <= channel.index < n_channels:
                raise GloveDataError(
                    f"{where}: {finger} v{slot + 1} uses channel {channel.index}, but the "
                    f"recording has channels 0..{n_channels - 1}"
                )
            if channel.sign not in (1.0, -1.0):
                raise GloveDataError(f"{where}: {finger} v{slot + 1} has sign {channel.sign:g}; use 1 or -1")


def map_by_name(channels: Sequence[str], names: dict[str, Sequence[str]]) -> ChannelMap:
    """A channel map from channel names per finger; a leading '-' on a name flips its sign."""
    return {
        finger: tuple(  # type: ignore[misc]
            SignedChannel(channels.index(name.lstrip("-")), -1.0 if name[0] == "-" else 1.0)
            for name in names[finger]
        )
        for finger in FINGERS
    }


#: The default CyberGlove map by channel name: fits any glove whose channels carry these names.
CYBERGLOVE_MAP_NAMES: dict[str, tuple[str, ...]] = {
    finger: tuple(("-" if ch.sign < 0 else "") + CYBERGLOVE_CHANNELS[ch.index] for ch in mapping)
    for finger, mapping in CYBERGLOVE_MAP.items()
}


def _map_for(channels: Sequence[str]) -> ChannelMap | None:
    """The map of the first known glove (CyberGlove, Manus, VMG30) whose names all appear."""
    for names in (CYBERGLOVE_MAP_NAMES, MANUS_MAP_NAMES, VMG30_MAP_NAMES):
        needed = {name.lstrip("-") for finger in names.values() for name in finger}
        if needed <= set(channels):
            return map_by_name(channels, names)
    return None


def load_channel_map(path: str | Path, channels: Sequence[str] = CYBERGLOVE_CHANNELS) -> ChannelMap:
    """Read a `--map` JSON file: `{"thumb": [[2, 1], [1, 1], [0, 1], [3, 1]], ...}`.

    Each finger lists v1..v4; an entry is a channel index, a channel name (from `channels`),
    or a pair [channel, sign] with sign 1 or -1 (default 1). Errors name the file and key.
    """
    path = Path(path)
    data = validate.read_json(path, "channel-map file", GloveDataError)
    if not isinstance(data, dict):
        raise GloveDataError(f"{path}: the map must be a JSON object with one key per finger")
    unknown = sorted(set(data) - set(FINGERS))
    if unknown:
        raise GloveDataError(
            f"{path}: unknown finger {', '.join(unknown)}; the fingers are {', '.join(FINGERS)}"
        )
    channel_map: ChannelMap = {}
    for finger in FINGERS:
        if finger not in data:
            raise GloveDataError(f"{path}: no entry for {finger}; give all five fingers")
        entries = data[finger]
        if not isinstance(entries, list) or len(entries) != 4:
            raise GloveDataError(f"{path}: {finger} must list four channels (v1 v2 v3 v4)")
        channel_map[finger] = tuple(  # type: ignore[assignment]
            _map_entry(path, finger, slot, entry, channels) for slot, entry in enumerate(entries)
        )
    return channel_map


def _map_entry(path: Path, finger: str, slot: int, entry: object, channels: Sequence[str]) -> SignedChannel:
    where = f"{path}: {finger} v{slot + 1}"
    channel, sign = entry if isinstance(entry, list) and len(entry) == 2 else (entry, 1)
    if isinstance(channel, str):
        if channel not in channels:
            raise GloveDataError(f"{where}: unknown channel name {channel!r}")
        channel = channels.index(channel)
    if isinstance(channel, bool) or not isinstance(channel, int) or channel < 0:
        raise GloveDataError(f"{where}: {entry!r} is not a channel; use an index, a name or [channel, sign]")
    if isinstance(sign, bool) or sign not in (1, -1):
        raise GloveDataError(f"{where}: sign {sign!r}; use 1 or -1")
    return SignedChannel(channel, float(sign))


# ---------------------------------------------------------------------------------------------
# cyberglove-csv: the project's canonical format


def _guess_units(values: np.ndarray) -> str:
    """Whole numbers are raw counts; otherwise radians, or degrees beyond one turn."""
    if values.size == 0 or np.all(values == np.round(values)):
        return "raw"
    finite = np.abs(values[np.isfinite(values)])  # NaN and inf are refused later, naming the frame
    return "deg" if finite.size and finite.max() > 2 * np.pi else "rad"


def _read_cyberglove_csv(path: Path, request: _Request) -> GloveRecording:
    numbered = _read_lines(path)
    header_line, header_text = numbered[0]
    header = _split(header_text, ",")
    if _is_number(header[0]):
        raise GloveDataError(
            f"{path}, line {header_line}: no header row; start the file with "
            f"'time_s,{CYBERGLOVE_CHANNELS[0]},{CYBERGLOVE_CHANNELS[1]},...'"
        )
    has_time = header[0].lower() == "time_s"
    n_channels = len(header) - has_time
    if n_channels != len(CYBERGLOVE_CHANNELS):
        raise GloveDataError(
            f"{path}, line {header_line}: the header has {n_channels} channel columns; "
            f"cyberglove-csv needs the {len(CYBERGLOVE_CHANNELS)} CyberGlove channels in "
            "stream order (after an optional time_s column)"
        )
    body = numbered[1:]
    table = _parse_rows(path, body, ",", len(header), column_names=header)
    values = table[:, 1:] if has_time else table
    units = request.units or _guess_units(values)
    return _finish(
        path,
        values,
        [f"line {number}" for number, _ in body],
        request,
        channels=CYBERGLOVE_CHANNELS,
        units=units,
        fmt="cyberglove-csv",
        channel_map=dict(CYBERGLOVE_MAP),
        time_s=table[:, 0] if has_time else None,
        limits=CYBERGLOVE_RAW_LIMITS if units == "raw" else None,
    )


def _cyberglove_stream(recording: GloveRecording) -> np.ndarray:
    """The recording's values as the 22-channel CyberGlove stream, found by channel name."""
    absent = [name for name in CYBERGLOVE_CHANNELS if name not in recording.channels]
    if absent:
        raise GloveDataError(
            f"{recording.source or 'recording'}: cyberglove-csv holds the 22 CyberGlove "
            f"channels, and this {recording.format} recording lacks {', '.join(absent[:4])}"
            f"{'...' if len(absent) > 4 else ''}; save it with save_npz instead"
        )
    return recording.values[:, [recording.channels.index(n) for n in CYBERGLOVE_CHANNELS]]


def save_csv(recording: GloveRecording, path: str | Path) -> Path:
    """Write `recording` as canonical cyberglove-csv: header, `time_s`, the 22 channels.

    Raw counts are written as integers, angles as shortest round-trip decimals, so
    `load(save_csv(r, p))` gives back the same values, time and units (degrees are
    recognised when some value exceeds 2 pi; otherwise load with units="deg"). The channel
    map is not stored: the file reads back with the default CyberGlove map.
    """
    path = Path(path)
    stream = _cyberglove_stream(recording)
    time_s = recording.time_s
    if time_s is None:
        time_s = np.arange(recording.n_frames) / recording.rate_hz
    if recording.units == "raw":
        if not np.all(stream == np.round(stream)):
            raise GloveDataError(
                f"{recording.source or 'recording'}: units are raw but the values are not "
                "whole counts; set units to 'rad' or 'deg'"
            )
        rows = [",".join(map(str, row)) for row in stream.astype(np.int64).tolist()]
    else:
        rows = [",".join(map(repr, row)) for row in stream.tolist()]
    lines = ["time_s," + ",".join(CYBERGLOVE_CHANNELS)]
    lines += [f"{t!r},{row}" for t, row in zip(time_s.tolist(), rows, strict=True)]
    text = "\n".join(lines) + "\n"
    write_atomically(path, lambda temporary: temporary.write_bytes(text.encode("utf-8")), GloveDataError)
    return path


# ---------------------------------------------------------------------------------------------
# npz: values, rate and channel names in a numpy archive


def _savez(path: Path, arrays: dict[str, np.ndarray]) -> None:
    with path.open("wb") as stream:  # a stream, so numpy never appends its own suffix
        np.savez(stream, **arrays)


def save_npz(recording: GloveRecording, path: str | Path) -> Path:
    """Write any recording as `.npz` (values, rate_hz, channels, units, time_s if known)."""
    path = Path(path)
    arrays: dict[str, np.ndarray] = {
        "values": recording.values,
        "rate_hz": np.float64(recording.rate_hz),
        "channels": np.array(recording.channels),
        "units": np.array(recording.units),
    }
    if recording.time_s is not None:
        arrays["time_s"] = recording.time_s
    write_atomically(path, lambda temporary: _savez(temporary, arrays), GloveDataError)
    return path


#: Per array of a recording .npz: the numpy dtype kinds it may have, its number of dimensions
#: and how to say both. Object (pickled), complex and structured arrays are refused.
NPZ_ARRAYS: dict[str, tuple[str, int, str, str]] = {
    "values": ("biuf", 2, "(N, C)", "real numbers"),
    "time_s": ("iuf", 1, "(N,)", "real numbers"),
    "rate_hz": ("iuf", 0, "() (one number)", "a real number"),
    "channels": ("US", 1, "(C,)", "channel names"),
    "units": ("US", 0, "() (one name)", "a name"),
}

#: Failures of numpy's and zipfile's parsers on a damaged archive (numpy parses a .npy header
#: with tokenize and ast.literal_eval, hence the syntax errors).
_ZIP_ERRORS = (zipfile.BadZipFile, zipfile.LargeZipFile, zlib.error, EOFError, ValueError, OSError,
               RuntimeError, NotImplementedError, KeyError, SyntaxError, tokenize.TokenError,
               MemoryError)  # fmt: skip


def _npz_headers(path: Path, stream: IO[bytes]) -> dict[str, tuple[tuple[int, ...], np.dtype]]:
    """Shape and dtype of each known array, from the .npy headers, before any data is read.

    Refuses a dtype or dimension `NPZ_ARRAYS` does not allow and arrays over MAX_VALUES items,
    so a 1 KB file declaring shape (1e11, 22) costs nothing.
    """
    headers = {}
    with zipfile.ZipFile(stream) as archive:
        for info in archive.infolist():
            name = info.filename.removesuffix(".npy")
            if name not in NPZ_ARRAYS:
                continue
            with archive.open(info) as member:
                version = np.lib.format.read_magic(member)
                if version not in ((1, 0), (2, 0)):
                    raise ValueError(f"'{name}' has .npy version {version}; save it with numpy's np.savez")
                read_header = (
                    np.lib.format.read_array_header_1_0
                    if version == (1, 0)
                    else (np.lib.format.read_array_header_2_0)
                )
                shape, _, dtype = read_header(member)
            kinds, ndim, shape_text, kind_text = NPZ_ARRAYS[name]
            if dtype.kind not in kinds or dtype.names is not None:
                raise GloveDataError(f"{path}: '{name}' holds {dtype}; expected {kind_text}")
            if len(shape) != ndim:
                raise GloveDataError(f"{path}: '{name}' has shape {shape}; expected {shape_text}")
            if np.prod(shape, dtype=float) * dtype.itemsize > 8 * MAX_VALUES:
                raise GloveDataError(
                    f"{path}: '{name}' declares shape {shape}; at most {MAX_VALUES} values are supported"
                )
            headers[name] = (shape, dtype)
    return headers


def _read_npz(path: Path, request: _Request) -> GloveRecording:
    with validate.open_regular(path, RECORDING, validate.MAX_RECORDING_BYTES, GloveDataError) as stream:
        try:
            headers = _npz_headers(path, stream)
            stream.seek(0)
            with np.load(stream, allow_pickle=False) as archive:
                arrays = {name: archive[name] for name in headers}
                files = archive.files
        except GloveDataError:
            raise
        except _ZIP_ERRORS as error:
            raise GloveDataError(f"{path}: not a readable .npz archive ({error})") from None
    if "values" not in arrays:
        raise GloveDataError(f"{path}: the archive has no 'values' array (it has {', '.join(files)})")
    values = arrays["values"].astype(np.float64)
    if "channels" in arrays:
        channels = tuple(str(c) for c in arrays["channels"])
    elif values.shape[1] == len(CYBERGLOVE_CHANNELS):
        channels = CYBERGLOVE_CHANNELS
    else:
        channels = tuple(f"channel_{c}" for c in range(values.shape[1]))
    if len(channels) != values.shape[1]:
        raise GloveDataError(
            f"{path}: 'values' has {values.shape[1]} columns but 'channels' names {len(channels)}"
        )
    stored_units = None
    if "units" in arrays:
        stored_units = validate.choice(str(arrays["units"]), f"{path}: 'units'", UNITS, error=GloveDataError)
    time_s = arrays["time_s"].astype(np.float64) if "time_s" in arrays else None
    rate_hz = None
    if "rate_hz" in arrays:
        rate_hz = validate.number(arrays["rate_hz"].item(), f"{path}: 'rate_hz'", *RATE_RANGE_HZ, unit="Hz",
                                  error=GloveDataError)  # fmt: skip
    if time_s is not None and time_s.shape != (values.shape[0],):
        raise GloveDataError(f"{path}: 'time_s' has {time_s.size} entries for {len(values)} frames")
    units = request.units or stored_units or _guess_units(values)
    return _finish(
        path,
        values,
        [f"frame {i}" for i in range(values.shape[0])],
        request,
        channels=channels,
        units=units,
        fmt="npz",
        channel_map=_map_for(channels),
        time_s=time_s,
        rate_hz=rate_hz,
        limits=CYBERGLOVE_RAW_LIMITS if units == "raw" and _map_for(channels) else None,
    )


# ---------------------------------------------------------------------------------------------
# Formats of published glove datasets


def _fixed_units(path: Path, request: _Request, units: str, fmt: str) -> str:
    """Formats that store one unit: refuse a contradicting `units=` instead of mislabelling."""
    if request.units not in (None, units):
        raise GloveDataError(f"{path}: {fmt} files hold {units}; --units {request.units} does not apply")
    return units


def _with_constant(
    values: np.ndarray, channels: Sequence[str], absent: Sequence[str]
) -> tuple[np.ndarray, tuple[str, ...]]:
    """Append constant-zero columns for channels the glove has no sensor for."""
    extra = np.zeros((values.shape[0], len(absent)))
    return np.hstack([values, extra]), (*channels, *absent)


#: DB-KS / CyberGlove manual order: the 22-value stream plus an unused index-abduction slot.
DBKS_CHANNELS: tuple[str, ...] = (
    *CYBERGLOVE_CHANNELS[:7], "index_absolute_abduction", *CYBERGLOVE_CHANNELS[7:]
)  # fmt: skip

#: The DIP slots the 18-sensor CyberGlove does not measure (DB-KS fills them with estimates).
DBKS_ABSENT: tuple[str, ...] = ("index_dip", "middle_dip", "ring_dip", "little_dip")

#: The DB-KS map: the CyberGlove map by name, so first v3 is slot 11, not 10.
DBKS_MAP: ChannelMap = map_by_name(DBKS_CHANNELS, CYBERGLOVE_MAP_NAMES)


def _wall_clock_seconds(table: np.ndarray) -> np.ndarray:
    """Seconds since the first frame from DB-KS's year month day hour minute second columns."""
    days = np.array([_date_ordinal(*row) for row in table[:, :3].astype(np.int64).tolist()])
    days -= days[0]  # before scaling to seconds: absolute day counts would cost microseconds
    seconds = ((days * 24 + table[:, 3]) * 60 + table[:, 4]) * 60 + table[:, 5]
    return seconds - seconds[0]


@functools.lru_cache(maxsize=64)
def _date_ordinal(year: int, month: int, day: int) -> int:
    return datetime.date(year, month, day).toordinal()


def _read_dbks(path: Path, request: _Request) -> GloveRecording:
    """DB-KS (H-BRS GraspDB14) text: 6 clock columns, switch state, 23 angles in rad.

    The angles store flexion negative, so every slot is negated (as the database's own
    tools do); the four DIP slots hold estimates, not measurements, and read as 0.
    """
    numbered = _read_lines(path)
    table = _parse_rows(path, numbered, None, 30)
    locate = [f"line {number}" for number, _ in numbered]
    try:
        with np.errstate(invalid="ignore"):  # a NaN or huge date cell fails in datetime.date below
            time_s = _wall_clock_seconds(table)
    except (ValueError, OverflowError) as error:
        raise GloveDataError(f"{path}: the date columns are not a valid date ({error})") from None
    values = -table[:, 7:]
    for name in DBKS_ABSENT:
        values[:, DBKS_CHANNELS.index(name)] = 0.0
    switched_off = int(np.sum(table[:, 6] == 0))
    if switched_off:
        _warn(f"{path}: {switched_off} frames were recorded with the glove switch off")
    return _finish(
        path,
        values,
        locate,
        request,
        channels=DBKS_CHANNELS,
        units=_fixed_units(path, request, "rad", "dbks"),
        fmt="dbks",
        channel_map=DBKS_MAP,
        time_s=time_s,
        missing=DBKS_ABSENT,
    )


#: The 20 ergonomic angles of a Manus Metagloves export, in degrees, flexion positive.
MANUS_CHANNELS: tuple[str, ...] = tuple(
    f"{finger}_{joint}"
    for finger, joints in (
        ("Thumb", ("CMC_Spread", "CMC_Flex", "PIP_Flex", "DIP_Flex")),
        *((f, ("MCP_Spread", "MCP_Flex", "PIP_Flex", "DIP_Flex"))
          for f in ("Index", "Middle", "Ring", "Pinky")),
    )
    for joint in joints
)  # fmt: skip

#: Manus: thumb IP is "DIP", thumb MCP "PIP", rotation across the palm is CMC flexion;
#: spread is one hand-frame angle per finger, positive towards the thumb for every finger,
#: which is the direction the CyberGlove map's v3 takes (so no finger flips its sign).
MANUS_MAP_NAMES: dict[str, tuple[str, ...]] = {
    "thumb": ("Thumb_DIP_Flex", "Thumb_PIP_Flex", "Thumb_CMC_Flex", "Thumb_CMC_Spread"),
    **{
        finger: (f"{name}_DIP_Flex", f"{name}_PIP_Flex", f"{name}_MCP_Spread", f"{name}_MCP_Flex")
        for finger, name in zip(FINGERS[1:], ("Index", "Middle", "Ring", "Pinky"), strict=True)
    },
}
MANUS_MAP: ChannelMap = map_by_name(MANUS_CHANNELS, MANUS_MAP_NAMES)

MANUS_TIME = "Elapsed_Time_In_Milliseconds"


def _read_manus_csv(path: Path, request: _Request) -> GloveRecording:
    """Manus Metagloves export: any CSV whose header has the 20 ergonomic angles (degrees)."""
    numbered = _read_lines(path)
    header_line, header_text = numbered[0]
    header = _split(header_text, ",")
    absent = [name for name in (MANUS_TIME, *MANUS_CHANNELS) if name not in header]
    if absent:
        raise GloveDataError(
            f"{path}, line {header_line}: the header lacks {', '.join(absent[:3])}"
            f"{'...' if len(absent) > 3 else ''}; a Manus export needs "
            f"{MANUS_TIME} and the 20 ergonomic angles"
        )
    usecols = [header.index(name) for name in (MANUS_TIME, *MANUS_CHANNELS)]
    body = numbered[1:]
    table = _parse_rows(path, body, ",", len(header), usecols=usecols, column_names=header)
    return _finish(
        path,
        table[:, 1:],
        [f"line {number}" for number, _ in body],
        request,
        channels=MANUS_CHANNELS,
        units=_fixed_units(path, request, "deg", "manus-csv"),
        fmt="manus-csv",
        channel_map=MANUS_MAP,
        time_s=table[:, 0] / 1000.0,
    )


#: NinaPro publishes DB2-DB9 resampled to 2 kHz; DB1 is 100 Hz (pass rate_hz=100).
NINAPRO_RATE_HZ = 2000.0
#: Seconds the isolated MATLAB reader may take (scipy parses a 512 MB file in well under a minute).
MAT_READ_TIMEOUT_S = 300.0
#: MATLAB classes `scipy.io.whosmat` reports for a dense real or complex numeric matrix.
MAT_NUMERIC_CLASSES = frozenset(
    {"double", "single", "logical", *(f"{s}int{b}" for s in ("", "u") for b in (8, 16, 32, 64))}
)


def _read_mat_glove(path: Path, data: bytes) -> np.ndarray:
    """The 'glove' variable of a MATLAB file's bytes, its class and size checked before it is read."""
    import scipy.io

    stream = io.BytesIO(data)
    try:
        variables = {name: (shape, kind) for name, shape, kind in scipy.io.whosmat(stream)}
        if "glove" not in variables:
            raise GloveDataError(
                f"{path}: no variable 'glove' (it has {', '.join(sorted(variables)) or 'none'})"
            )
        shape, kind = variables["glove"]
        if kind not in MAT_NUMERIC_CLASSES or len(shape) != 2:
            raise GloveDataError(
                f"{path}: 'glove' is a MATLAB {kind} of shape {shape}; it must be a dense 2-D "
                "numeric matrix (frames x 22)"
            )
        if np.prod(shape, dtype=float) > MAX_VALUES:
            raise GloveDataError(
                f"{path}: 'glove' has shape {shape}; at most {MAX_VALUES} values are supported"
            )
        stream.seek(0)
        glove = scipy.io.loadmat(stream, variable_names=["glove"])["glove"]
    except GloveDataError:
        raise
    except Exception as error:  # scipy's parser fails in many ways on a damaged file
        raise GloveDataError(
            f"{path}: not a readable MATLAB file ({error}); a v7.3 file must be re-saved "
            "with save(..., '-v7')"
        ) from None
    if not isinstance(glove, np.ndarray) or glove.dtype.kind not in "biuf":
        raise GloveDataError(
            f"{path}: 'glove' holds {getattr(glove, 'dtype', type(glove))}; it must be real numbers"
        )
    return glove


def _mat_child() -> None:
    """The isolated MATLAB reader: file bytes on stdin, 'glove' (.npy) on stdout, an error on stderr."""
    warnings.simplefilter("ignore")
    try:
        glove = _read_mat_glove(Path(sys.argv[1]), sys.stdin.buffer.read())
    except GloveDataError as error:
        sys.stderr.write(str(error))
        sys.exit(2)
    np.save(sys.stdout.buffer, glove, allow_pickle=False)


def _load_mat_isolated(path: Path) -> np.ndarray:
    """`_read_mat_glove` in a child process: scipy's compiled MATLAB parser crashes the process
    (SIGSEGV) on some damaged files (e.g. an invalid data-type tag), which must be a one-line error."""
    data = validate.read_bytes(path, RECORDING, validate.MAX_RECORDING_BYTES, GloveDataError)
    search = [str(REPO_ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]
    command = [sys.executable, "-c", "from gist_sim.glove import _mat_child; _mat_child()", str(path)]
    try:
        done = subprocess.run(
            command, input=data, capture_output=True, timeout=MAT_READ_TIMEOUT_S, check=False,
            env={**os.environ, "PYTHONPATH": os.pathsep.join(search)},
        )  # fmt: skip
    except subprocess.TimeoutExpired:
        raise GloveDataError(f"{path}: reading the MATLAB file took over {MAT_READ_TIMEOUT_S:g} s") from None
    if done.returncode == 2:
        raise GloveDataError(done.stderr.decode("utf-8", errors="replace").strip())
    if done.returncode != 0:
        raise GloveDataError(
            f"{path}: not a readable MATLAB file (scipy's reader died with status {done.returncode}); "
            "re-save it with save(..., '-v7')"
        )
    return np.load(io.BytesIO(done.stdout), allow_pickle=False)


def _read_ninapro_mat(path: Path, request: _Request) -> GloveRecording:
    """NinaPro `.mat`: variable `glove`, the 22 raw CyberGlove II channels (read by scipy.io)."""
    glove = _load_mat_isolated(path)
    values = glove.astype(np.float64)
    if values.ndim != 2 or values.shape[1] != len(CYBERGLOVE_CHANNELS):
        raise GloveDataError(
            f"{path}: 'glove' has shape {values.shape}; expected (frames, 22) CyberGlove channels"
        )
    return _finish(
        path,
        values,
        [f"frame {i}" for i in range(values.shape[0])],
        request,
        channels=CYBERGLOVE_CHANNELS,
        units=request.units or "raw",
        fmt="ninapro-mat",
        channel_map=dict(CYBERGLOVE_MAP),
        rate_hz=NINAPRO_RATE_HZ,
    )


#: CyberGlove III (VirtualHand SDK) free-motion rows: 5 fingers x metacarpal, proximal, distal.
CYBERGLOVE3_JOINTS: tuple[str, ...] = (
    "thumb_rotation", "thumb_mcp", "thumb_ip",
    "index_mcp", "index_pip", "index_dip", "middle_mcp", "middle_pip", "middle_dip",
    "ring_mcp", "ring_pip", "ring_dip", "little_mcp", "little_pip", "little_dip",
)  # fmt: skip

CYBERGLOVE3_ABSENT: tuple[str, ...] = tuple(
    name for name in CYBERGLOVE_CHANNELS if name not in CYBERGLOVE3_JOINTS
)


def _read_cyberglove3_csv(path: Path, request: _Request) -> GloveRecording:
    """CyberGlove III SDK dump, transposed (rows = channels, last row = MATLAB datenum).

    16 rows: 15 joint angles (no abduction sensors: those read as 0); 25 rows: the 24-slot
    manual order of DB-KS plus a spare. Column 1 is the SDK's all-zero init sample and is
    dropped. Flexion is stored negative and negated, as in DB-KS.
    """
    numbered = _read_lines(path)
    n_rows = len(numbered)
    if n_rows not in (len(CYBERGLOVE3_JOINTS) + 1, len(DBKS_CHANNELS) + 2):
        raise GloveDataError(
            f"{path}: {n_rows} rows; a CyberGlove III dump has 16 (15 joints + time) or 25 (24 slots + time)"
        )
    n_columns = len(_split(numbered[0][1], ","))
    table = _parse_rows(path, numbered, ",", n_columns)[:, 1:].T
    locate = [f"column {c + 2}" for c in range(table.shape[0])]
    time_s = (table[:, -1] - table[0, -1]) * 86400.0
    units = _fixed_units(path, request, "rad", "cyberglove3-csv")
    if n_rows == len(CYBERGLOVE3_JOINTS) + 1:
        values, channels = _with_constant(-table[:, :-1], CYBERGLOVE3_JOINTS, CYBERGLOVE3_ABSENT)
        channel_map, missing = map_by_name(channels, CYBERGLOVE_MAP_NAMES), CYBERGLOVE3_ABSENT
    else:
        values, channels = -table[:, : len(DBKS_CHANNELS)], DBKS_CHANNELS
        channel_map, missing = DBKS_MAP, ()
    return _finish(
        path,
        values,
        locate,
        request,
        channels=channels,
        units=units,
        fmt="cyberglove3-csv",
        channel_map=channel_map,
        time_s=time_s,
        missing=missing,
    )


#: VMG30 sensors (Virtual Motion Labs, right hand), calibrated 0..1000, flexion positive.
VMG30_SENSORS: tuple[str, ...] = (
    "thumb_ph2", "thumb_ph1", "index_ph2", "index_ph1", "middle_ph2", "middle_ph1",
    "ring_ph2", "ring_ph1", "little_ph2", "little_ph1", "palm_arch", "unassigned_11",
    "thumb_crossover", "unassigned_13", "pressure_thumb", "pressure_index", "pressure_middle",
    "pressure_ring", "pressure_little", "abduction_thumb", "abduction_index", "abduction_ring",
    "abduction_little",
)  # fmt: skip

#: The VMG30 bends each finger at two places (ph1 over the MCP, ph2 over the PIP): no distal.
VMG30_ABSENT: tuple[str, ...] = ("index_dip", "middle_dip", "ring_dip", "little_dip")
VMG30_CHANNELS: tuple[str, ...] = (*VMG30_SENSORS, *VMG30_ABSENT)
VMG30_LIMITS: tuple[float, float] = (0.0, 1000.0)

#: v1..v4 for the VMG30, by analogy with the CyberGlove map (abduction signs unverified).
VMG30_MAP_NAMES: dict[str, tuple[str, ...]] = {
    "thumb": ("thumb_ph2", "thumb_ph1", "thumb_crossover", "abduction_thumb"),
    "first": ("index_dip", "index_ph2", "abduction_index", "index_ph1"),
    "middle": ("middle_dip", "middle_ph2", "abduction_ring", "middle_ph1"),
    "ring": ("ring_dip", "ring_ph2", "abduction_little", "ring_ph1"),
    "little": ("little_dip", "little_ph2", "-abduction_little", "little_ph1"),
}
VMG30_MAP: ChannelMap = map_by_name(VMG30_CHANNELS, VMG30_MAP_NAMES)

VMG30_COLUMNS = 2 + len(VMG30_SENSORS) + 8  # packet tick, time_s, sensors, two quaternions


def _read_vmg30(path: Path, request: _Request) -> GloveRecording:
    """VMG30 text: packet tick, time_s, 23 sensors (0..1000), two orientation quaternions."""
    numbered = _read_lines(path)
    table = _parse_rows(path, numbered, ",", VMG30_COLUMNS)
    values, channels = _with_constant(table[:, 2 : 2 + len(VMG30_SENSORS)], VMG30_SENSORS, VMG30_ABSENT)
    return _finish(
        path,
        values,
        [f"line {number}" for number, _ in numbered],
        request,
        channels=channels,
        units=_fixed_units(path, request, "raw", "vmg30"),
        fmt="vmg30",
        channel_map=VMG30_MAP,
        time_s=table[:, 1],
        limits=VMG30_LIMITS,
        missing=VMG30_ABSENT,
    )


# ---------------------------------------------------------------------------------------------
# load: pick the reader


_READERS = {
    "cyberglove-csv": _read_cyberglove_csv,
    "npz": _read_npz,
    "dbks": _read_dbks,
    "manus-csv": _read_manus_csv,
    "ninapro-mat": _read_ninapro_mat,
    "cyberglove3-csv": _read_cyberglove3_csv,
    "vmg30": _read_vmg30,
}

#: Every format `load` reads, by the name `format=` / `--format` takes.
FORMATS: tuple[str, ...] = tuple(_READERS)


def detect_format(path: str | Path) -> str:
    """Tell a recording's format from its content (magic bytes, header row, column count)."""
    path = Path(path)
    with validate.open_regular(path, RECORDING, validate.MAX_RECORDING_BYTES, GloveDataError) as stream:
        head = stream.read(4096)
        if not head.strip():
            raise GloveDataError(f"{path}: the file is empty; record at least 2 frames")
        if head.startswith(b"PK\x03\x04"):
            return "npz"
        if head.startswith(b"MATLAB"):
            return "ninapro-mat"
        stream.seek(0)
        lines = (line for line in iter(lambda: stream.readline(MAX_LINE_CHARS), b"") if line.strip())
        first = next(lines, b"").decode("utf-8", errors="replace").lstrip("\ufeff").strip()
        if "thumb_rotation" in first.lower():
            return "cyberglove-csv"
        if "Thumb_CMC_Flex" in first:
            return "manus-csv"
        n_comma, n_space = len(first.split(",")), len(first.split())
        if n_comma == 1 and n_space == 30:
            return "dbks"
        if n_comma == VMG30_COLUMNS:
            return "vmg30"
        lead = first.split(",")[0].strip()
        if n_comma > 2 and _is_number(lead) and float(lead) == 0 and 1 + sum(1 for _ in lines) in (16, 25):
            return "cyberglove3-csv"
    raise GloveDataError(
        f"{path}: cannot tell the format from the content; pass --format (one of {', '.join(FORMATS)})"
    )


def load(
    path: str | Path,
    format: str | None = None,
    units: str | None = None,
    channel_map: ChannelMap | str | Path | None = None,
    rate_hz: float | None = None,
) -> GloveRecording:
    """Read a glove recording in any supported format, normalised to flexion positive.

    `format` is one of FORMATS (default: detected from the content); `units` overrides the
    units of formats that do not fix them (cyberglove-csv, npz, ninapro-mat); `channel_map`
    (a map, or the path of a `--map` JSON file whose names refer to this recording's
    channels) replaces the format's own map; `rate_hz` sets the rate of files without
    timestamps. Raises `GloveDataError` for unreadable input; warns with `GloveDataWarning`.
    """
    path = Path(path)
    if format is None:
        format = detect_format(path)
    if format not in _READERS:
        raise GloveDataError(f"unknown format {format!r}; use one of {', '.join(FORMATS)}")
    if units is not None and units not in UNITS:
        raise GloveDataError(f"unknown units {units!r}; use one of {', '.join(UNITS)}")
    if rate_hz is not None:
        validate.number(rate_hz, "the frame rate (--rate)", *RATE_RANGE_HZ, unit="Hz", error=GloveDataError)
    if isinstance(channel_map, str):
        channel_map = Path(channel_map)
    return _READERS[format](path, _Request(units, rate_hz, channel_map))
