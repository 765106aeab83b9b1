"""Offscreen rendering: the GL backend, frames and inset views, PNG and MP4, strips under frames.

One concept per module, lowest first: `backend` (EGL or OSMesa, chosen from `MUJOCO_GL`
before mujoco is imported), `frames` (`OffscreenRenderer`: RGB frames from a camera, inset
views, per-pixel geom ids), `strip` (the time axis with a cursor, and the gist timeline),
`joint_strip` (joint trajectories, for the joint-replay baseline), `video` (PNG, MP4,
trajectories to MP4), `cap_view` (the cap from above with its angle against the target).
Every public name is importable from `gist_sim.render` as before the split; importing this
package does not import mujoco.
"""

from gist_sim.render.backend import (
    BACKEND_NAMES,
    GL_PACKAGES,
    backend_candidates,
    bound_candidates,
    gl_backend,
    no_backend_message,
    platform_backends,
    probe_backend,
    require_window_display,
    select_backend,
)
from gist_sim.render.cap_view import CapView
from gist_sim.render.frames import OffscreenRenderer, View
from gist_sim.render.joint_strip import JointStrip
from gist_sim.render.strip import CURSOR_COLOUR, Strip, TimedSegment, TimelineStrip
from gist_sim.render.video import (
    FPS_RANGE,
    VIDEO_QUALITY,
    even_size,
    render_qpos_video,
    render_video,
    save_png,
    write_video,
)

__all__ = [
    "BACKEND_NAMES",
    "CURSOR_COLOUR",
    "FPS_RANGE",
    "GL_PACKAGES",
    "VIDEO_QUALITY",
    "CapView",
    "JointStrip",
    "OffscreenRenderer",
    "Strip",
    "TimedSegment",
    "TimelineStrip",
    "View",
    "backend_candidates",
    "bound_candidates",
    "even_size",
    "gl_backend",
    "no_backend_message",
    "platform_backends",
    "probe_backend",
    "require_window_display",
    "render_qpos_video",
    "render_video",
    "save_png",
    "select_backend",
    "write_video",
]
