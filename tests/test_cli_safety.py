"""Every command of gist-sim and every script: no output over an input, one-line errors, exit 2.

The scripts are imported and their `main(argv)` called in this process (no interpreter start
per case); outputs are refused before any simulation, so each case takes milliseconds.
"""

from __future__ import annotations

import errno
import importlib.util
import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import pytest

from gist_sim import cli
from gist_sim.demo import DEMOS_DIR
from gist_sim.files import regenerated_path
from gist_sim.paths import REPO_ROOT
from gist_sim.replay import REFINED_DIR

SCRIPTS = REPO_ROOT / "scripts"
ALL_SCRIPTS = sorted(p.stem for p in SCRIPTS.glob("*.py"))


def script(name: str) -> ModuleType:
    """scripts/<name>.py as a module (imported once)."""
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        sys.modules[name] = module
    return sys.modules[name]


def call(main: Callable[[list[str]], int], argv: list[object], prog: str = "gist-sim") -> int:
    """Run a `main(argv)` as program `prog` (argparse's name for it); argparse's exit becomes its status."""
    saved = sys.argv[0]
    sys.argv[0] = prog
    try:
        return main([str(a) for a in argv])
    except SystemExit as done:
        return int(done.code or 0)
    finally:
        sys.argv[0] = saved


@pytest.fixture
def work(tmp_path: Path) -> Path:
    """Copies of the inputs the commands read: a recording (also named .json), gists, records, demos."""
    shutil.copy(DEMOS_DIR / "cap3_trial1.csv", tmp_path / "rec.csv")
    shutil.copy(DEMOS_DIR / "cap3_trial1.csv", tmp_path / "rec.json")  # detected by content
    shutil.copy(DEMOS_DIR / "cap3_trial1.truth.json", tmp_path / "rec.truth.json")
    assert cli.main(["extract", str(tmp_path / "rec.csv"), "-o", str(tmp_path / "a.json")]) == 0
    shutil.copy(tmp_path / "a.json", tmp_path / "b.json")
    shutil.copy(REFINED_DIR / "cap3.json", tmp_path / "m.json")
    (tmp_path / "demos").mkdir()
    for p in sorted(DEMOS_DIR.glob("cap1_trial1*")):
        shutil.copy(p, tmp_path / "demos" / p.name)
    shutil.copytree(REFINED_DIR, tmp_path / "refined")
    os.symlink("a.json", tmp_path / "link.json")
    os.symlink("rec.json", tmp_path / "reclink.json")
    os.link(tmp_path / "b.json", tmp_path / "hard.json")
    (tmp_path / "afile").write_text("a file, not a folder\n")
    return tmp_path


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


#: (runner, argv with {w} for the work folder, what the one line must say)
OVER_INPUT = [
    ("gist-sim", "extract {w}/rec.json -o {w}/rec.json", "is the input"),
    ("gist-sim", "extract {w}/rec.json -o {w}/reclink.json", "is the input"),
    ("gist-sim", "consensus {w}/a.json {w}/b.json -o {w}/link.json", "is the input"),
    ("gist-sim", "extract {w}/rec.csv --map {w}/m.json -o {w}/m.json", "is the input"),
    ("gist-sim", "consensus {w}/a.json {w}/b.json -o {w}/a.json", "is the input"),
    ("gist-sim", "consensus {w}/a.json {w}/b.json -o {w}/hard.json", "is the input"),
    ("gist-sim", "evaluate {w}/demos --json {w}/demos/cap1_trial1.truth.json", "is the input"),
    ("gist-sim", "evaluate {w}/demos --plots {w}/afile", "is a file: give an existing folder"),
    ("gist-sim", "plot {w}/a.json -o {w}/demos", "must end in .png"),
    ("replay_gist", "--magnitudes {w}/m.json --json {w}/m.json --quiet", "is the input"),
    ("replay_gist", "--demo {w}/rec.csv --json {w}/rec.truth.json --quiet", "is the input"),
    ("replay_gist", "--video {w}/demos --quiet", "must end in .mp4"),
    ("replay_gist", "--video {w}/missing/v.mp4 --quiet", "does not exist; create it first"),
    (
        "refine_gist",
        "--out-dir {w}/refined --json {w}/refined/cap3.json --quiet",
        "record {w}/refined/cap3.json is also --json",
    ),
    ("refine_gist", "--out-dir {w} --plot {w}/missing/p.png --quiet", "does not exist"),
    ("refine_gist", "--out-dir {w}/afile --quiet", "--out-dir"),
    ("robustness", "--cap 3 --refined-dir {w}/refined --json {w}/refined/cap3.json", "is the input"),
    ("transfer_table", "--refined-dir {w}/refined --json {w}/refined/cap1.json", "is the input"),
    ("transfer_table", "--json {w}/t.txt", "must end in .json"),
    ("certify_table", "--caps 3 --json {w}/t.txt", "must end in .json"),
    ("certify_table", "--caps 3 --variants --seed 7", "with no --variants it does nothing"),
    (
        "evaluate_demos",
        "--demos {w}/demos --out {w} --json {w}/demos/cap1_trial1.truth.json --markdown {w}/e.md",
        "is the input",
    ),  # fmt: skip
    ("evaluate_demos", "--demos {w}/demos --out {w}/afile --json {w}/e.json --markdown {w}/e.md", "--out"),
    ("make_demos", "--out {w}/afile --caps 1 --trials 1", "is a file"),
    ("make_scenes", "--out-dir {w}/afile", "is a file"),
    ("plot_real_gist", "-o {w}/missing/g.png", "folder {w}/missing does not exist"),  # ../shared or not
]


