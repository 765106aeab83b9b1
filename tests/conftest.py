"""Shared fixtures: offscreen GL by default and the optional ../shared folder."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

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
