"""Rendering: backend choice and fallback, non-blank PNG and MP4 via EGL, the gist strip, CLI."""

from __future__ import annotations

import os
import subprocess
import sys
from types import SimpleNamespace

import imageio.v3 as iio
import mujoco
import numpy as np
import pytest

from gist_sim import render
from gist_sim.cli import main
from gist_sim.errors import GistSimError
from gist_sim.gist import Segment
from gist_sim.paths import REPO_ROOT
from gist_sim.plot import MOTION_COLOURS
from gist_sim.render import (
    OffscreenRenderer,
    TimedSegment,
    TimelineStrip,
    backend_candidates,
    bound_candidates,
    no_backend_message,
    platform_backends,
    render_qpos_video,
    save_png,
    select_backend,
    write_video,
)

#: a red ball on a slide joint over a checker floor, lit, with one named camera
BALL_XML = """
<mujoco>
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="64" height="64"
             rgb1=".2 .3 .4" rgb2=".8 .8 .8"/>
    <material name="grid" texture="grid" texrepeat="4 4"/>
  </asset>
  <worldbody>
    <light pos="0 0 2" dir="0 0 -1"/>
    <geom type="plane" size="1 1 .01" material="grid"/>
    <body pos="0 0 .1">
      <joint name="slide" type="slide" axis="1 0 0" range="-.3 .3"/>
      <geom type="sphere" size=".08" rgba="1 0 0 1"/>
    </body>
    <camera name="front" pos="0 -0.8 0.4" xyaxes="1 0 0 0 .45 .9"/>
  </worldbody>
</mujoco>
"""


@pytest.fixture(scope="module")
def ball() -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_string(BALL_XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def red_columns(frame: np.ndarray) -> float:
    """Mean column of the ball's red pixels (the ball's image position)."""
    red = (frame[..., 0] > 150) & (frame[..., 1] < 60) & (frame[..., 2] < 60)
    assert red.sum() > 20, "the ball is not in view"
    return float(np.nonzero(red)[1].mean())


# --------------------------------------------------------------------------- frames


def test_png_is_not_blank_and_rendered_through_egl(ball, tmp_path):
    model, data = ball
    with OffscreenRenderer(model, 160, 120, camera="front") as renderer:
        frame = renderer.render(data)
    assert render.gl_backend() == "egl"
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert frame.std() > 20 and len(np.unique(frame.reshape(-1, 3), axis=0)) > 50
    path = save_png(frame, tmp_path / "ball.png")
    np.testing.assert_array_equal(iio.imread(path), frame)
    assert abs(red_columns(frame) - 80) < 10  # the ball at x = 0 sits mid-image


def test_unknown_camera_names_the_cameras(ball):
    with pytest.raises(GistSimError, match="unknown camera 'top'.*front"):
        OffscreenRenderer(ball[0], 64, 48, camera="top")


def test_renderer_leaves_the_model_unchanged_and_refuses_after_close(ball):
    model, data = ball
    before = (model.vis.global_.offwidth, model.vis.quality.shadowsize)
    renderer = OffscreenRenderer(model, 800, 100, max_shadow_size=512)  # wider than offwidth 640
    assert renderer.render(data).shape == (100, 800, 3)
    renderer.close()
    renderer.close()
    assert (model.vis.global_.offwidth, model.vis.quality.shadowsize) == before
    with pytest.raises(GistSimError, match="closed"):
        renderer.render(data)


def test_png_refuses_a_bad_suffix(tmp_path):
    with pytest.raises(GistSimError, match=r"must end in \.png"):
        save_png(np.zeros((4, 4, 3), np.uint8), tmp_path / "frame.jpg")
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- video


def test_mp4_of_a_trajectory_reads_back_with_its_frames_and_size(ball, tmp_path):
    model, _ = ball
    qpos = np.linspace(-0.25, 0.25, 12)[:, None]
    strip = TimelineStrip({"thumb": [TimedSegment(7, 0.0, 0.2), TimedSegment(3, 0.2, 0.4)]}, 160)
    path = tmp_path / "ball.mp4"
    count = render_qpos_video(
        model,
        qpos,
        path,
        fps=30,
        width=160,
        height=120,
        camera="front",
        strip=strip,
        progress=False,
    )
    frames = iio.imread(path, plugin="FFMPEG")  # (frames, H, W, 3)
    assert count == 12 and frames.shape == (12, 120 + strip.height, 160, 3)
    assert red_columns(frames[-1, :120]) - red_columns(frames[0, :120]) > 30  # the ball moved
    first, last = (strip.draw(t).astype(int) for t in (0.0, 11 / 30))
    for decoded, same, other in ((frames[0], first, last), (frames[-1], last, first)):
        strip_part = decoded[120:].astype(int)  # the strip under frame i follows data.time
        assert np.abs(strip_part - same).mean() < np.abs(strip_part - other).mean() / 2


def test_odd_frames_are_padded_to_even(tmp_path):
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 255, (33, 47, 3), dtype=np.uint8) for _ in range(3)]
    assert write_video(frames, tmp_path / "odd.mp4", fps=10) == 3
    assert iio.imread(tmp_path / "odd.mp4", plugin="FFMPEG").shape == (3, 34, 48, 3)


