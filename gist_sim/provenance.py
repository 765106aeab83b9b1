"""What produced a result: the versions of the software a record was made with.

Refined records store them, so that a replay that no longer matches its record can be traced
to the release that moved it (MuJoCo's contact solver changes numbers between releases).
"""

from __future__ import annotations

import platform
from importlib import metadata

#: distributions whose version decides the numbers a simulation or an extraction gives.
RECORDED_DISTRIBUTIONS = ("gist-sim", "mujoco", "numpy", "scipy", "mink", "daqp", "cma")


def software_versions() -> dict[str, str]:
    """`{"python": "3.11.7", "gist-sim": "0.1.0", "mujoco": "4.1.0", ...}` for this process."""
    versions = {"python": platform.python_version()}
    for name in RECORDED_DISTRIBUTIONS:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions
