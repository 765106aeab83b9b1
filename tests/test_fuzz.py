"""Fuzzing every reader and loader: garbage bytes, mutated valid files, valid JSON with hostile fields.

Each example must give a valid result or a `GistSimError` (subclasses included), never another
exception, and must leave the folder as it was (no file written). Hypothesis runs
derandomized with no example database, so the run is repeatable and leaves no `.hypothesis/`.
"""

from __future__ import annotations

import copy
import io
import json
import math
import shutil
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import scipy.io
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gist_sim import demo, glove, refine, replay
from gist_sim.errors import GistSimError
from gist_sim.gist import ActionGist, extract
from gist_sim.glove import (
    CYBERGLOVE3_JOINTS,
    CYBERGLOVE_CHANNELS,
    FINGERS,
    MANUS_CHANNELS,
    MANUS_TIME,
    VMG30_COLUMNS,
    GloveRecording,
)
from gist_sim.paths import DATA_DIR
from gist_sim.policy import StepMagnitudes

FUZZ = settings(
    max_examples=150,
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=[
        HealthCheck.too_slow,
        HealthCheck.data_too_large,
        HealthCheck.function_scoped_fixture,
    ],
)

N_FRAMES = 40


def _values(n: int, columns: int, lo: float = 0.1, hi: float = 1.2) -> np.ndarray:
    rng = np.random.default_rng(1)
    return np.round(np.cumsum(rng.uniform(-0.05, 0.05, size=(n, columns)), axis=0) + (lo + hi) / 2, 4)


def _rows(table: np.ndarray, delimiter: str) -> str:
    return "\n".join(delimiter.join(map(repr, row)) for row in table.tolist()) + "\n"


def _npz_bytes(recording: GloveRecording) -> bytes:
    stream = io.BytesIO()
    channels, units = np.array(recording.channels), np.array(recording.units)
    np.savez(stream, values=recording.values, rate_hz=recording.rate_hz, channels=channels, units=units)
    return stream.getvalue()


def _mat_bytes(values: np.ndarray) -> bytes:
    stream = io.BytesIO()
    scipy.io.savemat(stream, {"glove": values})
    return stream.getvalue()


def _seed_recordings() -> dict[str, bytes]:
    """One small valid file per glove format, as bytes."""
    raw = np.round(_values(N_FRAMES, 22) * 100)
    time_s = np.arange(N_FRAMES) / 100
    with tempfile.TemporaryDirectory() as scratch:
        cyberglove = glove.save_csv(
            GloveRecording(raw, 100.0, CYBERGLOVE_CHANNELS, "raw"), Path(scratch) / "r.csv"
        )
        cyberglove_csv = cyberglove.read_bytes()
    clock = np.column_stack(
        [np.full((N_FRAMES, 3), (2014, 1, 1)), np.zeros((N_FRAMES, 2)), time_s, np.ones(N_FRAMES)]
    )
    manus = (
        ",".join((MANUS_TIME, *MANUS_CHANNELS))
        + "\n"
        + _rows(np.column_stack([time_s * 1000, _values(N_FRAMES, len(MANUS_CHANNELS)) * 50]), ",")
    )
    dump = np.vstack([-_values(N_FRAMES, len(CYBERGLOVE3_JOINTS)).T, 736000 + time_s / 86400])
    vmg = np.column_stack([np.arange(N_FRAMES), time_s, np.round(_values(N_FRAMES, VMG30_COLUMNS - 2) * 400)])
    return {
        "cyberglove-csv": cyberglove_csv,
        "npz": _npz_bytes(GloveRecording(raw, 100.0, CYBERGLOVE_CHANNELS, "raw")),
        "dbks": _rows(np.column_stack([clock, -_values(N_FRAMES, 23)]), " ").encode(),
        "manus-csv": manus.encode(),
        "ninapro-mat": _mat_bytes(raw),
        "cyberglove3-csv": _rows(np.column_stack([np.zeros(len(dump)), dump]), ",").encode(),
        "vmg30": _rows(vmg, ",").encode(),
    }


