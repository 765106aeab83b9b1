"""Replay videos: the cap's marker in view on every cap, the angle dial, the strips, slow motion,
the printed length, and `gist-sim view` (its one-line message without a display, its playback)."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import mujoco
import numpy as np
import pytest

from gist_sim import render, replay, replay_video, viewer
from gist_sim.cli import main
from gist_sim.errors import GistSimError
from gist_sim.glove import FINGERS
from gist_sim.render import JointStrip, OffscreenRenderer, TimelineStrip
from gist_sim.render.cap_view import START_COLOUR, TARGET_COLOUR, TURN_COLOUR
from gist_sim.render.joint_strip import JOINT_COLOURS
from gist_sim.scene import CAMERA

QUIET = {"progress": False, "notify": lambda message: None}
#: the least share of the marker a video's view must show (the cap view shows all of it)
MIN_MARKER_SHARE = 0.9


@pytest.fixture(scope="module")
def replays() -> dict[int, replay.ReplayResult]:
    return {cap: replay.replay(cap=cap, **QUIET) for cap in (1, 2, 3, 4)}


class MarkerOnly:
    """`view`'s camera with every geom but the marker see-through: the whole marker, unoccluded."""

    def __init__(self, view, marker: int) -> None:
        self.rect, self.camera, self.option, self.marker = view.rect, view.camera, view.option, marker

    def configure(self, scene) -> None: ...

    def adjust(self, scene, data) -> None:
        for g in scene.geoms[: scene.ngeom]:
            if not (g.objtype == mujoco.mjtObj.mjOBJ_GEOM and g.objid == self.marker):
                g.rgba[3] = 0.5  # see-through: `segment` leaves it out

    def decorate(self, region, data) -> None: ...


def marker_share(view, result: replay.ReplayResult, rows: tuple[int, ...]) -> list[tuple[float, np.ndarray]]:
    """Per rollout state in `rows`: the share of the marker's pixels that `view` shows, and the
    mask of the whole marker in the view (occluded or not)."""
    model = result.scene.model
    marker, data = model.geom("cap_mark").id, mujoco.MjData(model)
    views = [view, MarkerOnly(view, marker)]
    shares = []
    with OffscreenRenderer(
        model, *replay.VIDEO_SIZE, CAMERA, views=views, **render.VIDEO_QUALITY
    ) as renderer:
        for row in rows:
            data.qpos[:] = result.rotation.qpos[row]
            mujoco.mj_forward(model, data)
            seen, whole = (renderer.segment(data, k) == marker for k in (0, 1))
            shares.append((seen.sum() / max(whole.sum(), 1), whole))
    return shares


@pytest.mark.parametrize("cap", [1, 2, 3, 4])
def test_the_marker_is_in_view_from_the_cap_view_in_the_first_and_last_frames(replays, cap) -> None:
    scene = replays[cap].scene
    view = replay_video.cap_view(scene, 0.0, replay.TARGET_DEG, replay.TOLERANCE_DEG)
    for row, (share, whole) in zip(("first", "last"), marker_share(view, replays[cap], (0, -1)), strict=True):
        assert share >= MIN_MARKER_SHARE, f"cap {cap}, {row} frame: {share:.0%} of the marker in view"
        border = np.concatenate([whole[0], whole[-1], whole[:, 0], whole[:, -1]])
        assert whole.sum() > 200 and not border.any(), f"cap {cap}: the marker is not inside the view"


