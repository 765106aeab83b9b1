"""Extraction presets (paper, robust): the API, the JSON schema v2, and --preset at every entry point."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gist_sim import cli, demo, replay
from gist_sim.errors import GistSimError
from gist_sim.gist import (
    SCHEMA_VERSION,
    ActionGist,
    GistParams,
    RobustParams,
    consensus,
    extract,
    extract_finger,
)
from gist_sim.gist.robust import robust_extract
from gist_sim.glove import CYBERGLOVE_MAP, FINGERS, GloveRecording, load
from gist_sim.paths import REPO_ROOT
from gist_sim.refine import load_refined, recorded_trial

pytestmark = pytest.mark.filterwarnings("ignore::gist_sim.glove.GloveDataWarning")


def trial(cap: int = 1, k: int = 1) -> GloveRecording:
    return load(demo.bundled_demo(cap, k))


def still_little(recording: GloveRecording) -> GloveRecording:
    """The recording with the little finger's v1, v2 and v4 channels held still (v3 is ring's too)."""
    values = recording.values.copy()
    for channel in CYBERGLOVE_MAP["little"][:2] + CYBERGLOVE_MAP["little"][3:]:
        values[:, channel.index] = values[0, channel.index]
    return GloveRecording(values, recording.rate_hz, recording.channels, recording.units, recording.source)


def test_paper_preset_is_the_paper_extractor() -> None:
    recording = trial()
    gist = extract(recording, "paper", sigma=7.5, deadband=0.5)
    assert gist == extract(recording, sigma=7.5, deadband=0.5) and gist.preset == "paper"
    assert gist.params == GistParams(sigma=7.5, deadband=0.5)
    for finger in FINGERS:
        expected = extract_finger(recording.finger_values(finger), sigma=7.5, deadband=0.5)
        np.testing.assert_array_equal(gist.fingers[finger].labels, expected)
        assert gist.fingers[finger].margins is None and gist.fingers[finger].confidence is None


def test_robust_preset_runs_the_robust_labelling_with_its_extras() -> None:
    recording = trial()
    gist = extract(recording, "robust", switch_penalty=4.0)
    assert gist.preset == "robust" and gist.params == RobustParams(switch_penalty=4.0)
    results = robust_extract(recording, RobustParams(switch_penalty=4.0))
    for finger in FINGERS:
        got, want = gist.fingers[finger], results[finger]
        np.testing.assert_array_equal(got.labels, want.labels)
        assert [tuple(s) for s in got.segments] == [tuple(s)[:3] for s in want.segments]
        assert got.axes_determined == tuple(s.axes_determined for s in want.segments)
        assert got.margins == tuple(s.margin for s in want.segments)
        assert got.confidence == want.confidence and got.noise_floor == tuple(want.noise_floor)


@pytest.mark.parametrize("preset", ["paper", "robust"])
def test_both_presets_round_trip_losslessly_through_json(preset: str, tmp_path: Path) -> None:
    gist = extract(still_little(trial()), preset)
    path = tmp_path / "gist.json"
    gist.save(path)
    loaded = ActionGist.load(path)
    assert loaded == gist and loaded.preset == preset and loaded.params == gist.params
    doc = json.loads(path.read_text())
    assert doc["version"] == SCHEMA_VERSION == 2 and doc["preset"] == preset
    assert doc["params"] == gist.params._asdict()
    little = doc["fingers"]["little"]
    if preset == "robust":
        assert math.isnan(loaded.fingers["little"].confidence) and little["confidence"] is None
        assert len(little["axes_determined"]) == len(little["margins"]) == len(little["segments"])
        assert loaded.fingers["ring"].noise_floor == gist.fingers["ring"].noise_floor
        assert "NaN" not in path.read_text()  # standard JSON
    else:
        assert set(little) == {"segments"}
    part = gist.slice(100, 400)  # the executed window keeps the extras of the segments it cuts
    assert ActionGist.from_dict(json.loads(json.dumps(part.to_dict()))) == part


def test_a_version_1_file_loads_as_the_paper_preset() -> None:
    gist = extract(trial())
    doc = gist.to_dict()
    del doc["preset"]
    doc["version"] = 1
    loaded = ActionGist.from_dict(doc)
    assert loaded == gist and loaded.preset == "paper" and loaded.params == gist.params
    doc["version"] = 2
    with pytest.raises(GistSimError, match="missing key 'preset'"):
        ActionGist.from_dict(doc)


def test_consensus_over_robust_gists_keeps_the_preset() -> None:
    gists = [extract(trial(2, k), "robust") for k in range(1, 6)]
    popular = consensus(gists)
    assert popular.preset == "robust" and popular.params == RobustParams()
    assert popular.consensus is not None and len(popular.consensus.trials) == 5
    assert all(f.motions and f.margins is None for f in popular.fingers.values())
    assert ActionGist.from_dict(json.loads(json.dumps(popular.to_dict()))) == popular
    with pytest.raises(GistSimError, match="same preset"):
        consensus([gists[0], extract(trial(2, 2))])


@pytest.mark.parametrize(
    ("preset", "overrides", "message"),
    [
        ("fast", {}, "preset must be one of 'paper', 'robust', got 'fast'"),
        ("robust", {"threshold": 0.5}, "unknown parameter 'threshold' for preset 'robust'; its parameters"),
        ("paper", {"noise_floor": 1.0}, "unknown parameter 'noise_floor' for preset 'paper'"),
        ("robust", {"switch_penalty": -1}, "switch_penalty must be >= 0, got -1.0"),
        ("robust", {"noise_floor": "high"}, "noise_floor must be 'auto' or a number >= 0, got 'high'"),
        ("robust", {"truncate": 50}, "truncate must be <= 12"),
    ],
)
def test_unknown_preset_or_override_is_a_one_line_error(preset: str, overrides: dict, message: str) -> None:
    with pytest.raises(GistSimError, match=message) as error:
        extract(trial(), preset, **overrides)
    assert "\n" not in str(error.value)


def test_bad_preset_documents_name_the_field() -> None:
    doc = extract(trial(), "robust").to_dict()
    doc["preset"] = "fast"
    with pytest.raises(GistSimError, match="not a valid gist document: preset must be one of"):
        ActionGist.from_dict(doc)
    doc = extract(trial(), "robust").to_dict()
    doc["fingers"]["thumb"]["margins"].pop()
    with pytest.raises(GistSimError, match=r"fingers\.thumb: margins has \d+ entries for \d+ segments"):
        ActionGist.from_dict(doc)
    doc = extract(trial(), "robust").to_dict()
    doc["params"]["floor_window"] = 0.5
    with pytest.raises(GistSimError, match=r"params\.floor_window must be a whole number"):
        ActionGist.from_dict(doc)


# --- --preset at every entry point ------------------------------------------------------------


def test_extract_cli_takes_the_preset_and_the_robust_overrides(tmp_path: Path, capsys) -> None:
    out = tmp_path / "gist.json"
    path = str(demo.bundled_demo(1, 1))
    argv = ["extract", path, "--preset", "robust", "--noise-floor", "3", "--switch-penalty", "4"]
    argv += ["-o", str(out)]
    assert cli.main(argv) == 0
    assert "sigma 5, preset robust" in capsys.readouterr().out
    gist = ActionGist.load(out)
    assert gist.preset == "robust" and gist.params == RobustParams(noise_floor=3.0, switch_penalty=4.0)
    assert cli.main(["extract", path, "--noise-floor", "3"]) == 2
    err = capsys.readouterr().err  # by its flag, before the file is read (it said 'noise_floor')
    assert err == (
        "error: --noise-floor is a robust-preset option: add --preset robust, or leave it out "
        "(the paper preset takes --sigma, --eps, --deadband, --threshold, --window)\n"
    )


def test_evaluate_cli_scores_the_preset(tmp_path: Path, capsys, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("GIST_SIM_SHARED", str(tmp_path / "no-shared"))  # the demos only
    folder = tmp_path / "demos"
    folder.mkdir()
    for suffix in (".csv", ".truth.json"):
        (folder / f"cap3_trial1{suffix}").write_bytes((demo.DEMOS_DIR / f"cap3_trial1{suffix}").read_bytes())
    out = tmp_path / "eval.json"
    assert cli.main(["evaluate", str(folder), "--preset", "robust", "--json", str(out)]) == 0
    assert "| robust |" in capsys.readouterr().out
    data = json.loads(out.read_text())
    assert data["methods"]["robust"]["overall"]["accuracy"] > 0
    assert not any(name.startswith("GMRF") for name in data["methods"])  # the paper preset's rows
    assert cli.main(["evaluate", str(folder), "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert {"GMRF sigma=5", "robust"} <= set(data["methods"])
    assert "robust" not in data["targets"]["gmrf5_beats_every_baseline_on_edit"]["baselines"]


def test_replay_executes_the_preset_gist(tmp_path: Path) -> None:
    assert replay.load_trial(3, preset="robust").executed.preset == "robust"
    out = tmp_path / "replay.json"
    script = str(REPO_ROOT / "scripts" / "replay_gist.py")
    args = ["--cap", "3", "--preset", "robust", "--json", str(out), "--quiet"]
    done = subprocess.run([sys.executable, script, *args], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "(twist), gist (robust preset)" in done.stdout.splitlines()[0]
    assert json.loads(out.read_text())["preset"] == "robust"


def test_refine_records_and_replays_the_preset(tmp_path: Path) -> None:
    script = str(REPO_ROOT / "scripts" / "refine_gist.py")
    args = ["--cap", "3", "--objective", "nominal", "--budget", "2", "--robust", "0", "--preset", "robust"]
    args += ["--quiet"]
    args += ["--out-dir", str(tmp_path), "--json", str(tmp_path / "caps.json")]
    done = subprocess.run([sys.executable, script, *args], capture_output=True, text=True, timeout=120)
    assert done.returncode == 1, done.stderr  # 2 rollouts do not converge; the record is written
    assert "robust gist" in done.stdout
    record = json.loads((tmp_path / "cap3.json").read_text())
    assert record["gist_source"]["preset"] == "robust"
    assert json.loads((tmp_path / "caps.json").read_text())["caps"][0]["preset"] == "robust"
    assert recorded_trial(load_refined(tmp_path / "cap3.json").record).executed.preset == "robust"
