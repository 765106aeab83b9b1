"""The certification benchmark: each table cap's own gist should be certified, every other gist not.

For each table cap the bundled trial the replay executes (`gist_sim.trial.DEFAULT_TRIALS`),
and for each twist variant of `gist_sim.demo` (`VARIANTS` other than the paper's: fingers held
still, the tightening turn) a demonstration generated on that cap with a demonstrator seed
apart from the committed sets' (`DEMO_SEED`), is refined with `refine_cap` and certified with
`certify_cap` (the mirrored gist refined with the same budget, the idle gist, the ablation).
The issue's targets: every cap certified, every variant not (`EXPECTED`: except
`still_middle_ring`, whose first finger still makes its twist). `scripts/certify_table.py`
prints it.
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gist_sim.certify import certify_cap
from gist_sim.demo import DEMO_SEED, DEMO_SETS, PAPER, VARIANTS, demo_name, generate_trial, save_demo
from gist_sim.progress import progress_bar
from gist_sim.refine import CapRefinement, RefineSettings, refine_cap

#: The variants whose gist is not the paper's twist.
OTHER_VARIANTS: tuple[str, ...] = tuple(v for v in VARIANTS if v != PAPER)
#: Whether a gist should be certified: the paper's twist yes; a gist whose first finger (the
#: digit that alone turns the cap about 86 deg on this hand) is held still or that twists the
#: other way, no; `still_middle_ring` either way: its first finger still makes its motion 5,
#: so a success carried by that finger is the demonstrated gist's (None: no target).
EXPECTED: dict[str, bool | None] = {
    PAPER: True, "still_first": False, "tighten": False, "thumb_only": False, "still_middle_ring": None,
}  # fmt: skip
#: The demonstrator seed of the generated variants: not `DEMO_SEED`, so not the committed trials.
TABLE_SEED = DEMO_SEED + 1


@dataclass(frozen=True)
class TableRow:
    """One refined and certified demonstration: the cap, which gist, and the report keys."""

    cap: int
    variant: str  # PAPER: the cap's bundled trial
    demo: str  # the demonstration's file name
    converged: bool
    rotation_deg: float
    report: dict[str, Any]  # the certification's keys (`Certification.to_json`)

    @classmethod
    def of(cls, refined: CapRefinement, variant: str) -> TableRow:
        """The row of a certified refinement (`certify_cap`) of `variant` on its cap."""
        keys = refined.replay_json()
        report = {k: keys[k] for k in ("held_axes", "specificity", "ablation", "certified", "certification")}
        return cls(refined.cap, variant, refined.trial.path.name, refined.result.converged,
                   refined.replay.rotation_deg, report)  # fmt: skip

    @property
    def expected(self) -> bool | None:
        """The target (`EXPECTED`): certified or not; None: either."""
        return EXPECTED[self.variant]

    @property
    def meets_target(self) -> bool:
        return self.expected is None or self.report["certified"] is self.expected

    def to_json(self) -> dict[str, Any]:
        return {"cap": self.cap, "variant": self.variant, "demo": self.demo, "converged": self.converged,
                "rotation_deg": self.rotation_deg, **self.report,
                "target_certified": self.expected}  # fmt: skip


def certify_table(
    caps: Sequence[int] = (1, 2, 3, 4),
    variants: Sequence[str] = OTHER_VARIANTS,
    seed: int = TABLE_SEED,
    settings: RefineSettings | None = None,
    preset: str = "robust",
    robust_copies: int | None = None,
    progress: bool = False,
) -> list[TableRow]:
    """Refine (`settings`, `preset`, `robust_copies`: as `refine_cap`) and certify each cap's
    bundled trial, then trial 1 of each variant on each cap (generated with `seed` into a
    temporary folder, sensor as the committed variants set's)."""
    jobs = [(cap, PAPER) for cap in caps] + [(cap, v) for v in variants for cap in caps]
    sensor = DEMO_SETS["demos_variants"].sensor
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for cap, variant in _progress(jobs, progress):
            demo = None
            if variant != PAPER:
                generated = generate_trial(cap, 1, sensor=sensor, seed=seed, variant=variant)
                demo, _ = save_demo(generated, Path(folder) / f"{demo_name(cap, 1, variant)}.csv")
            refined = refine_cap(cap, demo=demo, settings=settings, robust_copies=robust_copies,
                                 preset=preset)  # fmt: skip
            refined = certify_cap(refined)
            rows.append(TableRow.of(refined, variant))
    return rows


def _progress(jobs: list[tuple[int, str]], shown: bool):
    return progress_bar(jobs, desc="certify", unit="demo", shown=shown, leave=False)


def _digits(names: Sequence[str]) -> str:
    return ", ".join(names) or "-"


def table_markdown(rows: Sequence[TableRow]) -> str:
    """A Markdown table, one row per demonstration, with the target met or missed."""
    columns = ("cap", "demo", "converged", "rotation", "mirrored", "idle", "margin", "carrying",
               "axes held (carried a search)", "undetermined axis carrying", "weak", "certified",
               "target")  # fmt: skip
    lines = ["| " + " | ".join(columns) + " |", "|---" * len(columns) + "|"]
    for r in rows:
        s, why = r.report["specificity"], r.report["certification"]
        certified = {True: "yes", False: "no", None: "-"}[r.report["certified"]]
        lines.append(
            f"| {r.cap} | {r.demo.removesuffix('.csv')} | {'yes' if r.converged else 'no'} | "
            f"{r.rotation_deg:+.1f} | {s['mirrored_deg']:+.1f} | {s['idle_deg']:+.1f} | "
            f"{s['margin_deg']:.1f} | "
            f"{_digits(why['carrying_digits'])} | {_digits(r.report['held_axes'])} | "
            f"{_digits(why['carrying_axes'])} | "
            f"{_digits(why['weak_digits'])} | {certified} | "
            f"{'n/a' if r.expected is None else 'met' if r.meets_target else 'MISSED'} |"
        )
    return "\n".join(lines)
