"""Writing output files safely: never over an input, never half a file, no litter after a kill.

- `check_outputs(outputs, inputs)` runs before any work: every output must have an allowed
  suffix, lie in an existing folder that takes a new file, not be a folder itself, not be
  written twice, not be one of the command's inputs (the same file by (st_dev, st_ino),
  so symlinks and hard links are caught too), and not lie in the checkout's committed content
  (`gist_sim.paths.COMMITTED`) unless it is what `--update-committed` regenerates
  (`regenerated_path`).
- `write_atomically(path, write)` lets `write` fill a hidden temporary file beside `path`,
  named `.<name>.gist-sim-tmp-<pid>-<random><suffix>`, then renames it into place. The
  temporary file is removed on any failure, on Ctrl-C and, under `terminate_cleanly()`
  (which `gist_sim.cli.run_cli` installs), on SIGTERM; one left by a SIGKILLed run is
  removed by the next write beside it once its process is gone (`remove_stale_temporaries`).
"""

from __future__ import annotations

import contextlib
import glob
import json
import math
import os
import re
import signal
import tempfile
from collections.abc import Callable, Collection, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from types import FrameType

import numpy as np

from gist_sim.errors import GistSimError
from gist_sim.paths import COMMITTED, OUT_DIR, REPO_ROOT

#: What every temporary file's name contains, between the target's name and the writer's pid.
TEMP_MARK = ".gist-sim-tmp-"
#: `tempfile.mkstemp`'s random part: what a temporary of ours has between the pid and the suffix.
_TEMP_NAME = re.compile(
    r"^\.(?P<target>.+)" + re.escape(TEMP_MARK) + r"(?P<pid>\d{1,10})-[a-z0-9_]{8}(?P<suffix>.*)$"
)


class Terminated(BaseException):
    """SIGTERM arrived: unwinds like Ctrl-C so that `finally` blocks remove temporary files."""


@contextlib.contextmanager
def terminate_cleanly() -> Iterator[None]:
    """Within this block SIGTERM raises `Terminated` (main thread only; elsewhere a no-op)."""

    def handler(signum: int, frame: FrameType | None) -> None:
        raise Terminated(signum)

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread: signals cannot be handled here
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


#: Folders `make_folders` created in this process and not yet kept: a failed command removes them.
_made_folders: list[Path] = []


def make_folders(folder: Path) -> None:
    """Create `folder` and its missing parents, remembering the new ones (`remove_made_folders`)."""
    missing = [p for p in (folder, *folder.parents) if not p.exists()]
    folder.mkdir(parents=True, exist_ok=True)
    _made_folders.extend(reversed(missing))  # parents first, so that pop() goes deepest first


def remove_made_folders(keep: bool = False) -> None:
    """Remove the folders `make_folders` created that are still empty (a failed command leaves no
    trace), or with `keep` just forget them; a folder with anything in it always stays."""
    while _made_folders:
        folder = _made_folders.pop()
        if not keep:
            with contextlib.suppress(OSError):
                folder.rmdir()  # only an empty folder goes


def regenerated_path(committed: Path, update_committed: bool) -> Path:
    """Where to regenerate the committed file or folder `committed` (inside the checkout):
    `committed` itself with `--update-committed`, else the same path under `OUT_DIR`, whose
    folders are created (a folder's own, a file's parent; a path not made yet is a folder when it
    has no suffix, as a new demonstration set's is)."""
    if update_committed:
        return committed
    target = OUT_DIR / committed.relative_to(REPO_ROOT)
    folder = committed.is_dir() or (not committed.exists() and not committed.suffix)
    make_folders(target if folder else target.parent)  # removed again if the command fails
    return target


def temporary_name(path: Path) -> str:
    """The prefix of `path`'s temporary files written by this process."""
    return f".{path.name}{TEMP_MARK}{os.getpid()}-"


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except (ProcessLookupError, OverflowError):  # gone, or beyond any pid
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    return True


def remove_stale_temporaries(path: str | Path) -> list[Path]:
    """Delete temporary files of `path` left by writers that no longer run; returns them."""
    path = Path(path)
    removed = []
    try:
        candidates = list(path.parent.glob(f".{glob.escape(path.name)}{TEMP_MARK}*"))
    except OSError:
        return []
    for candidate in candidates:
        match = _TEMP_NAME.match(candidate.name)
        if (
            match is None
            or match["target"] != path.name
            or match["suffix"] != path.suffix
            or _process_alive(int(match["pid"]))
        ):
            continue
        with contextlib.suppress(OSError):
            candidate.unlink()
            removed.append(candidate)
    return removed


