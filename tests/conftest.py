"""Shared fixtures: offscreen GL by default and the optional ../shared folder."""

from __future__ import annotations

import os
import tempfile

os.environ.setdefault("MUJOCO_GL", "egl")
# Hypothesis caches (constants, unicode data) even with database=None: keep them out of the checkout.
_HYPOTHESIS_HOME = tempfile.TemporaryDirectory(prefix="gist-sim-hypothesis-")
os.environ.setdefault("HYPOTHESIS_STORAGE_DIRECTORY", _HYPOTHESIS_HOME.name)

from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

from gist_sim.paths import shared_dir  # noqa: E402


@pytest.fixture(scope="session")
def shared() -> Path:
    """The ../shared folder with real recordings and the Menagerie hand; skip when absent."""
    path = shared_dir()
    if path is None:
        pytest.skip("../shared is absent (real recordings and the Menagerie hand are optional)")
    return path
