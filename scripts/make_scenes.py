"""Regenerate scenes/bottle_caps/cap1.xml .. cap4.xml from the CapSpec table and the project hand.

Run after changing gist_sim/scene/, gist_sim/grasp/ or assets/shadow_hand/right_hand.xml;
tests/test_scene.py fails while the committed files are out of date.
"""

from __future__ import annotations

from pathlib import Path

from gist_sim.cli import ArgumentParser, add_update_committed, refuse_outputs_with_update_committed, run_cli
from gist_sim.files import check_outputs, regenerated_path
from gist_sim.paths import HAND_XML, SCENES_DIR
from gist_sim.scene import CAPS, write_scene_files


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out-dir", type=Path, help="folder for capN.xml (default: out/scenes/bottle_caps)")
    add_update_committed(parser, "scenes/bottle_caps/")
    args = parser.parse_args(argv)
    refuse_outputs_with_update_committed(parser, args, "--out-dir")

    def run() -> int:
        args.out_dir = args.out_dir or regenerated_path(SCENES_DIR, args.update_committed)
        scenes = {f"scene {n}": (args.out_dir / f"cap{n}.xml", ".xml") for n in CAPS}
        outputs = {"--out-dir": (args.out_dir, "/")} | scenes
        check_outputs(outputs, [HAND_XML], committed=list(outputs) if args.update_committed else ())
        for path in write_scene_files(args.out_dir):
            print(f"wrote {path}")
        return 0

    return run_cli(run)


if __name__ == "__main__":
    raise SystemExit(main())
