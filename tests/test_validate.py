"""The validation layer (gist_sim.validate) and every malformed input the issue lists.

`MALFORMED` holds one builder per distinct case: it writes the bad input under a temporary
folder and returns the call that reads it. Each must fail with a one-line `GistSimError`
whose message names the problem, without hanging, crashing or writing a file.
"""

from __future__ import annotations

import io
import json
import os
import shutil
import threading
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import scipy.io
import scipy.sparse

from gist_sim import demo, glove, refine, replay, validate
from gist_sim.errors import GistSimError
from gist_sim.gist import ActionGist, extract
from gist_sim.glove import CYBERGLOVE_CHANNELS, GloveDataError, GloveRecording
from gist_sim.paths import DATA_DIR
from gist_sim.policy import PolicyTiming, StepMagnitudes

REFINED = DATA_DIR / "refined" / "cap1.json"
DEMO = DATA_DIR / "demos" / "cap1_trial1.csv"


def ramp(n: int = 60) -> np.ndarray:
    """Raw counts that change on every frame."""
    rng = np.random.default_rng(0)
    return (100 + np.cumsum(rng.integers(1, 3, size=(n, 22)), axis=0) % 100).astype(float)


def extreme() -> np.ndarray:
    """`ramp()` with +-1e308 on neighbouring frames: their difference overflows to inf."""
    values = ramp()
    values[30:32, 5] = (1e308, -1e308)
    return values


def good_recording() -> GloveRecording:
    return GloveRecording(ramp(), 100.0, CYBERGLOVE_CHANNELS, "raw", source="rec.csv")


def write_json(path: Path, doc: object) -> Path:
    path.write_text(json.dumps(doc))
    return path


def gist_doc() -> dict:
    return extract(good_recording()).to_dict()


def refined_doc() -> dict:
    return json.loads(REFINED.read_text())


def npz(path: Path, **arrays: object) -> Path:
    with path.open("wb") as stream:
        np.savez(stream, **arrays)
    return path


def npz_declaring(path: Path, shape: tuple[int, ...]) -> Path:
    """A tiny npz whose 'values' header declares `shape` but holds no data."""
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False, "shape": shape})
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("values.npy", header.getvalue())
    return path


def csv(path: Path, values: np.ndarray) -> Path:
    lines = ["time_s," + ",".join(CYBERGLOVE_CHANNELS)]
    lines += [f"{i / 100},{','.join(map(repr, row))}" for i, row in enumerate(values.tolist())]
    path.write_text("\n".join(lines) + "\n")
    return path


def mutated(doc: dict, dotted: str, value: object) -> dict:
    """`doc` with the field at the dotted path set to `value` (deleted when value is ...)."""
    *parents, last = dotted.split(".")
    node = doc
    for key in parents:
        node = node[int(key)] if isinstance(node, list) else node[key]
    if value is ...:
        del node[last]
    elif isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value
    return doc


def gist_file(tmp: Path, dotted: str, value: object) -> Callable[[], object]:
    path = write_json(tmp / "bad.json", mutated(gist_doc(), dotted, value))
    return lambda: ActionGist.load(path)


def refined_file(tmp: Path, dotted: str, value: object, without: str | None = None) -> Callable[[], object]:
    doc = mutated(refined_doc(), dotted, value)
    path = write_json(tmp / "refined.json", doc if without is None else mutated(doc, without, ...))
    return lambda: replay.read_magnitudes(path)


def magnitudes_file(
    tmp: Path, group_deg: object, quantum: object = 0.5, unit: str = "travel_deg"
) -> Callable[[], object]:
    table = {f: {g: 20.0 for g in ("flexion", "v3", "v4")} for f in glove.FINGERS}
    table["thumb"]["v3"] = group_deg
    path = write_json(tmp / "m.json", {"quantum_deg": quantum, unit: table})
    return lambda: StepMagnitudes.load(path)


def truth_file(tmp: Path, dotted: str, value: object) -> Callable[[], object]:
    csv_path = Path(shutil.copy(DEMO, tmp / DEMO.name))
    truth = json.loads(demo.truth_path(DEMO).read_text())
    write_json(demo.truth_path(csv_path), mutated(truth, dotted, value))
    return lambda: demo.load_demo(csv_path)


