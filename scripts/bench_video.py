"""Where a replay video's time goes, and the frames/s it is written at (640x480; target >= 10).

    python scripts/bench_video.py --cap 3

First the real thing: one cap's replay video (`gist_sim.replay_video.write_replay_video`, the
default slow motion), its wall time split into setting the state, rendering (the closeup
camera and the inset), drawing the strip and encoding (feeding ffmpeg and waiting for it).
Then, interleaved over --rounds so that the load of a shared machine falls on every
configuration alike, the renderer alone in the settings of before (the model's: floor mirror,
2048 shadow map, its multisampling, no inset) and of now (`VIDEO_QUALITY`, without and with
the inset), and the encoder alone at x264 presets medium (before) and veryfast (now). The
load average is printed beside the figures.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from gist_sim import render
from gist_sim.cli import ArgumentParser, positive_int, run_cli

TARGET_FPS = 10.0


def _load() -> str:
    return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg()) + f" on {os.cpu_count()} cores"


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__.splitlines()[0], epilog=__doc__.split("\n\n", 2)[2])
    parser.add_argument("--cap", type=int, default=3, choices=(1, 2, 3, 4), help="table cap (default 3)")
    parser.add_argument("--frames", type=positive_int, default=30, help="frames per timing (default 30)")
    parser.add_argument(
        "--rounds", type=positive_int, default=3,
        help="timings per configuration; the best counts (default: %(default)s)",
    )  # fmt: skip
    args = parser.parse_args(argv)
    render.gl_backend()  # before mujoco is imported
    with tempfile.TemporaryDirectory(prefix="bench-video-") as folder:
        return _bench(args, Path(folder))


def _bench(args: argparse.Namespace, folder: Path) -> int:
    """Print the figures; the videos go to `folder`."""
    import mujoco

    from gist_sim import replay, scene
    from gist_sim.replay_video import VIDEO_SIZE, cap_view, write_replay_video

    print(_load(), f"({render.BACKEND_NAMES[render.gl_backend()]})")
    result = replay.replay(cap=args.cap, progress=False, notify=lambda message: None)
    cap = result.scene
    info = write_replay_video(cap, result, folder / "replay.mp4", progress=False)
    parts = info.breakdown_s
    per_frame = {k: 1000 * parts[k] / info.frames for k in ("advance", "render", "strip", "encode")}
    print(f"cap {args.cap} replay {info.line(Path('replay.mp4'))}; target >= {TARGET_FPS:g} frames/s")
    print(
        f"  setup {parts['setup']:.2f} s; per frame: "
        + ", ".join(f"{k} {v:.1f} ms" for k, v in per_frame.items())
    )

    width, height = VIDEO_SIZE
    data = mujoco.MjData(cap.model)
    picks = np.linspace(0, len(result.rotation.qpos) - 1, args.frames).astype(int)
    view = cap_view(cap, 0.0, replay.TARGET_DEG, replay.TOLERANCE_DEG)
    configurations = {
        "before: model settings, no inset": ({}, []),
        "now: VIDEO_QUALITY, no inset": (render.VIDEO_QUALITY, []),
        "now: VIDEO_QUALITY, cap inset": (render.VIDEO_QUALITY, [view]),
    }
    renderers = {
        name: render.OffscreenRenderer(cap.model, width, height, scene.CAMERA, views=views, **quality)
        for name, (quality, views) in configurations.items()
    }
    best = dict.fromkeys(renderers, np.inf)
    frames: list[np.ndarray] = []
    for _ in range(args.rounds):
        for name, renderer in renderers.items():
            frames = []
            clock = time.perf_counter()
            for i in picks:
                data.qpos[:] = result.rotation.qpos[i]
                mujoco.mj_forward(cap.model, data)
                frames.append(renderer.render(data))
            best[name] = min(best[name], (time.perf_counter() - clock) / len(picks))
    for renderer in renderers.values():
        renderer.close()
    before = best["before: model settings, no inset"]
    print(f"renderer alone, {width}x{height}, best of {args.rounds} x {args.frames} frames:")
    for name, seconds in best.items():
        rate = f"{1000 * seconds:6.1f} ms/frame  {1 / seconds:5.1f} frames/s"
        print(f"  {name:<36} {rate}  x{before / seconds:.2f}")

    presets = {"medium": np.inf, "veryfast": np.inf}
    for _ in range(args.rounds):
        for preset in presets:
            clock = time.perf_counter()
            render.write_video(frames, folder / f"{preset}.mp4", preset=preset)
            presets[preset] = min(presets[preset], (time.perf_counter() - clock) / len(frames))
    print("encoder alone (the last frames, in-process feed and ffmpeg):")
    for preset, seconds in presets.items():
        size = (folder / f"{preset}.mp4").stat().st_size / 1000
        speedup = presets["medium"] / seconds
        print(f"  x264 {preset:<9} {1000 * seconds:6.1f} ms/frame  {size:7.0f} kB  x{speedup:.2f}")
    print(_load())
    return 0 if info.frames / info.wall_s >= TARGET_FPS else 1


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
