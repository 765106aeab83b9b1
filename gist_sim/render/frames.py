"""RGB frames of a model from a camera, rendered offscreen, with optional inset views.

`OffscreenRenderer` owns one GL context and one `MjrContext` and renders `(height, width, 3)`
uint8 frames from a named camera; close it (or use `with`), and any renderer still open is
closed at interpreter exit before EGL tears its display down. Inset views (`View`: e.g. the
cap seen from above, `gist_sim.render.cap_view`) are rendered into their rectangles of the
same frame buffer and read back with it, one read per frame; `segment` gives the geom seen
at each pixel of a view, for checking what a camera shows.
"""

from __future__ import annotations

import atexit
import weakref
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from gist_sim.errors import GistSimError
from gist_sim.render.backend import BACKEND_NAMES, create_gl_context, gl_backend, import_mujoco, one_line

if TYPE_CHECKING:
    import mujoco


class View(Protocol):
    """A second camera drawn into the rectangle `rect` = (left, top, width, height) px of each frame."""

    rect: tuple[int, int, int, int]
    camera: mujoco.MjvCamera
    option: mujoco.MjvOption

    def configure(self, scene: mujoco.MjvScene) -> None:
        """Set the view's render flags once, on its own scene."""

    def adjust(self, scene: mujoco.MjvScene, data: mujoco.MjData) -> None:
        """Change the scene's geoms after each update (e.g. see-through fingers)."""

    def decorate(self, region: np.ndarray, data: mujoco.MjData) -> None:
        """Draw over the view's pixels (a writable `(height, width, 3)` slice of the frame)."""