def fifo(tmp: Path) -> Callable[[], object]:
    os.mkfifo(tmp / "pipe.csv")
    return lambda: glove.load(tmp / "pipe.csv")


def mat(tmp: Path, value: object) -> Callable[[], object]:
    scipy.io.savemat(tmp / "g.mat", {"glove": value})
    return lambda: glove.load(tmp / "g.mat")


def loading(path: Path, **options: object) -> Callable[[], object]:
    return lambda: glove.load(path, **options)


def mat_bad_type_tag(tmp: Path) -> Callable[[], object]:
    """A .mat whose 'glove' data element has type tag 8 (unassigned): scipy's parser segfaults on it."""
    stream = io.BytesIO()
    scipy.io.savemat(stream, {"glove": ramp()})
    data_tag = (9).to_bytes(4, "little") + (ramp().size * 8).to_bytes(4, "little")  # miDOUBLE, nbytes
    (tmp / "g.mat").write_bytes(stream.getvalue().replace(data_tag, b"\x08" + data_tag[1:], 1))
    return lambda: glove.load(tmp / "g.mat")


def extract_with(**params: object) -> Callable[[Path], Callable[[], object]]:
    return lambda tmp: lambda: extract(good_recording(), **params)


def huge_int_gist(tmp: Path) -> Callable[[], object]:
    text = json.dumps(gist_doc()).replace('"n_frames": 60', '"n_frames": ' + "9" * 5000)
    (tmp / "bad.json").write_text(text)
    return lambda: ActionGist.load(tmp / "bad.json")


def nested_gist(tmp: Path) -> Callable[[], object]:
    (tmp / "bad.json").write_text("[" * 100_000 + "]" * 100_000)
    return lambda: ActionGist.load(tmp / "bad.json")


def truncated_npz(tmp: Path) -> Callable[[], object]:
    path = glove.save_npz(good_recording(), tmp / "r.npz")
    path.write_bytes(path.read_bytes()[:300])
    return lambda: glove.load(path)


def hand_built(rate_hz: float, values: np.ndarray | None = None) -> Callable[[Path], Callable[[], object]]:
    values = ramp() if values is None else values
    return lambda tmp: lambda: extract(GloveRecording(values, rate_hz, CYBERGLOVE_CHANNELS, "raw"))


