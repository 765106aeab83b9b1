"""Glove readers: every format on small fixtures made here, every error path, the warnings,
the --map JSON, and every real recording in ../shared/glove-real."""

from __future__ import annotations

import json
import re
import warnings
from pathlib import Path

import numpy as np
import pytest
import scipy.io

from gist_sim import glove
from gist_sim.glove import (
    CYBERGLOVE_CHANNELS,
    CYBERGLOVE_MAP,
    DBKS_CHANNELS,
    FINGERS,
    MANUS_CHANNELS,
    VMG30_SENSORS,
    GloveDataError,
    GloveDataWarning,
    GloveRecording,
    SignedChannel,
)
from gist_sim.glove.dbks import annotation_path, read_dbks_annotation

HEADER = "time_s," + ",".join(CYBERGLOVE_CHANNELS)


def recording(values: np.ndarray, units: str = "raw", rate_hz: float = 150.0) -> GloveRecording:
    return GloveRecording(values, rate_hz, CYBERGLOVE_CHANNELS, units)


def ramp(n: int = 40, seed: int = 0) -> np.ndarray:
    """Raw counts that change on every frame (no repeats, no saturation)."""
    rng = np.random.default_rng(seed)
    return (100 + np.cumsum(rng.integers(1, 3, size=(n, 22)), axis=0) % 100).astype(float)


