"""Writing output files so that a failure never leaves half a file behind."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path

from gist_sim.errors import GistSimError


def write_atomically(
    path: str | Path, write: Callable[[Path], None], error_type: type[GistSimError] = GistSimError
) -> Path:
    """Let `write` fill a temporary file beside `path`, then rename it into place.

    The file gets the permissions a plain `open()` would give it (0666 less the umask), and
    an OSError becomes a one-line `error_type` naming the path.
    """
    path = Path(path)
    try:
        fd, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    except OSError as error:
        raise error_type(f"cannot write {path}: {error.strerror}") from None
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    try:
        write(Path(temporary))
        os.chmod(temporary, 0o666 & ~umask)
        os.replace(temporary, path)
    except OSError as error:
        raise error_type(f"cannot write {path}: {error.strerror}") from None
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)
    return path


def check_output(path: str | Path | None, suffixes: str | Sequence[str]) -> Path | None:
    """Fail before any work when an output cannot be written where asked (None passes through)."""
    if path is None:
        return None
    path = Path(path)
    allowed = (suffixes,) if isinstance(suffixes, str) else tuple(suffixes)
    if path.suffix.lower() not in allowed:
        raise GistSimError(f"{path}: the output must end in {' or '.join(allowed)}")
    if not path.parent.is_dir():
        raise GistSimError(f"{path}: folder {path.parent} does not exist; create it first")
    return path
