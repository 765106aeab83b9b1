"""One validation layer for everything the project reads: bounded file access and typed field checks.

Every reader (glove recordings, channel maps, gists, step magnitudes, refined records, demo
truth) opens its file with `open_regular` or `read_json` and checks each value with the field
checkers below before the value reaches numpy or MuJoCo. A failure raises `InputError` (or the
reader's own subclass of `GistSimError`) with one line naming the file, the field, what was
found and what is allowed; the CLI prints that line and exits with status 2.

The limits are generous for real data and small enough that a tiny hostile file cannot make
the project allocate gigabytes, loop forever or overflow a number.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import stat
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import IO, Any, TypeVar

import numpy as np

from gist_sim.errors import GistSimError

#: Largest recording file read (bytes): the bundled real recordings are under 4 MB and a
#: NinaPro subject file with EMG is a few hundred MB; larger input is refused before reading.
MAX_RECORDING_BYTES = 512 * 2**20
#: Largest JSON file read (bytes): a gist of a day-long 100 Hz recording is a few MB.
MAX_JSON_BYTES = 64 * 2**20
#: Deepest JSON nesting accepted: the project's files nest at most 5 levels; deeper input
#: would exhaust Python's recursion limit.
MAX_JSON_DEPTH = 32
#: Most digits in a JSON integer: int64 has 19; longer ones are refused before conversion
#: (Python's own limit, 4300 digits, raises ValueError only after the work).
MAX_INT_DIGITS = 20
#: Largest random seed: CMA-ES seeds numpy's legacy generator, which takes at most 2**32 - 1,
#: with seed + 1.
MAX_SEED = 2**32 - 2
#: The most rollouts one search may spend (an hour or two on 2 cores; a typo must not start a search of days).
MAX_BUDGET = 100_000
#: The most perturbed scenes or copies one command builds (each is a pre-grasp solve and a rollout
#: per policy run on it): an evening's work, where a typo of 10^8 ran on for good.
MAX_SCENES = 4096
#: The largest count any other option takes (steps, repeats, cells, ...): a typo of 10^12 is refused.
MAX_COUNT = 10_000_000

T = TypeVar("T")


class InputError(GistSimError, ValueError):
    """A file or parameter that fails validation; also a ValueError, as bad values always were."""


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):  # fmt: skip
        if test(mode):
            return name
    return "not a regular file"


def open_regular(
    path: str | os.PathLike[str], what: str, max_bytes: int, error: type[GistSimError] = InputError
) -> IO[bytes]:
    """Open a regular file of at most `max_bytes` for binary reading, or fail in one line.

    `what` names the file in messages ("gist file", "channel-map file").
    The file is opened non-blocking and checked with fstat on the open descriptor, so a FIFO
    never blocks, a device (/dev/zero) is never read and the check cannot race a rename.
    """
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise error(f"{path}: no such {what}; check the path") from None
    except OSError as problem:
        raise error(f"{path}: cannot read {what} ({problem.strerror})") from None
    info = os.fstat(fd)
    if not stat.S_ISREG(info.st_mode):
        os.close(fd)
        raise error(f"{path}: is {_kind(info.st_mode)}; give a regular {what}")
    if info.st_size > max_bytes:
        os.close(fd)
        raise error(
            f"{path}: {info.st_size} bytes; a {what} may have at most {max_bytes} "
            "(see the limits in gist_sim.validate)"
        )
    os.set_blocking(fd, True)
    return os.fdopen(fd, "rb")


def read_bytes(
    path: str | os.PathLike[str], what: str, max_bytes: int, error: type[GistSimError] = InputError
) -> bytes:
    """The whole content of a regular file of at most `max_bytes` (`open_regular`'s checks)."""
    with open_regular(path, what, max_bytes, error) as stream:
        try:
            data = stream.read(max_bytes + 1)
        except OSError as problem:
            raise error(f"{path}: cannot read {what} ({problem.strerror})") from None
    if len(data) > max_bytes:
        raise error(f"{path}: grew beyond {max_bytes} bytes while being read")
    return data


def read_text(
    path: str | os.PathLike[str], what: str, max_bytes: int, error: type[GistSimError] = InputError
) -> str:
    """A UTF-8 text file (a leading BOM is dropped) with `read_bytes`'s checks."""
    try:
        return read_bytes(path, what, max_bytes, error).decode("utf-8-sig")
    except UnicodeDecodeError as problem:
        raise error(
            f"{path}: not UTF-8 text ({problem.reason} at byte {problem.start}); "
            "save it as UTF-8 (a UTF-16 or Latin-1 export reads as this)"
        ) from None


def _bounded_int(digits: str) -> int:
    if len(digits.lstrip("-")) > MAX_INT_DIGITS:
        raise ValueError(f"an integer of {len(digits)} digits (at most {MAX_INT_DIGITS} are allowed)")
    return int(digits)


def _depth(value: Any) -> int:
    """Nesting depth of parsed JSON, iteratively (no recursion on hostile input)."""
    deepest, pending = 0, [(value, 1)]
    while pending:
        item, depth = pending.pop()
        if isinstance(item, dict | list):
            deepest = max(deepest, depth)
            children = item.values() if isinstance(item, dict) else item
            pending.extend((child, depth + 1) for child in children if isinstance(child, dict | list))
    return deepest


def read_json(path: str | os.PathLike[str], what: str, error: type[GistSimError] = InputError) -> Any:
    """Parse a JSON file with bounded size, nesting depth and integer length."""
    text = read_text(path, what, MAX_JSON_BYTES, error)
    try:
        data = json.loads(text, parse_int=_bounded_int)
    except json.JSONDecodeError as problem:
        raise error(f"{path}: not a JSON {what}: not valid JSON ({problem})") from None
    except RecursionError:
        raise error(f"{path}: JSON nested deeper than Python can parse; not a {what}") from None
    except ValueError as problem:
        raise error(f"{path}: {problem}; not a {what}") from None
    if _depth(data) > MAX_JSON_DEPTH:
        raise error(f"{path}: JSON nested deeper than {MAX_JSON_DEPTH} levels; not a {what}")
    return data


# ---------------------------------------------------------------------------------------------
# Field checkers: each returns the checked value (converted to the Python type it stands for).


def number(
    value: object,
    where: str,
    lo: float = -math.inf,
    hi: float = math.inf,
    *,
    lo_open: bool = False,
    unit: str = "",
    error: type[GistSimError] = InputError,
) -> float:
    """A finite real number (not a bool) in [lo, hi], or (lo, hi] with `lo_open`.

    The message names the bound that was broken: "sigma must be > 0, got 0.0".
    """
    finite = f"a finite number{f' ({unit})' if unit else ''}"
    unit = f" {unit}" if unit else ""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise error(f"{where} must be {finite}, got {value!r:.60}")
    try:
        result = float(value)
    except OverflowError:  # a Python int beyond float range
        result = math.inf
    if not math.isfinite(result):
        raise error(f"{where} must be {finite}, got {result!r}")
    if result < lo or (lo_open and result == lo):
        raise error(f"{where} must be {'>' if lo_open else '>='} {lo:g}{unit}, got {result!r}")
    if result > hi:
        raise error(f"{where} must be <= {hi:g}{unit}, got {result!r}")
    return result


def whole(value: object, where: str, lo: int, hi: int, *, error: type[GistSimError] = InputError) -> int:
    """A whole number in [lo, hi]: an int or an integral float, never a bool (Python's bools are ints)."""
    integral = isinstance(value, int | np.integer) or (
        isinstance(value, float | np.floating) and math.isfinite(value) and float(value).is_integer()
    )
    if isinstance(value, bool) or not integral or not lo <= value <= hi:  # type: ignore[operator]
        raise error(f"{where} must be a whole number in [{lo}, {hi}], got {value!r:.60}")
    return int(value)  # type: ignore[call-overload]


def seed(value: object, where: str = "seed") -> int:
    """A random seed: a whole number in [0, MAX_SEED]. None would draw from the OS and a
    negative seed (through CMA-ES's seed + 1 = 0) from the clock: neither is reproducible."""
    return whole(value, where, 0, MAX_SEED, error=GistSimError)


def is_power_of_two(n: int) -> bool:
    """Whether n is 1, 2, 4, ... (the sizes of a Sobol design)."""
    return n > 0 and not n & (n - 1)


def choice(
    value: object, where: str, allowed: Sequence[str], *, error: type[GistSimError] = InputError
) -> str:
    """One of the strings in `allowed`."""
    if not isinstance(value, str) or value not in allowed:
        raise error(f"{where} must be one of {', '.join(map(repr, allowed))}, got {value!r:.60}")
    return value


def text(value: object, where: str, *, optional: bool = False, error: type[GistSimError] = InputError) -> str:
    """A string (or None where `optional`)."""
    if value is None and optional:
        return value  # type: ignore[return-value]
    if not isinstance(value, str):
        raise error(f"{where} must be a string{' or null' if optional else ''}, got {value!r:.60}")
    return value


def flag(value: object, where: str, *, error: type[GistSimError] = InputError) -> bool:
    """true or false (not 0, 1 or "yes")."""
    if not isinstance(value, bool):
        raise error(f"{where} must be true or false, got {value!r:.60}")
    return value


def mapping(
    value: object,
    where: str,
    required: Sequence[str] = (),
    *,
    only: Sequence[str] | None = None,
    error: type[GistSimError] = InputError,
) -> dict[str, Any]:
    """A JSON object with string keys that has every key in `required` and, with `only`, no
    other key than those (a misspelt optional key would otherwise be ignored, its default used)."""
    if not isinstance(value, Mapping) or not all(isinstance(key, str) for key in value):
        raise error(f"{where} must be an object with named fields, got {type(value).__name__}")
    missing = [key for key in required if key not in value]
    if missing:
        keys = ", ".join(map(repr, missing))
        raise error(f"{where}: missing key {keys}; add {'them' if len(missing) > 1 else 'it'}")
    unknown = [key for key in value if only is not None and key not in only]
    if unknown:
        raise error(f"{where}: unknown key {unknown[0]!r:.40}; the keys are {', '.join(only or ())}")
    return dict(value)


def sequence(
    value: object,
    where: str,
    length: int | None = None,
    max_length: int | None = None,
    *,
    error: type[GistSimError] = InputError,
) -> list[Any]:
    """A JSON array, of exactly `length` or at most `max_length` items when given."""
    if not isinstance(value, list | tuple):
        raise error(f"{where} must be a list, got {type(value).__name__}")
    if length is not None and len(value) != length:
        raise error(f"{where} must have {length} items, got {len(value)}")
    if max_length is not None and len(value) > max_length:
        raise error(f"{where} may have at most {max_length} items, got {len(value)}")
    return list(value)


def each(
    check: Callable[..., T], values: object, where: str, *args: Any, max_length: int | None = None
) -> tuple[T, ...]:
    """A list whose every item passes `check(item, "where[k]", *args)`."""
    items = sequence(values, where, max_length=max_length)
    return tuple(check(item, f"{where}[{k}]", *args) for k, item in enumerate(items))


def from_fields(
    cls: Callable[..., T],
    data: object,
    where: str,
    *,
    ignore_unknown: bool = False,
    check: Callable[[T], T] | None = None,
    error: type[GistSimError] = InputError,
) -> T:
    """A dataclass or NamedTuple from a JSON object, each field checked and named under `where`.

    The checks are the class's own (`__post_init__`) or `check(instance)`; unknown keys are
    refused unless `ignore_unknown`.
    """
    names = list(getattr(cls, "_fields", None) or (f.name for f in dataclasses.fields(cls)))  # type: ignore[arg-type]
    fields = mapping(data, where, error=error)
    unknown = sorted(set(fields) - set(names))
    if unknown and not ignore_unknown:
        raise error(
            f"{where} has unknown field {', '.join(map(repr, unknown))}; the fields are {', '.join(names)}"
        )
    try:
        instance = cls(**{key: value for key, value in fields.items() if key in names})
        return check(instance) if check is not None else instance
    except GistSimError as problem:
        raise error(f"{where}.{problem}") from None