def load_quietly(path: Path, **kwargs) -> tuple[GloveRecording, list[str]]:
    """Load and return the warning messages (with the file name cut off)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = glove.load(path, **kwargs)
    messages = [str(w.message) for w in caught if issubclass(w.category, GloveDataWarning)]
    return result, [m.removeprefix(f"{path}: ") for m in messages]


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def csv_text(rows: list[str]) -> str:
    return "\n".join([HEADER, *rows]) + "\n"


def row(t: float, values: list[object]) -> str:
    return ",".join([repr(t), *map(str, values)])


# --- cyberglove-csv ---------------------------------------------------------------------------


def test_raw_csv_round_trip_writes_integers(tmp_path: Path) -> None:
    original = recording(ramp())
    path = glove.save_csv(original, tmp_path / "raw.csv")
    lines = path.read_text().splitlines()
    assert lines[0] == HEADER
    assert "." not in lines[1].split(",", 1)[1]  # counts as integers, time aside
    loaded, messages = load_quietly(path)
    assert messages == []
    assert loaded.format == "cyberglove-csv" and loaded.units == "raw"
    np.testing.assert_array_equal(loaded.values, original.values)
    assert loaded.rate_hz == pytest.approx(150.0)
    assert loaded.channel_map == CYBERGLOVE_MAP


@pytest.mark.parametrize(("units", "scale"), [("rad", 1.0), ("deg", 90.0)])
def test_angle_csv_round_trip_is_exact(tmp_path: Path, units: str, scale: float) -> None:
    values = np.random.default_rng(1).normal(size=(30, 22)) * scale
    original = GloveRecording(values, 62.5, CYBERGLOVE_CHANNELS, units, time_s=np.arange(30) / 62.5)
    loaded, _ = load_quietly(glove.save_csv(original, tmp_path / f"{units}.csv"))
    assert loaded.units == units
    np.testing.assert_array_equal(loaded.values, values)
    np.testing.assert_array_equal(loaded.time_s, original.time_s)
    assert loaded.rate_hz == pytest.approx(62.5)


def test_csv_without_time_uses_the_default_or_given_rate(tmp_path: Path) -> None:
    body = [",".join(str(v) for v in r) for r in ramp(5).astype(int).tolist()]
    path = write(tmp_path / "notime.csv", "\n".join([",".join(CYBERGLOVE_CHANNELS), *body]))
    with pytest.warns(glove.GloveDataWarning, match="no frame rate or timestamps in the file; read at 100"):
        defaulted = glove.load(path)
    assert defaulted.rate_hz == glove.DEFAULT_RATE_HZ and defaulted.time_s is None
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a rate given: nothing to say
        assert glove.load(path, rate_hz=90).rate_hz == 90


def test_units_argument_overrides_the_guess(tmp_path: Path) -> None:
    path = glove.save_csv(recording(ramp()), tmp_path / "r.csv")
    assert glove.load(path, units="deg").units == "deg"


def test_save_csv_reorders_a_dbks_recording_to_the_stream(tmp_path: Path) -> None:
    values = np.arange(3 * 23, dtype=float).reshape(3, 23) / 10
    dbks = GloveRecording(values, 62.5, DBKS_CHANNELS, "rad", format="dbks")
    loaded = glove.load(glove.save_csv(dbks, tmp_path / "d.csv"))
    assert loaded.values.shape == (3, 22)
    slot = DBKS_CHANNELS.index("middle_index_abduction")
    np.testing.assert_array_equal(loaded.values[:, 10], values[:, slot])


def test_save_csv_refuses_what_it_cannot_hold(tmp_path: Path) -> None:
    manus = GloveRecording(np.zeros((3, 20)), 60.0, MANUS_CHANNELS, "deg", format="manus-csv")
    with pytest.raises(GloveDataError, match="lacks thumb_rotation.*save_npz"):
        glove.save_csv(manus, tmp_path / "m.csv")
    with pytest.raises(GloveDataError, match="not whole counts"):
        glove.save_csv(recording(ramp() + 0.5), tmp_path / "half.csv")
    with pytest.raises(GloveDataError, match="cannot write"):
        glove.save_csv(recording(ramp()), tmp_path / "no" / "such" / "dir.csv")
    assert not list(tmp_path.glob("*.csv"))


# --- npz --------------------------------------------------------------------------------------


def test_npz_round_trip_keeps_channels_units_and_time(tmp_path: Path) -> None:
    values = np.random.default_rng(2).normal(size=(10, 20))
    manus = GloveRecording(values, 60.0, MANUS_CHANNELS, "deg", time_s=np.arange(10) / 60, format="manus-csv")
    loaded, _ = load_quietly(glove.save_npz(manus, tmp_path / "m.npz"))
    assert loaded.format == "npz" and loaded.channels == MANUS_CHANNELS and loaded.units == "deg"
    np.testing.assert_array_equal(loaded.values, values)
    np.testing.assert_allclose(loaded.time_s, manus.time_s)


def test_npz_with_unknown_channels_needs_a_map(tmp_path: Path) -> None:
    path = tmp_path / "x.npz"
    np.savez(path, values=np.random.default_rng(3).normal(size=(8, 5)), rate_hz=50.0)
    with pytest.raises(GloveDataError, match=r"x.npz: cannot tell .*pass a channel map"):
        glove.load(path)
    every_finger = {f: (SignedChannel(0), SignedChannel(1), SignedChannel(2), SignedChannel(3))
                    for f in FINGERS}  # fmt: skip
    loaded = glove.load(path, channel_map=every_finger)
    assert loaded.rate_hz == 50.0 and loaded.channels[0] == "channel_0"


def test_npz_errors(tmp_path: Path) -> None:
    np.savez(tmp_path / "novalues.npz", data=np.zeros((3, 22)))
    with pytest.raises(GloveDataError, match="no 'values' array .*data"):
        glove.load(tmp_path / "novalues.npz")
    np.savez(tmp_path / "flat.npz", values=np.zeros(22))
    with pytest.raises(GloveDataError, match=r"shape \(22,\); expected \(N, C\)"):
        glove.load(tmp_path / "flat.npz")
    np.savez(tmp_path / "names.npz", values=np.zeros((3, 22)), channels=np.array(["a", "b"]))
    with pytest.raises(GloveDataError, match="22 columns but 'channels' names 2"):
        glove.load(tmp_path / "names.npz")


def test_a_recording_over_max_values_is_refused_before_it_is_parsed(tmp_path: Path, monkeypatch) -> None:
    """The npz limit counted bytes, so int8 or bool arrays got 8x MAX_VALUES (a 43 KB file loaded
    44 million values at 0.9 GB); the text formats never counted values at all."""
    np.savez_compressed(tmp_path / "i8.npz", values=np.zeros((1_200_000, 22), np.int8))  # 26.4 M values
    with pytest.raises(GloveDataError, match=r"declares shape \(1200000, 22\); at most 25000000 values"):
        glove.load(tmp_path / "i8.npz")
    from gist_sim.glove import text

    monkeypatch.setattr(text, "MAX_VALUES", 22 * 100)  # the demonstration has 673 frames of 23 cells
    with pytest.raises(GloveDataError, match=r"673 rows of 23 values; at most 2200 values are supported"):
        glove.load(Path(__file__).parents[1] / "data" / "demos" / "cap3_trial1.csv")


@pytest.mark.filterwarnings("ignore:.*repeat the previous frame exactly")  # the demo's sample-and-hold
def test_timestamps_in_another_unit_or_with_a_gap_are_loaded_with_a_warning(tmp_path: Path) -> None:
    """Milliseconds in time_s loaded silently as 0.1 Hz (the gist's rate), a 100 s gap as nothing."""
    lines = (Path(__file__).parents[1] / "data" / "demos" / "cap3_trial1.csv").read_text().splitlines()
    rows = [line.split(",", 1)[1] for line in lines[1:]]

    def written(name: str, times: np.ndarray) -> Path:
        text = "\n".join([lines[0], *(f"{t:.6f},{row}" for t, row in zip(times, rows, strict=True))])
        return write(tmp_path / name, text + "\n")

    steps = np.arange(len(rows)) * 0.01
    unit = "give 0.1 Hz, outside the 10 Hz to 2000 Hz gloves stream at: check the unit"
    with pytest.warns(GloveDataWarning, match=unit):
        assert glove.load(written("ms.csv", steps * 1000.0)).rate_hz == pytest.approx(0.1)
    gap = r"line 302: a gap of 100 s in the timestamps \(10001 frame steps\)"
    with pytest.warns(GloveDataWarning, match=gap):
        glove.load(written("gap.csv", steps + 100.0 * (np.arange(len(rows)) >= 300)))
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        glove.load(written("even.csv", steps))
    assert not [w for w in seen if "a gap of" in str(w.message) or "stream at" in str(w.message)]  # 100 Hz


def test_an_npz_with_vmg30_names_is_checked_against_the_vmg30s_limits(tmp_path: Path) -> None:
    """It was checked against CyberGlove's 0/255: counts of 500 read as saturated."""
    from gist_sim.glove import VMG30_CHANNELS

    values = 500.0 + np.arange(100)[:, None] + np.zeros((1, len(VMG30_CHANNELS)))
    names = np.array(VMG30_CHANNELS)
    np.savez(tmp_path / "mid.npz", values=values, channels=names, units="raw", rate_hz=100.0)
    assert not [m for m in load_quietly(tmp_path / "mid.npz")[1] if "sensor limit" in m]
    values[:5] = 1000.0  # the VMG30's own top
    np.savez(tmp_path / "top.npz", values=values, channels=names, units="raw", rate_hz=100.0)
    assert [m for m in load_quietly(tmp_path / "top.npz")[1] if "sensor limit 0 or 1000" in m]


def test_an_npz_that_contradicts_itself_is_refused(tmp_path: Path) -> None:
    """Repeated channel names were mapped by name from the first, the columns after by shifted
    names; a stored rate_hz of 30 beside 100 Hz timestamps was read at 100 Hz without a word."""
    names = list(CYBERGLOVE_CHANNELS)
    names[3] = names[2]
    np.savez(tmp_path / "names.npz", values=np.zeros((5, 22)), channels=np.array(names))
    with pytest.raises(GloveDataError, match=f"'channels' names '{names[2]}' more than once"):
        glove.load(tmp_path / "names.npz")
    np.savez(tmp_path / "rate.npz", values=ramp(), time_s=np.arange(40) * 0.01, rate_hz=30.0)
    with pytest.raises(GloveDataError, match="its timestamps give 100 Hz, its stored rate 30 Hz"):
        glove.load(tmp_path / "rate.npz")
    np.savez(tmp_path / "agree.npz", values=ramp(), time_s=np.arange(40) * 0.01, rate_hz=100.0)
    assert load_quietly(tmp_path / "agree.npz")[0].rate_hz == pytest.approx(100.0)


# --- dbks -------------------------------------------------------------------------------------


def dbks_file(path: Path, angles: np.ndarray, seconds: np.ndarray, switch: int = 1) -> Path:
    lines = []
    for t, frame in zip(seconds, angles, strict=True):
        minute, second = divmod(t, 60)
        clock = f"2014 09 15 08 {int(minute) + 2:02d} {second + 9:08.5f} {switch}"
        lines.append(clock + " " + " ".join(f"{-a:.5f}" for a in frame))  # flexion stored negative
    return write(path, "\n".join(lines) + "\n")


def test_dbks_negates_flexion_and_blanks_the_dip_slots(tmp_path: Path) -> None:
    n = 12
    angles = np.linspace(0.1, 1.2, n)[:, None] * np.linspace(0.5, 1.5, 23)[None, :]
    path = dbks_file(tmp_path / "trial.txt", angles, np.arange(n) * 0.016)
    assert glove.detect_format(path) == "dbks"
    loaded, messages = load_quietly(path)
    assert loaded.channels == DBKS_CHANNELS and loaded.units == "rad"
    pip = DBKS_CHANNELS.index("index_pip")
    np.testing.assert_allclose(loaded.values[:, pip], angles[:, pip], atol=1e-5)
    for name in glove.DBKS_ABSENT:
        assert np.all(loaded.values[:, DBKS_CHANNELS.index(name)] == 0)
    assert loaded.rate_hz == pytest.approx(62.5)
    assert loaded.missing == glove.DBKS_ABSENT
    absent = [m for m in messages if "no sensor" in m]
    assert absent == [
        "this glove has no sensor for index_dip, middle_dip, ring_dip, little_dip; they read "
        "as a constant 0, so first v1, middle v1, ring v1, little v1 carry no motion"
    ]
    # The DB-KS map is the CyberGlove map by name: the spare slot 7 shifts first v3 to 11.
    assert loaded.channel_map["first"][2] == SignedChannel(11, 1.0)
    assert loaded.channel_map["little"][2] == SignedChannel(19, -1.0)
    np.testing.assert_allclose(loaded.finger_values("first")[:, 1], angles[:, 5], atol=1e-5)


def test_dbks_time_crosses_midnight_and_reports_switch_off(tmp_path: Path) -> None:
    text = "\n".join(
        f"2014 09 {d} {h} {m} {s} 0 " + " ".join(["-0.1"] * 23)
        for d, h, m, s in [(15, 23, 59, "59.990"), (16, 0, 0, "00.006"), (16, 0, 0, "00.022")]
    )
    loaded, messages = load_quietly(write(tmp_path / "midnight.txt", text))
    np.testing.assert_allclose(loaded.time_s, [0.0, 0.016, 0.032], atol=1e-9)
    assert "3 frames were recorded with the glove switch off" in messages


def test_dbks_units_are_fixed(tmp_path: Path) -> None:
    path = dbks_file(tmp_path / "t.txt", np.ones((3, 23)), np.arange(3) * 0.016)
    with pytest.raises(GloveDataError, match="dbks files hold rad; --units deg does not apply"):
        glove.load(path, units="deg")


@pytest.mark.parametrize(
    "line", ["25", "25 81", "25 8\u00b2 reach", "25 81 reach extra", "81 25 reach", "25 99 reach"]
)
def test_dbks_annotation_refuses_a_bad_line_naming_it(tmp_path: Path, line: str) -> None:
    """A line of one or two fields, or with a digit int() cannot read ("²"), was a bare ValueError."""
    path = write(tmp_path / "t_annot-.txt", f"# interval annotation\n1 24 .rest\n{line}\n")
    with pytest.raises(GloveDataError, match=re.escape(f"{path}, line 3: expected 'FIRST LAST NAME'")):
        read_dbks_annotation(path, 90)
    assert read_dbks_annotation(write(path, "1 24 .rest\n25 90 reach\n"), 90) == [
        (".rest", 0, 24),
        ("reach", 24, 90),
    ]


# --- manus-csv --------------------------------------------------------------------------------


def test_manus_export_picks_the_angles_by_name(tmp_path: Path) -> None:
    n = 6
    angles = np.arange(n * 20, dtype=float).reshape(n, 20) / 3
    header = ["Frame", "Elapsed_Time_In_Milliseconds", "Time", "Hand_Position_X", *MANUS_CHANNELS]
    rows = [
        ",".join([str(i), repr(i * 16.667), f"00:00:00:{i:03d}", "0.5", *map(repr, angles[i].tolist())])
        for i in range(n)
    ]
    path = write(tmp_path / "export.csv", "\n".join([",".join(header), *rows]))
    assert glove.detect_format(path) == "manus-csv"
    loaded = glove.load(path)
    assert loaded.units == "deg" and loaded.channels == MANUS_CHANNELS
    np.testing.assert_array_equal(loaded.values, angles)
    assert loaded.rate_hz == pytest.approx(60.0, rel=1e-3)
    thumb = [MANUS_CHANNELS[c.index] for c in loaded.channel_map["thumb"]]
    assert thumb == ["Thumb_DIP_Flex", "Thumb_PIP_Flex", "Thumb_CMC_Flex", "Thumb_CMC_Spread"]
    ring = [MANUS_CHANNELS[c.index] for c in loaded.channel_map["ring"]]
    assert ring == ["Ring_DIP_Flex", "Ring_PIP_Flex", "Ring_MCP_Spread", "Ring_MCP_Flex"]


def test_manus_header_without_the_angles(tmp_path: Path) -> None:
    path = write(tmp_path / "m.csv", "Frame,Thumb_CMC_Flex\n0,1\n1,2\n")
    with pytest.raises(GloveDataError, match=r"m.csv, line 1: the header lacks Elapsed_Time"):
        glove.load(path)


# --- ninapro-mat ------------------------------------------------------------------------------


def test_ninapro_mat_reads_the_glove_variable(tmp_path: Path) -> None:
    values = ramp(50)
    path = tmp_path / "S1_E1_A1.mat"
    scipy.io.savemat(path, {"glove": values, "emg": np.zeros((50, 10))})
    assert glove.detect_format(path) == "ninapro-mat"
    loaded = glove.load(path)
    np.testing.assert_array_equal(loaded.values, values)
    assert loaded.units == "raw" and loaded.rate_hz == glove.NINAPRO_RATE_HZ
    assert glove.load(path, rate_hz=100).rate_hz == 100


def test_ninapro_mat_errors(tmp_path: Path) -> None:
    scipy.io.savemat(tmp_path / "emg.mat", {"emg": np.zeros((5, 10))})
    with pytest.raises(GloveDataError, match="no variable 'glove' \\(it has emg\\)"):
        glove.load(tmp_path / "emg.mat")
    scipy.io.savemat(tmp_path / "narrow.mat", {"glove": np.zeros((5, 18))})
    with pytest.raises(GloveDataError, match=r"'glove' has shape \(5, 18\)"):
        glove.load(tmp_path / "narrow.mat")
    write(tmp_path / "broken.mat", "MATLAB 5.0 MAT-file, garbage")
    with pytest.raises(GloveDataError, match="broken.mat: not a readable MATLAB file"):
        glove.load(tmp_path / "broken.mat")


# --- cyberglove3-csv --------------------------------------------------------------------------


def cyberglove3_file(path: Path, angles: np.ndarray, days: np.ndarray) -> Path:
    """The SDK dump: transposed, an all-zero first column, MATLAB datenum in the last row."""
    table = np.vstack([-angles.T, days[None, :]])
    table = np.hstack([np.zeros((table.shape[0], 1)), table])
    return write(path, "\n".join(",".join(map(repr, r)) for r in table.tolist()))


def test_cyberglove3_free_motion_dump(tmp_path: Path) -> None:
    n = 120
    angles = np.random.default_rng(4).normal(size=(n, 15))
    days = 738787.5 + np.arange(n) * 0.002 / 86400
    path = cyberglove3_file(tmp_path / "Joint_Angle_Data_radian.csv", angles, days)
    assert glove.detect_format(path) == "cyberglove3-csv"
    loaded, messages = load_quietly(path)
    assert loaded.n_frames == n and loaded.rate_hz == pytest.approx(500, rel=1e-3)
    index_pip = loaded.channels.index("index_pip")
    np.testing.assert_allclose(loaded.values[:, index_pip], angles[:, 4])
    assert "thumb_abduction" in loaded.missing
    assert any("no sensor for thumb_abduction" in m and "thumb v4" in m for m in messages)


@pytest.mark.parametrize("rows", [16, 25])
def test_a_headerless_frame_table_of_16_or_25_rows_is_not_taken_for_a_dump(tmp_path: Path, rows: int) -> None:
    """It opens with time 0 as a dump opens with its init sample, and was read as a dump ("time
    goes backwards"); a dump opens every row with the init sample's 0."""
    demo = (Path(__file__).parents[1] / "data" / "demos" / "cap3_trial1.csv").read_text().splitlines()
    path = write(tmp_path / "frames.csv", "\n".join(demo[1 : 1 + rows]) + "\n")
    with pytest.raises(GloveDataError, match="cannot tell the format from the content"):
        glove.detect_format(path)


def test_cyberglove3_pose_dump_has_the_manual_slots(tmp_path: Path) -> None:
    angles = np.tile(np.linspace(-1, 1, 24), (5, 1)) + 0.01 * np.arange(5)[:, None]  # a hand that moves
    path = cyberglove3_file(tmp_path / "pose.csv", angles, 738787.5 + np.arange(5) / 86400 / 100)  # 100 Hz
    loaded = glove.load(path)
    assert loaded.channels == DBKS_CHANNELS
    np.testing.assert_allclose(loaded.values, angles[:, :23])


def test_cyberglove3_row_count_is_checked(tmp_path: Path) -> None:
    path = write(tmp_path / "c.csv", "\n".join(",".join(["0"] * 5) for _ in range(7)))
    with pytest.raises(GloveDataError, match="7 rows; a CyberGlove III dump has 16"):
        glove.load(path, format="cyberglove3-csv")


# --- vmg30 ------------------------------------------------------------------------------------


def test_vmg30_reads_sensors_and_counts_saturation(tmp_path: Path) -> None:
    n = 30
    sensors = np.tile(np.linspace(100, 900, 23), (n, 1)) + np.arange(n)[:, None]
    sensors[:10, 0] = 1000.0  # thumb_ph2 (thumb v1) saturated for 10 frames
    sensors[:, 11] = 0.0  # unassigned: not mapped, so not reported
    rows = [
        ", ".join([str(4680 + 10 * i), repr(4.79 + 0.01 * i), *map(repr, sensors[i].tolist())] + ["0.5"] * 8)
        for i in range(n)
    ]
    path = write(tmp_path / "0.txt", "\n".join(rows) + "\n")
    assert glove.detect_format(path) == "vmg30"
    loaded, messages = load_quietly(path)
    np.testing.assert_array_equal(loaded.values[:, : len(VMG30_SENSORS)], sensors)
    assert loaded.rate_hz == pytest.approx(100.0)
    assert [m for m in messages if "saturated" in m] == [
        "10 samples of mapped channels sit at the sensor limit 0 or 1000 "
        "(saturated frames per channel: thumb_ph2 10)"
    ]
    assert loaded.finger_values("first")[:, 0].tolist() == [0.0] * n  # no distal sensor


# --- errors -----------------------------------------------------------------------------------

GOOD = [row(0.0, [1] * 22), row(0.01, [2] * 22), row(0.02, [3] * 22)]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", r"empty\.csv: the file is empty"),
        ("\n  \n", r"empty\.csv: the file is empty"),
        (HEADER + "\n", r"empty\.csv: 0 frames; a gist needs at least 2 frames"),
        (csv_text(GOOD[:1]), r"empty\.csv: 1 frame; a gist needs at least 2"),
        (
            csv_text([GOOD[0], GOOD[1] + ",7"]),
            r"empty\.csv, line 3: 24 columns, expected 23",
        ),
        (
            csv_text([GOOD[0], GOOD[1].replace(",2,", ",two,", 1)]),
            r"empty\.csv, line 3: 'two' in thumb_rotation is not a number",
        ),
        (
            csv_text([GOOD[0], row(0.01, [2] * 21 + ["nan"])]),
            r"empty\.csv, line 3: nan in wrist_yaw; fill or cut the gap",
        ),
        (
            csv_text([GOOD[0], GOOD[1], row(0.03, ["inf"] + [2] * 21)]),
            r"empty\.csv, line 4: inf in thumb_rotation",
        ),
        (
            csv_text([GOOD[0], GOOD[2], GOOD[1]]),
            r"empty\.csv, line 4: time goes backwards \(0\.01 s after 0\.02 s\)",
        ),
        (
            csv_text([row(0.0, [1] * 22), row(0.0, [2] * 22), row(0.0, [3] * 22)]),
            r"empty\.csv: the timestamps do not advance",
        ),
        ("1,2,3\n4,5,6\n", r"cannot tell the format from the content; pass --format"),
    ],
)
def test_bad_files_name_file_line_and_problem(tmp_path: Path, text: str, message: str) -> None:
    path = write(tmp_path / "empty.csv", text)
    with pytest.raises(GloveDataError, match=message):
        glove.load(path)


