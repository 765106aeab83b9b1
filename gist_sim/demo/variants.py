"""Twist variants: the paper's unscrewing twist and twists whose gist is not the paper's.

`VARIANTS` (`generate_trial(..., variant=)`) are drawn with the same random streams as the
paper twist up to the twist: the middle and ring fingers held still through it
(`still_middle_ring`: thumb 7, first 5, middle, ring and little idle), the first finger held
still (`still_first`) and the reversed, tightening turn (`tighten`: every twist joint moves the
other way, so each motion is mirrored: thumb 1, first 3, middle 8, ring 7). `thumb_only` holds
every finger but the thumb still: the transfer's control for a gist whose twisting fingers
never moved (not in the committed variant set).
"""

from __future__ import annotations

from dataclasses import dataclass

from gist_sim.errors import GistSimError

#: The paper's common twist gist (Sec. 5, Fig. 5).
TWIST_GIST: dict[str, int] = {"thumb": 7, "first": 5, "middle": 2, "ring": 1}

#: The default variant: the paper's unscrewing twist (`TWIST_GIST`).
PAPER = "paper"


@dataclass(frozen=True)
class TwistVariant:
    """A twist whose gist differs from the paper's: `still` fingers held through it, and
    `direction` 1 (unscrew, anticlockwise) or -1 (tighten: every twist joint moves the other way)."""

    name: str
    still: tuple[str, ...] = ()
    direction: int = 1


#: Twist variants by name; `PAPER` is the shipped demonstrations' twist.
VARIANTS: dict[str, TwistVariant] = {
    v.name: v
    for v in (
        TwistVariant(PAPER),
        TwistVariant("still_middle_ring", still=("middle", "ring")),
        TwistVariant("still_first", still=("first",)),
        TwistVariant("tighten", direction=-1),
        TwistVariant("thumb_only", still=("first", "middle", "ring", "little")),
    )
}


def check_variant(variant: str) -> str:
    """`variant` if it names a twist variant, else a one-line GistSimError listing them."""
    if variant not in VARIANTS:
        raise GistSimError(f"unknown twist variant {variant!r}; the variants are {', '.join(VARIANTS)}")
    return variant
