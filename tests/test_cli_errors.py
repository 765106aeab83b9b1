"""Bad input found by fuzzing the commands: each gives one clear line on stderr and exit status 2.

The commands run in this process (`test_cli_safety.call`); every case fails before any
simulation, or after a few rollouts at most.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from test_cli_safety import call, runner, script

import gist_sim
from gist_sim import files
from gist_sim.cli import run_cli
from gist_sim.demo import DEMOS_DIR
from gist_sim.paths import REPO_ROOT
from gist_sim.replay import REFINED_DIR

RECORDING = DEMOS_DIR / "cap3_trial1.csv"
script("bench_extract")  # bench_robust.py imports it from its own folder, as `python scripts/...` does


def fails_with(command: str, argv: list[object], message: str, capsys: pytest.CaptureFixture[str]) -> str:
    """Run `command` (gist-sim or a script's name) with `argv`: status 2 and one line holding `message`."""
    prog = "gist-sim" if command == "gist-sim" else f"{command}.py"
    code = call(runner(command), argv, prog)
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and message in err, err
    return err


SCRIPT_FILES = sorted((REPO_ROOT / "scripts").glob("*.py"))


@pytest.mark.parametrize(
    "argv",
    [["-m", "gist_sim", "--help"], *([str(path), "--help"] for path in SCRIPT_FILES)],
    ids=lambda argv: Path(argv[-2]).name,
)
def test_a_mujoco_gl_that_mujoco_refuses_is_one_line_not_a_traceback_even_for_help(argv: list[str]) -> None:
    """`import mujoco` raised RuntimeError: every command, --help included, ended in a traceback
    (scripts that import mujoco before gist_sim import gist_sim first, which checks the value)."""
    env = dict(os.environ, MUJOCO_GL="bogus")
    done = subprocess.run([sys.executable, *argv], capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 2 and done.stdout == "", done.stderr
    assert done.stderr == (
        "error: MUJOCO_GL='bogus' is not a rendering backend mujoco knows: set it to egl or osmesa "
        "(offscreen) or glfw (a display), or unset it\n"
    )


def test_a_huge_switch_penalty_is_refused_not_a_flood_of_overflow_warnings(capsys) -> None:
    argv = ["extract", RECORDING, "--preset", "robust", "--switch-penalty", "1e300"]
    fails_with("gist-sim", argv, "error: switch_penalty must be <= 1e+07, got 1e+300", capsys)


@pytest.mark.parametrize("name", ["refine_gist", "robustness", "make_demos", "baseline_rl"])
def test_a_seed_beyond_what_cma_es_takes_is_an_argument_error(name: str, capsys) -> None:
    """CMA-ES seeds numpy's legacy generator with seed + 1: 2**32 - 1 was 'unexpected ValueError'."""
    message = f"argument --seed: expected a whole number in [0, 4294967294], got '{2**32 - 1}'"
    fails_with(name, ["--seed", 2**32 - 1], message, capsys)


@pytest.mark.parametrize(("hold", "words"), [("-1", ">= 0 s, got -1.0"), ("nan", "a finite number (s)")])
def test_a_bad_refine_hold_names_the_option(hold: str, words: str, tmp_path: Path, capsys) -> None:
    """It was 'hold_s must be ...', a field the command line does not have."""
    fails_with(
        "refine_gist",
        ["--cap", "4", "--hold", hold, "--out-dir", tmp_path],
        f"error: --hold must be {words}",
        capsys,
    )


def test_a_sweep_refine_seed_beyond_what_cma_es_takes_is_refused(tmp_path: Path) -> None:
    from gist_sim.errors import GistSimError
    from gist_sim.sweep import load_config

    config = tmp_path / "s.toml"
    config.write_text('mode = "refine"\n[refine]\nseed = 4294967295\n')
    with pytest.raises(GistSimError, match=r"refine.seed must be a whole number in \[0, 4294967294\]"):
        load_config(config)


@pytest.mark.parametrize(
    "options",
    [
        ["--hand-xml", "hand.xml"],
        ["--cap-diameter", "40"],
        ["--json", "r.json", "--plot", "r.png"],
        ["--robust", "0"],
        ["--hold", "1"],
        ["--no-controls"],
        ["--objective", "robust"],  # the law's search is nominal: it ran that without a word
    ],
)
def test_refine_law_refuses_the_options_it_would_ignore(tmp_path: Path, options: list[str], capsys) -> None:
    """These ran the 40 s law search (the hand, size or outputs unused) and wrote only the law file."""
    argv = ["--law", "--quiet", "--out-dir", tmp_path, *options]
    given = ", ".join(option for option in options if option.startswith("--"))
    fails_with("refine_gist", argv, f"writes only the law files: leave out {given}\n", capsys)
    assert list(tmp_path.iterdir()) == []


def test_refine_law_with_a_budget_below_one_candidate_says_so(tmp_path: Path, capsys) -> None:
    """It was 'unexpected ValueError: min() arg is an empty sequence'."""
    argv = ["--law", "--budget", "1", "--quiet", "--out-dir", tmp_path]
    message = "a size-law candidate runs first on 4 sizes: a budget of 1 rollouts runs none"
    fails_with("refine_gist", argv, message, capsys)
    assert list(tmp_path.iterdir()) == []


def test_an_image_larger_than_the_renderer_takes_names_the_size(tmp_path: Path, capsys) -> None:
    """It blamed the GL library: 'start again with the other MUJOCO_GL', which fails the same way."""
    argv = ["render", "--width", "40000", "--height", "8", "-o", tmp_path / "r.png"]
    err = fails_with("gist-sim", argv, "OpenGL context cannot make a 40000x8 image", capsys)
    assert "choose a smaller size" in err and "MUJOCO_GL" not in err
    assert list(tmp_path.iterdir()) == []


def test_extract_will_not_write_a_gist_over_the_recordings_truth_file(tmp_path: Path, capsys) -> None:
    """`extract rec.csv -o rec.truth.json` replaced the demonstration's annotation with a gist."""
    recording, truth = tmp_path / RECORDING.name, tmp_path / "cap3_trial1.truth.json"
    recording.write_bytes(RECORDING.read_bytes())
    truth.write_bytes((DEMOS_DIR / truth.name).read_bytes())
    message = f"{truth} is the input {truth}: writing it would destroy the input; choose another output"
    fails_with("gist-sim", ["extract", recording, "-o", truth], message, capsys)
    assert truth.read_bytes() == (DEMOS_DIR / truth.name).read_bytes()


def test_frames_outside_an_unannotated_recording_is_the_only_line(tmp_path: Path, capsys) -> None:
    """The recording's data warning (repeated frames) came first, so the error was a second line."""
    recording = tmp_path / "rec.csv"
    recording.write_bytes(RECORDING.read_bytes())
    message = "--frames 600:700 is outside the recording's 673 frames: choose 0 <= START < END <= 673"
    fails_with("replay_gist", ["--quiet", "--demo", recording, "--frames", "600:700"], message, capsys)


def test_an_empty_folder_of_demonstrations_points_to_writing_one_there(tmp_path: Path, capsys) -> None:
    """It advised `make_demos.py --update-committed`, which rewrites the committed sets, not this folder."""
    message = f"{tmp_path}: no demonstrations (a .csv with its .truth.json); write a set there with"
    err = fails_with("gist-sim", ["evaluate", tmp_path, "--quiet"], message, capsys)
    assert "make_demos.py --out DIR" in err and "--update-committed" not in err


def test_render_refuses_a_cap_outside_the_table_even_with_a_diameter(tmp_path: Path, capsys) -> None:
    """`--cap 7 --cap-diameter 40` rendered, the 7 silently unused."""
    argv = ["render", "--cap", "7", "--cap-diameter", "40", "-o", tmp_path / "r.png"]
    fails_with("gist-sim", argv, "argument --cap: invalid choice: 7 (choose from 1, 2, 3, 4)", capsys)
    assert list(tmp_path.iterdir()) == []


def test_gist_sim_has_a_version_and_a_commands_stray_argument_points_at_its_own_help(capsys) -> None:
    """`gist-sim extract a b` said 'see gist-sim --help'."""
    fails_with("gist-sim", ["extract", "a", "b"], "gist-sim extract: error: unrecognized arguments: b "
               "(see gist-sim extract --help)", capsys)  # fmt: skip
    with pytest.raises(SystemExit) as done:
        runner("gist-sim")(["--version"])
    assert done.value.code == 0 and capsys.readouterr().out == f"gist-sim {gist_sim.__version__}\n"


def test_a_demo_of_no_known_format_names_no_option_the_replay_lacks(tmp_path: Path, capsys) -> None:
    """It said 'pass --format', which replay_gist.py does not take."""
    (tmp_path / "junk.csv").write_text("a,b\n1,2\n")
    argv = ["--demo", str(tmp_path / "junk.csv"), "--frames", "0:1", "--quiet"]
    err = fails_with("replay_gist", argv, "junk.csv: cannot tell its glove format from the content", capsys)
    assert "--format" not in err


def test_more_frames_than_memory_holds_is_out_of_memory_not_a_bug(capsys) -> None:
    """(robustness.py --samples 99999999999 was the case until the scene counts got a ceiling.)"""
    argv = ["--frames", "99999999999", "--repeats", "1"]
    assert run_cli(lambda: script("bench_extract").main(argv)) == 2  # the bench scripts run run_cli(main)
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error: out of memory: Unable to allocate" in err and "a bug" not in err


@pytest.mark.parametrize(
    ("window", "message"),
    [("nan", "--window must be a finite number (deg), got nan"), ("-1", "--window must be > 0 deg, got -1")],
)
def test_robustness_refuses_a_window_that_counts_nothing(window: str, message: str, capsys) -> None:
    """Both ran the 32 perturbed scenes and reported 0/32 within 90 +- nan deg."""
    fails_with("robustness", ["--cap", "3", "--window", window, "--quiet"], message, capsys)


def test_robustness_refuses_a_target_rate_no_seed_can_reach(capsys) -> None:
    fails_with("robustness", ["--cap", "3", "--seed", "0", "5", "--target", "150", "--quiet"],
               "error: --target must be <= 100 %, got 150.0", capsys)  # fmt: skip


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--cap", "all"], "--cap takes one table cap: a gain study compares gains on one policy"),
        (["--gains", "0"], "--gains must be > 0, got 0.0"),
        (["--gains", "nan"], "--gains must be a finite number, got nan"),
        (["--copies", "4", "--seeds", "1"], "argument --seeds: not allowed with argument --copies"),
        (["--design", "sobol", "--copies", "3"], "--design sobol needs --copies to be a power of two, got 3"),
        (["--design", "sobol", "--seeds", "1"], "--design sobol draws its --copies scenes from one"),
        (["--squeeze", "30"], "--squeeze must be <= 25 mm, got 30.0"),
    ],
)
def test_a_gain_study_refuses_what_it_cannot_run(argv: list[str], message: str, capsys) -> None:
    fails_with("gain_study", [*argv, "--quiet"], message, capsys)