def test_bad_csv_headers(tmp_path: Path) -> None:
    headerless = write(tmp_path / "h.csv", "\n".join(GOOD))
    with pytest.raises(GloveDataError, match=r"h\.csv, line 1: no header row"):
        glove.load(headerless, format="cyberglove-csv")
    short = write(tmp_path / "s.csv", "time_s,thumb_rotation,thumb_mcp\n0,1,2\n1,2,3\n")
    with pytest.raises(GloveDataError, match=r"s\.csv, line 1: the header has 2 channel columns"):
        glove.load(short)


def test_bad_arguments(tmp_path: Path) -> None:
    path = glove.save_csv(recording(ramp()), tmp_path / "r.csv")
    with pytest.raises(GloveDataError, match="unknown format 'xls'"):
        glove.load(path, format="xls")
    with pytest.raises(GloveDataError, match="unknown units 'grad'"):
        glove.load(path, units="grad")
    with pytest.raises(GloveDataError, match="no such file"):
        glove.load(tmp_path / "missing.csv")
    with pytest.raises(GloveDataError, match="is a folder"):
        glove.load(tmp_path)
    binary = tmp_path / "b.csv"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(GloveDataError, match="not UTF-8 text"):
        glove.load(binary, format="dbks")


# --- warnings ---------------------------------------------------------------------------------


