"""Offscreen rendering: the GL backend, RGB frames from a camera, PNG and MP4, the gist strip.

Backend. MuJoCo renders through an OpenGL context; headless machines have two kinds:
EGL (Mesa's llvmpipe on the CPU, or a GPU driver) and OSMesa (pure software). The choice
follows `MUJOCO_GL`: unset or `egl` means EGL with OSMesa as the fallback, `osmesa` means
OSMesa only, `glfw`/`glx` a desktop window context. A process can bind OpenGL (PyOpenGL and
libmujoco's loader) to one platform only, and `import mujoco` with `MUJOCO_GL=egl` already
binds it, so the backend is chosen *before* the first GL use by probing each candidate in a
short subprocess (about 0.3 s, once per process); the choice is exported as `MUJOCO_GL` and
`PYOPENGL_PLATFORM`. This module imports mujoco only after that choice.

Frames. `OffscreenRenderer` owns one GL context and one `MjrContext` and renders
`(height, width, 3)` uint8 frames from a named camera; close it (or use `with`), and any
renderer still open is closed at interpreter exit before EGL tears its display down.

Files. `save_png`, `write_video` (H.264 MP4, yuv420p, via imageio-ffmpeg), and
`render_video` / `render_qpos_video` for trajectories, with a tqdm progress bar and an
optional `TimelineStrip` (each finger's meta motions, a cursor and the current motion
highlighted) under every frame. Outputs are written to a temporary file and renamed
(`gist_sim.files.write_atomically`), so a failure, Ctrl-C or SIGTERM never leaves a partial
file behind, and a SIGKILLed run's partial file is removed by the next write of that output.
"""

from __future__ import annotations

import atexit
import contextlib
import importlib
import os
import subprocess
import sys
import weakref
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from gist_sim.errors import GistSimError
from gist_sim.files import check_output, write_atomically
from gist_sim.glove import FINGERS
from gist_sim.plot import MOTION_COLOURS

if TYPE_CHECKING:
    import mujoco

# --------------------------------------------------------------------------- backend

#: apt packages that provide each headless backend (Debian/Ubuntu names).
GL_PACKAGES = {"egl": "libegl1 libegl-mesa0 libgl1-mesa-dri", "osmesa": "libosmesa6"}
#: how each backend is spelled in messages.
BACKEND_NAMES = {"egl": "EGL", "osmesa": "OSMesa", "glfw": "GLFW"}
#: the mujoco module whose `GLContext` each backend uses.
_CONTEXT_MODULES = {"egl": "mujoco.egl", "osmesa": "mujoco.osmesa", "glfw": "mujoco.glfw"}
#: `MUJOCO_GL` value -> the backends to try, in order.
_CANDIDATES = {
    "": ("egl", "osmesa"),
    "egl": ("egl", "osmesa"),
    "osmesa": ("osmesa",),
    "glfw": ("glfw",),
    "glx": ("glfw",),
}
_PROBE = "from {module} import GLContext; GLContext(8, 8).free()"
_PROBE_TIMEOUT_S = 60

_backend: str | None = None


def backend_candidates(mujoco_gl: str | None) -> tuple[str, ...]:
    """The backends to try for a `MUJOCO_GL` value, preferred first."""
    key = (mujoco_gl or "").strip().lower()
    if key not in _CANDIDATES:
        raise GistSimError(
            f"MUJOCO_GL={mujoco_gl!r} is not a rendering backend; use egl (default), osmesa or glfw"
        )
    return _CANDIDATES[key]


def _gl_environment(backend: str, environ: Mapping[str, str]) -> dict[str, str]:
    """`environ` with `MUJOCO_GL` and `PYOPENGL_PLATFORM` set for `backend`."""
    env = dict(environ, MUJOCO_GL=backend)
    if backend == "glfw":
        env.pop("PYOPENGL_PLATFORM", None)
    else:
        env["PYOPENGL_PLATFORM"] = backend
    return env