#: (script, argv, the argparse line): each was a traceback-like 'unexpected ...Error (a bug ...)',
#: a silent nonsense figure (bench_hand --steps -1, bench_rollout --batch 0) or an error after the work.
COUNT_ARGUMENTS = [
    ("bench_extract", ["--frames", "1"], "argument --frames: expected a whole number >= 2, got '1'"),
    ("bench_extract", ["--repeats", "0"], "argument --repeats: expected a whole number >= 1, got '0'"),
    ("bench_robust", ["--frames", "0"], "argument --frames: expected a whole number >= 2, got '0'"),
    ("bench_robust", ["--repeats", "0"], "argument --repeats: expected a whole number >= 1, got '0'"),
    ("bench_hand", ["--steps", "-1"], "argument --steps: expected a whole number >= 1, got '-1'"),
    ("bench_step", ["--steps", "0"], "argument --steps: expected a whole number >= 1, got '0'"),
    ("bench_rollout", ["--batch", "0"], "argument --batch: expected a whole number >= 1, got '0'"),
    ("bench_rollout", ["--repeat", "0"], "argument --repeat: expected a whole number >= 1, got '0'"),
    ("bench_transfer", ["--samples", "0"], "argument --samples: expected a whole number >= 1, got '0'"),
    ("refine_gist", ["--budget", "100001"],
     "argument --budget: expected a whole number in [1, 100000], got '100001'"),
    ("robustness", ["--samples", "0"], "argument --samples: expected a whole number >= 1, got '0'"),
    ("bench_law", ["--seeds", "-1"], "argument --seeds: expected a whole number >= 0, got '-1'"),
    ("baseline_rl", ["--ppo-steps", "x"], "argument --ppo-steps: expected a whole number >= 1, got 'x'"),
    # counts without a ceiling ran on for good: 10^8 scenes, 10^12 steps
    *[(name, [option, value], f"argument {option}: expected a whole number in [1, {most}], got '{value}'")
      for name, option, value, most in [
          ("robustness", "--samples", "100000000", 4096), ("gain_study", "--copies", "8192", 4096),
          ("baseline_rl", "--samples", "5000", 4096), ("bench_hand", "--steps", "10000001", 10_000_000)]],
]