def test_repeated_frames_are_counted_and_stillness_is_not(tmp_path: Path) -> None:
    values = ramp(60)
    values[10] = values[9]  # over-polling: single repeats between changes
    values[20] = values[19]
    values[21] = values[19]  # a double repeat
    values[40:60] = values[40]  # a still hand for 19 repeats (0.13 s at 150 Hz): not duplicates
    loaded, messages = load_quietly(glove.save_csv(recording(values), tmp_path / "r.csv"))
    assert loaded.n_frames == 60  # repeats are kept
    assert messages == [
        "3 of 60 frames repeat the previous frame exactly in runs under 0.1 s (the glove was "
        "polled faster than it updates); kept, so frame numbers match the file"
    ]


def test_raw_saturation_counts_mapped_channels(tmp_path: Path) -> None:
    values = ramp(20)
    values[:4, 5] = 255  # index_pip at the top of its 8-bit range
    values[:2, 19] = 0  # palm_arch: not mapped, not reported
    _, messages = load_quietly(glove.save_csv(recording(values), tmp_path / "s.csv"))
    assert messages == [
        "4 samples of mapped channels sit at the sensor limit 0 or 255 "
        "(saturated frames per channel: index_pip 4)"
    ]


# --- channel maps -----------------------------------------------------------------------------