def probe_backend(backend: str) -> str | None:
    """Create and free a tiny GL context of `backend` in a subprocess; None if that worked.

    On failure the reason is returned: the last line the subprocess printed.
    """
    try:
        result = subprocess.run(
            [sys.executable, "-c", _PROBE.format(module=_CONTEXT_MODULES[backend])],
            env=_gl_environment(backend, os.environ),
            capture_output=True,
            text=True,
            timeout=_PROBE_TIMEOUT_S,
        )
    except subprocess.TimeoutExpired:
        return f"creating a context took more than {_PROBE_TIMEOUT_S} s"
    if result.returncode == 0:
        return None
    lines = [line.strip() for line in result.stderr.splitlines() if line.strip()]
    return lines[-1][:160] if lines else f"exit status {result.returncode}"


def no_backend_message(reasons: Mapping[str, str]) -> str:
    """One line: why each backend failed and which apt packages provide them."""
    why = "; ".join(f"{name}: {reason}" for name, reason in reasons.items())
    install = " or ".join(
        f"`sudo apt-get install {GL_PACKAGES[name]}` ({BACKEND_NAMES[name]})"
        for name in reasons
        if name in GL_PACKAGES
    )
    advice = f"install {install}" if install else "set MUJOCO_GL=egl or osmesa"
    return f"no offscreen OpenGL backend works ({why}); {advice}"


def select_backend(candidates: Sequence[str], probe: Callable[[str], str | None] = probe_backend) -> str:
    """The first candidate whose probe succeeds; a `GistSimError` naming the packages if none."""
    reasons: dict[str, str] = {}
    for backend in candidates:
        reason = probe(backend)
        if reason is None:
            return backend
        reasons[backend] = reason
    raise GistSimError(no_backend_message(reasons))


def platform_backends(platform_class: str) -> tuple[str, ...]:
    """The backends a PyOpenGL platform class (by name) can serve.

    PyOpenGL 3 has one class per platform (`EGLPlatform`, `OSMesaPlatform`, `GLXPlatform`);
    PyOpenGL 4's `LinuxPlatform` serves EGL and GLX alike, choosing per context at run time.
    """
    name = platform_class.lower()
    if "osmesa" in name:
        return ("osmesa",)
    if "egl" in name:
        return ("egl",)
    if name == "linuxplatform":
        return ("egl", "glfw")
    return ("glfw",)


def bound_candidates(
    candidates: Sequence[str], servable: Sequence[str], imported: Sequence[str] = ()
) -> tuple[str, ...]:
    """`candidates` narrowed to what an already loaded PyOpenGL platform can serve.

    A backend whose mujoco context module is already imported comes first; when no candidate
    can be served, the platform's own backend is the only choice (it cannot change).
    """
    usable = [backend for backend in candidates if backend in servable] or [servable[0]]
    return tuple(sorted(usable, key=lambda backend: backend not in imported))


def _bound_candidates(candidates: Sequence[str]) -> tuple[str, ...] | None:
    """`bound_candidates` for this process, or None while PyOpenGL has no platform yet."""
    platform = getattr(sys.modules.get("OpenGL.platform"), "PLATFORM", None)
    if platform is None:
        return None
    imported = [name for name, module in _CONTEXT_MODULES.items() if module in sys.modules]
    return bound_candidates(candidates, platform_backends(type(platform).__name__), imported)


def gl_backend() -> str:
    """The backend this process renders with: chosen once from `MUJOCO_GL`, then exported.

    Call it before anything imports mujoco with `MUJOCO_GL=egl` to get the OSMesa fallback;
    with `MUJOCO_GL` unset the order of imports does not matter. Once PyOpenGL has bound a
    platform, only the backends it serves are tried (one of them is used without a probe).
    """
    global _backend
    if _backend is None:
        candidates = backend_candidates(os.environ.get("MUJOCO_GL"))
        bound = _bound_candidates(candidates)
        backend = bound[0] if bound is not None and len(bound) == 1 else select_backend(bound or candidates)
        if bound is None:
            os.environ.update(_gl_environment(backend, os.environ))
        _backend = backend
    return _backend


def _create_gl_context(width: int, height: int) -> Any:
    """A current GL context of the selected backend; a one-line `GistSimError` if it fails."""
    backend = gl_backend()
    try:
        context = importlib.import_module(_CONTEXT_MODULES[backend]).GLContext(width, height)
        context.make_current()
    except Exception as error:  # any failure here means: no usable OpenGL
        packages = GL_PACKAGES.get(backend)
        hint = f"`sudo apt-get install {packages}`, or " if packages else ""
        other = "osmesa" if backend == "egl" else "egl"
        raise GistSimError(
            f"the {BACKEND_NAMES[backend]} OpenGL context failed ({_one_line(error)}); "
            f"{hint}start again with MUJOCO_GL={other}"
        ) from error
    return context


