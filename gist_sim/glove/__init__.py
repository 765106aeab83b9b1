"""Glove recordings: one `GloveRecording` type, the per-finger channel map, and the readers.

Every reader normalises to one convention: flexion positive (closing a finger increases
the value). The channel map picks, per finger, the four channels the gist algorithm
needs (paper Sec. 4, Fig. 3), each with a sign:
v1 distal, v2 proximal-intermediate, v3 abduction (thumb: rotation), v4 MCP (thumb: abduction).

`load(path)` reads any supported format (detected from the content, or named with
`format=`); `save_csv` writes the project's canonical `cyberglove-csv`. Bad input raises
`GloveDataError` naming the file, the line and the problem; suspicious but usable input
(duplicated frames, saturated channels, missing sensors) gives a `GloveDataWarning`.

Modules, down the pipeline: `errors`; `channels` (names and maps of every glove);
`recording` (the type and its limits); `text` and `reader` (what the readers share); one
module per format (`cyberglove_csv`, `npz`, `dbks`, `manus`, `ninapro`, `cyberglove3`,
`vmg30`); `formats` (detection and `load`). Every public name is importable from here.
"""

from gist_sim.glove.channels import (
    CYBERGLOVE_CHANNELS,
    CYBERGLOVE_MAP,
    CYBERGLOVE_MAP_NAMES,
    CYBERGLOVE_RAW_LIMITS,
    DBKS_ABSENT,
    DBKS_CHANNELS,
    DBKS_MAP,
    FINGERS,
    MANUS_CHANNELS,
    MANUS_MAP,
    MANUS_MAP_NAMES,
    VMG30_ABSENT,
    VMG30_CHANNELS,
    VMG30_LIMITS,
    VMG30_MAP,
    VMG30_MAP_NAMES,
    VMG30_SENSORS,
    ChannelMap,
    SignedChannel,
    load_channel_map,
    map_by_name,
    validate_channel_map,
)
from gist_sim.glove.cyberglove3 import CYBERGLOVE3_ABSENT, CYBERGLOVE3_JOINTS
from gist_sim.glove.cyberglove_csv import save_csv
from gist_sim.glove.errors import GloveDataError, GloveDataWarning, UnknownFormatError
from gist_sim.glove.formats import FORMATS, detect_format, load
from gist_sim.glove.manus import MANUS_TIME
from gist_sim.glove.ninapro import MAT_NUMERIC_CLASSES, MAT_READ_TIMEOUT_S, NINAPRO_RATE_HZ
from gist_sim.glove.npz import NPZ_ARRAYS, save_npz
from gist_sim.glove.reader import REPEAT_RUN_S, short_repeats
from gist_sim.glove.recording import (
    DEFAULT_RATE_HZ,
    MAX_ABS_VALUE,
    MAX_FRAMES,
    MAX_VALUES,
    RATE_RANGE_HZ,
    UNITS,
    GloveRecording,
)
from gist_sim.glove.text import MAX_LINE_CHARS, RECORDING
from gist_sim.glove.vmg30 import VMG30_COLUMNS

__all__ = [
    "CYBERGLOVE3_ABSENT", "CYBERGLOVE3_JOINTS", "CYBERGLOVE_CHANNELS", "CYBERGLOVE_MAP",
    "CYBERGLOVE_MAP_NAMES", "CYBERGLOVE_RAW_LIMITS", "DBKS_ABSENT", "DBKS_CHANNELS", "DBKS_MAP",
    "DEFAULT_RATE_HZ", "FINGERS", "FORMATS", "MANUS_CHANNELS", "MANUS_MAP", "MANUS_MAP_NAMES",
    "MANUS_TIME", "MAT_NUMERIC_CLASSES", "MAT_READ_TIMEOUT_S", "MAX_ABS_VALUE", "MAX_FRAMES",
    "MAX_LINE_CHARS", "MAX_VALUES", "NINAPRO_RATE_HZ", "NPZ_ARRAYS", "RATE_RANGE_HZ", "RECORDING",
    "REPEAT_RUN_S", "UNITS", "VMG30_ABSENT", "VMG30_CHANNELS", "VMG30_COLUMNS", "VMG30_LIMITS",
    "VMG30_MAP", "VMG30_MAP_NAMES", "VMG30_SENSORS", "ChannelMap", "GloveDataError", "UnknownFormatError",
    "GloveDataWarning", "GloveRecording", "SignedChannel", "detect_format", "load",
    "load_channel_map", "map_by_name", "save_csv", "save_npz", "short_repeats", "validate_channel_map",
]  # fmt: skip
