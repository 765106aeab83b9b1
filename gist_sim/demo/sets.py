"""The committed demonstration sets under `data/` and how `write_demos` regenerates each."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from gist_sim.demo.demonstration import DEMO_SEED
from gist_sim.demo.files import DEMOS_DIR, demo_files, write_demos
from gist_sim.demo.sensor import DEFAULT_SENSOR, FLICKER_PER_S, SensorModel
from gist_sim.demo.variants import PAPER
from gist_sim.paths import DATA_DIR


@dataclass(frozen=True)
class DemoSet:
    """A committed folder of demonstrations and how `write_demos` makes it."""

    folder: Path
    caps: tuple[int, ...]
    trials: int
    sensor: SensorModel
    variants: tuple[str, ...] = (PAPER,)

    def files(self) -> list[str]:
        """The names of the files `write` writes."""
        return demo_files(self.caps, self.trials, self.variants)

    def write(self, out_dir: str | Path | None = None, seed: int = DEMO_SEED) -> list[Path]:
        """Write the set into `out_dir` (default: its committed folder)."""
        folder = self.folder if out_dir is None else out_dir
        return write_demos(folder, self.caps, self.trials, seed, self.sensor, self.variants)


#: The default sensor with the calibrated rest flicker (`FLICKER_PER_S`).
FLICKER_SENSOR = SensorModel(flicker_per_s=FLICKER_PER_S)

#: The committed demonstration sets (`scripts/make_demos.py --set NAME`): the shipped paper
#: twists, the same trials with rest flicker, and the twist variants (with flicker) on cap 3.
DEMO_SETS: dict[str, DemoSet] = {
    "demos": DemoSet(DEMOS_DIR, (1, 2, 3, 4), 5, DEFAULT_SENSOR),
    "demos_flicker": DemoSet(DATA_DIR / "demos_flicker", (1, 2, 3, 4), 5, FLICKER_SENSOR),
    "demos_variants": DemoSet(
        DATA_DIR / "demos_variants", (3,), 4, FLICKER_SENSOR, ("still_middle_ring", "still_first", "tighten")
    ),
}