def runner(name: str) -> Callable[[list[str]], int]:
    return cli.main if name == "gist-sim" else script(name).main


@pytest.mark.parametrize(
    ("command", "argv", "message"), OVER_INPUT, ids=[f"{c} {a}" for c, a, _ in OVER_INPUT]
)
def test_outputs_over_inputs_or_unusable_are_refused_before_work(
    work: Path, capsys: pytest.CaptureFixture[str], command: str, argv: str, message: str
) -> None:
    before = snapshot(work)
    code = call(runner(command), argv.format(w=work).split())
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("error: ") and message.format(w=work) in err, err
    assert snapshot(work) == before  # nothing written, nothing replaced, no temporary left


#: (runner, argv with {r} for the checkout): outputs aimed into the committed checkout.
INTO_CHECKOUT = [
    ("gist-sim", "extract {r}/data/demos/cap3_trial1.csv -o {r}/data/demos/cap3_trial1.gist.json"),
    ("gist-sim", "evaluate {r}/data/demos --json {r}/data/refined/cap3.json"),
    ("hold_study", "--cap 3 --json {r}/data/refined/cap3.json"),
    ("certify_table", "--caps 3 --variants --json {r}/data/demos/cap3_trial1.truth.json"),
    ("refine_gist", "--budget 3 --out-dir {r}/data/refined --quiet"),
    ("robustness", "--cap 3 --samples 1 --json {r}/data/refined/cap1.json --quiet"),
    ("make_demos", "--out {r}/data/demos --caps 3 --trials 1 --seed 7"),
    ("make_scenes", "--out-dir {r}/scenes/bottle_caps"),
    ("baseline_rl", "--out {r}/README.md"),
]


@pytest.mark.parametrize(("command", "argv"), INTO_CHECKOUT, ids=[f"{c} {a}" for c, a in INTO_CHECKOUT])
def test_outputs_into_the_committed_checkout_are_refused_before_work(
    capsys: pytest.CaptureFixture[str], command: str, argv: str
) -> None:
    """Only --update-committed writes into data/, docs/, scenes/, ... (a typo must not replace a
    committed record or demonstration, and a documented command never dirties the checkout)."""
    folders = [
        REPO_ROOT / "data" / "demos",
        REPO_ROOT / "data" / "refined",
        REPO_ROOT / "scenes" / "bottle_caps",
    ]
    before = [snapshot(f) for f in folders], (REPO_ROOT / "README.md").read_bytes()
    code = call(runner(command), argv.format(r=REPO_ROOT).split())
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "is in the project's committed " in err and "--update-committed" in err, (
        err
    )
    assert ([snapshot(f) for f in folders], (REPO_ROOT / "README.md").read_bytes()) == before


