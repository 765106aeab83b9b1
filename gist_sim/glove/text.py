"""Text tables with line numbers: the parsing helpers of the text formats (errors name line and cell)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from gist_sim import validate
from gist_sim.glove.errors import GloveDataError
from gist_sim.glove.recording import MAX_VALUES

#: Longest line of a text recording: a transposed CyberGlove III dump holds one channel of the
#: whole recording on a line (the bundled 7-minute one: 169 kB).
MAX_LINE_CHARS = 4 * 2**20
#: How messages name a recording ("no such file", "give a regular file").
RECORDING = "file"


def split(line: str, delimiter: str | None) -> list[str]:
    return [cell.strip() for cell in line.split(delimiter)]


def read_lines(path: Path) -> list[tuple[int, str]]:
    """Non-blank lines of a text file with their 1-based numbers; empty file is an error."""
    text = validate.read_text(path, RECORDING, validate.MAX_RECORDING_BYTES, GloveDataError)
    numbered = [(i + 1, line) for i, line in enumerate(text.splitlines()) if line.strip()]
    if not numbered:
        raise GloveDataError(f"{path}: the file is empty; record at least 2 frames")
    longest = max(numbered, key=lambda item: len(item[1]))
    if len(longest[1]) > MAX_LINE_CHARS:
        raise GloveDataError(
            f"{path}, line {longest[0]}: {len(longest[1])} characters; a recording line may have "
            f"at most {MAX_LINE_CHARS} (is this a glove recording?)"
        )
    return numbered


def parse_rows(
    path: Path,
    numbered: Sequence[tuple[int, str]],
    delimiter: str | None,
    n_columns: int,
    usecols: Sequence[int] | None = None,
    column_names: Sequence[str] | None = None,
) -> np.ndarray:
    """Parse numeric rows, each with exactly `n_columns` cells; errors name the line and cell.

    numpy parses the whole block at once; only when that fails do we walk the rows to find
    the first bad cell, so good files stay fast and bad files get a precise message.
    """
    if len(numbered) * n_columns > MAX_VALUES:  # before the rows are split and parsed (gigabytes)
        raise GloveDataError(
            f"{path}: {len(numbered)} rows of {n_columns} values; at most {MAX_VALUES} values are supported"
        )
    for number, text in numbered:
        found = len(split(text, delimiter))
        if found != n_columns:
            raise GloveDataError(
                f"{path}, line {number}: {found} column{'' if found == 1 else 's'}, "
                f"expected {n_columns}" + (" (one value per column of the header)" if column_names else "")
            )  # the headerless formats (DB-KS, VMG30, CyberGlove III) have no header to name
    texts = [text for _, text in numbered]
    if not texts:
        return np.empty((0, len(usecols) if usecols is not None else n_columns))
    try:
        # comments=None: numpy's default '#' dropped a row that the column check had counted
        return np.loadtxt(
            texts, delimiter=delimiter, usecols=usecols, ndmin=2, dtype=np.float64, comments=None
        )
    except ValueError as error:
        for number, text in numbered:
            cells = split(text, delimiter)
            for position in usecols if usecols is not None else range(n_columns):
                if not is_number(cells[position]):
                    name = column_names[position] if column_names else f"column {position + 1}"
                    raise GloveDataError(
                        f"{path}, line {number}: {cells[position]!r} in {name} is not a number"
                    ) from None
        raise GloveDataError(f"{path}: cannot parse the numbers ({error})") from None


def is_number(cell: str) -> bool:
    """Whether numpy reads `cell` as a number: Python's float also takes "1_0" and non-ASCII
    digits, which numpy refuses (the bad cell was then not found, and its line not named)."""
    if "_" in cell or not cell.isascii():
        return False
    try:
        float(cell)
    except ValueError:
        return False
    return True