@pytest.mark.parametrize(
    ("name", "argv", "message"), COUNT_ARGUMENTS, ids=[f"{n} {' '.join(a)}" for n, a, _ in COUNT_ARGUMENTS]
)
def test_bench_counts_are_checked_when_parsed(name: str, argv: list[str], message: str, capsys) -> None:
    fails_with(name, argv, f"{name}.py: error: {message} (see {name}.py --help)", capsys)


@pytest.mark.parametrize(
    ("name", "argv", "message"),
    [
        ("refine_gist", ["--robust", "-1"], "error: --robust must be a whole number in [0, 4096], got -1"),
        ("refine_gist", ["--polish", "3"], "--polish must be 0 or a power of two (a Sobol design), got 3"),
        ("make_demos", ["--flicker", "-1"], "error: --flicker must be >= 0 1/s, got -1.0"),
        ("make_demos", ["--flicker", "1e9"], "error: --flicker must be <= 60 1/s, got 1000000000.0"),
        ("plot_real_gist", ["--sigma", "0"], "error: --sigma must be > 0, got 0.0"),
        ("plot_real_gist", ["--sigma", "500"], "error: --sigma must be <= 100, got 500.0"),
        ("plot_real_gist", ["--sigma", "1e-9"], "error: --sigma must be >= 0.001 frames, got 1e-09"),
        # these printed a progress bar or a table header first
        ("refine_gist", ["--robust", "0"], "--robust 0 leaves the robust objective no perturbed copies"),
        ("hold_study", ["--cap-diameter", "20"], "error: cap diameter 20 mm is outside 25-80 mm"),
        ("sweep", ["x.toml", "--backend", "warp", "--worlds", "0"], "error: --worlds must be >= 1, got 0"),
    ],
)
def test_a_bad_value_is_named_by_its_option(name: str, argv: list[str], message: str, capsys) -> None:
    """They read 'the number of perturbed copies ...', 'the polish copies ...', 'flicker_per_s ...' and
    'sigma must be > 0' (after loading the recording): a user could not tell which option."""
    fails_with(name, [*argv, "--quiet"] if name == "refine_gist" else argv, message, capsys)


