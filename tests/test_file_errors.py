"""Corrupt file CONTENTS fed to the commands that read them: one line naming the file, exit 2.

Each case writes a damaged copy of a file the project reads (a glove recording, a demonstration's
truth, a gist, a channel map, step magnitudes, a refined record, a size law, a hand MJCF, a sweep
config or results, a DB-KS annotation) into a temporary folder and runs the public command on it
in this process (`test_cli_safety.call`). The cases are those the file fuzz found defects with
(the docstring comment of each says what happened before) plus one representative per kind.
Every case must exit 2 with one line on stderr that names the file and holds the expected
words, and leave the folder (and the working folder, where MuJoCo writes its log) as it was.
"""

from __future__ import annotations

import copy
import io
import json
from collections.abc import Callable
from pathlib import Path

import pytest
from test_cli_safety import call, runner, snapshot

from gist_sim.demo import DEMOS_DIR
from gist_sim.glove import FINGERS
from gist_sim.paths import HAND_XML, REPO_ROOT
from gist_sim.replay import REFINED_DIR

DEMO = DEMOS_DIR / "cap3_trial1.csv"
TRUTH = DEMOS_DIR / "cap3_trial1.truth.json"
CSV_LINES = DEMO.read_text().splitlines(keepends=True)
RECORD = json.loads((REFINED_DIR / "cap3.json").read_text())
LAW = json.loads((REFINED_DIR / "size_law.json").read_text())
HAND = HAND_XML.read_text()
GATE = REPO_ROOT / "tests" / "data" / "sweep_gate.toml"
BASELINE = GATE.with_name("sweep_gate_baseline.parquet")


def edited(doc: dict, change: Callable[[dict], object]) -> str:
    """`doc` as JSON after `change` edited a deep copy of it."""
    doc = copy.deepcopy(doc)
    change(doc)
    return json.dumps(doc)


def truth(change: Callable[[dict], object]) -> str:
    return edited(json.loads(TRUTH.read_text()), change)


def header(change: Callable[[list[str]], object]) -> str:
    """The demonstration with its header's names edited."""
    names = CSV_LINES[0].rstrip("\n").split(",")
    change(names)
    return ",".join(names) + "\n" + "".join(CSV_LINES[1:])


def gist_file(tmp: Path, change: Callable[[dict], object] = lambda doc: None) -> str:
    """A gist of the demonstration (extracted once per test), edited by `change`."""
    assert call(runner("gist-sim"), ["extract", DEMO, "-o", tmp / "made.json"]) == 0
    text = (tmp / "made.json").read_text()
    (tmp / "made.json").unlink()
    return edited(json.loads(text), change)


def no_frames(doc: dict) -> None:
    doc["n_frames"] = 0
    for finger in doc["fingers"].values():
        finger["segments"] = []


def cut_actuators(text: str) -> str:
    return text[: text.index("<actuator")] + "</mujoco>\n"