#: where `segment` moves the see-through geoms: far beyond any camera's far plane
FAR_AWAY_M = 1e9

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
    dominates (Menagerie's 8192 renders 640x480 at 2 frames/s, 2048 at 4.5). `reflection`
    False skips the floor's mirror pass, `shadows` False the shadow pass, and `samples` sets
    the multisampling (None: the model's), all for speed on a CPU
    (`gist_sim.render.video.VIDEO_QUALITY`). `views` are drawn over each frame. The model
    itself is left unchanged.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        width: int = 640,
        height: int = 480,
        camera: str | None = None,
        *,
        max_shadow_size: int = 2048,
        reflection: bool = True,
        shadows: bool = True,
        samples: int | None = None,
        views: Sequence[View] = (),
    ) -> None:
        if width < 1 or height < 1:
            raise GistSimError(f"image size must be positive, got {width}x{height}")
        for view in views:
            left, top, w, h = view.rect
            if left < 0 or top < 0 or w < 1 or h < 1 or left + w > width or top + h > height:
                raise GistSimError(f"a view at {view.rect} does not fit a {width}x{height} frame")
        mj = import_mujoco()
        self.model, self.width, self.height = model, width, height
        self.camera = _camera(mj, model, camera)
        self._mjr: mujoco.MjrContext | None = None
        self._gl = create_gl_context(width, height)
        if not _open_renderers:  # one registration, the latest: it runs before EGL's own exit handler
            atexit.unregister(_close_open_renderers)
            atexit.register(_close_open_renderers)
        _open_renderers.add(self)
        try:
            self._mjr = _mjr_context(mj, model, width, height, max_shadow_size, samples)
        except Exception as error:  # e.g. "gladLoadGL error": the GL library is unusable
            self.close()
            if "framebuffer is not complete" in str(error):  # the GL library works; the size does not
                raise GistSimError(
                    f"the {BACKEND_NAMES[gl_backend()]} OpenGL context cannot make a {width}x{height} image "
                    f"({one_line(error)}); choose a smaller size (Mesa takes at most 16384 pixels a side)"
                ) from error
            raise GistSimError(
                f"MuJoCo cannot use the {BACKEND_NAMES[gl_backend()]} OpenGL context ({one_line(error)}); "
                "start again with the other MUJOCO_GL (egl or osmesa)"
            ) from error
        self._scene = mj.MjvScene(model, maxgeom=10_000)
        self._scene.flags[mj.mjtRndFlag.mjRND_REFLECTION] = reflection
        self._scene.flags[mj.mjtRndFlag.mjRND_SHADOW] = shadows
        self._option = mj.MjvOption()
        self._rect = mj.MjrRect(0, 0, width, height)
        self._pixels = np.empty((height, width, 3), dtype=np.uint8)
        self.views = list(views)
        self._view_scenes = [mj.MjvScene(model, maxgeom=10_000) for _ in self.views]
        for view, scene in zip(self.views, self._view_scenes, strict=True):
            view.configure(scene)

    def _gl_rect(self, rect: tuple[int, int, int, int]) -> mujoco.MjrRect:
        """An `MjrRect` (origin bottom left) of an image rectangle (origin top left)."""
        left, top, w, h = rect
        return import_mujoco().MjrRect(left, self.height - top - h, w, h)

    def _update_view(self, k: int, data: mujoco.MjData) -> mujoco.MjvScene:
        mj, view, scene = import_mujoco(), self.views[k], self._view_scenes[k]
        mj.mjv_updateScene(self.model, data, view.option, None, view.camera, mj.mjtCatBit.mjCAT_ALL, scene)
        view.adjust(scene, data)
        return scene

    def render(self, data: mujoco.MjData) -> np.ndarray:
        """The current state of `data` as a new `(height, width, 3)` uint8 image, views included."""
        mj = self._current()
        mj.mjv_updateScene(
            self.model, data, self._option, None, self.camera, mj.mjtCatBit.mjCAT_ALL, self._scene
        )
        mj.mjr_render(self._rect, self._scene, self._mjr)
        for k, view in enumerate(self.views):
            mj.mjr_render(self._gl_rect(view.rect), self._update_view(k, data), self._mjr)
        mj.mjr_readPixels(self._pixels, None, self._rect, self._mjr)
        frame = np.flipud(self._pixels).copy()
        for view in self.views:
            left, top, w, h = view.rect
            view.decorate(frame[top : top + h, left : left + w], data)
        return frame

    def segment(self, data: mujoco.MjData, view: int) -> np.ndarray:
        """The geom id seen at each pixel of view `view` (-1: nothing), `(height, width)` int.

        The view's scene is rendered as it is drawn, with the geoms it makes see-through
        (alpha below 1) left out: what is behind them counts as seen.
        """
        mj = self._current()
        scene = self._update_view(view, data)
        opaque = [g for g in scene.geoms[: scene.ngeom] if g.rgba[3] >= 1.0]
        seen = {g.segid: g.objid if g.objtype == mj.mjtObj.mjOBJ_GEOM else -1 for g in opaque}
        for g in scene.geoms[: scene.ngeom]:
            if g.rgba[3] < 1.0:  # segmentation draws every geom opaque: move these out of sight
                g.pos[:] = FAR_AWAY_M
        flags = mj.mjtRndFlag
        scene.flags[flags.mjRND_SEGMENT] = scene.flags[flags.mjRND_IDCOLOR] = True
        rect = self._gl_rect(self.views[view].rect)
        pixels = np.empty((rect.height, rect.width, 3), dtype=np.uint8)
        try:
            mj.mjr_render(rect, scene, self._mjr)
            mj.mjr_readPixels(pixels, None, rect, self._mjr)
        finally:
            scene.flags[flags.mjRND_SEGMENT] = scene.flags[flags.mjRND_IDCOLOR] = False
        code = np.flipud(pixels).astype(np.int64) @ np.array([1, 1 << 8, 1 << 16]) - 1  # segid + 1 coded
        lookup = np.full(max(scene.ngeom, 1) + 1, -1, dtype=np.int64)
        for segid, geom in seen.items():
            lookup[segid] = geom
        return np.where((code >= 0) & (code < scene.ngeom), lookup[np.clip(code, 0, scene.ngeom)], -1)

    def _current(self) -> Any:
        """mujoco, with this renderer's context made current; an error if it is closed."""
        if self._mjr is None:
            raise GistSimError("this renderer is closed; create a new OffscreenRenderer")
        self._gl.make_current()
        return import_mujoco()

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
    mj: Any, model: mujoco.MjModel, width: int, height: int, max_shadow_size: int, samples: int | None
) -> mujoco.MjrContext:
    """An offscreen `MjrContext` of the given size; the model's settings are restored after."""
    global_, quality = model.vis.global_, model.vis.quality
    saved = global_.offwidth, global_.offheight, quality.shadowsize, quality.offsamples
    global_.offwidth, global_.offheight = width, height
    quality.shadowsize = min(quality.shadowsize, max_shadow_size)
    quality.offsamples = quality.offsamples if samples is None else samples
    try:
        context = mj.MjrContext(model, mj.mjtFontScale.mjFONTSCALE_150)
    finally:
        global_.offwidth, global_.offheight, quality.shadowsize, quality.offsamples = saved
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
