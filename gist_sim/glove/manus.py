"""manus-csv: Manus Metagloves exports (the 20 ergonomic angles, degrees)."""

from __future__ import annotations

from pathlib import Path

from gist_sim.glove.channels import MANUS_CHANNELS, MANUS_MAP
from gist_sim.glove.errors import GloveDataError
from gist_sim.glove.reader import Request, finish, fixed_units
from gist_sim.glove.recording import GloveRecording
from gist_sim.glove.text import parse_rows, read_lines, split

MANUS_TIME = "Elapsed_Time_In_Milliseconds"


def read_manus_csv(path: Path, request: Request) -> GloveRecording:
    """Manus Metagloves export: any CSV whose header has the 20 ergonomic angles (degrees)."""
    numbered = read_lines(path)
    header_line, header_text = numbered[0]
    header = split(header_text, ",")
    absent = [name for name in (MANUS_TIME, *MANUS_CHANNELS) if name not in header]
    if absent:
        raise GloveDataError(
            f"{path}, line {header_line}: the header lacks {', '.join(absent[:3])}"
            f"{'...' if len(absent) > 3 else ''}; a Manus export needs "
            f"{MANUS_TIME} and the 20 ergonomic angles"
        )
    usecols = [header.index(name) for name in (MANUS_TIME, *MANUS_CHANNELS)]
    body = numbered[1:]
    table = parse_rows(path, body, ",", len(header), usecols=usecols, column_names=header)
    return finish(
        path,
        table[:, 1:],
        [f"line {number}" for number, _ in body],
        request,
        channels=MANUS_CHANNELS,
        units=fixed_units(path, request, "deg", "manus-csv"),
        fmt="manus-csv",
        channel_map=MANUS_MAP,
        time_s=table[:, 0] / 1000.0,
    )
