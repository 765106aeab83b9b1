"""Figures: the sweeps against each swept parameter, and the Fig. 5 reproduction."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from gist_sim import gist, glove
from gist_sim.demo import Demonstration
from gist_sim.evaluate.report import Evaluation
from gist_sim.files import write_atomically


def plot_sweeps(evaluation: Evaluation, out_dir: str | Path) -> list[Path]:
    """PNGs of accuracy and edit score against each swept parameter (`eval_<parameter>.png`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    labels = {
        "noise_counts": "read noise std (counts)",
        "tremor_deg": "tremor amplitude (deg)",
        "wander_counts": "slow wander std (counts)",
    }
    for parameter, sweep in evaluation.sweeps.items():
        fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
        if parameter == "sigma":
            for ax, key in zip(axes, ("accuracy", "edit"), strict=True):
                ax.plot(sweep["sigmas"], sweep[key], "o-", color="C0", label="GMRF")
                ax.set_xscale("log")
                ax.set_xticks(sweep["sigmas"], [f"{s:g}" for s in sweep["sigmas"]])
                ax.set_xlabel("sigma (frames)")
            twin = axes[1].twinx()
            twin.plot(sweep["sigmas"], sweep["segments_per_truth_segment"], "s--", color="C3")
            twin.set_ylabel("segments per true segment", color="C3")
            fig.suptitle("GMRF extractor against sigma (shipped demos, default sensor model)")
        else:
            for name, rows in sweep["methods"].items():
                style = "o-" if name.startswith("GMRF") else "s--"
                for ax, key in zip(axes, ("accuracy", "edit"), strict=True):
                    ax.plot(sweep["values"], rows[key], style, label=name)
            for ax in axes:
                ax.axvline(sweep["default"], color="grey", lw=0.8, ls=":")
                ax.set_xlabel(labels.get(parameter, parameter))
            axes[1].legend(fontsize=8, loc="best")
            fig.suptitle(f"Sweep of the sensor model: {labels.get(parameter, parameter)} (dotted: default)")
        axes[0].set_ylabel("frame accuracy (%)")
        axes[1].set_ylabel("segmental edit score")
        for ax in axes:
            ax.grid(alpha=0.3)
        path = out_dir / f"eval_{parameter.removesuffix('_counts').removesuffix('_deg')}.png"
        write_atomically(path, lambda temporary, fig=fig: fig.savefig(temporary, dpi=110, format="png"))
        plt.close(fig)
        written.append(path)
    return written


def plot_fig5(demonstrations: Sequence[Demonstration], path: str | Path, sigma: float = 5.0) -> Path:
    """Fig. 5 reproduction: per cap the twist phase of trial 1 and the cap's consensus, stacked."""
    from gist_sim import plot

    by_cap: dict[int, list[tuple[Demonstration, gist.ActionGist]]] = {}
    for d in demonstrations:
        start, end = d.truth.phase_range("twist")
        g = gist.extract(d.recording, channel_map=glove.CYBERGLOVE_MAP, sigma=sigma).slice(start, end)
        by_cap.setdefault(int(d.truth.cap or 0), []).append((d, g))
    gists, titles = [], []
    for cap, items in sorted(by_cap.items()):
        first_trial, first_gist = items[0]
        gists += [first_gist, gist.consensus([g for _, g in items])]
        diameter = first_trial.truth.cap_diameter_mm
        titles += [
            f"cap {cap} ({diameter:g} mm), trial {first_trial.truth.trial}: twist phase",
            f"cap {cap}: consensus of {len(items)} trials",
        ]
    path = Path(path)
    plot.plot_gists(gists, path, titles=titles)
    return path