@pytest.mark.parametrize(
    ("name", "text", "message"),
    [
        ("robust.json", "{}", "robust.json: not a Python module; give a copy of"),  # 'unexpected ValueError'
        ("syntax.py", "def (", "syntax.py: cannot import it (SyntaxError: invalid syntax"),  # 'unexpected'
        ("raises.py", "raise RuntimeError('boom')", "raises.py: cannot import it (RuntimeError: boom)"),
        ("other.py", "x = 1", "other.py has no robust_extract"),  # 'unexpected AttributeError'
    ],
)
def test_bench_robust_baseline_that_is_no_working_copy_is_one_line(
    name: str, text: str, message: str, tmp_path: Path, capsys
) -> None:
    """The bench scripts run `run_cli(main)`; each of these was 'unexpected ... (a bug: ...)'."""
    (tmp_path / name).write_text(text)
    argv = ["--frames", "100", "--repeats", "1", "--baseline", str(tmp_path / name)]
    assert run_cli(lambda: script("bench_robust").main(argv)) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err


GATE = Path(__file__).parent / "data" / "sweep_gate.toml"
BASELINE = GATE.with_name("sweep_gate_baseline.parquet")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--threads", "100000"], "--threads must be 1 to 1024, got 100000"),  # it hung, deaf to SIGTERM
        (["--compare", BASELINE, "--tolerance", "nan"], "--tolerance must be a finite number of degrees"),
        (["--tolerance", "2"], "--tolerance goes with --compare: add --compare, or leave --tolerance out"),
        (["--figures", "f"], "--figures goes with --report: add --report, or leave --figures out"),
    ],
)
def test_sweep_options_are_checked_before_the_sweep(argv: list[object], message: str, capsys) -> None:
    """A nan tolerance passed every cell of the gate; --figures without --report was ignored."""
    fails_with("sweep", [GATE, *argv], message, capsys)


