"""cyberglove3-csv: transposed CyberGlove III (VirtualHand SDK) dumps."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gist_sim.glove.channels import (
    CYBERGLOVE_CHANNELS,
    CYBERGLOVE_MAP_NAMES,
    DBKS_CHANNELS,
    DBKS_MAP,
    map_by_name,
)
from gist_sim.glove.errors import GloveDataError
from gist_sim.glove.reader import Request, finish, fixed_units, with_constant
from gist_sim.glove.recording import GloveRecording
from gist_sim.glove.text import parse_rows, read_lines, split

#: CyberGlove III (VirtualHand SDK) free-motion rows: 5 fingers x metacarpal, proximal, distal.
CYBERGLOVE3_JOINTS: tuple[str, ...] = (
    "thumb_rotation", "thumb_mcp", "thumb_ip",
    "index_mcp", "index_pip", "index_dip", "middle_mcp", "middle_pip", "middle_dip",
    "ring_mcp", "ring_pip", "ring_dip", "little_mcp", "little_pip", "little_dip",
)  # fmt: skip

CYBERGLOVE3_ABSENT: tuple[str, ...] = tuple(
    name for name in CYBERGLOVE_CHANNELS if name not in CYBERGLOVE3_JOINTS
)


def read_cyberglove3_table(path: Path) -> np.ndarray:
    """A CyberGlove III dump as stored: one row per channel, then the MATLAB datenum row, each
    row the same number of numbers (16 or 25 rows; see `read_cyberglove3_csv`)."""
    numbered = read_lines(path)
    n_rows = len(numbered)
    if n_rows not in (len(CYBERGLOVE3_JOINTS) + 1, len(DBKS_CHANNELS) + 2):
        raise GloveDataError(
            f"{path}: {n_rows} rows; a CyberGlove III dump has 16 (15 joints + time) or 25 (24 slots + time)"
        )
    return parse_rows(path, numbered, ",", len(split(numbered[0][1], ",")))


def read_cyberglove3_csv(path: Path, request: Request) -> GloveRecording:
    """CyberGlove III SDK dump, transposed (rows = channels, last row = MATLAB datenum).

    16 rows: 15 joint angles (no abduction sensors: those read as 0); 25 rows: the 24-slot
    manual order of DB-KS plus a spare. Column 1 is the SDK's all-zero init sample and is
    dropped. Flexion is stored negative and negated, as in DB-KS.
    """
    stored = read_cyberglove3_table(path)
    n_rows = stored.shape[0]
    table = stored[:, 1:].T
    locate = [f"column {c + 2}" for c in range(table.shape[0])]
    time_s = (table[:, -1] - (table[0, -1] if len(table) else 0.0)) * 86400.0  # no frame: `finish` says so
    units = fixed_units(path, request, "rad", "cyberglove3-csv")
    if n_rows == len(CYBERGLOVE3_JOINTS) + 1:
        values, channels = with_constant(-table[:, :-1], CYBERGLOVE3_JOINTS, CYBERGLOVE3_ABSENT)
        channel_map, missing = map_by_name(channels, CYBERGLOVE_MAP_NAMES), CYBERGLOVE3_ABSENT
    else:
        values, channels = -table[:, : len(DBKS_CHANNELS)], DBKS_CHANNELS
        channel_map, missing = DBKS_MAP, ()
    return finish(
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
