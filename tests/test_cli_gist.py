"""`gist-sim extract | consensus | plot`: outputs, summaries, one-line warnings and errors,
exit codes, and no output file on failure."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gist_sim import gist, glove
from gist_sim.cli import main
from gist_sim.glove import CYBERGLOVE_CHANNELS, FINGERS, GloveRecording


def demo_csv(path: Path, seed: int = 0, n: int = 300) -> Path:
    """Raw counts: every finger closes, holds still, then opens (with a different timing)."""
    rng = np.random.default_rng(seed)
    values = np.full((n, 22), 100.0)
    close, open_ = n // 3 + int(rng.integers(-10, 10)), 2 * n // 3 + int(rng.integers(-10, 10))
    ramp_up = np.clip(np.arange(n) - 20, 0, close - 20)
    ramp_down = np.clip(np.arange(n) - open_, 0, None)
    values += (ramp_up - ramp_down)[:, None] * np.linspace(0.5, 1.0, 22)[None, :]
    values = np.clip(np.round(values), 1, 254)
    return glove.save_csv(GloveRecording(values, 100.0, CYBERGLOVE_CHANNELS, "raw"), path)


def run(capsys: pytest.CaptureFixture[str], *argv: object) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_extract_writes_the_gist_and_prints_the_summary(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    output = tmp_path / "gist.json"
    code, out, err = run(capsys, "extract", demo_csv(tmp_path / "demo.csv"), "-o", output)
    assert code == 0 and err == ""
    saved = gist.ActionGist.load(output)
    assert saved.n_frames == 300 and saved.rate_hz == pytest.approx(100.0)
    lines = out.splitlines()
    assert "cyberglove-csv, 300 frames at 100 Hz (3.0 s, raw), sigma 5" in lines[0]
    rows = {line.split()[0]: line.split()[1:] for line in lines[2:7]}
    assert list(rows) == list(FINGERS)
    for finger in FINGERS:
        motions = [str(s.motion) for s in saved.fingers[finger].segments]
        assert rows[finger] == [str(len(motions)), *motions]
        assert motions[0] == "9" and "9" in motions[1:]  # rests, moves, holds
    assert lines[-1] == f"wrote {output}"


def test_extract_parameters_reach_the_gist(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    output = tmp_path / "g.json"
    argv = ["extract", demo_csv(tmp_path / "d.csv"), "--sigma", "10", "--deadband", "0.5"]
    code, _, _ = run(capsys, *argv, "--window", "30", "-o", output)
    assert code == 0
    params = json.loads(output.read_text())["params"]
    assert params["sigma"] == 10 and params["deadband"] == 0.5 and params["window"] == 30


def test_extract_with_a_map_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A map that feeds the first finger's channels to every finger gives five equal rows."""
    first = [[6, 1], [5, 1], [10, 1], [4, 1]]
    mapping = tmp_path / "map.json"
    mapping.write_text(json.dumps(dict.fromkeys(FINGERS, first)))
    csv = demo_csv(tmp_path / "d.csv")
    code, _, _ = run(capsys, "extract", csv, "-o", tmp_path / "default.json")
    code_map, _, _ = run(capsys, "extract", csv, "--map", mapping, "-o", tmp_path / "m.json")
    assert code == code_map == 0
    default = gist.ActionGist.load(tmp_path / "default.json")
    remapped = gist.ActionGist.load(tmp_path / "m.json")
    for finger in FINGERS:
        assert remapped.fingers[finger] == default.fingers["first"]


