"""The cap seen from straight above, inset into every video frame, with its angle and the target.

From the closeup camera the fingertips hide the cap and its white marker for most of a
twist on the small caps. Seen from above the palm hides it on every cap, so this view leaves
the palm, wrist and forearm out and draws the digits see-through: the marker stays in sight
on every cap size, and the fingertips' places on the rim stay readable. The camera is chosen
per cap: centred on the cap's axis, at a height that frames the cap with a margin for the
fingertips. Over the view, `decorate` draws the marker's start direction (grey), the target
direction (green, thin lines at its tolerance), the turn so far (an arc) and the angle
in degrees.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from gist_sim.errors import GistSimError
from gist_sim.render.backend import import_mujoco

if TYPE_CHECKING:
    import mujoco

    from gist_sim.scene import Scene

#: how opaque the digits are drawn in the view from above
DIGIT_ALPHA = 0.3
#: the half-width framed around the cap's axis: the radius times this, plus the margin
FRAME_RADII, FRAME_MARGIN_M = 1.25, 0.012
START_COLOUR, TARGET_COLOUR, TURN_COLOUR = (170, 170, 170), (40, 200, 80), (255, 210, 40)


class CapView:
    """A top-down view of a scene's cap in the rectangle `rect` = (left, top, size, size) px.

    Angles are the cap hinge's, in degrees, positive = unscrewing (anticlockwise from above,
    as the view shows it: world x to the right, world y up). `target_deg` and
    `tolerance_deg` are the rotation the replay aims for, from the cap's angle at
    construction (the pre-grasp's, unless `start_deg` is given).
    """

    def __init__(
        self,
        scene: Scene,
        rect: tuple[int, int, int, int],
        *,
        target_deg: float = 90.0,
        tolerance_deg: float = 5.0,
        start_deg: float | None = None,
    ) -> None:
        if rect[2] != rect[3]:
            raise GistSimError(f"the cap view is square; got {rect[2]}x{rect[3]} px")
        mj = import_mujoco()
        model = scene.model
        self.rect, self.target_deg, self.tolerance_deg = rect, target_deg, tolerance_deg
        self.cap_qpos = scene.cap_qpos_index
        pregrasp_deg = float(np.degrees(scene.pregrasp_qpos[self.cap_qpos]))
        self.start_deg = pregrasp_deg if start_deg is None else start_deg
        radius, height = scene.cap.radius_m, scene.cap.height_m
        self.half_width_m = FRAME_RADII * radius + FRAME_MARGIN_M
        fovy = math.radians(model.vis.global_.fovy)
        self.camera = mj.MjvCamera()
        self.camera.type = mj.mjtCamera.mjCAMERA_FREE
        at_rest = scene.reset(mj.MjData(model))  # the cap's world position (body_pos is its parent's frame)
        self.camera.lookat[:] = at_rest.xpos[scene.cap_body_id] + [0.0, 0.0, height]
        self.camera.distance = self.half_width_m / math.tan(fovy / 2)
        self.camera.azimuth, self.camera.elevation = 90.0, -90.0  # image up = world +y
        self.option = mj.MjvOption()
        self.cap_radius_px = radius / self.half_width_m * rect[3] / 2
        self.alpha = _geom_alphas(scene)
        self._font = ImageFont.load_default(size=max(10, rect[3] // 14))

    def configure(self, scene: mujoco.MjvScene) -> None:
        """No shadows, mirror or sky: they cost time and show nothing from above."""
        flags = import_mujoco().mjtRndFlag
        for flag in (flags.mjRND_SHADOW, flags.mjRND_REFLECTION, flags.mjRND_SKYBOX):
            scene.flags[flag] = False

    def adjust(self, scene: mujoco.MjvScene, data: mujoco.MjData) -> None:
        """Digits see-through, the rest of the hand and its mount left out (alpha 0)."""
        geom = import_mujoco().mjtObj.mjOBJ_GEOM
        for g in scene.geoms[: scene.ngeom]:
            if g.objtype == geom and self.alpha[g.objid] < 1.0:
                g.rgba[3] = self.alpha[g.objid]

    def angle_deg(self, data: mujoco.MjData) -> float:
        """The cap's rotation from the start, degrees."""
        return math.degrees(data.qpos[self.cap_qpos]) - self.start_deg

    def decorate(self, region: np.ndarray, data: mujoco.MjData) -> None:
        """Start and target directions, the turn so far and its angle, over the view."""
        image = Image.fromarray(region)
        pen = ImageDraw.Draw(image)
        size = region.shape[0]
        centre = (region.shape[1] / 2, size / 2)
        reach = 0.47 * size  # the direction lines run to near the edge of the view
        turned = self.angle_deg(data)

        def point(angle_deg: float, length: float) -> tuple[float, float]:
            a = math.radians(self.start_deg + angle_deg)  # world angle; image y points down
            return centre[0] + length * math.cos(a), centre[1] - length * math.sin(a)

        for angle, colour, width in (
            (0.0, START_COLOUR, 3),
            (self.target_deg, TARGET_COLOUR, 3),
            (self.target_deg - self.tolerance_deg, TARGET_COLOUR, 1),
            (self.target_deg + self.tolerance_deg, TARGET_COLOUR, 1),
        ):
            pen.line([point(angle, self.cap_radius_px + 2), point(angle, reach)], fill=colour, width=width)
        arc = 0.75 * reach + 0.25 * self.cap_radius_px
        lo, hi = sorted((-(self.start_deg + turned), -self.start_deg))
        if hi - lo > 0.5:
            pen.arc([centre[0] - arc, centre[1] - arc, centre[0] + arc, centre[1] + arc], lo, hi,
                    fill=TURN_COLOUR, width=3)  # fmt: skip
        text = f"cap {turned:+.1f} deg\ntarget {self.target_deg:g} +- {self.tolerance_deg:g}"
        bottom_left = (
            4,
            size - 2 * (self._font.size + 4) - 2,
        )  # the target and start lines point up and right
        pen.multiline_text(
            bottom_left, text, fill="white", font=self._font, stroke_width=2, stroke_fill="black"
        )
        pen.rectangle([0, 0, region.shape[1] - 1, size - 1], outline="white")
        region[:] = np.asarray(image)


def _geom_alphas(scene: Scene) -> np.ndarray:
    """Per geom: DIGIT_ALPHA for the digits, 0 for the rest of the hand and its mount, 1 else."""
    model = scene.model
    digit_bodies = {int(model.jnt_bodyid[j]) for g in scene.finger_groups.values() for j in g.joints}
    from gist_sim.scene import MOUNT_BODY

    mount = model.body(MOUNT_BODY).id
    alpha = np.ones(model.ngeom)
    for geom in range(model.ngeom):
        body = int(model.geom_bodyid[geom])
        chain = [body]
        while chain[-1] != 0:
            chain.append(int(model.body_parentid[chain[-1]]))
        if digit_bodies & set(chain):
            alpha[geom] = DIGIT_ALPHA
        elif mount in chain:
            alpha[geom] = 0.0
    return alpha
