"""Pictures and videos: PNG, H.264 MP4, and trajectories rendered to MP4 with a strip under each frame.

`save_png`, `write_video` (H.264 MP4, yuv420p, via imageio-ffmpeg), and `render_video` /
`render_qpos_video` for trajectories, with a tqdm progress bar, optional inset views
(`gist_sim.render.frames.View`) and an optional strip (`gist_sim.render.strip`) under every
frame. Outputs are written to a temporary file and renamed (`gist_sim.files.write_atomically`),
so a failure, Ctrl-C or SIGTERM never leaves a partial file behind, and a SIGKILLed run's
partial file is removed by the next write of that output.
"""

from __future__ import annotations

import contextlib
import errno
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from PIL import Image

from gist_sim import validate
from gist_sim.errors import GistSimError
from gist_sim.files import check_output, write_atomically
from gist_sim.progress import progress_bar
from gist_sim.render.backend import import_mujoco
from gist_sim.render.frames import OffscreenRenderer, View

#: Frame rates a video may have (frames per second of video).
FPS_RANGE = (1.0, 240.0)

if TYPE_CHECKING:
    import mujoco

#: renderer settings for videos on a CPU: no floor mirror pass, no shadow pass, no
#: multisampling (together about 3x the frame rate of the model's settings on llvmpipe;
#: scripts/bench_video.py measures it)
VIDEO_QUALITY: dict[str, Any] = {"reflection": False, "shadows": False, "samples": 0}
#: the x264 speed preset of videos (the encoder runs beside the renderer, in ffmpeg)
X264_PRESET = "veryfast"


class FrameStrip(Protocol):
    """What `render_video` draws under each frame: `draw(t)` is a `(height, width, 3)` image."""

    width: int
    height: int

    def draw(self, t: float) -> np.ndarray: ...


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


def write_video(
    frames: Iterable[np.ndarray], path: str | Path, fps: float = 30.0, *, preset: str = X264_PRESET
) -> int:
    """Encode RGB frames (all one size) as an H.264 yuv420p MP4; returns the frame count.

    `preset` is x264's speed preset (ultrafast ... veryslow: smaller files, slower).
    """
    path = check_output(path, ".mp4")
    validate.number(fps, "fps", *FPS_RANGE, error=GistSimError)  # NaN passed `fps <= 0`; 1e-9 broke ffmpeg
    counted: list[int] = []
    write_atomically(path, lambda temporary: counted.append(_encode(frames, temporary, fps, preset)))
    return counted[0]


def _encode(frames: Iterable[np.ndarray], path: Path, fps: float, preset: str) -> int:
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
        ffmpeg_params=["-preset", preset],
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
    _check_mp4(path)
    return count


def _check_mp4(path: Path) -> None:
    """An OSError (which `write_atomically` names with the output) unless `path` is a whole MP4:
    top-level boxes that end at the end of the file, a `moov` (the index) among them. ffmpeg that
    fails at the end (a full disk) leaves a file without it, and imageio-ffmpeg closes without an
    error, so a truncated video was reported written and replaced a good one."""
    size, offset, boxes = path.stat().st_size, 0, set()
    with path.open("rb") as file:
        while offset < size:
            file.seek(offset)
            header = file.read(16)
            length = int.from_bytes(header[:4], "big")
            if length == 1 and len(header) == 16:  # a 64-bit size follows the type
                length = int.from_bytes(header[8:16], "big")
            elif length == 0:  # the last box runs to the end of the file
                length = size - offset
            if len(header) < 8 or length < 8 or offset + length > size:
                break
            boxes.add(header[4:8])
            offset += length
    if offset != size or b"moov" not in boxes:
        raise OSError(errno.EIO, f"ffmpeg left an incomplete MP4 ({size} bytes; is the disk full?)")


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
    strip: FrameStrip | None = None,
    views: Sequence[View] = (),
    quality: dict[str, Any] | None = None,
    progress: bool = True,
    timings: dict[str, float] | None = None,
) -> int:
    """Render `n_frames` frames to an MP4: `advance(i)` brings `data` to frame i.

    `advance` may step the simulation (`mj_step` for 1/fps s) or set a recorded state. The
    strip, if given, is drawn under each frame with its cursor at `data.time`; `views` are
    inset into each frame; `quality` are `OffscreenRenderer` keywords (default
    `VIDEO_QUALITY`). `timings`, if given, receives the wall seconds spent in `advance`,
    the renderer (views included), the strip and the encoder (the rest: feeding ffmpeg and
    waiting for it), and in all.
    """
    if strip is not None and strip.width != width:
        raise GistSimError(f"the strip is {strip.width} px wide, the frames {width}")
    spent = dict.fromkeys(("advance", "render", "strip"), 0.0)

    def frames(renderer: OffscreenRenderer) -> Iterator[np.ndarray]:
        for i in progress_bar(range(n_frames), desc=f"video {Path(path).name}", unit="frame", shown=progress):
            clock = time.perf_counter()
            advance(i)
            spent["advance"] += (now := time.perf_counter()) - clock
            frame = renderer.render(data)
            spent["render"] += (clock := time.perf_counter()) - now
            if strip is not None:
                frame = np.vstack([frame, strip.draw(data.time)])
                spent["strip"] += time.perf_counter() - clock
            yield frame

    start = time.perf_counter()
    options = VIDEO_QUALITY if quality is None else quality
    with OffscreenRenderer(model, width, height, camera, views=views, **options) as renderer:
        spent["setup"] = time.perf_counter() - start
        count = write_video(frames(renderer), path, fps)
    spent["total"] = time.perf_counter() - start
    spent["encode"] = spent["total"] - sum(spent[k] for k in ("setup", "advance", "render", "strip"))
    if timings is not None:
        timings.update(spent)
    return count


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
    mj = import_mujoco()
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
