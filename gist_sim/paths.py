"""Where the project's bundled files live, found relative to the package."""

from __future__ import annotations

import os
from pathlib import Path

from gist_sim.files import make_folders

REPO_ROOT = Path(__file__).resolve().parent.parent
ASSETS_DIR = REPO_ROOT / "assets"
HAND_XML = ASSETS_DIR / "shadow_hand" / "right_hand.xml"
SCENES_DIR = REPO_ROOT / "scenes" / "bottle_caps"
DATA_DIR = REPO_ROOT / "data"


#: Where the scripts that regenerate committed files write unless told otherwise: the same path
#: under `out/` in the working directory (git ignores out/), so a documented command never
#: changes the checkout.
OUT_DIR = Path("out")


def regenerated_path(committed: Path, update_committed: bool) -> Path:
    """Where to regenerate the committed file or folder `committed` (inside the checkout):
    `committed` itself with `--update-committed`, else the same path under `OUT_DIR`, whose
    folders are created (a folder's own, a file's parent)."""
    if update_committed:
        return committed
    target = OUT_DIR / committed.relative_to(REPO_ROOT)
    make_folders(target if committed.is_dir() else target.parent)  # removed again if the command fails
    return target


def shared_dir() -> Path | None:
    """The read-only `shared/` folder beside the checkout (or `$GIST_SIM_SHARED`), if present.

    Real glove recordings and the Menagerie hand live there; they are never part of the
    project, so every user of this function must cope with `None`.
    """
    candidate = Path(os.environ.get("GIST_SIM_SHARED", REPO_ROOT.parent / "shared"))
    return candidate if candidate.is_dir() else None
