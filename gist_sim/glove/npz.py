"""npz: values, rate, channel names and units in a numpy archive (any glove)."""

from __future__ import annotations

import tokenize
import zipfile
import zlib
from pathlib import Path
from typing import IO

import numpy as np

from gist_sim import validate
from gist_sim.files import write_atomically
from gist_sim.glove.channels import (
    CYBERGLOVE_CHANNELS,
    CYBERGLOVE_RAW_LIMITS,
    VMG30_LIMITS,
    known_glove,
    known_map,
)
from gist_sim.glove.errors import GloveDataError
from gist_sim.glove.reader import Request, finish, guessed_units
from gist_sim.glove.recording import MAX_VALUES, RATE_RANGE_HZ, UNITS, GloveRecording
from gist_sim.glove.text import RECORDING


def _savez(path: Path, arrays: dict[str, np.ndarray]) -> None:
    with path.open("wb") as stream:  # a stream, so numpy never appends its own suffix
        np.savez(stream, **arrays)


def save_npz(recording: GloveRecording, path: str | Path) -> Path:
    """Write any recording as `.npz` (values, rate_hz, channels, units, time_s if known, and the
    channels the glove has no sensor for as `missing`)."""
    path = Path(path)
    arrays: dict[str, np.ndarray] = {
        "values": recording.values,
        "rate_hz": np.float64(recording.rate_hz),
        "channels": np.array(recording.channels),
        "units": np.array(recording.units),
    }
    if recording.time_s is not None:
        arrays["time_s"] = recording.time_s
    if recording.missing:  # else a VMG30's constant DIP columns read as saturated on reload
        arrays["missing"] = np.array(recording.missing)
    write_atomically(path, lambda temporary: _savez(temporary, arrays), GloveDataError)
    return path


#: The sensor limits of raw counts, by the glove whose channel names the archive carries (a
#: VMG30's were checked against CyberGlove's 0/255; Manus stores degrees).
RAW_LIMITS: dict[str | None, tuple[float, float]] = {
    "cyberglove": CYBERGLOVE_RAW_LIMITS, "vmg30": VMG30_LIMITS,
}

#: Per array of a recording .npz: the numpy dtype kinds it may have, its number of dimensions
#: and how to say both. Object (pickled), complex and structured arrays are refused.
NPZ_ARRAYS: dict[str, tuple[str, int, str, str]] = {
    "values": ("biuf", 2, "(N, C)", "real numbers"),
    "time_s": ("iuf", 1, "(N,)", "real numbers"),
    "rate_hz": ("iuf", 0, "() (one number)", "a real number"),
    "channels": ("US", 1, "(C,)", "channel names"),
    "units": ("US", 0, "() (one name)", "a name"),
    "missing": ("US", 1, "(M,)", "channel names"),
}

#: Failures of numpy's and zipfile's parsers on a damaged archive (numpy parses a .npy header
#: with tokenize and ast.literal_eval, hence the syntax errors).
_ZIP_ERRORS = (zipfile.BadZipFile, zipfile.LargeZipFile, zlib.error, EOFError, ValueError, OSError,
               RuntimeError, NotImplementedError, KeyError, SyntaxError, tokenize.TokenError,
               MemoryError)  # fmt: skip