def write_map(tmp_path: Path, data: object) -> Path:
    return write(tmp_path / "map.json", json.dumps(data))


def test_map_json_by_index_name_and_sign(tmp_path: Path) -> None:
    data = {f: [[2, 1], [1, 1], [0, 1], [3, 1]] for f in FINGERS}
    data["first"] = ["index_dip", "index_pip", ["middle_index_abduction", -1], 4]
    channel_map = glove.load_channel_map(write_map(tmp_path, data))
    assert channel_map["thumb"] == CYBERGLOVE_MAP["thumb"]
    assert channel_map["first"] == (
        SignedChannel(6, 1.0), SignedChannel(5, 1.0), SignedChannel(10, -1.0), SignedChannel(4, 1.0)
    )  # fmt: skip
    values = ramp(10)
    path = glove.save_csv(recording(values), tmp_path / "r.csv")
    loaded = glove.load(path, channel_map=tmp_path / "map.json")
    np.testing.assert_array_equal(loaded.finger_values("first")[:, 2], -values[:, 10])


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ([1, 2], "must be a JSON object"),
        ({"thumbs": []}, "unknown finger thumbs"),
        ({"thumb": [0, 1, 2, 3]}, "no entry for first"),
        ({f: [0, 1, 2] for f in FINGERS}, "thumb must list four channels"),
        ({f: [0, 1, 2, "elbow"] for f in FINGERS}, "thumb v4: unknown channel name 'elbow'"),
        ({f: [0, 1, 2, [3, 2]] for f in FINGERS}, "thumb v4: sign 2; use 1 or -1"),
        ({f: [0, 1, 2, True] for f in FINGERS}, "thumb v4: True is not a channel"),
        ({f: [0, 1, -2, 3] for f in FINGERS}, "thumb v3: -2 is not a channel"),
    ],
)
def test_bad_map_json(tmp_path: Path, data: object, message: str) -> None:
    with pytest.raises(GloveDataError, match=re.escape(message)):
        glove.load_channel_map(write_map(tmp_path, data))


