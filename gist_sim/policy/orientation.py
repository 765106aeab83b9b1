"""Which joint directions a demonstration gave: the v3 and v4 groups its robust gist oriented.

A robust segment says per axis whether the human's net displacement there cleared one noise
floor (`FingerGist.axes_determined`); where no kinetic segment of a digit did, the axis's
direction in the label is the extractor's tie rule, not the human's. A turn that such a travel
carries is not the demonstration's: the refiner searches again with it held
(`gist_sim.refine.carrying`), and certification refuses it (`gist_sim.certify`).
"""

from __future__ import annotations

from gist_sim.gist import ActionGist
from gist_sim.glove import FINGERS
from gist_sim.policy.motions import IDLE_MOTION

#: The glove axes whose direction a robust segment determines or not, as the policy's joint groups.
AXES: tuple[str, str] = ("v3", "v4")


def unoriented_axes(gist: ActionGist) -> tuple[tuple[str, str], ...]:
    """(digit, axis) pairs of moving digits whose axis no kinetic segment determined.

    A gist without `axes_determined` (the paper preset, a consensus gist) names none: nothing
    says which axes it oriented. A digit that never moves names none either: it has no travel.
    """
    pairs = []
    for digit in FINGERS:
        finger = gist.fingers[digit]
        if finger.axes_determined is None:
            continue
        kinetic = [axes for segment, axes in zip(finger.segments, finger.axes_determined, strict=True)
                   if segment.motion != IDLE_MOTION]  # fmt: skip
        if kinetic:
            pairs.extend((digit, axis) for k, axis in enumerate(AXES) if not any(a[k] for a in kinetic))
    return tuple(pairs)