def _npz_headers(path: Path, stream: IO[bytes]) -> dict[str, tuple[tuple[int, ...], np.dtype]]:
    """Shape and dtype of each known array, from the .npy headers, before any data is read.

    Refuses a dtype or dimension `NPZ_ARRAYS` does not allow and arrays over MAX_VALUES items,
    so a 1 KB file declaring shape (1e11, 22) costs nothing.
    """
    headers = {}
    with zipfile.ZipFile(stream) as archive:
        for info in archive.infolist():
            name = info.filename.removesuffix(".npy")
            if name not in NPZ_ARRAYS:
                continue
            with archive.open(info) as member:
                version = np.lib.format.read_magic(member)
                if version not in ((1, 0), (2, 0)):
                    raise ValueError(f"'{name}' has .npy version {version}; save it with numpy's np.savez")
                read_header = (
                    np.lib.format.read_array_header_1_0
                    if version == (1, 0)
                    else (np.lib.format.read_array_header_2_0)
                )
                shape, _, dtype = read_header(member)
            kinds, ndim, shape_text, kind_text = NPZ_ARRAYS[name]
            if dtype.kind not in kinds or dtype.names is not None:
                raise GloveDataError(f"{path}: '{name}' holds {dtype}; expected {kind_text}")
            if len(shape) != ndim:
                raise GloveDataError(f"{path}: '{name}' has shape {shape}; expected {shape_text}")
            if np.prod(shape, dtype=float) > MAX_VALUES:  # items, not bytes: int8 took 8x as many
                raise GloveDataError(
                    f"{path}: '{name}' declares shape {shape}; at most {MAX_VALUES} values are supported"
                )
            headers[name] = (shape, dtype)
    return headers


def read_npz(path: Path, request: Request) -> GloveRecording:
    with validate.open_regular(path, RECORDING, validate.MAX_RECORDING_BYTES, GloveDataError) as stream:
        try:
            headers = _npz_headers(path, stream)
            stream.seek(0)
            with np.load(stream, allow_pickle=False) as archive:
                arrays = {name: archive[name] for name in headers}
                files = archive.files
        except GloveDataError:
            raise
        except _ZIP_ERRORS as error:
            raise GloveDataError(f"{path}: not a readable .npz archive ({error})") from None
    if "values" not in arrays:
        raise GloveDataError(f"{path}: the archive has no 'values' array (it has {', '.join(files)})")
    values = arrays["values"].astype(np.float64)
    if "channels" in arrays:
        channels = tuple(str(c) for c in arrays["channels"])
    elif values.shape[1] == len(CYBERGLOVE_CHANNELS):
        channels = CYBERGLOVE_CHANNELS
    else:
        channels = tuple(f"channel_{c}" for c in range(values.shape[1]))
    repeated = sorted({c for c in channels if channels.count(c) > 1})
    if repeated:  # a map by name took the first, and the columns after it by shifted names
        raise GloveDataError(f"{path}: 'channels' names {', '.join(map(repr, repeated[:3]))} more than once")
    if len(channels) != values.shape[1]:
        raise GloveDataError(
            f"{path}: 'values' has {values.shape[1]} columns but 'channels' names {len(channels)}"
        )
    stored_units = None
    if "units" in arrays:
        stored_units = validate.choice(str(arrays["units"]), f"{path}: 'units'", UNITS, error=GloveDataError)
    time_s = arrays["time_s"].astype(np.float64) if "time_s" in arrays else None
    rate_hz = None
    if "rate_hz" in arrays:
        rate_hz = validate.number(arrays["rate_hz"].item(), f"{path}: 'rate_hz'", *RATE_RANGE_HZ, unit="Hz",
                                  error=GloveDataError)  # fmt: skip
    if time_s is not None and time_s.shape != (values.shape[0],):
        raise GloveDataError(f"{path}: 'time_s' has {time_s.size} entries for {len(values)} frames")
    missing = tuple(str(c) for c in arrays["missing"]) if "missing" in arrays else ()
    unknown = sorted(set(missing) - set(channels))
    if unknown:
        named = ", ".join(map(repr, unknown[:3]))
        raise GloveDataError(f"{path}: 'missing' names {named}, not among its channels")
    units = request.units or stored_units or guessed_units(path, values)
    return finish(
        path,
        values,
        [f"frame {i}" for i in range(values.shape[0])],
        request,
        channels=channels,
        units=units,
        fmt="npz",
        channel_map=known_map(channels),
        time_s=time_s,
        rate_hz=rate_hz,
        limits=RAW_LIMITS.get(known_glove(channels)) if units == "raw" else None,
        missing=missing,
    )