def test_map_json_file_problems_and_out_of_range_channels(tmp_path: Path) -> None:
    with pytest.raises(GloveDataError, match="no such channel-map file"):
        glove.load_channel_map(tmp_path / "none.json")
    with pytest.raises(GloveDataError, match="not valid JSON"):
        glove.load_channel_map(write(tmp_path / "bad.json", "{thumb: 1}"))
    path = glove.save_csv(recording(ramp()), tmp_path / "r.csv")
    far = write_map(tmp_path, {f: [0, 1, 2, 40] for f in FINGERS})
    with pytest.raises(GloveDataError, match="thumb v4 uses channel 40, but the recording has "
                       "channels 0..21"):  # fmt: skip
        glove.load(path, channel_map=far)


# --- real recordings --------------------------------------------------------------------------

EXPECTED_FORMAT = {
    "dbks_hbrs_grasp2014": "dbks",
    "manus_metaglove_ciirc": "manus-csv",
    "cyberglove3_yifeidu": "cyberglove3-csv",
    "vmg30_palumbo": "vmg30",
}


def real_recordings(shared: Path) -> list[Path]:
    root = shared / "glove-real"
    return sorted(
        p
        for folder in EXPECTED_FORMAT
        for p in (root / folder).rglob("*")
        if p.is_file() and p.name != "README.txt" and "_annot" not in p.name
    )