#: Every distinct malformed input: (id, builder(tmp) -> call, message fragment).
MALFORMED: list[tuple[str, Callable[[Path], Callable[[], object]], str]] = [
    ("fifo", fifo, "is a FIFO"),
    ("dev-zero-recording", lambda tmp: lambda: glove.load("/dev/zero"), "is a character device"),
    ("dev-zero-gist", lambda tmp: lambda: ActionGist.load("/dev/zero"), "is a character device"),
    ("dev-zero-map", lambda tmp: lambda: glove.load_channel_map("/dev/zero"), "is a character device"),
    ("map-is-folder", lambda tmp: lambda: glove.load_channel_map(tmp), "is a folder"),
    ("recording-is-folder", lambda tmp: lambda: glove.load(tmp, format="cyberglove-csv"), "is a folder"),
    ("npz-declares-1e11-frames", lambda tmp: loading(npz_declaring(tmp / "r.npz", (10**11, 22))),
     "declares shape (100000000000, 22)"),
    ("npz-pickle", lambda tmp: loading(npz(tmp / "r.npz", values=np.array([[None] * 22] * 3))),
     "'values' holds object"),
    ("npz-truncated", truncated_npz, "not a readable .npz archive"),
    ("npz-rate-negative", lambda tmp: loading(npz(tmp / "r.npz", values=ramp(), rate_hz=-100.0)),
     "'rate_hz' must be >= 0.1 Hz, got -100.0"),
    ("npz-rate-zero", lambda tmp: loading(npz(tmp / "r.npz", values=ramp(), rate_hz=0.0)),
     "'rate_hz' must be >= 0.1 Hz, got 0.0"),
    ("npz-units-furlongs", lambda tmp: loading(npz(tmp / "r.npz", values=ramp(), units="furlongs")),
     "'units' must be one of 'raw', 'rad', 'deg', got 'furlongs'"),
    ("npz-complex", lambda tmp: loading(npz(tmp / "r.npz", values=ramp() * (1 + 1j))),
     "'values' holds complex128"),
    ("mat-string", lambda tmp: mat(tmp, "not numbers"), "it must be a dense 2-D numeric matrix"),
    ("mat-cell", lambda tmp: mat(tmp, np.array([[np.zeros(3), "x"]], dtype=object)), "cell"),
    ("mat-struct", lambda tmp: mat(tmp, {"a": np.zeros((3, 22))}), "struct"),
    ("mat-sparse", lambda tmp: mat(tmp, scipy.sparse.csr_matrix(np.ones((5, 22)))), "sparse"),
    ("mat-invalid-type-tag", mat_bad_type_tag, "not a readable MATLAB file (scipy's reader died"),
    ("csv-1e308", lambda tmp: loading(csv(tmp / "r.csv", extreme())),
     "values must be finite and within +-1e+09"),
    ("rate-inf", lambda tmp: loading(csv(tmp / "r.csv", ramp()), rate_hz=float("inf")),
     "the frame rate (--rate) must be a finite number"),
    ("recording-rate-zero", hand_built(0.0), "rate_hz must be >= 0.1 Hz, got 0.0"),
    ("recording-rate-nan", hand_built(float("nan")), "rate_hz must be a finite number"),
    ("recording-values-1e308", hand_built(100.0, extreme()), "within +-1e+09"),
    ("gist-n-frames-1e12", lambda tmp: gist_file(tmp, "n_frames", 10**12), "n_frames must be a whole number"),
    ("gist-rate-zero", lambda tmp: gist_file(tmp, "rate_hz", 0), "rate_hz must be >= 0.1 Hz, got 0.0"),
    ("gist-rate-negative", lambda tmp: gist_file(tmp, "rate_hz", -100), "rate_hz must be >= 0.1"),
    ("gist-sigma-negative", lambda tmp: gist_file(tmp, "params.sigma", -5), "params.sigma must be > 0"),
    # a version-2 document records every parameter: one missing loaded as today's default
    ("gist-param-missing", lambda tmp: gist_file(tmp, "params.deadband", ...),
     "params: missing key 'deadband'"),
    ("gist-float-bound", lambda tmp: gist_file(tmp, "fingers.thumb.segments.0.2", 2.5), "got 2.5"),
    ("gist-true-motion", lambda tmp: gist_file(tmp, "fingers.thumb.segments.0.0", True), "got True"),
    ("gist-deep-nesting", nested_gist, "nested deeper"),
    ("gist-5000-digits", huge_int_gist, "5000 digits"),
    ("sigma-1e6", extract_with(sigma=1e6), "sigma must be <= 100"),
    ("eps-inf", extract_with(eps=float("inf")), "eps must be a finite number"),
    ("threshold-nan", extract_with(threshold=float("nan")), "threshold must be a finite number"),
    ("threshold-negative", extract_with(threshold=-1), "threshold must be > 0"),
    ("threshold-2", extract_with(threshold=2), "threshold must be <= 1"),
    ("threshold-inf", extract_with(threshold=float("inf")), "threshold must be a finite number"),
    ("deadband-nan", extract_with(deadband=float("nan")), "deadband must be a finite number"),
    ("window-2.5", extract_with(window=2.5), "window must be a whole number in [1, 10000000], got 2.5"),
    ("window-1e20", extract_with(window=1e20), "window must be a whole number"),
    ("magnitude-1e300", lambda tmp: magnitudes_file(tmp, 1e300), "thumb.v3 must be <= 1000 deg"),
    ("magnitudes-per-tick", lambda tmp: magnitudes_file(tmp, 0.5, 0.05, "degrees_per_tick"),
     "holds degrees per tick, the unit before travel per gist"),
    ("quantum-1e-300", lambda tmp: magnitudes_file(tmp, 0.5, 1e-300), "quantum_deg must be >= 0.0001"),
    ("magnitude-negative", lambda tmp: magnitudes_file(tmp, -0.5), "thumb.v3 must be >= 0"),
    ("magnitudes-binary", lambda tmp: (tmp / "m.json").write_bytes(b"\x89PNG\xff\xfe\x00") and (
        lambda: replay.read_magnitudes(tmp / "m.json")), "not UTF-8 text"),
    ("refined-no-magnitudes", lambda tmp: refined_file(tmp, "magnitudes", ...), "missing key 'magnitudes'"),
    ("refined-grasp-list", lambda tmp: refined_file(tmp, "grasp", [1.0, 2.0]), "grasp must be an object"),
    ("refined-travel-list", lambda tmp: refined_file(tmp, "magnitudes.travel_deg", [0.5]),
     "travel_deg must be an object"),
    ("refined-tip-gap-nan", lambda tmp: refined_file(tmp, "grasp.tip_gap_mm", float("nan")),
     "grasp.tip_gap_mm must be a finite number, got nan"),
    ("refined-squeeze-inf", lambda tmp: refined_file(tmp, "grasp.squeeze_mm", float("inf")),
     "grasp.squeeze_mm must be a finite number, got inf"),
    ("refined-hold-1e9", lambda tmp: refined_file(tmp, "timing.hold_s", 1e9),
     "timing.hold_s must be <= 60 s"),
    ("refined-tick-1e-9", lambda tmp: refined_file(tmp, "timing.tick_s", 1e-9),
     "timing.tick_s must be >= 0.0001"),
    ("refined-time-scale-1e9", lambda tmp: refined_file(tmp, "timing.time_scale", 1e9),
     "timing.time_scale must be <= 100"),
    ("refined-max-iterations-0", lambda tmp: refined_file(tmp, "grasp.max_iterations", 0),
     "grasp.max_iterations must be a whole number in [1, 10000], got 0"),
    ("refined-max-iterations-negative", lambda tmp: refined_file(tmp, "grasp.max_iterations", -1),
     "grasp.max_iterations must be a whole number"),
    ("refined-max-iterations-2.5", lambda tmp: refined_file(tmp, "grasp.max_iterations", 2.5),
     "grasp.max_iterations must be a whole number"),
    ("refined-newer-version", lambda tmp: refined_file(tmp, "version", 2),
     "version must be a whole number in [1, 1]"),
    ("refined-cap-9", lambda tmp: refined_file(tmp, "cap", 9), "cap must be a whole number in [1, 4]"),
    ("refined-100-mm", lambda tmp: refined_file(tmp, "cap_diameter_mm", 100),
     "cap_diameter_mm must be <= 80 mm"),
    # a record without its optional grasp is still a record: its timing is checked, not dropped
    ("refined-no-grasp-bad-timing", lambda tmp: refined_file(tmp, "timing.hold_s", 1e9, without="grasp"),
     "timing.hold_s must be <= 60 s"),
    ("truth-n-frames-1e12", lambda tmp: truth_file(tmp, "n_frames", 10**12),
     "n_frames must be a whole number"),
    ("truth-rate-nan", lambda tmp: truth_file(tmp, "rate_hz", float("nan")),
     "rate_hz must be a finite number"),
    ("truth-segment-strings", lambda tmp: truth_file(tmp, "fingers.thumb.0", ["9", "0", "98"]),
     "must be a whole number"),
]  # fmt: skip


