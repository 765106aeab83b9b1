"""Sets of demonstrations, labelled by the methods and scored against the truth."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gist_sim import demo
from gist_sim.demo import FINGERS, Demonstration
from gist_sim.errors import GistSimError
from gist_sim.evaluate.fidelity import CEILING, twist_fidelity, visible_truth
from gist_sim.evaluate.methods import Labelling, Method
from gist_sim.evaluate.scores import MethodScores
from gist_sim.progress import progress_bar


def label_demo(demonstration: Demonstration, method: Method) -> dict[str, np.ndarray]:
    return method.run(demonstration.recording).labels


def label_all(
    demonstrations: Sequence[Demonstration], methods: Sequence[Method], progress: bool = False
) -> dict[str, list[Labelling]]:
    """Every method's labelling of every demonstration, in order; `progress` shows a bar (the
    labelling is most of an evaluation's time, PELT most of that)."""
    runs = [(m, d) for m in methods for d in demonstrations]
    labellings: dict[str, list[Labelling]] = {m.name: [] for m in methods}
    bar = progress_bar(runs, desc="labelling (method x recording)", unit="run", shown=progress, leave=False)
    for m, d in bar:
        labellings[m.name].append(m.run(d.recording))
    return labellings


def score_labellings(
    demonstrations: Sequence[Demonstration], labellings: dict[str, list[Labelling]]
) -> dict[str, MethodScores]:
    """Each method's labellings (`label_all`) against the truth."""
    out = {name: MethodScores() for name in labellings}
    for name, results in labellings.items():
        for d, result in zip(demonstrations, results, strict=True):
            twist = d.truth.phase_range("twist")
            for f in FINGERS:
                confidence = None if result.confidence is None else result.confidence[f]
                out[name].fingers[f].add(result.labels[f], d.truth.labels[f], twist, confidence)
    return out


def score_methods(
    demonstrations: Sequence[Demonstration], methods: Sequence[Method]
) -> dict[str, MethodScores]:
    """Every method on every demonstration against the truth."""
    return score_labellings(demonstrations, label_all(demonstrations, methods))


def demo_paths(directory: str | Path) -> list[Path]:
    """The recordings of the demonstrations (csv + truth) in `directory`; an error says what is
    missing (a command checks its folders with this before any work)."""
    directory = Path(directory)
    if not directory.is_dir():
        what = "is a file, not a folder" if directory.exists() else "no such folder"
        raise GistSimError(f"{directory}: {what} of demonstrations")
    paths = demo.bundled_demos(directory)
    if not paths:
        raise GistSimError(
            f"{directory}: no demonstrations (a .csv with its .truth.json); "
            "write a set there with `python scripts/make_demos.py --out DIR`"
        )
    alone = sorted(p.name for p in directory.glob("*.csv") if p not in paths)
    if alone:  # scoring the others would change every figure without a word
        more = f" and {len(alone) - 1} more" if len(alone) > 1 else ""
        raise GistSimError(
            f"{directory / alone[0]}{more}: no .truth.json beside it; add the truth or move the csv out"
        )
    return paths


def load_demos(directory: str | Path) -> list[Demonstration]:
    """Every demonstration (csv + truth) in `directory` (`demo_paths`)."""
    return [demo.load_demo(p) for p in demo_paths(directory)]


@dataclass
class SetResult:
    """Every method's scores and twist fidelity (`twist_fidelity`) on one set of demonstrations."""

    n_trials: int
    methods: dict[str, MethodScores]
    twist: dict[str, dict]

    def to_json(self) -> dict:
        return {
            "n_trials": self.n_trials,
            "methods": {name: s.to_json() for name, s in self.methods.items()},
            "twist_consensus": self.twist,
        }


def evaluate_set(
    demonstrations: Sequence[Demonstration], methods: Sequence[Method], progress: bool = False
) -> SetResult:
    """Label once (`progress`: with a bar), then score and check the twist consensus; the
    `visible_truth` ceiling is scored beside the methods."""
    labellings = label_all(demonstrations, methods, progress)
    labellings[CEILING] = [visible_truth(d) for d in demonstrations]
    return SetResult(
        len(demonstrations),
        score_labellings(demonstrations, labellings),
        twist_fidelity(demonstrations, labellings),
    )