def test_every_real_recording_loads(shared: Path) -> None:
    paths = real_recordings(shared)
    assert len(paths) >= 50
    for path in paths:
        loaded, _ = load_quietly(path)
        folder = path.relative_to(shared / "glove-real").parts[0]
        assert loaded.format == EXPECTED_FORMAT[folder], path
        assert loaded.n_frames >= 100 and np.all(np.isfinite(loaded.values)), path
        assert 50 <= loaded.rate_hz <= 1000, path
        for finger in FINGERS:
            assert loaded.finger_values(finger).shape == (loaded.n_frames, 4)


def test_real_dbks_trial_is_flexion_positive(shared: Path) -> None:
    """Annotated ball grasp: the fingers are more closed while grasping than at rest."""
    path = shared / "glove-real/dbks_hbrs_grasp2014/r_01_11_ex03-rad-004-grasp-su04.txt"
    loaded, messages = load_quietly(path)
    assert loaded.n_frames == 282 and loaded.rate_hz == pytest.approx(62.5, rel=1e-3)
    assert sum("no sensor" in m for m in messages) == 1
    for finger in ("first", "middle", "ring"):
        pip = loaded.finger_values(finger)[:, 1]
        rest, grasp = pip[0:24].mean(), pip[100:145].mean()  # annotation: rest 1-24, grasp 82-164
        assert grasp > rest + 0.3, finger


def test_real_manus_export_and_its_angles_only_copy_agree(shared: Path) -> None:
    root = shared / "glove-real/manus_metaglove_ciirc"
    full, _ = load_quietly(root / "original/spacing_between_fingers_CIIRC_L.csv")
    angles, _ = load_quietly(root / "angles_only/spacing_between_fingers_CIIRC_L_angles.csv")
    np.testing.assert_array_equal(full.values, angles.values)
    assert full.rate_hz == pytest.approx(60.0, rel=1e-3)


def test_documented_map_example_is_the_default_map(tmp_path: Path) -> None:
    page = (Path(__file__).parent.parent / "docs" / "glove.md").read_text()
    example = re.search(r"```json\n(.*?)```", page, re.S)
    assert example is not None
    path = write(tmp_path / "documented_map.json", example.group(1))
    assert glove.load_channel_map(path) == CYBERGLOVE_MAP


def test_only_a_dbks_named_recording_has_an_annotation_path() -> None:
    """Another file's "annotation" was the file itself: plot_real_gist.py read a CSV recording as
    annotation lines ("line 1: expected 'FIRST LAST NAME'")."""
    folder = Path("/data")
    recording = folder / "r_01_11_ex03-rad-004-grasp-su04.txt"
    assert annotation_path(recording) == folder / "01_11_ex03-rad-004-grasp-su04_annot-.txt"
    assert annotation_path(folder / "rec.csv") is None and annotation_path(folder / "r_take.csv") is None
    assert annotation_path(folder / "calib.txt") is None


def test_a_short_row_of_a_headerless_format_names_no_header(tmp_path: Path) -> None:
    """DB-KS, VMG30 and CyberGlove III files have no header, yet their short rows were said to
    need "one value per column of the header"."""
    path = dbks_file(tmp_path / "d.txt", np.zeros((5, 23)), np.arange(5) * 0.016)
    lines = path.read_text().splitlines()
    path.write_text("\n".join([*lines[:3], " ".join(lines[3].split()[:5]), *lines[4:]]) + "\n")
    with pytest.raises(GloveDataError) as refused:
        glove.load(path)
    assert str(refused.value).endswith("line 4: 5 columns, expected 30")


def test_a_cell_numpy_cannot_read_is_named_with_its_line(tmp_path: Path) -> None:
    """Python's float took '1_0', so the walk for the bad cell found none and the message gave
    numpy's 0-based row of the data block instead of the file's line."""
    lines = (Path(__file__).parents[1] / "data" / "demos" / "cap3_trial1.csv").read_text().splitlines()
    cells = lines[101].split(",")
    cells[5] = "1_0"
    path = write(tmp_path / "r.csv", "\n".join([*lines[:101], ",".join(cells), *lines[102:]]) + "\n")
    with pytest.raises(GloveDataError, match=r"line 102: '1_0' in index_mcp is not a number"):
        glove.load(path)


