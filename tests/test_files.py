"""`gist_sim.files.write_atomically`: a failed write leaves the old file as it was and no
temporary file behind; a good one replaces it with plain-open() permissions."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from gist_sim.errors import GistSimError
from gist_sim.files import write_atomically


class Boom(RuntimeError):
    """Not an OSError: a bug in the writer itself."""


def _half_then_fail(error: Exception):
    def write(path: Path) -> None:
        path.write_text("half of the new")
        raise error

    return write


@pytest.mark.parametrize(
    ("error", "raised", "message"),
    [
        (OSError(28, "Disk full"), GistSimError, "cannot write {path}: Disk full"),
        (Boom("the writer broke"), Boom, "the writer broke"),
    ],
)
def test_a_failed_write_keeps_the_old_file(
    tmp_path: Path, error: Exception, raised: type[Exception], message: str
) -> None:
    path = tmp_path / "record.json"
    path.write_text("the old record\n")
    with pytest.raises(raised) as caught:
        write_atomically(path, _half_then_fail(error))
    assert str(caught.value) == message.format(path=path)
    assert path.read_text() == "the old record\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["record.json"]


def test_a_good_write_replaces_the_file_with_umask_permissions(tmp_path: Path) -> None:
    path = tmp_path / "record.json"
    path.write_text("the old record\n")
    umask = os.umask(0o027)
    try:
        assert write_atomically(path, lambda p: p.write_text("the new record\n")) == path
    finally:
        os.umask(umask)
    assert path.read_text() == "the new record\n"
    assert path.stat().st_mode & 0o777 == 0o640  # 0666 less the umask, not mkstemp's 0600
    assert sorted(p.name for p in tmp_path.iterdir()) == ["record.json"]
