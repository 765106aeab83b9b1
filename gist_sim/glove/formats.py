"""Format detection and `load`: the format from the content, then that format's reader."""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from pathlib import Path

from gist_sim import validate
from gist_sim.glove import text
from gist_sim.glove.channels import ChannelMap
from gist_sim.glove.cyberglove3 import read_cyberglove3_csv
from gist_sim.glove.cyberglove_csv import read_cyberglove_csv
from gist_sim.glove.dbks import read_dbks
from gist_sim.glove.errors import GloveDataError, UnknownFormatError
from gist_sim.glove.manus import read_manus_csv
from gist_sim.glove.ninapro import read_ninapro_mat
from gist_sim.glove.npz import read_npz
from gist_sim.glove.reader import Request
from gist_sim.glove.recording import RATE_RANGE_HZ, UNITS, GloveRecording
from gist_sim.glove.text import is_number
from gist_sim.glove.vmg30 import VMG30_COLUMNS, read_vmg30

READERS = {
    "cyberglove-csv": read_cyberglove_csv,
    "npz": read_npz,
    "dbks": read_dbks,
    "manus-csv": read_manus_csv,
    "ninapro-mat": read_ninapro_mat,
    "cyberglove3-csv": read_cyberglove3_csv,
    "vmg30": read_vmg30,
}

#: Every format `load` reads, by the name `format=` / `--format` takes.
FORMATS: tuple[str, ...] = tuple(READERS)


def detect_format(path: str | Path) -> str:
    """Tell a recording's format from its content (magic bytes, header row, column count)."""
    path = Path(path)
    with validate.open_regular(path, text.RECORDING, validate.MAX_RECORDING_BYTES, GloveDataError) as stream:
        head = stream.read(4096)
        if not head.strip() and not any(chunk.strip() for chunk in iter(lambda: stream.read(1 << 20), b"")):
            raise GloveDataError(f"{path}: the file is empty; record at least 2 frames")  # blank through
        if head.startswith(b"PK\x03\x04"):
            return "npz"
        if head.startswith(b"MATLAB"):
            return "ninapro-mat"
        stream.seek(0)
        lines = (line for line in iter(lambda: stream.readline(text.MAX_LINE_CHARS), b"") if line.strip())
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
        if n_comma > 2 and _is_cyberglove3_dump(first, lines):
            return "cyberglove3-csv"
    raise UnknownFormatError(
        f"{path}: cannot tell the format from the content; pass --format (one of {', '.join(FORMATS)})"
    )


def _is_cyberglove3_dump(first: str, rest: Iterator[bytes]) -> bool:
    """16 or 25 rows (channels, then time), each opening with the SDK's all-zero init sample; a
    headerless frame table of as many rows opens with its times, 0 in its first row only."""
    count = 0
    for row in itertools.chain([first], (line.decode("utf-8", errors="replace") for line in rest)):
        count += 1
        lead = row.split(",")[0].strip()
        if count > 25 or not (is_number(lead) and float(lead) == 0):
            return False
    return count in (16, 25)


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
    if format not in READERS:
        raise GloveDataError(f"unknown format {format!r}; use one of {', '.join(FORMATS)}")
    if units is not None and units not in UNITS:
        raise GloveDataError(f"unknown units {units!r}; use one of {', '.join(UNITS)}")
    if rate_hz is not None:
        validate.number(rate_hz, "the frame rate (--rate)", *RATE_RANGE_HZ, unit="Hz", error=GloveDataError)
    if isinstance(channel_map, str):
        channel_map = Path(channel_map)
    return READERS[format](path, Request(units, rate_hz, channel_map))