def _seed_gist() -> dict:
    raw = np.round(_values(120, 22) * 100)
    return extract(GloveRecording(raw, 100.0, CYBERGLOVE_CHANNELS, "raw"), sigma=2.0).to_dict()


SEEDS = _seed_recordings()
GIST = _seed_gist()
REFINED = json.loads((DATA_DIR / "refined" / "cap1.json").read_text())
MAGNITUDES = REFINED["magnitudes"]
CHANNEL_MAP = {
    finger: [[c.index, int(c.sign)] for c in slots] for finger, slots in glove.CYBERGLOVE_MAP.items()
}
DEMO = DATA_DIR / "demos" / "cap1_trial1.csv"
TRUTH = json.loads(demo.truth_path(DEMO).read_text())


def test_the_seeds_are_valid(tmp_path: Path) -> None:
    """Each fuzzer starts from a file its reader accepts, so mutations probe the checks, not the parser."""
    for fmt, data in SEEDS.items():
        (tmp_path / fmt).write_bytes(data)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", glove.GloveDataWarning)
            assert glove.load(tmp_path / fmt, format=fmt).n_frames == N_FRAMES, fmt
            assert glove.detect_format(tmp_path / fmt) == fmt
    assert ActionGist.from_dict(GIST).n_frames == 120
    assert StepMagnitudes.from_dict(MAGNITUDES).quanta.sum() > 0
    assert glove.load_channel_map(_json(tmp_path / "map.json", CHANNEL_MAP)) == glove.CYBERGLOVE_MAP


# ---------------------------------------------------------------------------------------------
# Running a reader on one input


def _json(path: Path, doc: object) -> Path:
    path.write_text(json.dumps(doc))
    return path


def _outcome(read: Callable[[], object], folder: Path) -> None:
    """The property: a valid result (`_check_valid`) or a one-line GistSimError, and no new file
    in `folder`."""
    before = sorted(folder.iterdir())
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = read()
    except GistSimError as error:
        assert "\n" not in str(error)
    else:
        _check_valid(result)
    assert sorted(folder.iterdir()) == before


def _check_valid(result: object) -> None:
    """What a reader may return: a recording of >= 2 finite frames at a positive rate, a channel
    map of four signed channels per finger, a gist whose labels are motions 1-9 on every frame
    (others, e.g. magnitudes, are checked by their own constructors)."""
    if isinstance(result, GloveRecording):
        assert result.n_frames >= 2 and np.isfinite(result.values).all() and result.rate_hz > 0
    elif isinstance(result, ActionGist):
        for finger in result.fingers.values():
            assert len(finger.labels) == result.n_frames
            assert set(np.unique(finger.labels)) <= set(range(1, 10))
    elif isinstance(result, dict):  # a channel map
        assert set(result) == set(FINGERS)
        for channels in result.values():
            assert len(channels) == 4 and all(c.index >= 0 and c.sign in (1.0, -1.0) for c in channels)


def _fresh(folder: Path) -> Path:
    """An empty subfolder per example (`tmp_path` is shared by all of a test's examples)."""
    return Path(tempfile.mkdtemp(dir=folder))


# ---------------------------------------------------------------------------------------------
# Mutations


@st.composite
def mutated_bytes(draw: st.DrawFn, seed: bytes) -> bytes:
    """`seed` with a few byte flips, deletions, insertions or a truncation."""
    data = bytearray(seed)
    for _ in range(draw(st.integers(1, 4))):
        if not data:
            break
        at = draw(st.integers(0, len(data) - 1))
        kind = draw(st.sampled_from(["flip", "delete", "insert", "truncate", "digits"]))
        if kind == "flip":
            data[at] ^= draw(st.integers(1, 255))
        elif kind == "delete":
            del data[at : at + draw(st.integers(1, 64))]
        elif kind == "insert":
            data[at:at] = draw(st.binary(min_size=1, max_size=32))
        elif kind == "truncate":
            del data[at:]
        else:  # a hostile number where a value was
            data[at:at] = draw(st.sampled_from([b"nan", b"inf", b"-1e308", b"1e999", b"9" * 400, b"-", b","]))
    return bytes(data)


