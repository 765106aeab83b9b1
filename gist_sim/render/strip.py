"""Strips under video frames: a time axis with a cursor, and the gist timeline drawn on it.

A strip is drawn once as full images; `draw(t)` only copies and marks columns, so it costs
well under a millisecond per frame. `Strip` holds what every strip shares (the time axis in
simulated seconds, the label column, the cursor); `TimelineStrip` draws each finger's meta
motions on it (`gist_sim.render.joint_strip.JointStrip` draws joint angles).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from gist_sim.errors import GistSimError
from gist_sim.glove import FINGERS
from gist_sim.plot import MOTION_COLOURS

#: the time cursor: black, with a white column either side so it shows on any block
CURSOR_COLOUR = (0, 0, 0)


class Strip:
    """A panel `width` px wide: `rows` labelled rows over a time axis spanning `span` seconds."""

    LABEL_WIDTH = 56

    def __init__(self, width: int, span: tuple[float, float], rows: int, row_height: int) -> None:
        start, end = span
        if end <= start:
            raise GistSimError(f"the strip's time span must be increasing, got {start}..{end}")
        if width <= self.LABEL_WIDTH + 10:
            raise GistSimError(f"a strip needs more than {self.LABEL_WIDTH + 10} px")
        self.width, self.row_height, self.span = width, row_height, (start, end)
        self.rows_height = rows * row_height
        self.height = 2 * ((self.rows_height + row_height + 1) // 2)  # rows, the axis; even
        self.font = ImageFont.load_default(size=max(8, min(row_height, 20) - 7))

    def x_of(self, t: float) -> int:
        """The pixel column of time `t` (clipped to the strip)."""
        start, end = self.span
        fraction = min(max((t - start) / (end - start), 0.0), 1.0)
        return self.LABEL_WIDTH + round(fraction * (self.width - self.LABEL_WIDTH - 1))

    def blank(self) -> tuple[Image.Image, ImageDraw.ImageDraw]:
        """A white image of the strip's size with its time axis, and a pen on it."""
        image = Image.new("RGB", (self.width, self.height), "white")
        pen = ImageDraw.Draw(image)
        top, (start, end) = self.rows_height, self.span
        step = _tick_step(end - start)
        pen.line((self.LABEL_WIDTH, top, self.width - 1, top), fill="grey")
        pen.text((4, top + self.row_height / 2), "sim t (s)", fill="black", font=self.font, anchor="lm")
        for tick in np.arange(np.ceil(start / step) * step, end + 1e-9, step):
            x = self.x_of(float(tick))
            pen.line((x, top, x, top + 3), fill="grey")
            anchor = "lt" if x < self.LABEL_WIDTH + 8 else "rt" if x > self.width - 8 else "mt"
            pen.text((x, top + 4), f"{tick:g}", fill="black", font=self.font, anchor=anchor)
        return image, pen

    def label_rows(self, pen: ImageDraw.ImageDraw, labels: Sequence[str]) -> None:
        """Write one label per row in the label column."""
        for row, label in enumerate(labels):
            top = row * self.row_height
            pen.text((4, top + self.row_height / 2), label, fill="black", font=self.font, anchor="lm")

    def mark_time(self, image: np.ndarray, t: float) -> np.ndarray:
        """Draw the cursor at time `t` into `image` (over the rows, not the labels); returns it."""
        x, rows = self.x_of(t), slice(0, self.rows_height + 4)
        image[rows, max(x - 2, 0) : x + 2] = 255
        image[rows, max(x - 1, 0) : x + 1] = CURSOR_COLOUR
        return image


@dataclass(frozen=True)
class TimedSegment:
    """One meta motion of one finger over [start_s, end_s) seconds."""

    motion: int
    start_s: float
    end_s: float


def _rgb(colour: str) -> tuple[int, int, int]:
    return tuple(int(colour[i : i + 2], 16) for i in (1, 3, 5))  # type: ignore[return-value]


class TimelineStrip(Strip):
    """The per-finger meta-motion timeline drawn under video frames.

    One row per finger, a coloured block with the motion number per segment, a cursor at
    the current time and each finger's current block at full colour (the others faded).
    """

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
        self.segments = {f: list(segments[f]) for f in FINGERS if f in segments}
        super().__init__(width, span or (0.0, max(ends, default=1.0)), len(self.segments), row_height)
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

    def current_motions(self, t: float) -> dict[str, int | None]:
        """Each finger's meta motion at time `t` (None between or outside segments)."""
        return {
            finger: None if (s := self._segment_at(row, t)) is None else s.motion
            for finger, row in self.segments.items()
        }

    def _segment_at(self, segments: Sequence[TimedSegment], t: float) -> TimedSegment | None:
        """The segment at `t`: [start, end), the one that ends the span also at its end (a
        video's last frame showed no current block)."""
        end = self.span[1]
        return next((s for s in segments if s.start_s <= t < s.end_s or t == s.end_s == end), None)

    def _draw_static(self) -> tuple[np.ndarray, np.ndarray]:
        """The strip with every block at full colour, and with every block faded."""
        images = []
        for fade in (0.0, self.FADE):
            image, pen = self.blank()
            self.label_rows(pen, list(self.segments))
            for row, segments in enumerate(self.segments.values()):
                top = row * self.row_height
                for s in segments:
                    x0, x1 = self.x_of(s.start_s), self.x_of(s.end_s)
                    colour = tuple(round(c + fade * (255 - c)) for c in _rgb(MOTION_COLOURS[s.motion]))
                    pen.rectangle((x0, top + 1, max(x0, x1 - 1), top + self.row_height - 2), fill=colour)
                    if x1 - x0 >= self.row_height * 0.7:
                        pen.text(
                            ((x0 + x1) / 2, top + self.row_height / 2),
                            str(s.motion),
                            fill=(40, 40, 40) if fade else "black",
                            font=self.font,
                            anchor="mm",
                        )
            images.append(np.asarray(image).copy())
        return images[0], images[1]

    def draw(self, t: float) -> np.ndarray:
        """The strip at time `t`: faded blocks, current blocks at full colour, a cursor."""
        image = self._faded.copy()
        for row, segments in enumerate(self.segments.values()):
            current = self._segment_at(segments, t)
            if current is None:
                continue
            top, bottom = row * self.row_height, (row + 1) * self.row_height
            x0, x1 = self.x_of(current.start_s), self.x_of(current.end_s)
            image[top:bottom, x0:x1] = self._full[top:bottom, x0:x1]
            image[top, x0:x1] = image[bottom - 1, x0:x1] = 0  # outline the current block
            image[top:bottom, x0] = image[top:bottom, max(x0, x1 - 1)] = 0
        return self.mark_time(image, t)


def _tick_step(duration: float) -> float:
    """A 1-2-5 step giving about six ticks over `duration` seconds."""
    raw = duration / 6
    magnitude = 10 ** np.floor(np.log10(raw))
    return float(next(m * magnitude for m in (1, 2, 5, 10) if m * magnitude >= raw))
