"""The video of a replay: the hand, the cap from above with its angle, a strip, in slow motion.

`write_replay_video` is what `scripts/replay_gist.py --video` runs (through
`gist_sim.replay.replay`). Every frame is the closeup camera's view with the cap seen from
above inset in its top right corner (`gist_sim.render.CapView`: the marker in sight on every
cap, the angle against the target drawn on it), over a strip whose time axis is the whole
rollout: the gist the policy executes and its hold (idle), or for the joint-replay baseline, which
executes no gist, the digits' joint trajectories (`gist_sim.render.JointStrip`). The video runs
`slowmo` times slower than simulated time; by default a twist lasts at least
`MIN_TWIST_VIDEO_S` seconds of video.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np

from gist_sim import scene as scenes
from gist_sim import validate
from gist_sim.policy import IDLE_MOTION, PolicyTiming, stroke_gist
from gist_sim.sim import RolloutResult
from gist_sim.trial import Trial

if TYPE_CHECKING:
    from gist_sim import render

VIDEO_FPS = 30.0
VIDEO_SIZE = (640, 480)
#: the shortest a twist (the rollout without its hold) may last in a video by default, seconds
MIN_TWIST_VIDEO_S = 5.0
#: the slow-motion factors a video may use
SLOWMO_RANGE = (0.1, 100.0)
#: the inset view of the cap from above: its side and its gap to the frame's top right corner, px
CAP_VIEW_SIZE, CAP_VIEW_GAP = 200, 8


class Replayed(Protocol):
    """What a video needs of a replay (`gist_sim.replay.ReplayResult` has it)."""

    method: str  # "gist" or a baseline name
    rotation: RolloutResult
    trial: Trial
    timing: PolicyTiming


@dataclass(frozen=True)
class VideoInfo:
    """A written video: its length, its slow motion, and the wall time it took (apart)."""

    frames: int
    fps: float
    slowmo: float
    wall_s: float
    breakdown_s: dict[str, float]  # gist_sim.render.render_video's timings

    @property
    def length_s(self) -> float:
        """How long the video plays, seconds."""
        return self.frames / self.fps

    def line(self, path: Path) -> str:
        """The line the script prints."""
        return (
            f"video {path}: {self.length_s:.1f} s long ({self.frames} frames at {self.fps:g} fps, "
            f"slow motion {self.slowmo:g}x); written in {self.wall_s:.1f} s wall "
            f"({self.frames / max(self.wall_s, 1e-9):.1f} frames/s)"
        )


def default_slowmo(replayed: Replayed) -> float:
    """The slow motion that makes the twist (the rollout less its hold) last at least
    `MIN_TWIST_VIDEO_S` of video, in steps of 0.5, never faster than real time and never slower
    than `--slowmo` allows (a 0.02 s joint-replay window asked for 250x: 9,151 frames)."""
    twist_s = max(replayed.rotation.sim_time_s - replayed.timing.hold_s, 1e-3)
    return min(max(1.0, math.ceil(2 * MIN_TWIST_VIDEO_S / twist_s) / 2), SLOWMO_RANGE[1])


def cap_view(
    scene: scenes.Scene, start_deg: float, target_deg: float, tolerance_deg: float
) -> render.CapView:
    """The inset of a replay video: the cap from above in the frame's top right corner."""
    from gist_sim import render

    width = VIDEO_SIZE[0]
    rect = (width - CAP_VIEW_SIZE - CAP_VIEW_GAP, CAP_VIEW_GAP, CAP_VIEW_SIZE, CAP_VIEW_SIZE)
    return render.CapView(
        scene, rect, target_deg=target_deg, tolerance_deg=tolerance_deg, start_deg=start_deg
    )


def write_replay_video(
    scene: scenes.Scene,
    replayed: Replayed,
    path: Path,
    *,
    fps: float = VIDEO_FPS,
    slowmo: float | None = None,
    target_deg: float = 90.0,
    tolerance_deg: float = 5.0,
    progress: bool = True,
) -> VideoInfo:
    """Render the rollout at `fps`, `slowmo` times slower than simulated time (default
    `default_slowmo`), with the cap seen from above in the top right corner (its angle
    against the target drawn on it) and a strip over the whole rollout under the frames: the
    gist the policy executes, or for a joint-replay baseline the digits' joint trajectories."""
    from gist_sim import render

    r, trial, timing = replayed.rotation, replayed.trial, replayed.timing
    slowmo = default_slowmo(replayed) if slowmo is None else validate.number(slowmo, "slowmo", *SLOWMO_RANGE)
    validate.number(fps, "fps", *render.FPS_RANGE)
    width, height = VIDEO_SIZE
    times = r.time_s
    shown = np.arange(int(np.floor(times[-1] * fps * slowmo + 1e-9)) + 1) / (fps * slowmo)
    picks = np.minimum(np.round(shown / r.timestep).astype(int), len(times) - 1)
    span = (0.0, float(times[-1]))
    if replayed.method == "gist":  # the policy executes the gist's stroke, then holds (idle)
        stroke = render.TimelineStrip.from_gist(
            stroke_gist(trial.executed, timing), width, time_scale=timing.time_scale
        )
        hold = [render.TimedSegment(IDLE_MOTION, stroke.span[1], span[1])] if span[1] > stroke.span[1] else []
        strip = render.TimelineStrip({f: row + hold for f, row in stroke.segments.items()}, width, span=span)
    else:
        qpos_of = scene.model.jnt_qposadr
        joints = {f: [int(qpos_of[j]) for j in g.joints] for f, g in scene.finger_groups.items()}
        strip = render.JointStrip.from_qpos(times, r.qpos, joints, width, span=span)
    view = cap_view(scene, float(np.degrees(r.qpos[0, scene.cap_qpos_index])), target_deg, tolerance_deg)
    timings: dict[str, float] = {}
    clock = time.perf_counter()
    count = render.render_qpos_video(
        scene.model,
        r.qpos[picks],
        path,
        times=times[picks],
        fps=fps,
        width=width,
        height=height,
        camera=scenes.CAMERA,
        strip=strip,
        views=[view],
        progress=progress,
        timings=timings,
    )
    return VideoInfo(count, fps, slowmo, time.perf_counter() - clock, timings)
