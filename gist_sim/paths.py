"""Where the project's bundled files live, found relative to the package."""

from __future__ import annotations

import os
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
ASSETS_DIR = REPO_ROOT / "assets"
HAND_XML = ASSETS_DIR / "shadow_hand" / "right_hand.xml"
SCENES_DIR = REPO_ROOT / "scenes" / "bottle_caps"
DATA_DIR = REPO_ROOT / "data"


#: Where the scripts that regenerate committed files write unless told otherwise: the same path
#: under `out/` in the working directory (git ignores out/), so a documented command never
#: changes the checkout.
OUT_DIR = Path("out")

#: The checkout's committed content: every file git tracks lies in one of these. No command
#: writes there but the regenerating scripts under `--update-committed`
#: (`gist_sim.files.check_outputs`).
COMMITTED: tuple[Path, ...] = tuple(
    REPO_ROOT / name
    for name in (".ci", "assets", "data", "docs", "gist_sim", "scenes", "scripts", "tests",
                 ".gitignore", "README.md", "constraints.txt", "pyproject.toml")
)  # fmt: skip


def repo_relative(path: str | Path) -> str:
    """`path` relative to the checkout when it lies inside it (so a written file names no
    machine's folders), else absolute."""
    path = Path(path).resolve()
    return str(path.relative_to(REPO_ROOT)) if path.is_relative_to(REPO_ROOT) else str(path)


def shared_dir() -> Path | None:
    """The read-only `shared/` folder beside the checkout (or `$GIST_SIM_SHARED`), if present.

    Real glove recordings and the Menagerie hand live there; they are never part of the
    project, so every user of this function must cope with `None`.
    """
    # an empty variable counts as unset (it made "." the shared folder)
    candidate = Path(os.environ.get("GIST_SIM_SHARED") or REPO_ROOT.parent / "shared")
    return candidate if candidate.is_dir() else None