#: (id, command, argv with {d} for the case folder, {name: content or a function of the folder},
#:  the file the line must name, words it must hold)
CASES = [
    # -- glove recordings: `gist-sim extract`
    ("csv renamed channel", "gist-sim", "extract {d}/r.csv -o {d}/g.json",
     {"r.csv": header(lambda n: n.__setitem__(2, "thumb_mcpX"))},  # read by position, silently
     "r.csv", "column 3 is 'thumb_mcpX', expected 'thumb_mcp'"),
    ("csv swapped channels", "gist-sim", "extract {d}/r.csv -o {d}/g.json",
     {"r.csv": header(lambda n: n.__setitem__(slice(5, 7), n[6:4:-1]))},  # index_pip fed to index_mcp
     "r.csv", "column 6 is 'index_pip', expected 'index_mcp'"),
    ("csv cut mid-line", "gist-sim", "extract {d}/r.csv -o {d}/g.json",
     {"r.csv": "".join(CSV_LINES)[:14000]}, "r.csv", "columns, expected 23"),
    ("csv not UTF-8", "gist-sim", "extract {d}/r.csv -o {d}/g.json",
     {"r.csv": "".join(CSV_LINES[:50]).encode() + b"\xff\xfe" + "".join(CSV_LINES[50:]).encode()},
     "r.csv", "not UTF-8 text"),
    ("csv one frame", "gist-sim", "extract {d}/r.csv -o {d}/g.json",
     {"r.csv": "".join(CSV_LINES[:2])}, "r.csv", "1 frame; a gist needs at least 2 frames"),
    ("csv row commented out", "gist-sim", "extract {d}/r.csv -o {d}/g.json",
     {"r.csv": "".join(CSV_LINES[:4]) + "#" + "".join(CSV_LINES[4:])},  # numpy dropped the row: 627 frames
     "r.csv", "line 5: '#0.03' in time_s is not a number"),
    ("cyberglove3 init column only", "gist-sim", "extract {d}/r.csv --format cyberglove3-csv -o {d}/g.json",
     {"r.csv": "0\n" * 16},  # an IndexError ("a bug") before the frame count was checked
     "r.csv", "0 frames; a gist needs at least 2 frames"),
    # -- demonstration truth: `gist-sim evaluate`, `replay_gist.py --demo`
    ("truth twist reversed", "gist-sim", "evaluate {d} --json {d}/e.json",
     {"cap3_trial1.csv": DEMO.read_text(),  # 'unexpected ...' after 81 lines of numpy warnings
      "cap3_trial1.truth.json": truth(lambda t: t["phases"].__setitem__(3, ["twist", 414, 314]))},
     "cap3_trial1.truth.json", "phases[3]: twist is [414, 314); it must start at frame 314"),
    ("truth twist empty", "gist-sim", "evaluate {d} --json {d}/e.json",
     {"cap3_trial1.csv": DEMO.read_text(),  # 'unexpected ValueError ... (a bug)' from the twist's consensus
      "cap3_trial1.truth.json": truth(lambda t: (t["phases"].__setitem__(3, ["twist", 314, 314]),
                                                 t["phases"][4].__setitem__(1, 314)))},
     "cap3_trial1.truth.json", "phases[3]: twist is [314, 314), empty; it must hold a frame"),
    ("truth missing for one csv", "gist-sim", "evaluate {d} --json {d}/e.json",
     {"cap3_trial1.csv": DEMO.read_text(), "cap3_trial1.truth.json": truth(lambda t: None),
      "cap3_trial2.csv": DEMO.read_text()},  # scored the other trial alone, without a word
     "cap3_trial2.csv", "no .truth.json beside it; add the truth or move the csv out"),
    ("truth without twist", "replay_gist", "--demo {d}/cap3_trial1.csv --quiet --json {d}/o.json",
     {"cap3_trial1.csv": DEMO.read_text(),  # "no phase 'twist'", the file unnamed
      "cap3_trial1.truth.json": truth(lambda t: t["phases"].pop(3))},
     "cap3_trial1.truth.json", "phases must have 7 items, got 6"),
    ("truth rate contradicts", "gist-sim", "evaluate {d} --json {d}/e.json",
     {"cap3_trial1.csv": DEMO.read_text(),  # scored silently at 50 Hz
      "cap3_trial1.truth.json": truth(lambda t: (t.__setitem__("rate_hz", 50.0),
                                                 t["sensor_model"].__setitem__("rate_hz", 50.0)))},
     "cap3_trial1.truth.json", "rate_hz is 50 Hz, the recording's timestamps give 100 Hz"),
    ("truth rate contradicts its sensor", "gist-sim", "evaluate {d} --json {d}/e.json",
     {"cap3_trial1.csv": DEMO.read_text(),  # read with either rate
      "cap3_trial1.truth.json": truth(lambda t: t.__setitem__("rate_hz", 50.0))},
     "cap3_trial1.truth.json", "sensor_model.rate_hz is 100 Hz but rate_hz 50 Hz; make them agree"),
    ("truth of another format", "gist-sim", "evaluate {d} --json {d}/e.json",
     {"cap3_trial1.csv": DEMO.read_text(),  # read as a truth file all the same
      "cap3_trial1.truth.json": truth(lambda t: t.__setitem__("format", "other"))},
     "cap3_trial1.truth.json", "format must be 'gist-sim-demo-truth', got 'other'"),
    ("truth of a later version", "gist-sim", "evaluate {d} --json {d}/e.json",
     {"cap3_trial1.csv": DEMO.read_text(),  # read as version 1
      "cap3_trial1.truth.json": truth(lambda t: t.__setitem__("version", 9))},
     "cap3_trial1.truth.json", "version must be a whole number in [1, 1], got 9"),
    ("truth misspelt key", "gist-sim", "evaluate {d} --json {d}/e.json",
     {"cap3_trial1.csv": DEMO.read_text(),  # n_strokes silently took its default
      "cap3_trial1.truth.json": truth(lambda t: t.__setitem__("n_stroke", 2))},
     "cap3_trial1.truth.json", "unknown key 'n_stroke'"),
    # -- gists: `gist-sim consensus`, `gist-sim plot`
    ("gist unknown key", "gist-sim", "consensus {d}/a.json {d}/b.json -o {d}/c.json",
     {"a.json": gist_file, "b.json": lambda d: gist_file(d, lambda g: g.__setitem__("consenus", None))},
     "b.json", "unknown key 'consenus'"),
    ("gist no frames", "gist-sim", "plot {d}/a.json {d}/b.json -o {d}/p.png",
     {"a.json": gist_file, "b.json": lambda d: gist_file(d, no_frames)},  # 'gist 2 has no frames'
     "b.json", "n_frames must be a whole number in [1,"),
    ("gist cut", "gist-sim", "plot {d}/a.json -o {d}/p.png",
     {"a.json": lambda d: gist_file(d)[:300]}, "a.json", "not valid JSON"),
    ("channel map sign", "gist-sim", f"extract {DEMO} --map {{d}}/m.json -o {{d}}/g.json",
     {"m.json": json.dumps(dict.fromkeys(FINGERS, [[0, 1]] * 3 + [[1, 2]]))},
     "m.json", "sign"),
    ("channel map beyond the recording", "gist-sim", f"extract {DEMO} --map {{d}}/m.json -o {{d}}/g.json",
     {"m.json": json.dumps(dict.fromkeys(FINGERS, [[0, 1], [1, 1], [2, 1], [40, 1]]))},  # only the csv named
     "m.json", "thumb v4 uses channel 40, but the recording has channels 0..21"),
    # -- step magnitudes, refined records, size laws: replay_gist.py --magnitudes, robustness, transfer_table
    ("magnitudes unknown group", "replay_gist", "--magnitudes {d}/m.json --quiet --json {d}/o.json",
     {"m.json": edited(RECORD["magnitudes"], lambda m: m["travel_deg"]["first"].__setitem__("v5", 3.0))},
     "m.json", "travel_deg.first: unknown key 'v5'"),
    ("magnitudes nan", "replay_gist", "--magnitudes {d}/m.json --quiet --json {d}/o.json",
     {"m.json": edited(RECORD, lambda r: r["magnitudes"]["travel_deg"]["first"].__setitem__("v3", "nan"))},
     "m.json", "travel_deg.first.v3 must be a finite number"),
    ("magnitudes off the lattice", "replay_gist", "--magnitudes {d}/m.json --quiet --json {d}/o.json",
     {"m.json": edited(RECORD["magnitudes"], lambda m: m["travel_deg"]["first"].__setitem__("v3", 0.2))},
     "m.json", "travel_deg.first.v3 is 0.2 deg, not a whole number of quantum_deg 0.5 deg"),  # 0: group off
    ("record names a missing demo", "replay_gist", "--magnitudes {d}/m.json --quiet --json {d}/o.json",
     {"m.json": edited(RECORD, lambda r: r["gist_source"].__setitem__("demo", "data/demos/gone.csv"))},
     "m.json", "gist_source.demo"),  # 'pass an existing recording to --demo', which was not given
    ("size law as magnitudes", "replay_gist", "--magnitudes {d}/law.json --quiet --json {d}/o.json",
     {"law.json": json.dumps(LAW)}, "law.json", "is a size law, not step magnitudes"),  # "missing key ..."
    ("record without cap", "robustness", "--cap 3 --samples 1 --quiet --refined-dir {d}",
     {"cap3.json": edited(RECORD, lambda r: r.pop("cap"))}, "cap3.json", "missing key 'cap'"),  # KeyError
    ("law unknown exponent", "transfer_table", "--law {d}/law.json --json {d}/t.json",
     {"law.json": edited(LAW, lambda law: law["exponents"].__setitem__("thumbs", 1.0))},
     "law.json", "exponents: unknown key 'thumbs'"),
    # -- hand MJCF: `gist-sim render --hand-xml`, `replay_gist.py --hand-xml`
    ("hand without actuators", "gist-sim", "render --hand-xml {d}/h.xml -o {d}/r.png",
     {"h.xml": cut_actuators(HAND)}, "h.xml", "has no actuator named rh_A_THJ2"),  # unnamed, '_actuator'
    ("hand nan damping", "replay_gist", "--hand-xml {d}/h.xml --quiet --json {d}/o.json",
     {"h.xml": HAND.replace('damping="', 'damping="nan ', 1)},  # 'unstable while settling' + MUJOCO_LOG.TXT
     "h.xml", "dof_damping holds nan; every number must be finite"),
    ("hand cut", "gist-sim", "render --hand-xml {d}/h.xml -o {d}/r.png",
     {"h.xml": HAND[: len(HAND) // 2]}, "h.xml", "cannot read hand model"),
    ("hand without a distal link", "replay_gist", "--hand-xml {d}/h.xml --quiet --json {d}/o.json",
     {"h.xml": HAND.replace('"rh_ffdistal"', '"rh_ffdistal2"')}, "h.xml",
     "has no body named rh_ffdistal: is it a Shadow hand?"),  # 'unexpected KeyError' from the pre-grasp
    ("hand actuator without ctrlrange", "replay_gist", "--hand-xml {d}/h.xml --quiet --json {d}/o.json",
     {"h.xml": HAND.replace(' ctrlrange="-0.2094 0.2094"', "", 1)},  # clamped to (0, 0), every tick clipped
     "h.xml", "actuator 'rh_A_THJ3' has no ctrlrange; give every actuator a ctrlrange"),
    ("hand camera named as the scene's", "replay_gist", "--hand-xml {d}/h.xml --quiet --json {d}/o.json",
     {"h.xml": HAND.replace("<worldbody>", '<worldbody><camera name="closeup"/>', 1)},  # 'unexpected ...'
     "h.xml", "names camera 'closeup' as the scene does"),
]  # fmt: skip

SWEEP_CASES = [
    # -- sweep configs and results: `sweep.py` (the [sweep] extra)
    ("sweep demo without truth", "{d}/s.toml --out {d}/r.parquet --no-progress",  # failed at the first cell
     {"s.toml": '[axes]\ndemos = ["r.csv"]\ncap_diameters_mm = [55]\n', "r.csv": DEMO.read_text()},
     "r.csv", "has no r.truth.json beside it"),
    ("sweep hand not a hand", "{d}/s.toml --out {d}/r.parquet --no-progress",  # left r.parquet and its lock
     {"s.toml": '[axes]\nhands = ["h.xml"]\ncap_diameters_mm = [55]\n',
      "h.xml": '<mujoco><worldbody><body name="b"><geom size=".1"/></body></worldbody></mujoco>'},
     "h.xml", "has no body rh_palm"),
    ("results of another type", "--report {d}/r.parquet",  # 'unexpected ValueError'
     {"r.parquet": lambda d: _results(lambda t, pa: t.set_column(
         t.column_names.index("rotation_deg"), "rotation_deg", pa.array(["x"] * t.num_rows)))},
     "r.parquet", "column rotation_deg holds string"),
    ("empty baseline", f"{GATE} --compare {{d}}/r.parquet --no-progress",  # passed every sweep
     {"r.parquet": lambda d: _results(lambda t, pa: t.slice(0, 0))},
     "r.parquet", "no finished cell, nothing to compare against"),
]  # fmt: skip


def _results(change: Callable) -> bytes:
    """The gate's baseline results with their table changed by `change(table, pyarrow)`."""
    pa = pytest.importorskip("pyarrow", reason="the [sweep] extra (pyarrow) is not installed")
    pq = pytest.importorskip("pyarrow.parquet")
    stream = io.BytesIO()
    pq.write_table(change(pq.read_table(BASELINE), pa), stream)
    return stream.getvalue()


def fails_on_file(command: str, argv: str, files: dict, bad: str, words: str, folder: Path, capsys) -> None:
    """Write `files` (paths under `folder`) and run `command`: exit 2, one line naming `bad` with
    `words`, and nothing written or changed in `folder` or the working folder."""
    for name, content in files.items():
        content = content(folder) if callable(content) else content
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_bytes(content if isinstance(content, bytes) else content.encode())
    capsys.readouterr()  # what making the files printed
    before, here = snapshot(folder), sorted(Path.cwd().iterdir())
    prog = "gist-sim" if command == "gist-sim" else f"{command}.py"
    code = call(runner(command), argv.format(d=folder).split(), prog)
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith("error: ") and "unexpected" not in err, err
    assert str(folder / bad) in err and words in err, err
    assert snapshot(folder) == before and sorted(Path.cwd().iterdir()) == here  # no output, no MUJOCO_LOG.TXT
    assert sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file()) == sorted(files)


@pytest.mark.parametrize(("command", "argv", "files", "bad", "words"), [c[1:] for c in CASES],
                         ids=[c[0] for c in CASES])  # fmt: skip
def test_a_damaged_file_is_one_line_naming_it(
    command: str, argv: str, files: dict, bad: str, words: str, tmp_path: Path, capsys
) -> None:
    fails_on_file(command, argv, files, bad, words, tmp_path, capsys)


@pytest.mark.parametrize(("argv", "files", "bad", "words"), [c[1:] for c in SWEEP_CASES],
                         ids=[c[0] for c in SWEEP_CASES])  # fmt: skip
def test_a_damaged_sweep_file_is_one_line_and_leaves_no_results(
    argv: str, files: dict, bad: str, words: str, tmp_path: Path, capsys
) -> None:
    pytest.importorskip("pyarrow", reason="the [sweep] extra (pyarrow) is not installed")
    fails_on_file("sweep", argv, files, bad, words, tmp_path, capsys)


DBKS = "shared/glove-real/dbks_hbrs_grasp2014"
RECORDING, ANNOTATION = "r_01_11_ex03-rad-004-grasp-su04.txt", "01_11_ex03-rad-004-grasp-su04_annot-.txt"
EVALUATE = "evaluate {d}/demos --json {d}/e.json --quiet"


@pytest.mark.parametrize(
    ("command", "argv", "name", "content", "words"),
    [
        # read with Path.read_text and drawn: 'unexpected RuntimeError: ... raster overflow'
        ("plot_real_gist", f"--recording {DBKS.removeprefix('shared/')}/{RECORDING} -o {{d}}/g.png",
         ANNOTATION, b"1 24 .rest\n25 99999 reach\n", "line 2: expected 'FIRST LAST NAME' with frames 1 <="),
        ("gist-sim", EVALUATE, ANNOTATION, b"\xff\xfe", "not UTF-8 text"),  # UnicodeDecodeError
        ("gist-sim", EVALUATE, "00_calib-rad-su01.txt", b"", "the file is empty"),  # np.loadtxt: IndexError
    ],
    ids=["plot_real_gist annotation beyond", "evaluate annotation not UTF-8", "evaluate real file empty"],
)  # fmt: skip
def test_a_damaged_real_recording_is_one_line_naming_it(
    shared: Path, command: str, argv: str, name: str, content: bytes, words: str, tmp_path: Path, capsys,
    monkeypatch: pytest.MonkeyPatch,
) -> None:  # fmt: skip
    """The real recordings of ../shared: GIST_SIM_SHARED points at a copy with one file damaged."""
    files = {f"{DBKS}/{kept}": (shared / DBKS.removeprefix("shared/") / kept).read_bytes()
             for kept in (RECORDING, ANNOTATION)}  # fmt: skip
    files |= {f"{DBKS}/{name}": content, **{f"demos/{p.name}": p.read_bytes() for p in (DEMO, TRUTH)}}
    monkeypatch.setenv("GIST_SIM_SHARED", str(tmp_path / "shared"))
    fails_on_file(command, argv, files, f"{DBKS}/{name}", words, tmp_path, capsys)
