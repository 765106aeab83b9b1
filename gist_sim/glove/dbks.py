"""dbks: the H-BRS GraspDB14 (DB-KS) CyberGlove text files."""

from __future__ import annotations

import datetime
import functools
from pathlib import Path

import numpy as np

from gist_sim import validate
from gist_sim.glove.channels import DBKS_ABSENT, DBKS_CHANNELS, DBKS_MAP
from gist_sim.glove.errors import GloveDataError
from gist_sim.glove.reader import Request, finish, fixed_units, warn
from gist_sim.glove.recording import GloveRecording
from gist_sim.glove.text import parse_rows, read_lines


def _wall_clock_seconds(table: np.ndarray) -> np.ndarray:
    """Seconds since the first frame from DB-KS's year month day hour minute second columns."""
    days = np.array([_date_ordinal(*row) for row in table[:, :3].astype(np.int64).tolist()])
    days -= days[0]  # before scaling to seconds: absolute day counts would cost microseconds
    seconds = ((days * 24 + table[:, 3]) * 60 + table[:, 4]) * 60 + table[:, 5]
    return seconds - seconds[0]


@functools.lru_cache(maxsize=64)
def _date_ordinal(year: int, month: int, day: int) -> int:
    return datetime.date(year, month, day).toordinal()


def read_dbks_table(path: Path) -> tuple[np.ndarray, list[str]]:
    """A DB-KS file's 30 columns as stored (clock, switch, 23 angles; no sign flip, the DIP
    estimates kept), every line checked to be 30 numbers, and where each row is ("line N")."""
    numbered = read_lines(path)
    return parse_rows(path, numbered, None, 30), [f"line {number}" for number, _ in numbered]


def read_dbks(path: Path, request: Request) -> GloveRecording:
    """DB-KS (H-BRS GraspDB14) text: 6 clock columns, switch state, 23 angles in rad.

    The angles store flexion negative, so every slot is negated (as the database's own
    tools do); the four DIP slots hold estimates, not measurements, and read as 0.
    """
    table, locate = read_dbks_table(path)
    dates = table[:, :3]
    bad = np.flatnonzero(~np.all(np.isfinite(dates) & (dates == np.round(dates)), axis=1))
    if bad.size:  # NaN failed deep in datetime without a line; a fractional day was truncated
        raise GloveDataError(
            f"{path}, {locate[bad[0]]}: the date {' '.join(f'{v:g}' for v in dates[bad[0]])} is not "
            "whole numbers (year month day)"
        )
    try:
        with np.errstate(invalid="ignore"):  # a huge whole date fails in datetime.date below
            time_s = _wall_clock_seconds(table)
    except (ValueError, OverflowError) as error:
        raise GloveDataError(f"{path}: the date columns are not a valid date ({error})") from None
    values = -table[:, 7:]
    for name in DBKS_ABSENT:
        values[:, DBKS_CHANNELS.index(name)] = 0.0
    switched_off = int(np.sum(table[:, 6] == 0))
    if switched_off:
        warn(f"{path}: {switched_off} frames were recorded with the glove switch off")
    return finish(
        path,
        values,
        locate,
        request,
        channels=DBKS_CHANNELS,
        units=fixed_units(path, request, "rad", "dbks"),
        fmt="dbks",
        channel_map=DBKS_MAP,
        time_s=time_s,
        missing=DBKS_ABSENT,
    )


#: Largest DB-KS annotation file read (bytes): a few lines of phases; the shipped one has 147 B.
MAX_ANNOTATION_BYTES = 2**20


def annotation_path(recording: Path) -> Path | None:
    """The DB-KS `<name>_annot-.txt` file beside the recording `r_<name>.txt` (None for a
    recording not named so: it has no annotation, and the name itself would read as one)."""
    name = recording.name
    if not (name.startswith("r_") and name.endswith(".txt")):
        return None
    return recording.with_name(name.removeprefix("r_").removesuffix(".txt") + "_annot-.txt")


def read_dbks_annotation(path: Path, n_frames: int) -> list[tuple[str, int, int]]:
    """DB-KS phases (name as written, e.g. ".rest", and 0-based half-open frames [start, end))
    from an annotation file.

    Each line is `FIRST LAST NAME` with 1-based frames, 1 <= FIRST <= LAST <= `n_frames` (the
    recording's); `#` starts a comment line. Anything else is a `GloveDataError` naming the line: a
    frame beyond the recording drew its label off the picture (a raster overflow in matplotlib).
    """
    text = validate.read_text(path, "DB-KS annotation file", MAX_ANNOTATION_BYTES, GloveDataError)
    phases = []
    for number, line in enumerate(text.splitlines(), 1):
        fields = line.split()
        if not fields or fields[0].startswith("#"):
            continue
        # isdecimal, not isdigit: int() refuses some digits ("²"); a line of 1 or 2 fields has no name
        frames = [int(f) for f in fields[:2] if f.isdecimal() and len(f) <= validate.MAX_INT_DIGITS]
        if len(fields) != 3 or len(frames) != 2 or not 1 <= frames[0] <= frames[1] <= n_frames:
            raise GloveDataError(
                f"{path}, line {number}: expected 'FIRST LAST NAME' with frames 1 <= FIRST <= LAST <= "
                f"{n_frames} (the recording's), got {line.strip()!r:.60}"
            )
        phases.append((fields[2], frames[0] - 1, frames[1]))
    return phases
