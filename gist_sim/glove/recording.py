"""The glove recording type, normalised to flexion positive, and the limits every reader enforces."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from gist_sim import validate
from gist_sim.glove.channels import CYBERGLOVE_MAP, ChannelMap, validate_channel_map
from gist_sim.glove.errors import GloveDataError

UNITS: tuple[str, ...] = ("raw", "rad", "deg")

#: Frame rate assumed for a cyberglove-csv without a `time_s` column (pass `rate_hz=` to change).
DEFAULT_RATE_HZ = 100.0

#: Frame rates accepted (Hz): gloves stream at 10 Hz to 2 kHz; the range leaves two decades
#: either side, and keeps frame times and tick counts far from overflow.
RATE_RANGE_HZ: tuple[float, float] = (0.1, 100_000.0)
#: Most frames in a recording or gist: 28 h at 100 Hz, 83 min at 2 kHz.
MAX_FRAMES = 10_000_000
#: Most values (frames x channels) in one recording: 200 MB as float64, 1.1 million frames of a
#: 22-channel CyberGlove (3 h at 100 Hz; the real files here have at most 11,000). A compressed
#: npz of zeros this size is under 1 MB and loading it peaks near 0.7 GB, so a tiny hostile file
#: cannot take gigabytes.
MAX_VALUES = 25_000_000
#: Largest |value| accepted: raw counts reach 1000, angles a few thousand degrees. The bound
#: keeps every sum and difference in the extractor finite (1e308 would overflow to inf/NaN).
MAX_ABS_VALUE = 1e9


@dataclass(frozen=True)
class GloveRecording:
    """A glove recording normalised to flexion-positive values.

    `values` is float64 (N frames, C channels); `units` is "raw", "rad" or "deg";
    `channel_map` is the map that fits these channels (used by `gist.extract` by default);
    `missing` names channels the glove has no sensor for (they hold a constant).
    """

    values: np.ndarray
    rate_hz: float
    channels: tuple[str, ...]
    units: str
    source: str | None = None
    time_s: np.ndarray | None = None
    channel_map: ChannelMap = field(default_factory=lambda: dict(CYBERGLOVE_MAP))
    format: str = "cyberglove-csv"
    missing: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        """Refuse what the extractor cannot use: a bad rate, non-finite, complex or huge values,
        and fields that disagree (time_s per frame, a map that fits the channels, known missing)."""
        where = self.source or "recording"
        validate.number(self.rate_hz, f"{where}: rate_hz", *RATE_RANGE_HZ, unit="Hz", error=GloveDataError)
        validate.choice(self.units, f"{where}: units", UNITS, error=GloveDataError)
        values = self.values
        if not isinstance(values, np.ndarray) or values.ndim != 2 or values.dtype.kind not in "biuf":
            raise GloveDataError(f"{where}: values must be a real (frames, channels) array of numbers")
        if values.shape[1] != len(self.channels):
            raise GloveDataError(
                f"{where}: {values.shape[1]} value columns for {len(self.channels)} channels"
            )
        check_values(where, values, None, self.channels)
        if self.time_s is not None and np.shape(self.time_s) != (values.shape[0],):
            shape = np.shape(self.time_s)
            raise GloveDataError(f"{where}: time_s has shape {shape} for {values.shape[0]} frames")
        validate_channel_map(self.channel_map, len(self.channels), f"{where}: channel_map")
        unknown = sorted(set(self.missing) - set(self.channels))
        if unknown:
            raise GloveDataError(f"{where}: missing names {', '.join(unknown)}, not among its channels")

    @property
    def n_frames(self) -> int:
        return int(self.values.shape[0])

    @property
    def duration_s(self) -> float:
        """Seconds from the first to the last frame."""
        if self.time_s is not None:
            return float(self.time_s[-1] - self.time_s[0])
        return (self.n_frames - 1) / self.rate_hz

    def finger_values(self, finger: str, channel_map: ChannelMap | None = None) -> np.ndarray:
        """The (N, 4) signed v1..v4 source values of one finger (before differencing)."""
        return self.fingers_values((finger,), channel_map)

    def fingers_values(self, fingers: Sequence[str], channel_map: ChannelMap | None = None) -> np.ndarray:
        """The signed v1..v4 source values of `fingers` side by side, (N, 4 * len(fingers)), in one
        gather (finger-major: v1..v4 of the first finger, then the next)."""
        mapping = channel_map or self.channel_map
        channels = [channel for finger in fingers for channel in mapping[finger]]
        columns = np.take(self.values, [channel.index for channel in channels], axis=1).astype(np.float64)
        columns *= np.array([channel.sign for channel in channels], dtype=np.float64)
        return columns


def check_values(
    where: str, values: np.ndarray, locate: Sequence[str] | None, channels: Sequence[str]
) -> None:
    """At most MAX_FRAMES frames, every value finite and within +-MAX_ABS_VALUE.

    `locate[i]` says where frame i is in the file (None: "frame i").
    """
    if values.shape[0] > MAX_FRAMES:
        raise GloveDataError(f"{where}: {values.shape[0]} frames; at most {MAX_FRAMES} are supported")
    bad = ~(np.abs(values) <= MAX_ABS_VALUE)  # NaN compares False
    if bad.any():
        frame, channel = np.argwhere(bad)[0]
        place = f"frame {frame}" if locate is None else locate[frame]
        raise GloveDataError(
            f"{where}, {place}: {values[frame, channel]} in {channels[channel]}; fill or cut the gap "
            f"(values must be finite and within +-{MAX_ABS_VALUE:g})"
        )
