"""A picture of the search: every candidate's rotation against the rollouts spent."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gist_sim.files import write_atomically
from gist_sim.refine.objective import RefineResult

STAGE_COLOURS = {"sweep": "#7f7f7f", "screen": "#bcbd22", "probe": "#17becf", "verify": "#9467bd",
                 "line": "#d62728", "cma": "#1f77b4", "centre": "#2ca02c",
                 "polish": "#ff7f0e"}  # fmt: skip


def plot_history(results: dict[str, RefineResult], path: str | Path) -> Path:
    """One panel per refinement: each candidate's rotation against the rollouts spent so far.

    Marker colour is the stage, hollow markers lost the cap, the band is target +- tolerance,
    the star the reported best.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    n = len(results)
    cols = min(n, 2)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(6.0 * cols, 3.6 * rows), squeeze=False)
    for ax, (label, result) in zip(axes.flat, results.items(), strict=False):
        s = result.settings
        ax.axhspan(
            s.target_deg - s.tolerance_deg, s.target_deg + s.tolerance_deg, color="#2ca02c", alpha=0.15
        )
        spent = np.cumsum([e.rollouts for e in result.history])
        for stage, colour in STAGE_COLOURS.items():
            for held in (True, False):
                picked = [(x, e.outcome.rotation_deg) for x, e in zip(spent, result.history, strict=True)
                          if e.stage == stage and e.held == held]  # fmt: skip
                if picked:
                    xs, ys = zip(*picked, strict=True)
                    ax.scatter(xs, ys, s=22, label=stage if held else None,
                               facecolors=colour if held else "none", edgecolors=colour)  # fmt: skip
        best = result.best
        ax.scatter(
            [spent[best.index]], [best.outcome.rotation_deg], marker="*", s=160, color="black", zorder=5
        )
        state = "converged" if result.converged else "not converged"
        ax.set_title(f"{label}: {best.outcome.rotation_deg:.1f} deg, {state} in {result.rollouts} rollouts")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_xlabel("rollouts spent")
        ax.set_ylabel("cap rotation (deg)")
        ax.set_ylim(min(-30.0, ax.get_ylim()[0]), max(150.0, min(ax.get_ylim()[1], 250.0)))
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    axes.flat[0].legend(loc="lower right", fontsize=8, ncol=2)
    fig.tight_layout()
    path = write_atomically(path, lambda temporary: fig.savefig(temporary, dpi=110, format="png"))
    plt.close(fig)
    return path