HOSTILE = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 1e300, 1e-300, -1, 0, 2.5, -0.5,
                     10**18, True, False, None, "", "x", [], {}, [[[[[]]]]], {"a": {"b": {}}}, [1, 2, 3],
                     [9, 0, 1e12]]),
    st.integers(-(10**20), 10**20),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
)  # fmt: skip


def _paths(doc: object, prefix: tuple = ()) -> list[tuple]:
    """Every path into a JSON document (keys and list indices)."""
    found = [prefix]
    if isinstance(doc, dict):
        for key, value in doc.items():
            found += _paths(value, (*prefix, key))
    elif isinstance(doc, list):
        for index, value in enumerate(doc[:6]):  # the first few items are enough
            found += _paths(value, (*prefix, index))
    return found


@st.composite
def mutated_json(draw: st.DrawFn, seed: object) -> object:
    """`seed` with 1-3 fields replaced by hostile values, deleted, or wrapped in a list."""
    doc = copy.deepcopy(seed)
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(doc)[1:]  # not the root: whole-document garbage has its own branch
        if not paths:
            return doc
        path = draw(st.sampled_from(paths))
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        kind = draw(st.sampled_from(["replace", "replace", "delete", "wrap"]))
        if kind == "delete" and isinstance(parent, dict):
            del parent[path[-1]]
        elif kind == "wrap":
            parent[path[-1]] = [parent[path[-1]]]
        else:  # a copy: HOSTILE's lists and dicts are shared between examples
            parent[path[-1]] = copy.deepcopy(draw(HOSTILE))
    return doc


def _text(doc: object) -> bytes:
    return json.dumps(doc).encode()


@st.composite
def json_inputs(draw: st.DrawFn, seed: object) -> bytes:
    """Structured-but-wrong documents (most examples), mutated serialisations and garbage."""
    kind = draw(st.integers(0, 5))
    if kind == 4:
        return draw(mutated_bytes(_text(seed)))
    if kind == 5:
        return draw(st.binary(max_size=300))
    return _text(draw(mutated_json(seed)))


GOOD_VALUES = np.round(_values(N_FRAMES, 22) * 100)

#: Arrays that a recording's 'values' (or a .mat 'glove') must not be, and some it may be.
ARRAYS = st.sampled_from([
    GOOD_VALUES, GOOD_VALUES.astype(np.int16), GOOD_VALUES > 100, GOOD_VALUES[:1], GOOD_VALUES[:, :5],
    GOOD_VALUES[:, 0], GOOD_VALUES[None], GOOD_VALUES * (1 + 1j), np.full((N_FRAMES, 22), np.nan),
    np.where(GOOD_VALUES > 120, 1e308, GOOD_VALUES), -GOOD_VALUES * 1e12, np.zeros((0, 22)),
    GOOD_VALUES.astype(str), np.array([["x"] * 22] * 3, dtype=object), np.zeros((3, 22), dtype=[("a", "f8")]),
])  # fmt: skip


@st.composite
def npz_fields(draw: st.DrawFn) -> bytes:
    """An npz with hostile fields: values, rate_hz, units, channels, time_s."""
    arrays: dict[str, object] = {"values": draw(ARRAYS)}
    for name, strategy in (
        ("rate_hz", HOSTILE.filter(lambda v: not isinstance(v, dict))),
        ("units", st.one_of(st.sampled_from(glove.UNITS), st.text(max_size=10), HOSTILE.filter(np.isscalar))),
        ("channels", st.one_of(st.just(list(CYBERGLOVE_CHANNELS)), st.lists(st.text(max_size=5)))),
        ("time_s", st.sampled_from([np.arange(N_FRAMES) / 100.0, np.arange(N_FRAMES)[::-1] * 1.0,
                                    np.full(N_FRAMES, np.inf), np.zeros(N_FRAMES), np.arange(3.0)])),
    ):  # fmt: skip
        if draw(st.booleans()):
            arrays[name] = draw(strategy)
    stream = io.BytesIO()
    try:
        np.savez(stream, **arrays)
    except (TypeError, ValueError, OverflowError):  # numpy cannot store this value at all
        return SEEDS["npz"]
    return stream.getvalue()


