"""The regression gate: a sweep's rows against a baseline's, cell by cell (matched by `cell_id`).

A cell regresses when its `certified` verdict changed (true, false or None), its rotation moved
by more than the tolerance (or became or stopped being NaN), or it is in the baseline but not in
the results. Cells only in the results are new, not regressions.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

Row = dict[str, Any]


@dataclass(frozen=True)
class Comparison:
    """The gate's verdict: one line per regressed cell."""

    regressions: tuple[str, ...]
    compared: int
    new: int
    tolerance_deg: float

    @property
    def passed(self) -> bool:
        return not self.regressions

    def report(self) -> str:
        verdict = "passed" if self.passed else f"FAILED: {len(self.regressions)} cells regressed"
        head = (f"compared {self.compared} cells against the baseline (rotation tolerance "
                f"{self.tolerance_deg:g} deg, {self.new} new): {verdict}")  # fmt: skip
        return "\n".join([head, *self.regressions])


def _name(row: Row) -> str:
    return (f"cell {row['cell_index']} ({row['demo']}, {row['cap_diameter_mm']:g} mm, {row['hand']} hand, "
            f"seed {row['perturbation_seed']})")  # fmt: skip


def compare_rows(rows: Sequence[Row], baseline: Sequence[Row], tolerance_deg: float) -> Comparison:
    """Every baseline cell checked against its row in `rows`."""
    current = {r["cell_id"]: r for r in rows}
    lines = []
    for old in baseline:
        new = current.get(old["cell_id"])
        if new is None:
            lines.append(f"{_name(old)}: in the baseline, not in the results")
            continue
        problems = []
        if new["certified"] != old["certified"]:
            problems.append(f"certified {old['certified']} -> {new['certified']}")
        was, now = old.get("within_tolerance"), new.get("within_tolerance")
        if was is not None and now is not None and was != now:  # a replay cell's only verdict
            problems.append(f"within the target's tolerance {was} -> {now}")
        a, b = old["rotation_deg"], new["rotation_deg"]
        if math.isnan(a) != math.isnan(b) or (not math.isnan(a) and abs(b - a) > tolerance_deg):
            problems.append(f"rotation {a:+.2f} -> {b:+.2f} deg (moved {b - a:+.2f})")
        if problems:
            lines.append(f"{_name(new)}: {'; '.join(problems)}")
    known = {r["cell_id"] for r in baseline}
    return Comparison(
        tuple(lines), len(baseline), sum(r["cell_id"] not in known for r in rows), tolerance_deg
    )