@pytest.mark.parametrize("name", ["gist-sim", *ALL_SCRIPTS])
def test_argument_errors_are_one_line_with_a_help_hint(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    prog = "gist-sim" if name == "gist-sim" else f"{name}.py"
    assert call(runner(name), ["--no-such-option"], prog) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert err.startswith(f"{prog}: error: ") and err.endswith(f"(see {prog} --help)\n")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        ([], "the following arguments are required: COMMAND"),
        (["bogus"], "invalid choice: 'bogus'"),
        (["--bogus"], "unrecognized arguments: --bogus"),  # it said "arguments are required: COMMAND"
        (["extract"], "the following arguments are required: FILE"),
        (["render", "--cap", "x", "-o", "x.png"], "argument --cap: invalid int value: 'x'"),
    ],
)
def test_gist_sim_argument_errors_keep_argparse_message(argv, message, capsys) -> None:
    assert call(cli.main, argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and "--help)" in err


@pytest.mark.parametrize("name", ["gist-sim", *ALL_SCRIPTS])
def test_help_prints_and_exits_0(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    """argparse formats help strings with %: a literal one must be %%, or --help itself fails."""
    prog = "gist-sim" if name == "gist-sim" else f"{name}.py"
    assert call(runner(name), ["--help"], prog) == 0
    assert capsys.readouterr().out.startswith(f"usage: {prog}")


def test_help_stays_full(capsys: pytest.CaptureFixture[str]) -> None:
    assert call(script("replay_gist").main, ["--help"], "replay_gist.py") == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: replay_gist.py") and "--magnitudes PATH" in out and "--video OUT.mp4" in out
    assert call(cli.main, ["extract", "--help"]) == 0
    assert "--sigma SIGMA" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("raised", "line", "status"),
    [
        (PermissionError(errno.EACCES, "Permission denied", "/o.json"), "error: /o.json: Permission", 2),
        (IsADirectoryError(errno.EISDIR, "Is a directory", "o.json"), "error: o.json: Is a directory\n", 2),
        (ValueError("odd\nvalue"), "error: unexpected ValueError: odd value (a bug: rerun with", 2),
        (MemoryError("Unable to allocate 4 TiB"), "error: out of memory: Unable to allocate 4 TiB; ask", 2),
        (KeyboardInterrupt(), "interrupted\n", 130),
    ],
)
def test_run_cli_turns_every_failure_into_one_line(raised, line, status, capsys, monkeypatch) -> None:
    monkeypatch.delenv(cli.TRACEBACK_VARIABLE, raising=False)

    def fail() -> int:
        raise raised

    assert cli.run_cli(fail) == status
    err = capsys.readouterr().err
    assert err.startswith(line) and err.count("\n") == 1


def test_a_script_in_a_fresh_process_fails_in_one_line(work: Path) -> None:
    """The `python scripts/x.py` path: no traceback, exit 2, the input intact."""
    before = (work / "m.json").read_bytes()
    done = subprocess.run(
        [sys.executable, str(SCRIPTS / "replay_gist.py"), "--magnitudes", "m.json", "--json", "m.json"],
        cwd=work, env=dict(os.environ, PYTHONPATH=str(REPO_ROOT)), capture_output=True, text=True,
        timeout=120,
    )  # fmt: skip
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr == "error: --json m.json is the input m.json: writing it would destroy the input; " \
                          "choose another output\n"  # fmt: skip
    assert (work / "m.json").read_bytes() == before


# --- regenerating committed files: out/ by default, the checkout only on request --------------


def test_regenerated_path_goes_under_out_unless_asked(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    monkeypatch.chdir(tmp_path)
    assert regenerated_path(REFINED_DIR, update_committed=True) == REFINED_DIR
    assert regenerated_path(REFINED_DIR, update_committed=False) == Path("out/data/refined")
    assert (tmp_path / "out/data/refined").is_dir()
    assert regenerated_path(REPO_ROOT / "docs" / "x.png", update_committed=False) == Path("out/docs/x.png")
    assert (tmp_path / "out/docs").is_dir() and not (tmp_path / "out/docs/x.png").exists()
    # a committed folder not made yet (a new demonstration set): its folder, not only its parent
    new_set = regenerated_path(REPO_ROOT / "data" / "demos_new", update_committed=False)
    assert new_set == Path("out/data/demos_new") and (tmp_path / new_set).is_dir()


def test_make_scenes_by_default_leaves_the_committed_scenes_alone(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from gist_sim.paths import SCENES_DIR

    committed = {p.name: p.read_bytes() for p in SCENES_DIR.glob("cap*.xml")}
    stamps = {p.name: p.stat().st_mtime_ns for p in SCENES_DIR.glob("cap*.xml")}
    monkeypatch.chdir(tmp_path)
    assert call(script("make_scenes").main, []) == 0
    written = sorted(p.name for p in (tmp_path / "out/scenes/bottle_caps").iterdir())
    assert written == sorted(committed) and "wrote out/scenes/bottle_caps/cap1.xml" in capsys.readouterr().out
    assert {p.name: p.read_bytes() for p in SCENES_DIR.glob("cap*.xml")} == committed
    assert {p.name: p.stat().st_mtime_ns for p in SCENES_DIR.glob("cap*.xml")} == stamps


def test_a_failed_regenerating_script_leaves_no_empty_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "out" / "mine").mkdir(parents=True)  # the user's own: stays
    assert call(script("evaluate_demos").main, ["--demos", "nodir"], "evaluate_demos.py") == 2
    assert capsys.readouterr().err == "error: nodir: no such folder of demonstrations\n"
    assert call(script("refine_gist").main, ["--budget", "0", "--quiet"], "refine_gist.py") == 2
    assert sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*")) == ["out", "out/mine"]
    (tmp_path / "bad.csv").write_text("time_s\n0\n")
    # the output's folders under out/ were made with a bare mkdir and stayed after the refusal
    assert call(runner("gist-sim"), ["extract", "bad.csv", "-o", "out/a/b/g.json"]) == 2
    assert sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*")) == ["bad.csv", "out", "out/mine"]