def write_atomically(
    path: str | Path, write: Callable[[Path], None], error_type: type[GistSimError] = GistSimError
) -> Path:
    """Let `write` fill a temporary file beside `path`, then rename it into place.

    A new file gets the permissions a plain `open()` would give it (0666 less the umask), a
    replaced one keeps its own, and an OSError becomes a one-line `error_type` naming the path.
    Stale temporaries of `path` from killed runs are removed first.
    """
    path = Path(path)
    remove_stale_temporaries(path)
    temporary: str | None = None
    try:
        mode = _mode_of_new_file(path)
        fd, temporary = tempfile.mkstemp(dir=path.parent, prefix=temporary_name(path), suffix=path.suffix)
        os.close(fd)
        write(Path(temporary))
        os.chmod(temporary, mode)
        os.replace(temporary, path)
    except OSError as error:
        raise error_type(f"cannot write {path}: {error.strerror or error}") from None
    finally:
        if temporary is not None and os.path.lexists(temporary):
            os.unlink(temporary)
    return path


def _mode_of_new_file(path: Path) -> int:
    """The permission bits `path` should have: its own if it exists, else 0666 less the umask."""
    try:
        return os.stat(path).st_mode & 0o7777
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def write_text(path: str | Path, text: str) -> Path:
    """Write `text` (UTF-8) to `path` atomically."""
    return write_atomically(path, lambda temporary: temporary.write_text(text, encoding="utf-8"))


def finite_json(value: object) -> object:
    """`value` with every NaN or infinite float (an unstable rollout's angle, a still finger's
    confidence) as None and numpy scalars as Python ones, so that it is strict JSON."""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {k: finite_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_json(v) for v in value]
    return value


def json_text(document: object, indent: int = 1) -> str:
    """`document` as strict JSON (`finite_json`: no NaN or Infinity), indented, with a final newline."""
    return json.dumps(finite_json(document), indent=indent, allow_nan=False) + "\n"


def write_json(path: str | Path, document: object, indent: int = 1) -> Path:
    """Write `document` as strict indented JSON (`json_text`) to `path` atomically."""
    return write_text(path, json_text(document, indent))


def folder_files(folder: str | Path) -> list[Path]:
    """The files directly in `folder` (none if it is not a folder): a folder input's contents."""
    folder = Path(folder)
    return sorted(p for p in folder.iterdir() if p.is_file()) if folder.is_dir() else []


def check_outputs(
    outputs: Mapping[str, tuple[str | Path | None, str | Sequence[str]]],
    inputs: Iterable[str | Path | None] = (),
    *,
    committed: Collection[str] = (),
) -> dict[str, Path | None]:
    """Fail before any work if an output cannot be written where asked, would replace an input
    or would write into the checkout's committed content.

    `outputs` maps an option's name (for the message, e.g. "--json") to (path or None, allowed
    suffixes; "/" for a folder). `committed` names the outputs that may lie in the committed
    content: those a command regenerates there under `--update-committed`. Returns the same keys
    with `Path`s (None passes through).
    """
    inputs = [Path(p) for p in inputs if p is not None]
    checked: dict[str, Path | None] = {}
    seen: dict[tuple[int, int] | str, str] = {}
    for option, (path, suffixes) in outputs.items():
        if path is None:
            checked[option] = None
            continue
        path = Path(path)
        if suffixes == "/":
            _check_folder(option, path)
        else:
            _check_file(option, path, suffixes, inputs)
        if option not in committed:
            _refuse_committed(option, path)
        key = _identity(path)
        if key in seen:
            raise GistSimError(f"{option} {path} is also {seen[key]}: give each output its own path")
        seen[key] = option
        checked[option] = path
    return checked


def check_output(path: str | Path | None, suffixes: str | Sequence[str], *inputs: str | Path) -> Path | None:
    """`check_outputs` for a single output file (None passes through)."""
    return check_outputs({"output": (path, suffixes)}, inputs)["output"]


def _named(option: str) -> str:
    """How a message names an output: by its option ("--json "), or not at all for a command's
    single unnamed output."""
    return "" if option == "output" else f"{option} "


