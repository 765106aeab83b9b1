"""The name of a gist: per digit the sequence of kinetic meta motions it executes.

A refined policy (each group's travel over the gist's stroke, `gist_sim.policy.stroke_gist`)
belongs to the gist it was refined for, not to one recording: any demonstration whose gist has
the same name executes the same controls. Runs of one motion are merged and idle is dropped, so
timing, pauses and the number of strokes leave the name unchanged. Names are compared on the
digits the pre-grasp puts on the cap (`GRASP_FINGERS`); the little finger is curled away.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from gist_sim import validate
from gist_sim.errors import GistSimError
from gist_sim.gist import ActionGist, kinetic_motions
from gist_sim.gist.paper import IDLE
from gist_sim.glove import FINGERS
from gist_sim.grasp import GRASP_FINGERS


@dataclass(frozen=True)
class GistName:
    """Per digit (in `FINGERS` order) its kinetic motions in order, repeats merged, idle dropped."""

    motions: tuple[tuple[int, ...], ...]

    @classmethod
    def of(cls, gist: ActionGist) -> GistName:
        return cls(tuple(tuple(kinetic_motions(gist.fingers[f].motions)) for f in FINGERS))

    def matches(self, other: GistName) -> bool:
        """The same motions on every digit that touches the cap."""
        return all(self.motions[FINGERS.index(f)] == other.motions[FINGERS.index(f)] for f in GRASP_FINGERS)

    def to_dict(self) -> dict[str, list[int]]:
        return {f: list(m) for f, m in zip(FINGERS, self.motions, strict=True)}

    @classmethod
    def from_dict(cls, data: object, where: str = "gist name") -> GistName:
        """Inverse of `to_dict`; every motion a whole number 1-8, runs merged (a name written with
        [7, 7] could never match a gist), no key but the five digits."""
        data = validate.mapping(data, where, FINGERS, only=FINGERS)
        motions = []
        for finger in FINGERS:
            at = f"{where}.{finger}"
            digit = validate.each(validate.whole, data[finger], at, 1, IDLE - 1, max_length=10_000)
            repeated = [k for k in range(1, len(digit)) if digit[k] == digit[k - 1]]
            if repeated:
                raise validate.InputError(
                    f"{at}: motion {digit[repeated[0]]} repeats at [{repeated[0]}]; a name merges runs, "
                    "write it once"
                )
            motions.append(digit)
        return cls(tuple(motions))

    def __str__(self) -> str:
        """E.g. "thumb 7, first 5, middle 2, ring 1, little idle"; a digit with more than
        `SHOWN_MOTIONS` motions shows the first of them and its count (a message stays a line)."""
        return ", ".join(f"{f} {_motions_text(m)}" for f, m in zip(FINGERS, self.motions, strict=True))


#: The most motions of one digit that a gist name's text spells out.
SHOWN_MOTIONS = 12


def _motions_text(motions: tuple[int, ...]) -> str:
    if not motions:
        return "idle"
    text = "-".join(map(str, motions[:SHOWN_MOTIONS]))
    return text if len(motions) <= SHOWN_MOTIONS else f"{text}-... ({len(motions)} motions)"


def check_match(policy: GistName, gist: ActionGist, source: str) -> str | None:
    """None when `gist` has the name `policy` was refined for, else a one-line notice naming both."""
    played = GistName.of(gist)
    if policy.matches(played):
        return None
    return (
        f"the demonstration's gist ({played}) is not the gist {source} was refined for ({policy}): "
        "its travel is executed on other motions and the rotation is not the refined one"
    )


def name_of(record: Mapping, where: str) -> GistName:
    """The gist a refined record names (its `gist` key), checked."""
    if "gist" not in record:
        raise GistSimError(f"{where} names no gist: refine it again (scripts/refine_gist.py)")
    return GistName.from_dict(record["gist"], f"{where}: gist")