class CloseupView:
    """The closeup camera as a full-frame view, drawn as it is (nothing see-through)."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.rect = (0, 0, *replay.VIDEO_SIZE)
        self.camera = mujoco.MjvCamera()
        self.camera.type, self.camera.fixedcamid = mujoco.mjtCamera.mjCAMERA_FIXED, model.camera(CAMERA).id
        self.option = mujoco.MjvOption()

    def configure(self, scene) -> None: ...

    def adjust(self, scene, data) -> None: ...

    def decorate(self, region, data) -> None: ...


def test_the_marker_check_fails_where_the_fingers_hide_the_marker(replays) -> None:
    """From the closeup camera cap 3's marker is never in view as the inset shows it: the hand
    hides more than half of it in every frame (measured: 37-44% of it in view; 4% at the end with
    the records for the 0.2 s hold, whose fingers ended elsewhere)."""
    result = replays[3]
    frames = tuple(range(0, len(result.rotation.qpos), len(result.rotation.qpos) // 12))
    shares = [share for share, _ in marker_share(CloseupView(result.scene.model), result, frames)]
    assert max(shares) < 0.5 < MIN_MARKER_SHARE, shares


def test_the_dial_draws_the_start_the_target_and_the_turn(replays) -> None:
    scene = replays[3].scene
    view = render.CapView(scene, (0, 0, 200, 200), target_deg=90.0, tolerance_deg=5.0, start_deg=0.0)
    data = SimpleNamespace(qpos=np.zeros(scene.model.nq))
    data.qpos[scene.cap_qpos_index] = math.radians(45.0)
    region = np.zeros((200, 200, 3), np.uint8)
    view.decorate(region, data)

    def at(angle_deg: float, radius: float) -> tuple[int, ...]:
        a = math.radians(angle_deg)
        return tuple(region[round(100 - radius * math.sin(a)), round(100 + radius * math.cos(a))])

    assert view.angle_deg(data) == pytest.approx(45.0)
    assert at(0.0, 85) == START_COLOUR and at(90.0, 85) == TARGET_COLOUR  # x right, y up
    arc = 0.75 * 0.47 * 200 + 0.25 * view.cap_radius_px
    assert at(20.0, arc) == TURN_COLOUR and at(70.0, arc) != TURN_COLOUR  # the turn so far: 45 deg


def test_the_joint_strip_draws_each_joint_over_time_with_a_cursor() -> None:
    times = np.linspace(0.0, 2.0, 101)
    ramp = np.column_stack([np.linspace(0.0, 30.0, 101), np.zeros(101)])  # joint 0 flexes 30 deg
    strip = JointStrip(times, {"thumb": ramp, "first": -ramp}, 400)
    assert strip.scale_deg == pytest.approx(30.0) and strip.span == (0.0, 2.0)
    image = strip.draw(1.0)
    column = image[: strip.row_height, strip.x_of(2.0)]  # the thumb's row at the end
    rows = np.nonzero((column == JOINT_COLOURS[0]).all(axis=1))[0]
    assert rows.size and rows.max() <= 4  # near the top: +30 deg, the top of the scale
    second = image[strip.row_height : 2 * strip.row_height, strip.x_of(2.0)]
    assert np.nonzero((second == JOINT_COLOURS[0]).all(axis=1))[0].min() >= strip.row_height - 4  # -30 deg
    assert tuple(image[strip.row_height + 3, strip.x_of(1.0)]) == render.CURSOR_COLOUR


@pytest.fixture
def captured(monkeypatch: pytest.MonkeyPatch) -> dict:
    """What the video writer hands the renderer (the encoder is stubbed out)."""
    seen: dict = {}

    def capture(model, qpos, path, **options) -> int:
        seen.update(options, frames=len(qpos))
        return len(qpos)

    monkeypatch.setattr(render, "render_qpos_video", capture)
    return seen


def test_default_slow_motion_makes_a_twist_last_five_seconds_and_the_strip_spans_the_video(
    tmp_path: Path, captured: dict
) -> None:
    result = replay.replay(cap=2, video=tmp_path / "cap2.mp4", **QUIET)
    info, sim_s = result.video_info, result.rotation.sim_time_s
    twist_s = sim_s - result.timing.hold_s
    assert info.slowmo * twist_s >= replay_video.MIN_TWIST_VIDEO_S
    assert info.frames == captured["frames"] == math.floor(sim_s * replay.VIDEO_FPS * info.slowmo + 1e-6) + 1
    assert info.length_s == pytest.approx(info.slowmo * sim_s, abs=1 / replay.VIDEO_FPS)
    strip = captured["strip"]
    assert isinstance(strip, TimelineStrip) and strip.span == pytest.approx((0.0, sim_s))
    assert captured["times"][-1] == pytest.approx(sim_s)  # the cursor reaches the axis's end
    line = result.report().splitlines()[-1]
    assert line.startswith(f"video {tmp_path / 'cap2.mp4'}: {info.length_s:.1f} s long ({info.frames} frames")
    assert f"slow motion {info.slowmo:g}x); written in " in line and line.endswith("frames/s)")


def test_the_joint_replay_video_shows_joint_trajectories(tmp_path: Path, captured: dict) -> None:
    result = replay.replay(cap=2, baseline="joint-replay", video=tmp_path / "j.mp4", slowmo=3.0, **QUIET)
    strip = captured["strip"]
    assert isinstance(strip, JointStrip) and strip.span == pytest.approx((0.0, result.rotation.sim_time_s))
    assert strip.digits == list(FINGERS) and strip.scale_deg > 1.0  # every digit's joints, and they moved
    assert result.video_info.slowmo == 3.0 and result.to_json()["video_info"]["slowmo"] == 3.0


def test_view_without_a_display_is_one_line(monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view", "--cap", "3"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("error: gist-sim view needs a display (DISPLAY and WAYLAND_DISPLAY are unset)")
    assert "scripts/replay_gist.py --cap 3 --video out/cap3.mp4" in err


def test_view_checks_its_arguments_first_and_its_hint_carries_them(monkeypatch, capsys) -> None:
    """A bad --slowmo or --cap-diameter was never reported without a display, and the suggested
    command dropped --cap-diameter and --baseline."""
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view", "--cap-diameter", "90"]) == 2
    assert "cap diameter 90 mm is outside 25-80 mm" in capsys.readouterr().err
    assert main(["view", "--slowmo", "-1"]) == 2
    assert "--slowmo must be >= 0.1" in capsys.readouterr().err
    assert main(["view", "--cap-diameter", "40", "--baseline", "joint-replay"]) == 2
    err = capsys.readouterr().err
    assert "replay_gist.py --cap 3 --cap-diameter 40 --baseline joint-replay --video out/cap3.mp4" in err, err


def test_view_with_a_display_that_cannot_open_is_one_line(monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    monkeypatch.setenv("DISPLAY", ":4321")  # no X server there
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view", "--cap", "2"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("error: gist-sim view cannot open the display (")
    assert "--cap 2 --video out/cap2.mp4" in err


def test_a_slow_motion_out_of_range_is_refused_before_any_work(tmp_path: Path) -> None:
    with pytest.raises(GistSimError, match=r"--slowmo must be >= 0\.1, got 0\.0"):
        replay.replay(cap=3, video=tmp_path / "v.mp4", slowmo=0.0, **QUIET)
    assert list(tmp_path.iterdir()) == []


class FakeViewer:
    """A stand-in passive viewer: records the cap angle at each sync, runs for `syncs` syncs."""

    def __init__(self, scene, data, syncs: int) -> None:
        self.scene, self.data, self.left, self.angles = scene, data, syncs, []

    def is_running(self) -> bool:
        return self.left > 0

    def lock(self):
        return self

    def sync(self) -> None:
        self.angles.append(self.scene.cap_angle(self.data))
        self.left -= 1

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None: ...


def test_play_shows_the_states_in_time_order_at_the_slow_motion(replays) -> None:
    result = replays[3]
    rotation = result.rotation
    now = [0.0]
    opened: list[FakeViewer] = []

    def launch(model, data) -> FakeViewer:
        opened.append(FakeViewer(result.scene, data, syncs=10_000))
        return opened[-1]

    def sleep(seconds: float) -> None:
        now[0] += max(seconds, 0.004)  # a 250 Hz display at most

    shown = viewer.play(result.scene, rotation.qpos, rotation.time_s, slowmo=5.0, loop=False, launch=launch,
                        clock=lambda: now[0], sleep=sleep)  # fmt: skip
    angles = np.array(opened[0].angles)
    assert shown == len(angles) and now[0] == pytest.approx(5.0 * rotation.sim_time_s, abs=0.02)
    assert angles[0] == pytest.approx(rotation.cap_angle_deg[0]) and angles[-1] == pytest.approx(
        result.rotation_deg
    )
    assert np.all(np.diff(angles) >= -1.0)  # a twist: the cap angle only grows (up to slip)


def test_an_incomplete_mp4_is_an_error_and_leaves_the_old_video(tmp_path: Path, monkeypatch) -> None:
    """ffmpeg failing at the trailer (a full disk) left a file without its index, which was reported
    written and replaced the video there; imageio-ffmpeg does not raise. Here the writer's close
    cuts the file short as the full disk did, under the real encoder and its check."""
    import imageio.v2 as imageio

    frames = [np.full((32, 32, 3), k, dtype=np.uint8) for k in range(0, 250, 25)]
    path = tmp_path / "v.mp4"
    assert render.write_video(frames, path) == len(frames)
    good = path.read_bytes()
    real_writer = imageio.get_writer

    def cut_short_on_close(target, **options):  # noqa: ANN001, ANN202 (imageio's signature)
        writer = real_writer(target, **options)
        close = writer.close

        def close_then_cut() -> None:
            close()
            Path(target).write_bytes(Path(target).read_bytes()[: len(good) // 2])

        writer.close = close_then_cut
        return writer

    monkeypatch.setattr(imageio, "get_writer", cut_short_on_close)
    with pytest.raises(GistSimError, match=r"cannot write .*v\.mp4: ffmpeg left an incomplete MP4"):
        render.write_video(frames, path)
    assert path.read_bytes() == good and sorted(p.name for p in tmp_path.iterdir()) == ["v.mp4"]


def test_the_default_slow_motion_makes_a_twist_last_5_s_within_the_range_slowmo_allows() -> None:
    """A 0.02 s joint-replay window asked for 250x (9,151 frames), which --slowmo refuses."""
    from gist_sim.policy import DEFAULT_TIMING

    default_slowmo, top = replay_video.default_slowmo, replay_video.SLOWMO_RANGE[1]

    def replayed(sim_time_s: float) -> SimpleNamespace:
        return SimpleNamespace(rotation=SimpleNamespace(sim_time_s=sim_time_s), timing=DEFAULT_TIMING)

    hold = DEFAULT_TIMING.hold_s
    assert default_slowmo(replayed(hold + 1.0)) == 5.0  # the gist's 1 s stroke: 5 s of video
    assert default_slowmo(replayed(hold + 0.02)) == top == 100.0
    assert default_slowmo(replayed(hold + 20.0)) == 1.0  # never faster than real time


@pytest.mark.parametrize(("options", "message"), [({"slowmo": 0.0}, "slowmo must be >= 0.1"),
                                                  ({"fps": float("nan")}, "fps must be a finite number")])
def test_the_video_checks_its_own_slow_motion_and_frame_rate(replays, tmp_path, options, message) -> None:
    """Only `replay()` checked the slow motion: slowmo 0 raised an IndexError after two
    RuntimeWarnings, -1 named the temporary file in its error."""
    result = replays[3]
    with pytest.raises(GistSimError, match=message):
        replay_video.write_replay_video(result.scene, result, tmp_path / "v.mp4", progress=False, **options)
    assert list(tmp_path.iterdir()) == []
