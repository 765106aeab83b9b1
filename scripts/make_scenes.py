"""Regenerate scenes/bottle_caps/cap1.xml .. cap4.xml from the CapSpec table and the project hand.

Run after changing gist_sim/scene.py, gist_sim/grasp.py or assets/shadow_hand/right_hand.xml;
tests/test_scene.py fails while the committed files are out of date.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from gist_sim.paths import SCENES_DIR
from gist_sim.scene import write_scene_files


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out-dir", type=Path, default=SCENES_DIR, help="folder for capN.xml")
    args = parser.parse_args()
    for path in write_scene_files(args.out_dir):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