def _one_line(error: BaseException) -> str:
    return " ".join(str(error).split()) or type(error).__name__


def _mujoco() -> Any:
    """mujoco, imported after the GL backend is chosen (its import binds MUJOCO_GL)."""
    gl_backend()
    import mujoco

    return mujoco


# --------------------------------------------------------------------------- frames

_open_renderers: weakref.WeakSet[OffscreenRenderer] = weakref.WeakSet()


def _close_open_renderers() -> None:
    """Close renderers left open, before the GL libraries are torn down at exit."""
    for renderer in list(_open_renderers):
        renderer.close()


class OffscreenRenderer:
    """RGB frames of one model from one camera, rendered offscreen; a context manager.

    `camera` is a camera name, or None for the model's first camera (a free camera that
    frames the whole model when it has none). The offscreen buffer is made `width` x
    `height` whatever the model's `<visual><global offwidth/offheight>` say, and the
    shadow map is capped at `max_shadow_size` texels: on a CPU renderer the shadow pass
    dominates (Menagerie's 8192 renders 640x480 at 2 frames/s, 2048 at 4.5) and 2048 looks
    the same at video sizes. The model itself is left unchanged.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        width: int = 640,
        height: int = 480,
        camera: str | None = None,
        *,
        max_shadow_size: int = 2048,
    ) -> None:
        if width < 1 or height < 1:
            raise GistSimError(f"image size must be positive, got {width}x{height}")
        mj = _mujoco()
        self.model, self.width, self.height = model, width, height
        self.camera = _camera(mj, model, camera)
        self._mjr: mujoco.MjrContext | None = None
        self._gl = _create_gl_context(width, height)
        if not _open_renderers:
            atexit.register(_close_open_renderers)  # runs before EGL's own exit handler
        _open_renderers.add(self)
        try:
            self._mjr = _mjr_context(mj, model, width, height, max_shadow_size)
        except Exception as error:  # e.g. "gladLoadGL error": the GL library is unusable
            self.close()
            raise GistSimError(
                f"MuJoCo cannot use the {BACKEND_NAMES[gl_backend()]} OpenGL context ({_one_line(error)}); "
                "start again with the other MUJOCO_GL (egl or osmesa)"
            ) from error
        self._scene = mj.MjvScene(model, maxgeom=10_000)
        self._option = mj.MjvOption()
        self._rect = mj.MjrRect(0, 0, width, height)
        self._pixels = np.empty((height, width, 3), dtype=np.uint8)

    def render(self, data: mujoco.MjData) -> np.ndarray:
        """The current state of `data` as a new `(height, width, 3)` uint8 image."""
        if self._mjr is None:
            raise GistSimError("this renderer is closed; create a new OffscreenRenderer")
        mj = _mujoco()
        self._gl.make_current()
        mj.mjv_updateScene(
            self.model, data, self._option, None, self.camera, mj.mjtCatBit.mjCAT_ALL, self._scene
        )
        mj.mjr_render(self._rect, self._scene, self._mjr)
        mj.mjr_readPixels(self._pixels, None, self._rect, self._mjr)
        return np.flipud(self._pixels).copy()

    def close(self) -> None:
        """Free the GL resources now (idempotent)."""
        if self._gl is not None:
            self._gl.make_current()
            if self._mjr is not None:
                self._mjr.free()
                self._mjr = None
            self._gl.free()
            self._gl = None
        _open_renderers.discard(self)

    def __enter__(self) -> OffscreenRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _mjr_context(
    mj: Any, model: mujoco.MjModel, width: int, height: int, max_shadow_size: int
) -> mujoco.MjrContext:
    """An offscreen `MjrContext` of the given size; the model's settings are restored after."""
    global_, quality = model.vis.global_, model.vis.quality
    saved = global_.offwidth, global_.offheight, quality.shadowsize
    global_.offwidth, global_.offheight = width, height
    quality.shadowsize = min(quality.shadowsize, max_shadow_size)
    try:
        context = mj.MjrContext(model, mj.mjtFontScale.mjFONTSCALE_150)
    finally:
        global_.offwidth, global_.offheight, quality.shadowsize = saved
    mj.mjr_setBuffer(mj.mjtFramebuffer.mjFB_OFFSCREEN, context)
    return context


