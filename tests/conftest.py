"""Shared fixtures: offscreen GL by default, the optional ../shared folder, and a test run that
writes nothing into the checkout (no hypothesis database, MuJoCo's log in a temporary folder)."""

from __future__ import annotations

import os
import tempfile

os.environ.setdefault("MUJOCO_GL", "egl")

from pathlib import Path  # noqa: E402

import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402
from hypothesis.configuration import set_hypothesis_home_dir  # noqa: E402

from gist_sim.paths import shared_dir  # noqa: E402

settings.register_profile("gist-sim", database=None, derandomize=True)  # the same examples every run
settings.load_profile("gist-sim")
#: Hypothesis caches constants and unicode data under its home folder (default ./.hypothesis)
#: even without a database: a temporary folder, removed at exit.
_HYPOTHESIS_HOME = tempfile.TemporaryDirectory(prefix="gist-sim-hypothesis-")
set_hypothesis_home_dir(_HYPOTHESIS_HOME.name)


@pytest.fixture(scope="session", autouse=True)
def _work_in_a_temporary_folder(tmp_path_factory: pytest.TempPathFactory):
    """Run every test from a temporary folder: MuJoCo writes MUJOCO_LOG.TXT into the working
    directory, and nothing a test does may land in the checkout."""
    previous = Path.cwd()
    os.chdir(tmp_path_factory.mktemp("cwd"))
    yield
    os.chdir(previous)


@pytest.fixture(scope="session")
def shared() -> Path:
    """The ../shared folder with real recordings and the Menagerie hand; skip when absent."""
    path = shared_dir()
    if path is None:
        pytest.skip("../shared is absent (real recordings and the Menagerie hand are optional)")
    return path