def _check_file(option: str, path: Path, suffixes: str | Sequence[str], inputs: list[Path]) -> None:
    allowed = (suffixes,) if isinstance(suffixes, str) else tuple(suffixes)
    name = _named(option)
    if path.name.lower() in allowed:  # ".png" is a hidden file without a suffix, to Python
        raise GistSimError(f"{name}{path}: give the output a name before {path.name}")
    if path.suffix.lower() not in allowed:
        raise GistSimError(f"{name}{path}: the output must end in {' or '.join(allowed)}")
    if path.is_dir():
        raise GistSimError(f"{name}{path} is a folder: give a file name ending in {' or '.join(allowed)}")
    if not path.parent.exists() and _in_out(Path(os.path.realpath(path.parent)), Path.cwd() / OUT_DIR):
        make_folders(path.parent)  # out/ is ours: `--video out/cap3.mp4` works on a fresh clone
    if not path.parent.is_dir():
        if path.parent.exists():
            raise GistSimError(f"{name}{path}: {path.parent} is a file, not a folder; choose another output")
        raise GistSimError(f"{name}{path}: folder {path.parent} does not exist; create it first")
    _refuse_input(f"{name}{path}", path, inputs)
    if path.is_symlink():
        raise GistSimError(
            f"{name}{path} is a symbolic link: give the path of the file itself (it would be replaced)"
        )
    _probe_writable(f"{name}{path}", path)


def _check_folder(option: str, path: Path) -> None:
    if not path.is_dir():
        what = "is a file" if path.exists() else "does not exist"
        raise GistSimError(f"{option} {path} {what}: give an existing folder (create it first)")
    _probe_writable(f"{option} {path}", path / "probe")


def _probe_writable(label: str, path: Path) -> None:
    """Create and remove a temporary beside `path`: the write permission check that holds for root
    too (os.access says yes to root on read-only mounts such as /proc)."""
    try:
        fd, probe = tempfile.mkstemp(dir=path.parent, prefix=temporary_name(path))
    except OSError as error:
        raise GistSimError(
            f"{label}: cannot write in {path.parent} ({error.strerror or error}); choose another output"
        ) from None
    os.close(fd)
    os.unlink(probe)


def _refuse_committed(option: str, path: Path) -> None:
    """Refuse an output in (or a folder of) the checkout's committed content: a documented command
    never changes the checkout, and a typo must not replace a committed record or demonstration."""
    real = Path(os.path.realpath(path))
    if real == REPO_ROOT:  # a folder output there spreads untracked files over the checkout
        raise GistSimError(
            f"{_named(option)}{path} is the checkout itself: write into out/ (git-ignored) or elsewhere"
        )
    for part in COMMITTED:
        if real == part or part in real.parents:
            raise GistSimError(
                f"{_named(option)}{path} is in the project's committed {part.relative_to(REPO_ROOT)}: write "
                "elsewhere (out/ is git-ignored; the scripts that regenerate committed files offer "
                "--update-committed)"
            )
    if REPO_ROOT in real.parents and not _in_out(real):  # `-o x.json` from the checkout left it dirty
        raise GistSimError(
            f"{_named(option)}{path} is in the checkout: write into out/ (git-ignored) or elsewhere"
        )


def _in_out(path: Path, *also: Path) -> bool:
    """Whether `path` (real) is the checkout's out/ folder (or one of `also`) or inside it."""
    for out in (REPO_ROOT / OUT_DIR, *(Path(os.path.realpath(a)) for a in also)):
        if path == out or out in path.parents:
            return True
    return False


def _refuse_input(label: str, path: Path, inputs: Sequence[Path]) -> None:
    if not os.path.lexists(path):
        return
    for source in inputs:
        if same_file(path, source):
            raise GistSimError(
                f"{label} is the input {source}: writing it would destroy the input; choose another output"
            )


def same_file(a: Path, b: Path) -> bool:
    """The same file by (st_dev, st_ino) (symlinks followed, hard links caught), or the same path."""
    try:
        return os.path.samefile(a, b)
    except OSError:  # one does not exist (or a dangling link): compare the paths
        return os.path.abspath(a) == os.path.abspath(b)


def _identity(path: Path) -> tuple[int, int] | str:
    """What makes two outputs the same: the existing file's (st_dev, st_ino), else the real path."""
    try:
        st = os.stat(path)
        return (st.st_dev, st.st_ino)
    except OSError:
        return os.path.realpath(path)