@pytest.mark.parametrize(
    ("builder", "fragment"), [case[1:] for case in MALFORMED], ids=[c[0] for c in MALFORMED]
)
def test_malformed_input_is_one_line_error(
    tmp_path: Path, builder: Callable[[Path], Callable[[], object]], fragment: str
) -> None:
    call = builder(tmp_path)
    before = sorted(tmp_path.iterdir())
    outcome: list[BaseException | None] = []

    def attempt() -> None:
        try:
            call()
        except BaseException as error:  # noqa: BLE001 - the assertion below names it
            outcome.append(error)
        else:
            outcome.append(None)

    worker = threading.Thread(target=attempt, daemon=True)  # a FIFO must not hang the suite
    worker.start()
    worker.join(timeout=20)
    assert not worker.is_alive(), "the reader blocked"
    error = outcome[0]
    assert isinstance(error, GistSimError), f"{type(error).__name__}: {error}"
    assert fragment in str(error) and "\n" not in str(error)
    assert sorted(tmp_path.iterdir()) == before


# ---------------------------------------------------------------------------------------------
# The layer itself


def test_field_checkers_refuse_bools_non_finite_and_out_of_range() -> None:
    assert validate.number(2, "x", 0, 3) == 2.0 and validate.whole(4.0, "n", 0, 5) == 4
    for bad in (True, "1", None, float("nan"), float("inf"), 10**400):
        with pytest.raises(validate.InputError, match="x must be a finite number"):
            validate.number(bad, "x")
    with pytest.raises(validate.InputError, match=r"x must be > 0, got 0.0"):
        validate.number(0.0, "x", 0, 1, lo_open=True)
    with pytest.raises(validate.InputError, match=r"n must be a whole number in \[0, 5\], got True"):
        validate.whole(True, "n", 0, 5)
    with pytest.raises(validate.InputError, match="got 2.5"):
        validate.whole(2.5, "n", 0, 5)
    with pytest.raises(validate.InputError, match="f: missing key 'a', 'b'; add them"):
        validate.mapping({}, "f", ("a", "b"))
    with pytest.raises(validate.InputError, match="must have 3 items, got 2"):
        validate.sequence([1, 2], "s", 3)
    assert validate.each(validate.whole, [1, 2], "s", 0, 9) == (1, 2)
    with pytest.raises(validate.InputError, match=r"s\[1\] must be a whole number"):
        validate.each(validate.whole, [1, "2"], "s", 0, 9)


