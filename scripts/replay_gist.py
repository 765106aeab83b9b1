#!/usr/bin/env python
"""Replay a demonstration's action gist on the simulated Shadow hand and report the cap rotation.

    python scripts/replay_gist.py --cap 3
    python scripts/replay_gist.py --cap 3 --video out/cap3.mp4 --json out/cap3.json
    python scripts/replay_gist.py --cap 1 --video out/cap1.mp4 --slowmo 10
    python scripts/replay_gist.py --cap 2 --baseline joint-replay

Extracts the gist of the bundled demonstration of cap N (the trial data/refined/capN.json
was refined on, or --demo), executes its twist phase (or --frames) from the scene's
pre-grasp with the committed refined step magnitudes (data/refined/capN.json; at
--cap-diameter the size law of cap N's gist on the demonstration it was refined on
(data/refined/size_law_capN.json where one is committed, else size_law.json, the common
twist's), or with --demo the law of that demonstration's gist; or
--magnitudes, or --refine, which starts from the law at --cap-diameter), and prints the
rotation and timing, the ablation (the rotation with each digit held) and whether the replay
is certified against its refinement's controls (those of --refine, or those the refined record
carries; see gist_sim.replay). All logic lives in gist_sim.replay.
"""

from __future__ import annotations

import argparse
import sys

from gist_sim.cli import ArgumentParser, run_cli
from gist_sim.gist import PRESETS
from gist_sim.replay import BASELINES, replay
from gist_sim.replay_video import MIN_TWIST_VIDEO_S, SLOWMO_RANGE


def frame_range(text: str) -> tuple[int, int]:
    """`START:END` -> (start, end)."""
    try:
        start, end = (int(part) for part in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected START:END in frames, e.g. 314:414, got {text!r}"
        ) from None
    return start, end


def parse(argv: list[str] | None = None) -> argparse.Namespace:
    p = ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__.split("\n\n", 2)[2])
    p.add_argument(
        "--cap", type=int, default=3, choices=(1, 2, 3, 4),
        help="table cap: 1-4 = 30, 40, 55, 70 mm (default: %(default)s)",
    )  # fmt: skip
    p.add_argument(
        "--demo",
        metavar="PATH",
        help="a recording to replay (default: the bundled trial the refined record names)",
    )
    p.add_argument(
        "--frames", type=frame_range, metavar="A:B", help="frames to execute (default: the twist phase)"
    )
    p.add_argument(
        "--magnitudes", metavar="PATH", help="step magnitudes JSON (default: data/refined/capN.json)"
    )
    p.add_argument("--refine", action="store_true", help="refine the magnitudes on this scene first")
    p.add_argument(
        "--no-controls", action="store_true", help="with --refine: skip its controls (certified null)"
    )
    p.add_argument("--hand-xml", metavar="PATH", help="another Shadow hand MJCF (e.g. the Menagerie hand)")
    p.add_argument(
        "--cap-diameter",
        type=float,
        metavar="MM",
        help="any cap size, 25-80 mm: the travels there of the size law of the gist's name "
        "(data/refined/size_law_capN.json where committed, else size_law.json)",
    )
    p.add_argument(
        "--video",
        metavar="OUT.mp4",
        help="write a video: the hand, the cap from above with its angle against the target, the gist "
        "timeline (joint trajectories for --baseline) under the frames",
    )
    p.add_argument(
        "--slowmo",
        type=float,
        metavar="X",
        help=f"video slow motion, {SLOWMO_RANGE[0]:g}-{SLOWMO_RANGE[1]:g} (default: a twist lasts at least "
        f"{MIN_TWIST_VIDEO_S:g} s of video)",
    )
    p.add_argument("--json", metavar="OUT.json", help="write the result as JSON")
    p.add_argument(
        "--baseline", choices=BASELINES, help="replay the glove's joint angles instead of the gist"
    )
    p.add_argument(
        "--preset", choices=tuple(PRESETS), help="gist extractor (default: the refined record's, else robust)"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bars or notices")
    args = p.parse_args(argv)
    for option, needs in (("no_controls", "refine"), ("slowmo", "video")):  # else silently unused
        if (value := getattr(args, option)) is not None and value is not False and not getattr(args, needs):
            flag, wanted = f"--{option.replace('_', '-')}", f"--{needs}"
            p.error(f"{flag} goes with {wanted}: add {wanted}, or leave {flag} out")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)

    def run() -> int:
        result = replay(
            cap=args.cap,
            demo=args.demo,
            frames=args.frames,
            magnitudes=args.magnitudes,
            refine=args.refine,
            hand_xml=args.hand_xml,
            cap_diameter=args.cap_diameter,
            video=args.video,
            json_path=args.json,
            baseline=args.baseline,
            progress=not args.quiet,
            notify=(lambda message: None) if args.quiet else None,
            preset=args.preset,
            controls=not args.no_controls,
            slowmo=args.slowmo,
        )
        print(result.report())
        return 0

    return run_cli(run)


if __name__ == "__main__":
    sys.exit(main())
