"""Glove recordings: one `GloveRecording` type, the per-finger channel map, and the readers.

Every reader normalises to one convention: flexion positive (closing a finger increases
the value). The channel map picks, per finger, the four channels the gist algorithm
needs (paper Sec. 4, Fig. 3), each with a sign:
v1 distal, v2 proximal-intermediate, v3 abduction (thumb: rotation), v4 MCP (thumb: abduction).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from gist_sim.errors import GistSimError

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


class GloveDataError(GistSimError):
    """A recording that cannot be read; the message names the file, the line and the problem."""


class SignedChannel(NamedTuple):
    """One glove channel feeding one of v1..v4, with the sign that makes it follow the convention."""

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
    `channel_map` is the map that fits these channels (used by `gist.extract` by default).
    """

    values: np.ndarray
    rate_hz: float
    channels: tuple[str, ...]
    units: str
    source: str | None = None
    time_s: np.ndarray | None = None
    channel_map: ChannelMap = field(default_factory=lambda: dict(CYBERGLOVE_MAP))

    @property
    def n_frames(self) -> int:
        return int(self.values.shape[0])

    def finger_values(self, finger: str, channel_map: ChannelMap | None = None) -> np.ndarray:
        """The (N, 4) signed v1..v4 source values of one finger (before differencing)."""
        mapping = (channel_map or self.channel_map)[finger]
        columns = [self.values[:, ch.index] * ch.sign for ch in mapping]
        return np.stack(columns, axis=1)
