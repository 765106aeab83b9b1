"""dbks: the H-BRS GraspDB14 (DB-KS) CyberGlove text files."""

from __future__ import annotations

import datetime
import functools
from pathlib import Path

import numpy as np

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


def read_dbks(path: Path, request: Request) -> GloveRecording:
    """DB-KS (H-BRS GraspDB14) text: 6 clock columns, switch state, 23 angles in rad.

    The angles store flexion negative, so every slot is negated (as the database's own
    tools do); the four DIP slots hold estimates, not measurements, and read as 0.
    """
    numbered = read_lines(path)
    table = parse_rows(path, numbered, None, 30)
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
