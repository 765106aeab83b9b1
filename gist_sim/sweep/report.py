"""A sweep's results summarised: the success table per axis value, and three figures.

Success is a rotation within 90 +- 5 deg (`within_tolerance`); `certified` counts the cells whose
verdict is true (a replay cell's verdict is at most None: it runs no controls; with `ablation`
it is False when the rotation misses or a weak digit carries it). Figures (matplotlib, Agg):
rotation over diameter per hand with the tolerance band, the demonstration x diameter heatmap
of the mean rotation, and the success and certified rates per value of each axis.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gist_sim.files import write_atomically
from gist_sim.replay import TARGET_DEG, TOLERANCE_DEG

Row = dict[str, Any]
#: The axes a table and the rate figure break the results down by, with their labels.
AXES: dict[str, str] = {
    "demo": "demonstration",
    "cap_diameter_mm": "cap diameter (mm)",
    "hand": "hand",
    "perturbation_seed": "perturbation seed (-1: nominal)",
}


def _rates(rows: Sequence[Row]) -> dict[str, float]:
    rotations = np.array([r["rotation_deg"] for r in rows], dtype=float)
    finite = rotations[np.isfinite(rotations)]
    return {
        "cells": len(rows),
        "within": float(np.mean([bool(r["within_tolerance"]) for r in rows])),
        "certified": float(np.mean([r["certified"] is True for r in rows])),
        "undecided": float(np.mean([r["certified"] is None for r in rows])),
        "mean": float(finite.mean()) if finite.size else math.nan,
        "sd": float(finite.std()) if finite.size else math.nan,
        "errors": sum(r["error"] is not None for r in rows),
    }


def demo_label(demo: str) -> str:
    """A short name of a demo axis value: a file's stem, or "demonstrator S (variant)"."""
    if not demo.startswith("demonstrator "):
        return Path(demo).stem
    fields = dict(part.split("=", 1) for part in demo.split()[1:])
    return f"demonstrator {fields['seed']} ({fields['variant']}, cap {fields['cap']})"


def _by(rows: Sequence[Row], axis: str) -> dict[Any, list[Row]]:
    groups: dict[Any, list[Row]] = {}
    for row in sorted(rows, key=lambda r: r[axis]):
        groups.setdefault(row[axis], []).append(row)
    return groups


def success_table(rows: Sequence[Row]) -> str:
    """A Markdown table: all cells, then per value of every axis with more than one value."""
    head = (f"| axis | value | cells | within {TARGET_DEG:g} +- {TOLERANCE_DEG:g} | certified | "
            "certified unknown | rotation mean +- sd (deg) | errors |")  # fmt: skip
    lines = [head, "|---|---|---|---|---|---|---|---|"]

    def line(axis: str, value: object, group: Sequence[Row]) -> str:
        s = _rates(group)
        return (f"| {axis} | {value} | {s['cells']} | {s['within']:.0%} | {s['certified']:.0%} | "
                f"{s['undecided']:.0%} | {s['mean']:+.1f} +- {s['sd']:.1f} | {s['errors']} |")  # fmt: skip

    lines.append(line("all", "", rows))
    for axis in AXES:
        groups = _by(rows, axis)
        if len(groups) > 1:
            lines += [line(axis, value, group) for value, group in groups.items()]
    return "\n".join(lines)


def figure_paths(stem: str | Path) -> dict[str, Path]:
    """Per figure of a report (`_FIGURES`), its file `<stem>_<figure>.png`."""
    stem = Path(stem)
    return {name: stem.with_name(f"{stem.name}_{name}.png") for name in _FIGURES}


