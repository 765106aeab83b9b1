"""What one rollout did (`RolloutResult`) and the slip measure over the cap's surface."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gist_sim.scene import CapContacts
from gist_sim.sim.state import StateLayout


@dataclass(frozen=True)
class RolloutResult:
    """What one rollout did. Arrays have one row per state: the initial one, then every step."""

    states: np.ndarray  # (nstep + 1, nstate) mjSTATE_FULLPHYSICS
    cap_angle_deg: np.ndarray  # (nstep + 1,)
    contacts: CapContacts  # at the end
    slip_mm: dict[str, float]  # per digit, start to end, over the cap surface
    max_penetration_mm: float  # deepest hand-cap contact over the probed states and the end
    clipped: dict[str, dict[str, int]]  # ticks with a clipped target, per digit and group
    warnings: dict[str, int]  # MuJoCo warnings raised by the final forward pass
    timestep: float
    layout: StateLayout

    @property
    def rotation_deg(self) -> float:
        """The final cap angle in degrees (positive = unscrewing)."""
        return float(self.cap_angle_deg[-1])

    @property
    def steps(self) -> int:
        return int(len(self.states) - 1)

    @property
    def sim_time_s(self) -> float:
        return self.steps * self.timestep

    @property
    def time_s(self) -> np.ndarray:
        return self.states[:, self.layout.time] - self.states[0, self.layout.time]

    @property
    def qpos(self) -> np.ndarray:
        """(nstep + 1, nq) joint positions."""
        return self.states[:, self.layout.qpos]

    @property
    def holding(self) -> tuple[str, ...]:
        """Digits whose distal link touches the cap at the end."""
        return self.contacts.touching

    def summary(self) -> dict:
        """A JSON-ready digest: rotation, contacts, slip, penetration, clipping, warnings."""
        c = self.contacts
        return {
            "rotation_deg": self.rotation_deg,
            "sim_time_s": self.sim_time_s,
            "steps": self.steps,
            "contacts": {
                "tips": list(c.touching),
                "other_links": {f: list(links) for f, links in c.other_links.items() if links},
                "palm_or_wrist": list(c.palm_or_wrist),
                "final_penetration_mm": c.max_penetration_mm,
            },
            "slip_mm": self.slip_mm,
            "max_penetration_mm": self.max_penetration_mm,
            "clipped_ticks": self.clipped,
            "warnings": self.warnings,
        }


def surface_slip_mm(start: np.ndarray, end: np.ndarray, radius_m: float) -> float:
    """Slip over a cylinder's surface between two points in its frame (axis z), in mm.

    sqrt((r dphi)^2 + dz^2): arc length at radius r plus axial travel; radial motion ignored.
    """
    dphi = np.arctan2(end[1], end[0]) - np.arctan2(start[1], start[0])
    dphi = (dphi + np.pi) % (2.0 * np.pi) - np.pi
    return float(1000.0 * np.hypot(radius_m * dphi, end[2] - start[2]))
