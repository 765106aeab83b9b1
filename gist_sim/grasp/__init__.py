"""The pre-grasp: thumb, first, middle and ring fingertips on the cap's rim, solved with mink.

Modules, lowest first: `params` (Shadow's site and body names, `CapGeometry`, `GraspParams`,
`PregraspResult`, `rim_angles`: where the digits go on the rim), `ik` (the mink pieces: the
hand's J1/J2 coupling, `JointEqualityTask`, the rest posture, the IK model with headroom, the
collision limits), `pregrasp` (`solve_pregrasp`: IK, gap correction, squeeze and settle).
Every name the module defined before the split is re-exported here, so `from gist_sim.grasp
import X` stays the import path.
"""

from gist_sim.grasp.ik import NEIGHBOURS, JointEqualityTask
from gist_sim.grasp.params import (
    FINGER_CODES,
    GRASP_FINGERS,
    GRASP_RANGES,
    HAND_PREFIX,
    CapGeometry,
    GraspParams,
    PregraspResult,
    distal_body_name,
    rim_angles,
    tip_site_name,
)
from gist_sim.grasp.pregrasp import (
    GAP_PASSES,
    MAX_CORRECTION_M,
    MIN_STEP_RAD,
    PAD_COST,
    SOLVER,
    SQUEEZE_DAMPING,
    solve_pregrasp,
)

__all__ = [
    "FINGER_CODES", "GAP_PASSES", "GRASP_FINGERS", "GRASP_RANGES", "HAND_PREFIX", "MAX_CORRECTION_M",
    "MIN_STEP_RAD", "NEIGHBOURS", "PAD_COST", "SOLVER", "SQUEEZE_DAMPING", "CapGeometry", "GraspParams",
    "JointEqualityTask", "PregraspResult", "distal_body_name", "rim_angles", "solve_pregrasp",
    "tip_site_name",
]  # fmt: skip