def test_sweep_report_of_a_folder_says_folder(tmp_path: Path, capsys) -> None:
    """pyarrow read the folder as a dataset: 'a Parquet file, but not gist-sim sweep results'."""
    pytest.importorskip("pyarrow", reason="the [sweep] extra (pyarrow) is not installed")
    fails_with("sweep", ["--report", tmp_path], f"{tmp_path}: is a folder; give a regular results", capsys)


def test_sweep_report_keeps_its_figures_out_of_the_checkout(tmp_path: Path, monkeypatch, capsys) -> None:
    """Beside a committed results file they landed in tests/data/ and dirtied the checkout; a
    folder given as --figures got files named after it beside it, not in it."""
    pytest.importorskip("pyarrow", reason="the [sweep] extra (pyarrow) is not installed")
    committed = tmp_path / "tests"  # a stand-in checkout: a regression writes there, not into the real one
    committed.mkdir()
    results = committed / "sweep_gate_baseline.parquet"
    results.write_bytes((REPO_ROOT / "tests" / "data" / results.name).read_bytes())
    monkeypatch.setattr(files, "REPO_ROOT", tmp_path)
    monkeypatch.setattr(files, "COMMITTED", (committed,))
    message = "sweep_gate_baseline_rotation.png is in the project's committed tests"
    fails_with("sweep", ["--report", results], message, capsys)
    assert list(committed.iterdir()) == [results] and capsys.readouterr().out == ""
    figures = tmp_path / "out" / "figures"  # the stand-in checkout's out/, where outputs may go
    figures.mkdir(parents=True)
    assert script("sweep").main(["--report", str(results), "--figures", str(figures)]) == 0
    assert sorted(p.name for p in figures.iterdir()) == [
        f"sweep_gate_baseline_{name}.png" for name in ("heatmap", "rates", "rotation")
    ]
    assert script("sweep").main(["--report", str(results), "--figures", str(figures / "f.png")]) == 0
    written = sorted(p.name for p in figures.glob("f*"))  # not f.png_rotation.png
    assert written == [f"f_{n}.png" for n in ("heatmap", "rates", "rotation")]
    assert script("sweep").main(["--report", str(results), "--figures", str(figures / "g.parquet")]) == 0
    written = sorted(p.name for p in figures.glob("g*"))  # not g.parquet_rotation.png
    assert written == [f"g_{n}.png" for n in ("heatmap", "rates", "rotation")]


def test_sweep_ray_address_of_the_wrong_form_is_one_line(tmp_path: Path, capsys) -> None:
    """It was 'unexpected ValueError: Invalid address format', after a 'stopped: the finished rows' line."""
    pytest.importorskip("ray", reason="the [sweep] extra (ray) is not installed")
    argv = [GATE, "--backend", "ray", "--address", "bogus", "--out", tmp_path / "r.parquet", "--no-progress"]
    fails_with("sweep", argv, "error: --address bogus: Invalid address format: bogus; give the HOST", capsys)


def test_evaluate_demos_checks_the_variants_folder_before_the_work(tmp_path: Path, capsys) -> None:
    """A missing --variants failed after the first set's evaluation, which it had already written."""
    argv = ["--demos", DEMOS_DIR, "--variants", tmp_path / "nodir", "--out", tmp_path,
            "--json", tmp_path / "e.json", "--markdown", tmp_path / "e.md"]  # fmt: skip
    fails_with("evaluate_demos", argv, f"{tmp_path / 'nodir'}: no such folder of demonstrations", capsys)
    assert list(tmp_path.iterdir()) == []