def _camera(mj: Any, model: mujoco.MjModel, name: str | None) -> mujoco.MjvCamera:
    """An `MjvCamera` for a named camera, the first camera, or a free camera on the model."""
    camera = mj.MjvCamera()
    if name is None and model.ncam == 0:
        mj.mjv_defaultFreeCamera(model, camera)
        return camera
    camera_id = 0 if name is None else mj.mj_name2id(model, mj.mjtObj.mjOBJ_CAMERA, name)
    if camera_id < 0:
        names = [mj.mj_id2name(model, mj.mjtObj.mjOBJ_CAMERA, i) for i in range(model.ncam)]
        known = ", ".join(n or f"#{i}" for i, n in enumerate(names)) or "none"
        raise GistSimError(f"unknown camera {name!r}; the model's cameras: {known}")
    camera.type = mj.mjtCamera.mjCAMERA_FIXED
    camera.fixedcamid = camera_id
    return camera


# --------------------------------------------------------------------------- files


def _check_image(frame: np.ndarray) -> np.ndarray:
    frame = np.asarray(frame)
    if frame.dtype != np.uint8 or frame.ndim != 3 or frame.shape[2] != 3:
        raise GistSimError(f"expected an (H, W, 3) uint8 image, got {frame.dtype} {frame.shape}")
    return frame


def save_png(frame: np.ndarray, path: str | Path) -> Path:
    """Write an RGB frame as PNG."""
    path = check_output(path, ".png")
    image = Image.fromarray(_check_image(frame))
    write_atomically(path, lambda temporary: image.save(temporary, format="PNG"))
    return path


def even_size(frame: np.ndarray) -> np.ndarray:
    """Pad an odd height or width by repeating the last row/column (yuv420p needs even)."""
    pad = ((0, frame.shape[0] % 2), (0, frame.shape[1] % 2), (0, 0))
    return np.pad(frame, pad, mode="edge") if any(p[1] for p in pad) else frame


def write_video(frames: Iterable[np.ndarray], path: str | Path, fps: float = 30.0) -> int:
    """Encode RGB frames (all one size) as an H.264 yuv420p MP4; returns the frame count."""
    path = check_output(path, ".mp4")
    if fps <= 0:
        raise GistSimError(f"fps must be positive, got {fps}")
    counted: list[int] = []
    write_atomically(path, lambda temporary: counted.append(_encode(frames, temporary, fps)))
    return counted[0]


def _encode(frames: Iterable[np.ndarray], path: Path, fps: float) -> int:
    """Stream frames through imageio-ffmpeg into `path`; the number written."""
    import imageio.v2 as imageio

    writer = imageio.get_writer(
        path,
        format="FFMPEG",
        mode="I",
        fps=fps,
        codec="libx264",
        pixelformat="yuv420p",
        macro_block_size=2,
        quality=6,
        ffmpeg_log_level="error",
    )
    count, shape = 0, None
    with contextlib.closing(writer):
        for frame in frames:
            frame = even_size(_check_image(frame))
            if shape is not None and frame.shape != shape:
                raise GistSimError(f"frame {count} is {frame.shape}, the first was {shape}")
            shape = frame.shape
            writer.append_data(frame)
            count += 1
    if count == 0:
        raise GistSimError(f"no frames to write to {path.name}")
    return count


def render_video(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    path: str | Path,
    advance: Callable[[int], None],
    n_frames: int,
    *,
    fps: float = 30.0,
    width: int = 640,
    height: int = 480,
    camera: str | None = None,
    strip: TimelineStrip | None = None,
    progress: bool = True,
) -> int:
    """Render `n_frames` frames to an MP4: `advance(i)` brings `data` to frame i.

    `advance` may step the simulation (`mj_step` for 1/fps s) or set a recorded state. The
    strip, if given, is drawn under each frame with its cursor at `data.time`.
    """
    from tqdm import tqdm

    if strip is not None and strip.width != width:
        raise GistSimError(f"the timeline strip is {strip.width} px wide, the frames {width}")

    def frames(renderer: OffscreenRenderer) -> Iterator[np.ndarray]:
        for i in tqdm(range(n_frames), desc=f"video {Path(path).name}", unit="frame", disable=not progress):
            advance(i)
            frame = renderer.render(data)
            yield frame if strip is None else np.vstack([frame, strip.draw(data.time)])

    with OffscreenRenderer(model, width, height, camera) as renderer:
        return write_video(frames(renderer), path, fps)