def test_a_failed_video_leaves_no_file(tmp_path):
    def frames():
        yield np.zeros((16, 16, 3), np.uint8)
        raise GistSimError("simulation became unstable")

    with pytest.raises(GistSimError, match="unstable"):
        write_video(frames(), tmp_path / "broken.mp4")
    with pytest.raises(GistSimError, match="frame 1 is"):
        write_video(
            [np.zeros((16, 16, 3), np.uint8)] * 1 + [np.zeros((8, 8, 3), np.uint8)],
            tmp_path / "sizes.mp4",
        )
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("fps", [float("nan"), 1e-9, 0.0, -1.0])
def test_a_frame_rate_no_video_can_have_is_one_line(tmp_path, fps: float) -> None:
    """NaN passed `fps <= 0` (a ValueError from deep in the encoder), 1e-9 broke ffmpeg's pipe."""
    with pytest.raises(GistSimError, match="fps must be"):
        write_video([np.zeros((16, 16, 3), np.uint8)] * 2, tmp_path / "v.mp4", fps=fps)
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- strip


def test_strip_highlights_the_current_motion_and_moves_the_cursor():
    strip = TimelineStrip(
        {
            "thumb": [TimedSegment(7, 0.0, 1.0), TimedSegment(3, 1.0, 2.0)],
            "first": [TimedSegment(5, 0.0, 2.0)],
        },
        400,
    )
    assert strip.current_motions(0.5) == {"thumb": 7, "first": 5}
    assert strip.current_motions(1.5) == {"thumb": 3, "first": 5}
    # the span's end is the video's last frame: its blocks are still current (none was)
    assert strip.current_motions(2.0) == {"thumb": 3, "first": 5}
    assert strip.current_motions(2.1) == {"thumb": None, "first": None}
    early, late = strip.draw(0.5), strip.draw(1.5)
    assert early.shape == (strip.height, 400, 3) and strip.height % 2 == 0

    def thumb_pixel(image: np.ndarray, t: float) -> tuple[int, ...]:
        return tuple(image[strip.row_height // 2 - 4, strip.x_of(t) + 5])

    seven, three = (tuple(int(MOTION_COLOURS[m][i : i + 2], 16) for i in (1, 3, 5)) for m in (7, 3))
    assert thumb_pixel(early, 0.25) == seven and thumb_pixel(early, 1.75) != three
    assert thumb_pixel(late, 0.25) != seven and thumb_pixel(late, 1.75) == three
    for image, t in ((early, 0.5), (late, 1.5)):
        assert tuple(image[strip.row_height + 3, strip.x_of(t)]) == render.CURSOR_COLOUR


def test_strip_from_gist_maps_a_frame_window_to_simulated_seconds():
    gist = SimpleNamespace(
        rate_hz=100.0,
        n_frames=300,
        fingers={"ring": SimpleNamespace(segments=[Segment(1, 0, 150), Segment(9, 150, 300)])},
    )
    strip = TimelineStrip.from_gist(gist, 300, frames=(100, 300), time_scale=0.5, offset_s=0.2)
    assert strip.span == pytest.approx((0.2, 1.2))
    assert strip.segments["ring"] == [TimedSegment(1, 0.2, 0.45), TimedSegment(9, 0.45, 1.2)]


# --------------------------------------------------------------------------- backend


def test_backend_candidates_follow_mujoco_gl():
    assert backend_candidates(None) == backend_candidates("EGL") == ("egl", "osmesa")
    assert backend_candidates("osmesa") == ("osmesa",)
    with pytest.raises(GistSimError, match="MUJOCO_GL='vulkan' is not a rendering backend"):
        backend_candidates("vulkan")


def test_selection_falls_back_and_names_the_packages_when_nothing_works():
    tried: list[str] = []

    def egl_broken(backend: str) -> str | None:
        tried.append(backend)
        return "no EGL device" if backend == "egl" else None

    assert select_backend(("egl", "osmesa"), egl_broken) == "osmesa"
    assert tried == ["egl", "osmesa"]
    with pytest.raises(GistSimError) as error:
        select_backend(("egl", "osmesa"), lambda backend: f"{backend} library missing")
    message = str(error.value)
    assert "\n" not in message
    assert "egl: egl library missing; osmesa: osmesa library missing" in message
    assert "libegl1 libegl-mesa0 libgl1-mesa-dri" in message and "libosmesa6" in message
    assert message == no_backend_message({"egl": "egl library missing", "osmesa": "osmesa library missing"})


@pytest.mark.parametrize(
    ("platform_class", "servable"),
    [
        ("EGLPlatform", ("egl",)),  # PyOpenGL 3
        ("OSMesaPlatform", ("osmesa",)),  # PyOpenGL 3 and 4
        ("GLXPlatform", ("glfw",)),  # PyOpenGL 3
        ("LinuxPlatform", ("egl", "glfw")),  # PyOpenGL 4: GLX and EGL at run time
    ],
)
def test_platform_classes_of_pyopengl_3_and_4(platform_class, servable):
    assert platform_backends(platform_class) == servable


def test_a_bound_platform_narrows_the_candidates():
    linux = platform_backends("LinuxPlatform")
    assert bound_candidates(("egl", "osmesa"), linux) == ("egl",)
    assert bound_candidates(("egl", "osmesa"), ("osmesa",)) == ("osmesa",)
    assert bound_candidates(("osmesa",), linux) == ("egl",)  # cannot change: the platform's own
    assert bound_candidates(("glfw",), linux, imported=("egl",)) == ("glfw",)
    assert bound_candidates(("egl", "glfw"), linux, imported=("glfw",)) == ("glfw", "egl")


FALLBACK_SCRIPT = """
{imports}
model = mujoco.MjModel.from_xml_string(XML)
data = mujoco.MjData(model)
mujoco.mj_forward(model, data)
renderer = render.OffscreenRenderer(model, 96, 64, camera="front")  # left open on purpose
print(render.gl_backend(), round(float(renderer.render(data).std())))
"""
#: with MUJOCO_GL unset mujoco may come first; with MUJOCO_GL=egl the choice must come first
IMPORTS = {
    "": "import mujoco\nfrom gist_sim import render",
    "egl": "from gist_sim import render\nrender.gl_backend()\nimport mujoco",
}


@pytest.mark.parametrize("mujoco_gl", sorted(IMPORTS))
def test_broken_egl_falls_back_to_osmesa_in_a_fresh_process(mujoco_gl):
    env = dict(os.environ, MUJOCO_GL=mujoco_gl, PYTHONPATH=str(REPO_ROOT))
    env["__EGL_VENDOR_LIBRARY_FILENAMES"] = "/nonexistent/egl_vendor.json"  # no EGL driver
    env.pop("PYOPENGL_PLATFORM", None)
    script = f"XML = {BALL_XML!r}\n" + FALLBACK_SCRIPT.format(imports=IMPORTS[mujoco_gl])
    result = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    backend, std = result.stdout.split()
    assert backend == "osmesa" and int(std) > 20
    assert result.stderr == ""  # the renderer left open was closed cleanly at exit


def test_egl_bound_by_mujoco_gl_before_the_choice_renders_through_egl():
    """`MUJOCO_GL=egl` set by hand and mujoco imported first (PyOpenGL 3 and 4 bind differently)."""
    env = dict(os.environ, MUJOCO_GL="egl", PYTHONPATH=str(REPO_ROOT))
    env.pop("PYOPENGL_PLATFORM", None)
    script = f"XML = {BALL_XML!r}\n" + FALLBACK_SCRIPT.format(
        imports="import mujoco\nimport mujoco.egl\nfrom gist_sim import render"
    )
    result = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    backend, std = result.stdout.split()
    assert backend == "egl" and int(std) > 20


def test_egl_bound_before_the_choice_fails_with_advice():
    env = dict(os.environ, MUJOCO_GL="egl", PYTHONPATH=str(REPO_ROOT))
    env["__EGL_VENDOR_LIBRARY_FILENAMES"] = "/nonexistent/egl_vendor.json"
    script = f"XML = {BALL_XML!r}\n" + FALLBACK_SCRIPT.format(
        imports="import mujoco\nfrom gist_sim import render"  # mujoco binds EGL on import
    )
    result = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 1
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("gist_sim.errors.GistSimError: the EGL OpenGL context failed")
    assert "libegl1 libegl-mesa0 libgl1-mesa-dri" in last and "MUJOCO_GL=osmesa" in last


# --------------------------------------------------------------------------- CLI


def test_cli_renders_cap_3_at_its_pregrasp(tmp_path, capsys):
    out = tmp_path / "cap3.png"
    assert main(["render", "--cap", "3", "-o", str(out), "--width", "320", "--height", "240"]) == 0
    image = iio.imread(out)
    assert image.shape == (240, 320, 3) and image.std() > 20
    assert f"wrote {out}" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["-o", "{tmp}/cap3.jpg"], "must end in .png"),
        (["-o", "{tmp}/missing/cap3.png"], "does not exist"),
        (["-o", "{tmp}/cap3.png", "--camera", "nope"], "unknown camera 'nope'"),
    ],
)
def test_cli_errors_are_one_line_and_write_nothing(tmp_path, capsys, arguments, message):
    argv = ["render", *(a.format(tmp=tmp_path) for a in arguments)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    last = err.splitlines()[-1]  # (the scene may print MuJoCo warnings before it)
    assert message in last and last.startswith("error: ") and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_renderers_opened_and_closed_in_a_loop_leave_one_exit_handler() -> None:
    """Each open after the last close registered another atexit handler (a sweep that renders
    in a loop grew the list without bound)."""
    code = (
        "import atexit\n"
        "from gist_sim import scene, render\n"
        "from gist_sim.render import frames\n"
        "calls = []\n"
        "original = frames._close_open_renderers\n"
        "frames._close_open_renderers = lambda: calls.append(1) or original()\n"
        "atexit.register(lambda: print('handlers run', len(calls)))\n"  # runs last: registered first
        "s = scene.load(cap=3)\n"
        "for _ in range(5):\n"
        "    render.OffscreenRenderer(s.model, 32, 24, scene.CAMERA).close()\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().endswith("handlers run 1"), done.stdout


def test_a_window_backend_without_a_display_is_one_line_before_the_replay(tmp_path, monkeypatch) -> None:
    """MUJOCO_GL=glfw on a headless machine gave five GLFW warning lines and then MuJoCo's failure,
    blaming a missing context, after the replay and its ablation had run."""
    from gist_sim import replay

    monkeypatch.setenv("MUJOCO_GL", "glfw")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    def no_work(*args, **kwargs):  # the check comes before the scene, not after the replay
        raise AssertionError("the replay started its work")

    monkeypatch.setattr(replay.scenes, "load", no_work)
    with pytest.raises(GistSimError, match="MUJOCO_GL=glfw renders in a window, but no display is named"):
        replay.replay(cap=3, video=tmp_path / "v.mp4", progress=False, notify=lambda m: None)
    assert list(tmp_path.iterdir()) == []
    render.require_window_display(platform="darwin")  # macOS names no display in the environment
    monkeypatch.setenv("DISPLAY", ":0")
    render.require_window_display()  # a display is named: GLFW is left to try it
