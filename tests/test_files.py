"""gist_sim.files: outputs are checked against inputs, temporaries never outlive their writer."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

import numpy as np
import pytest

from gist_sim.errors import GistSimError
from gist_sim.files import (
    TEMP_MARK,
    check_outputs,
    remove_stale_temporaries,
    temporary_name,
    write_atomically,
    write_json,
)
from gist_sim.paths import REPO_ROOT, repo_relative
from gist_sim.refine import save_refined


@pytest.fixture
def files(tmp_path: Path) -> Path:
    (tmp_path / "in.json").write_text('{"input": true}\n')
    (tmp_path / "folder.json").mkdir()
    return tmp_path


def refused(outputs: dict, inputs: list, match: str) -> str:
    with pytest.raises(GistSimError, match=match) as caught:
        check_outputs(outputs, inputs)
    message = str(caught.value)
    assert "\n" not in message
    return message


def test_an_output_that_is_an_input_is_refused_by_path_symlink_and_hard_link(files: Path) -> None:
    source = files / "in.json"
    os.symlink(source, files / "link.json")
    os.link(source, files / "hard.json")
    (files / "sub").mkdir()
    for same in (source, files / "link.json", files / "hard.json", files / "sub" / ".." / "in.json"):
        message = refused({"--json": (same, ".json")}, [source], "would destroy the input")
        assert message.startswith(f"--json {same} is the input {source}")
    # and the other way round: the input given through a link
    refused({"output": (source, ".json")}, [files / "link.json"], "is the input")
    assert source.read_text() == '{"input": true}\n'


def test_outputs_that_are_not_inputs_pass_and_come_back_as_paths(files: Path) -> None:
    checked = check_outputs(
        {"--json": (str(files / "new.json"), ".json"), "--video": (None, ".mp4"), "--dir": (files, "/")},
        [files / "in.json", None],
    )
    assert checked == {"--json": files / "new.json", "--video": None, "--dir": files}


@pytest.mark.parametrize(
    ("output", "suffixes", "match"),
    [
        ("folder.json", ".json", r"folder\.json is a folder: give a file name ending in \.json"),
        ("missing/x.json", ".json", r"folder .*missing does not exist; create it first"),
        ("x.txt", (".json", ".csv"), r"the output must end in \.json or \.csv"),
        ("in.json", "/", r"in\.json is a file: give an existing folder"),
        ("missing", "/", r"missing does not exist: give an existing folder"),
    ],
)
def test_unusable_outputs_are_refused_in_one_line(files: Path, output: str, suffixes, match: str) -> None:
    refused({"--out": (files / output, suffixes)}, [], match)


def test_a_folder_that_takes_no_new_file_is_refused_before_work(files: Path, monkeypatch) -> None:
    """Checked by creating a file, not with os.access, which says yes to root everywhere."""

    def denied(*args, **kwargs):
        raise PermissionError(errno.EACCES, "Permission denied")

    monkeypatch.setattr(tempfile, "mkstemp", denied)
    message = r"--json .*new\.json: cannot write in .* \(Permission denied\); choose another output"
    refused({"--json": (files / "new.json", ".json")}, [], message)
    refused({"--out": (files, "/")}, [], r"cannot write in")


def test_one_path_given_for_two_outputs_is_refused(files: Path) -> None:
    outputs = {"--json": (files / "a.json", ".json"), "the cap 3 record": (files / "." / "a.json", ".json")}
    refused(outputs, [], r"the cap 3 record .*a\.json is also --json: give each output its own path")


def test_write_atomically_names_its_temporary_and_removes_it_on_failure(tmp_path: Path) -> None:
    target = tmp_path / "out.json"
    target.write_text("old\n")
    seen: list[Path] = []

    def fail(temporary: Path) -> None:
        seen.append(temporary)
        temporary.write_text("half")
        raise GistSimError("boom")

    with pytest.raises(GistSimError, match="boom"):
        write_atomically(target, fail)
    assert seen[0].name.startswith(f".out.json{TEMP_MARK}{os.getpid()}-") and seen[0].suffix == ".json"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"] and target.read_text() == "old\n"
    with pytest.raises(GistSimError, match=r"^cannot write .*: "):
        write_atomically(tmp_path / "missing" / "x.json", lambda p: p.write_text("x"))


def _dead_pid() -> int:
    """The pid of a process that has exited."""
    done = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    )
    return int(done.stdout)


def test_stale_temporaries_of_gone_writers_are_removed_and_live_ones_kept(tmp_path: Path) -> None:
    target = tmp_path / "v.mp4"
    dead = _dead_pid()
    stale = tmp_path / f".v.mp4{TEMP_MARK}{dead}-abc_1234.mp4"
    live = tmp_path / f"{temporary_name(target)}def_5678.mp4"
    other = tmp_path / f".w.mp4{TEMP_MARK}{dead}-abc_1234.mp4"  # another output's
    notes = tmp_path / f".v.mp4{TEMP_MARK}{dead}-mynotes.txt"  # a user's file that looks alike
    huge = tmp_path / f".v.mp4{TEMP_MARK}{10**25}-abc_1234.mp4"  # no such pid can exist
    for p in (stale, live, other, notes, huge):
        p.write_bytes(b"partial")
    assert remove_stale_temporaries(target) == [stale]
    assert not stale.exists() and live.exists() and other.exists() and notes.exists() and huge.exists()
    write_atomically(target, lambda p: p.write_bytes(b"video"))  # nothing stands in the way
    assert target.read_bytes() == b"video"


WRITER = textwrap.dedent(
    """
    import sys, time
    from pathlib import Path
    from gist_sim.cli import run_cli
    from gist_sim.{module} import {function}

    def frames():
        import numpy as np
        for i in range(100000):
            yield np.full((32, 32, 3), i % 255, dtype=np.uint8)
            if i == 5:
                print("writing", flush=True)
            time.sleep(0.01)

    def slow(temporary):
        temporary.write_bytes(b"partial")
        print("writing", flush=True)
        time.sleep(60)

    sys.exit(run_cli(lambda: {call} and 0))
    """
)
WRITERS = {
    "json": ("files", "write_atomically", "write_atomically(Path(sys.argv[1]), slow)"),
    "video": ("render", "write_video", "write_video(frames(), sys.argv[1])"),
}


def _start_writer(kind: str, target: Path) -> subprocess.Popen:
    module, function, call = WRITERS[kind]
    code = WRITER.format(module=module, function=function, call=call)
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
    proc = subprocess.Popen([sys.executable, "-c", code, str(target)], env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
    assert proc.stdout is not None and proc.stdout.readline() == "writing\n", proc.stderr.read()
    return proc


@pytest.mark.parametrize(("kind", "name"), [("json", "out.json"), ("video", "v.mp4")])
def test_sigterm_while_writing_leaves_the_old_output_and_no_temporary(tmp_path: Path, kind, name) -> None:
    target = tmp_path / name
    target.write_bytes(b"old output\n")
    proc = _start_writer(kind, target)
    assert any(TEMP_MARK in p.name for p in tmp_path.iterdir())  # the write is under way
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 143 and err == "terminated\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == [name] and target.read_bytes() == b"old output\n"


def test_a_sigkilled_writers_temporary_is_removed_by_the_next_write(tmp_path: Path) -> None:
    target = tmp_path / "out.json"
    target.write_bytes(b"old output\n")
    proc = _start_writer("json", target)
    proc.kill()
    proc.wait(timeout=30)
    left = [p.name for p in tmp_path.iterdir() if p != target]
    assert len(left) == 1 and left[0].startswith(f".out.json{TEMP_MARK}{proc.pid}-")  # easy to spot
    assert target.read_bytes() == b"old output\n"
    write_atomically(target, lambda p: p.write_text("new\n"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"] and target.read_text() == "new\n"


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


def test_a_new_file_gets_umask_permissions_and_a_replaced_one_keeps_its_own(tmp_path: Path) -> None:
    path = tmp_path / "record.json"
    umask = os.umask(0o027)
    try:
        assert write_atomically(path, lambda p: p.write_text("the old record\n")) == path
        assert path.stat().st_mode & 0o777 == 0o640  # 0666 less the umask, not mkstemp's 0600
        path.chmod(0o600)
        write_atomically(path, lambda p: p.write_text("the new record\n"))
    finally:
        os.umask(umask)
    assert path.read_text() == "the new record\n"
    assert path.stat().st_mode & 0o777 == 0o600
    assert sorted(p.name for p in tmp_path.iterdir()) == ["record.json"]


def test_a_symlinked_output_is_refused_unless_it_points_to_an_input(tmp_path: Path) -> None:
    target = tmp_path / "other.json"
    target.write_text("keep\n")
    (tmp_path / "link.json").symlink_to(target)
    (tmp_path / "dangling.json").symlink_to(tmp_path / "missing" / "x.json")
    for name in ("link.json", "dangling.json"):
        with pytest.raises(GistSimError, match=f"{name} is a symbolic link: give the path"):
            check_outputs({"-o": (tmp_path / name, ".json")})
    with pytest.raises(GistSimError, match="would destroy the input"):
        check_outputs({"-o": (tmp_path / "link.json", ".json")}, [target])
    assert target.read_text() == "keep\n"


def test_checkout_paths_are_written_relative_and_committed_json_is_strict(tmp_path: Path) -> None:
    assert repo_relative(REPO_ROOT / "data" / "demos") == "data/demos"
    assert repo_relative(tmp_path / "x.csv") == str((tmp_path / "x.csv").resolve())
    tracked = subprocess.run(["git", "ls-files", "*.json"], cwd=REPO_ROOT, capture_output=True, text=True)
    if tracked.returncode != 0:
        pytest.skip("not a git checkout")
    # a JSON string that starts with "/" is an absolute path (docs/eval_*.json once named /work/...)
    absolute = [name for name in tracked.stdout.split() if '"/' in (REPO_ROOT / name).read_text()]
    assert absolute == []

    def refuse(constant: str) -> None:
        raise ValueError(f"{constant} is not JSON")

    for name in tracked.stdout.split():  # NaN and Infinity are Python's extension, not JSON
        json.loads((REPO_ROOT / name).read_text(), parse_constant=refuse)


def test_json_is_written_strict_with_null_for_what_is_not_a_finite_number(tmp_path: Path) -> None:
    """An unstable rollout's NaN angle or an infinite score in a record is written as null."""
    document = {"rotation_deg": float("nan"), "score": float("inf"), "quanta": np.int64(3),
                "rotations_deg": (np.float64(-np.inf), 88.5), "held": True, "name": "x"}  # fmt: skip
    expected = {"rotation_deg": None, "score": None, "rotations_deg": [None, 88.5], "quanta": 3, "held": True,
                "name": "x"}  # fmt: skip
    assert json.loads(write_json(tmp_path / "a.json", document).read_text()) == expected
    assert json.loads(save_refined(document, tmp_path / "b.json").read_text()) == expected


