"""The pre-grasp's names and types: Shadow's site and body names, the cap's geometry, where the digits go.

Rim angles are measured about the cap axis from world +x (the side the fingers point to),
anticlockwise seen from above. The middle finger sits at `middle_angle_deg`, first and ring
one spacing either side (first towards the thumb side, +y), and the thumb
`thumb_offset_deg` past the point opposite the middle finger, on the ring finger's side.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gist_sim import validate

HAND_PREFIX = "rh_"
#: Shadow's two-letter code of each digit, in the order of `gist_sim.glove.FINGERS`.
FINGER_CODES: dict[str, str] = {"thumb": "TH", "first": "FF", "middle": "MF", "ring": "RF", "little": "LF"}
#: The digits the pre-grasp places on the rim (the little finger stays curled away).
GRASP_FINGERS: tuple[str, ...] = ("thumb", "first", "middle", "ring")


def tip_site_name(finger: str) -> str:
    return f"{HAND_PREFIX}{FINGER_CODES[finger].lower()}tip"


def distal_body_name(finger: str) -> str:
    return f"{HAND_PREFIX}{FINGER_CODES[finger].lower()}distal"


@dataclass(frozen=True)
class CapGeometry:
    """What the pre-grasp needs to know of the cap in a compiled scene."""

    top_centre: np.ndarray  # world position of the centre of the cap's top face
    radius_m: float
    geom: int  # the cap's collision geom
    joint: int  # the cap hinge


@dataclass(frozen=True)
class GraspParams:
    """Where the digits go on the rim and how hard they squeeze (the transfer stage tunes these)."""

    middle_angle_deg: float = -20.0  # rim angle of the middle fingertip
    finger_spacing_mm: float = 20.0  # arc length between neighbouring fingertips on the rim
    max_finger_spread_deg: float = 65.0  # cap on the angle between neighbours (small caps)
    thumb_offset_deg: float = 30.0  # thumb this far past the point opposite the middle finger, ring side
    tip_gap_mm: float = 1.0  # surface gap between each fingertip and the rim before the squeeze
    tip_depth_mm: float = 7.0  # fingertip site this far below the cap top
    pad_tilt_deg: float = 20.0  # finger pad normals tilted up from horizontal-inward by this angle
    thumb_pad_tilt_deg: float = 45.0  # the same for the thumb, whose tip comes in at a flatter angle
    squeeze_mm: float = 3.0  # actuator targets this far further in, along the radial direction
    headroom_deg: float = 8.0  # J3/J4 and THJ4/THJ5 kept this far inside their limits
    settle_s: float = 0.6  # simulated time the hand settles against the cap under the squeeze
    max_iterations: int = 300
    tolerance_mm: float = 0.2

    def __post_init__(self) -> None:
        """Every field within `GRASP_RANGES`: a NaN or huge value would reach MuJoCo's kinematics."""
        for name, (lo, hi) in GRASP_RANGES.items():
            if name == "max_iterations":
                validate.whole(self.max_iterations, name, int(lo), int(hi))
            else:
                validate.number(getattr(self, name), name, lo, hi)


#: The range of each `GraspParams` field: wide around the defaults, but a fingertip target stays
#: within a few cm of the rim, angles within one turn, the IK runs at least once and ends.
GRASP_RANGES: dict[str, tuple[float, float]] = {
    "middle_angle_deg": (-360.0, 360.0),
    "finger_spacing_mm": (1.0, 100.0),
    "max_finger_spread_deg": (1.0, 180.0),
    "thumb_offset_deg": (-360.0, 360.0),
    "tip_gap_mm": (-10.0, 25.0),
    "tip_depth_mm": (-25.0, 50.0),
    "pad_tilt_deg": (-90.0, 90.0),
    "thumb_pad_tilt_deg": (-90.0, 90.0),
    "squeeze_mm": (-10.0, 25.0),
    "headroom_deg": (0.0, 45.0),
    "settle_s": (0.0, 10.0),
    "max_iterations": (1, 10_000),
    "tolerance_mm": (1e-3, 10.0),
}


@dataclass
class PregraspResult:
    """The pre-grasp state and how the solve went."""

    qpos: np.ndarray  # settled pre-grasp (cap angle 0)
    ctrl: np.ndarray  # actuator targets of the squeeze
    ik_qpos: np.ndarray  # IK pose before settling (gap `tip_gap_mm` to the rim)
    rim_angles_deg: dict[str, float]
    tip_error_mm: dict[str, float]  # IK fingertip residual per digit
    iterations: int  # mink iterations over all passes
    solve_time_s: float
    extra: dict[str, float] = field(default_factory=dict)


def rim_angles(params: GraspParams, radius_m: float) -> dict[str, float]:
    """Rim angle (deg) of each grasping digit for a cap of `radius_m`."""
    spread = min(np.degrees(params.finger_spacing_mm / 1000.0 / radius_m), params.max_finger_spread_deg)
    mid = params.middle_angle_deg
    return {
        "middle": mid,
        "first": mid + spread,
        "ring": mid - spread,
        "thumb": mid + 180.0 + params.thumb_offset_deg,
    }
