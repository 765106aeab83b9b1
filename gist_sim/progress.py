"""Progress bars for long work: drawn on a terminal, silent in a piped log.

Every bar in the project goes through `progress_bar`, so a run redirected to a file (a CI log, a
sweep under `nohup`) is not filled with a bar's redraws: tqdm's ``disable=None`` draws a bar only
when stderr is a terminal.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any


def progress_bar(iterable: Iterable | None = None, *, shown: bool = True, **options: Any):
    """A tqdm bar over `iterable` (or one updated by hand with `total=`).

    `shown=False` switches it off; `shown=True` draws it only where stderr is a terminal.
    `options` go to tqdm unchanged (`total`, `desc`, `unit`, `leave`).
    """
    from tqdm import tqdm

    return tqdm(iterable, disable=None if shown else True, **options)