def write_figures(rows: Sequence[Row], stem: str | Path) -> list[Path]:
    """The figures of `figure_paths(stem)` (rotation over diameter, the success heatmap, the
    rates); returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    for name, path in figure_paths(stem).items():
        fig = _FIGURES[name](plt, rows)
        write_atomically(path, lambda temporary, fig=fig: fig.savefig(temporary, dpi=110, format="png"))
        plt.close(fig)
        written.append(path)
    return written


def _rotation_figure(plt: Any, rows: Sequence[Row]) -> Any:
    """Rotation over diameter, one colour per hand: every cell, and the mean +- sd per diameter."""
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    ax.axhspan(TARGET_DEG - TOLERANCE_DEG, TARGET_DEG + TOLERANCE_DEG, color="0.85",
               label=f"target {TARGET_DEG:g} +- {TOLERANCE_DEG:g} deg")  # fmt: skip
    for k, (hand, group) in enumerate(_by(rows, "hand").items()):
        colour = f"C{k}"
        ax.plot([r["cap_diameter_mm"] for r in group], [r["rotation_deg"] for r in group], ".",
                color=colour, alpha=0.3)  # fmt: skip
        by_size = _by(group, "cap_diameter_mm")
        stats = [_rates(g) for g in by_size.values()]
        ax.errorbar(list(by_size), [s["mean"] for s in stats], yerr=[s["sd"] for s in stats], fmt="o-",
                    color=colour, capsize=3, label=f"{hand} hand: mean +- sd")  # fmt: skip
    ax.set_xlabel(AXES["cap_diameter_mm"])
    ax.set_ylabel("cap rotation (deg)")
    ax.set_title("Rotation over cap diameter")
    ax.legend(fontsize=8)
    return fig


def cell_label(value: float) -> str:
    """A heatmap cell's mean rotation in whole degrees ("" for no rows; -0.2 reads "0", not "-0")."""
    return "" if np.isnan(value) else str(round(value))


def _heatmap_figure(plt: Any, rows: Sequence[Row]) -> Any:
    """Mean rotation per (demonstration, diameter), over hands and perturbation seeds."""
    demos, sizes = list(_by(rows, "demo")), list(_by(rows, "cap_diameter_mm"))
    grid = np.full((len(demos), len(sizes)), np.nan)
    for (i, demo), (j, size) in ((a, b) for a in enumerate(demos) for b in enumerate(sizes)):
        cells = [r for r in rows if r["demo"] == demo and r["cap_diameter_mm"] == size]
        grid[i, j] = _rates(cells)["mean"] if cells else np.nan
    fig, ax = plt.subplots(figsize=(1.6 + 0.9 * len(sizes), 1.4 + 0.45 * len(demos)), constrained_layout=True)
    image = ax.imshow(grid, cmap="coolwarm", vmin=0.0, vmax=2 * TARGET_DEG, aspect="auto")
    for (i, j), value in np.ndenumerate(grid):
        ax.text(j, i, cell_label(value), ha="center", va="center", fontsize=7)
    ax.set_xticks(range(len(sizes)), [f"{s:g}" for s in sizes])
    ax.set_yticks(range(len(demos)), [demo_label(d) for d in demos], fontsize=7)
    ax.set_xlabel(AXES["cap_diameter_mm"])
    fig.colorbar(image, ax=ax, label="mean rotation (deg)")
    ax.set_title("Mean rotation (deg)")
    return fig


def _rates_figure(plt: Any, rows: Sequence[Row]) -> Any:
    """Per axis, the within-tolerance and certified rates of each value."""
    fig, axes = plt.subplots(len(AXES), 1, figsize=(8, 2.4 * len(AXES)), constrained_layout=True)
    for ax, (axis, label) in zip(axes, AXES.items(), strict=True):
        groups = _by(rows, axis)
        stats = [_rates(g) for g in groups.values()]
        x = np.arange(len(groups))
        ax.bar(x - 0.2, [s["within"] for s in stats], 0.4, label="within tolerance")
        ax.bar(x + 0.2, [s["certified"] for s in stats], 0.4, label="certified")
        names = [demo_label(v) if axis == "demo" else str(v) for v in groups]
        ax.set_xticks(x, names, fontsize=7, rotation=20 if axis == "demo" else 0)
        ax.set_ylim(0, 1)
        ax.set_ylabel("rate")
        ax.set_title(label, fontsize=9)
    axes[0].legend(fontsize=8)
    return fig


#: The figures of a report, by the suffix of their file names, and what draws each.
_FIGURES = {"rotation": _rotation_figure, "heatmap": _heatmap_figure, "rates": _rates_figure}
