"""vmg30: Virtual Motion Labs VMG30 text (tick, time, 23 sensors 0..1000, two quaternions)."""

from __future__ import annotations

from pathlib import Path

from gist_sim.glove.channels import VMG30_ABSENT, VMG30_LIMITS, VMG30_MAP, VMG30_SENSORS
from gist_sim.glove.reader import Request, finish, fixed_units, with_constant
from gist_sim.glove.recording import GloveRecording
from gist_sim.glove.text import parse_rows, read_lines

VMG30_COLUMNS = 2 + len(VMG30_SENSORS) + 8  # packet tick, time_s, sensors, two quaternions


def read_vmg30(path: Path, request: Request) -> GloveRecording:
    """VMG30 text: packet tick, time_s, 23 sensors (0..1000), two orientation quaternions."""
    numbered = read_lines(path)
    table = parse_rows(path, numbered, ",", VMG30_COLUMNS)
    values, channels = with_constant(table[:, 2 : 2 + len(VMG30_SENSORS)], VMG30_SENSORS, VMG30_ABSENT)
    return finish(
        path,
        values,
        [f"line {number}" for number, _ in numbered],
        request,
        channels=channels,
        units=fixed_units(path, request, "raw", "vmg30"),
        fmt="vmg30",
        channel_map=VMG30_MAP,
        time_s=table[:, 1],
        limits=VMG30_LIMITS,
        missing=VMG30_ABSENT,
    )