def test_evaluate_of_a_file_says_it_is_not_a_folder(capsys) -> None:
    fails_with("gist-sim", ["evaluate", RECORDING], f"{RECORDING}: is a file, not a folder of", capsys)


def test_an_output_named_only_by_its_suffix_asks_for_a_name(tmp_path: Path, capsys) -> None:
    """`-o .png` said '.png: the output must end in .png'."""
    argv = ["plot", tmp_path / "g.json", "-o", tmp_path / ".png"]  # the output is checked first
    fails_with("gist-sim", argv, f"{tmp_path / '.png'}: give the output a name before .png", capsys)


@pytest.mark.parametrize(
    ("option", "message"),
    [("--hand-xml", "hand model {} is a folder: pass an existing MJCF file"),
     ("--demo", "demonstration {} is a folder: pass an existing recording")],
)  # fmt: skip
def test_a_folder_given_for_a_file_says_folder(tmp_path: Path, option: str, message: str, capsys) -> None:
    """Both said '... not found' of a folder that exists."""
    fails_with("replay_gist", [option, tmp_path, "--quiet"], message.format(tmp_path), capsys)


@pytest.mark.parametrize(
    ("hand", "what"),
    [("/dev/zero", "is not a regular file"), ("{demo}", "is not an MJCF .xml file"),
     ("{tmp}/RH.XML", "is not an MJCF .xml file")],
)  # fmt: skip
def test_a_hand_model_that_is_no_mjcf_file_says_so(hand: str, what: str, tmp_path: Path, capsys) -> None:
    """A device read as 'not found', a recording (or an .XML: MuJoCo's reader goes by the suffix,
    case and all) as MuJoCo's 'could not find decoder for resource'."""
    (tmp_path / "RH.XML").write_bytes((REPO_ROOT / "assets" / "shadow_hand" / "right_hand.xml").read_bytes())
    path = hand.format(demo=RECORDING, tmp=tmp_path)
    message = f"hand model {path} {what}: pass an existing MJCF file to --hand-xml"
    fails_with("replay_gist", ["--hand-xml", path, "--quiet"], message, capsys)


@pytest.mark.parametrize(
    ("argv", "message"),
    [(["--no-controls"], "--no-controls goes with --refine: add --refine, or leave --no-controls out"),
     (["--slowmo", "0"], "--slowmo goes with --video: add --video, or leave --slowmo out")],
)  # fmt: skip
def test_replay_options_that_need_another_are_refused_alone(argv: list[str], message: str, capsys) -> None:
    """Both were silently unused (the replay ran, its report the same)."""
    fails_with("replay_gist", [*argv, "--quiet"], f"replay_gist.py: error: {message}", capsys)


@pytest.mark.parametrize("name", ["robustness", "transfer_table", "gain_study"])
def test_a_refined_dir_that_is_no_folder_says_so(tmp_path: Path, name: str, capsys) -> None:
    """It said '<dir>/cap1.json is missing: run scripts/refine_gist.py --cap 1 first' of a mistyped folder."""
    message = f"--refined-dir {tmp_path / 'nodir'} is not a folder: give the folder of capN.json"
    fails_with(name, ["--refined-dir", tmp_path / "nodir"], message, capsys)


def test_a_rate_that_contradicts_the_timestamps_is_refused(capsys) -> None:
    """It printed '673 frames at 50 Hz (6.7 s, ...)': the rate from --rate, the duration from the file."""
    message = "its timestamps give 100 Hz, not the 50 Hz of --rate; --rate is for files without time"
    fails_with("gist-sim", ["extract", RECORDING, "--rate", "50"], message, capsys)


def test_bench_law_checks_the_diameters_before_its_first_stage(capsys) -> None:
    """An untabled size outside 25-80 mm failed only after the 8 s of new demonstrations."""
    assert run_cli(lambda: script("bench_law").main(["--seeds", "1", "--diameters", "80.1"])) == 2
    err = capsys.readouterr().err
    assert err == "error: cap diameter 80.1 mm is outside 25-80 mm: choose a size in that range\n"