def test_an_empty_shared_variable_counts_as_unset(monkeypatch) -> None:
    """`GIST_SIM_SHARED=` made the working folder the shared one."""
    from gist_sim import paths

    monkeypatch.setenv("GIST_SIM_SHARED", "")
    expected = paths.REPO_ROOT.parent / "shared"
    assert paths.shared_dir() == (expected if expected.is_dir() else None)


def test_outputs_in_the_checkout_go_into_out_only(tmp_path: Path, monkeypatch) -> None:
    """`gist-sim extract ... -o x.json` from the checkout left `?? x.json` (and .git/ took files too);
    out/ is the checkout's own output folder, made on first use."""
    from gist_sim import files

    monkeypatch.setattr(files, "REPO_ROOT", tmp_path)  # a stand-in checkout
    (tmp_path / ".git").mkdir()
    for path in (tmp_path / "x.json", tmp_path / ".git" / "x.json"):
        with pytest.raises(GistSimError) as refused:
            files.check_output(path, ".json")
        assert "is in the checkout: write into out/ (git-ignored) or elsewhere" in str(refused.value)
    inside = tmp_path / "out" / "runs" / "x.json"
    assert files.check_output(inside, ".json") == inside and inside.parent.is_dir()
    with pytest.raises(GistSimError, match="folder .* does not exist; create it first"):
        files.check_output(tmp_path.parent / "elsewhere" / "x.json", ".json")  # only out/ is made