def test_warnings_are_one_line_each(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    values = np.tile(np.arange(40, dtype=float)[:, None] + 50, (1, 22))
    values[:5, 4] = 255  # index_mcp saturated
    values[10] = values[9]  # one over-polled repeat
    csv = glove.save_csv(GloveRecording(values, 100.0, CYBERGLOVE_CHANNELS, "raw"), tmp_path / "w.csv")
    code, _, err = run(capsys, "extract", csv, "-o", tmp_path / "g.json")
    assert code == 0
    assert err.splitlines() == [
        f"warning: {csv}: 1 of 40 frames repeat the previous frame exactly in runs under 0.1 s "
        "(the glove was polled faster than it updates); kept, so frame numbers match the file",
        f"warning: {csv}: 5 samples of mapped channels sit at the sensor limit 0 or 255 "
        "(saturated frames per channel: index_mcp 5)",
    ]


@pytest.mark.parametrize(
    ("content", "extra", "message"),
    [
        ("time_s,thumb_rotation\n", [], "the header has 1 channel columns"),
        (None, ["--sigma", "0"], "sigma must be > 0, got 0.0; see gist-sim extract --help"),
        (None, ["--format", "dbks"], "line 1: 1 column, expected 30"),
        (None, ["--units", "raw", "--map", "absent.json"], "absent.json: no such channel-map"),
    ],
)
def test_extract_failures_are_one_line_and_write_nothing(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    content: str | None,
    extra: list[str],
    message: str,
) -> None:
    source = tmp_path / "bad.csv"
    if content is None:
        demo_csv(source)
    else:
        source.write_text(content + "1,2\n")
    output = tmp_path / "gist.json"
    code, _, err = run(capsys, "extract", source, *extra, "-o", output)
    assert code == 2
    assert len(err.splitlines()) == 1 and err.startswith("error: ") and message in err
    assert not output.exists() and not list(tmp_path.glob(".gist*"))


def test_outputs_are_checked_before_work(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    csv = demo_csv(tmp_path / "d.csv")
    code, _, err = run(capsys, "extract", csv, "-o", tmp_path / "gist.txt")
    assert code == 2 and err == f"error: {tmp_path / 'gist.txt'}: the output must end in .json\n"
    code, _, err = run(capsys, "extract", csv, "-o", tmp_path / "nowhere" / "g.json")
    assert code == 2 and "does not exist" in err


def test_extract_without_output_only_prints(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "extract", demo_csv(tmp_path / "d.csv"))
    assert code == 0 and "wrote" not in out and len(out.splitlines()) == 7
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.csv"]


def three_gists(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> list[Path]:
    paths = []
    for seed in range(3):
        path = tmp_path / f"trial{seed}.json"
        assert run(capsys, "extract", demo_csv(tmp_path / f"t{seed}.csv", seed), "-o", path)[0] == 0
        paths.append(path)
    return paths


def test_consensus_of_trials(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    trials = three_gists(tmp_path, capsys)
    output = tmp_path / "consensus.json"
    code, out, err = run(capsys, "consensus", *trials, "-o", output)
    assert code == 0, err
    popular = gist.ActionGist.load(output)
    assert popular.consensus is not None and len(popular.consensus.trials) == 3
    assert out.splitlines()[0] == "consensus of 3 gists"
    robust = [tmp_path / f"robust{k}.json" for k in range(3)]
    for k, path in enumerate(robust):
        assert run(capsys, "extract", tmp_path / f"t{k}.csv", "--preset", "robust", "-o", path)[0] == 0
    code, said, err = run(capsys, "consensus", *robust, "-o", tmp_path / "robust.json")
    assert code == 0, err
    assert said.splitlines()[0] == "consensus of 3 gists (medoid-lcs-majority, idle abstains)"
    written = gist.ActionGist.load(tmp_path / "robust.json")
    assert written.preset == "robust" and written.consensus is not None
    assert written.consensus.method == "medoid-lcs-majority, idle abstains"
    lines = out.splitlines()
    rows = {line.split()[0]: line.split()[2:] for line in lines[2:7]}
    agreement = {line.split()[0]: line.split()[1:] for line in lines[8:13]}
    assert lines[7].endswith("(t0.csv, t1.csv, t2.csv)")  # trials by their recordings
    for finger in FINGERS:
        assert rows[finger] == [str(m) for m in popular.fingers[finger].motions]
        info = popular.consensus.fingers[finger]
        assert agreement[finger] == [f"{info.agreement:.0%}", *map(str, info.distances)]
    # a consensus among its own trials counted them twice
    code, out, err = run(capsys, "consensus", output, trials[0], "-o", tmp_path / "again.json")
    assert code == 2 and f"{output} is itself a consensus of 3 trials: give the trials' own gists" in err
    assert not (tmp_path / "again.json").exists()


def test_consensus_and_plot_reject_a_bad_gist_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text('{"schema": "something else"}')
    for command, output in (("consensus", "c.json"), ("plot", "p.png")):
        code, _, err = run(capsys, command, bad, "-o", tmp_path / output)
        assert code == 2 and len(err.splitlines()) == 1
        assert err.startswith(f"error: {bad}: not a valid gist document")
        assert not (tmp_path / output).exists()
    bad.write_text("{}")  # it said "'schema' is None"
    code, _, err = run(capsys, "plot", bad, "-o", tmp_path / "p.png")
    assert code == 2 and "not a valid gist document: missing key 'schema' ('gist-sim/action-gist')" in err


def test_plot_writes_a_png(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    trials = three_gists(tmp_path, capsys)
    output = tmp_path / "gists.png"
    code, out, err = run(capsys, "plot", *trials, "-o", output)
    assert code == 0, err
    assert output.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out == f"wrote {output}\n"
    code, _, err = run(capsys, "plot", *trials, "--title", "only one", "-o", tmp_path / "t.png")
    assert code == 2 and "1 --title for 3 gists" in err and not (tmp_path / "t.png").exists()


@pytest.mark.parametrize("module", ["gist_sim.cli", "gist_sim"])
def test_no_traceback_from_the_console_command(module: str, tmp_path: Path) -> None:
    """`python -m gist_sim.cli` and `python -m gist_sim` are the console command."""
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s," + ",".join(CYBERGLOVE_CHANNELS) + "\n0," + ",".join(["x"] * 22) + "\n")
    result = subprocess.run(
        [sys.executable, "-m", module, "extract", str(bad), "-o", str(tmp_path / "g.json")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 2
    assert result.stderr == f"error: {bad}, line 2: 'x' in thumb_rotation is not a number\n"
    assert "Traceback" not in result.stderr and not (tmp_path / "g.json").exists()


def test_extract_a_real_recording(shared: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    trial = shared / "glove-real/dbks_hbrs_grasp2014/r_01_11_ex03-rad-004-grasp-su04.txt"
    output = tmp_path / "ball.json"
    code, out, err = run(capsys, "extract", trial, "--deadband", "0.001", "-o", output)
    assert code == 0
    assert "dbks, 282 frames at 62.5 Hz" in out
    assert sum(line.startswith("warning: ") for line in err.splitlines()) == 2
    assert gist.ActionGist.load(output).n_frames == 282


def test_plot_real_gist_tells_the_format_from_the_content(shared: Path, tmp_path: Path) -> None:
    """It read every recording as DB-KS: a CyberGlove III file gave 'expected 30 columns'."""
    recording = "glove-real/cyberglove3_yifeidu/Joint_Angle_Data_radian.csv"
    if not (shared / recording).is_file():
        pytest.skip(f"{recording} is not in ../shared")
    out = tmp_path / "c3.png"
    script = Path(__file__).parents[1] / "scripts" / "plot_real_gist.py"
    done = subprocess.run([sys.executable, str(script), "--recording", recording, "-o", str(out)],
                          capture_output=True, text=True, timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert out.read_bytes().startswith(b"\x89PNG")