def render_qpos_video(
    model: mujoco.MjModel,
    qpos: np.ndarray,
    path: str | Path,
    *,
    times: np.ndarray | None = None,
    fps: float = 30.0,
    **options: Any,
) -> int:
    """Render a recorded trajectory, one frame per row of `qpos` (T, nq), to an MP4.

    `times` (T,) are the rows' times in seconds (default i / fps); they set `data.time`,
    which places the strip's cursor. Other keywords as for `render_video`.
    """
    mj = _mujoco()
    qpos = np.asarray(qpos, dtype=float)
    if qpos.ndim != 2 or qpos.shape[1] != model.nq:
        raise GistSimError(f"qpos must be (frames, {model.nq}), got {qpos.shape}")
    times = np.arange(len(qpos)) / fps if times is None else np.asarray(times, dtype=float)
    data = mj.MjData(model)

    def show(i: int) -> None:
        data.qpos[:] = qpos[i]
        data.time = times[i]
        mj.mj_forward(model, data)

    return render_video(model, data, path, show, len(qpos), fps=fps, **options)


# --------------------------------------------------------------------------- gist strip

#: the time cursor: black, with a white column either side so it shows on any block
CURSOR_COLOUR = (0, 0, 0)


@dataclass(frozen=True)
class TimedSegment:
    """One meta motion of one finger over [start_s, end_s) seconds."""

    motion: int
    start_s: float
    end_s: float


def _rgb(colour: str) -> tuple[int, int, int]:
    return tuple(int(colour[i : i + 2], 16) for i in (1, 3, 5))  # type: ignore[return-value]


