"""Gist fidelity: the consensus of each group's twist phases (Fig. 5), its motions against the
demonstrated ones, and the `visible_truth` ceiling."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence

import numpy as np

from gist_sim import demo, gist, glove
from gist_sim.demo import FINGERS, IDLE, TWIST_GIST, Demonstration, kinetic_motions
from gist_sim.evaluate.methods import ROBUST, SIGMAS, Labelling
from gist_sim.evaluate.metrics import segments


def consensus_group(d: Demonstration) -> str:
    """The trials that share one demonstrated gist: the cap ("3"), prefixed by a twist variant
    other than the paper's ("tighten cap 3")."""
    cap = str(int(d.truth.cap or 0))
    return cap if d.truth.variant == demo.PAPER else f"{d.truth.variant} cap {cap}"


def _twist_consensus_of(
    demonstrations: Sequence[Demonstration], labels: Sequence[dict[str, np.ndarray]], preset: str = "paper"
) -> dict[str, dict[str, list[int]]]:
    """Per consensus group, each finger's consensus motion sequence over the trials' twist phases,
    taken as `gist.consensus` takes it for gists of `preset` (robust: idle abstains)."""
    params = gist.PRESETS[preset][0]()
    groups: dict[str, list[gist.ActionGist]] = {}
    for d, fingers in zip(demonstrations, labels, strict=True):
        start, end = d.truth.phase_range("twist")
        labelled = {f: gist.FingerGist(np.asarray(fingers[f])) for f in FINGERS}
        g = gist.ActionGist(labelled, params, d.truth.rate_hz, preset=preset)
        groups.setdefault(consensus_group(d), []).append(g.slice(start, end))
    return {
        group: {f: list(c.fingers[f].motions) for f in FINGERS}
        for group, gists in sorted(groups.items())
        for c in [gist.consensus(gists)]
    }


def twist_consensus(demonstrations: Sequence[Demonstration], sigma: float) -> dict[str, dict[str, list[int]]]:
    """Per consensus group (`consensus_group`), the GMRF consensus motion sequence of each finger
    over its trials' twist phases."""
    extracted = []
    for d in demonstrations:
        g = gist.extract(d.recording, channel_map=glove.CYBERGLOVE_MAP, sigma=sigma)
        extracted.append({f: finger.labels for f, finger in g.fingers.items()})
    return _twist_consensus_of(demonstrations, extracted)


def twist_fidelity(
    demonstrations: Sequence[Demonstration], labellings: dict[str, list[Labelling]]
) -> dict[str, dict]:
    """Per method and consensus group: each finger's consensus twist motions (idle dropped)
    against the demonstrated ones, the commonest `GroundTruth.twist_motions` of the group's
    trials (empty for a still finger). The truth is not put through `gist.consensus`: trials
    whose twist is [2, idle] and [idle, 2] align on idle there and can lose the 2."""
    demonstrated: dict[str, dict[str, list[int]]] = {}
    for group in {consensus_group(d) for d in demonstrations}:
        truths = [d.truth for d in demonstrations if consensus_group(d) == group]
        demonstrated[group] = {
            f: list(Counter(tuple(t.twist_motions(f)) for t in truths).most_common(1)[0][0]) for f in FINGERS
        }
    out: dict[str, dict] = {}
    for name, results in labellings.items():
        preset = ROBUST if name == ROBUST else "paper"  # the baselines and the ceiling: a majority
        found = _twist_consensus_of(demonstrations, [r.labels for r in results], preset)
        groups = {}
        for group, truth in sorted(demonstrated.items()):
            fingers = {
                f: {"demonstrated": truth[f], "found": kinetic_motions(found[group][f])} for f in FINGERS
            }
            for row in fingers.values():
                row["right"] = row["demonstrated"] == row["found"]
            groups[group] = fingers
        right = [row["right"] for fingers in groups.values() for row in fingers.values()]
        out[name] = {"groups": groups, "right": int(sum(right)), "of": len(right)}
    return out


def consensus_summary(demonstrations: Sequence[Demonstration], sigmas: Iterable[float] = SIGMAS) -> dict:
    """Does the consensus of each cap's trials of the paper's gist recover it, for every sigma?
    Trials of other twist variants take no part (their gist is not the paper's: even the truth
    fails); `trials` counts those that do, and with none `same_across_sigmas` is None."""
    demonstrations = [d for d in demonstrations if d.truth.variant == demo.PAPER]
    per_sigma = {}
    for sigma in sigmas if demonstrations else ():
        caps = twist_consensus(demonstrations, sigma)
        recovered = {
            cap: all(kinetic_motions(seq[f]) == [m] for f, m in TWIST_GIST.items())
            for cap, seq in caps.items()
        }
        common = {f: sorted({tuple(kinetic_motions(seq[f])) for seq in caps.values()}) for f in TWIST_GIST}
        per_sigma[f"{sigma:g}"] = {
            "caps": {str(c): seq for c, seq in caps.items()},
            "recovers_paper_gist": recovered,
            "same_across_caps": all(len(v) == 1 for v in common.values()),
        }
    kinetic = [
        {c: {f: kinetic_motions(s[f]) for f in TWIST_GIST} for c, s in v["caps"].items()}
        for v in per_sigma.values()
    ]
    return {
        "expected": TWIST_GIST,
        "trials": len(demonstrations),
        "sigmas": per_sigma,
        "same_across_sigmas": all(k == kinetic[0] for k in kinetic) if demonstrations else None,
    }


#: The row of `visible_truth`: not a method, the truth cut to what the glove shows.
CEILING = "ceiling: truth where the glove changed"


def visible_truth(d: Demonstration) -> Labelling:
    """The truth cut to what the glove shows, as an upper bound for labellers that need a change
    to see motion: each true kinetic segment keeps its label from the first to the last frame in
    it at which one of the finger's mapped channels changes, and is idle elsewhere (a segment
    without a change is idle throughout).

    The truth labels the whole intended minimum-jerk primitive, whose slow start and end move a
    4-count-step glove by less than a step; no labeller that reads the recording can see those
    frames. On the shipped demonstrations this ceiling is 83.4% frame accuracy.
    """
    labels = {}
    for f in FINGERS:
        truth = np.asarray(d.truth.labels[f])
        changed = (
            np.flatnonzero(
                np.any(np.diff(d.recording.finger_values(f, glove.CYBERGLOVE_MAP), axis=0), axis=1)
            )
            + 1
        )
        visible = np.full_like(truth, IDLE)
        for label, start, end in segments(truth):
            inside = changed[(changed >= start) & (changed < end)]
            if label != IDLE and inside.size:
                visible[inside[0] : inside[-1] + 1] = label
        labels[f] = visible
    return Labelling(labels)
