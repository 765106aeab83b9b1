"""cyberglove-csv, the project's canonical format: a header, `time_s`, the 22 CyberGlove channels."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gist_sim.files import write_atomically
from gist_sim.glove.channels import CYBERGLOVE_CHANNELS, CYBERGLOVE_MAP, CYBERGLOVE_RAW_LIMITS
from gist_sim.glove.errors import GloveDataError
from gist_sim.glove.reader import Request, finish, guessed_units
from gist_sim.glove.recording import GloveRecording
from gist_sim.glove.text import is_number, parse_rows, read_lines, split

#: What a header that does not fit is told (the columns are read by position).
NEEDED_COLUMNS = (
    f"cyberglove-csv needs the {len(CYBERGLOVE_CHANNELS)} CyberGlove channels in stream order "
    "(after an optional time_s column)"
)


def read_cyberglove_csv(path: Path, request: Request) -> GloveRecording:
    numbered = read_lines(path)
    header_line, header_text = numbered[0]
    header = split(header_text, ",")
    if is_number(header[0]):
        raise GloveDataError(
            f"{path}, line {header_line}: no header row; start the file with "
            f"'time_s,{CYBERGLOVE_CHANNELS[0]},{CYBERGLOVE_CHANNELS[1]},...'"
        )
    has_time = header[0].lower() == "time_s"
    n_channels = len(header) - has_time
    if n_channels != len(CYBERGLOVE_CHANNELS):
        raise GloveDataError(
            f"{path}, line {header_line}: the header has {n_channels} channel columns; {NEEDED_COLUMNS}"
        )
    # The columns are read by position: a renamed, repeated or reordered channel would feed
    # another sensor's values to a finger without a word.
    names = zip(header[has_time:], CYBERGLOVE_CHANNELS, strict=True)
    for column, (name, expected) in enumerate(names, 1 + has_time):
        if name.lower() != expected:
            raise GloveDataError(
                f"{path}, line {header_line}: column {column} is {name!r:.40}, expected {expected!r}; "
                f"{NEEDED_COLUMNS}"
            )
    body = numbered[1:]
    table = parse_rows(path, body, ",", len(header), column_names=header)
    values = table[:, 1:] if has_time else table
    units = request.units or guessed_units(path, values)
    return finish(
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