def test_from_fields_names_the_field_under_its_file() -> None:
    assert validate.from_fields(PolicyTiming, {"tick_s": 0.01}, "r.json: timing") == PolicyTiming(tick_s=0.01)
    with pytest.raises(validate.InputError, match=r"r\.json: timing\.hold_s must be >= 0 s, got -1\.0"):
        validate.from_fields(PolicyTiming, {"hold_s": -1.0}, "r.json: timing")
    with pytest.raises(validate.InputError, match="unknown field 'tick'; the fields are tick_s, time_scale"):
        validate.from_fields(PolicyTiming, {"tick": 0.01}, "r.json: timing")


def test_json_limits(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = write_json(tmp_path / "d.json", {"a": [[[1]]]})
    assert validate.read_json(path, "test file") == {"a": [[[1]]]}
    deep = tmp_path / "deep.json"
    deep.write_text("[" * (validate.MAX_JSON_DEPTH + 1) + "]" * (validate.MAX_JSON_DEPTH + 1))
    with pytest.raises(validate.InputError, match=f"nested deeper than {validate.MAX_JSON_DEPTH} levels"):
        validate.read_json(deep, "test file")
    monkeypatch.setattr(validate, "MAX_JSON_BYTES", 10)
    with pytest.raises(validate.InputError, match="at most 10"):
        validate.read_json(path, "test file")


def test_unreadable_file_is_one_line(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = write_json(tmp_path / "d.json", {})

    def denied(*_: object) -> int:
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(os, "open", denied)  # root ignores chmod, so refuse the open itself
    with pytest.raises(GistSimError, match=r"d\.json: cannot read gist file \(Permission denied\)$"):
        ActionGist.load(path)


def test_recording_line_length_is_bounded(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = csv(tmp_path / "r.csv", ramp())
    monkeypatch.setattr(glove.text, "MAX_LINE_CHARS", 100)
    with pytest.raises(GloveDataError, match="line 1: .* characters; a recording line may have at most 100"):
        glove.load(path)


def test_valid_files_still_load(tmp_path: Path) -> None:
    """The layer refuses only what is wrong: the committed files and round trips pass."""
    for cap in (1, 2, 3, 4):
        policy = refine.load_refined(DATA_DIR / "refined" / f"cap{cap}.json")
        assert policy.timing == PolicyTiming(**policy.record["timing"])
    recording = good_recording()
    gist = extract(recording)
    gist.save(tmp_path / "g.json")
    assert ActionGist.load(tmp_path / "g.json").fingers == gist.fingers
    np.testing.assert_array_equal(
        glove.load(glove.save_npz(recording, tmp_path / "r.npz")).values, recording.values
    )
    assert demo.load_demo(DEMO).truth.n_frames == 628


def test_magnitudes_lattice_is_bounded() -> None:
    with pytest.raises(GistSimError, match="a group may travel at most 1000 deg"):
        StepMagnitudes.uniform(10**6)
    with pytest.raises(GistSimError, match="quantum_deg must be >= 0.0001"):
        StepMagnitudes.uniform(1, quantum_deg=1e-300)