@pytest.mark.parametrize(
    ("name", "argv", "option"),
    [
        ("make_demos", ["--out", "OUT"], "--out"),
        ("make_scenes", ["--out-dir", "OUT"], "--out-dir"),
        ("plot_real_gist", ["-o", "OUT/g.png"], "--output"),
        ("evaluate_demos", ["--markdown", "OUT/t.md"], "--markdown"),
    ],
)
def test_update_committed_beside_an_explicit_output_is_refused(
    name: str, argv: list[str], option: str, tmp_path: Path, capsys
) -> None:
    """The explicit output used to win silently over --update-committed: now neither is guessed."""
    argv = [a.replace("OUT", str(tmp_path)) for a in argv]
    fails_with(
        name,
        [*argv, "--update-committed"],
        f"--update-committed rewrites the committed files: leave out {option}",
        capsys,
    )
    assert list(tmp_path.iterdir()) == []


def test_a_reader_that_closes_the_pipe_ends_the_command_quietly() -> None:
    """`gist-sim extract FILE | head -0`: no 'error: Broken pipe' line, the shell's SIGPIPE status."""
    command = [sys.executable, "-m", "gist_sim", "extract", str(RECORDING)]
    child = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    child.stdout.close()  # the reader is gone before the command prints its table
    err = child.stderr.read()
    assert child.wait(timeout=120) == 128 + signal.SIGPIPE, (
        err
    )  # the shell's status, not the module's constant
    assert "error" not in err and "Exception" not in err, err


def test_a_scene_given_as_the_hand_names_the_clash(tmp_path: Path, capsys) -> None:
    """It was 'unexpected ValueError: Error: repeated name 'grid' in texture (a bug: ...)'."""
    from gist_sim.paths import SCENES_DIR

    argv = ["render", "--hand-xml", SCENES_DIR / "cap3.xml", "-o", tmp_path / "r.png"]
    err = fails_with(
        "gist-sim", argv, "names body 'bottle' as the scene does: give the hand's own MJCF", capsys
    )
    assert "a bug" not in err
    assert list(tmp_path.iterdir()) == []


def test_an_option_given_twice_that_keeps_one_value_is_refused(tmp_path: Path, capsys) -> None:
    """argparse keeps the last: `robustness.py --seed 1 --seed 2` ran seed 2 alone, `plot -o a.png
    --output b.png` wrote b.png. Options that collect (--law, --title) may repeat."""
    message = "robustness.py: error: --seed is given twice: give it once with all its values"
    fails_with("robustness", ["--seed", "1", "--seed", "2", "--cap", "3"], message, capsys)
    argv = ["plot", "a.json", "-o", tmp_path / "a.png", f"--output={tmp_path / 'b.png'}"]
    fails_with("gist-sim", argv, "plot: error: --output is given twice (as -o): give it once", capsys)
    argv = ["plot", tmp_path / "nope.json", tmp_path / "b.json", "--title", "a", "--title", "b"]
    argv += ["-o", tmp_path / "x.png"]
    fails_with("gist-sim", argv, "nope.json", capsys)  # --title collects: the missing file is what fails
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("name", "argv", "message"),
    [("gist-sim", ["extract", RECORDING, "-o", ""],  # the subcommand's help, not gist-sim's
      "gist-sim extract: error: an empty argument after -o: give a value (see gist-sim extract --help)"),
     ("refine_gist", ["--out-dir", "", "--quiet"], "an empty argument after --out-dir: give a value"),
     ("refine_gist", ["--out-dir=", "--quiet"], "an empty argument in --out-dir=: give a value")],
)  # fmt: skip
def test_an_empty_argument_is_refused(name: str, argv: list[str], message: str, capsys) -> None:
    """`Path("")` is the current folder: `--out-dir ""` refined and wrote cap3.json into it."""
    fails_with(name, argv, message, capsys)


def test_an_output_under_a_file_says_file(tmp_path: Path, capsys) -> None:
    """It said 'folder <file> does not exist' of a file that exists."""
    (tmp_path / "f.csv").write_text("x\n")
    argv = ["extract", RECORDING, "-o", tmp_path / "f.csv" / "g.json"]
    fails_with(
        "gist-sim", argv, f"{tmp_path / 'f.csv'} is a file, not a folder; choose another output", capsys
    )


