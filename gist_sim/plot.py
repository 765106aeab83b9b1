"""Fig. 5-style timelines of action gists: one row per finger, one coloured box per segment."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from gist_sim.errors import GistSimError  # noqa: E402
from gist_sim.files import write_atomically  # noqa: E402
from gist_sim.gist import IDLE, ActionGist  # noqa: E402

#: A fixed colour per motion: opening 1-4 cool, closing 5-8 warm, idle 9 grey.
MOTION_COLOURS: dict[int, str] = {
    1: "#1f77b4", 2: "#17becf", 3: "#2ca02c", 4: "#9467bd",
    5: "#d62728", 6: "#ff7f0e", 7: "#e377c2", 8: "#bcbd22",
    IDLE: "#c7c7c7",
}  # fmt: skip
MOTION_NAMES: dict[int, str] = {
    1: "1 open v3+ v4+", 2: "2 open v3- v4+", 3: "3 open v3- v4-", 4: "4 open v3+ v4-",
    5: "5 close v3+ v4+", 6: "6 close v3- v4+", 7: "7 close v3- v4-", 8: "8 close v3+ v4-",
    IDLE: "9 idle",
}  # fmt: skip
#: Segments narrower than this fraction of the axis get no number (it would not fit).
MIN_LABEL_FRACTION = 0.012
#: Panels in one picture at most (each is 2.4 inches tall; more would make an unreadable PNG).
MAX_PANELS = 20


def _default_title(gist: ActionGist, k: int) -> str:
    if gist.consensus is not None:
        return f"consensus of {len(gist.consensus.trials)} trials"
    return Path(gist.source).name if gist.source else f"gist {k + 1}"


def _draw_gist(ax: plt.Axes, gist: ActionGist, title: str, width: int) -> None:
    """One gist: fingers top to bottom, boxes coloured by motion and numbered; x to `width`."""
    names = list(gist.fingers)
    for row, name in enumerate(names):
        y = len(names) - 1 - row
        spans: dict[int, list[tuple[int, int]]] = {}  # one bar collection per motion: fast for any count
        for motion, start, end in gist.fingers[name].segments:
            spans.setdefault(motion, []).append((start, end - start))
            if end - start >= MIN_LABEL_FRACTION * width:
                ax.text((start + end) / 2, y, str(motion), ha="center", va="center", fontsize=8)
        for motion, bars in spans.items():
            ax.broken_barh(bars, (y - 0.4, 0.8), color=MOTION_COLOURS[motion])
    labels = names
    if gist.consensus is not None:
        labels = [f"{n} ({gist.consensus.fingers[n].agreement:.0%})" for n in names]
    ax.set_yticks(range(len(names)), labels[::-1])
    ax.set_ylim(-0.6, len(names) - 0.4)
    ax.set_xlim(0, width)
    ax.set_xlabel("frame")
    ax.set_title(title, fontsize=10, loc="left", parse_math=False)  # "$" in a file name is no TeX
    rate = gist.rate_hz
    seconds = ax.secondary_xaxis("top", functions=(lambda f: f / rate, lambda s: s * rate))
    seconds.set_xlabel("time [s]")


def plot_gists(
    gists: Sequence[ActionGist],
    path: str | os.PathLike[str],
    titles: Sequence[str] | None = None,
    phases: Sequence[tuple[str, int]] | None = None,
) -> None:
    """Write a PNG with the gists stacked (for comparing trials), one panel each.

    All panels share the frame range of the longest gist; the top axis of each is in seconds.
    `phases` (name, first frame) draws dashed lines, e.g. a recording's annotation.
    """
    if not gists:
        raise GistSimError("nothing to plot: give at least one gist")
    if len(gists) > MAX_PANELS:
        raise GistSimError(f"{len(gists)} gists in one picture: at most {MAX_PANELS}; plot them in groups")
    empty = [k + 1 for k, g in enumerate(gists) if g.n_frames == 0]
    if empty:
        raise GistSimError(f"gist {empty[0]} has no frames; nothing to draw")
    if titles is not None and len(titles) != len(gists):
        raise GistSimError(f"got {len(titles)} titles for {len(gists)} gists")
    if titles is None:
        titles = [_default_title(g, k) for k, g in enumerate(gists)]
    width = max(g.n_frames for g in gists)
    fig, axes = plt.subplots(len(gists), 1, figsize=(10, 2.4 * len(gists) + 0.8), squeeze=False)
    try:
        for ax, gist, title in zip(axes[:, 0], gists, titles, strict=True):
            _draw_gist(ax, gist, title, width)
            if phases:  # a strip under the little finger for the phase names
                ax.set_ylim(-1.3, len(gist.fingers) - 0.4)
            for name, frame in phases or ():
                ax.axvline(frame, color="black", linestyle="--", linewidth=0.8)
                ax.text(frame + 1, -0.95, name, fontsize=7, va="center", ha="left", parse_math=False)
        legend = [Patch(color=MOTION_COLOURS[m], label=MOTION_NAMES[m]) for m in MOTION_COLOURS]
        fig.legend(handles=legend, loc="lower center", ncol=5, fontsize=8, frameon=False)
        fig.tight_layout(rect=(0, 0.08, 1, 1))
        write_atomically(Path(path), lambda p: fig.savefig(p, dpi=120, format="png"))
    finally:
        plt.close(fig)