def test_a_damaged_mat_file_is_told_to_be_resaved_only_when_it_is_v7_3(tmp_path: Path) -> None:
    scipy.io.savemat(tmp_path / "g.mat", {"glove": np.zeros((50, 22))})
    (tmp_path / "cut.mat").write_bytes((tmp_path / "g.mat").read_bytes()[:300])
    with pytest.raises(GloveDataError) as refused:
        glove.load(tmp_path / "cut.mat")
    assert "not a readable MATLAB file" in str(refused.value) and "v7.3" not in str(refused.value)


def test_a_few_fractional_values_among_counts_are_said_to_decide_the_units(tmp_path: Path) -> None:
    """One 78.5 among whole counts read the recording as degrees (saturation check off) silently."""
    lines = (Path(__file__).parents[1] / "data" / "demos" / "cap3_trial1.csv").read_text().splitlines()
    cells = lines[10].split(",")
    cells[5] = "78.5"
    path = write(tmp_path / "r.csv", "\n".join([*lines[:10], ",".join(cells), *lines[11:]]) + "\n")
    loaded, messages = load_quietly(path)
    assert loaded.units == "deg"
    assert [m for m in messages if "read as deg because 1 of its" in m and "--units raw" in m]
    demo = Path(__file__).parents[1] / "data" / "demos" / "cap3_trial1.csv"
    assert load_quietly(demo)[0].units == "raw" and not [m for m in load_quietly(demo)[1] if "read as" in m]


@pytest.mark.parametrize(("cell", "shown"), [("nan", "nan 9 15"), ("2014.5", "2014.5 9 15")])
def test_a_dbks_date_that_is_not_whole_numbers_names_its_line(tmp_path: Path, cell: str, shown: str) -> None:
    """A NaN year failed in datetime without a line; a fractional one was truncated silently."""
    path = dbks_file(tmp_path / "d.txt", np.zeros((5, 23)), np.arange(5) * 0.016)
    lines = path.read_text().splitlines()
    lines[2] = cell + lines[2][4:]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(GloveDataError, match=f"line 3: the date {shown} is not whole numbers"):
        glove.load(path)


def test_a_recording_built_by_hand_must_agree_with_itself() -> None:
    """Two timestamps for ten frames gave a 5 s recording; a map with no channels for the thumb
    failed later on a bare KeyError; an unknown missing channel passed."""
    values = np.zeros((10, 22))
    with pytest.raises(GloveDataError, match=r"time_s has shape \(2,\) for 10 frames"):
        GloveRecording(values, 100.0, CYBERGLOVE_CHANNELS, "raw", time_s=np.array([0.0, 5.0]))
    with pytest.raises(GloveDataError, match="channel_map"):
        GloveRecording(values, 100.0, CYBERGLOVE_CHANNELS, "raw", channel_map={"thumb": ()})
    with pytest.raises(GloveDataError, match="missing names nonexistent, not among its channels"):
        GloveRecording(values, 100.0, CYBERGLOVE_CHANNELS, "raw", missing=("nonexistent",))


def test_a_recording_after_4_kb_of_blank_lines_is_not_empty(tmp_path: Path) -> None:
    """Only the first 4 KB were looked at, so the file was called empty."""
    demo = (Path(__file__).parents[1] / "data" / "demos" / "cap3_trial1.csv").read_text()
    assert glove.detect_format(write(tmp_path / "r.csv", "\n" * 4100 + demo)) == "cyberglove-csv"
    with pytest.raises(GloveDataError, match="the file is empty"):
        glove.detect_format(write(tmp_path / "blank.csv", "\n" * 5000))


def test_an_npz_keeps_the_channels_a_glove_has_no_sensor_for(tmp_path: Path) -> None:
    """save_npz dropped `missing`: a VMG30 recording reloaded lost its "no sensor" notice and had
    its constant DIP columns counted as saturated."""
    from gist_sim.glove import VMG30_ABSENT, VMG30_CHANNELS

    values = 500.0 + np.arange(50)[:, None] + np.zeros((1, len(VMG30_CHANNELS)))
    for name in VMG30_ABSENT:
        values[:, VMG30_CHANNELS.index(name)] = 0.0
    original = GloveRecording(values, 100.0, VMG30_CHANNELS, "raw", missing=VMG30_ABSENT,
                              channel_map=glove.VMG30_MAP)  # fmt: skip
    loaded, messages = load_quietly(glove.save_npz(original, tmp_path / "v.npz"))
    assert loaded.missing == VMG30_ABSENT
    assert [m for m in messages if "no sensor for" in m] and not [m for m in messages if "sensor limit" in m]
    np.savez(tmp_path / "bad.npz", values=values, channels=np.array(VMG30_CHANNELS), missing=np.array(["x"]))
    with pytest.raises(GloveDataError, match="'missing' names 'x', not among its channels"):
        glove.load(tmp_path / "bad.npz")
