"""The caps of the study: the `CAPS` table, any size between (`cap_spec`), the wrist mount,
scene variations for robustness studies, and the names of the scene's cap, bottle and cameras.

Conventions: the cap axis is world +z, the cap angle is the hinge angle in degrees and
positive = unscrewing = anticlockwise seen from above. The hand's fingers point along world
+x (the far side of the cap), its thumb side is world +y.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from gist_sim import validate
from gist_sim.errors import GistSimError

CAP_JOINT = "cap_hinge"
CAP_BODY = "cap"
CAP_GEOM = "cap_shell"
MOUNT_BODY = "hand_mount"
CAMERA = "closeup"
SIDE_CAMERA = "thumb_side"
DIAMETER_RANGE_MM = (25.0, 80.0)
TIMESTEP_S = 0.002
BOTTLE_HEIGHT_M = 0.16
#: Impedance of the thread's dry friction (`frictionloss`, a soft constraint). MuJoCo's default
#: (0.9) lets a bare cap creep at 170 deg/s under half its friction torque (cap 3); 0.9999, the
#: most MuJoCo takes (the second entry's 0.99999 is clamped to it), at 0.21 deg/s there (cap 1
#: 1.7, cap 4 0.10; at 0.95 of the torque about twice that), measured 2026-12-17. The committed
#: records end within 0.8 deg of where they end without creep (`noslip_iterations` 4: cap 1-4
#: +90.5 / +90.0 / +88.4 / +86.5 against +90.1 / +90.5 / +89.2 / +86.5 deg).
THREAD_SOLIMP = [0.9999, 0.99999, 0.001, 0.5, 2.0]


@dataclass(frozen=True)
class CapSpec:
    """One bottle cap: its geometry, mass and the friction of its thread and surface."""

    diameter_mm: float
    height_mm: float
    mass_kg: float
    friction: float  # sliding friction coefficient of the cap surface (used for all its contacts)
    thread_friction_nm: float  # dry friction torque of the thread (hinge frictionloss)
    damping_nms: float  # viscous damping of the thread, N m s / rad
    # Wrist mount: where the palm frame origin (the WRJ1 axis) sits relative to the centre of
    # the cap's top face, in mm: behind = towards the wrist (-x), lateral = towards the thumb (+y).
    mount_behind_mm: float = 125.0
    mount_lateral_mm: float = -25.0
    mount_above_mm: float = 50.0
    number: int | None = None  # 1..4 for the table caps, None for an interpolated size

    @property
    def radius_m(self) -> float:
        return self.diameter_mm / 2000.0

    @property
    def height_m(self) -> float:
        return self.height_mm / 1000.0

    @property
    def name(self) -> str:
        return f"cap{self.number}" if self.number is not None else f"cap_{self.diameter_mm:g}mm"


#: The single source of truth for the four caps of the study.
CAPS: dict[int, CapSpec] = {
    n: CapSpec(
        diameter_mm=d,
        height_mm=h,
        mass_kg=m,
        friction=1.0,
        thread_friction_nm=tf,
        damping_nms=0.001,
        mount_behind_mm=behind,
        mount_lateral_mm=lateral,
        mount_above_mm=above,
        number=n,
    )
    for n, d, h, m, tf, behind, lateral, above in [
        (1, 30.0, 15.0, 0.003, 0.020, 118.0, -11.0, 50.0),
        (2, 40.0, 16.0, 0.005, 0.020, 125.0, -11.0, 50.0),
        (3, 55.0, 18.0, 0.009, 0.025, 125.0, -18.0, 55.0),
        (4, 70.0, 20.0, 0.014, 0.030, 120.0, -25.0, 45.0),
    ]
}


def cap_spec(cap: int = 3, cap_diameter: float | None = None) -> CapSpec:
    """The table cap `cap`, or a cap of `cap_diameter` mm with properties interpolated from the table."""
    if cap_diameter is None:
        if cap not in CAPS:
            raise GistSimError(f"unknown cap {cap!r}: choose one of {sorted(CAPS)} or give --cap-diameter MM")
        return CAPS[cap]
    lo, hi = DIAMETER_RANGE_MM
    validate.number(cap_diameter, "the cap diameter", unit="mm", error=GistSimError)  # NaN: not a size
    if not lo <= float(cap_diameter) <= hi:
        raise GistSimError(
            f"cap diameter {cap_diameter:g} mm is outside {lo:g}-{hi:g} mm: choose a size in that range"
        )
    table = sorted(CAPS.values(), key=lambda c: c.diameter_mm)
    xs = [c.diameter_mm for c in table]
    values = {
        f.name: float(np.interp(cap_diameter, xs, [getattr(c, f.name) for c in table]))
        for f in dataclasses.fields(CapSpec)
        if f.name not in ("diameter_mm", "number")
    }
    return CapSpec(diameter_mm=float(cap_diameter), number=None, **values)


@dataclass(frozen=True)
class SceneVariation:
    """Perturbations of a scene for robustness studies; the defaults leave it untouched."""

    friction_scale: float = 1.0  # scales the cap's contact friction
    thread_friction_scale: float = 1.0  # scales the thread's frictionloss
    kp_scale: float = 1.0  # scales every hand actuator's position gain
    mount_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)  # wrist mount shift in the world, m

    def __post_init__(self) -> None:
        """Scales finite and > 0 (a negative one compiled into negative friction or gain), and a
        mount offset of three finite numbers; else a one-line InputError."""
        for name in ("friction_scale", "thread_friction_scale", "kp_scale"):
            validate.number(getattr(self, name), name, 0.0, lo_open=True)
        validate.sequence(self.mount_offset, "mount_offset (x, y, z in m)", 3)
        validate.each(validate.number, self.mount_offset, "mount_offset (m)")


@dataclass(frozen=True)
class MountPose:
    """Where the palm frame sits relative to the centre of the cap's top face (world frame, m)."""

    behind_m: float  # palm origin (the WRJ1 axis) this far on the wrist side (-x) of the cap axis
    lateral_m: float  # palm origin shift along world y (thumb side positive)
    above_m: float  # palm origin this far above the cap top


def mount_pose(cap: CapSpec) -> MountPose:
    """The wrist mount for a cap, from its row of the `CAPS` table."""
    return MountPose(
        behind_m=cap.mount_behind_mm / 1000.0,
        lateral_m=cap.mount_lateral_mm / 1000.0,
        above_m=cap.mount_above_mm / 1000.0,
    )
