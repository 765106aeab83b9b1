"""A replay played in MuJoCo's interactive viewer (`gist-sim view --cap 3`), where a display exists.

`play` opens `mujoco.viewer.launch_passive` on the replay's scene and shows its recorded
states at `slowmo` times slower than simulated time, looping until the window is closed:
the user turns the camera while the hand turns the cap. The viewer needs a window system;
without one (`DISPLAY` and `WAYLAND_DISPLAY` unset, or a window that cannot open) the user gets
one line saying so and how to get a video instead.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from gist_sim.errors import GistSimError
from gist_sim.scene import Scene


def video_instead(cap: int, options: Sequence[str] = ()) -> str:
    """What to do without a display: the replay's command that writes the same replay as a video
    (`options`: the view's own, each with its value, e.g. ["--cap-diameter 40"])."""
    command = ["python scripts/replay_gist.py", f"--cap {cap}", *options, f"--video out/cap{cap}.mp4"]
    return "write a video instead: " + " ".join(command)


def require_display(cap: int, environ: Mapping[str, str] = os.environ, options: Sequence[str] = ()) -> None:
    """A one-line `GistSimError` unless a display is named and GLFW can open it (the message
    carries `video_instead(cap, options)`).

    MuJoCo's viewer exits the process when GLFW cannot start, so GLFW is tried here first.
    """
    instead = video_instead(cap, options)
    if not (environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY")):
        raise GistSimError(
            f"gist-sim view needs a display (DISPLAY and WAYLAND_DISPLAY are unset); {instead}"
        )
    import glfw

    errors: list[str] = []
    previous = glfw.set_error_callback(lambda code, text: errors.append(_text(text)))
    try:
        if not glfw.init():
            why = errors[-1] if errors else "glfw.init() failed"
            raise GistSimError(f"gist-sim view cannot open the display ({why}); {instead}")
        glfw.terminate()
    finally:
        glfw.set_error_callback(previous)


def _text(text: bytes | str) -> str:
    return text.decode(errors="replace") if isinstance(text, bytes) else str(text)


def play(
    scene: Scene,
    qpos: np.ndarray,
    times: np.ndarray,
    *,
    slowmo: float = 1.0,
    loop: bool = True,
    launch: Callable[..., Any] | None = None,
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
) -> int:
    """Show the states `qpos` (T, nq) at `times` (T,) s in a passive viewer; the frames shown.

    Each shown state is the last one due at the wall time (so a slow machine drops states,
    never lags); after the last state the replay starts again if `loop`, else returns.
    `launch` defaults to `mujoco.viewer.launch_passive` (tests pass a stand-in).
    """
    import mujoco

    if launch is None:
        import mujoco.viewer

        launch = mujoco.viewer.launch_passive
    data = mujoco.MjData(scene.model)
    try:
        handle = launch(scene.model, data)
    except Exception as error:  # GLFW without a usable window system raises various types
        raise GistSimError(
            f"the MuJoCo viewer cannot open a window ({' '.join(str(error).split())})"
        ) from error
    shown, times = 0, np.asarray(times, dtype=float) - times[0]
    with handle:
        while handle.is_running():
            start = clock()
            index = 0
            while handle.is_running() and index < len(times) - 1:
                due = (clock() - start) / slowmo
                index = int(np.searchsorted(times, due, side="right")) - 1
                with handle.lock():
                    data.qpos[:] = qpos[max(index, 0)]
                    mujoco.mj_forward(scene.model, data)
                handle.sync()
                shown += 1
                next_due = times[min(index + 1, len(times) - 1)] * slowmo
                sleep(max(0.0, next_due - (clock() - start)))
            if not loop:
                break
    return shown
