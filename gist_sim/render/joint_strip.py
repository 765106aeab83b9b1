"""Joint trajectories drawn under video frames: for a replay that executes joint angles, not a gist.

The joint-replay baseline (`gist_sim.baseline`) plays the glove's joint angles; a gist strip
under its video would show motions it does not execute. This strip shows what it does: per
digit, one line per joint, the joint's change since the first frame in degrees, on one
vertical scale for all rows (written at the top right), over the same time axis and
cursor as the gist strip (`gist_sim.render.strip.Strip`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from gist_sim.errors import GistSimError
from gist_sim.glove import FINGERS
from gist_sim.render.strip import Strip

#: line colours of a digit's joints, proximal first (Okabe-Ito, readable when colour-blind)
JOINT_COLOURS = ((0, 114, 178), (213, 94, 0), (0, 158, 115), (204, 121, 167), (230, 159, 0))


class JointStrip(Strip):
    """Per digit, its joints' angle changes (degrees) against simulated time, with a cursor.

    `angles_deg` maps a digit to a `(T, joints)` array sampled at `times` (T,) seconds; rows
    follow `FINGERS` order. `span` defaults to the times' range.
    """

    def __init__(
        self,
        times: np.ndarray,
        angles_deg: Mapping[str, np.ndarray],
        width: int,
        *,
        span: tuple[float, float] | None = None,
        row_height: int = 32,
    ) -> None:
        times = np.asarray(times, dtype=float)
        rows = {f: np.asarray(angles_deg[f], dtype=float) for f in FINGERS if f in angles_deg}
        if times.ndim != 1 or len(times) < 2 or not rows:
            raise GistSimError("a joint strip needs two or more times and at least one digit")
        for finger, values in rows.items():
            if values.ndim != 2 or len(values) != len(times):
                raise GistSimError(f"{finger}: expected ({len(times)}, joints) angles, got {values.shape}")
        super().__init__(width, span or (float(times[0]), float(times[-1])), len(rows), row_height)
        self.digits = list(rows)
        changes = {f: v - v[0] for f, v in rows.items()}
        self.scale_deg = max(1.0, max(float(np.abs(v).max()) for v in changes.values()))
        self._image = self._draw_static(times, changes)

    @classmethod
    def from_qpos(
        cls, times: np.ndarray, qpos: np.ndarray, joints: Mapping[str, Sequence[int]], width: int, **options
    ) -> JointStrip:
        """A strip of the qpos columns `joints[digit]` (hinge angles in radians) of a trajectory."""
        qpos = np.asarray(qpos, dtype=float)
        return cls(times, {f: np.degrees(qpos[:, list(c)]) for f, c in joints.items()}, width, **options)

    def _draw_static(self, times: np.ndarray, changes: Mapping[str, np.ndarray]) -> np.ndarray:
        image, pen = self.blank()
        self.label_rows(pen, list(changes))
        half = self.row_height / 2 - 2
        xs = [self.x_of(float(t)) for t in times]
        for row, values in enumerate(changes.values()):
            middle = row * self.row_height + self.row_height / 2
            pen.line((self.LABEL_WIDTH, middle, self.width - 1, middle), fill=(220, 220, 220))
            for j in range(values.shape[1]):
                ys = middle - values[:, j] / self.scale_deg * half
                pen.line(
                    list(zip(xs, ys.tolist(), strict=True)),
                    fill=JOINT_COLOURS[j % len(JOINT_COLOURS)],
                    width=2,
                )
        scale = f"rows +-{self.scale_deg:.0f} deg"  # over the lines' top right corner, on white
        pen.rectangle(pen.textbbox((self.width - 3, 1), scale, font=self.font, anchor="rt"), fill="white")
        pen.text((self.width - 3, 1), scale, fill="grey", font=self.font, anchor="rt")
        return np.asarray(image).copy()

    def draw(self, t: float) -> np.ndarray:
        """The strip at time `t`: the trajectories and a cursor."""
        return self.mark_time(self._image.copy(), t)
