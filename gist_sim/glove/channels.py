"""Channel maps: which glove channels are v1..v4 of each finger (paper Sec. 4, Fig. 3), with signs.

v1 distal, v2 proximal-intermediate, v3 abduction (thumb: rotation), v4 MCP (thumb: abduction).
Holds the channel names and maps of every supported glove, so that a reader, `load_channel_map`
and a recording with named channels all pick the same map.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

from gist_sim import validate
from gist_sim.glove.errors import GloveDataError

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

#: Raw CyberGlove counts are 8-bit: a channel at 0 or 255 has hit the end of its range.
CYBERGLOVE_RAW_LIMITS: tuple[float, float] = (0.0, 255.0)
#: The VMG30 reports 0-1000.
VMG30_LIMITS: tuple[float, float] = (0.0, 1000.0)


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


#: DB-KS / CyberGlove manual order: the 22-value stream plus an unused index-abduction slot.
DBKS_CHANNELS: tuple[str, ...] = (
    *CYBERGLOVE_CHANNELS[:7], "index_absolute_abduction", *CYBERGLOVE_CHANNELS[7:]
)  # fmt: skip

#: The DIP slots the 18-sensor CyberGlove does not measure (DB-KS fills them with estimates).
DBKS_ABSENT: tuple[str, ...] = ("index_dip", "middle_dip", "ring_dip", "little_dip")

#: The DB-KS map: the CyberGlove map by name, so first v3 is slot 11, not 10.
DBKS_MAP: ChannelMap = map_by_name(DBKS_CHANNELS, CYBERGLOVE_MAP_NAMES)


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

#: v1..v4 for the VMG30, by analogy with the CyberGlove map (abduction signs unverified).
VMG30_MAP_NAMES: dict[str, tuple[str, ...]] = {
    "thumb": ("thumb_ph2", "thumb_ph1", "thumb_crossover", "abduction_thumb"),
    "first": ("index_dip", "index_ph2", "abduction_index", "index_ph1"),
    "middle": ("middle_dip", "middle_ph2", "abduction_ring", "middle_ph1"),
    "ring": ("ring_dip", "ring_ph2", "abduction_little", "ring_ph1"),
    "little": ("little_dip", "little_ph2", "-abduction_little", "little_ph1"),
}
VMG30_MAP: ChannelMap = map_by_name(VMG30_CHANNELS, VMG30_MAP_NAMES)


#: The gloves whose channel names a recording may carry, by name, with their maps by name.
KNOWN_GLOVES: dict[str, dict[str, tuple[str, ...]]] = {
    "cyberglove": CYBERGLOVE_MAP_NAMES, "manus": MANUS_MAP_NAMES, "vmg30": VMG30_MAP_NAMES,
}


def known_glove(channels: Sequence[str]) -> str | None:
    """The first known glove (`KNOWN_GLOVES`) whose mapped names all appear in `channels`."""
    for glove, names in KNOWN_GLOVES.items():
        if {name.lstrip("-") for finger in names.values() for name in finger} <= set(channels):
            return glove
    return None


def known_map(channels: Sequence[str]) -> ChannelMap | None:
    """The map of the first known glove (CyberGlove, Manus, VMG30) whose names all appear."""
    glove = known_glove(channels)
    return None if glove is None else map_by_name(channels, KNOWN_GLOVES[glove])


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