class TimelineStrip:
    """The per-finger meta-motion timeline drawn under video frames.

    One row per finger, a coloured block with the motion number per segment, a cursor at
    the current time and each finger's current block at full colour (the others faded).
    The two full images are drawn once; `draw(t)` only copies columns, so it is cheap.
    """

    LABEL_WIDTH = 56
    FADE = 0.55  # how far the inactive blocks are blended toward white

    def __init__(
        self,
        segments: Mapping[str, Sequence[TimedSegment]],
        width: int,
        *,
        span: tuple[float, float] | None = None,
        row_height: int = 20,
    ) -> None:
        ends = [s.end_s for row in segments.values() for s in row]
        start, end = span if span is not None else (0.0, max(ends, default=1.0))
        if end <= start:
            raise GistSimError(f"the strip's time span must be increasing, got {start}..{end}")
        if width <= self.LABEL_WIDTH + 10:
            raise GistSimError(f"a timeline strip needs more than {self.LABEL_WIDTH + 10} px")
        self.segments = {f: list(segments[f]) for f in FINGERS if f in segments}
        self.width, self.row_height, self.span = width, row_height, (start, end)
        axis_height = row_height
        self.height = 2 * ((len(self.segments) * row_height + axis_height + 1) // 2)  # even
        self._full, self._faded = self._draw_static()

    @classmethod
    def from_gist(
        cls,
        gist: Any,
        width: int,
        *,
        frames: tuple[int, int] | None = None,
        time_scale: float = 1.0,
        offset_s: float = 0.0,
        **options: Any,
    ) -> TimelineStrip:
        """A strip from an `ActionGist` (segments in glove frames), in simulated seconds.

        Glove frame f maps to `offset_s + time_scale * (f - first) / rate_hz`, `first` being
        the start of the `frames` window [first, last) (default the whole gist); segments are
        clipped to that window.
        """
        first, last = frames if frames is not None else (0, gist.n_frames)
        scale = time_scale / gist.rate_hz

        def seconds(frame: float) -> float:
            return offset_s + scale * (frame - first)

        rows = {
            finger: [
                TimedSegment(s.motion, seconds(max(s.start, first)), seconds(min(s.end, last)))
                for s in track.segments
                if s.end > first and s.start < last
            ]
            for finger, track in gist.fingers.items()
        }
        return cls(rows, width, span=(seconds(first), seconds(last)), **options)

    def x_of(self, t: float) -> int:
        """The pixel column of time `t` (clipped to the strip)."""
        start, end = self.span
        fraction = min(max((t - start) / (end - start), 0.0), 1.0)
        return self.LABEL_WIDTH + round(fraction * (self.width - self.LABEL_WIDTH - 1))

    def current_motions(self, t: float) -> dict[str, int | None]:
        """Each finger's meta motion at time `t` (None between or outside segments)."""
        return {
            finger: next((s.motion for s in row if s.start_s <= t < s.end_s), None)
            for finger, row in self.segments.items()
        }

    def _draw_static(self) -> tuple[np.ndarray, np.ndarray]:
        """The strip with every block at full colour, and with every block faded."""
        font = ImageFont.load_default(size=max(8, self.row_height - 7))
        images = []
        for fade in (0.0, self.FADE):
            image = Image.new("RGB", (self.width, self.height), "white")
            pen = ImageDraw.Draw(image)
            for row, (finger, segments) in enumerate(self.segments.items()):
                top = row * self.row_height
                pen.text((4, top + self.row_height / 2), finger, fill="black", font=font, anchor="lm")
                for s in segments:
                    x0, x1 = self.x_of(s.start_s), self.x_of(s.end_s)
                    colour = tuple(round(c + fade * (255 - c)) for c in _rgb(MOTION_COLOURS[s.motion]))
                    pen.rectangle((x0, top + 1, max(x0, x1 - 1), top + self.row_height - 2), fill=colour)
                    if x1 - x0 >= self.row_height * 0.7:
                        pen.text(
                            ((x0 + x1) / 2, top + self.row_height / 2),
                            str(s.motion),
                            fill=(40, 40, 40) if fade else "black",
                            font=font,
                            anchor="mm",
                        )
            self._draw_axis(pen, font)
            images.append(np.asarray(image).copy())
        return images[0], images[1]

    def _draw_axis(self, pen: ImageDraw.ImageDraw, font: ImageFont.FreeTypeFont) -> None:
        """Second ticks along the bottom."""
        top = len(self.segments) * self.row_height
        start, end = self.span
        step = _tick_step(end - start)
        pen.line((self.LABEL_WIDTH, top, self.width - 1, top), fill="grey")
        pen.text((4, top + self.row_height / 2), "t (s)", fill="black", font=font, anchor="lm")
        for tick in np.arange(np.ceil(start / step) * step, end + 1e-9, step):
            x = self.x_of(float(tick))
            pen.line((x, top, x, top + 3), fill="grey")
            anchor = "lt" if x < self.LABEL_WIDTH + 8 else "rt" if x > self.width - 8 else "mt"
            pen.text((x, top + 4), f"{tick:g}", fill="black", font=font, anchor=anchor)

    def draw(self, t: float) -> np.ndarray:
        """The strip at time `t`: faded blocks, current blocks at full colour, a cursor."""
        image = self._faded.copy()
        for row, segments in enumerate(self.segments.values()):
            current = next((s for s in segments if s.start_s <= t < s.end_s), None)
            if current is None:
                continue
            top, bottom = row * self.row_height, (row + 1) * self.row_height
            x0, x1 = self.x_of(current.start_s), self.x_of(current.end_s)
            image[top:bottom, x0:x1] = self._full[top:bottom, x0:x1]
            image[top, x0:x1] = image[bottom - 1, x0:x1] = 0  # outline the current block
            image[top:bottom, x0] = image[top:bottom, max(x0, x1 - 1)] = 0
        x, rows = self.x_of(t), slice(0, len(self.segments) * self.row_height + 4)  # not the labels
        image[rows, max(x - 2, 0) : x + 2] = 255
        image[rows, max(x - 1, 0) : x + 1] = CURSOR_COLOUR
        return image


def _tick_step(duration: float) -> float:
    """A 1-2-5 step giving about six ticks over `duration` seconds."""
    raw = duration / 6
    magnitude = 10 ** np.floor(np.log10(raw))
    return float(next(m * magnitude for m in (1, 2, 5, 10) if m * magnitude >= raw))
