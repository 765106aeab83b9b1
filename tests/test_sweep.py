"""Sweeps: the config, resuming after SIGKILL, local == Ray, the regression gate, the report."""

from __future__ import annotations

import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gist_sim.errors import GistSimError
from gist_sim.paths import REPO_ROOT

pq = pytest.importorskip("pyarrow.parquet", reason="the [sweep] extra (pyarrow) is not installed")
pa = pytest.importorskip("pyarrow")

from gist_sim.sweep import (  # noqa: E402
    NOMINAL,
    CellRunner,
    ResultStore,
    load_config,
    parse_config,
    read_results,
    require,
    run_sweep,
)

SCRIPT = REPO_ROOT / "scripts" / "sweep.py"
GATE = REPO_ROOT / "tests" / "data" / "sweep_gate.toml"
BASELINE = REPO_ROOT / "tests" / "data" / "sweep_gate_baseline.parquet"
#: Six scenes of two cells each: six batches, so a kill lands between part files.
KILLED = """
[axes]
demos = ["data/demos/cap3_trial1.csv", "data/demos/cap4_trial1.csv"]
cap_diameters_mm = [35, 45, 55]
perturbation_seeds = [-1, 3]
"""


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def environment() -> dict[str, str]:
    return os.environ | {"PYTHONPATH": str(REPO_ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}


def without_wall(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows]


def test_config_grid_and_one_line_errors(tmp_path: Path) -> None:
    config = parse_config(
        {"axes": {"demonstrator": {"seeds": {"start": 2, "stop": 4}, "variant": "tighten"},
                  "cap_diameters_mm": {"start": 30, "stop": 70, "count": 3}, "perturbation_seeds": [-1, 0]}},
        "t.toml",
    )  # fmt: skip
    assert len(config.cells) == 2 * 3 * 2
    assert config.cells[0].demo == "demonstrator seed=2 cap=3 trial=1 variant=tighten"
    assert [c.cap_diameter_mm for c in config.cells[:6:2]] == [30.0, 50.0, 70.0]
    assert config.cells[0].perturbation_seed == NOMINAL
    assert len({c.cell_id for c in config.cells}) == 12
    bad = {
        "[axes]\ncap_diameters_mm = [90]": "axes.cap_diameters_mm must be <= 80",
        "[axes]\ndemos = ['nowhere/*.csv']": "no file matches 'nowhere/*.csv'",
        "mode = 'fast'": "mode must be one of 'replay', 'refine'",
        "[axs]": "unknown key 'axs'",
        "[axes]\nhands = ['left.xml']": "is not 'project', 'menagerie' or an existing hand MJCF file",
        "[axes\n": "not valid TOML",
        "# nothing but a comment\n": "declares nothing",
        # a typo in a seed range queued 10^8 cells, and a product of axes can as well
        "[axes.demonstrator.seeds]\nstart = 0\nstop = 100000000":
            "demonstrator.seeds.stop must be a whole number in [1, 100000], got 100000000",
        "[axes]\ncap_diameters_mm = {start = 25, stop = 80, count = 1000}\nperturbation_seeds = "
        + str(list(range(101))): "the axes span 101,000 cells, more than 100,000",
        # kept 30 mm and dropped stop; named axes.demonstrator; kept twice in the fingerprint
        "[axes]\ncap_diameters_mm = {start = 30, stop = 70, count = 1}": "count 1 spans one diameter",
        "[axes.demonstrator]\nseeds = []": "axes.demonstrator.seeds must be a non-empty list",
        "record = ['ablation', 'ablation']": "record names 'ablation' twice",
    }
    for text, message in bad.items():
        with pytest.raises(GistSimError, match=re.escape(message)):
            load_config(write(tmp_path / "bad.toml", text))
    with pytest.raises(GistSimError, match=r"pip install -e '\.\[sweep\]'"):
        require("gist_sim_no_such_module")


def test_sigkill_mid_sweep_loses_and_duplicates_no_row(tmp_path: Path) -> None:
    config_path = write(tmp_path / "killed.toml", KILLED)
    out = tmp_path / "killed.parquet"
    parts = tmp_path / "killed.parquet.parts"
    command = [sys.executable, str(SCRIPT), str(config_path), "--out", str(out), "--no-progress"]
    process = subprocess.Popen(command, env=environment(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while not list(parts.glob("part-*.parquet")) and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    process.send_signal(signal.SIGKILL)
    process.wait()
    assert process.returncode == -signal.SIGKILL, process.stderr.read().decode()
    journal = [row for part in sorted(parts.glob("part-*.parquet")) for row in read_results(part)[0]]
    assert 0 < len(journal) < 12 and not out.exists()  # killed mid-sweep, with finished batches
    config = load_config(config_path)
    run = run_sweep(config, out)
    assert (run.resumed, run.resumed + run.ran) == (len(journal), 12)  # nothing redone, nothing missing
    rows, meta = read_results(out, config.fingerprint)
    assert sorted(r["cell_id"] for r in rows) == sorted(c.cell_id for c in config.cells)
    assert [r["cell_index"] for r in rows] == list(range(12))
    kept = {r["cell_id"]: r for r in rows}
    assert all(kept[r["cell_id"]] == r for r in journal)  # the killed run's rows, unchanged
    assert all(math.isfinite(r["rotation_deg"]) and r["error"] is None for r in rows)
    assert not parts.exists() and meta["cells"] == 12
    again = run_sweep(config, out)  # complete: the same command runs nothing
    assert (again.resumed, again.ran) == (12, 0)


def test_corrupt_foreign_and_other_sweeps_results_are_refused(tmp_path: Path) -> None:
    config = load_config(GATE)
    out = tmp_path / "r.parquet"
    out.write_bytes(b"PAR1 not really")
    with pytest.raises(GistSimError, match="not a readable Parquet file"):
        run_sweep(config, out)
    pq.write_table(pa.table({"x": [1, 2]}), out)
    with pytest.raises(GistSimError, match="not gist-sim sweep results"):
        run_sweep(config, out)
    other = parse_config({"axes": {"cap_diameters_mm": [40]}}, "other")
    rows, _ = read_results(BASELINE)
    ResultStore(out, other.fingerprint, 1).consolidate(rows)
    with pytest.raises(GistSimError, match="written by another sweep config"):
        run_sweep(config, out)


def test_results_of_a_demonstration_edited_since_are_not_resumed(tmp_path: Path) -> None:
    """The same config over a recording that changed in between resumed the old rows (+86.7 deg
    reported for a file that now turns the cap +26.5): the files it reads are in the fingerprint,
    the committed size laws its travels come from included."""
    from gist_sim.paths import repo_relative
    from gist_sim.refine import law_files
    from gist_sim.sweep.config import input_files

    for name in ("cap3_trial1.csv", "cap3_trial1.truth.json"):
        (tmp_path / name).write_bytes((REPO_ROOT / "data" / "demos" / name).read_bytes())
    doc = {"axes": {"demos": ["cap3_trial1.csv"], "cap_diameters_mm": [55]}}
    before = parse_config(doc, "s.toml", tmp_path)
    assert parse_config(doc, "s.toml", tmp_path).fingerprint == before.fingerprint  # deterministic
    truth = tmp_path / "cap3_trial1.truth.json"
    truth.write_text(truth.read_text() + "\n")  # the same truth, another file
    assert parse_config(doc, "s.toml", tmp_path).fingerprint != before.fingerprint
    assert set(input_files(before.cells[0])) >= {repo_relative(p) for p in law_files()}  # the travels' source


def test_gate_passes_on_its_baseline_and_lists_every_regression(tmp_path: Path, capsys) -> None:
    sys.path.insert(0, str(SCRIPT.parent))
    try:
        import sweep as script
    finally:
        sys.path.remove(str(SCRIPT.parent))
    out = tmp_path / "gate.parquet"
    assert script.main([str(GATE), "--compare", str(BASELINE), "--out", str(out), "--no-progress"]) == 0
    assert (
        "compared 4 cells against the baseline (rotation tolerance 1 deg, 0 new): passed"
        in capsys.readouterr().out
    )
    rows, meta = read_results(BASELINE)
    assert {r["certified"] for r in rows} == {None, False}  # the tightening gist misses: False
    rows[0]["rotation_deg"] += 1.5
    rows[1]["certified"] = True
    moved = tmp_path / "moved.parquet"
    ResultStore(moved, meta["fingerprint"], meta["cells"]).consolidate(rows)
    assert script.main([str(GATE), "--compare", str(moved), "--out", str(out), "--no-progress"]) == 1
    printed = capsys.readouterr().out
    assert "FAILED: 2 cells regressed" in printed
    assert "cell 0 (data/demos/cap3_trial1.csv, 40 mm, project hand, seed -1): rotation" in printed
    assert "moved -1.50" in printed and "cell 1 " in printed and "certified True -> " in printed
    assert script.main(["--report", str(out), "--figures", str(tmp_path / "fig")]) == 0
    printed = capsys.readouterr().out
    assert "| demo | data/demos_variants/tighten_cap3_trial1.csv | 2 | 0% |" in printed
    for name in ("rotation", "heatmap", "rates"):
        assert (tmp_path / f"fig_{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_heatmap_cell_reads_whole_degrees_without_a_negative_zero() -> None:
    from gist_sim.sweep.report import cell_label

    values = (-0.2, 0.4, -0.6, 89.5, 90.49, float("nan"))
    assert [cell_label(v) for v in values] == ["0", "0", "-1", "90", "90", ""]


def test_local_and_ray_give_the_same_rows(tmp_path: Path) -> None:
    ray = pytest.importorskip("ray", reason="the [sweep] extra (ray) is not installed")
    config = parse_config(  # a perturbed and a nominal scene; the ablation for the certified verdicts
        {"record": ["ablation"], "axes": {"demonstrator": {"seeds": [5]}, "cap_diameters_mm": [45, 60],
                                          "perturbation_seeds": [7]}},
        "small",
    )  # fmt: skip
    run_sweep(config, tmp_path / "local.parquet", "local")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    try:
        run_sweep(config, tmp_path / "ray.parquet", "ray")
    finally:
        ray.shutdown()
    local, _ = read_results(tmp_path / "local.parquet")
    remote, _ = read_results(tmp_path / "ray.parquet")
    assert len(local) == 2 and repr(without_wall(local)) == repr(without_wall(remote))  # repr: NaN == NaN
    assert local[0]["rotation_deg"] != local[1]["rotation_deg"] and local[0]["reasons"]


def test_a_cell_takes_the_size_law_of_its_demonstrations_gist() -> None:
    """Cap 1's demonstration has a law of its own gist; cap 3's gist is the common twist's."""
    config = parse_config(
        {
            "axes": {
                "demos": ["data/demos/cap1_trial1.csv", "data/demos/cap3_trial1.csv"],
                "cap_diameters_mm": [45],
            }
        },
        "laws",
    )
    runner = CellRunner(config)
    sources = [runner.law(cell).source for cell in config.cells]
    assert sources == ["data/refined/size_law_cap1.json at 45 mm", "data/refined/size_law.json at 45 mm"]


def test_an_address_where_nothing_listens_is_refused_at_once() -> None:
    """`--backend ray --address 127.0.0.1:1` retried for minutes with Ray's log lines and no error."""
    import socket

    from gist_sim.sweep.backends import check_reachable

    with socket.socket() as listening:
        listening.bind(("127.0.0.1", 0))
        listening.listen()
        port = listening.getsockname()[1]
        check_reachable(f"127.0.0.1:{port}")  # a head answers: nothing to say
        check_reachable(f"ray://127.0.0.1:{port}")
    with pytest.raises(GistSimError, match=rf"--address 127.0.0.1:{port}: nothing answers there"):
        check_reachable(f"127.0.0.1:{port}", timeout_s=2.0)
    check_reachable("auto")  # Ray's own forms are Ray's to check


def test_a_demos_pattern_that_names_a_folder_or_nothing_says_which(tmp_path: Path) -> None:
    """A folder matched itself and was refused for want of a truth file; a miss named the
    repository twice when the config's folder was the repository."""
    (tmp_path / "recordings").mkdir()
    with pytest.raises(GistSimError, match=r"recordings is a folder: give a pattern of its recordings, e.g. "
                                           r"recordings/\*\.csv"):  # fmt: skip
        parse_config({"axes": {"demos": ["recordings"]}}, "s.toml", tmp_path)
    with pytest.raises(GistSimError, match=rf"no file matches 'none/\*.csv' \(relative to {REPO_ROOT}\)$"):
        parse_config({"axes": {"demos": ["none/*.csv"]}}, "s.toml", REPO_ROOT)


def test_a_later_run_of_the_same_pid_keeps_the_parts_of_a_killed_one(tmp_path: Path) -> None:
    """Parts were named by pid and a counter from 0: a restart that got the killed run's pid (a
    container's pid 1) replaced its first part, and a second kill lost those rows."""
    config = load_config(GATE)
    rows, _ = read_results(BASELINE)
    out = tmp_path / "r.parquet"
    first = ResultStore(out, config.fingerprint, len(config.cells))
    with first.locked():
        first.append(rows[:1])  # killed after one batch
    second = ResultStore(out, config.fingerprint, len(config.cells))  # the same pid, as in a container
    with second.locked():
        assert list(second.finished()) == [rows[0]["cell_id"]]
        second.append(rows[1:2])  # killed again
    third = ResultStore(out, config.fingerprint, len(config.cells))
    with third.locked():
        assert sorted(third.finished()) == sorted(r["cell_id"] for r in rows[:2])



def test_a_journal_part_that_cannot_be_written_names_its_file(tmp_path: Path, monkeypatch) -> None:
    """On a full disk pyarrow said 'Error writing bytes to file. Detail: [errno 28] No space left on
    device', naming no file, and left its temporary part."""
    import pyarrow.parquet as pq

    config = load_config(GATE)
    rows, _ = read_results(BASELINE)
    store = ResultStore(tmp_path / "r.parquet", config.fingerprint, len(config.cells))

    def full_disk(table, where):  # noqa: ANN001, ANN202 (pyarrow's signature)
        Path(where).write_bytes(b"PAR1")  # a start, then the disk is full
        raise OSError("Error writing bytes to file. Detail: [errno 28] No space left on device")

    monkeypatch.setattr(pq, "write_table", full_disk)
    with store.locked(), pytest.raises(GistSimError, match=r"cannot write .*part-.*: Error writing bytes"):
        store.append(rows[:1])
    assert sorted(p.name for p in store.parts.iterdir()) == ["lock"]

def test_the_gate_flags_a_cell_that_leaves_the_targets_tolerance_by_less_than_its_own() -> None:
    """A replay cell has certified None: 94.6 -> 95.4 deg (out of 90 +- 5, moved 0.8 < 1) passed."""
    from gist_sim.sweep.compare import compare_rows

    rows, _ = read_results(BASELINE)
    old = dict(rows[0], rotation_deg=94.6, within_tolerance=True, certified=None)
    new = dict(old, rotation_deg=95.4, within_tolerance=False)
    verdict = compare_rows([new], [old], tolerance_deg=1.0)
    assert not verdict.passed and "within the target's tolerance True -> False" in verdict.report()
    assert compare_rows([old], [old], tolerance_deg=1.0).passed


def test_a_buffer_too_small_stops_the_sweep_and_writes_no_error_rows(tmp_path: Path, monkeypatch) -> None:
    """An MJWarp buffer overflow became a NaN error row per cell, journaled, and the rerun with
    the larger buffer resumed those rows: a `SimulatorLimitError` now stops the sweep."""
    from gist_sim.errors import SimulatorLimitError
    from gist_sim.sim import Simulator
    from gist_sim.sweep import cells

    class Overflowing(Simulator):
        def run(self, controls, scenes=None):  # noqa: ANN001, ANN202 - Simulator.run's signature
            raise SimulatorLimitError("MJWarp nefc overflow in 1 of 1 worlds (first: 0): raise --njmax")

    monkeypatch.setattr(cells, "Simulator", Overflowing)
    out = tmp_path / "r.parquet"
    with pytest.raises(SimulatorLimitError, match="raise --njmax"):
        run_sweep(load_config(GATE), out)
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # no results file, no journal


def test_rows_of_other_numerics_are_neither_resumed_nor_gated_against(tmp_path: Path, capsys) -> None:
    """A warp sweep resumed with `local` (or other MJWarp buffers) mixed the backends' rows, which
    differ by degrees; so did a warp sweep gated against a local baseline."""
    from gist_sim.sweep import MUJOCO_C, WarpSettings

    rows, meta = read_results(BASELINE)
    assert meta["numerics"] == MUJOCO_C
    out = tmp_path / "warp.parquet"
    warp = WarpSettings(device="cpu", njmax=64).numerics
    ResultStore(out, meta["fingerprint"], meta["cells"], warp).consolidate(rows)
    with pytest.raises(GistSimError, match=r"rows of mjwarp:cpu:nconmax=auto:njmax=64, this run.s are"):
        run_sweep(load_config(GATE), out)
    done = subprocess.run(
        [sys.executable, str(SCRIPT), str(GATE), "--compare", str(out), "--no-progress"],
        capture_output=True, text=True, env=environment(), cwd=tmp_path,
    )  # fmt: skip
    assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
    assert "a baseline of mjwarp:cpu:nconmax=auto:njmax=64 rows, this run's are mujoco-c" in done.stderr
    table = pq.read_table(BASELINE)  # a file from before the key: warp wrote such files too
    old = json.loads(table.schema.metadata[b"gist_sim_sweep"])
    old.pop("numerics")
    pq.write_table(table.replace_schema_metadata({b"gist_sim_sweep": json.dumps(old).encode()}), out)
    with pytest.raises(GistSimError, match="rows of unrecorded numerics"):
        run_sweep(load_config(GATE), out)


def test_an_edited_project_hand_is_not_resumed_on_its_old_rows(tmp_path: Path, monkeypatch) -> None:
    """The default hand's MJCF was not in the fingerprint: edited, the same command resumed the
    old hand's rotations. Its file (and each file an MJCF includes or meshes it reads) is now."""
    from gist_sim.paths import HAND_XML
    from gist_sim.sweep import config

    hand = tmp_path / "right_hand.xml"
    hand.write_text(HAND_XML.read_text())
    monkeypatch.setattr(config, "HAND_XML", hand)
    doc = {"axes": {"cap_diameters_mm": [55]}}
    before = parse_config(doc, "s.toml").fingerprint
    edited = HAND_XML.read_text().replace('friction="1 0.005 0.0001"', 'friction="0.3 0.005 0.0001"', 1)
    assert edited != HAND_XML.read_text()
    hand.write_text(edited)
    assert parse_config(doc, "s.toml").fingerprint != before
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "a.obj").write_text("v 0 0 0\n")
    (tmp_path / "m.xml").write_text(
        '<mujoco><compiler meshdir="meshes" assetdir="assets"/><include file="part.xml"/>'
        '<include file="m.xml"/></mujoco>'
    )  # an include cycle ends
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "inner.xml").write_text(
        '<mujoco><asset><hfield file="h.png"/><texture file="t.png"/></asset></mujoco>'
    )
    (tmp_path / "part.xml").write_text(
        '<mujoco><include file="sub/outer.xml"/><asset><mesh file="a.obj"/></asset></mujoco>'
    )
    (tmp_path / "sub" / "outer.xml").write_text('<mujoco><include file="inner.xml"/></mujoco>')  # beside it
    assert config.model_files(tmp_path / "m.xml") == [
        tmp_path / "m.xml", tmp_path / "part.xml",
        tmp_path / "sub" / "outer.xml", tmp_path / "sub" / "inner.xml",
        tmp_path / "meshes" / "a.obj", tmp_path / "meshes" / "h.png",  # height fields live in meshdir
        tmp_path / "assets" / "t.png",  # no texturedir: the assetdir
    ]  # fmt: skip


def test_the_menagerie_hand_fingerprints_the_same_wherever_the_shared_folder_lies(
    tmp_path: Path, monkeypatch
) -> None:
    """The shared folder's files were named by their absolute path, so a sweep of the Menagerie
    hand did not resume on a machine that keeps the same folder elsewhere. They are named
    `shared/...` now; their contents still count."""
    from gist_sim.sweep import config

    doc = {"axes": {"cap_diameters_mm": [55], "hands": ["menagerie"]}}
    prints = {}
    for place in ("here", "there"):
        hand = tmp_path / place / "shared" / config.MENAGERIE_XML
        (hand.parent / "assets").mkdir(parents=True)
        hand.write_text('<mujoco><compiler meshdir="assets"/><asset><mesh file="palm.obj"/></asset></mujoco>')
        (hand.parent / "assets" / "palm.obj").write_text("v 0 0 0\n")
        monkeypatch.setenv("GIST_SIM_SHARED", str(hand.parents[1]))
        names = config.input_files(parse_config(doc, "s.toml").cells[0])
        assert "shared/menagerie_shadow_hand/assets/palm.obj" in names
        prints[place] = parse_config(doc, "s.toml").fingerprint
    assert prints["here"] == prints["there"]
    (hand.parent / "assets" / "palm.obj").write_text("v 0 0 1\n")  # the mesh edited
    assert parse_config(doc, "s.toml").fingerprint != prints["there"]


def test_a_batch_interrupted_while_it_is_journaled_is_kept(tmp_path: Path, monkeypatch) -> None:
    """Ctrl-C during a part's write left the part on disk but not among the rows, and the
    consolidation then wrote the results without it and deleted the part."""
    calls = []
    real = ResultStore.append

    def interrupted(self, rows):  # noqa: ANN001, ANN202 - ResultStore.append's signature
        path = real(self, rows)
        calls.append(path)
        if len(calls) == 2:
            raise KeyboardInterrupt  # as the signal handler does, after the rename
        return path

    monkeypatch.setattr(ResultStore, "append", interrupted)
    out = tmp_path / "r.parquet"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(load_config(GATE), out)
    rows, _ = read_results(out)
    assert len(calls) == 2 and len(rows) == 4  # both batches (two scenes of two cells)


@pytest.mark.parametrize(
    ("extra", "unused"),
    [
        (["--compare", str(BASELINE)], "--compare"),  # a CI gate that compared nothing and exited 0
        (["--out", "x.parquet", "--backend", "ray"], "--out, --backend"),
        (["--device", "cpu"], "--device"),  # it said to add --backend warp, which was then refused
    ],
)
def test_report_and_example_refuse_the_options_of_a_run(extra: list[str], unused: str) -> None:
    for mode in (["--report", str(BASELINE)], ["--example"]):
        done = subprocess.run([sys.executable, str(SCRIPT), *mode, *extra], capture_output=True, text=True,
                              env=environment())  # fmt: skip
        assert done.returncode == 2, done.stderr
        assert f"{unused}: options of a run, which {mode[0]} does not start" in done.stderr


def test_a_sweep_finishing_as_another_opens_its_lock_keeps_the_two_apart(tmp_path: Path, monkeypatch) -> None:
    """A finishing sweep removes its lock file: a sweep that had opened it just before then held
    a lock on the removed file, and a third one took the new file's lock at the same time."""
    import fcntl

    out, real = tmp_path / "r.parquet", fcntl.flock
    first, second, third = (ResultStore(out, "f", 1) for _ in range(3))
    holding = first.locked()
    holding.__enter__()

    def first_finishes_meanwhile(handle, flags):  # noqa: ANN001, ANN202 - fcntl.flock's signature
        if not first_finishes_meanwhile.done:
            first_finishes_meanwhile.done = True
            first.remove_journal()
            holding.__exit__(None, None, None)
        return real(handle, flags)

    first_finishes_meanwhile.done = False
    monkeypatch.setattr(fcntl, "flock", first_finishes_meanwhile)
    with second.locked():
        assert (second.parts / "lock").is_file()
        with pytest.raises(GistSimError, match="another sweep is writing it"), third.locked():
            pass


def test_a_refused_sweep_leaves_no_journal_behind(tmp_path: Path) -> None:
    rows, _ = read_results(BASELINE)
    out = tmp_path / "r.parquet"
    ResultStore(out, "another config's", len(rows)).consolidate(rows)
    with pytest.raises(GistSimError, match="written by another sweep config"):
        run_sweep(load_config(GATE), out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.parquet"]  # an empty r.parquet.parts/ was left


def test_an_unstable_cell_keeps_its_error_in_its_row_and_the_others_run(tmp_path: Path, monkeypatch) -> None:
    """A batch with an unstable rollout is run again cell by cell (the cell's rollout and its
    ablations together): that cell's row holds the error, the others their angles."""
    from gist_sim.sim import Simulator
    from gist_sim.sweep import cells

    groups = []

    class OneUnstableCell(Simulator):
        def run(self, controls, scenes=None):  # noqa: ANN001, ANN202 - Simulator.run's signature
            if len(controls) > 6:  # a batch of two cells (6 rollouts each, with the ablation)
                raise GistSimError("rollout 7 went unstable (made to, by the test)")
            groups.append(len(controls))
            if len(groups) == 2:
                raise GistSimError("rollout 0 went unstable (made to, by the test)")
            return super().run(controls, scenes)

    monkeypatch.setattr(cells, "Simulator", OneUnstableCell)
    run_sweep(load_config(GATE), tmp_path / "r.parquet")
    rows, _ = read_results(tmp_path / "r.parquet")
    failed = [r for r in rows if r["error"] is not None]
    assert groups[:2] == [6, 6] and len(rows) == 4 and len(failed) == 1
    assert "rollout 0 went unstable (made to, by the test)" in failed[0]["error"]
    assert math.isnan(failed[0]["rotation_deg"])
    assert all(math.isfinite(r["rotation_deg"]) for r in rows if r["error"] is None)