def test_a_file_without_rate_or_time_says_which_rate_it_is_read_at(tmp_path: Path) -> None:
    import numpy as np

    from gist_sim import glove

    path = tmp_path / "r.npz"
    np.savez(path, values=100.0 + np.arange(5.0)[:, None] + np.arange(22.0))  # no repeats, none at a limit
    with pytest.warns(
        glove.GloveDataWarning, match=r"no frame rate or timestamps in the file; read at 100 Hz"
    ):
        assert glove.load(path).rate_hz == 100.0


def test_the_same_gist_twice_in_a_consensus_is_refused(tmp_path: Path, capsys) -> None:
    """It combined them, counting that trial's vote twice."""
    gist = tmp_path / "a.json"
    assert call(runner("gist-sim"), ["extract", RECORDING, "-o", gist], "gist-sim") == 0
    capsys.readouterr()  # the recording's warning
    twin = tmp_path / "twin.json"
    twin.hardlink_to(gist)
    argv = ["consensus", gist, twin, "-o", tmp_path / "c.json"]
    fails_with("gist-sim", argv, f"{twin} is {gist} again: give each trial's gist once", capsys)
    assert not (tmp_path / "c.json").exists()


def test_an_output_folder_that_is_the_checkout_itself_is_refused(tmp_path: Path, monkeypatch, capsys) -> None:
    """make_scenes.py wrote cap1.xml-cap4.xml into the checkout's root as untracked files. The
    checkout is a stand-in here, so that a regression writes there and not into the real one."""
    monkeypatch.setattr(files, "REPO_ROOT", tmp_path)
    message = f"--out-dir {tmp_path} is the checkout itself: write into out/ (git-ignored) or elsewhere"
    fails_with("make_scenes", ["--out-dir", tmp_path], message, capsys)
    assert list(tmp_path.iterdir()) == []


def test_another_caps_record_in_the_place_of_cap_3s_is_refused(tmp_path: Path, capsys) -> None:
    """It ran cap 1's travels on cap 3's scene and reported the rotation (-16.6 deg); a record
    refined at another diameter ran on the table cap's."""
    (tmp_path / "cap3.json").write_bytes((REFINED_DIR / "cap1.json").read_bytes())
    message = f"{tmp_path / 'cap3.json'} is cap 1's record, not cap 3's: give cap 3's"
    fails_with("robustness", ["--cap", "3", "--refined-dir", tmp_path, "--quiet"], message, capsys)
    record = json.loads((REFINED_DIR / "cap3.json").read_text())
    (tmp_path / "cap3.json").write_text(json.dumps({**record, "cap_diameter_mm": 40.0}))
    message = f"{tmp_path / 'cap3.json'} was refined at 40.0 mm for assets/shadow_hand/right_hand.xml, not"
    fails_with("robustness", ["--cap", "3", "--refined-dir", tmp_path, "--quiet"], message, capsys)


def test_a_record_that_is_a_folder_says_folder(tmp_path: Path, capsys) -> None:
    (tmp_path / "cap3.json").mkdir()
    message = (
        f"{tmp_path / 'cap3.json'} is a folder, not a record: run scripts/refine_gist.py --cap 3 "
        f"--out-dir {tmp_path} first"  # it named a command that writes into out/data/refined
    )
    fails_with("robustness", ["--cap", "3", "--refined-dir", tmp_path, "--quiet"], message, capsys)


def test_a_demo_that_is_no_recording_says_so_before_asking_for_frames(tmp_path: Path, capsys) -> None:
    """It asked for --frames (no .truth.json beside it) of an empty or unreadable file."""
    (tmp_path / "empty.csv").write_text("")
    argv = ["--demo", tmp_path / "empty.csv", "--quiet"]
    fails_with(
        "replay_gist", argv, f"{tmp_path / 'empty.csv'}: the file is empty; record at least 2 frames", capsys
    )


def test_plot_real_gist_names_a_shared_variable_that_is_no_folder(tmp_path: Path, monkeypatch, capsys):
    """It said '../shared is absent' when GIST_SIM_SHARED pointed nowhere."""
    monkeypatch.setenv("GIST_SIM_SHARED", str(tmp_path / "nowhere"))
    message = f"error: GIST_SIM_SHARED={tmp_path / 'nowhere'} is no folder; this script draws a recording"
    fails_with("plot_real_gist", ["-o", tmp_path / "g.png"], message, capsys)