@st.composite
def mat_fields(draw: st.DrawFn) -> bytes:
    """A .mat whose 'glove' (or its absence) is hostile."""
    variables: dict[str, object] = {"emg": np.zeros((2, 2))}
    if draw(st.booleans()):
        variables["glove"] = draw(st.one_of(ARRAYS, st.just("text"), st.just({"a": GOOD_VALUES})))
    stream = io.BytesIO()
    try:
        scipy.io.savemat(stream, variables)
    except (TypeError, ValueError):  # scipy cannot store this value at all
        return SEEDS["ninapro-mat"]
    return stream.getvalue()


# ---------------------------------------------------------------------------------------------
# The fuzz tests, one per reader


def _fuzz_recording(tmp_path: Path, fmt: str, data: st.DataObject) -> None:
    sub = _fresh(tmp_path)
    content = data.draw(st.one_of(mutated_bytes(SEEDS[fmt]), st.binary(max_size=400)), label="content")
    path = sub / f"recording.{fmt}"
    path.write_bytes(content)
    forced = data.draw(st.booleans(), label="format given")
    _outcome(lambda: glove.load(path, format=fmt if forced else None), sub)


@pytest.mark.parametrize("fmt", sorted(set(SEEDS) - {"ninapro-mat"}))
@FUZZ
@given(data=st.data())
def test_glove_readers(tmp_path: Path, fmt: str, data: st.DataObject) -> None:
    _fuzz_recording(tmp_path, fmt, data)


@settings(FUZZ, max_examples=40)  # each .mat is parsed in a child process (about 0.3 s)
@given(data=st.data())
def test_matlab_reader(tmp_path: Path, data: st.DataObject) -> None:
    _fuzz_recording(tmp_path, "ninapro-mat", data)


@settings(FUZZ, max_examples=100)
@given(content=st.one_of(npz_fields(), mat_fields()))
def test_binary_recordings_with_hostile_fields(tmp_path: Path, content: bytes) -> None:
    sub = _fresh(tmp_path)
    (sub / "recording").write_bytes(content)
    _outcome(lambda: glove.load(sub / "recording"), sub)


@FUZZ
@given(content=json_inputs(CHANNEL_MAP))
def test_channel_map(tmp_path: Path, content: bytes) -> None:
    sub = _fresh(tmp_path)
    (sub / "map.json").write_bytes(content)
    _outcome(lambda: glove.load_channel_map(sub / "map.json"), sub)


@FUZZ
@given(content=json_inputs(GIST))
def test_gist_loader(tmp_path: Path, content: bytes) -> None:
    sub = _fresh(tmp_path)
    (sub / "gist.json").write_bytes(content)
    _outcome(lambda: ActionGist.load(sub / "gist.json"), sub)


@FUZZ
@given(content=json_inputs(MAGNITUDES))
def test_magnitudes_loader(tmp_path: Path, content: bytes) -> None:
    sub = _fresh(tmp_path)
    (sub / "m.json").write_bytes(content)
    _outcome(lambda: StepMagnitudes.load(sub / "m.json"), sub)


@FUZZ
@given(content=json_inputs(REFINED), through_replay=st.booleans())
def test_refined_record_readers(tmp_path: Path, content: bytes, through_replay: bool) -> None:
    sub = _fresh(tmp_path)
    (sub / "cap1.json").write_bytes(content)
    read = replay.read_magnitudes if through_replay else refine.load_refined
    _outcome(lambda: read(sub / "cap1.json"), sub)


@settings(FUZZ, max_examples=60)
@given(content=json_inputs(TRUTH))
def test_demo_truth(tmp_path: Path, content: bytes) -> None:
    sub = _fresh(tmp_path)
    csv_path = Path(shutil.copy(DEMO, sub / DEMO.name))
    demo.truth_path(csv_path).write_bytes(content)
    _outcome(lambda: demo.load_demo(csv_path), sub)
