"""The optional `[sweep]` extra: pyarrow, ray (and tomli on Python 3.10) are imported on first use only."""

from __future__ import annotations

import importlib
from types import ModuleType

from gist_sim.errors import GistSimError

INSTALL = "pip install -e '.[sweep]'"


def require(module: str) -> ModuleType:
    """Import `module` (e.g. "pyarrow.parquet", "ray"), or say in one line how to install it."""
    try:
        return importlib.import_module(module)
    except ImportError:
        package = module.split(".")[0]
        raise GistSimError(f"sweeps need {package}, which the core install leaves out: {INSTALL}") from None
